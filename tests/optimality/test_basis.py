"""Basis-function ILC (``workbench.BasisFunctionILC``) against independent references.

* The finite differences against ``numpy.polyder`` of polynomial references (exact up to degree ``n + 1``)
  and their second-order accuracy on a sine (the error ratio when the period halves).
* One update of each rule against the closed form solved by ``numpy.linalg.lstsq`` on a dense lifted
  matrix built here from the Markov parameters ``C A^(k-1) B`` (not ``workbench.lift``), with the basis
  from ``numpy.polyder`` (not the law's differences).
* A mass ``1/(m s^2)`` under a zero-order hold and a constant-acceleration reference: the exact input
  ``m a`` lies in the span of the basis, so ``theta`` reaches ``(0, m)`` (m read from the plant's Markov
  parameter ``C A B = 1/m``) and the error zero.
* A sampled stage ``1/(m s^2 + c s)``: ``theta`` against the first-order expansion of the zero-order hold's
  exact input, ``(c, m - c T/2, -m T/2)``.
* Extrapolation on a stage in a PD loop: after learning on one move, the first trial on a new move
  with ``Psi(r_new) theta`` has an error below 5 % of the feedback-only error, and NOILC's learned input
  (for the old move) does not.
* Bad inputs raise the workbench's errors, naming the problem.
"""

from __future__ import annotations

import numpy as np
import pytest

import workbench as wb
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    ChoiceError,
    DimensionError,
    NotDesignedError,
    OutOfRangeError,
)
from workbench.operators.basis import DERIVATIVES, derivative

T = 0.01


# --------------------------------------------------------------------------- the finite differences
@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_derivatives_are_exact_for_polynomials_of_degree_order_plus_one(order):
    rng = np.random.default_rng(order)
    coeffs = rng.standard_normal(order + 2)  # degree order + 1
    t = 0.3 + np.arange(40) * T
    got = derivative(np.polyval(coeffs, t), order, T)
    want = np.polyval(np.polyder(coeffs, order), t)
    # rounding of the samples grows like eps |x| / T^order: the tolerance says so
    tol = 1e3 * np.finfo(float).eps * np.abs(np.polyval(coeffs, t)).max() / T**order
    np.testing.assert_allclose(got, want, rtol=0, atol=tol)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_derivatives_are_second_order_at_every_sample(order):
    """Halving T divides the largest error (ends included) by about 4: the scheme's order is 2."""
    w = 3.0

    def worst(dt):
        t = np.arange(int(round(2.0 / dt)) + 1) * dt
        exact = w**order * np.sin(w * t + order * np.pi / 2)  # d^n/dt^n sin(w t)
        return np.max(np.abs(derivative(np.sin(w * t), order, dt) - exact))

    ratio = worst(0.01) / worst(0.005)
    assert 3.5 < ratio < 4.5, ratio


def test_a_derivative_needs_order_plus_two_samples():
    with pytest.raises(DimensionError, match="at least 6 samples"):
        derivative(np.arange(5.0), 4, T)


# --------------------------------------------------------------------------- one update, closed form
def dense_lifted(plant: wb.Plant, N: int) -> np.ndarray:
    """G[i, l] = h_(i - l + r) from h_k = C A^(k-1) B (numpy only; relative degree r = 1 here)."""
    A, B, C = plant.A, plant.B, plant.C
    h = [float((C @ np.linalg.matrix_power(A, k) @ B)[0, 0]) for k in range(N)]  # h_(k+1) = C A^k B
    G = np.zeros((N, N))
    for i in range(N):
        for j in range(i + 1):
            G[i, j] = h[i - j]
    return G


BASES = ["position", "velocity", "acceleration"]


@pytest.fixture(scope="module")
def small():
    plant = wb.Plant.from_tf([0.5, -0.15], np.polymul([1.0, -0.8], [1.0, -0.5]), T)  # relative degree 1
    N = 40
    lifted = wb.lift(plant, N)
    quadratic = np.array([-3.0, 1.0, 0.5])
    t = lifted.t_output
    # position, velocity, acceleration of a quadratic: the differences are exact (degree <= order + 1)
    Psi = np.column_stack([np.polyval(np.polyder(quadratic, n), t) for n in (0, 1, 2)])
    e = np.random.default_rng(1).standard_normal((N, 1))
    return lifted, dense_lifted(plant, N), np.polyval(quadratic, t)[:, None], Psi, e


def test_the_dense_reference_matrix_is_the_lifted_one(small):
    lifted, G, *_ = small
    np.testing.assert_allclose(lifted.G, G, rtol=0, atol=1e-14)


def test_inverse_update_is_the_least_squares_step(small):
    lifted, G, ref, Psi, e = small
    op = wb.BasisFunctionILC(bases=BASES, rule="inverse").design(lifted, ref)
    np.testing.assert_allclose(op.basis_, Psi, rtol=1e-10, atol=0)
    u0 = np.zeros((lifted.N, 1))
    u1 = op.update(u0, e)
    want = np.linalg.lstsq(G @ Psi, e[:, 0], rcond=None)[0]
    np.testing.assert_allclose(op.theta_, want, rtol=1e-10, atol=0)
    np.testing.assert_allclose(u1[:, 0], Psi @ want, rtol=1e-10, atol=1e-12 * np.abs(Psi @ want).max())


def test_norm_optimal_update_is_the_weighted_minimiser(small):
    """min ||e - G Psi d||_Q^2 + ||d||_R^2 as the stacked least squares [sqrt(Q) G Psi; sqrt(R)] d = [sqrt(Q) e; 0]."""
    lifted, G, ref, Psi, e = small
    N = lifted.N
    q = np.linspace(0.5, 2.0, N)
    Rd = np.array([1e-3, 1e-4, 1e-6])
    op = wb.BasisFunctionILC(bases=BASES, Q=q, R=Rd, gain=0.7).design(lifted, ref)
    theta0 = np.array([0.1, -0.2, 0.01])
    u0 = (Psi @ theta0)[:, None]
    op.update(u0, e)
    A = np.vstack([np.sqrt(q)[:, None] * (G @ Psi), np.diag(np.sqrt(Rd))])
    b = np.concatenate([np.sqrt(q) * e[:, 0], np.zeros(3)])
    step = np.linalg.lstsq(A, b, rcond=None)[0]
    np.testing.assert_allclose(op.theta_, theta0 + 0.7 * step, rtol=1e-10, atol=0)
    assert op.off_basis_ < 1e-12 * np.linalg.norm(u0)


def test_lifted_matrix_has_the_rank_of_the_basis(small):
    lifted, G, ref, Psi, e = small
    L0, L1 = wb.BasisFunctionILC(bases=BASES, rule="inverse").design(
        lifted, ref).lifted_matrices()
    assert L1 is None and np.linalg.matrix_rank(L0) == 3
    np.testing.assert_allclose(L0, Psi @ np.linalg.pinv(G @ Psi), rtol=0, atol=1e-9 * np.abs(L0).max())


# --------------------------------------------------------------------------- a mass: the exact inverse in the span
def test_mass_learns_its_mass_and_tracks_exactly():
    m, N, a = 2.5, 100, 3.0
    cont = wb.Plant.from_tf([1.0], [m, 0.0, 0.0])
    mass = 1.0 / float((cont.C @ cont.A @ cont.B)[0, 0])  # from the plant: C A B = 1/m
    lifted = wb.lift(cont.discretize(T), N)
    ref = 0.5 * a * lifted.t_output**2  # constant acceleration a: the ZOH input m a is exact
    for rule, trials, tol in (("inverse", 1, 1e-9), ("norm_optimal", 25, 1e-6)):
        R = 0.0 if rule == "inverse" else 0.02  # a damped step: geometric convergence to the same optimum
        op = wb.BasisFunctionILC(bases=["velocity", "acceleration"], rule=rule, R=R)
        h = wb.run_trials(lifted, op, ref, n_trials=trials + 1)
        assert op.theta_[1] == pytest.approx(mass, rel=tol)
        assert abs(op.theta_[0]) < tol * mass
        assert h.sup_error[-1] < tol * h.sup_error[0]
        assert np.all(np.diff(h.l2_error) <= 1e-12 * h.l2_error[0])  # monotone on the model


def test_a_sampled_stage_learns_its_physical_gains():
    """m y'' + c y' = u under a zero-order hold: u(i) acts around t_i + T/2 while the basis is evaluated at the
    paired output time t_(i+1), so to first order in T the exact input u*(t - T/2) = m a + c v - (T/2)(m j + c a)
    gives theta = (c, m - c T/2, -m T/2) for (velocity, acceleration, jerk); the remainder is O(T^2)."""
    m, c, dt = 2.0, 5.0, 2e-3
    lifted = wb.lift(wb.Plant.from_tf([1.0], [m, c, 0.0]).discretize(dt), 300)
    op = wb.BasisFunctionILC(bases=["velocity", "acceleration", "jerk"], rule="inverse")
    h = wb.run_trials(lifted, op, septic(lifted.t_output, 1.0, 0.05, 0.4), n_trials=3)
    assert op.theta_[0] == pytest.approx(c, rel=1e-4)
    assert op.theta_[1] == pytest.approx(m - c * dt / 2, rel=1e-4)
    assert op.theta_[2] == pytest.approx(-m * dt / 2, rel=1e-2)  # the O(T^2) remainder is relatively larger here
    assert h.l2_error[-1] < 1e-5 * h.l2_error[0]


# --------------------------------------------------------------------------- extrapolation to a new reference
def septic(t, amplitude, t0, t_move):
    """A rest-to-rest move (zero velocity, acceleration and jerk at both ends)."""
    s = np.clip((t - t0) / t_move, 0.0, 1.0)
    return amplitude * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7)


def test_the_learned_coefficients_extrapolate_and_noilc_must_relearn():
    """A stage 1/(m s^2 + c s) in a PD loop (the loop tracks r; the learned force is added at the plant
    input, so the error is the loop's error minus the learned part's response)."""
    m, c, N, dt = 2.0, 5.0, 300, 2e-3
    stage = wb.Plant.from_tf([1.0], [m, c, 0.0])
    K = wb.PID(kp=400.0, kd=40.0, tf=2e-3)
    at_input = wb.lift(wb.ClosedLoop(stage, K, learn_at="input", dt=dt), N)
    at_ref = wb.lift(wb.ClosedLoop(stage, K, learn_at="reference", dt=dt), N)
    t = at_input.t_output
    r1, r2 = septic(t, 1.0, 0.05, 0.4)[:, None], septic(t, -0.3, 0.1, 0.25)[:, None]
    e1, e2 = r1 - at_ref.response(r1), r2 - at_ref.response(r2)  # the feedback's own errors
    op = wb.BasisFunctionILC(bases=["velocity", "acceleration", "jerk"], rule="inverse").design(at_input, r1)
    h1 = wb.run_trials(at_input, op, e1, n_trials=5)
    learned = h1.l2_error[-1] / h1.l2_error[0]  # what the basis achieved on the move it learned
    assert learned < 0.05
    noilc = wb.NormOptimal(Q=1.0, R=1e-6).design(at_input)
    hn = wb.run_trials(at_input, noilc, e1, n_trials=5)
    assert hn.l2_error[-1] < 0.1 * hn.l2_error[0]  # NOILC has learned its move too ...
    op.retarget(r2)
    first_basis = np.linalg.norm(e2 - at_input.apply(op.feedforward()))
    first_noilc = np.linalg.norm(e2 - at_input.apply(noilc.update(hn.u[-1], hn.e[-1])))
    feedback = np.linalg.norm(e2)
    GPsi = at_input.G @ op.basis_
    best = np.linalg.norm(e2[:, 0] - GPsi @ np.linalg.lstsq(GPsi, e2[:, 0], rcond=None)[0])  # best theta for r2
    assert best < 1e-3 * feedback  # the basis can represent the new move's feedforward ...
    assert first_basis <= 1.5 * best  # ... and the coefficients learned on r1 nearly reach it: no relearning
    assert first_noilc > feedback  # NOILC's input for r1 is worse on r2 than no feedforward at all


def test_retarget_to_a_trial_of_another_length_keeps_theta():
    plant = wb.Plant.from_tf([1.0], [1.0, 2.0, 0.0]).discretize(T)
    op = wb.BasisFunctionILC(bases=["velocity", "acceleration"], rule="inverse")
    short, long = wb.lift(plant, 50), wb.lift(plant, 80)
    wb.run_trials(short, op, septic(short.t_output, 1.0, 0.0, 0.4), n_trials=2)
    theta = op.theta_.copy()
    ref = septic(long.t_output, 2.0, 0.1, 0.5)
    op.retarget(ref, lifted=long)
    assert op.lifted_ is long and np.array_equal(op.theta_, theta)
    np.testing.assert_allclose(op.feedforward()[:, 0], op.basis_ @ theta, rtol=0, atol=0)
    np.testing.assert_allclose(op.basis_[:, 1], derivative(ref, 2, T), rtol=0, atol=0)


def test_callable_and_array_bases():
    plant = wb.Plant.from_tf([1.0], [1.0, 2.0, 0.0]).discretize(T)
    lifted = wb.lift(plant, 60)
    ref = septic(lifted.t_output, 1.0, 0.0, 0.5)

    def coulomb(t, r):
        return np.tanh(derivative(r, 1, T) / 0.05)

    ramp = np.linspace(0.0, 1.0, 60)
    op = wb.BasisFunctionILC(bases=["acceleration", coulomb, ramp], rule="inverse").design(lifted, ref)
    assert op.basis_names_ == ["acceleration", "coulomb", "bases[2]"]
    np.testing.assert_array_equal(op.basis_[:, 2], ramp)
    np.testing.assert_allclose(op.basis_[:, 1], np.tanh(derivative(ref, 1, T) / 0.05), rtol=0, atol=0)


# --------------------------------------------------------------------------- bad inputs
@pytest.fixture(scope="module")
def trial():
    return wb.lift(wb.Plant.from_tf([1.0], [1.0, 2.0, 0.0]).discretize(T), 30)


def test_bad_constructor_arguments():
    B = wb.BasisFunctionILC
    with pytest.raises(ChoiceError, match="'accel'.*" + ".*".join(DERIVATIVES)):
        B(bases=["accel"])
    with pytest.raises(ArgumentTypeError, match="bases must be a list"):
        B(bases="acceleration")
    with pytest.raises(ArgumentError, match="empty"):
        B(bases=[])
    with pytest.raises(ArgumentError, match="twice"):
        B(bases=["velocity", "velocity"])
    with pytest.raises(ChoiceError, match="rule"):
        B(rule="gradient")
    with pytest.raises(ArgumentError, match="rule='inverse'"):
        B(rule="inverse", R=1e-3)
    with pytest.raises(OutOfRangeError, match="R must be"):
        B(R=-1.0)
    with pytest.raises(OutOfRangeError, match="Q must be"):
        B(Q=0.0)
    with pytest.raises(OutOfRangeError, match="gain"):
        B(gain=0.0)
    with pytest.raises(OutOfRangeError, match=r"gain must be in \(0, 2\)"):
        B(gain=2.0)  # |1 - gain| = 1: no contraction on the model


def test_bad_designs_are_named(trial):
    t = trial.t_output
    ref = septic(t, 1.0, 0.0, 0.2)
    with pytest.raises(ArgumentError, match="needs the reference"):
        wb.BasisFunctionILC().design(trial)
    with pytest.raises(ArgumentError, match=r"\['velocity', 'acceleration'\] are zero"):
        wb.BasisFunctionILC(bases=["position", "velocity", "acceleration"]).design(trial, np.full(30, 0.3))
    with pytest.raises(ArgumentError, match="rank deficient"):
        wb.BasisFunctionILC(bases=["velocity", 2.0 * derivative(ref, 1, T)]).design(trial, ref)
    # the acceleration of a ramp is zero (numpy.polyder of a degree-1 polynomial); its finite differences are
    # round-off (~1e-12), which the column normalisation would blow up into a coefficient of ~1e14
    ramp = np.polyval([np.pi, 0.3], t)
    assert not np.any(np.polyval(np.polyder([np.pi, 0.3], 2), t))
    with pytest.raises(ArgumentError, match=r"\['acceleration'\] are zero"):
        wb.BasisFunctionILC(bases=["velocity", "acceleration"], rule="inverse").design(trial, ramp)
    with pytest.raises(ArgumentError, match=r"\['velocity', 'snap'\] are zero"):
        wb.BasisFunctionILC(bases=["position", "velocity", "snap"]).design(trial, np.full(30, np.pi))
    # two columns independent only at 1e-9 (condition ~1e9 of the unit columns): refused, not solved
    near = derivative(ref, 1, T) + 1e-9 * np.sin(40.0 * t)
    with pytest.raises(ArgumentError, match="rank deficient"):
        wb.BasisFunctionILC(bases=["velocity", near]).design(trial, ref)
    with pytest.raises(DimensionError, match="at least 6 samples"):
        wb.BasisFunctionILC(bases=["snap"]).design(wb.lift(trial.plant, 4), ref[:4])
    with pytest.raises(DimensionError, match="bases\\[1\\] is a fixed array of 29"):
        wb.BasisFunctionILC(bases=["velocity", np.ones(29)]).design(trial, ref)
    with pytest.raises(DimensionError, match="bases\\[0\\]\\(t, r\\) must return 30"):
        wb.BasisFunctionILC(bases=[lambda t, r: r[:-1]]).design(trial, ref)
    with pytest.raises(DimensionError, match="Q has 10 per-sample"):
        wb.BasisFunctionILC(Q=np.ones(10)).design(trial, ref)
    with pytest.raises(DimensionError, match="R must be a scalar, 2 diagonal"):
        wb.BasisFunctionILC(bases=["velocity", "acceleration"], R=[1.0, 2.0, 3.0]).design(trial, ref)
    with pytest.raises(NotDesignedError, match="retarget"):
        wb.BasisFunctionILC().retarget(ref)
    op = wb.BasisFunctionILC(bases=["velocity", "acceleration"]).design(trial, ref)
    with pytest.raises(DimensionError, match="theta must have 2 entries"):
        op.feedforward([1.0, 2.0, 3.0])


# --------------------------------------------------------------------------- the study
def series_of_inverse(plant: wb.Plant, order: int) -> np.ndarray:
    """Taylor coefficients c_0..c_order of 1/P(s) at s = 0 from the state-space matrices (numpy only): for one input
    and one output with D = 0, den = det(sI - A) and num = C adj(sI - A) B = det(sI - A + B C) - det(sI - A);
    den(s) = num(s) q(s) + O(s^(order+1)) is solved for q term by term."""
    den = np.poly(plant.A)
    num = np.poly(plant.A - plant.B @ plant.C) - den
    num, den = np.trim_zeros(num, "f")[::-1], den[::-1]  # ascending powers
    num = np.pad(num, (0, order + 1))[: order + 1]
    den = np.pad(den, (0, order + 1))[: order + 1]
    q = np.zeros(order + 1)
    for j in range(order + 1):
        q[j] = (den[j] - num[1:j + 1][::-1] @ q[:j]) / num[0]
    return q


def test_physical_gains_are_the_series_of_the_plants_inverse():
    from workbench.problems import load_problem
    from workbench.studies.basis import feedforward_gains

    prob = load_problem("basis_functions")
    two = {k: float(prob.get(f"two_mass.{k}")) for k in ("Jm", "k", "c", "bm", "bl")}
    for table, Jl in (("plant", "Jl"), ("true_plant", "Jl_true")):
        gains = feedforward_gains(Jl=float(prob.get(f"two_mass.{Jl}")), **two)
        q = series_of_inverse(prob.plant(table), 4)
        assert abs(q[0]) < 1e-9 * abs(q[1])  # no position term: a rigid-body mode
        np.testing.assert_allclose([gains[b] for b in ("velocity", "acceleration", "jerk", "snap")], q[1:], rtol=1e-8)


def test_study_extrapolates_on_the_true_machine():
    from workbench.studies import basis

    res = basis.study()
    s, runs = res["setup"], res["runs"]
    fb_new = s["feedback_l2"][1]
    for name in ("basis ILC (inverse)", "basis ILC (norm-optimal)"):
        r = runs[name]
        assert r["h2"].l2_error[0] < 0.02 * fb_new  # trial 1 on the new move: extrapolated
        assert r["parameter_radius"] < 1
        # the inertia term of the TRUE machine (not the model's), from the physics, within 1 %
        assert r["theta1"][1] == pytest.approx(s["gains_true"]["acceleration"], rel=1e-2)
        np.testing.assert_array_equal(r["theta2"].shape, (4,))
    assert runs["NOILC"]["h2"].l2_error[0] > fb_new  # its input for the old move is worse than none
    assert runs["NOILC"]["h2"].l2_error[-1] < 1e-3 * runs["NOILC"]["h2"].l2_error[0]  # ... until it relearns
    assert [row["verdict"] for row in basis.check()] == ["converges", "converges"]


def test_a_refused_retarget_keeps_the_law_and_theta(trial):
    """retarget to a task the basis cannot describe (a constant: its velocity is zero) raises and leaves theta_,
    the basis and the design as they were."""
    t = trial.t_output
    op = wb.BasisFunctionILC(bases=["velocity", "acceleration"], rule="inverse")
    wb.run_trials(trial, op, septic(t, 1.0, 0.0, 0.2), n_trials=2)
    theta, basis, lifted = op.theta_.copy(), op.basis_.copy(), op.lifted_
    assert np.any(theta != 0)
    with pytest.raises(ArgumentError, match="are zero"):
        op.retarget(np.full(30, 0.5))
    assert op.is_designed and op.lifted_ is lifted
    np.testing.assert_array_equal(op.theta_, theta)
    np.testing.assert_array_equal(op.basis_, basis)


def test_retarget_feedforward_is_theta_times_the_polynomial_derivatives():
    """After retarget to a quadratic reference, feedforward() against theta . (polyder of it, of order 1 and 2)
    from numpy: the finite differences of order n are exact for degree <= n + 1 (module docstring)."""
    plant = wb.Plant.from_tf([1.0], [1.0, 2.0, 0.0]).discretize(T)
    short, long = wb.lift(plant, 40), wb.lift(plant, 70)
    op = wb.BasisFunctionILC(bases=["velocity", "acceleration"], rule="inverse")
    wb.run_trials(short, op, septic(short.t_output, 1.0, 0.0, 0.3), n_trials=2)
    theta = op.theta_.copy()
    quad = [2.0, -1.5, 0.4]
    t = long.t_output
    op.retarget(np.polyval(quad, t), lifted=long)
    want = theta[0] * np.polyval(np.polyder(quad, 1), t) + theta[1] * np.polyval(np.polyder(quad, 2), t)
    np.testing.assert_allclose(op.feedforward()[:, 0], want, rtol=0, atol=1e-9 * np.abs(want).max())
