r"""The learning loop: run trials, record the history, detect divergence and input growth.

Trial :math:`k` applies :math:`u_k`, measures :math:`y_k = G u_k + d + G_w w_k` (plus measurement
noise :math:`v_k`), and the operator forms :math:`u_{k+1}` from the measured error
:math:`y_d - y_k - v_k` (and, for two-trial laws, the one before it).

**Model and true plant.** A law is designed on one trial (the model's, ``law.design(model_trial)``)
and may run on another: ``run_trials(true_trial, law)`` applies the law designed on the model to the
true plant, which is what ILC design is for. The two trials must agree in what the law's matrices
assume: ``N``, ``nu``, ``ny``, the relative degree ``r`` (the pairing of ``u(i)`` with ``y(i + r)``)
and the period ``dt``. :attr:`History.model` and :attr:`History.plant` name both.

**The trial protocol.** ``run_trials`` runs any trial object with ``N, nu, ny, r, dt, t_output, x0``,
``response(u, w=None) -> y (N, ny)`` and ``name``: a :class:`~workbench.lifted.LiftedSystem` (named by
its plant), a nonlinear trial, or a sampled plant (a ``Plant``, a ``ClosedLoop``, a python-control
system) lifted here over the reference's length with ``x0 = 0``.

**Extra plant runs.** A law tagged ``experiments > 0`` (e.g. a model-free gradient) measures on the
plant during its update; ``run_trials`` hands it ``experiment(u)``, one noise-free run of the same
trial from its initial state, and counts the runs: :attr:`History.plant_runs`.

**Input growth** (:func:`input_growth`, :class:`~workbench.exceptions.InputGrowthWarning`): the rule
is that the last :data:`GROWTH_TAIL` (5 %) of the samples hold the largest :math:`|u|` of the last
trial, and that this peak is more than :data:`GROWTH_FACTOR` (10) times the peak of the first trial
with a non-zero input: a non-causal filter feeding on the last samples, or a transient that travels
to the trial's end and grows there from trial to trial.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._limits import check_n_trials
from .._validation import as_real_array, as_trial_signal, positive_int
from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    DimensionError,
    InputGrowthWarning,
    LearningDivergenceWarning,
    NonFiniteError,
    NotDesignedError,  # noqa: F401 - re-exported: the error of an undesigned law, kept under this module
    OutOfRangeError,
    TimeDomainError,
)
from ..lifted import LiftedSystem, lift
from ..operators.base import LearningOperator
from ..plants import Plant, as_plant, is_plant_like
from ..signals import integral_abs

__all__ = ["DEFAULT_TRIALS", "GROWTH_FACTOR", "GROWTH_TAIL", "TRIAL_PROTOCOL", "History", "check_same_trial",
           "input_growth", "run_trials", "trial_name"]

#: Trials run when ``n_trials`` is not given.
DEFAULT_TRIALS = 10
#: The share of the trial's last samples that :func:`input_growth` watches.
GROWTH_TAIL = 0.05
#: How many times more the tail's peak must grow than the rest's for :func:`input_growth`.
GROWTH_FACTOR = 10.0
#: What ``run_trials`` needs of a trial object (besides ``name``, which falls back to its plant's name).
TRIAL_PROTOCOL = ("N", "nu", "ny", "r", "dt", "t_output", "x0", "response")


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
    plant : str
        The name of the plant (trial) that ran.
    model : str
        The name of the trial the law was designed on (equal to ``plant`` when the law was designed on
        the plant that ran).
    max_input : ndarray ``(K,)``
        :math:`\max_{i, j} |u_k(i)_j|` per trial: the learned input's peak.
    plant_runs : ndarray ``(K,)`` of int
        Runs of the plant per trial: 1, plus the extra runs a law measuring on the plant made in its
        update after that trial (``tags().experiments``).
    input_growth : str or None
        The :func:`input_growth` finding (the message of the ``InputGrowthWarning``), or None.
    on_model : bool
        True when the law ran on the very trial it was designed on (a design check, not a robustness one).

    Examples
    --------
    Five trials of the P-type law on the lag (induced norm 0.95 < 1: the error falls in every trial); the
    norms per trial agree with numpy's norms of the recorded errors:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> hist = wb.run_trials(trial, wb.PType(gain=1.0), reference=lambda t: np.sin(np.pi * t / 5) ** 2, n_trials=5)
    >>> print(hist.n_trials, hist.e.shape, hist.iae.shape, hist.on_model)
    5 (5, 50, 1) (5, 1) True
    >>> print(np.round(hist.l2_error, 4), bool(np.all(np.diff(hist.l2_error) < 0)))
    [4.3301 1.9807 1.2665 0.7745 0.5406] True
    >>> print(np.allclose(hist.l2_error, np.linalg.norm(hist.e, axis=(1, 2))))
    True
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
    plant: str = ""
    model: str = ""
    max_input: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plant_runs: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    input_growth: str | None = None
    on_model: bool = True

    def _repr_html_(self) -> str:
        """A small escaped HTML table of the result for notebooks (:func:`workbench.plots.html`)."""
        from ..plots import html

        return html(self)

    @property
    def n_trials(self) -> int:
        """Number of recorded trials."""
        return self.u.shape[0]

    def __repr__(self) -> str:
        last = f", final sup|e| = {self.sup_error[-1]:.4g}, max|u| = {self.max_input[-1]:.4g}" if self.n_trials else ""
        where = f"on {self.plant!r}" + ("" if self.on_model else f" (designed on {self.model!r})")
        div = "" if self.diverged_at is None else f", diverged at trial {self.diverged_at + 1}"
        return f"<History {where}: {self.n_trials} trials of N={self.u.shape[1]}{last}{div}>"


def _signal(owner: str, name: str, spec, k: int, rng, shape) -> np.ndarray | None:
    if spec is None:
        return None
    value = spec(k, rng, shape) if callable(spec) else spec
    arr = as_real_array(owner, name, value)
    if arr.ndim == 1 and shape[1] == 1:
        arr = arr[:, None]
    if arr.shape != shape:
        raise DimensionError(f"{owner}: {name} must have shape {shape}; got {arr.shape}")
    return arr


def trial_name(trial: Any) -> str:
    """The name of a trial: its ``name``, else its plant's name, else ``"unnamed"``."""
    name = getattr(trial, "name", None)
    if not name:
        name = getattr(getattr(trial, "plant", None), "name", None)
    return str(name) if name else "unnamed"


def _describe(trial: Any) -> str:
    name = trial_name(trial)
    return f"{type(trial).__name__} " + (f"{name!r}" if name != "unnamed" else f"of an unnamed plant (id {id(trial):#x})")


def check_same_trial(owner: str, model: Any, trial: Any) -> None:
    """Refuse to run a law designed on ``model`` on ``trial`` unless their ``N``, ``nu``, ``ny``, ``r`` and
    ``dt`` agree (what the law's lifted matrices and filters assume).

    Raises
    ------
    DimensionError
        ``N``, ``nu``, ``ny`` or the relative degree ``r`` differ (the message names both trials and values).
    TimeDomainError
        The periods differ.
    """
    diff = [(k, getattr(model, k), getattr(trial, k)) for k in ("N", "nu", "ny", "r") if getattr(model, k) != getattr(trial, k)]
    if diff:
        what = ", ".join(f"{k} = {a} on the model, {b} on the plant" for k, a, b in diff)
        raise DimensionError(
            f"{owner}: the law was designed on {_describe(model)} and cannot run on {_describe(trial)}: {what}"
            " (a law designed on a model runs on a plant with the same N, widths nu, ny and relative degree r;"
            " design it on a model of this trial)"
        )
    dm, dp = float(model.dt), float(trial.dt)
    if not math.isclose(dm, dp, rel_tol=1e-12, abs_tol=0.0):
        raise TimeDomainError(
            f"{owner}: the law was designed on {_describe(model)} sampled at dt = {dm:g} s and cannot run on"
            f" {_describe(trial)} sampled at dt = {dp:g} s; sample both at the same period"
        )


def _as_trial(owner: str, system: Any, operator: LearningOperator, reference: Any) -> Any:
    """The trial to run: a trial object as it is, or a sampled plant lifted over ``N`` samples (the
    reference's length, or the length the law was designed for)."""
    if is_plant_like(system):
        plant = as_plant(system, owner=owner, argument="system")
        if not plant.is_discrete:
            raise TimeDomainError(
                f"{owner}: system {plant.name!r} is continuous; sample it first (plant.discretize(T)) or give a"
                " LiftedSystem"
            )
        if reference is not None and not callable(reference):
            N = as_real_array(owner, "reference", reference).shape[0]
        elif operator.is_designed:
            N = operator.lifted_.N
        elif callable(reference):
            raise ArgumentTypeError(f"{owner}: with a Plant, reference must be an array (its length is N)"
                                    f" or the law must be designed (its trial gives N); got a callable")
        else:
            raise ArgumentError(f"{owner}: with a Plant and an undesigned law, give the reference (its length is N)")
        return lift(plant, N)
    missing = [k for k in TRIAL_PROTOCOL if not hasattr(system, k)]
    if missing:
        raise ArgumentTypeError(
            f"{owner}: system must be a trial (a LiftedSystem, a nonlinear trial: attributes {', '.join(TRIAL_PROTOCOL)})"
            f" or a sampled Plant / python-control system; got {type(system).__name__} without {', '.join(missing)}"
        )
    return system


def input_growth(u: np.ndarray, tail: float = GROWTH_TAIL, factor: float = GROWTH_FACTOR) -> str | None:
    r"""Does the learned input grow at the end of the trial? The rule (module docstring): with
    :math:`m_k = \max_{i,j} |u_k(i)_j|`, :math:`j` the first trial with a non-zero input and :math:`K` the
    last, warn when

    .. math:: \arg\max_i \max_j |u_K(i)_j| \ge N - \lceil \mathrm{tail}\, N \rceil
              \quad\text{and}\quad m_K > \mathrm{factor}\; m_j .

    A law whose first learned input is less than ``1 / factor`` of its final one (a very low gain) on a
    reference that peaks at the trial's end meets the rule too: the warning then says the input's peak is at
    the end and grew, which is true; the error history tells the two apart.

    Parameters
    ----------
    u : ndarray ``(K, N, nu)``
        The inputs per trial (``History.u``).
    tail, factor : float
        :data:`GROWTH_TAIL` and :data:`GROWTH_FACTOR`.

    Returns
    -------
    str or None
        The finding in words, or None (also for fewer than two trials with a non-zero input).
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 3:
        raise DimensionError(f"input_growth: u must be (K, N, nu); got shape {u.shape}")
    K, N = u.shape[:2]
    n_tail = max(1, math.ceil(tail * N))
    peak = np.max(np.abs(u), axis=2) if u.size else np.zeros((K, N))  # (K, N)
    m = peak.max(axis=1) if N else np.zeros(K)
    nonzero = np.flatnonzero(m > 0)
    if nonzero.size == 0 or nonzero[0] == K - 1 or not np.all(np.isfinite(peak[-1])):
        return None
    j, at = nonzero[0], int(np.argmax(peak[-1]))
    if at >= N - n_tail and m[-1] > factor * m[j]:
        return (f"the learned input grows at the end of the trial: max |u| = {m[-1]:.4g} at sample {at + 1} of {N} (the"
                f" last {n_tail}) in trial {K}, {m[-1] / m[j]:.3g} times its {m[j]:.4g} of trial {j + 1} (rule: the"
                f" last {tail:.0%} of the samples hold the peak and it grew more than {factor:g}x); a non-causal filter"
                " feeding on the last samples, or a transient growing towards the trial's end")
    return None


def _divergence_threshold(owner: str, value: object) -> float:
    """The guard of :func:`run_trials`: a real number in ``(0, inf]``.

    ``max |e| > NaN`` is never true (a NaN threshold would switch the guard off silently), and a threshold
    ``<= 0`` would stop every run at its first trial."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(
            f"{owner}: divergence_threshold must be a positive real number (or inf); got {type(value).__name__}"
            f" {value!r}")
    x = float(value)
    if np.isnan(x):
        raise NonFiniteError(
            f"{owner}: divergence_threshold is NaN, which would switch the divergence guard off (no error"
            " compares above NaN); give a positive number, or inf to stop only on a non-finite error")
    if x <= 0:
        raise OutOfRangeError(
            f"{owner}: divergence_threshold must be > 0 (the largest |e| a trial may reach); got {x!r}")
    return x


def run_trials(
    system: LiftedSystem | Plant | Any,
    operator: LearningOperator,
    reference=None,
    n_trials: int = DEFAULT_TRIALS,
    u0=None,
    disturbance=None,
    noise=None,
    seed: int | None = None,
    progress: bool = False,
    divergence_threshold: float = 1e12,
) -> History:
    r"""Run ``n_trials`` trials of learning on ``system`` and return the :class:`History`.

    Parameters
    ----------
    system : LiftedSystem, trial object, Plant or python-control system
        The trial that runs: the true plant's (the law may have been designed on a model's trial with the
        same ``N``, ``nu``, ``ny``, ``r`` and ``dt``), any object of the trial protocol
        (:data:`TRIAL_PROTOCOL`), or a sampled plant lifted over ``len(reference)`` samples (or the law's
        ``N``) with ``x0 = 0``.
    operator : LearningOperator
        The law; designed here on ``system`` (with the reference) if it is not yet, else run as designed.
    reference : array_like ``(N, ny)`` or callable, optional
        :math:`y_d` on the output grid ``t_output`` (a callable is evaluated there); by default the
        reference the law was designed with.
    n_trials : int
        Trials to run (default :data:`DEFAULT_TRIALS`); the first applies ``u0`` (zero by default).
    disturbance, noise : array or callable ``g(k, rng, shape)``, optional
        State disturbance :math:`w_k` ``(N, nx)`` added to :math:`x(i+1)`, and measurement noise
        :math:`v_k` ``(N, ny)``; a callable is drawn anew each trial (see :mod:`workbench.signals`).
    seed : int, optional
        Seed of the random generator handed to the callables.
    progress : bool
        A progress bar over trials (tqdm, to stderr).
    divergence_threshold : float
        An error larger than this, or a non-finite one, stops the run with a
        :class:`~workbench.exceptions.LearningDivergenceWarning` naming the trial. A positive number or
        ``inf`` (then only a non-finite error stops the run); NaN, zero and negative values would switch
        the guard off or stop every run and are refused.

    Raises
    ------
    DimensionError, TimeDomainError
        The law was designed on a trial of another shape or period (:func:`check_same_trial`).
    ArgumentTypeError
        ``system`` is neither a trial nor a sampled plant.

    Warns
    -----
    LearningDivergenceWarning
        The error diverged (the history stops before that trial).
    InputGrowthWarning
        The learned input grows at the end of the trial (:func:`input_growth`).

    Examples
    --------
    The P-type law on the lag, designed here on the trial. The first trial applies :math:`u = 0`, so its
    integral of :math:`|e|` is that of the reference, :math:`T \sum_i \sin^2(\pi t_i / 5) = 2.5`; it then
    decreases trial by trial:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> hist = wb.run_trials(trial, wb.PType(gain=1.0), reference=lambda t: np.sin(np.pi * t / 5) ** 2, n_trials=5)
    >>> print(np.round(hist.iae[:, 0], 4))
    [2.5    1.245  0.7857 0.4646 0.3268]
    >>> print(f"{0.1 * np.sum(np.sin(np.pi * trial.t_output / 5) ** 2):.4f}")
    2.5000
    >>> hist
    <History on 'unnamed': 5 trials of N=50, final sup|e| = 0.1408, max|u| = 1.469>
    """
    owner = "run_trials"
    if not isinstance(operator, LearningOperator):
        raise ArgumentTypeError(f"{owner}: operator must be a LearningOperator; got {type(operator).__name__}")
    divergence_threshold = _divergence_threshold(owner, divergence_threshold)
    trial = _as_trial(owner, system, operator, reference)
    n_trials = check_n_trials(owner, positive_int(owner, "n_trials", n_trials))  # <= 10**5 (WORKBENCH_LIMITS)
    N, nu, ny = trial.N, trial.nu, trial.ny
    if reference is None:
        reference = operator.reference_ if operator.is_designed else None
        if reference is None:
            raise ArgumentError(f"{owner}: give the reference (the law {type(operator).__name__} was not designed with one)")
    ref = reference(trial.t_output) if callable(reference) else reference
    ref = as_trial_signal(owner, "reference", ref, N, ny)
    if not operator.is_designed:
        operator.design(trial, ref)  # the reference too: e.g. NormOptimal's output bounds need it
    elif operator.lifted_ is not trial:
        check_same_trial(owner, operator.lifted_, trial)
    model = operator.lifted_
    nx = getattr(getattr(trial, "plant", None), "nx", getattr(trial, "nx", None))
    if disturbance is not None and nx is None:
        raise ArgumentError(f"{owner}: a state disturbance needs the trial's state dimension; {_describe(trial)} has none")
    extra = int(getattr(operator.tags(), "experiments", 0))
    runs = [0]

    def experiment(v: Any) -> np.ndarray:
        """One noise-free run of the plant from the trial's initial state: ``y (N, ny)`` on the paired grid."""
        runs[0] += 1
        return np.asarray(trial.response(as_trial_signal(f"{owner}: experiment", "u", v, N, nu)), dtype=float)

    u = np.zeros((N, nu)) if u0 is None else as_trial_signal(owner, "u0", u0, N, nu)
    rng = np.random.default_rng(seed)
    us, ys, es, ems, counts = [], [], [], [], []
    diverged = None
    iterator = range(n_trials)
    if progress:
        from tqdm.auto import tqdm

        iterator = tqdm(iterator, desc="trials", unit="trial", leave=False)
    prev_em = None
    for k in iterator:
        w = None if disturbance is None else _signal(owner, "disturbance", disturbance, k, rng, (N, nx))
        v = _signal(owner, "noise", noise, k, rng, (N, ny))
        with np.errstate(over="ignore", invalid="ignore"):
            y = trial.response(u, w) if np.all(np.isfinite(u)) else np.full((N, ny), np.nan)
            y = np.asarray(y, dtype=float)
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
        runs[0] = 1
        kwargs: dict[str, Any] = {"experiment": experiment} if extra else {}
        with np.errstate(over="ignore", invalid="ignore"):
            u_next = operator.update(u, em, history=None if prev_em is None else [prev_em], **kwargs)
        counts.append(runs[0])
        prev_em = em
        u = u_next

    def stack(items, width):
        return np.array(items) if items else np.zeros((0, N, width))

    E = stack(es, ny)
    U = stack(us, nu)
    # 2-norms scaled by the sup, so that errors beyond 1e154 (divergence_threshold=inf) do not
    # overflow in the squares
    sup = np.max(np.abs(E), axis=(1, 2)) if len(es) else np.zeros(0)
    scale = np.where(sup > 0, sup, 1.0)
    l2 = scale * np.sqrt(np.sum((E / scale[:, None, None]) ** 2, axis=(1, 2)))
    growth = input_growth(U) if len(us) >= 2 and diverged is None else None  # a divergence said more already
    if growth is not None:
        warnings.warn(f"run_trials on {_describe(trial)}: {growth}", InputGrowthWarning, stacklevel=2)
    return History(
        u=U,
        y=stack(ys, ny),
        e=E,
        e_measured=stack(ems, ny),
        t=np.asarray(trial.t_output),
        reference=ref,
        sup_error=sup,
        l2_error=l2,
        iae=integral_abs(E, trial.dt) if len(es) else np.zeros((0, ny)),
        diverged_at=diverged,
        plant=trial_name(trial),
        model=trial_name(model),
        max_input=np.max(np.abs(U), axis=(1, 2)) if len(us) else np.zeros(0),
        plant_runs=np.array(counts, dtype=int),
        input_growth=growth,
        on_model=model is trial,
    )
