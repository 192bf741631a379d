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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validation import positive_float
from .exceptions import ArgumentError, ArgumentTypeError, DimensionError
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


# ---------------------------------------------------------------------------- Suzuki's gain rule
#: The servo rule's design polynomial :math:`s^2 + 2\zeta\omega_n s + \omega_n^2` (rad/s and -).
#: ASSUMPTION: Suzuki et al. do not print ``Kp, Kv``; these values are backed out of Table 3 (the
#: zeros ``d1, d2`` of eq. (21) are :math:`e^{sT}` of :math:`s = -107.3, -372.7`, the roots of
#: :math:`s^2 + 480 s + 40000`, at every period). ``problems/suzuki_joint.toml`` (``[servo]``) holds
#: the same numbers with their source; the studies read them from there.
SUZUKI_WN = 200.0
SUZUKI_ZETA = 1.2


def design_model(motor: DCMotorJoint) -> Plant:
    r"""Suzuki's design model G' of one joint: no inductance and :math:`J = J_m` (``inertia_factor = 1``).

    Continuous, states and outputs (angle, velocity). The gain rule and the designs of eqs. (21) and
    (28) use it; the true joint keeps the inductance and :math:`J = 3 J_m`.
    """
    if not isinstance(motor, DCMotorJoint):
        raise ArgumentTypeError(f"design_model: motor must be a DCMotorJoint; got {type(motor).__name__}")
    return motor.with_(inertia_factor=1.0).plant(inductance=False, name="design model G'")


def suzuki_poles(wn: float = SUZUKI_WN, zeta: float = SUZUKI_ZETA) -> np.ndarray:
    r"""The continuous design poles: the roots of :math:`s^2 + 2\zeta\omega_n s + \omega_n^2`, slow first.

    With the defaults (:data:`SUZUKI_WN`, :data:`SUZUKI_ZETA`) they are :math:`s = -107.3, -372.7`.
    """
    wn = positive_float("suzuki_poles", "wn", wn)
    zeta = positive_float("suzuki_poles", "zeta", zeta)
    s = np.roots([1.0, 2.0 * zeta * wn, wn**2])
    return s[np.argsort(-s.real)]


def suzuki_gains(motor: DCMotorJoint, T: float, wn: float = SUZUKI_WN, zeta: float = SUZUKI_ZETA) -> tuple[float, float]:
    r"""``(Kp, Kv)`` of Fig. 3's servo by the rule backed out of Table 3 (the only copy of the rule).

    The gains place the sampled closed loop of the design model G' (:func:`design_model`: no
    inductance, :math:`J = J_m`), sampled with a zero-order hold at ``T``, at

    .. math:: z_{1,2} = e^{s_{1,2} T}, \qquad s^2 + 2\zeta\omega_n s + \omega_n^2 = 0

    (Suzuki et al., section 3.2 and Table 3: the rule is an assumption, see :data:`SUZUKI_WN`).
    Two gains place the two poles exactly (:func:`gains_from_continuous_poles`).
    """
    if not isinstance(motor, DCMotorJoint):
        raise ArgumentTypeError(f"suzuki_gains: motor must be a DCMotorJoint; got {type(motor).__name__}")
    return gains_from_continuous_poles(design_model(motor), T, suzuki_poles(wn, zeta))


@dataclass(frozen=True, eq=False)
class JointModels:
    """One joint at one period: the true sampled servo ``G``, the design model ``model`` (G') and the gains.

    ``G`` is the servo around the joint with inductance and :math:`J = c J_m` (``motor.inertia_factor``),
    ``model`` the servo around :func:`design_model`, both with the gains of :func:`suzuki_gains`; outputs
    (angle, velocity). Unpacks as ``G, model, Kp, Kv`` (the tuple of the former ``joint_models``).
    """

    G: Plant
    model: Plant
    Kp: float
    Kv: float
    T: float

    def __iter__(self):
        return iter((self.G, self.model, self.Kp, self.Kv))


def joint_models(motor: DCMotorJoint, T: float, wn: float = SUZUKI_WN, zeta: float = SUZUKI_ZETA) -> JointModels:
    """The true sampled servo and Suzuki's design model G' at period ``T`` (:class:`JointModels`)."""
    T = positive_float("joint_models", "T", T)
    Kp, Kv = suzuki_gains(motor, T, wn, zeta)
    G = servo(motor.plant(inductance=True).discretize(T), Kp, Kv).with_name(f"joint T={T}")
    Gm = servo(design_model(motor).discretize(T), Kp, Kv).with_name(f"model T={T}")
    return JointModels(G=G, model=Gm, Kp=Kp, Kv=Kv, T=T)


# ---------------------------------------------------------------------------- Table 3
#: The entries of Table 3, in the printed order: eq. (20) ``G1 = b0 (z - b1)(z - b2) / ((z - c1)(z - c2)(z - c3))``,
#: eq. (21) ``H = (z - d1)(z - d2) / (e0 (z - e1))``, eq. (27) ``G2 = f0 (z - 1)(z - f1) / (...)`` and eq. (29)
#: ``H = (g0 (z - g1), g2 (z - g3))``.
TABLE3_KEYS: tuple[str, ...] = ("b0", "b1", "b2", "c1_re", "c1_im", "c3", "d1", "d2", "e0", "e1", "f0", "f1",
                                "g0", "g1", "g2", "g3")

#: Relative difference below which a regenerated entry agrees with its printed digits (3 digits printed).
TABLE3_RTOL = 6e-3


@dataclass(frozen=True)
class Table3Misprint:
    """A known misprint of Table 3: entry ``key`` at period ``T`` (s); ``kind`` is ``"sign"`` (the model
    gives minus the printed value), ``"exponent"`` (the printed mantissa with a wrong power of ten) or
    ``"value"`` (other digits); ``note`` says what the printed digits are, where that is known."""

    key: str
    T: float
    kind: str
    note: str


#: Table 3's entries that the model does not reproduce, and why (``shared/papers/README.md``; the
#: ``g1`` row and ``g3`` at 2 ms: eq. (29) used literally makes ``|1 - H G|`` about 2 at low frequency).
TABLE3_MISPRINTS: tuple[Table3Misprint, ...] = (
    Table3Misprint("b0", 0.012, "exponent", "the printed digits are e0 at 2 ms"),
    Table3Misprint("b2", 0.030, "exponent", "a lost minus sign in the exponent"),
    Table3Misprint("f0", 0.002, "value", "not a digit error of the model's value"),
    Table3Misprint("d1", 0.030, "value", "the model's d1 is exp(s2 T) of the fast design pole"),
    Table3Misprint("g1", 0.002, "sign", "the whole g1 row has the wrong sign"),
    Table3Misprint("g1", 0.012, "sign", "the whole g1 row has the wrong sign"),
    Table3Misprint("g1", 0.030, "sign", "the whole g1 row has the wrong sign"),
    Table3Misprint("g3", 0.002, "sign", "g3 at 2 ms has the wrong sign"),
)


def table3_misprint(key: str, T: float) -> Table3Misprint | None:
    """The known misprint of entry ``key`` at period ``T`` (s), or ``None``."""
    return next((m for m in TABLE3_MISPRINTS if m.key == key and abs(m.T - float(T)) <= 1e-9 * m.T), None)


def table3(motor: DCMotorJoint, T: float, wn: float = SUZUKI_WN, zeta: float = SUZUKI_ZETA) -> dict[str, float]:
    r"""Table 3's quantities at period ``T`` regenerated from the motor constants (Table 2) and the gain rule.

    Keys: ``Kp, Kv`` (:func:`suzuki_gains`, not printed) and :data:`TABLE3_KEYS`:

    * ``b0, b1, b2``: gain and zeros of the true position channel :math:`G_1(z)` (eq. (20)), zeros ascending;
    * ``c1_re, c1_im, c3``: its poles (the complex pair :math:`c_{1,2}` and the real :math:`c_3`);
    * ``d1, d2, e0, e1``: eq. (21), the inverse of the design model's position channel: ``d1 < d2`` are
      the model's poles (:math:`e^{sT}` of :func:`suzuki_poles`), ``e0 (z - e1)`` its numerator;
    * ``f0, f1``: the velocity channel :math:`G_2(z) = f_0 (z - 1)(z - f_1) / \ldots` (eq. (27));
    * ``g0, g1, g2, g3``: eq. (28)'s pseudo-inverse written as eq. (29), :math:`H = (g_0 (z - g_1),\ g_2 (z - g_3))`.
    """
    from .operators.bezout import model_polynomials, pseudo_inverse_operator

    G, Gm, Kp, Kv = joint_models(motor, T, wn, zeta)
    g1, g2, dg = model_polynomials(G)
    m1, _, mdg = model_polynomials(Gm)
    c = np.roots(dg)
    c = c[np.argsort(-np.abs(c.imag) - 1e-9 * np.abs(c))]
    z1 = np.sort(np.roots(g1).real)
    zf = np.roots(g2)
    f1 = float(zf[np.argmax(np.abs(zf - 1.0))].real)
    d = np.sort(np.roots(mdg).real)
    pinv = pseudo_inverse_operator(Gm)
    return {
        "Kp": Kp, "Kv": Kv,
        "b0": float(g1[0]), "b1": float(z1[0]), "b2": float(z1[1]),
        "c1_re": float(c[0].real), "c1_im": float(abs(c[0].imag)), "c3": float(c[2].real),
        "d1": float(d[0]), "d2": float(d[1]), "e0": float(m1[0]), "e1": float(np.roots(m1)[0].real),
        "f0": float(g2[0]), "f1": f1,
        "g0": float(pinv.h1[0]), "g1": float(-pinv.h1[1] / pinv.h1[0]),
        "g2": float(pinv.h2[0]), "g3": float(-pinv.h2[1] / pinv.h2[0]),
    }


def table3_comparison(printed: Mapping[str, Sequence[float]], motor: DCMotorJoint, wn: float = SUZUKI_WN,
                      zeta: float = SUZUKI_ZETA, rtol: float = TABLE3_RTOL) -> list[dict[str, Any]]:
    """Every printed entry of Table 3 against :func:`table3`, one dict per (period, entry).

    ``printed`` maps ``"T"`` to the periods and each of :data:`TABLE3_KEYS` to the printed values
    (``problems/suzuki_joint.toml``, ``[table3]``). Keys of each row: ``T, key, printed, model,
    relative_difference, agree`` (relative difference below ``rtol``), ``misprint`` (the
    :data:`TABLE3_MISPRINTS` kind, or ``None``) and ``note``.
    """
    owner = "table3_comparison"
    missing = [k for k in ("T", *TABLE3_KEYS) if k not in printed]
    if missing:
        raise ArgumentError(f"{owner}: printed must hold 'T' and every Table 3 entry; missing {missing}")
    Ts = [positive_float(owner, "printed['T']", t) for t in printed["T"]]
    for k in TABLE3_KEYS:
        if len(printed[k]) != len(Ts):
            raise DimensionError(f"{owner}: printed[{k!r}] must have {len(Ts)} values (one per period); "
                                 f"got {len(printed[k])}")
    rows = []
    for i, T in enumerate(Ts):
        m = table3(motor, T, wn, zeta)
        for key in TABLE3_KEYS:
            p, got = float(printed[key][i]), m[key]
            rel = abs(got - p) / max(abs(p), 1e-300)
            mis = table3_misprint(key, T)
            rows.append({"T": T, "key": key, "printed": p, "model": got, "relative_difference": rel,
                         "agree": bool(rel < rtol), "misprint": None if mis is None else mis.kind,
                         "note": "" if mis is None else mis.note})
    return rows


__all__ = [
    "SUZUKI_WN", "SUZUKI_ZETA", "TABLE3_KEYS", "TABLE3_MISPRINTS", "TABLE3_RTOL", "DCMotorJoint", "JointModels",
    "Table3Misprint", "design_model", "gains_from_continuous_poles", "gains_from_poles", "joint_models", "servo",
    "suzuki_gains", "suzuki_poles", "table3", "table3_comparison", "table3_misprint",
]
