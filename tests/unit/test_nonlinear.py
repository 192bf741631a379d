"""NonlinearPlant and NonlinearTrial: the user's own nonlinear plant, end to end.

References independent of the code under test: closed forms (the exact ZOH sampling of a linear plant by the
matrix exponential, the pendulum's Jacobians by hand), a second integrator (casadi's CVODES against the
unrolled RK4), finite differences of the simulated trial, step-by-step numpy loops, and the arm's
``simulate_trial``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from workbench.exceptions import ArgumentTypeError, ChoiceError, DimensionError, OutOfRangeError, TimeDomainError
from workbench.lifted import LiftedSystem, vec
from workbench.nonlinear import RK4_STEP, NonlinearPlant, NonlinearTrial
from workbench.operators import GaussNewtonILC, NormOptimal
from workbench.plants import Plant

#: the damped pendulum: theta'' = -(g / l) sin(theta) - c theta' + u / (m l^2), l = 0.5 m, m = 1 kg
G_L, DAMP, GAIN, LENGTH = 9.81 / 0.5, 0.4, 1.0 / (1.0 * 0.5**2), 0.5
T, N = 0.02, 100


def pendulum_rhs(x, u):
    return [x[1], -G_L * ca.sin(x[0]) - DAMP * x[1] + GAIN * u[0]]


def pendulum(h=((1.0, 0.0),), x0=None) -> NonlinearPlant:
    return NonlinearPlant(pendulum_rhs, [list(r) for r in h] if not callable(h) else h, nx=2, nu=1, x0=x0,
                          name="pendulum")


def swing(t, amplitude):
    """A rest-to-rest swing over the trial: amplitude (1 - cos(2 pi t / t_f)) / 2."""
    return (amplitude * (1 - np.cos(2 * np.pi * t / (N * T))) / 2)[:, None]


def fd_jacobian(trial, u, h=1e-6):
    """d vec(y) / d vec(u) of the simulated trial by central differences."""
    J = np.zeros((trial.N * trial.ny, u.size))
    for k in range(u.size):
        du = np.zeros(u.size)
        du[k] = h
        J[:, k] = (vec(trial.response(u + du.reshape(u.shape))) - vec(trial.response(u - du.reshape(u.shape)))) / (2 * h)
    return J


# ---------------------------------------------------------------------- sampling
def test_rk4_sampling_of_a_linear_plant_equals_the_exact_zoh():
    """f(x, u) = A x + B u sampled by the unrolled RK4 against expm (Plant.discretize): the Jacobians of the step
    are the RK4 Taylor polynomial of exp(h A) per sub-step, whose remainder is at most
    exp(||h A||) ||h A||^5 / 120, n times over the period (the sub-steps are contractions here)."""
    A = np.array([[0.0, 1.0], [-4.0, -0.6]])
    B = np.array([[0.0], [2.0]])
    plant = NonlinearPlant(lambda x, u: ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u), [[1.0, 0.0]], nx=2, nu=1)
    exact = Plant.from_ss(A, B, [[1.0, 0.0]]).discretize(T)
    sampled = plant.discretize(T).linearise()
    n = plant.default_substeps(T)
    assert n == int(np.ceil(T * np.max(np.abs(np.linalg.eigvals(A))) / RK4_STEP))
    hA = T / n * np.linalg.norm(A, 2)
    bound = n * np.exp(hA) * hA**5 / 120 * max(1.0, np.linalg.norm(B, 2))
    np.testing.assert_allclose(sampled.A, exact.A, rtol=0, atol=bound)
    np.testing.assert_allclose(sampled.B, exact.B, rtol=0, atol=bound)
    assert sampled.dt == T and plant.C is not None and np.array_equal(plant.C, [[1.0, 0.0]])


def test_rk4_default_substeps_agree_with_cvodes_on_the_pendulum():
    plant = pendulum(x0=[0.1, 0.0])
    u = 0.5 * np.sin(3 * T * np.arange(N))[:, None]
    rk4 = plant.discretize(T).trial(N).simulate(u)
    cvodes = plant.discretize(T, method="cvodes").trial(N).simulate(u)
    assert plant.default_substeps(T) == 5
    assert np.max(np.abs(rk4 - cvodes)) < 1e-8 * np.max(np.abs(cvodes))
    one = plant.discretize(T, substeps=1).trial(N).simulate(u)  # and the sub-steps matter
    assert np.max(np.abs(one - cvodes)) > 30 * np.max(np.abs(rk4 - cvodes))


def test_a_python_function_and_a_casadi_function_give_the_same_plant():
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    f = ca.Function("f", [x, u], [ca.vertcat(*pendulum_rhs(x, u))])
    h = ca.Function("h", [x], [LENGTH * ca.sin(x[0])])
    a = NonlinearPlant(f, h, 2, 1).discretize(T).trial(N)
    b = NonlinearPlant(pendulum_rhs, lambda x: LENGTH * ca.sin(x[0]), 2, 1).discretize(T).trial(N)
    u = np.cos(np.arange(N) / 7.0)[:, None]
    np.testing.assert_array_equal(a.response(u), b.response(u))
    np.testing.assert_allclose(b.response(u)[:, 0], LENGTH * np.sin(b.simulate(u)[1:, 0]), rtol=1e-15, atol=1e-15)
    assert not b.linear_output and b.C.shape == (1, 3)


# ---------------------------------------------------------------------- linearisations
def test_linearise_is_the_hand_jacobian_and_commutes_with_sampling_at_an_equilibrium():
    plant = pendulum(h=lambda x: [LENGTH * ca.sin(x[0])])
    theta = 0.3
    u_eq = G_L * np.sin(theta) / GAIN  # holds the pendulum at theta
    lin = plant.linearise([theta, 0.0], [u_eq])
    np.testing.assert_allclose(lin.A, [[0.0, 1.0], [-G_L * np.cos(theta), -DAMP]], rtol=1e-15)
    np.testing.assert_allclose(lin.B, [[0.0], [GAIN]], rtol=1e-15)
    np.testing.assert_allclose(lin.C, [[LENGTH * np.cos(theta), 0.0]], rtol=1e-15)
    assert lin.dt is None
    sampled = plant.discretize(T, substeps=20).linearise([theta, 0.0], [u_eq])
    exact = lin.discretize(T)
    np.testing.assert_allclose(sampled.A, exact.A, rtol=0, atol=1e-11)
    np.testing.assert_allclose(sampled.B, exact.B, rtol=0, atol=1e-11)
    np.testing.assert_allclose(sampled.C, exact.C, rtol=1e-15)


def test_linearise_along_equals_finite_differences_of_the_step():
    plant = pendulum(h=lambda x: [LENGTH * ca.sin(x[0])], x0=[0.2, 0.0]).discretize(T)
    u = 0.8 * np.sin(np.arange(N) / 9.0)[:, None]
    A, B, C = plant.linearise_along(u)
    assert A.shape == (N, 2, 2) and B.shape == (N, 2, 1) and C.shape == (N + 1, 1, 2)
    X = plant.trial(N).simulate(u)
    step = plant.step
    eps = 1e-6
    for t in (0, 37, N - 1):
        fd_A = np.column_stack([(np.asarray(step(X[t] + eps * e, u[t])) - np.asarray(step(X[t] - eps * e, u[t])))
                                .ravel() / (2 * eps) for e in np.eye(2)])
        fd_B = (np.asarray(step(X[t], u[t] + eps)) - np.asarray(step(X[t], u[t] - eps))).ravel() / (2 * eps)
        np.testing.assert_allclose(A[t], fd_A, rtol=0, atol=1e-8)
        np.testing.assert_allclose(B[t, :, 0], fd_B, rtol=0, atol=1e-8)
    np.testing.assert_allclose(C[:, 0, 0], LENGTH * np.cos(X[:, 0]), rtol=1e-14)
    np.testing.assert_allclose(C[:, 0, 1], 0.0, atol=0)


def test_linearised_trial_is_the_trial_jacobian_at_the_equilibrium():
    """At the hanging equilibrium (x0 = 0, u = 0) the lifted linearisation's G is d y / d u of the nonlinear trial."""
    tr = pendulum().discretize(T).trial(40)
    lin = tr.linearised()
    assert isinstance(lin, LiftedSystem) and lin.r == tr.r == 1 and lin.N == 40 and lin.dt == T
    J = fd_jacobian(tr, np.zeros((40, 1)))
    np.testing.assert_allclose(lin.G, J, rtol=0, atol=1e-8 * np.max(np.abs(J)))
    np.testing.assert_array_equal(lin.x0, [0.0, 0.0])


def test_relative_degree_is_checked_and_a_trial_of_relative_degree_two_pairs_correctly():
    """Euler's step with the angle measured: C B = 0, relative degree 2."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    euler = ca.vertcat(x[0] + T * x[1], x[1] + T * (-G_L * ca.sin(x[0]) - DAMP * x[1] + GAIN * u[0]))
    plant = NonlinearPlant(ca.Function("euler", [x, u], [euler]), [[1.0, 0.0]], 2, 1, name="Euler pendulum", dt=T)
    with pytest.raises(DimensionError, match=r"relative degree 2.*y\(i \+ 1\).*r=2"):
        plant.trial(30).linearised()
    tr = plant.trial(30, r=2)
    lin = tr.linearised()
    assert lin.r == 2
    np.testing.assert_allclose(tr.t_output, T * np.arange(2, 32), rtol=1e-15)
    # the outputs y(2..N+1) against a numpy loop of the same Euler step
    uu = np.sin(np.arange(30) / 4.0)[:, None]
    xs, ys = np.zeros(2), []
    for k in range(31):
        uk = uu[k, 0] if k < 30 else 0.0
        xs = np.array([xs[0] + T * xs[1], xs[1] + T * (-G_L * np.sin(xs[0]) - DAMP * xs[1] + GAIN * uk)])
        ys.append(xs[0])
    np.testing.assert_allclose(tr.response(uu)[:, 0], ys[1:], rtol=1e-13, atol=1e-15)
    J = fd_jacobian(tr, np.zeros((30, 1)))
    np.testing.assert_allclose(lin.G, J, rtol=0, atol=1e-8 * np.max(np.abs(J)))


def test_response_with_a_state_disturbance_equals_a_step_loop():
    plant = pendulum(x0=[0.1, -0.2]).discretize(T)
    tr = plant.trial(25)
    rng = np.random.default_rng(5)
    u, w = rng.standard_normal((25, 1)), 1e-2 * rng.standard_normal((25, 2))
    x, ys = np.array([0.1, -0.2]), []
    for k in range(25):
        x = np.asarray(plant.step(x, u[k])).ravel() + w[k]
        ys.append(x[0])
    np.testing.assert_allclose(tr.response(u, w)[:, 0], ys, rtol=1e-14, atol=1e-15)
    assert np.max(np.abs(tr.response(u, w) - tr.response(u))) > 1e-4
    assert tr.name == "pendulum" and tr.N == 25 and tr.ny == tr.nu == 1
    np.testing.assert_allclose(tr.t_output, T * np.arange(1, 26), rtol=1e-15)


# ---------------------------------------------------------------------- learning on the user's plant
def test_gauss_newton_learns_the_pendulum_swing_to_1e_8_in_a_few_trials():
    """A 0.8 rad swing (sin(0.8) is 10 % below 0.8: the nonlinear regime), learned from zero input."""
    tr = pendulum().discretize(T).trial(N)
    yd = swing(tr.t_output, 0.8)
    op = GaussNewtonILC(Q=1.0, R=1e-12).design(tr)
    u, errs = np.zeros((N, 1)), []
    for _ in range(6):
        e = yd - tr.response(u)
        errs.append(np.max(np.abs(e)))
        u = op.update(u, e)
    assert errs[0] == pytest.approx(0.8, rel=1e-12)
    assert min(k for k, v in enumerate(errs) if v < 1e-8) <= 4  # trial 5 at the latest
    assert op.certificate_.max_residual < 1e-9


def test_gauss_newton_with_a_nonlinear_output_takes_the_finite_difference_step_and_learns():
    """y = l sin(theta), the tip's horizontal position: the step equals the Gauss-Newton step on the
    finite-difference Jacobian of the trial, and the error falls to 1e-8."""
    tr = pendulum(h=lambda x: [LENGTH * ca.sin(x[0])]).discretize(T).trial(50)
    rng = np.random.default_rng(2)
    u = 0.3 * rng.standard_normal((50, 1))
    yd = 0.3 * np.sin(np.pi * tr.t_output / (50 * T))[:, None]
    e = yd - tr.response(u)
    Q, R = 1.0, 1e-4
    op = GaussNewtonILC(Q=Q, R=R).design(tr)
    J = fd_jacobian(tr, u)
    want = np.linalg.solve(J.T @ J * Q + R * np.eye(50), J.T @ vec(e) * Q)
    np.testing.assert_allclose(vec(op.update(u, e) - u), want, rtol=0, atol=1e-6 * np.max(np.abs(want)))
    op = GaussNewtonILC(Q=1.0, R=1e-12).design(tr)
    u, errs = np.zeros((50, 1)), []
    for _ in range(6):
        e = yd - tr.response(u)
        errs.append(np.max(np.abs(e)))
        u = op.update(u, e)
    assert errs[-1] < 1e-8


def test_a_linear_law_designed_on_the_linearisation_converges_near_the_operating_point():
    """NOILC designed on the lifted linearisation at the hanging equilibrium, run on the nonlinear pendulum
    (run_trials with a model and a true trial): a 0.05 rad swing is learned monotonically."""
    from workbench.simulation import run_trials

    tr = pendulum().discretize(T).trial(N)
    law = NormOptimal(Q=1.0, R=1e-6).design(tr.linearised())
    hist = run_trials(tr, law, lambda t: swing(t, 0.05), 10)
    assert np.all(np.diff(hist.sup_error) < 0)
    assert hist.sup_error[-1] < 1e-4 * hist.sup_error[0]
    # the same loop by hand: run_trials ran the nonlinear trial, not the model
    u = np.zeros((N, 1))
    yd = swing(tr.t_output, 0.05)
    for k in range(3):
        np.testing.assert_allclose(hist.e[k], yd - tr.response(u), rtol=0, atol=1e-14)
        u = law.update(u, yd - tr.response(u))


# ---------------------------------------------------------------------- the arm is one instance
def test_the_arm_through_the_generic_path_equals_simulate_trial():
    """The arm's ODE as a NonlinearPlant, sampled, under the sampled servo: the same trial as simulate_trial
    to 1e-12; and both equal a numpy RK4 loop of the ODE (an independent reference) to 1e-10."""
    from workbench.simulation.arm import TwoLinkArm

    arm = TwoLinkArm.suzuki(gravity=9.81)
    Ts = 0.012
    Kp, Kv = arm.design_gains(Ts)
    n, M = arm.default_substeps(Ts), 40
    K = np.zeros((2, 6))
    K[[0, 1], [0, 1]], K[[0, 1], [2, 3]] = Kp, Kv
    C = np.hstack([np.eye(4), np.zeros((4, 2))])
    generic = NonlinearPlant(arm.ode, C, nx=6, nu=2).discretize(Ts, substeps=n).with_state_feedback(K)
    x0 = np.r_[0.3, 0.8, 0.0, 0.0, 0.0, 0.0]
    rng = np.random.default_rng(8)
    U = Kp * np.array([0.4, 0.9]) + rng.normal(0, 3, (M, 2))
    ref = arm.simulate_trial(Ts, Kp, Kv, U, x0)
    tr = generic.trial(M, x0)
    X = tr.simulate(U)
    np.testing.assert_allclose(X, ref.x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(tr.response(U), np.hstack([ref.q[1:], ref.w[1:]]), rtol=1e-12, atol=1e-12)
    # the numpy loop: v held over the period, RK4 on the ODE evaluated numerically
    h, x, rows = Ts / n, x0.copy(), [x0]

    def ode(xx, vv):
        return np.asarray(arm.ode(xx, vv)).ravel()

    for i in range(M):
        v = U[i] - Kp * x[0:2] - Kv * x[2:4]
        for _ in range(n):
            k1 = ode(x, v)
            k2 = ode(x + 0.5 * h * k1, v)
            k3 = ode(x + 0.5 * h * k2, v)
            k4 = ode(x + h * k3, v)
            x = x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        rows.append(x)
    scale = np.max(np.abs(ref.x), axis=0)
    np.testing.assert_allclose(ref.x, np.array(rows), rtol=0, atol=1e-10 * np.max(scale))
    # the arm's own NonlinearPlant views
    assert arm.plant().nx == 6 and arm.plant().dt is None and np.array_equal(arm.plant().C, C)
    assert arm.servo_step(Ts, Kp, Kv) is arm.servo_step(Ts, Kp, Kv)
    np.testing.assert_array_equal(arm.servo_plant(Ts, Kp, Kv).trial(M, x0).simulate(U), ref.x)


# ---------------------------------------------------------------------- bad input
def test_bad_input_is_named():
    with pytest.raises(ArgumentTypeError, match=r"f could not be traced.*casadi"):
        NonlinearPlant(lambda x, u: [x[1], -x[0].sine()], [[1.0, 0.0]], 2, 1)
    with pytest.raises(ArgumentTypeError, match=r"f is not finite anywhere in its output\(s\) \[1\].*math"):
        NonlinearPlant(lambda x, u: [x[1], -math.sin(x[0]) + u[0]], [[1.0, 0.0]], 2, 1)
    with pytest.raises(DimensionError, match=r"f must return 2 value\(s\); got 3"):
        NonlinearPlant(lambda x, u: [x[1], x[0], u[0]], [[1.0, 0.0]], 2, 1)
    with pytest.raises(DimensionError, match=r"h \(the output matrix C\) must have shape"):
        NonlinearPlant(pendulum_rhs, [[1.0, 0.0, 0.0]], 2, 1)
    with pytest.raises(DimensionError, match=r"h must return 1 value\(s\); got 2"):
        NonlinearPlant(pendulum_rhs, lambda x: [x[0], x[1]], 2, 1, ny=1)
    with pytest.raises(DimensionError, match="x0"):
        NonlinearPlant(pendulum_rhs, [[1.0, 0.0]], 2, 1, x0=[0.0])
    with pytest.raises(ArgumentTypeError, match="casadi Function or a Python function"):
        NonlinearPlant("x' = u", [[1.0, 0.0]], 2, 1)
    plant = pendulum()
    with pytest.raises(TimeDomainError, match=r"continuous; sample it first with discretize"):
        plant.trial(10)
    with pytest.raises(TimeDomainError, match="already sampled"):
        plant.discretize(T).discretize(T)
    with pytest.raises(ChoiceError, match="method must be 'rk4' or 'cvodes'; got 'euler'"):
        plant.discretize(T, method="euler")
    with pytest.raises(OutOfRangeError, match=r"too coarse.*use substeps >= 5"):
        NonlinearPlant(lambda x, u: [-1e3 * x[0] + u[0]], [[1.0]], 1, 1).discretize(0.01, substeps=2)
    with pytest.raises(DimensionError, match=r"K must have shape \(1, 2\)"):
        plant.with_state_feedback([[1.0, 2.0, 3.0]])
    with pytest.raises(ArgumentTypeError, match="step must be a casadi Function"):
        NonlinearTrial(lambda x, u: x, [[1.0]], 10, T)
    tr = plant.discretize(T).trial(10)
    with pytest.raises(DimensionError, match=r"w must have shape \(10, 2\)"):
        tr.response(np.zeros((10, 1)), np.zeros((10, 1)))
    with pytest.raises(DimensionError, match=r"u must have shape \(10, 1\)"):
        tr.response(np.zeros((9, 1)))
