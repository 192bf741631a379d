r"""Gauss-Newton (nonlinear norm-optimal) ILC for a nonlinear sampled plant, linearised along each trial.

One trial of the plant :math:`x(t+1) = f(x(t), u(t))`, :math:`y(t) = C x(t)`, from :math:`x(0) = x_0`, is the
map :math:`u \mapsto y` (a :class:`NonlinearTrial`; outputs :math:`y(1..N)`, so :math:`u(i)` pairs with
:math:`y(i + 1)`, the lifted convention of :mod:`workbench.lifted` with relative degree one). Its Jacobian
at the trial's input is the lifted linear time-varying model

.. math:: \Delta x(t+1) = A_t \Delta x(t) + B_t \Delta u(t), \qquad
          A_t = \frac{\partial f}{\partial x}(x_t, u_t),\ B_t = \frac{\partial f}{\partial u}(x_t, u_t),

(casadi's Jacobians, one mapped call over the trial), and the next input is the norm-optimal step on it
(Amann, Owens and Rogers, 1996; the Newton-type ILC of Avrachenkov, 1998, with a step-size penalty),

.. math:: u_{k+1} = u_k + \arg\min_{\Delta u} \|e_k - G_k \Delta u\|_Q^2 + \|\Delta u\|_R^2,

solved on the sparse state-space formulation by the banded KKT system
(:func:`~workbench.convex.lifted_programme` with ``time_varying``), so no ``N x N`` matrix is formed.

The update needs the state trajectory of trial ``k`` to linearise. :meth:`GaussNewtonILC.update`
``(u, e)`` re-simulates the model at ``u`` (the trajectory of the model, exact when the model is the plant);
the extension :meth:`GaussNewtonILC.observe` ``(u, x)`` hands over the measured trajectory of the trial
instead (what :func:`workbench.simulation.learn_on_arm` does), so the linearisation follows the plant.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._validation import as_real_array, as_trial_signal, check_shape, positive_float
from ..convex import KKTCertificate
from ..exceptions import ArgumentError, ArgumentTypeError, DimensionError, OutOfRangeError, WorkbenchError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..nonlinear import NonlinearTrial, _jacobians  # NonlinearTrial moved to workbench.nonlinear; re-exported here
from .base import LearningOperator
from .registry import register

__all__ = ["GaussNewtonILC", "NonlinearTrial", "ServoArm"]


@runtime_checkable
class ServoArm(Protocol):
    """What :class:`GaussNewtonILC` needs of an arm: its sampled servo step (``TwoLinkArm.servo_step``)."""

    def servo_step(self, T: float, Kp: Any, Kv: Any) -> Any:
        """The casadi function ``(x, U) -> x_next`` of one period ``T`` of the servoed arm."""


@register
class GaussNewtonILC(LearningOperator):
    r"""Nonlinear norm-optimal ILC: Gauss-Newton on the trial map :math:`u \mapsto y` (module docstring).

    ``design(trial)`` takes a :class:`NonlinearTrial` (e.g. ``NonlinearTrial.arm(arm, T, Kp, Kv, N, x0)``);
    ``update(u, e)`` linearises along the trajectory of ``u`` (observed with :meth:`observe`, or simulated
    on the model) and returns the NOILC step on that linear time-varying model.

    Parameters
    ----------
    arm : ServoArm, optional
        The arm (``TwoLinkArm``) whose servo this law learns on, with ``T, Kp, Kv``: what
        :func:`~workbench.simulation.learn_on_arm` designs it on, and what :meth:`jacobians` uses before a
        design. All four or none.
    T : float, optional
        Sampling period (s) of the arm's servo.
    Kp, Kv : sequence of float, optional
        The servo's position and velocity gains per joint.
    Q : float or sequence of float
        Weight of the errors (per output; for the arm ``(q1, q2, w1, w2)``).
    R : float or sequence of float
        Weight of the change of the inputs (positive definite).
    q_filter : LearningFilter, QFilterSpec or python-control transfer function, optional
        The robustness filter: :math:`u_{k+1} = Q(u_k + \Delta u_k)`.

    Attributes
    ----------
    certificate_ : KKTCertificate
        Our KKT check of the last step's banded solve.
    """

    _tags = {"linear": False, "plant": "nonlinear", "causal": False}

    def __init__(self, arm: ServoArm | None = None, T: float | None = None, Kp: Sequence[float] | None = None,
                 Kv: Sequence[float] | None = None, Q: float | Sequence[float] | np.ndarray = (1.0, 1.0, 1e-4, 1e-4),
                 R: float | Sequence[float] | np.ndarray = 1e-8, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.arm, self.T, self.Kp, self.Kv, self.Q, self.R = arm, T, Kp, Kv, Q, R
        self.q_filter = q_filter
        check_q_filter(owner, q_filter)
        given = [v is not None for v in (arm, T, Kp, Kv)]
        if any(given) and not all(given):
            raise ArgumentError(f"{owner}: arm, T, Kp and Kv go together (all four or none); got"
                                f" {[n for n, g in zip(('arm', 'T', 'Kp', 'Kv'), given, strict=True) if g]}")
        if arm is not None:
            if not isinstance(arm, ServoArm):
                raise ArgumentTypeError(f"{owner}: arm must have servo_step(T, Kp, Kv) (a TwoLinkArm); got"
                                        f" {type(arm).__name__}")
            positive_float(owner, "T", T)
            for name, K in (("Kp", Kp), ("Kv", Kv)):
                if as_real_array(owner, name, K).ndim != 1:
                    raise DimensionError(f"{owner}: {name} must be one gain per joint; got {K!r}")
        for name, W in (("Q", Q), ("R", R)):
            w = as_real_array(owner, name, W)
            if w.ndim > 1:
                raise DimensionError(f"{owner}: {name} must be a scalar or one weight per channel; got shape {w.shape}")
            if np.any(w < 0) or (name == "R" and np.any(w <= 0)):
                raise OutOfRangeError(f"{owner}: {name} must be {'> 0' if name == 'R' else '>= 0'}; got {W!r}")

    # ------------------------------------------------------------------ the arm
    def arm_trial(self, N: int, x0: Any = None) -> NonlinearTrial:
        """The :class:`NonlinearTrial` of the constructor's arm over ``N`` samples from ``x0``."""
        if self.arm is None:
            raise ArgumentError(f"{type(self).__name__}.arm_trial: the law was built without an arm (arm, T, Kp, Kv)")
        return NonlinearTrial.arm(self.arm, float(self.T), self.Kp, self.Kv, N, x0)

    def jacobians(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A_t, B_t)`` along a trial: states ``X`` ``(N + 1, nx)``, inputs ``U`` ``(N, nu)`` (the designed
        trial's model, or before a design the constructor's arm)."""
        if self.is_designed and self.lifted_.N == np.asarray(U).shape[0]:
            return self.lifted_.jacobians(X, U)
        import casadi as ca

        if self.arm is None:
            raise ArgumentError(f"{type(self).__name__}.jacobians: design the law first, or build it with an arm")
        step = self.arm.servo_step(float(self.T), np.asarray(self.Kp, dtype=float), np.asarray(self.Kv, dtype=float))
        nx, nu = int(step.size1_in(0)), int(step.size1_in(1))
        x, u = ca.MX.sym("x", nx), ca.MX.sym("U", nu)
        xn = step(x, u)
        jac = ca.Function("step_jacobians", [x, u], [ca.jacobian(xn, x), ca.jacobian(xn, u)])
        N = np.asarray(U).shape[0]
        return _jacobians(jac.map(N), N, nx, nu, X, U)

    # ------------------------------------------------------------------ design and update
    def _design(self, lifted: Any, reference: np.ndarray | None) -> None:
        owner = f"{type(self).__name__}.design"
        if not isinstance(lifted, NonlinearTrial):
            raise ArgumentTypeError(f"{owner}: needs a NonlinearTrial (e.g. NonlinearTrial.arm(arm, T, Kp, Kv, N,"
                                    f" x0)); got {type(lifted).__name__}")
        from ..convex import block_weights

        self._Qb = block_weights(owner, "Q", self.Q, lifted.N, lifted.ny, definite=False)
        self._Rb = block_weights(owner, "R", self.R, lifted.N, lifted.nu, definite=True)
        self._observed: tuple[np.ndarray, np.ndarray] | None = None

    def observe(self, u: Any, x: Any) -> GaussNewtonILC:
        """Hand over the measured state trajectory ``x`` ``(N + 1, nx)`` of the trial run with ``u`` ``(N, nu)``:
        the next :meth:`update` with that ``u`` linearises along it instead of re-simulating the model."""
        trial = self._check_designed("observe")
        u = as_trial_signal(f"{type(self).__name__}.observe", "u", u, trial.N, trial.nu)
        x = as_real_array(f"{type(self).__name__}.observe", "x", x, ndim=2)
        check_shape(f"{type(self).__name__}.observe", "x", x, (trial.N + 1, trial.nx))
        self._observed = (u.copy(), x.copy())
        return self

    def _trajectory(self, u: np.ndarray) -> np.ndarray:
        if self._observed is not None and np.array_equal(self._observed[0], u):
            return self._observed[1]
        return self.lifted_.simulate(u)

    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray]) -> np.ndarray:
        """The NOILC step on the linearisation along the trial of ``u``; sets ``certificate_``."""
        from ..convex import BandedKKT, lifted_programme
        from ..lifted import lift, vec
        from ..plants import Plant

        trial = self.lifted_
        N = trial.N
        A, B = trial.jacobians(self._trajectory(u), u)
        # the lifted programme reads C, N and r from a lifted trial; A_t, B_t replace the plant's A, B
        lin = lift(Plant.from_ss(A[0], B[0], trial.C, dt=trial.dt), N)
        if lin.r != 1:
            raise WorkbenchError(f"{type(self).__name__}: the linearised plant has relative degree {lin.r} at the first"
                                 " sample (C B = 0), expected 1")
        qp = lifted_programme(lin, self._Qb, self._Rb, None, "sparse", lambda Y, E: [], time_varying=(A, B))
        sol = BandedKKT(qp).solve(vec(u), vec(e))
        self.certificate_: KKTCertificate = sol.certificate
        return u + qp.input_of(sol.z).reshape(N, trial.nu)

    # ------------------------------------------------------------------ the former interface
    def update_trial(self, U: np.ndarray, e_q: np.ndarray, e_w: np.ndarray, trial: Any) -> np.ndarray:
        """The arm's former four-argument update: ``U_{k+1}`` from the last trial (an ``ArmTrial``) and its angle
        and velocity errors; designs the law on the constructor's arm when it is not designed for this trial."""
        U = np.asarray(U, dtype=float)
        X = np.asarray(trial.x)
        if not self.is_designed or self.lifted_.N != U.shape[0]:
            self.design(self.arm_trial(U.shape[0], X[0]))
        self.observe(U, X)
        return self.update(U, np.column_stack([e_q, e_w]))
