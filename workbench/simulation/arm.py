r"""Suzuki's planar two-link arm, each joint driven through a gear by a DC motor with inductance.

Source: Suzuki et al., section 5 (the 2-d.o.f. arm of Fig. 5 tracking a circle of centre
(0.2, 0.2) m and radius 0.1 m), Table 1 (links) and Table 2 (motors; ``Jm`` corrected to 4.61e-5
and 2.65e-5, see ``shared/papers/README.md``).

Link :math:`j` has mass :math:`m_j`, inertia :math:`I_j` about its centre of gravity, length
:math:`l_j` and centre of gravity at :math:`k_j` from its joint. Joint angles :math:`q_1` (link 1
from the x axis) and :math:`q_2` (link 2 relative to link 1). Lagrange's equations give

.. math::

    M(q) = \begin{bmatrix} \alpha + 2\beta\cos q_2 & \delta + \beta\cos q_2 \\
                           \delta + \beta\cos q_2 & \delta \end{bmatrix}, \quad
    \alpha = m_1 k_1^2 + I_1 + m_2 (l_1^2 + k_2^2) + I_2, \ \beta = m_2 l_1 k_2, \ \delta = m_2 k_2^2 + I_2,

    C(q, \dot q)\dot q = \beta \sin q_2 \begin{bmatrix} -2\dot q_1\dot q_2 - \dot q_2^2 \\ \dot q_1^2 \end{bmatrix}, \quad
    g(q) = g_0 \begin{bmatrix} (m_1 k_1 + m_2 l_1)\cos q_1 + m_2 k_2 \cos(q_1 + q_2) \\ m_2 k_2 \cos(q_1 + q_2) \end{bmatrix}

(:math:`g_0` the gravity constant along :math:`-y`; the default ``gravity = 0.0`` is a horizontal
plane). Each motor (rotor inertia :math:`J_m`, damping :math:`D_m`, constants :math:`K_E, K_T`,
armature :math:`R_a, L_a`, gear ratio :math:`N`; motor angle :math:`N q`) adds diagonal terms:

.. math::

    (M(q) + N^2 J_m)\,\ddot q + C(q, \dot q)\,\dot q + N^2 D_m\,\dot q + g(q) = N K_T\, i, \qquad
    L_a \frac{di}{dt} = v - R_a i - K_E N \dot q.

The state is :math:`x = (q_1, q_2, \omega_1, \omega_2, i_1, i_2)`, :math:`\omega = \dot q`. Each
joint runs Suzuki's sampled servo of Fig. 3: the voltage held over a period is
:math:`v(i) = U(i) - K_P q(i) - K_V \omega(i)`, with the servo command
:math:`U = K_P q_d + K_V \dot q_d + v_{\text{learned}}` (eq. (18)). Dividing the joint equation by
:math:`N^2` gives the single-joint model of :mod:`workbench.servo` with
:math:`J = M_{jj}(q)/N^2 + J_m` (:meth:`TwoLinkArm.reflected_inertia`).

A trial (:meth:`TwoLinkArm.simulate_trial`) integrates the servoed arm by classical RK4 with the voltage held
over each period. With a C compiler it runs as C (:meth:`TwoLinkArm.compiled_trial`: casadi generates the
sub-step, a C loop the periods; about ten times faster than casadi's virtual machine and as fast as a
hand-written C loop, ``benchmarks/arm.py``), otherwise through casadi's ``mapaccum``
(:meth:`TwoLinkArm.trial_function`); the two agree to round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from .._validation import as_real_array, check_shape, first_non_finite, positive_float, positive_int
from ..exceptions import (  # noqa: F401 - ArmDivergenceError, UnreachableError re-exported
    ArgumentError,
    ArmDivergenceError,
    ChoiceError,
    DimensionError,
    OutOfRangeError,
    UnreachableError,
    WorkbenchError,
)
from ..nonlinear import CompiledRK4Trial, NonlinearPlant
from ..plants import Plant
from ..servo import SUZUKI_WN, SUZUKI_ZETA, DCMotorJoint, servo, suzuki_gains

MAX_SUBSTEP = 0.25e-3  # s: default RK4 sub-step bound (electrical time constant La/Ra is about 0.6 ms)


@dataclass(frozen=True)
class Link:
    """One link (Table 1): mass (kg), inertia about its centre of gravity (kg m^2), length and cog distance (m)."""

    mass: float
    inertia: float
    length: float
    cog: float

    def __post_init__(self) -> None:
        for name in ("mass", "length"):
            positive_float("Link", name, getattr(self, name))
        for name in ("inertia", "cog"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating, np.integer)) and np.isfinite(value) and value >= 0):
                raise DimensionError(f"Link: {name} must be a finite number >= 0; got {value!r}")


@dataclass(frozen=True)
class ArmParameters:
    """The two links and the gravity constant (m/s^2 along -y; default 0.0: the arm moves in a horizontal plane)."""

    links: tuple[Link, Link]
    gravity: float = 0.0

    def __post_init__(self) -> None:
        if len(self.links) != 2 or not all(isinstance(link, Link) for link in self.links):
            raise DimensionError(f"ArmParameters: links must be a tuple of 2 Link; got {self.links!r}"[:200])
        if not np.isfinite(self.gravity):
            raise DimensionError(f"ArmParameters: gravity must be finite; got {self.gravity}")
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "gravity", float(self.gravity))

    @classmethod
    def table1(cls, gravity: float = 0.0) -> ArmParameters:
        """Suzuki et al., Table 1."""
        return cls((Link(9.5, 4.30e-2, 0.25, 0.20), Link(5.0, 6.10e-3, 0.18, 0.14)), gravity)

    def coefficients(self) -> tuple[float, float, float]:
        r"""``(alpha, beta, delta)`` of :math:`M(q)` (module docstring)."""
        (m1, I1, l1, k1), (m2, I2, _, k2) = ((lk.mass, lk.inertia, lk.length, lk.cog) for lk in self.links)
        return m1 * k1**2 + I1 + m2 * (l1**2 + k2**2) + I2, m2 * l1 * k2, m2 * k2**2 + I2


@dataclass(frozen=True, eq=False)
class ArmTrial:
    """One simulated trial.

    Attributes
    ----------
    t : ndarray ``(N+1,)``   sample times ``i T``.
    x : ndarray ``(N+1, 6)`` states ``(q1, q2, w1, w2, i1, i2)`` at the samples (``x[0] = x0``).
    U : ndarray ``(N, 2)``   servo commands applied.
    v : ndarray ``(N, 2)``   motor voltages held over each period, ``U - Kp q - Kv w``.
    end_effector : ndarray ``(N+1, 2)``  tip position (m).
    """

    t: np.ndarray
    x: np.ndarray
    U: np.ndarray
    v: np.ndarray
    end_effector: np.ndarray

    @property
    def q(self) -> np.ndarray:
        """Joint angles ``(N+1, 2)`` (a view of ``x``)."""
        return self.x[:, 0:2]

    @property
    def w(self) -> np.ndarray:
        """Joint velocities ``(N+1, 2)`` (a view of ``x``)."""
        return self.x[:, 2:4]

    @property
    def i(self) -> np.ndarray:
        """Armature currents ``(N+1, 2)`` (a view of ``x``)."""
        return self.x[:, 4:6]


@dataclass(frozen=True)
class _MotorArrays:
    """The motor constants the arm uses, one entry per joint (``inertia_factor`` is not used)."""

    Jm: np.ndarray
    Dm: np.ndarray
    KE: np.ndarray
    KT: np.ndarray
    Ra: np.ndarray
    La: np.ndarray
    N: np.ndarray

    @classmethod
    def from_motors(cls, motors) -> _MotorArrays:
        return cls(*(np.array([float(getattr(m, k)) for m in motors]) for k in ("Jm", "Dm", "KE", "KT", "Ra", "La", "N")))


def arm_ode(params: ArmParameters, Jm, Dm, KE, KT, Ra, La, N) -> ca.Function:
    """The casadi SX Function ``(x[6], v[2]) -> xdot[6]`` of the module equations, motor constants per joint.

    Unlike :class:`DCMotorJoint` it accepts zero damping and resistance (lossless checks); ``La > 0``.
    """
    Jm, Dm, KE, KT, Ra, La, N = (np.broadcast_to(np.asarray(a, float), (2,)) for a in (Jm, Dm, KE, KT, Ra, La, N))
    if np.any(La <= 0):
        raise DimensionError(f"arm_ode: La must be > 0 for both motors; got {La}")
    alpha, beta, delta = params.coefficients()
    (m1, _, l1, k1), (m2, _, _, k2) = ((lk.mass, lk.inertia, lk.length, lk.cog) for lk in params.links)
    g0 = params.gravity
    x, v = ca.SX.sym("x", 6), ca.SX.sym("v", 2)
    q1, q2, w1, w2, i1, i2 = (x[k] for k in range(6))
    c2, s2 = ca.cos(q2), ca.sin(q2)
    # link inertia plus the reflected rotor inertia N^2 Jm on the diagonal
    a11 = alpha + 2 * beta * c2 + N[0] ** 2 * Jm[0]
    a12 = delta + beta * c2
    a22 = delta + N[1] ** 2 * Jm[1]
    h = beta * s2
    tau1 = N[0] * KT[0] * i1 - N[0] ** 2 * Dm[0] * w1 + h * (2 * w1 * w2 + w2**2)
    tau2 = N[1] * KT[1] * i2 - N[1] ** 2 * Dm[1] * w2 - h * w1**2
    if g0 != 0.0:
        c12 = ca.cos(q1 + q2)
        tau1 -= g0 * ((m1 * k1 + m2 * l1) * ca.cos(q1) + m2 * k2 * c12)
        tau2 -= g0 * m2 * k2 * c12
    det = a11 * a22 - a12**2
    dw1 = (a22 * tau1 - a12 * tau2) / det
    dw2 = (a11 * tau2 - a12 * tau1) / det
    di1 = (v[0] - Ra[0] * i1 - KE[0] * N[0] * w1) / La[0]
    di2 = (v[1] - Ra[1] * i2 - KE[1] * N[1] * w2) / La[1]
    return ca.Function("arm_ode", [x, v], [ca.vertcat(w1, w2, dw1, dw2, di1, di2)], ["x", "v"], ["xdot"])


def _gains(owner: str, name: str, K) -> np.ndarray:
    arr = as_real_array(owner, name, K)
    if arr.ndim == 0:
        arr = np.full(2, float(arr))
    check_shape(owner, name, arr, (2,))
    return arr


class TwoLinkArm:
    """Suzuki's two-link arm with DC-motor joints (module docstring for the equations).

    Parameters
    ----------
    params : ArmParameters
        Links and gravity (default gravity 0.0: a horizontal plane).
    motors : tuple of two DCMotorJoint
        Only ``Jm, Dm, KE, KT, Ra, La, N`` are used; ``inertia_factor`` belongs to the single-joint
        model. ``La > 0`` is required.
    """

    def __init__(self, params: ArmParameters, motors: tuple[DCMotorJoint, DCMotorJoint]):
        if not isinstance(params, ArmParameters):
            raise DimensionError(f"TwoLinkArm: params must be ArmParameters; got {type(params).__name__}")
        motors = tuple(motors)
        if len(motors) != 2 or not all(isinstance(m, DCMotorJoint) for m in motors):
            raise DimensionError("TwoLinkArm: motors must be a tuple of 2 DCMotorJoint")
        if any(m.La <= 0 for m in motors):
            raise DimensionError(f"TwoLinkArm: the motors need La > 0; got {[m.La for m in motors]}")
        self.params = params
        self.motors: tuple[DCMotorJoint, DCMotorJoint] = motors  # type: ignore[assignment]
        self._setup(_MotorArrays.from_motors(motors))

    def _setup(self, k: _MotorArrays) -> None:
        self._k = k
        self.ode: ca.Function = arm_ode(self.params, k.Jm, k.Dm, k.KE, k.KT, k.Ra, k.La, k.N)
        self._steps: dict[tuple, ca.Function] = {}
        self._trials: dict[tuple, ca.Function] = {}
        self._compiled: dict[tuple, CompiledRK4Trial | None] = {}
        self._linearisations: dict[ca.Function, ca.Function] = {}
        self._cache: dict[str, NonlinearPlant] = {}

    @classmethod
    def suzuki(cls, gravity: float = 0.0) -> TwoLinkArm:
        """Table 1 links and Table 2 motors (``Jm`` corrected: 4.61e-5 and 2.65e-5)."""
        motors = (
            DCMotorJoint(Jm=4.61e-5, Dm=3.84e-3, KE=0.188, KT=0.188, Ra=10.0, La=6.3e-3, N=80.0),
            DCMotorJoint(Jm=2.65e-5, Dm=1.39e-3, KE=0.153, KT=0.153, Ra=17.0, La=10.0e-3, N=60.0),
        )
        return cls(ArmParameters.table1(gravity), motors)

    def without_losses(self) -> TwoLinkArm:
        """A copy whose ODE has ``Dm = Ra = 0`` (energy checks: with ``KE = KT`` and ``v = 0`` energy is conserved).

        ``motors`` (hence :meth:`linearise`) keeps the original constants: :class:`DCMotorJoint` needs them positive.
        """
        arm = object.__new__(TwoLinkArm)
        arm.params, arm.motors = self.params, self.motors
        arm._setup(replace(self._k, Dm=np.zeros(2), Ra=np.zeros(2)))
        return arm

    def __repr__(self) -> str:
        return f"TwoLinkArm(gravity={self.params.gravity}, N={self._k.N.tolist()})"

    # ------------------------------------------------------------------ model
    def inertia(self, q) -> np.ndarray:
        """The links' inertia matrix :math:`M(q)` ``(2, 2)`` (no motor terms)."""
        q = _vector("TwoLinkArm.inertia", "q", q, 2)
        alpha, beta, delta = self.params.coefficients()
        c2 = math.cos(q[1])
        return np.array([[alpha + 2 * beta * c2, delta + beta * c2], [delta + beta * c2, delta]])

    def bias_torques(self, q, qd) -> np.ndarray:
        r"""The links' bias torques :math:`h(q, \dot q) = C(q, \dot q)\dot q + g(q)` (module docstring).

        .. math::

            h = \beta \sin q_2 \begin{bmatrix} -2\dot q_1\dot q_2 - \dot q_2^2 \\ \dot q_1^2 \end{bmatrix}
              + g_0 \begin{bmatrix} (m_1 k_1 + m_2 l_1)\cos q_1 + m_2 k_2 \cos(q_1 + q_2) \\
                                     m_2 k_2 \cos(q_1 + q_2) \end{bmatrix}

        (Coriolis and centrifugal, then gravity; Lagrange's equations of the two links, no motor terms).
        ``q``, ``qd`` ``(2,)`` or ``(n, 2)``; returns the same shape (N m).
        """
        q, qd = _joint_arrays("TwoLinkArm.bias_torques", q=q, qd=qd)
        _, beta, _ = self.params.coefficients()
        (m1, _, l1, k1), (m2, _, _, k2) = ((lk.mass, lk.inertia, lk.length, lk.cog) for lk in self.params.links)
        s2 = np.sin(q[..., 1])
        c1, c12 = np.cos(q[..., 0]), np.cos(q[..., 0] + q[..., 1])
        w1, w2 = qd[..., 0], qd[..., 1]
        g0 = self.params.gravity
        h1 = beta * s2 * (-2.0 * w1 * w2 - w2**2) + g0 * ((m1 * k1 + m2 * l1) * c1 + m2 * k2 * c12)
        h2 = beta * s2 * w1**2 + g0 * m2 * k2 * c12
        return np.stack([h1, h2], axis=-1)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        r"""The link torques :math:`\tau = M(q)\ddot q + h(q, \dot q)` that produce ``qdd`` at ``(q, qd)``.

        The links alone (:meth:`inertia`, :meth:`bias_torques`); the joint torque the motor must deliver
        through its gear adds :math:`N^2 (J_m \ddot q + D_m \dot q)`, i.e. :math:`\tau + N^2 J_m \ddot q +
        N^2 D_m \dot q = N K_T i` (module docstring). Arguments ``(2,)`` or ``(n, 2)``; returns that shape.
        """
        q, qd, qdd = _joint_arrays("TwoLinkArm.inverse_dynamics", q=q, qd=qd, qdd=qdd)
        alpha, beta, delta = self.params.coefficients()
        c2 = np.cos(q[..., 1])
        m11, m12 = alpha + 2.0 * beta * c2, delta + beta * c2
        a1, a2 = qdd[..., 0], qdd[..., 1]
        return np.stack([m11 * a1 + m12 * a2, m12 * a1 + delta * a2], axis=-1) + self.bias_torques(q, qd)

    def reflected_inertia(self, q) -> np.ndarray:
        """``diag(M(q)) / N^2 + Jm`` ``(2,)``: each joint's inertia at the motor shaft with the other joint locked."""
        return np.diag(self.inertia(q)) / self._k.N**2 + self._k.Jm

    def energy(self, x) -> float | np.ndarray:
        r"""Stored energy: link kinetic :math:`\tfrac12 \omega^T M \omega`, rotors :math:`\tfrac12 J_m (N\omega)^2`,
        magnetic :math:`\tfrac12 L_a i^2` and, with gravity, potential. ``x`` ``(6,)`` or ``(n, 6)``."""
        x = as_real_array("TwoLinkArm.energy", "x", x)
        if x.shape[-1:] != (6,) or x.ndim > 2:
            raise DimensionError(f"TwoLinkArm.energy: x must have shape (6,) or (n, 6); got {x.shape}")
        X = np.atleast_2d(x)
        q1, q2, w1, w2, i1, i2 = X.T
        alpha, beta, delta = self.params.coefficients()
        c2 = np.cos(q2)
        kin = 0.5 * ((alpha + 2 * beta * c2) * w1**2 + 2 * (delta + beta * c2) * w1 * w2 + delta * w2**2)
        k = self._k
        rotor = 0.5 * (k.Jm[0] * (k.N[0] * w1) ** 2 + k.Jm[1] * (k.N[1] * w2) ** 2)
        magnetic = 0.5 * (k.La[0] * i1**2 + k.La[1] * i2**2)
        (m1, _, l1, k1), (m2, _, _, k2) = ((lk.mass, lk.inertia, lk.length, lk.cog) for lk in self.params.links)
        potential = self.params.gravity * ((m1 * k1 + m2 * l1) * np.sin(q1) + m2 * k2 * np.sin(q1 + q2))
        E = kin + rotor + magnetic + potential
        return float(E[0]) if x.ndim == 1 else E

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(self, q) -> np.ndarray:
        """End-effector position ``(..., 2)`` for joint angles ``q`` ``(..., 2)``."""
        q = as_real_array("TwoLinkArm.forward_kinematics", "q", q)
        if q.shape[-1:] != (2,):
            raise DimensionError(f"TwoLinkArm.forward_kinematics: q must have shape (..., 2); got {q.shape}")
        l1, l2 = (lk.length for lk in self.params.links)
        q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
        return np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)], axis=-1)

    def inverse_kinematics(self, p, elbow: str = "down") -> np.ndarray:
        """Joint angles ``(..., 2)`` reaching the points ``p`` ``(..., 2)``.

        ``elbow="down"`` takes ``q2`` in ``[0, pi]`` (the elbow to the right of the line from the base to the
        tip), ``"up"`` takes ``q2`` in ``[-pi, 0]``. Raises ``UnreachableError`` for a point outside the
        annulus ``|l1 - l2| <= |p| <= l1 + l2``.
        """
        owner = "TwoLinkArm.inverse_kinematics"
        if elbow not in ("down", "up"):
            raise ChoiceError(f"{owner}: elbow must be 'down' or 'up'; got {elbow!r}")
        p = as_real_array(owner, "p", p)
        if p.shape[-1:] != (2,):
            raise DimensionError(f"{owner}: p must have shape (..., 2); got {p.shape}")
        l1, l2 = (lk.length for lk in self.params.links)
        x, y = p[..., 0], p[..., 1]
        c2 = (x**2 + y**2 - l1**2 - l2**2) / (2 * l1 * l2)
        tol = 1e-12
        bad = np.abs(c2) > 1 + tol
        if np.any(bad):
            k = int(np.argmax(bad.ravel()))
            idx = tuple(int(j) for j in np.unravel_index(k, bad.shape))
            pt = p.reshape(-1, 2)[k]
            raise UnreachableError(
                f"{owner}: point {pt.tolist()} at index {idx} is unreachable: its distance {np.hypot(*pt):.6g} m is "
                f"outside [{abs(l1 - l2):.6g}, {l1 + l2:.6g}] m ({int(bad.sum())} unreachable points in all)"
            )
        q2 = np.arccos(np.clip(c2, -1.0, 1.0))
        if elbow == "up":
            q2 = -q2
        q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        return np.stack([q1, q2], axis=-1)

    # ------------------------------------------------------------------ sampled servo
    def default_substeps(self, T: float) -> int:
        """Sub-steps per period so that the RK4 sub-step is at most 0.25 ms."""
        return max(1, math.ceil(positive_float("TwoLinkArm", "T", T) / MAX_SUBSTEP - 1e-9))

    def plant(self) -> NonlinearPlant:
        r"""The arm as a continuous :class:`~workbench.nonlinear.NonlinearPlant`: :math:`\dot x = f(x, v)` the
        module equations (:attr:`ode`, the motor voltages ``v`` as inputs), :math:`y = (q_1, q_2, \omega_1, \omega_2)`."""
        if "plant" not in self._cache:
            C = np.hstack([np.eye(4), np.zeros((4, 2))])
            self._cache["plant"] = NonlinearPlant(self.ode, C, nx=6, nu=2, name="two-link arm")
        return self._cache["plant"]

    def servo_plant(self, T: float, Kp, Kv, substeps: int | None = None) -> NonlinearPlant:
        r"""The servoed arm as a sampled :class:`~workbench.nonlinear.NonlinearPlant` (Suzuki et al., Fig. 3, eq. (18)):
        :meth:`plant` sampled with the voltage held (RK4, ``substeps`` sub-steps, default :meth:`default_substeps`),
        under the sampled servo :math:`v(i) = U(i) - K_P q(i) - K_V \omega(i)`; its input is the servo command ``U``."""
        owner = "TwoLinkArm.servo_plant"
        T = positive_float(owner, "T", T)
        Kp, Kv = _gains(owner, "Kp", Kp), _gains(owner, "Kv", Kv)
        n = self.default_substeps(T) if substeps is None else positive_int(owner, "substeps", substeps)
        K = self._servo_gain_matrix(Kp, Kv)
        return self.plant().discretize(T, substeps=n).with_state_feedback(K, name="servoed two-link arm")

    def servo_step(self, T: float, Kp, Kv, substeps: int | None = None) -> ca.Function:
        """``(x[6], U[2]) -> x_next[6]``: one period ``T`` of the Fig. 3 servo on both joints.

        The voltage ``v = U - Kp q(i) - Kv w(i)`` is held over the period (ZOH); fixed-step RK4 with
        ``substeps`` sub-steps (default :meth:`default_substeps`). Built once per arguments and cached:
        the step of :meth:`servo_plant`, ``plant().discretize(T, substeps).with_state_feedback(K)``.
        """
        T, Kp, Kv, n = self._servo_arguments("TwoLinkArm.servo_step", T, Kp, Kv, substeps)
        key = (T, tuple(Kp), tuple(Kv), n)
        if key not in self._steps:  # the generic path: the arm's plant, sampled, under the sampled servo
            self._steps[key] = self.servo_plant(T, Kp, Kv, n).step
        return self._steps[key]

    def _servo_arguments(self, owner: str, T: float, Kp, Kv, substeps: int | None
                         ) -> tuple[float, np.ndarray, np.ndarray, int]:
        """``(T, Kp, Kv, n)`` checked; sub-steps too coarse for the electrical poles are refused."""
        T = positive_float(owner, "T", T)
        Kp, Kv = _gains(owner, "Kp", Kp), _gains(owner, "Kv", Kv)
        n = self.default_substeps(T) if substeps is None else positive_int(owner, "substeps", substeps)
        fastest = max(m.Ra / m.La for m in self.motors)  # the electrical poles, about -1600 1/s
        if (T / n) * fastest > 2.0:  # RK4's real stability limit is 2.785; keep a margin for accuracy
            raise OutOfRangeError(
                f"{owner}: {n} sub-steps of {T / n * 1e3:.3g} ms are too coarse for the electrical time constant"
                f" {1e3 / fastest:.3g} ms (RK4 needs h |lambda| < 2.785; use >= {int(np.ceil(T * fastest / 2.0))})"
            )
        return T, Kp, Kv, n

    @staticmethod
    def _servo_gain_matrix(Kp: np.ndarray, Kv: np.ndarray) -> np.ndarray:
        """``K`` ``(2, 6)`` of the sampled servo ``v = U - K x``: ``Kp`` on the angles, ``Kv`` on the velocities."""
        K = np.zeros((2, 6))
        K[[0, 1], [0, 1]] = Kp
        K[[0, 1], [2, 3]] = Kv
        return K

    def compiled_trial(self, T: float, Kp, Kv, substeps: int | None = None) -> CompiledRK4Trial | None:
        """The trial of :meth:`servo_step` compiled to C (:class:`~workbench.nonlinear.CompiledRK4Trial`), or None.

        The same RK4 scheme and servo, operation for operation (the states agree with :meth:`trial_function`
        to round-off; bit for bit with gcc here); one library per arm (its ODE constants), compiled on first
        use and kept on disk. None, with a one-line notice, when there is no C compiler, ``WORKBENCH_NO_JIT``
        is set or compilation fails: :meth:`simulate_trial` then runs :meth:`trial_function`.
        """
        T, Kp, Kv, n = self._servo_arguments("TwoLinkArm.compiled_trial", T, Kp, Kv, substeps)
        key = (T, tuple(Kp), tuple(Kv), n)
        if key not in self._compiled:
            self._compiled[key] = CompiledRK4Trial.build(
                self.ode, self._servo_gain_matrix(Kp, Kv), T, n, what="two-link arm trial in C",
                fallback="casadi's mapaccum")
        return self._compiled[key]

    def trial_function(self, T: float, Kp, Kv, N: int, substeps: int | None = None) -> ca.Function:
        """``(x0[6], U[2, N]) -> X[6, N]``: :meth:`servo_step` over ``N`` periods as one ``mapaccum`` (cached)."""
        owner = "TwoLinkArm.trial_function"
        N = positive_int(owner, "N", N)
        step = self.servo_step(T, Kp, Kv, substeps)
        key = (step, N)
        if key not in self._trials:
            self._trials[key] = step.mapaccum("arm_trial", N)
        return self._trials[key]

    def simulate_trial(self, T: float, Kp, Kv, U, x0=None, substeps: int | None = None,
                       compiled: bool = True) -> ArmTrial:
        """Run one trial of the servo command ``U`` ``(N, 2)`` from ``x0`` ``(6,)`` (default: zeros).

        One call of :meth:`compiled_trial` (C) when a C compiler is present and ``compiled`` is True, else
        of :meth:`trial_function` (casadi's virtual machine); both run the same arithmetic. Raises
        ``ArmDivergenceError`` naming the first sample whose state is not finite.
        """
        owner = "TwoLinkArm.simulate_trial"
        Kp, Kv = _gains(owner, "Kp", Kp), _gains(owner, "Kv", Kv)
        U = as_real_array(owner, "U", U)
        check_shape(owner, "U", U, (None, 2))
        N = U.shape[0]
        x0 = np.zeros(6) if x0 is None else as_real_array(owner, "x0", x0).ravel()
        check_shape(owner, "x0", x0, (6,))
        C = self.compiled_trial(T, Kp, Kv, substeps) if compiled else None
        if C is not None:
            X = C(x0, U)
        else:
            F = self.trial_function(T, Kp, Kv, N, substeps)
            X = np.vstack([x0, np.asarray(F(x0, U.T)).T])
        T = float(T)
        t = T * np.arange(N + 1)
        k = first_non_finite(X)
        if k is not None:
            raise ArmDivergenceError(
                f"{owner}: the state is not finite from sample {k} (t = {t[k]:.6g} s) of {N}; last finite state "
                f"{X[k - 1].tolist()} (Kp={Kp.tolist()}, Kv={Kv.tolist()}, T={T})",
                sample=k, time=float(t[k]),
            )
        v = U - Kp * X[:-1, 0:2] - Kv * X[:-1, 2:4]
        for a in (t, X, U, v):
            a.setflags(write=False)
        ee = self.forward_kinematics(X[:, 0:2])
        ee.setflags(write=False)
        return ArmTrial(t=t, x=X, U=U, v=v, end_effector=ee)

    # ------------------------------------------------------------------ linear models
    def joint_motor(self, j: int, q) -> DCMotorJoint:
        """Motor ``j`` with ``inertia_factor`` set so that its ``J`` is the reflected inertia at ``q``."""
        J = self.reflected_inertia(q)[j]
        return self.motors[j].with_(inertia_factor=float(J / self.motors[j].Jm))

    def linearise(self, q, T: float, Kp, Kv) -> list[Plant]:
        """The sampled single-joint servos at configuration ``q`` (outputs angle, velocity), one per joint.

        Each is ``servo(motor.with_(inertia_factor=J/Jm).plant().discretize(T), Kp[j], Kv[j])`` with
        ``J = reflected_inertia(q)[j]``: a LOCKED-JOINT approximation (Suzuki's single-joint model), not
        the arm's linearisation. The off-diagonal inertia is of the size of ``M22`` for this arm, so
        the coupling it ignores changes the joint models by 0.1-10% and learning criteria computed on
        them by much more (0.71 here against 1.34 on the coupled linearisation for joint 2 at 12 ms);
        :meth:`linearise_coupled` gives the exact linearisation of :meth:`servo_step`.
        """
        owner = "TwoLinkArm.linearise"
        q = _vector(owner, "q", q, 2)
        Kp, Kv = _gains(owner, "Kp", Kp), _gains(owner, "Kv", Kv)
        return [
            servo(self.joint_motor(j, q).plant(name=f"arm joint {j + 1}").discretize(T), Kp[j], Kv[j])
            for j in range(2)
        ]

    def linearise_coupled(self, q, T: float, Kp, Kv) -> list[Plant]:
        r"""The exact linearisation of :meth:`servo_step` at rest at ``q`` (casadi Jacobians), per joint.

        At rest (``w = 0``, ``i = 0``, no gravity) with ``U = K_P q`` the arm is at equilibrium;
        :math:`\delta x_{i+1} = A \delta x_i + B \delta U_i` couples both joints. Joint ``j``'s plant is
        the channel from :math:`U_j` to :math:`(q_j, w_j)` with the other command held: 6 states,
        coupling included (the single-joint view a per-joint learning law sees).
        """
        owner = "TwoLinkArm.linearise_coupled"
        q = _vector(owner, "q", q, 2)
        Kp, Kv = _gains(owner, "Kp", Kp), _gains(owner, "Kv", Kv)
        if self.params.gravity:
            raise ArgumentError(f"{owner}: with gravity, rest at q is not an equilibrium of the servo (U = Kp q)")
        step = self.servo_step(T, Kp, Kv)
        if step not in self._linearisations:  # built once per step: one per configuration cost seconds in a study
            x = ca.SX.sym("x", 6)
            u = ca.SX.sym("U", 2)
            self._linearisations[step] = ca.Function(
                "step_linearisation", [x, u], [ca.jacobian(step(x, u), x), ca.jacobian(step(x, u), u)])
        jac = self._linearisations[step]
        x0 = np.concatenate([q, np.zeros(4)])
        A, B = (np.asarray(m) for m in jac(x0, Kp * q))
        out = []
        for j in range(2):
            C = np.zeros((2, 6))
            C[0, j] = C[1, 2 + j] = 1.0
            out.append(Plant.from_ss(A, B[:, [j]], C, dt=T, name=f"arm joint {j + 1} (coupled)"))
        return out

    def design_gains(self, T: float, wn: float = SUZUKI_WN, zeta: float = SUZUKI_ZETA) -> tuple[np.ndarray, np.ndarray]:
        """``(Kp, Kv)`` per joint by Suzuki's gain rule, :func:`workbench.servo.suzuki_gains`: the sampled
        closed loop of each motor alone (no inductance, ``J = Jm``) at ``exp(s T)`` of the roots of
        ``s^2 + 2 zeta wn s + wn^2``."""
        gains = [suzuki_gains(m, T, wn, zeta) for m in self.motors]
        return np.array([g[0] for g in gains]), np.array([g[1] for g in gains])


def _joint_arrays(owner: str, **arrays) -> list[np.ndarray]:
    """Joint quantities of shape ``(2,)`` or ``(n, 2)``, all of the same shape, finite."""
    out = [as_real_array(owner, name, value) for name, value in arrays.items()]
    for name, arr in zip(arrays, out, strict=True):
        if arr.ndim not in (1, 2) or arr.shape[-1] != 2:
            raise DimensionError(f"{owner}: {name} must have shape (2,) or (n, 2); got {arr.shape}")
    shapes = {name: arr.shape for name, arr in zip(arrays, out, strict=True)}
    if len(set(shapes.values())) > 1:
        raise DimensionError(f"{owner}: the arguments must have the same shape; got {shapes}")
    return out


def _vector(owner: str, name: str, value, n: int) -> np.ndarray:
    arr = as_real_array(owner, name, value)
    check_shape(owner, name, arr, (n,))
    return arr


__all__ = ["ArmDivergenceError", "ArmParameters", "ArmTrial", "Link", "TwoLinkArm", "UnreachableError", "arm_ode"]
