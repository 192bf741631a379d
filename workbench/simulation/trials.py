r"""The learning loop: run trials, record the history, detect divergence.

Trial :math:`k` applies :math:`u_k`, measures :math:`y_k = G u_k + d + G_w w_k` (plus measurement
noise :math:`v_k`), and the operator forms :math:`u_{k+1}` from the measured error
:math:`y_d - y_k - v_k` (and, for two-trial laws, the one before it).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .._validation import as_real_array, as_trial_signal, positive_int
from ..exceptions import ArgumentTypeError, LearningDivergenceWarning, NotDesignedError
from ..lifted import LiftedSystem, lift
from ..operators.base import LearningOperator
from ..plants import Plant, as_plant, is_plant_like
from ..signals import integral_abs


@dataclass(frozen=True, eq=False)
class History:
    r"""What happened over the trials.

    Attributes
    ----------
    u : ndarray ``(K, N, nu)``
        Inputs applied.
    y : ndarray ``(K, N, ny)``
        Outputs (without measurement noise) on the paired grid ``t``.
    e : ndarray ``(K, N, ny)``
        True errors :math:`y_d - y`.
    e_measured : ndarray ``(K, N, ny)``
        Errors the learning law saw (with measurement noise).
    t : ndarray ``(N,)``
        Output times :math:`(i + r) T`.
    reference : ndarray ``(N, ny)``
    sup_error, l2_error : ndarray ``(K,)``
        :math:`\max_i \|e(i)\|_\infty` and :math:`\|\mathrm{vec}(e)\|_2` per trial.
    iae : ndarray ``(K, ny)``
        Integral of the absolute error, :math:`T \sum_i |e(i)|`, per trial and output.
    diverged_at : int or None
        Index (from 0) of the trial whose simulation overflowed, which is not recorded.
    """

    u: np.ndarray
    y: np.ndarray
    e: np.ndarray
    e_measured: np.ndarray
    t: np.ndarray
    reference: np.ndarray
    sup_error: np.ndarray
    l2_error: np.ndarray
    iae: np.ndarray
    diverged_at: int | None

    @property
    def n_trials(self) -> int:
        """Number of recorded trials."""
        return self.u.shape[0]


def _signal(owner: str, name: str, spec, k: int, rng, shape) -> np.ndarray | None:
    if spec is None:
        return None
    value = spec(k, rng, shape) if callable(spec) else spec
    arr = as_real_array(owner, name, value)
    if arr.ndim == 1 and shape[1] == 1:
        arr = arr[:, None]
    if arr.shape != shape:
        from ..exceptions import DimensionError

        raise DimensionError(f"{owner}: {name} must have shape {shape}; got {arr.shape}")
    return arr


def run_trials(
    system: LiftedSystem | Plant,
    operator: LearningOperator,
    reference,
    n_trials: int,
    u0=None,
    disturbance=None,
    noise=None,
    seed: int | None = None,
    progress: bool = False,
    divergence_threshold: float = 1e12,
) -> History:
    r"""Run ``n_trials`` trials of learning and return the :class:`History`.

    Parameters
    ----------
    system : LiftedSystem or Plant
        The trial (a sampled plant is lifted over ``len(reference)`` samples with ``x0 = 0``).
    operator : LearningOperator
        Designed for ``system`` (it is designed here if it is not yet).
    reference : array_like ``(N, ny)`` or callable
        :math:`y_d` on the output grid ``t_output`` (a callable is evaluated there).
    n_trials : int
        Trials to run; the first applies ``u0`` (zero by default).
    disturbance, noise : array or callable ``g(k, rng, shape)``, optional
        State disturbance :math:`w_k` ``(N, nx)`` added to :math:`x(i+1)`, and measurement noise
        :math:`v_k` ``(N, ny)``; a callable is drawn anew each trial (see :mod:`workbench.signals`).
    seed : int, optional
        Seed of the random generator handed to the callables.
    progress : bool
        A progress bar over trials (tqdm, to stderr).
    divergence_threshold : float
        An error larger than this, or a non-finite one, stops the run with a
        :class:`~workbench.exceptions.LearningDivergenceWarning` naming the trial.
    """
    owner = "run_trials"
    system = as_plant(system, owner=owner, argument="system") if is_plant_like(system) else system
    if isinstance(system, Plant):
        if callable(reference):
            raise ArgumentTypeError(f"{owner}: with a Plant, reference must be an array (its length is N)")
        ref_arr = as_real_array(owner, "reference", reference)
        system = lift(system, ref_arr.shape[0])
    if not isinstance(system, LiftedSystem):
        raise ArgumentTypeError(f"{owner}: system must be a LiftedSystem or a sampled Plant; got {type(system).__name__}")
    lifted = system
    n_trials = positive_int(owner, "n_trials", n_trials)
    N, nu, ny, nx = lifted.N, lifted.nu, lifted.ny, lifted.plant.nx
    ref = reference(lifted.t_output) if callable(reference) else reference
    ref = as_trial_signal(owner, "reference", ref, N, ny)
    if not operator.is_designed:
        operator.design(lifted, ref)  # the reference too: e.g. NormOptimal's output bounds need it
    elif operator.lifted_ is not lifted:
        if operator.lifted_.N != N or operator.lifted_.plant is not lifted.plant:
            raise NotDesignedError(
                f"{owner}: the operator was designed for another trial (N={operator.lifted_.N});"
                " design it for this one"
            )
    u = np.zeros((N, nu)) if u0 is None else as_trial_signal(owner, "u0", u0, N, nu)
    rng = np.random.default_rng(seed)
    us, ys, es, ems = [], [], [], []
    diverged = None
    iterator = range(n_trials)
    if progress:
        from tqdm.auto import tqdm

        iterator = tqdm(iterator, desc="trials", unit="trial", leave=False)
    prev_em = None
    for k in iterator:
        w = _signal(owner, "disturbance", disturbance, k, rng, (N, nx))
        v = _signal(owner, "noise", noise, k, rng, (N, ny))
        with np.errstate(over="ignore", invalid="ignore"):
            y = lifted.response(u, w) if np.all(np.isfinite(u)) else np.full((N, ny), np.nan)
            e = ref - y
            em = e if v is None else e - v
        if not np.all(np.isfinite(e)) or np.max(np.abs(e)) > divergence_threshold:
            diverged = k
            warnings.warn(
                f"run_trials: learning diverged at trial {k + 1} of {n_trials} (error"
                f" {'not finite' if not np.all(np.isfinite(e)) else f'{np.max(np.abs(e)):.3g}'}"
                f" > {divergence_threshold:.3g}); the history holds the {k} trial(s) before it",
                LearningDivergenceWarning,
                stacklevel=2,
            )
            break
        us.append(u)
        ys.append(y)
        es.append(e)
        ems.append(em)
        with np.errstate(over="ignore", invalid="ignore"):
            u_next = operator.update(u, em, history=None if prev_em is None else [prev_em])
        prev_em = em
        u = u_next

    def stack(items, width):
        return np.array(items) if items else np.zeros((0, N, width))

    E = stack(es, ny)
    # 2-norms scaled by the sup, so that errors beyond 1e154 (divergence_threshold=inf) do not
    # overflow in the squares
    sup = np.max(np.abs(E), axis=(1, 2)) if len(es) else np.zeros(0)
    scale = np.where(sup > 0, sup, 1.0)
    l2 = scale * np.sqrt(np.sum((E / scale[:, None, None]) ** 2, axis=(1, 2)))
    return History(
        u=stack(us, nu),
        y=stack(ys, ny),
        e=E,
        e_measured=stack(ems, ny),
        t=lifted.t_output,
        reference=ref,
        sup_error=sup,
        l2_error=l2,
        iae=integral_abs(E, lifted.dt) if len(es) else np.zeros((0, ny)),
        diverged_at=diverged,
    )


__all__ = ["History", "run_trials"]
