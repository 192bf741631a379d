r"""Kim and Bien's robust law: PD-type in the time domain plus PD-type over two past trials.

Discrete time, eq. (21) (for relative degree one, :math:`CB` nonsingular):

.. math::

    u_{k+1}(i) = u_k(i) + \Gamma\big[\delta y_k(i+1) + \Lambda\, \delta y_k(i)
        + \Phi\big(\delta y_k(i) - \Theta\, \delta y_{k-1}(i)\big)\big].

Continuous time, eq. (5), with the derivative of the error that the OCR lost (the proof,
eq. (14), needs it):

.. math::

    u_{k+1}(t) = u_k(t) + \Gamma\big[\delta\dot y_k(t) + \Lambda\, \delta y_k(t)
        + \Phi\big(\delta y_k(t) - \Theta\, \delta y_{k-1}(t)\big)\big].

The continuous law runs on the grid :math:`t_i = i h` of the sampled plant (``h`` its sampling
period, small against the plant's time constants) with the **forward difference**
:math:`\delta\dot y(t_i) \approx (\delta y(t_{i+1}) - \delta y(t_i)) / h`: the input held over
:math:`[t_i, t_{i+1})` first shows in :math:`y(t_{i+1})`, so this is the derivative that the
update of :math:`u(t_i)` can use, and as :math:`h \to 0` its leading gain
:math:`\Gamma\, C B_d / h \to \Gamma C B` gives back eq. (9).

In the lifted error :math:`e(i) = \delta y(i + 1)` both are

.. math:: u_{k+1} = u_k + \underbrace{\Gamma (c_0 I + c_1 S)}_{L_0} e_k
          \underbrace{- \Gamma \Phi \Theta S}_{L_1} e_{k-1},

with :math:`S` the one-sample delay, :math:`c_0 = I,\ c_1 = \Lambda + \Phi` (discrete) or
:math:`c_0 = I/h,\ c_1 = \Lambda + \Phi - I/h` (continuous). Errors before the trial
(:math:`\delta y(0)`) are zero by the reset condition (eqs. (10), (24)); :math:`e_{k-1} = 0` at the
first trial.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..exceptions import ArgumentTypeError, ChoiceError, DimensionError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from .arimoto import Gain, _check_gain, _gain, apply_rows, fir_rows, shift_matrix
from .base import LearningOperator
from .registry import register

__all__ = ["KimBien"]

TIMES = ("discrete", "continuous")


@register
class KimBien(LearningOperator):
    r"""Kim and Bien's law (eq. (21) discrete, eq. (5) continuous on a fine grid).

    Parameters
    ----------
    gamma, lam, phi, theta : float or array_like
        :math:`\Gamma` (``nu x ny``), :math:`\Lambda, \Phi, \Theta` (``ny x ny``); scalars for
        single-input single-output plants. ``phi = 0`` is the plain PD-type law of Oh et al.
    time : {"discrete", "continuous"}
        Which of the paper's two laws.

    Notes
    -----
    A two-trial law (``tags().two_trial``, ``n_past == 2``): ``update(u, e, history=[e_prev])``.

    Attributes
    ----------
    filter_ : LearningFilter or list
        The map of the current trial's error (:math:`L_0` as a filter on :math:`\delta y`).
    filter_previous_ : LearningFilter or list
        The map of the previous trial's error (:math:`L_1`).

    Examples
    --------
    A two-trial law has two lifted matrices; the error obeys :math:`e_{k+1} = (I - G L_0) e_k - G L_1 e_{k-1}`,
    whose spectral radius (of the block companion) :func:`~workbench.lifted_criteria` computes without forming
    it; numpy's dense eigenvalues of the companion agree:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> law = wb.KimBien(gamma=1.0, lam=0.3, phi=0.2, theta=0.1).design(trial)
    >>> L0, L1 = law.lifted_matrices()
    >>> crit = wb.lifted_criteria(trial.G, L0, L1)
    >>> I, G = np.eye(50), trial.G
    >>> companion = np.block([[I - G @ L0, -G @ L1], [I, 0 * I]])
    >>> print(f"{crit.spectral_radius:.4f} {max(abs(np.linalg.eigvals(companion))):.4f}", crit.asymptotic)
    0.9048 0.9048 True
    """

    # Suzuki's criterion is for one-trial laws: filter_ leaves out the e_(k-1) term, so no learning_filter tag
    _tags = {"two_trial": True, "causal": True}

    def __init__(self, gamma: Gain, lam: Gain = 0.0, phi: Gain = 0.0, theta: Gain = 0.0,
                 time: Literal["discrete", "continuous"] = "discrete",
                 q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.gamma, self.lam, self.phi, self.theta, self.time = gamma, lam, phi, theta, time
        self.q_filter = q_filter
        check_q_filter(owner, q_filter)
        for name, v in (("gamma", gamma), ("lam", lam), ("phi", phi), ("theta", theta)):
            _check_gain(owner, name, v)
        if not isinstance(time, str):
            raise ArgumentTypeError(f"{owner}: time must be 'discrete' or 'continuous' (a str); got {type(time).__name__}")
        if time not in TIMES:
            raise ChoiceError(f"{owner}: time must be 'discrete' or 'continuous'; got {time!r}")

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """The lifted matrices' taps and filters; the plant needs relative degree one."""
        owner = type(self).__name__
        if lifted.r != 1:
            raise DimensionError(
                f"{owner}.design: the law needs CB nonsingular (relative degree 1); the plant"
                f" has relative degree {lifted.r}"
            )
        nu, ny, h = lifted.nu, lifted.ny, lifted.dt
        G = _gain(owner, "gamma", self.gamma, nu, ny)
        Lm, Pm, Tm = (_gain(owner, n, v, ny, ny) for n, v in
                      (("lam", self.lam), ("phi", self.phi), ("theta", self.theta)))
        eye = np.eye(ny)
        if self.time == "discrete":
            c0, c1 = eye, Lm + Pm
        else:
            c0, c1 = eye / h, Lm + Pm - eye / h
        self.taps_ = np.stack([G @ c0, G @ c1])
        self.taps_previous_ = np.stack([np.zeros((nu, ny)), -G @ Pm @ Tm])
        self.filter_ = fir_rows(self.taps_, lead=1, dt=h, name=f"{owner} L0")
        self.filter_previous_ = fir_rows(self.taps_previous_, lead=1, dt=h, name=f"{owner} L1")
        self._L: tuple[np.ndarray, np.ndarray] | None = None

    def lifted_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(L0, L1)`` of the module docstring."""
        lifted = self._check_designed("lifted_matrices")
        if self._L is None:
            N, S = lifted.N, shift_matrix(lifted.N)
            L0 = np.kron(np.eye(N), self.taps_[0]) + np.kron(S, self.taps_[1])
            L1 = np.kron(S, self.taps_previous_[1])
            self._L = (L0, L1)
        return self._L

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        du = apply_rows(self.filter_, e, 1)
        if e_prev is not None:
            du = du + apply_rows(self.filter_previous_, e_prev, 1)
        return du
