r"""Learning on the nonlinear arm: Suzuki et al.'s per-joint learning laws, run trial by trial.

Each joint has its sampled servo (Fig. 3); the learning changes the servo command

.. math:: U_k(i) = K_P\, q_d(i) + K_V\, \omega_d(i) + v_k(i) \qquad \text{(eq. (18))},

and a per-joint operator maps the joint's error of trial ``k`` to ``U_{k+1} - U_k``. The
sampled servo has relative degree one, so :math:`U(i)` pairs with the error at sample
:math:`i + 1` (the lifted convention of :mod:`workbench.lifted`). The operators are designed on
linear single-joint models; the trials run on the nonlinear coupled arm
(:mod:`workbench.simulation.arm`), which is the point of Suzuki et al.'s section 5.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import ChoiceError, DimensionError, WorkbenchError
from ..filters import LearningFilter
from ..nonlinear import NonlinearTrial
from ..operators.base import LearningOperator
from ..operators.gauss_newton import GaussNewtonILC

# GaussNewtonILC moved to workbench.operators.gauss_newton (a registered LearningOperator) and NonlinearTrial to
# workbench.nonlinear (the user's own nonlinear plant, of which the arm is one instance); both re-exported here

__all__ = [
    "ArmLearningHistory", "ArmTask", "GaussNewtonILC", "JointLaw", "NonlinearTrial", "circle_task", "learn_on_arm",
]


@dataclass(frozen=True)
class ArmTask:
    """A desired joint trajectory at the samples ``i = 0..N``, and the end-effector path it traces."""

    T: float
    q_d: np.ndarray  # (N + 1, 2)
    w_d: np.ndarray  # (N + 1, 2)
    p_d: np.ndarray  # (N + 1, 2)

    @property
    def N(self) -> int:
        """Input samples per trial."""
        return self.q_d.shape[0] - 1

    @property
    def t(self) -> np.ndarray:
        """Sample times ``i T``, ``i = 0..N``."""
        return np.arange(self.N + 1) * self.T


def circle_task(arm, center, radius: float, duration: float, T: float, elbow: str = "down",
                velocity: str = "difference") -> ArmTask:
    r"""The circle of Suzuki et al.'s section 5, traced once, rest to rest.

    The angle along the circle follows the quintic :math:`\phi(t) = 2\pi (10 s^3 - 15 s^4 + 6 s^5)`,
    :math:`s = t / t_f`, from the point :math:`c + (r, 0)`, so the arm starts and ends at rest. Joint
    angles by inverse kinematics (branch ``elbow``); joint velocities by the backward difference
    :math:`\omega_d(i) = (q_d(i) - q_d(i-1)) / T` (``velocity="difference"``, as the paper makes
    them, section 5.2) or analytically by the chain rule (``"exact"``).
    """
    N = int(round(duration / T))
    if N < 2 or abs(N * T - duration) > 1e-9 * duration:
        raise DimensionError(f"circle_task: duration {duration} s is not a whole number (>= 2) of periods T = {T} s")
    t = np.arange(N + 1) * T
    s = t / duration
    phi = 2 * np.pi * (10 * s**3 - 15 * s**4 + 6 * s**5)
    dphi = 2 * np.pi * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    c = np.asarray(center, dtype=float)
    p = c + radius * np.column_stack([np.cos(phi), np.sin(phi)])
    q = np.unwrap(arm.inverse_kinematics(p, elbow=elbow), axis=0)
    if velocity == "difference":
        w = np.vstack([np.zeros((1, 2)), np.diff(q, axis=0) / T])
    elif velocity == "exact":
        pdot = radius * dphi[:, None] * np.column_stack([-np.sin(phi), np.cos(phi)])
        w = np.array([np.linalg.solve(_jacobian(arm, qi), vi) for qi, vi in zip(q, pdot, strict=True)])
    else:
        raise ChoiceError(f"circle_task: velocity must be 'difference' or 'exact'; got {velocity!r}")
    return ArmTask(T=T, q_d=q, w_d=w, p_d=p)


def _jacobian(arm, q: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """End-effector Jacobian by central differences of the forward kinematics."""
    cols = []
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        cols.append((arm.forward_kinematics(q + dq) - arm.forward_kinematics(q - dq)) / (2 * h))
    return np.column_stack(cols)


JointLaw = LearningFilter | LearningOperator | Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ArmLearningHistory:
    r"""What happened over the trials (``K`` trials run; ``diverged_at`` is the 0-based trial that
    diverged, or None).

    ``integral_error[k, j]`` is :math:`T \sum_i |q_{d,j}(i) - q_j(i)|`, the integral of the absolute
    position error of joint ``j`` (Fig. 6's axis for link 1); ``sup_error[k, j]`` its maximum.
    """

    integral_error: np.ndarray
    sup_error: np.ndarray
    paths: list[np.ndarray]
    U: list[np.ndarray]
    q_error_last: np.ndarray
    diverged_at: int | None
    outputs: str

    @property
    def link1_integral_error(self) -> np.ndarray:
        """Fig. 6's curve: the integral of the position error of link 1, per trial."""
        return self.integral_error[:, 0]


def _increment(law: JointLaw, U: np.ndarray, e: np.ndarray) -> np.ndarray:
    if isinstance(law, LearningFilter):
        return law.apply(e, shift=1)[:, 0]
    if isinstance(law, LearningOperator):
        return (law.update(U[:, None], e) - U[:, None])[:, 0]
    return np.asarray(law(U, e), dtype=float).reshape(-1)


def learn_on_arm(arm, task: ArmTask, Kp: Sequence[float], Kv: Sequence[float], laws: Sequence[JointLaw] | GaussNewtonILC,
                 outputs: str, n_trials: int, divergence: float = 1e3,
                 keep_paths: Sequence[int] = ()) -> ArmLearningHistory:
    """Run ``n_trials`` trials of the arm with one learning law per joint (or one coupled law: a
    :class:`~workbench.operators.gauss_newton.GaussNewtonILC`, designed here on the arm's
    :class:`~workbench.operators.gauss_newton.NonlinearTrial` unless it is designed for this trial length and
    given each trial's measured states by ``observe``; or any object whose ``update(U, e_q, e_w, trial)``
    returns the next command).

    ``outputs`` is ``"position"`` (each law sees its joint's angle error, ``(N, 1)``) or
    ``"position_velocity"`` (angle and velocity errors, ``(N, 2)``). The learning stops at the
    first trial whose integral error exceeds ``divergence`` times the first trial's (or whose
    simulation leaves the finite numbers): ``diverged_at`` names it. ``keep_paths`` lists the trials
    whose end-effector paths are kept, in order; the last finite trial's path is appended unless
    it is already kept (so ``paths[-1]`` is always the last finite trial's).
    """
    if outputs not in ("position", "position_velocity"):
        raise ChoiceError(f"learn_on_arm: outputs must be 'position' or 'position_velocity'; got {outputs!r}")
    # a coupled law: a LearningOperator on the nonlinear plant (GaussNewtonILC), or any object with the former
    # four-argument update(U, e_q, e_w, trial)
    nonlinear = isinstance(laws, LearningOperator) and laws.tags().plant == "nonlinear"
    coupled = nonlinear or (hasattr(laws, "update") and not isinstance(laws, LearningOperator | LearningFilter))
    if not coupled and len(laws) != 2:
        raise DimensionError(f"learn_on_arm: needs one law per joint (2), or one coupled law; got {len(laws)}")
    T, N = task.T, task.N
    Kp, Kv = np.asarray(Kp, dtype=float), np.asarray(Kv, dtype=float)
    U = Kp * task.q_d[:N] + Kv * task.w_d[:N]
    x0 = np.concatenate([task.q_d[0], np.zeros(4)])
    if nonlinear and (not laws.is_designed or laws.lifted_.N != N):
        # designed on the arm's trial: the law's own arm when it was built with one, else this one
        model = laws.arm_trial(N, x0) if getattr(laws, "arm", None) is not None else NonlinearTrial.arm(
            arm, T, Kp, Kv, N, x0)
        laws.design(model, np.column_stack([task.q_d[1:], task.w_d[1:]]))
    iae, sup, paths, Us = [], [], [], []
    diverged = None
    e_q = np.zeros((N, 2))
    last_path: np.ndarray | None = None
    last_kept = False
    for k in range(n_trials):
        try:
            trial = arm.simulate_trial(T, Kp, Kv, U, x0)
            q, w = np.asarray(trial.q), np.asarray(trial.w)
            finite = bool(np.all(np.isfinite(q)) and np.all(np.isfinite(w)))
        except WorkbenchError:
            finite = False
        if not finite:
            diverged = k
            break
        e_q = task.q_d[1:] - q[1:]
        e_w = task.w_d[1:] - w[1:]
        iae.append(T * np.abs(e_q).sum(axis=0))
        sup.append(np.abs(e_q).max(axis=0))
        last_path = np.asarray(trial.end_effector)
        last_kept = k in keep_paths
        if last_kept:
            paths.append(last_path)
        Us.append(U.copy())
        if k > 0 and np.any(iae[-1] > divergence * iae[0]):
            diverged = k
            break
        if nonlinear:  # linearised along the measured trajectory (GaussNewtonILC.observe)
            U = laws.observe(U, trial.x).update(U, np.column_stack([e_q, e_w]))
            continue
        if coupled:
            U = laws.update(U, e_q, e_w, trial)
            continue
        U = U.copy()
        for j, law in enumerate(laws):
            e = e_q[:, [j]] if outputs == "position" else np.column_stack([e_q[:, j], e_w[:, j]])
            U[:, j] = U[:, j] + _increment(law, U[:, j], e)
    if last_path is not None and not last_kept:
        paths.append(last_path)
    return ArmLearningHistory(
        integral_error=np.array(iae).reshape(-1, 2), sup_error=np.array(sup).reshape(-1, 2), paths=paths, U=Us, q_error_last=e_q,
        diverged_at=diverged, outputs=outputs,
    )
