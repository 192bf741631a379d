"""The two-link arm with DC-motor joints against independent references.

References: a symbolic Lagrange derivation (sympy, from the positions of the centres of gravity), a
Newton-Euler recursion (numpy), the inertia matrix from the link Jacobians, the power balance and
conservation of energy, a Van Loan discretisation with scipy of the locked-joint model read off the
casadi Jacobian, and a step-by-step loop over the sampled servo.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg as sla
import sympy as sp

from workbench.exceptions import DimensionError, OutOfRangeError
from workbench.servo import DCMotorJoint, servo
from workbench.simulation.arm import (
    ArmDivergenceError,
    ArmParameters,
    ArmTrial,
    Link,
    TwoLinkArm,
    UnreachableError,
)

ARM = TwoLinkArm.suzuki()
ARM_G = TwoLinkArm.suzuki(gravity=9.81)
LINKS = ((9.5, 4.30e-2, 0.25, 0.20), (5.0, 6.10e-3, 0.18, 0.14))  # Table 1: m, I, L, k
MOTORS = ((4.61e-5, 3.84e-3, 0.188, 0.188, 10.0, 6.3e-3, 80.0), (2.65e-5, 1.39e-3, 0.153, 0.153, 17.0, 10.0e-3, 60.0))


def random_states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-3, 3, (n, 2)), rng.uniform(-5, 5, (n, 2))])


def xdot(arm: TwoLinkArm, x, v) -> np.ndarray:
    return np.asarray(arm.ode(x, v)).ravel()


# ---------------------------------------------------------------------- parameters
def test_parameters_are_tables_1_and_2():
    got = tuple((lk.mass, lk.inertia, lk.length, lk.cog) for lk in ARM.params.links)
    assert got == LINKS
    assert tuple((m.Jm, m.Dm, m.KE, m.KT, m.Ra, m.La, m.N) for m in ARM.motors) == MOTORS
    assert ARM.params.gravity == 0.0 and ArmParameters.table1().gravity == 0.0
    with pytest.raises(ValueError, match="mass"):
        Link(-1.0, 0.1, 0.2, 0.1)
    with pytest.raises(DimensionError):
        ArmParameters((Link(*LINKS[0]),))
    with pytest.raises(DimensionError, match="La > 0"):
        TwoLinkArm(ArmParameters.table1(), (ARM.motors[0], ARM.motors[1].with_(La=0.0)))


# ---------------------------------------------------------------------- inertia matrix
def jacobian_inertia(q1: float, q2: float) -> np.ndarray:
    """M = sum_j m_j Jv_j^T Jv_j + I_j Jw_j^T Jw_j from the Jacobians of the centres of gravity."""
    (m1, I1, l1, k1), (m2, I2, _, k2) = LINKS
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    Jv1 = np.array([[-k1 * s1, 0.0], [k1 * c1, 0.0]])
    Jv2 = np.array([[-l1 * s1 - k2 * s12, -k2 * s12], [l1 * c1 + k2 * c12, k2 * c12]])
    Jw1, Jw2 = np.array([[1.0, 0.0]]), np.array([[1.0, 1.0]])
    return m1 * Jv1.T @ Jv1 + I1 * Jw1.T @ Jw1 + m2 * Jv2.T @ Jv2 + I2 * Jw2.T @ Jw2


def test_inertia_symmetric_positive_definite_over_workspace():
    for q1 in (0.0, 1.3):
        for q2 in np.linspace(-np.pi, np.pi, 361):
            M = ARM.inertia([q1, q2])
            assert M.shape == (2, 2)
            np.testing.assert_array_equal(M, M.T)
            assert np.linalg.eigvalsh(M).min() > 1e-3
            np.testing.assert_allclose(M, jacobian_inertia(q1, q2), rtol=1e-13, atol=1e-15)


# ---------------------------------------------------------------------- equations of motion
def sympy_accelerations():
    """Lagrange's equations derived symbolically from the centres of gravity, q'' = A^-1 b, as numpy functions."""
    t = sp.symbols("t")
    q1, q2 = sp.Function("q1")(t), sp.Function("q2")(t)
    m1, I1, l1, k1, m2, I2, k2, g0 = sp.symbols("m1 I1 l1 k1 m2 I2 k2 g0")
    Jm, Dm, KT, N, i = (sp.symbols(f"{n}1 {n}2") for n in ("Jm", "Dm", "KT", "N", "i"))
    p1 = sp.Matrix([k1 * sp.cos(q1), k1 * sp.sin(q1)])
    p2 = sp.Matrix([l1 * sp.cos(q1) + k2 * sp.cos(q1 + q2), l1 * sp.sin(q1) + k2 * sp.sin(q1 + q2)])
    v1, v2 = p1.diff(t), p2.diff(t)
    qd = [q1.diff(t), q2.diff(t)]
    kinetic = (m1 * v1.dot(v1) + m2 * v2.dot(v2) + I1 * qd[0] ** 2 + I2 * (qd[0] + qd[1]) ** 2) / 2
    kinetic += sum(Jm[j] * (N[j] * qd[j]) ** 2 for j in range(2)) / 2  # rotors at N times the joint speed
    L = kinetic - g0 * (m1 * p1[1] + m2 * p2[1])
    eqs = [sp.diff(L.diff(qd[j]), t) - L.diff([q1, q2][j]) - (N[j] * KT[j] * i[j] - N[j] ** 2 * Dm[j] * qd[j]) for j in range(2)]
    a, qs, ws = sp.symbols("a1 a2"), sp.symbols("Q1 Q2"), sp.symbols("W1 W2")
    eqs = [e.subs({q1.diff(t, 2): a[0], q2.diff(t, 2): a[1]}).subs({qd[0]: ws[0], qd[1]: ws[1]}).subs({q1: qs[0], q2: qs[1]})
           for e in eqs]
    A, b = sp.linear_eq_to_matrix(eqs, a)
    args = [*qs, *ws, *i, m1, I1, l1, k1, m2, I2, k2, g0, *Jm, *Dm, *KT, *N]
    return sp.lambdify(args, A, "numpy"), sp.lambdify(args, b, "numpy")


SYMPY = sympy_accelerations()


@pytest.mark.parametrize("arm", [ARM, ARM_G], ids=["horizontal", "gravity"])
def test_equations_agree_with_sympy_lagrange(arm):
    (m1, I1, l1, k1), (m2, I2, _, k2) = LINKS
    k = np.array(MOTORS).T  # rows Jm, Dm, KE, KT, Ra, La, N
    consts = [m1, I1, l1, k1, m2, I2, k2, arm.params.gravity, *k[0], *k[1], *k[3], *k[6]]
    rng = np.random.default_rng(5)
    for x in random_states(25, seed=1):
        v = rng.uniform(-50, 50, 2)
        f = xdot(arm, x, v)
        A, b = (np.array(fn(*x, *consts), dtype=float) for fn in SYMPY)
        ref = np.linalg.solve(A, b).ravel()
        np.testing.assert_allclose(f[2:4], ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
        np.testing.assert_array_equal(f[0:2], x[2:4])
        np.testing.assert_allclose(f[4:6], (v - k[4] * x[4:6] - k[2] * k[6] * x[2:4]) / k[5], rtol=1e-13)


def newton_euler_torques(q, w, a, gravity: float) -> np.ndarray:
    """Joint torques of the links alone by the planar Newton-Euler recursion (gravity as a base acceleration)."""
    (m1, I1, l1, k1), (m2, I2, _, k2) = LINKS

    def perp(r):  # z x r
        return np.array([-r[1], r[0]])

    def cross(r, f):
        return r[0] * f[1] - r[1] * f[0]

    e1 = np.array([np.cos(q[0]), np.sin(q[0])])
    e12 = np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])
    om1, al1, om2, al2 = w[0], a[0], w[0] + w[1], a[0] + a[1]
    a0 = np.array([0.0, gravity])
    ac1 = a0 + al1 * perp(k1 * e1) - om1**2 * k1 * e1
    ao2 = a0 + al1 * perp(l1 * e1) - om1**2 * l1 * e1
    ac2 = ao2 + al2 * perp(k2 * e12) - om2**2 * k2 * e12
    f2 = m2 * ac2  # force of link 1 on link 2 at joint 2
    n2 = I2 * al2 + cross(k2 * e12, f2)
    n1 = n2 + cross(l1 * e1, f2) + I1 * al1 + cross(k1 * e1, m1 * ac1)
    return np.array([n1, n2])


@pytest.mark.parametrize("arm", [ARM, ARM_G], ids=["horizontal", "gravity"])
def test_equations_agree_with_newton_euler(arm):
    k = np.array(MOTORS).T
    Jm, Dm, KT, N = k[0], k[1], k[3], k[6]
    for x in random_states(25, seed=2):
        a = xdot(arm, x, np.zeros(2))[2:4]
        tau = newton_euler_torques(x[0:2], x[2:4], a, arm.params.gravity)
        lhs = tau + N**2 * Jm * a + N**2 * Dm * x[2:4]
        rhs = N * KT * x[4:6]
        np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-10 * np.abs(rhs).max())


def lagrange_inverse_dynamics(arm: TwoLinkArm, q, w, a) -> np.ndarray:
    """tau = A a - b from the sympy Lagrange equations with the motors removed (Jm = Dm = 0, N = KT = 1, i = 0):
    then A = M(q) and b = -h(q, qd), so A a - b is the links' torque (independent of the arm's code)."""
    (m1, I1, l1, k1), (m2, I2, _, k2) = LINKS
    consts = [m1, I1, l1, k1, m2, I2, k2, arm.params.gravity, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]
    A, b = (np.array(fn(*q, *w, 0.0, 0.0, *consts), dtype=float) for fn in SYMPY)
    return A @ a - b.ravel()


@pytest.mark.parametrize("arm", [ARM, ARM_G], ids=["horizontal", "gravity"])
def test_inverse_dynamics_against_lagrange_and_newton_euler(arm):
    """tau = M(q) qdd + h(q, qd): the sympy Lagrange equations and the Newton-Euler recursion, per sample and
    vectorised over samples; h is tau at qdd = 0, and M(q) is what remains."""
    rng = np.random.default_rng(7)
    X = random_states(30, seed=6)
    Acc = rng.uniform(-20, 20, (30, 2))
    taus = arm.inverse_dynamics(X[:, 0:2], X[:, 2:4], Acc)
    assert taus.shape == (30, 2)
    for x, a, tau in zip(X, Acc, taus, strict=True):
        q, w = x[0:2], x[2:4]
        ne = newton_euler_torques(q, w, a, arm.params.gravity)
        np.testing.assert_allclose(tau, ne, rtol=1e-11, atol=1e-11 * np.abs(ne).max())
        np.testing.assert_allclose(tau, lagrange_inverse_dynamics(arm, q, w, a), rtol=1e-11, atol=1e-11 * np.abs(ne).max())
        np.testing.assert_allclose(arm.inverse_dynamics(q, w, a), tau, rtol=1e-14, atol=1e-14)
        h_ne = newton_euler_torques(q, w, np.zeros(2), arm.params.gravity)
        np.testing.assert_allclose(arm.bias_torques(q, w), h_ne, rtol=1e-11, atol=1e-11 * max(np.abs(h_ne).max(), 1.0))
        np.testing.assert_allclose(tau - arm.bias_torques(q, w), jacobian_inertia(*q) @ a, rtol=1e-11,
                                   atol=1e-11 * np.abs(tau).max())


def test_inverse_dynamics_closes_the_loop_with_the_ode():
    """The ODE's accelerations at a state, fed back to inverse_dynamics, give the motor torque minus the rotor
    and damping terms: tau = N KT i - N^2 (Jm qdd + Dm qd) (the module's joint equation)."""
    k = np.array(MOTORS).T
    Jm, Dm, KT, N = k[0], k[1], k[3], k[6]
    for x in random_states(10, seed=8):
        a = xdot(ARM_G, x, np.zeros(2))[2:4]
        tau = ARM_G.inverse_dynamics(x[0:2], x[2:4], a)
        ref = N * KT * x[4:6] - N**2 * (Jm * a + Dm * x[2:4])
        np.testing.assert_allclose(tau, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())


def test_inverse_dynamics_input_checks():
    with pytest.raises(DimensionError, match="inverse_dynamics: qdd"):
        ARM.inverse_dynamics([0.0, 0.0], [0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(DimensionError, match="same shape"):
        ARM.inverse_dynamics(np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="bias_torques: qd must be finite"):
        ARM.bias_torques([0.0, 0.0], [np.nan, 0.0])


# ---------------------------------------------------------------------- energy
@pytest.mark.parametrize("arm", [ARM, ARM_G], ids=["horizontal", "gravity"])
def test_power_balance(arm):
    """dE/dt along the flow (central difference of energy()) = v.i - Ra i^2 - N^2 Dm w^2."""
    k = np.array(MOTORS).T
    rng = np.random.default_rng(3)
    for x in random_states(20, seed=4):
        v = rng.uniform(-50, 50, 2)
        f = xdot(arm, x, v)
        h = 1e-6
        dE = (arm.energy(x + h * f) - arm.energy(x - h * f)) / (2 * h)
        power = v @ x[4:6] - k[4] @ x[4:6] ** 2 - (k[6] ** 2 * k[1]) @ x[2:4] ** 2
        assert dE == pytest.approx(power, rel=1e-6, abs=1e-6 * np.abs([v @ x[4:6], k[4] @ x[4:6] ** 2]).max())


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_energy_conserved_without_losses(gravity):
    """Dm = Ra = 0, v = 0 (Kp = Kv = 0, U = 0): with KE = KT the motor is a lossless transducer, so link kinetic
    + rotor + magnetic (+ potential) energy is constant while it swings between the mechanical and the electrical
    side. The circuits stay closed (not held at i = 0), so the electromechanical coupling is tested too."""
    arm = TwoLinkArm.suzuki(gravity=gravity).without_losses()
    x0 = np.array([0.3, 1.0, 2.0, -3.0, 1.5, -2.0])
    T, N = 0.002, 1000  # 2 s, sub-step 0.125 ms
    trial = arm.simulate_trial(T, [0.0, 0.0], [0.0, 0.0], np.zeros((N, 2)), x0, substeps=16)
    E = arm.energy(trial.x)
    drift = np.abs(E - E[0]).max() / abs(E[0])
    magnetic = 0.5 * (trial.i**2 @ np.array([MOTORS[0][5], MOTORS[1][5]]))
    print(f"\nenergy drift without losses (gravity {gravity}): {drift:.2e} relative over {N * T} s; E0 = {E[0]:.6g} J")
    assert drift < 1e-6
    assert np.ptp(magnetic) > 0.1 * E[0]  # the exchange is substantial: the check can fail
    # with the real losses (v = 0) the energy must not rise, and must fall markedly
    real = TwoLinkArm.suzuki(gravity=gravity)
    E_real = real.energy(real.simulate_trial(T, [0.0, 0.0], [0.0, 0.0], np.zeros((N, 2)), x0).x)
    assert np.all(np.diff(E_real) <= 1e-12 * abs(E_real[0]))
    assert E_real[0] - E_real[-1] > 0.5 * abs(E_real[0])


# ---------------------------------------------------------------------- linearisation
def locked_joint_model(arm: TwoLinkArm, q, j: int) -> np.ndarray:
    """Continuous A (angle, velocity, current) of joint j with the other joint locked, from the casadi Jacobian.

    At rest the accelerations are a' = Minv (N KT i - N^2 Dm w); locking joint k makes joint j's response
    the Schur complement Minv_jj - Minv_jk Minv_kj / Minv_kk = 1 / Mtot_jj.
    """
    import casadi as ca

    x = ca.SX.sym("x", 6)
    J = ca.Function("J", [x], [ca.jacobian(arm.ode(x, ca.DM.zeros(2)), x)])
    x0 = np.r_[q, 0, 0, 0, 0]
    A = np.asarray(J(x0))
    k = 1 - j

    def locked(block):  # (2, 2) map from joint quantities to accelerations, joint k locked
        return block[j, j] - block[j, k] * block[k, j] / block[k, k]

    # torque and damping enter per joint, a' = Minv diag(d) (i or w): the locked map of a column-scaled
    # Minv is (Schur complement) * d_j; Coriolis terms vanish to first order at rest
    dw, di = A[2:4, 2:4], A[2:4, 4:6]
    return np.array([[0.0, 1.0, 0.0], [0.0, locked(dw), locked(di)], [0.0, A[4 + j, 2 + j], A[4 + j, 4 + j]]])


@pytest.mark.parametrize("T", [0.002, 0.012, 0.03])
def test_linearise_is_locked_joint_servo(T):
    q = np.array([0.4, 1.1])
    Kp, Kv = ARM.design_gains(T)
    plants = ARM.linearise(q, T, Kp, Kv)
    assert len(plants) == 2
    for j, P in enumerate(plants):
        Ac = locked_joint_model(ARM, q, j)
        b = np.array([[0.0], [0.0], [1.0 / MOTORS[j][5]]])
        E = sla.expm(np.block([[Ac, b], [np.zeros((1, 4))]]) * T)  # Van Loan ZOH
        Ad, Bd = E[:3, :3], E[:3, 3:]
        C = np.eye(3)[:2]
        Acl = Ad - Bd @ (np.array([[Kp[j], Kv[j]]]) @ C)
        assert P.dt == T
        np.testing.assert_allclose(P.A, Acl, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(P.B, Bd, rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(P.C, C)
        # and it is servo.py's joint with J = the reflected inertia
        Jr = ARM.reflected_inertia(q)[j]
        ref = servo(DCMotorJoint(*MOTORS[j], inertia_factor=Jr / MOTORS[j][0]).plant().discretize(T), Kp[j], Kv[j])
        assert P.allclose(ref, rtol=1e-12)


def test_reflected_inertia_values():
    Jm = np.array([MOTORS[0][0], MOTORS[1][0]])
    N = np.array([MOTORS[0][6], MOTORS[1][6]])
    q2 = np.linspace(-np.pi, np.pi, 721)
    r = np.array([ARM.reflected_inertia([0.0, a]) for a in q2]) / Jm
    # by hand at q2 = pi/2: M11 = m1 k1^2 + I1 + m2 (l1^2 + k2^2) + I2, M22 = m2 k2^2 + I2
    M11 = 9.5 * 0.2**2 + 4.30e-2 + 5.0 * (0.25**2 + 0.14**2) + 6.10e-3
    M22 = 5.0 * 0.14**2 + 6.10e-3
    half = ARM.reflected_inertia([0.0, np.pi / 2])
    np.testing.assert_allclose(half, np.array([M11, M22]) / N**2 + Jm, rtol=1e-14)
    np.testing.assert_allclose(half / Jm, [3.8457, 2.0912], rtol=1e-4)
    # the range over q2 (extremes at q2 = 0 and pi, M11 -/+ 2 m2 l1 k2): Suzuki's J = 3 Jm lies inside it
    dM = 2 * 5.0 * 0.25 * 0.14
    np.testing.assert_allclose([r[:, 0].min(), r[:, 0].max()], (np.array([M11 - dM, M11 + dM]) / N[0] ** 2 + Jm[0]) / Jm[0])
    assert r[:, 0].min() < 3.0 < r[:, 0].max()
    np.testing.assert_allclose(r[:, 1], r[0, 1], rtol=1e-14)
    print(f"\nreflected inertia / Jm at q2 = pi/2: {half / Jm}; link 1 range over q2: [{r[:, 0].min():.4f}, {r[:, 0].max():.4f}]")
    # the locked-joint inertia from the casadi Jacobian (Schur complement) is the same number
    for q in ([0.0, 0.0], [0.0, np.pi / 2], [0.7, 2.9]):
        for j in range(2):
            A = locked_joint_model(ARM, np.array(q), j)
            np.testing.assert_allclose(MOTORS[j][3] / (N[j] * A[1, 2]), ARM.reflected_inertia(q)[j], rtol=1e-12)


def test_decoupled_arm_simulates_like_the_linear_servo():
    """With a negligible link 2 the joints decouple: simulate_trial must reproduce servo.py's sampled loop
    (ZOH voltage U - Kp q - Kv w per period) at small amplitude."""
    params = ArmParameters((Link(*LINKS[0]), Link(1e-9, 0.0, 0.18, 0.14)))
    arm = TwoLinkArm(params, ARM.motors)
    T = 0.002
    Kp, Kv = arm.design_gains(T)
    n = 200
    rng = np.random.default_rng(7)
    U = 1e-3 * np.cumsum(rng.standard_normal((n, 2)), axis=0) * Kp
    trial = arm.simulate_trial(T, Kp, Kv, U, substeps=64)
    for j, P in enumerate(arm.linearise([0.0, 0.0], T, Kp, Kv)):
        y = P.simulate(np.r_[U[:, j], 0.0][:, None]).y  # outputs at samples 0..n
        scale = np.abs(y).max(axis=0)
        np.testing.assert_allclose(trial.q[:, j], y[:, 0], rtol=0, atol=1e-6 * scale[0])
        np.testing.assert_allclose(trial.w[:, j], y[:, 1], rtol=0, atol=1e-6 * scale[1])


# ---------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("elbow", ["down", "up"])
def test_kinematics_round_trip_on_the_circle(elbow):
    s = np.linspace(0, 2 * np.pi, 400)
    p = np.column_stack([0.2 + 0.1 * np.cos(s), 0.2 + 0.1 * np.sin(s)])
    q = ARM.inverse_kinematics(p, elbow=elbow)
    assert q.shape == (400, 2)
    np.testing.assert_allclose(ARM.forward_kinematics(q), p, rtol=0, atol=1e-14)
    assert np.all(q[:, 1] > 0) if elbow == "down" else np.all(q[:, 1] < 0)
    # elbow side: the elbow lies left of the line base -> tip for "up", right for "down"
    elbow_pt = 0.25 * np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])
    side = p[:, 0] * elbow_pt[:, 1] - p[:, 1] * elbow_pt[:, 0]
    assert np.all(side > 0) if elbow == "up" else np.all(side < 0)
    # vectorised over leading axes
    grid = p.reshape(4, 100, 2)
    np.testing.assert_array_equal(ARM.inverse_kinematics(grid, elbow).reshape(400, 2), q)
    # independent forward kinematics
    x = 0.25 * np.cos(q[:, 0]) + 0.18 * np.cos(q.sum(1))
    np.testing.assert_allclose(x, p[:, 0], rtol=0, atol=1e-14)


def test_unreachable_points_raise():
    with pytest.raises(UnreachableError, match=r"\[0\.5, 0\.0\] at index \(2,\)"):
        ARM.inverse_kinematics([[0.2, 0.2], [0.3, 0.1], [0.5, 0.0]])
    with pytest.raises(UnreachableError, match="outside"):
        ARM.inverse_kinematics([0.03, 0.0])  # inside the inner radius |l1 - l2| = 0.07
    np.testing.assert_allclose(ARM.inverse_kinematics([0.43, 0.0]), [0.0, 0.0], atol=1e-7)  # the boundary reaches
    with pytest.raises(ValueError, match="elbow"):
        ARM.inverse_kinematics([0.2, 0.2], elbow="left")


# ---------------------------------------------------------------------- trials
def test_simulate_trial_equals_step_loop_and_is_deterministic():
    T = 0.012
    Kp, Kv = ARM_G.design_gains(T)
    n = 150
    rng = np.random.default_rng(11)
    q_d = ARM_G.inverse_kinematics(np.column_stack([0.2 + 0.1 * np.cos(np.linspace(0, 2 * np.pi, n)),
                                                     0.2 + 0.1 * np.sin(np.linspace(0, 2 * np.pi, n))]))
    U = Kp * q_d + rng.normal(0, 5, (n, 2))
    x0 = np.r_[q_d[0], 0.0, 0.0, 0.0, 0.0]
    trial = ARM_G.simulate_trial(T, Kp, Kv, U, x0)
    assert isinstance(trial, ArmTrial)
    step = ARM_G.servo_step(T, Kp, Kv)
    x, X = x0, [x0]
    for k in range(n):
        x = np.asarray(step(x, U[k])).ravel()
        X.append(x)
    np.testing.assert_allclose(trial.x, np.array(X), rtol=1e-12, atol=1e-12)
    again = ARM_G.simulate_trial(T, Kp, Kv, U, x0)
    np.testing.assert_array_equal(again.x, trial.x)
    # shapes, views, derived fields
    assert trial.t.shape == (n + 1,) and trial.x.shape == (n + 1, 6) and trial.end_effector.shape == (n + 1, 2)
    np.testing.assert_allclose(trial.t, T * np.arange(n + 1))
    assert np.shares_memory(trial.q, trial.x) and np.shares_memory(trial.i, trial.x)
    np.testing.assert_array_equal(trial.w, trial.x[:, 2:4])
    np.testing.assert_allclose(trial.end_effector, ARM_G.forward_kinematics(trial.q))
    np.testing.assert_allclose(trial.v, U - Kp * trial.q[:-1] - Kv * trial.w[:-1])
    # caching: the same Functions are returned
    assert ARM_G.servo_step(T, Kp, Kv) is step
    assert ARM_G.trial_function(T, Kp, Kv, n) is ARM_G.trial_function(T, list(Kp), tuple(Kv), n)


def test_servo_settles_at_the_commanded_angle():
    """U = Kp q_t (no gravity) is an equilibrium at q = q_t with w = i = 0; the closed loop must reach it."""
    T = 0.002
    Kp, Kv = ARM.design_gains(T)
    q_t = np.array([0.5, -0.8])
    trial = ARM.simulate_trial(T, Kp, Kv, np.tile(Kp * q_t, (1000, 1)), np.r_[0.4, -0.7, 0, 0, 0, 0])
    np.testing.assert_allclose(trial.q[-1], q_t, atol=1e-9)
    np.testing.assert_allclose(trial.x[-1, 2:], 0.0, atol=1e-7)


def test_default_substeps_are_accurate():
    T = 0.012
    assert ARM.default_substeps(0.002) == 8 and ARM.default_substeps(T) == 48 and ARM.default_substeps(0.03) == 120
    Kp, Kv = ARM.design_gains(T)
    U = np.tile(Kp * np.array([0.3, 0.6]), (100, 1))
    a = ARM.simulate_trial(T, Kp, Kv, U)
    b = ARM.simulate_trial(T, Kp, Kv, U, substeps=4 * 48)
    assert np.abs(a.q - b.q).max() < 1e-9 * np.abs(b.q).max()


def test_divergence_is_detected_with_its_sample():
    T, Kp, Kv = 0.012, [1e4, 1e4], [20.0, 20.0]  # far beyond the design gains: unstable closed loop
    x0 = np.array([0.1, 0.2, 0.0, 0.0, 0.0, 0.0])
    n = 3000
    with pytest.raises(ArmDivergenceError, match=r"from sample \d+") as info:
        ARM.simulate_trial(T, Kp, Kv, np.zeros((n, 2)), x0)
    # the first non-finite sample of an independent step-by-step loop
    step = ARM.servo_step(T, Kp, Kv)
    x, first = x0, None
    for k in range(1, n + 1):
        x = np.asarray(step(x, np.zeros(2))).ravel()
        if not np.all(np.isfinite(x)):
            first = k
            break
    assert first is not None and info.value.sample == first > 1
    assert info.value.time == pytest.approx(first * T)
    assert re.search(rf"sample {first} ", str(info.value))


def test_input_checks():
    with pytest.raises(DimensionError, match="Kp"):
        ARM.servo_step(0.002, [1.0, 2.0, 3.0], [1.0, 1.0])
    with pytest.raises(DimensionError, match="U"):
        ARM.simulate_trial(0.002, [1.0, 1.0], [1.0, 1.0], np.zeros((10, 3)))
    with pytest.raises(DimensionError, match="x0"):
        ARM.simulate_trial(0.002, [1.0, 1.0], [1.0, 1.0], np.zeros((10, 2)), x0=np.zeros(4))
    with pytest.raises(OutOfRangeError, match="substeps"):
        ARM.servo_step(0.002, 1.0, 1.0, substeps=0)
