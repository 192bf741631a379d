r"""A robot joint driven by a DC motor, and its sampled position and velocity servo.

Suzuki et al., section 3.2 and Fig. 3. The motor (Table 2 constants: rotor inertia :math:`J_m`,
damping :math:`D_m`, back-emf and torque constants :math:`K_E, K_T`, armature resistance and
inductance :math:`R_a, L_a`, gear ratio :math:`N`) drives the joint through the gear; the arm
inertia is lumped into :math:`J = 3 J_m` (the paper's choice). With the joint angle
:math:`\theta = \theta_m / N`, joint velocity :math:`\omega = \dot\theta` and armature current
:math:`i` as states,

.. math::

    \dot\theta = \omega, \qquad
    J \dot\omega = \frac{K_T}{N} i - D_m \omega, \qquad
    L_a \frac{di}{dt} = u - R_a i - K_E N \omega,

so that the voltage-to-angle transfer function is eq. (19),

.. math:: G_c(s) = \frac{b_c}{s (s - a_{c1})(s - a_{c2})}, \qquad b_c = \frac{K_T}{N J L_a}.

Neglecting the inductance (:math:`L_a \to 0`) leaves two states and pole excess two.

The sampled servo of Fig. 3 feeds back the sampled angle and velocity through a zero-order
hold, :math:`u(i) = K_P(\theta_d(i) - \theta(i)) + K_V(\dot\theta_d(i) - \omega(i)) + v_k(i)`, which is
eq. (18) with the learning input :math:`U_k = K_P \theta_d + K_V \dot\theta_d + v_k`; the closed loop
from :math:`U` to :math:`(\theta, \omega)` is :math:`(A - b (K_P c_\theta + K_V c_\omega),\ b,\ C)`:
position :math:`G_1(z)` (eq. (20)) and velocity :math:`G_2(z)` (eq. (27)). State feedback leaves the
numerators, hence the zeros, unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import positive_float
from .exceptions import DimensionError
from .plants import Plant


@dataclass(frozen=True)
class DCMotorJoint:
    """Constants of one joint's DC motor and gear (Suzuki et al., Table 2), SI units."""

    Jm: float
    Dm: float
    KE: float
    KT: float
    Ra: float
    La: float
    N: float
    inertia_factor: float = 3.0

    def __post_init__(self) -> None:
        for name in ("Jm", "Dm", "KE", "KT", "Ra", "N", "inertia_factor"):
            positive_float("DCMotorJoint", name, getattr(self, name))
        if not np.isfinite(self.La) or self.La < 0:
            raise DimensionError(f"DCMotorJoint: La must be finite and >= 0; got {self.La}")

    @property
    def J(self) -> float:
        """Total inertia at the motor shaft, :math:`J = c\\, J_m` (``c = inertia_factor``)."""
        return self.inertia_factor * self.Jm

    def with_(self, **changes) -> DCMotorJoint:
        """A copy with some constants changed (e.g. ``inertia_factor=1.0``)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d.update(changes)
        return DCMotorJoint(**d)

    def plant(self, inductance: bool = True, name: str = "") -> Plant:
        r"""Continuous plant from voltage to (joint angle, joint velocity).

        States :math:`(\theta, \omega, i)` with the inductance, :math:`(\theta, \omega)` without it.
        """
        J, D, N = self.J, self.Dm, self.N
        if inductance:
            if self.La <= 0:
                raise DimensionError("DCMotorJoint.plant: inductance=True needs La > 0")
            A = [[0.0, 1.0, 0.0], [0.0, -D / J, self.KT / (J * N)], [0.0, -self.KE * N / self.La, -self.Ra / self.La]]
            B = [[0.0], [0.0], [1.0 / self.La]]
            C = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        else:
            A = [[0.0, 1.0], [0.0, -(D + self.KT * self.KE / self.Ra) / J]]
            B = [[0.0], [self.KT / (self.Ra * J * N)]]
            C = [[1.0, 0.0], [0.0, 1.0]]
        return Plant.from_ss(A, B, C, name=name or ("joint" if inductance else "joint, no inductance"))

    def eq19(self) -> dict[str, float]:
        r"""The coefficients of eq. (19): ``b_c``, ``a_c1`` (slow) and ``a_c2`` (fast pole)."""
        J, La = self.J, self.La
        den = [J * La, J * self.Ra + self.Dm * La, self.Dm * self.Ra + self.KT * self.KE]
        poles = np.sort(np.roots(den).real)[::-1]
        return {"b_c": self.KT / (self.N * J * La), "a_c1": float(poles[0]), "a_c2": float(poles[1])}


def servo(plant_d: Plant, Kp: float, Kv: float) -> Plant:
    r"""The sampled position and velocity loop of Fig. 3 around a sampled joint.

    ``plant_d`` has one input and the outputs (angle, velocity). Returns the closed loop
    :math:`(A - b (K_P c_\theta + K_V c_\omega),\ b,\ C)` from :math:`U = K_P\theta_d + K_V\dot\theta_d + v`
    to (angle, velocity).
    """
    dt = plant_d.require_discrete("servo")
    if plant_d.nu != 1 or plant_d.ny != 2:
        raise DimensionError(f"servo: needs one input and two outputs (angle, velocity); got {plant_d.nu}, {plant_d.ny}")
    K = np.array([[float(Kp), float(Kv)]]) @ plant_d.C
    return Plant.from_ss(plant_d.A - plant_d.B @ K, plant_d.B, plant_d.C, plant_d.D, dt=dt, name=plant_d.name)


def _char_poly_map(plant_d: Plant) -> tuple[np.ndarray, np.ndarray]:
    """``p(K) = p0 + M @ [Kp, Kv]``: the closed-loop characteristic polynomial is affine in the gains."""
    def cp(k):
        return np.real(np.poly(servo(plant_d, *k).A))

    p0 = cp((0.0, 0.0))
    M = np.column_stack([cp((1.0, 0.0)) - p0, cp((0.0, 1.0)) - p0])
    return p0[1:], M[1:]


def gains_from_poles(plant_d: Plant, poles) -> tuple[float, float, float]:
    r"""``(Kp, Kv, residual)``: the gains whose closed loop has characteristic roots ``poles``.

    The characteristic polynomial :math:`\det(zI - A + b K C)` is affine in :math:`(K_P, K_V)`, so
    this is a linear least-squares problem (exact for two poles; for three, the residual says how
    well two gains can place them). ``residual`` is the relative coefficient mismatch.
    """
    target = np.real(np.poly(np.asarray(poles, dtype=complex)))[1:]
    p0, M = _char_poly_map(plant_d)
    if target.size != p0.size:
        raise DimensionError(f"gains_from_poles: need {p0.size} poles for this plant; got {target.size}")
    k, *_ = np.linalg.lstsq(M, target - p0, rcond=None)
    res = float(np.linalg.norm(M @ k + p0 - target) / max(np.linalg.norm(target), 1e-300))
    return float(k[0]), float(k[1]), res


def gains_from_continuous_poles(model: Plant, T: float, s_poles) -> tuple[float, float]:
    r"""Gains that place the sampled closed loop of ``model`` at :math:`z = e^{s T}` for ``s_poles``.

    ``model`` is a continuous plant with two states (angle, velocity), e.g. the joint without
    inductance; the two gains place its two poles exactly.
    """
    T = positive_float("gains_from_continuous_poles", "T", T)
    z = np.exp(np.asarray(s_poles, dtype=complex) * T)
    Kp, Kv, _ = gains_from_poles(model.discretize(T), z)
    return Kp, Kv
