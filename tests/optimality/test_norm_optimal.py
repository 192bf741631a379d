"""Optimality of the norm-optimal programmes, against references that do not share our code.

* the closed form ``(G^T Q G + R)^-1 G^T Q e`` with ``G`` built by explicit loops
  (``tests/reference.lifted_plant``) and numpy's dense solve;
* a second solver (OSQP with polishing) on an independently written cvxpy programme over the
  same reference ``G``;
* the dense and the sparse formulations against each other, and the banded KKT solve against
  the Cholesky one;
* the certificates (our own KKT arithmetic) below 1e-6, and NOILC's theory (the error norm on
  the model never increases; every constraint holds at every trial) over random plants.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.reference import lifted_plant
from tests.strategies import stable_discrete_plants
from workbench import (
    Bounds,
    DimensionError,
    InaccurateSolutionWarning,
    InfeasibleError,
    NormOptimal,
    NotDesignedError,
    Plant,
    SolverFailure,
    WorkbenchError,
    lift,
    vec,
)
from workbench.convex import ConvexProgramme
from workbench.exceptions import ArgumentError, ArgumentTypeError, ChoiceError, OutOfRangeError

DT = 0.01
KB = Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], [[0.0, 1.0]], name="Kim-Bien").discretize(DT)
KB2 = Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], np.eye(2), name="Kim-Bien pos+vel").discretize(DT)
# relative degree 2 (position output of a double integrator-like plant) and 0 (a direct feedthrough)
R2 = Plant.from_tf([1.0], [1.0, 3.0, 3.0, 1.0]).discretize(DT)
R0 = Plant.from_ss([[0.9]], [[1.0]], [[0.5]], [[0.3]], dt=DT, name="feedthrough")


def reference_G(plant: Plant, N: int) -> np.ndarray:
    if plant.relative_degree == 0:
        h = np.vstack([plant.D[None], np.array([plant.C @ np.linalg.matrix_power(plant.A, k) @ plant.B
                                                 for k in range(N)])])
        G = np.zeros((N * plant.ny, N * plant.nu))
        for i in range(N):
            for j in range(i + 1):
                G[i, j] = h[i - j][0, 0]
        return G
    return lifted_plant(plant.A, plant.B, plant.C, N, plant.relative_degree)


def closed_form(G, e, Qd, R, S=None, u=None):
    """du = (G^T Q G + R + S)^-1 (G^T Q e - S u) with diagonal Q (a vector)."""
    H = G.T @ (Qd[:, None] * G) + R * np.eye(G.shape[1])
    rhs = G.T @ (Qd * e)
    if S is not None:
        H = H + S * np.eye(G.shape[1])
        rhs = rhs - S * u
    return np.linalg.solve(H, rhs)


def data(N, nu, ny, seed=0, scale=1.0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((N, nu)) * 0.1, scale * rng.standard_normal((N, ny))


# ----------------------------------------------------------------------------- unconstrained
@pytest.mark.parametrize("plant", [KB, KB2, R2, R0], ids=["r1", "simo", "r2", "r0"])
@pytest.mark.parametrize("formulation", ["dense", "sparse"])
def test_unconstrained_update_equals_closed_form(plant, formulation):
    N = 120
    G = reference_G(plant, N)
    u, e = data(N, plant.nu, plant.ny, seed=1)
    Qd = np.tile([1.0, 0.3][: plant.ny], N)
    op = NormOptimal(Q=[1.0, 0.3][: plant.ny], R=1e-4, formulation=formulation).design(lift(plant, N))
    assert op.method_ == ("cholesky" if formulation == "dense" else "banded")
    du = vec(op.update(u, e) - u)
    ref = closed_form(G, vec(e), Qd, 1e-4)
    np.testing.assert_allclose(du, ref, rtol=0, atol=1e-8 * np.abs(ref).max())
    assert op.certificate_.max_residual < 1e-10
    # the predicted error is e - G du
    np.testing.assert_allclose(vec(op.predicted_error_), vec(e) - G @ ref, atol=1e-8 * np.abs(e).max())


def test_cvxpy_solution_of_the_unconstrained_programme_equals_closed_form():
    """The same programme handed to clarabel (no fast path) gives the closed form to 1e-8."""
    N = 150
    for form in ("dense", "sparse"):
        op = NormOptimal(Q=1.0, R=1e-3, S=1e-2, formulation=form).design(lift(KB, N))
        u, e = data(N, 1, 1, seed=2)
        sol = ConvexProgramme(op.programme_).solve(vec(u), vec(e))
        ref = closed_form(reference_G(KB, N), vec(e), np.ones(N), 1e-3, S=1e-2, u=vec(u))
        got = op.programme_.input_of(sol.z)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8 * np.abs(ref).max())
        np.testing.assert_allclose(vec(op.update(u, e) - u), ref, rtol=0, atol=1e-10 * np.abs(ref).max())
        assert sol.certificate.max_residual < 1e-6


def test_per_sample_weights():
    """Q zero on the first 20 samples (a free transient) and R growing along the trial."""
    N = 100
    Qs = np.ones(N)
    Qs[:20] = 0.0
    Rs = np.linspace(1e-4, 1e-2, N)
    G = reference_G(KB, N)
    u, e = data(N, 1, 1, seed=3)
    op = NormOptimal(Q=Qs, R=Rs[:, None]).design(lift(KB, N))
    H = G.T @ (Qs[:, None] * G) + np.diag(Rs)
    ref = np.linalg.solve(H, G.T @ (Qs * vec(e)))
    np.testing.assert_allclose(vec(op.update(u, e) - u), ref, rtol=0, atol=1e-8 * np.abs(ref).max())


def test_banded_solve_equals_cholesky_on_a_longer_trial():
    N = 1500
    u, e = data(N, 1, 1, seed=4)
    lifted = lift(R2, N)
    a = NormOptimal(Q=1.0, R=1e-3, formulation="dense").design(lifted).update(u, e)
    b_op = NormOptimal(Q=1.0, R=1e-3, formulation="sparse").design(lifted)
    b = b_op.update(u, e)
    np.testing.assert_allclose(b - u, a - u, rtol=0, atol=1e-8 * np.abs(a - u).max())
    assert b_op.method_ in ("banded", "riccati")  # the sweep once numba is loaded (test_riccati_sweep_is_...)
    if b_op.method_ == "banded":
        assert b_op._solver.kl <= 3 * (R2.nx + R2.nu)  # banded: no dense N x N matrix


@pytest.mark.parametrize("numba", ["loaded", "cold", "off"])
def test_unconstrained_long_trial_runs_the_riccati_sweep_when_compiled(numba, monkeypatch):
    """Long trials take the compiled Riccati sweep (numba loaded, or a trial past COLD_MIN_SAMPLES); a short
    trial before numba is loaded, or WORKBENCH_NO_JIT, the banded KKT solve; every path the same update."""
    from workbench import _jit, _sim_kernels

    if numba != "off" and not _jit.available():
        pytest.skip("numba is not installed")
    N = 1200
    if numba == "cold":
        monkeypatch.setattr(_jit, "loaded", lambda: False)
    if numba == "off":
        monkeypatch.setenv("WORKBENCH_NO_JIT", "1")
    u, e = data(N, 1, 1, seed=14)
    lifted = lift(R2, N)
    op = NormOptimal(Q=1.0, R=1e-3, S=1e-4).design(lifted)
    assert op.method_ == ("riccati" if numba == "loaded" else "banded")
    assert op.backend_ == op.method_
    ref = NormOptimal(Q=1.0, R=1e-3, S=1e-4, formulation="dense").design(lifted).update(u, e)
    np.testing.assert_allclose(op.update(u, e) - u, ref - u, rtol=0, atol=1e-8 * np.abs(ref - u).max())
    assert op.certificate_.max_residual < 1e-8
    if numba == "cold":  # a trial long enough is worth the import
        monkeypatch.setattr(_sim_kernels, "COLD_MIN_SAMPLES", N)
        assert NormOptimal(Q=1.0, R=1e-3).design(lifted).method_ == "riccati"


def test_lifted_matrices_only_for_the_linear_law():
    lifted = lift(KB, 50)
    L0, L1 = NormOptimal(Q=1.0, R=1e-3).design(lifted).lifted_matrices()
    G = reference_G(KB, 50)
    np.testing.assert_allclose(L0, np.linalg.solve(G.T @ G + 1e-3 * np.eye(50), G.T), atol=1e-9 * np.abs(L0).max())
    assert L1 is None
    with pytest.raises(WorkbenchError, match="not a linear law"):
        NormOptimal(Q=1.0, R=1e-3, bounds=(-1, 1)).design(lifted).lifted_matrices()
    with pytest.raises(WorkbenchError, match="affine"):
        NormOptimal(Q=1.0, R=1e-3, S=1.0).design(lifted).lifted_matrices()


# ----------------------------------------------------------------------------- constrained
def constrained_ops(N, formulation, reference=None):
    F = np.zeros((1, N))
    F[0, :] = 1.0 / N  # the mean input
    return NormOptimal(
        Q=1.0, R=1e-4, bounds=(-0.8, 0.9), rate_bounds=(-0.05, 0.05), output_bounds=(-0.5, 0.4),
        inequalities=(F, np.array([0.2])), formulation=formulation,
    )


@pytest.mark.parametrize("formulation", ["dense", "sparse"])
def test_constrained_certificate_and_constraints(formulation):
    N = 150
    lifted = lift(KB, N)
    ref = 0.45 * np.sin(np.linspace(0, 2 * np.pi, N))[:, None]
    op = constrained_ops(N, formulation).design(lifted, reference=ref)
    assert op.method_ == "cvxpy" and op.formulation_ == formulation
    u = np.zeros((N, 1))
    for _ in range(3):
        e = ref - lifted.response(u)
        u = op.update(u, e)
        cert = op.certificate_
        assert op.status_ == "optimal"
        assert cert.max_residual < 1e-6, cert
        y = lifted.response(u)
        assert u.min() >= -0.8 - 1e-7 and u.max() <= 0.9 + 1e-7
        assert np.abs(np.diff(u[:, 0])).max() <= 0.05 + 1e-7
        assert y.min() >= -0.5 - 1e-7 and y.max() <= 0.4 + 1e-7
        assert u.mean() <= 0.2 + 1e-7
    assert sum(cert.active.values()) > 0  # the bounds do bite (the reference peaks above 0.4)


def test_dense_and_sparse_formulations_agree():
    N = 120
    lifted = lift(KB2, N)
    ref = np.column_stack([np.sin(np.linspace(0, 2 * np.pi, N)), np.zeros(N)])
    ops = {f: NormOptimal(Q=[1.0, 1e-2], R=1e-4, bounds=(-0.6, 0.6), formulation=f).design(lifted) for f in ("dense", "sparse")}
    u = np.zeros((N, 1))
    e = ref - lifted.response(u)
    for op in ops.values():
        op.update(u, e)
    J = {f: op.objective_ for f, op in ops.items()}
    assert abs(J["dense"] - J["sparse"]) <= 1e-8 * abs(J["dense"])
    for op in ops.values():
        assert op.certificate_.max_residual < 1e-6


def test_constrained_optimum_against_osqp_on_an_independent_programme():
    """OSQP (polished) on a programme written here from the loop-built G: objective to 1e-6."""
    N = 100
    G = reference_G(KB, N)
    rng = np.random.default_rng(7)
    uk = np.clip(0.1 * rng.standard_normal(N), -0.4, 0.4)
    ek = 2.0 * np.sin(np.linspace(0, 3 * np.pi, N)) + 0.1 * rng.standard_normal(N)
    du = cp.Variable(N)
    u_next = uk + du
    prob = cp.Problem(
        cp.Minimize(cp.sum_squares(ek - G @ du) + 1e-3 * cp.sum_squares(du)),
        [u_next >= -0.4, u_next <= 0.5, cp.abs(u_next[1:] - u_next[:-1]) <= 0.02],
    )
    prob.solve(solver="OSQP", eps_abs=1e-10, eps_rel=1e-10, polishing=True, max_iter=200000)
    assert prob.status == "optimal"
    op = NormOptimal(Q=1.0, R=1e-3, bounds=(-0.4, 0.5), rate_bounds=(-0.02, 0.02), formulation="sparse")
    op.design(lift(KB, N)).update(uk[:, None], ek[:, None])
    assert abs(op.objective_ - prob.value) <= 1e-6 * abs(prob.value)
    assert op.certificate_.max_residual < 1e-6
    assert op.certificate_.active["input bounds"] + op.certificate_.active["rate bounds"] > 5


def test_programme_is_built_once_and_is_dpp():
    N = 80
    op = NormOptimal(Q=1.0, R=1e-3, bounds=(-1, 1), solver="CLARABEL").design(lift(KB, N))  # the cvxpy path
    prob = op._solver.problem
    assert prob.is_dpp()
    u, e = data(N, 1, 1)
    op.update(u, e)
    op.update(u, 2 * e)
    assert op._solver.problem is prob


def test_solver_choice_is_honoured():
    N = 60
    u, e = data(N, 1, 1, seed=9)
    a = NormOptimal(Q=1.0, R=1e-3, bounds=(-0.1, 0.1), solver="CLARABEL").design(lift(KB, N))
    b = NormOptimal(Q=1.0, R=1e-3, bounds=(-0.1, 0.1), solver="OSQP",
                    solver_options={"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True}).design(lift(KB, N))
    a.update(u, e)
    b.update(u, e)
    assert abs(a.objective_ - b.objective_) <= 1e-6 * a.objective_
    with pytest.raises(SolverFailure, match="not installed"):
        NormOptimal(Q=1.0, R=1e-3, bounds=(-1, 1), solver="NOSUCH").design(lift(KB, N))


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")  # cvxpy's own UserWarning beside ours
def test_solver_status_is_read_not_trusted():
    """cvxpy does not raise on a failed solve; we do (with the status), and warn on inaccuracy."""
    N = 100
    lifted = lift(KB, N)
    u, e = np.zeros((N, 1)), 5.0 * np.ones((N, 1))
    op = NormOptimal(Q=1.0, R=1e-4, bounds=(-1, 1), solver_options={"max_iter": 1}).design(lifted)
    with pytest.raises(SolverFailure, match="'user_limit'.*max_iter"):
        op.update(u, e)
    op = NormOptimal(Q=1.0, R=1e-4, bounds=(-1, 1), solver_options={"max_iter": 5}).design(lifted)
    with pytest.warns(InaccurateSolutionWarning, match="optimal_inaccurate"):
        op.update(u, e)
    assert op.status_ == "optimal_inaccurate"


# ----------------------------------------------------------------------------- bad input
def test_infeasible_constraints_name_the_families():
    N = 50
    lifted = lift(KB, N)
    with pytest.raises(InfeasibleError, match="lower 1 > upper 0.5 at sample 0"):
        NormOptimal(bounds=(1.0, 0.5)).design(lifted)
    # inputs held at >= 0.5 drive the (positive-gain) output above 0.01
    ref = np.zeros((N, 1))
    op = NormOptimal(bounds=(0.5, 1.0), output_bounds=(-1.0, 0.01)).design(lifted, reference=ref)
    with pytest.raises(InfeasibleError, match="input bounds and output bounds cannot be met"):
        u = np.full((N, 1), 0.7)
        op.update(u, ref - lifted.response(u))
    assert issubclass(InfeasibleError, SolverFailure)


def test_bad_weights_and_arguments():
    lifted = lift(KB, 30)
    with pytest.raises(OutOfRangeError, match="positive semidefinite"):
        NormOptimal(Q=-1.0)  # refused by the constructor
    with pytest.raises(OutOfRangeError, match="R must be >= 0"):
        NormOptimal(R=-1.0)
    with pytest.raises(OutOfRangeError, match="positive semidefinite"):
        NormOptimal(Q=[[1.0, 0.0], [0.0, -1.0]]).design(lift(KB2, 30))  # a 2-D weight: checked at design
    with pytest.raises(DimensionError, match="symmetric"):
        NormOptimal(Q=[[1.0, 0.5], [0.0, 1.0]]).design(lift(KB2, 30))
    with pytest.raises(DimensionError, match="Q must be"):
        NormOptimal(Q=np.ones(7)).design(lifted)
    with pytest.raises(ArgumentError, match="needs the reference"):
        NormOptimal(output_bounds=(-1, 1)).design(lifted)
    with pytest.raises(DimensionError, match="inequalities F"):
        NormOptimal(inequalities=(np.ones((2, 5)), np.ones(2))).design(lifted)
    with pytest.raises(ArgumentTypeError, match="bounds must be"):
        NormOptimal(bounds=3.0)
    with pytest.raises(DimensionError, match="bounds must be"):
        NormOptimal(bounds=(1.0, 2.0, 3.0))
    with pytest.raises(ChoiceError, match="formulation"):
        NormOptimal(formulation="fast")
    with pytest.raises(NotDesignedError):
        NormOptimal().certificate_  # noqa: B018
    with pytest.raises(SolverFailure, match="positive definite"):
        NormOptimal(Q=0.0, R=0.0).design(lifted)
    assert isinstance(NormOptimal(bounds=Bounds(-1, 1)).bounds, Bounds)


# ----------------------------------------------------------------------------- the theory
@st.composite
def noilc_cases(draw):
    plant = draw(stable_discrete_plants(max_states=3, max_outputs=2, relative_degree_one=True))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.1, 2.0, plant.ny)
    r = 10.0 ** rng.uniform(-5, -1)
    lo, hi = -rng.uniform(0.05, 2.0), rng.uniform(0.05, 2.0)
    rate = rng.uniform(0.01, 1.0)
    return plant, q, r, (lo, hi), rate, seed


@settings(max_examples=15, deadline=None)
@given(noilc_cases())
def test_noilc_error_never_increases_and_constraints_hold(case):
    """On the model, u_{k+1} = u_k is feasible, so ||e_{k+1}||_Q^2 + ||du||_R^2 <= ||e_k||_Q^2."""
    plant, q, r, (lo, hi), rate, seed = case
    N = 60
    lifted = lift(plant, N)
    rng = np.random.default_rng(seed)
    ref = np.cumsum(rng.standard_normal((N, plant.ny)), axis=0) * 0.2
    op = NormOptimal(Q=q, R=r, bounds=(lo, hi), rate_bounds=(-rate, rate)).design(lifted)
    u = np.zeros((N, 1))
    Qd = np.tile(q, N)
    prev = float(vec(ref) @ (Qd * vec(ref)))
    for _ in range(4):
        e = ref - lifted.response(u)
        J = float(vec(e) @ (Qd * vec(e)))
        assert J <= prev * (1 + 1e-7) + 1e-10
        prev = J
        u_next = op.update(u, e)
        assert op.certificate_.max_residual < 1e-6
        assert u_next.min() >= lo - 1e-7 and u_next.max() <= hi + 1e-7
        assert np.abs(np.diff(u_next[:, 0])).max() <= rate + 1e-7
        # the objective is at most that of du = 0
        assert op.objective_ <= J * (1 + 1e-7) + 1e-10
        u = u_next


@settings(max_examples=10, deadline=None)
@given(stable_discrete_plants(max_states=3, max_outputs=2, relative_degree_one=True), st.integers(0, 2**31))
def test_unconstrained_noilc_converges_monotonically_on_random_plants(plant, seed):
    N = 80
    lifted = lift(plant, N)
    ref = np.random.default_rng(seed).standard_normal((N, plant.ny))
    op = NormOptimal(Q=1.0, R=1e-3).design(lifted)
    u = np.zeros((N, 1))
    norms = []
    for _ in range(5):
        e = ref - lifted.response(u)
        norms.append(np.linalg.norm(e))
        u = op.update(u, e)
    assert all(b <= a * (1 + 1e-9) for a, b in zip(norms, norms[1:], strict=False))


def test_time_varying_programme_equals_an_independent_ltv_closed_form():
    """A linear time-varying model (a nonlinear plant linearised along a trial): the banded solve
    equals the closed form with the LTV lifted matrix built by explicit transition products."""
    from workbench.convex import BandedKKT, block_weights, lifted_programme

    N, nx = 40, 2
    rng = np.random.default_rng(11)
    r = 1
    T = N + r - 1
    A_t = np.array([[[0.9, 0.1], [-0.05, 0.8]]]) + 0.05 * rng.standard_normal((T, nx, nx))
    B_t = np.array([[[0.0], [0.1]]]) + 0.02 * rng.standard_normal((T, nx, 1))
    C = np.array([[1.0, 0.5]])
    base = Plant.from_ss(A_t[0], B_t[0], C, dt=DT)
    lifted = lift(base, N)
    assert lifted.r == 1
    Q = block_weights("t", "Q", 1.0, N, 1, False)
    R = block_weights("t", "R", 1e-3, N, 1, False)
    qp = lifted_programme(lifted, Q, R, None, "sparse", lambda Y, E: [], time_varying=(A_t, B_t))
    e = rng.standard_normal(N)
    u = np.zeros(N)
    du = qp.input_of(BandedKKT(qp).solve(u, e).z)
    # G[i, l] = C A_{i} ... A_{l+1} B_l for l <= i (the output of sample i is at time i + 1)
    G = np.zeros((N, N))
    for i in range(N):
        for l_ in range(i + 1):
            Phi = np.eye(nx)
            for t in range(l_ + 1, i + 1):
                Phi = A_t[t] @ Phi
            G[i, l_] = (C @ Phi @ B_t[l_])[0, 0]
    ref = np.linalg.solve(G.T @ G + 1e-3 * np.eye(N), G.T @ e)
    np.testing.assert_allclose(du, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    with pytest.raises(DimensionError, match="time_varying"):
        lifted_programme(lifted, Q, R, None, "sparse", lambda Y, E: [], time_varying=(A_t[:-1], B_t))


# ----------------------------------------------------------------------------- review findings
def test_infeasibility_names_only_the_families_in_conflict():
    """Interior-point Farkas certificates are dense; the deletion filter keeps the irreducible set."""
    N = 10
    lifted = lift(KB, N)
    ref = np.zeros((N, 1))
    u0 = np.zeros((N, 1))
    op = NormOptimal(bounds=(-0.01, 0.01), output_bounds=Bounds(lower=10.0), rate_bounds=(-10, 10))
    with pytest.raises(InfeasibleError, match=r"input bounds and output bounds cannot") as info:
        op.design(lifted, reference=ref).update(u0, ref - lifted.response(u0))
    assert "rate" not in str(info.value)
    lo, hi = np.full((N, 1), -np.inf), np.full((N, 1), np.inf)
    lo[0] = hi[0] = 0.0
    lo[-1] = hi[-1] = 1.0  # pinned ends 1 apart, slew 0.01 per sample: impossible in 10 samples
    op = NormOptimal(bounds=Bounds(lo, hi), rate_bounds=(-0.01, 0.01), output_bounds=(-1e3, 1e3))
    with pytest.raises(InfeasibleError, match=r"input bounds and rate bounds cannot") as info:
        op.design(lifted, reference=ref).update(u0, ref - lifted.response(u0))
    assert "output" not in str(info.value)


def test_certificate_rejects_multipliers_without_a_bound_and_scales_rows():
    from workbench.convex import kkt_certificate

    N = 10
    lifted = lift(KB, N)
    op = NormOptimal(Q=1.0, R=1e-3, bounds=Bounds(lower=-100.0), formulation="dense").design(lifted)
    u, e = data(N, 1, 1, seed=12)
    op.update(u, e)
    qp, sol = op.programme_, op.solution_
    z = sol.z + 0.5
    lam_h = -(qp.P @ z + qp.linear(vec(u), vec(e)))  # would balance the gradient, but no upper bound exists
    cert = kkt_certificate(qp, vec(u), vec(e), z, None, {"input bounds": (np.zeros(N), lam_h)})
    assert cert.stationarity < 1e-12 and cert.dual_feasibility > 1e-3  # |lambda| ~ 5e-3 here
    # one large bound in the family must not hide a violated tight one
    hi = np.full((N, 1), 0.1)
    hi[-1] = 1e9
    op = NormOptimal(Q=1.0, R=1e-3, bounds=Bounds(-0.1, hi), formulation="dense").design(lifted)
    op.update(u, 10 * e)
    qp, sol = op.programme_, op.solution_
    z = sol.z.copy()
    z[0] = (0.1 - vec(u)[0]) + 1e-3  # u_(k+1)(0) = 0.101 > 0.1
    cert = kkt_certificate(qp, vec(u), vec(e) * 10, z, None, sol.multipliers)
    assert cert.primal_feasibility > 5e-4


def test_bounds_that_admit_no_value_and_ambiguous_weights_raise():
    lifted = lift(KB, 20)
    with pytest.raises(InfeasibleError, match="lower is inf"):
        NormOptimal(bounds=Bounds(lower=np.inf)).design(lifted)
    with pytest.raises(InfeasibleError, match="upper is -inf"):
        NormOptimal(bounds=Bounds(upper=-np.inf)).design(lifted)
    two = Plant.from_ss(np.diag([0.5, 0.6]), np.eye(2), np.eye(2), dt=DT)
    with pytest.raises(DimensionError, match="ambiguous"):
        NormOptimal(Q=np.eye(2)).design(lift(two, 2))
    NormOptimal(Q=np.eye(2)).design(lift(two, 3))  # not ambiguous


def test_single_row_sparse_inequality():
    import scipy.sparse as sparse

    N = 30
    F = sparse.coo_array(np.ones((1, N)) / N)
    op = NormOptimal(Q=1.0, R=1e-3, inequalities=(F, np.array([0.01]))).design(lift(KB, N))
    u = op.update(np.zeros((N, 1)), np.ones((N, 1)))
    assert u.mean() <= 0.01 + 1e-8 and op.certificate_.max_residual < 1e-6


# ---------------------------------------------------------------------------- scaling (issue 13, section 5)
# The programme is homogeneous: errors and bounds times c give the input change times c; Q and R times c give
# the same optimum; the plant's output times c with Q / c^2, or its input times c with bounds / c and R c^2,
# give the same (or 1/c times the) change. Before the solver saw scaled data, an error of order 1e7 against
# bounds of 1e8 was reported infeasible although u = 0 (the previous input) is feasible.
N_SCALE = 50
E_SCALE = np.sin(np.arange(N_SCALE) / 5.0)[:, None]


def _noilc_du(plant=KB, Q=1.0, R=1e-2, lo=-3.0, hi=3.0, e=E_SCALE, formulation="sparse"):
    """The first NOILC input from u = 0 (R = 1e-2: the optimum is well determined, to about 1e-8; the
    unconstrained one peaks at 4.6, so the bounds +-3 are active)."""
    op = NormOptimal(Q=Q, R=R, bounds=(lo, hi), formulation=formulation).design(lift(plant, N_SCALE))
    return op.update(np.zeros_like(e), e), op


@pytest.mark.parametrize("formulation", ["sparse", "dense"])
def test_error_1e7_bounds_1e8_is_feasible(formulation):
    # reference: OSQP (polished) on a programme written here in natural units (e / 1e7, bounds / 1e7), times 1e7
    G = reference_G(KB, N_SCALE)
    z = cp.Variable(N_SCALE)
    e1 = E_SCALE[:, 0]
    prob = cp.Problem(cp.Minimize(cp.sum_squares(e1 - G @ z) + 1e-4 * cp.sum_squares(z)), [z >= -10.0, z <= 10.0])
    prob.solve(solver="OSQP", eps_abs=1e-10, eps_rel=1e-10, polishing=True, max_iter=200000)
    assert prob.status == "optimal"
    u, op = _noilc_du(R=1e-4, lo=-1e8, hi=1e8, e=1e7 * E_SCALE, formulation=formulation)
    assert op.status_ == "optimal"
    assert np.max(np.abs(u)) == pytest.approx(1e8, rel=1e-6)  # the bounds are active: not a trivial optimum
    assert op.objective_ == pytest.approx(1e14 * prob.value, rel=1e-6)  # the objective scales by 1e7^2
    # the inputs to 1e-5 of the bounds (R = 1e-4 leaves directions where the objective is flat to 1e-6)
    np.testing.assert_allclose(u[:, 0], 1e7 * z.value, rtol=0, atol=1e-5 * 1e8)
    assert op._solver.feasible_point(np.zeros(N_SCALE), 1e7 * e1) == "the previous input"


@pytest.mark.parametrize("c", [1e-6, 1e-3, 1e3, 1e6, 1e9])
def test_scaled_errors_and_bounds_scale_the_optimum(c):
    u1, op1 = _noilc_du()
    uc, _ = _noilc_du(lo=-3.0 * c, hi=3.0 * c, e=c * E_SCALE)
    assert np.max(np.abs(u1)) == pytest.approx(3.0, rel=1e-6)  # active bounds
    np.testing.assert_allclose(uc / c, u1, rtol=0, atol=1e-6 * np.max(np.abs(u1)))
    assert op1.objective_ > 0


@pytest.mark.parametrize("seed", range(4))
def test_random_scalings_of_weights_outputs_inputs(seed):
    # the same optimum: objectives to 1e-7 (clarabel's gap tolerance is 1e-8), inputs to 1e-4 of their peak
    # (an interior point's inputs are accurate to the square root of its tolerance on the flat directions)
    rng = np.random.default_rng(seed)
    cw, cy = 10.0 ** rng.uniform(-4, 4, size=2)
    cu = 10.0 ** rng.uniform(-3, 3)
    u1, op1 = _noilc_du()
    ref = np.max(np.abs(u1))
    uw, opw = _noilc_du(Q=cw, R=1e-2 * cw)  # weights times cw: the objective times cw
    assert opw.objective_ == pytest.approx(cw * op1.objective_, rel=1e-7)
    np.testing.assert_allclose(uw, u1, rtol=0, atol=1e-4 * ref)
    ky = Plant.from_ss(KB.A, KB.B, cy * KB.C, cy * KB.D, KB.dt)  # outputs times cy, errors too, Q / cy^2
    uy, opy = _noilc_du(plant=ky, Q=1.0 / cy**2, e=cy * E_SCALE)
    assert opy.objective_ == pytest.approx(op1.objective_, rel=1e-7)
    np.testing.assert_allclose(uy, u1, rtol=0, atol=1e-4 * ref)
    ku = Plant.from_ss(KB.A, cu * KB.B, KB.C, KB.D, KB.dt)  # inputs in units 1/cu: u' = u / cu
    uu, opu = _noilc_du(plant=ku, R=1e-2 * cu**2, lo=-3.0 / cu, hi=3.0 / cu)
    assert opu.objective_ == pytest.approx(op1.objective_, rel=1e-7)
    np.testing.assert_allclose(cu * uu, u1, rtol=0, atol=1e-4 * ref)


def test_infeasible_bounds_are_still_certified():
    # |u| <= 1 with output bounds the input cannot reach: a true infeasibility, neither candidate feasible
    N = 20
    lifted = lift(KB, N)
    ref = np.ones((N, 1))
    op = NormOptimal(bounds=(-1e-3, 1e-3), output_bounds=(0.5, 2.0)).design(lifted, ref)
    with pytest.raises(InfeasibleError, match="input bounds and output bounds cannot be met"):
        op.update(np.zeros((N, 1)), ref)
    assert op._solver.feasible_point(np.zeros(N), np.ones(N)) is None


def test_a_claimed_infeasibility_that_a_point_disproves_is_a_solver_failure():
    # the guard behind every InfeasibleError: on a feasible programme (|u| <= 3 holds at u_k = 0) a status of
    # "infeasible" is refused as a numerical failure naming the point that disproves it
    u, op = _noilc_du()
    solver = op._solver
    zero = np.zeros(N_SCALE)
    with pytest.raises(SolverFailure, match=r"reported infeasible .* but the previous input meets every constraint"):
        solver._checked_infeasibility("infeasible", zero, E_SCALE[:, 0])
    # from u_k = 5 (outside the bounds) the previous input fails, u = 0 meets them
    assert solver.feasible_point(np.full(N_SCALE, 5.0), E_SCALE[:, 0]) == "u = 0"
    assert not isinstance(SolverFailure("x"), InfeasibleError)
