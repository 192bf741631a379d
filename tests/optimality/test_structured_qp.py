"""PIQP on the trial's programme (workbench/structured_qp.py) against cvxpy + clarabel, and the trimmed cvxpy
model against the full one.

* PIQP's sign convention (the one of workbench.convex) on a small programme solved by hand;
* on seeded random stable plants (SISO and 2x2, 2 to 4 states), random weights and random input, rate and
  output bounds: PIQP and cvxpy + clarabel reach the same optimum (objective to 1e-6, the decision vector
  to 1e-5 of its scale with R >= 1e-2, so that the optimum is well determined), both certificates below
  1e-6, the same multipliers' active sets; the same InfeasibleError on an infeasible set;
* the trimmed cvxpy model (residuals only on the Q and S rows) against the full residual model and the
  dense lifted formulation: the same optimum;
* NormOptimal's solver choice: 'auto' takes PIQP where it applies and clarabel elsewhere (a one-line notice
  without piqp), 'PIQP' is forced, PIQP's statuses map to the workbench's errors.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import piqp
import pytest
import scipy.sparse as sp

from workbench import InfeasibleError, NormOptimal, Plant, SolverFailure, lift, vec
from workbench.convex import ConvexProgramme
from workbench.exceptions import ArgumentError, ChoiceError
from workbench.operators import norm_optimal
from workbench.structured_qp import PIQPProgramme

TIGHT_CLARABEL = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-10}
TIGHT_PIQP = {"eps_abs": 1e-12, "eps_rel": 1e-12, "eps_duality_gap_abs": 1e-12, "eps_duality_gap_rel": 1e-12}


def random_plant(rng: np.random.Generator, nx: int, n_io: int) -> Plant:
    """A stable discrete plant with ``n_io`` inputs and outputs, spectral radius in [0.3, 0.95]."""
    A = rng.standard_normal((nx, nx))
    A *= rng.uniform(0.3, 0.95) / max(np.abs(np.linalg.eigvals(A)).max(), 1e-12)
    B = rng.standard_normal((nx, n_io))
    C = rng.standard_normal((n_io, nx))
    return Plant.from_ss(A, B, C, np.zeros((n_io, n_io)), dt=0.01)


def case(seed: int, N: int = 60):
    """A random plant, weights, bounds, reference and trial data; the programme built by NormOptimal."""
    rng = np.random.default_rng(seed)
    n_io = 1 if seed % 2 == 0 else 2
    plant = random_plant(rng, int(rng.integers(2, 5)), n_io)
    lifted = lift(plant, N)
    ref = np.column_stack([np.sin(2 * np.pi * (k + 1) * np.arange(N) / N + rng.uniform(0, 6)) for k in range(n_io)])
    y_cap = np.abs(ref).max() * rng.uniform(0.6, 1.2)
    kw = dict(Q=rng.uniform(0.5, 2.0, n_io), R=10.0 ** rng.uniform(-2, -1), bounds=(-rng.uniform(0.1, 1.0),
              rng.uniform(0.1, 1.0)), rate_bounds=(-rng.uniform(0.02, 0.3), rng.uniform(0.02, 0.3)),
              output_bounds=(-y_cap, y_cap))
    if seed % 3 == 0:
        kw["S"] = 10.0 ** rng.uniform(-3, -1)
    op = NormOptimal(solver="CLARABEL", **kw).design(lifted, ref)
    u = np.zeros((N, n_io))
    e = ref - lifted.response(u)
    return op, lifted, ref, vec(u), vec(e)


def test_piqp_sign_convention_is_the_workbench_one():
    """min 1/2 |x|^2 + c'x, x1 - x2 = 0.3, x1 + x2 <= -4, x2 <= -1.5: by hand x = (-1.85, -2.15), y = 0.35,
    z_u = 0.5 (stationarity x + c + A'y + G'(z_u - z_l) + (z_bu - z_bl) = 0), the bound x2 <= -1.5 inactive."""
    s = piqp.SparseSolver()
    s.setup(sp.csc_matrix(np.eye(2)), np.array([1.0, 2.0]), sp.csc_matrix([[1.0, -1.0]]), np.array([0.3]),
            sp.csc_matrix([[1.0, 1.0]]), np.array([-np.inf]), np.array([-4.0]), np.array([-np.inf, -np.inf]),
            np.array([np.inf, -1.5]))
    assert s.solve().name == "PIQP_SOLVED"
    r = s.result
    np.testing.assert_allclose(r.x, [-1.85, -2.15], atol=1e-7)
    np.testing.assert_allclose(r.y, [0.35], atol=1e-7)
    np.testing.assert_allclose(r.z_u, [0.5], atol=1e-7)
    np.testing.assert_allclose(r.z_bu, [0.0, 0.0], atol=1e-7)


def test_status_names_are_cvxpys():
    import cvxpy.settings as cps

    from workbench.convex import STATUS

    for name in ("OPTIMAL", "OPTIMAL_INACCURATE", "INFEASIBLE", "INFEASIBLE_INACCURATE", "INFEASIBLE_OR_UNBOUNDED"):
        assert getattr(STATUS, name) == getattr(cps, name)


@pytest.mark.parametrize("seed", range(8))
def test_piqp_and_clarabel_reach_the_same_optimum(seed):
    op, lifted, ref, u, e = case(seed)
    qp = op.programme_
    for _trial in range(2):
        a = ConvexProgramme(qp).solve(u, e)
        b = PIQPProgramme(qp).solve(u, e)
        assert a.status == b.status == "optimal"
        assert abs(a.objective - b.objective) <= 1e-6 * abs(a.objective)
        # the decision vector at tight tolerances (at the defaults an interior point's z is accurate to about
        # the square root of its gap tolerance along the flat directions of the objective)
        a_t = ConvexProgramme(qp, solver_options=TIGHT_CLARABEL).solve(u, e)
        b_t = PIQPProgramme(qp, TIGHT_PIQP).solve(u, e)
        scale = max(np.abs(a_t.z).max(), 1e-12)
        np.testing.assert_allclose(b_t.z, a_t.z, rtol=0, atol=1e-5 * scale)
        assert a.certificate.max_residual < 1e-6, a.certificate
        assert b.certificate.max_residual < 1e-6, b.certificate
        assert set(b.multipliers) == {f.name for f in qp.families}
        # the next trial from the new input, on the model
        du = qp.input_of(b.z)
        u = u + du
        e = vec(ref) - vec(lifted.response(u.reshape(-1, lifted.nu)))
    assert sum(b.certificate.active.values()) > 0  # some bound is active: not the unconstrained optimum


def test_piqp_reuses_its_solver_across_trials():
    op, lifted, ref, u, e = case(2)
    prog = PIQPProgramme(op.programme_)
    prog.solve(u, e)
    solver = prog._solver
    sol = prog.solve(u, 0.5 * e)
    assert prog._solver is solver and prog.compile_time is not None
    ref_sol = ConvexProgramme(op.programme_).solve(u, 0.5 * e)
    assert abs(sol.objective - ref_sol.objective) <= 1e-6 * abs(ref_sol.objective)


@pytest.mark.parametrize("seed", [0, 1])
def test_an_infeasible_set_raises_the_same_error_on_both(seed):
    rng = np.random.default_rng(seed)
    n_io = 1 + seed
    plant = random_plant(rng, 3, n_io)
    N = 30
    lifted = lift(plant, N)
    ref = np.zeros((N, n_io))
    op = NormOptimal(bounds=(-1e-3, 1e-3), output_bounds=(0.5, 2.0), rate_bounds=(-1.0, 1.0),
                     solver="CLARABEL").design(lifted, ref)
    u, e = np.zeros(N * n_io), np.ones(N * n_io)
    msgs = []
    for prog in (ConvexProgramme(op.programme_), PIQPProgramme(op.programme_)):
        with pytest.raises(InfeasibleError, match="input bounds and output bounds cannot be met") as info:
            prog.solve(u, e)
        assert "rate" not in str(info.value)
        msgs.append(str(info.value))
    assert msgs[1].startswith("PIQP:")


@pytest.mark.parametrize("seed", [3, 4, 6])
def test_trimmed_cvxpy_model_equals_the_full_and_the_dense_ones(seed):
    """The shifted model (z = z_hat + z_0, P z_0 + q = 0: only z and the dynamics), the residual model on the
    Q and S rows, the full residual model (every row of M) and the dense lifted formulation: one optimum."""
    op, lifted, ref, u, e = case(seed, N=40)
    qp = op.programme_
    assert np.abs(qp.P @ qp.shift(u, e) + qp.linear(u, e)).max() <= 1e-12 * np.abs(qp.linear(u, e)).max()
    shifted = ConvexProgramme(qp, solver_options=TIGHT_CLARABEL)
    residual = ConvexProgramme(dataclasses.replace(qp, shift=None, _cache={}), solver_options=TIGHT_CLARABEL)
    full = ConvexProgramme(dataclasses.replace(qp, shift=None, target_rows=None, _cache={}),
                           solver_options=TIGHT_CLARABEL)
    size = {k: p.problem.size_metrics for k, p in (("shifted", shifted), ("residual", residual), ("full", full))}
    assert shifted.shifted and size["shifted"].num_scalar_variables == qp.n
    assert size["shifted"].num_scalar_eq_constr == qp.A_eq.shape[0]
    assert size["shifted"].num_scalar_variables < size["residual"].num_scalar_variables \
        < size["full"].num_scalar_variables
    kw = {k: getattr(op, k) for k in ("Q", "R", "S", "bounds", "rate_bounds", "output_bounds")}
    dense = NormOptimal(formulation="dense", solver="CLARABEL", **kw).design(lifted, ref)
    a = shifted.solve(u, e)
    others = [residual.solve(u, e), full.solve(u, e),
              ConvexProgramme(dense.programme_, solver_options=TIGHT_CLARABEL).solve(u, e)]
    for other in others:
        assert abs(a.objective - other.objective) <= 1e-7 * abs(a.objective)
        np.testing.assert_allclose(qp.input_of(a.z), other.qp.input_of(other.z), rtol=0,
                                   atol=1e-5 * np.abs(qp.input_of(a.z)).max())
    assert a.certificate.max_residual < 1e-6 and others[0].certificate.max_residual < 1e-6


@pytest.mark.parametrize("plant", [Plant.from_ss([[0.9]], [[1.0]], [[0.5]], [[0.3]], dt=0.01),
                                   Plant.from_tf([1.0], [1.0, 3.0, 3.0, 1.0]).discretize(0.01),
                                   Plant.from_ss([[0.5, 0.1], [0.0, 0.7]], [[0.0], [1.0]], [[1.0, 0.0]], dt=0.01)],
                         ids=["r0", "r1", "r2"])
def test_shift_zeroes_the_gradient_for_every_relative_degree(plant):
    """P z_0 + q = 0 with per-sample weights, an S weight, and relative degree 0, 1, 2."""
    from workbench.convex import block_weights, lifted_programme

    N = 25
    rng = np.random.default_rng(8)
    lifted = lift(plant, N)
    Q = block_weights("t", "Q", rng.uniform(0.0, 2.0, N), N, 1, False)
    R = block_weights("t", "R", rng.uniform(1e-3, 1e-1, N), N, 1, False)
    S = block_weights("t", "S", 1e-2, N, 1, False)
    qp = lifted_programme(lifted, Q, R, S, "sparse", lambda Y, E: [])
    u, e = rng.standard_normal(N), rng.standard_normal(N)
    q = qp.linear(u, e)
    assert np.abs(qp.P @ qp.shift(u, e) + q).max() <= 1e-12 * np.abs(q).max()


# ----------------------------------------------------------------------------- NormOptimal's choice
def test_auto_takes_piqp_where_it_applies():
    N = 50
    plant = random_plant(np.random.default_rng(5), 3, 1)
    lifted = lift(plant, N)
    ref = np.sin(np.linspace(0, 2 * np.pi, N))[:, None]
    base = dict(Q=1.0, R=1e-2, bounds=(-0.5, 0.5), rate_bounds=(-0.1, 0.1))
    assert NormOptimal(**base).design(lifted).backend_ == "PIQP"
    assert NormOptimal(**base, output_bounds=(-2, 2)).design(lifted, ref).method_ == "piqp"
    near = sp.diags([np.ones(N - 1), -np.ones(N - 1)], [0, 1], shape=(N - 1, N))  # stage-wise rows
    assert NormOptimal(**base, inequalities=(near, np.ones(N - 1))).design(lifted).backend_ == "PIQP"
    mean = np.ones((1, N)) / N  # one row over the whole trial: the general path
    assert NormOptimal(**base, inequalities=(mean, np.ones(1))).design(lifted).backend_ == "cvxpy/CLARABEL"
    assert NormOptimal(**base, formulation="dense").design(lifted).backend_ == "cvxpy/CLARABEL"
    assert NormOptimal(**base, solver_options={"max_iter": 50}).design(lifted).backend_ == "cvxpy/CLARABEL"
    assert NormOptimal(**base, solver="CLARABEL").design(lifted).backend_ == "cvxpy/CLARABEL"
    assert NormOptimal(Q=1.0, R=1e-2).design(lifted).backend_ == "banded"
    # forced PIQP on the dense formulation gives clarabel's optimum
    u, e = np.zeros((N, 1)), ref
    a = NormOptimal(**base, formulation="dense", solver="PIQP").design(lifted)
    b = NormOptimal(**base, formulation="dense", solver="CLARABEL").design(lifted)
    a.update(u, e)
    b.update(u, e)
    assert a.backend_ == "PIQP" and abs(a.objective_ - b.objective_) <= 1e-6 * b.objective_
    assert a.certificate_.max_residual < 1e-6


def test_auto_without_piqp_falls_back_with_a_notice(monkeypatch, capsys):
    monkeypatch.setattr(norm_optimal, "piqp_available", lambda: False)
    monkeypatch.setattr("workbench._jit._NOTICED", set())
    lifted = lift(random_plant(np.random.default_rng(6), 2, 1), 30)
    op = NormOptimal(Q=1.0, R=1e-2, bounds=(-0.5, 0.5)).design(lifted)
    assert op.backend_ == "cvxpy/CLARABEL"
    NormOptimal(Q=1.0, R=1e-2, bounds=(-0.5, 0.5)).design(lifted)
    err = capsys.readouterr().err
    assert err.count("piqp is not installed; using cvxpy + clarabel") == 1
    with pytest.raises(ChoiceError, match="PIQP"):
        NormOptimal(bounds=(-0.5, 0.5), solver="PIQP").design(lifted)


def test_piqp_statuses_and_settings():
    lifted = lift(random_plant(np.random.default_rng(7), 3, 1), 60)
    u, e = np.zeros((60, 1)), 5.0 * np.ones((60, 1))
    op = NormOptimal(Q=1.0, R=1e-4, bounds=(-1, 1), solver="PIQP", solver_options={"max_iter": 1}).design(lifted)
    with pytest.raises(SolverFailure, match=r"'user_limit'.*PIQP_MAX_ITER_REACHED.*max_iter"):
        op.update(u, e)
    with pytest.raises(ArgumentError, match="unknown PIQP setting 'eps'"):
        NormOptimal(bounds=(-1, 1), solver="PIQP", solver_options={"eps": 1e-9}).design(lifted)
    op = NormOptimal(Q=1.0, R=1e-4, bounds=(-1, 1), solver="PIQP",
                     solver_options={"eps_abs": 1e-10, "kkt_solver": "sparse_ldlt"}).design(lifted)
    op.update(u, e)
    assert op.status_ == "optimal" and op.certificate_.max_residual < 1e-6
