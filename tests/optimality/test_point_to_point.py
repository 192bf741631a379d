"""Point-to-point ILC (``workbench.PointToPoint``) against references that share nothing with its code.

* The lifted model is rebuilt here from scipy's impulse response (``scipy.signal.dimpulse``), not from
  ``workbench.lifted``; the selected rows are indexed by hand from the times.
* The unbounded minimum-energy optimum is the minimum-norm solution of ``G_P u = b`` by numpy's ``lstsq``
  (SVD), and the general equality-constrained optimum is the full KKT matrix solved by ``numpy.linalg.solve``.
* With input bounds, PIQP against cvxpy + clarabel (two interior-point solvers, separate code), and both
  against scipy's SLSQP on the dense programme; KKT certificates computed by our own arithmetic.
* Convergence on a plant that differs from the model: the target error after ``k`` trials against the
  closed-form recursion ``eps_{k+1} = (I - beta G'_P G_P^+) eps_k`` built from the two plants' impulse
  responses (a pure gain error gives the factor ``|1 - beta gamma|``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize as so
import scipy.signal as sig

from workbench import Plant, PointToPoint, lift, run_trials
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    ChoiceError,
    DimensionError,
    InfeasibleError,
    OutOfRangeError,
)

DT = 0.01
N = 60
NUM, DEN = [0.5, -0.15], np.polymul([1.0, -0.8], [1.0, -0.5])  # stable, minimum phase, relative degree 1
MODEL = Plant.from_tf(NUM, DEN, DT, name="p2p model")
POINTS, WINDOWS = [0.2, 0.4], [(0.5, 0.55)]
TARGETS = [1.0, -0.5, 0.3]


def toeplitz(num, den) -> np.ndarray:
    """The lifted G of the paired grid (y(i + 1) against u(l), relative degree 1) from scipy's impulse response."""
    _, (h,) = sig.dimpulse((num, den, DT), n=N + 1)
    h = h.ravel()
    G = np.zeros((N, N))
    for i in range(N):
        G[i, : i + 1] = h[i + 1 - np.arange(i + 1)]
    return G


def selected_rows() -> tuple[np.ndarray, np.ndarray]:
    """Rows of the targets (output sample i sits at (i + 1) DT) and the target of each, by hand."""
    rows, vals = [round(t / DT) - 1 for t in POINTS], list(TARGETS[: len(POINTS)])
    for (a, b), v in zip(WINDOWS, TARGETS[len(POINTS):], strict=True):
        idx = list(range(round(a / DT) - 1, round(b / DT)))
        rows += idx
        vals += [v] * len(idx)
    return np.array(rows), np.array(vals)


G_REF = toeplitz(NUM, DEN)
ROWS, VALS = selected_rows()


def law(**kw) -> PointToPoint:
    return PointToPoint(points=POINTS, windows=WINDOWS, targets=TARGETS, **kw)


def test_rows_and_targets_are_the_chosen_samples():
    op = law().design(lift(MODEL, N), np.zeros((N, 1)))
    np.testing.assert_array_equal(op.samples_, ROWS)
    np.testing.assert_array_equal(op.targets_.ravel(), VALS)
    np.testing.assert_allclose(lift(MODEL, N).G, G_REF, rtol=0, atol=1e-12)  # the reference model is the model


@pytest.mark.parametrize("solver,formulation", [("auto", "sparse"), ("auto", "dense"), ("PIQP", "sparse"),
                                                ("CLARABEL", "sparse"), ("CLARABEL", "dense")])
def test_minimum_energy_is_the_minimum_norm_solution(solver, formulation):
    """From rest with a zero reference: u_1 = argmin ||u||^2 s.t. G_P u = targets = G_P^+ targets (lstsq)."""
    ref = np.zeros((N, 1))
    op = law(solver=solver, formulation=formulation).design(lift(MODEL, N), ref)
    u0 = np.zeros((N, 1))
    u1 = op.update(u0, ref - lift(MODEL, N).response(u0))
    want = np.linalg.lstsq(G_REF[ROWS], VALS, rcond=None)[0]  # SVD: the minimum-norm solution
    tol = 1e-10 if solver == "auto" else 1e-6  # the KKT solve is exact; interior points stop at ~1e-9
    np.testing.assert_allclose(u1.ravel(), want, rtol=0, atol=tol * np.abs(want).max())
    assert op.objective_ == pytest.approx(want @ want, rel=1e2 * tol)
    assert op.certificate_.max_residual < (1e-12 if solver == "auto" else 1e-7)
    assert op.backend_ == {"auto": "kkt", "PIQP": "PIQP", "CLARABEL": "cvxpy/CLARABEL"}[solver]
    np.testing.assert_allclose((G_REF @ u1.ravel())[ROWS], VALS, rtol=0, atol=1e2 * tol)  # the targets, on G_REF


@pytest.mark.parametrize("solver", ["auto", "PIQP", "CLARABEL"])
def test_general_energy_step_against_the_full_kkt_matrix(solver):
    """min ||u||^2 + r ||u - u_k||^2 s.t. G_P (u - u_k) = beta eps_k from arbitrary (u_k, e_k): the KKT matrix
    [[2 (1 + r) I, G_P^T], [G_P, 0]] solved densely."""
    rng = np.random.default_rng(4)
    uk, ek = rng.standard_normal((N, 1)), rng.standard_normal((N, 1))
    r, beta = 0.3, 0.7
    op = PointToPoint(points=POINTS, windows=WINDOWS, R=r, gain=beta, solver=solver).design(lift(MODEL, N))
    got = op.update(uk, ek).ravel()
    GP, m = G_REF[ROWS], ROWS.size
    K = np.block([[2 * (1 + r) * np.eye(N), GP.T], [GP, np.zeros((m, m))]])
    sol = np.linalg.solve(K, np.concatenate([2 * r * uk.ravel(), GP @ uk.ravel() + beta * ek.ravel()[ROWS]]))
    want = sol[:N]
    tol = 1e-10 if solver == "auto" else 1e-6
    np.testing.assert_allclose(got, want, rtol=0, atol=tol * np.abs(want).max())
    np.testing.assert_allclose(op.predicted_target_error_.ravel(), (1 - beta) * ek.ravel()[ROWS], rtol=0,
                               atol=1e2 * tol)


def test_bounded_programme_piqp_clarabel_and_slsqp_agree():
    """With |u| <= 0.35 binding, PIQP and clarabel reach the same optimum (objective to 1e-7 relative), each
    certified by our KKT check, and SLSQP on the dense programme confirms it."""
    ref = np.zeros((N, 1))
    bound = 0.35
    u0 = np.zeros((N, 1))
    free = np.linalg.lstsq(G_REF[ROWS], VALS, rcond=None)[0]
    assert np.abs(free).max() > 1.2 * bound  # the bound does bind
    out = {}
    for solver in ("PIQP", "CLARABEL"):
        op = law(bounds=(-bound, bound), solver=solver).design(lift(MODEL, N), ref)
        u1 = op.update(u0, ref).ravel()
        cert = op.certificate_
        assert cert.max_residual < 1e-6 and cert.active["input bounds"] > 0
        assert np.abs(u1).max() <= bound * (1 + 1e-7)
        np.testing.assert_allclose((G_REF @ u1)[ROWS], VALS, rtol=0, atol=1e-6)
        out[solver] = (op.objective_, u1)
    assert out["PIQP"][0] == pytest.approx(out["CLARABEL"][0], rel=1e-7)
    np.testing.assert_allclose(out["PIQP"][1], out["CLARABEL"][1], rtol=0, atol=1e-5)
    GP = G_REF[ROWS]
    res = so.minimize(lambda u: u @ u, np.clip(free, -bound, bound), jac=lambda u: 2 * u, method="SLSQP",
                      bounds=[(-bound, bound)] * N, constraints=[{"type": "eq", "fun": lambda u: GP @ u - VALS,
                                                                  "jac": lambda u: GP}],
                      options={"ftol": 1e-14, "maxiter": 500})
    assert res.success
    assert out["PIQP"][0] == pytest.approx(res.fun, rel=1e-6)
    assert out["PIQP"][0] > (free @ free) * (1 + 1e-3)  # the bound costs energy


@pytest.mark.parametrize("gamma,beta", [(1.3, 1.0), (0.6, 0.8)])
def test_gain_error_contracts_by_one_minus_beta_gamma(gamma, beta):
    """Designed on G, run on gamma G: the target error is multiplied by (1 - beta gamma) every trial."""
    true = Plant.from_tf(list(gamma * np.asarray(NUM)), DEN, DT, name="true")
    ref = np.zeros((N, 1))
    op = law(gain=beta).design(lift(MODEL, N), ref)
    h = run_trials(lift(true, N), op, ref, n_trials=8)
    eps = np.array([VALS - h.y[k][ROWS, 0] for k in range(8)])
    factor = 1.0 - beta * gamma
    for k in range(1, 8):
        np.testing.assert_allclose(eps[k], factor ** k * eps[0], rtol=0, atol=1e-9 * np.abs(eps[0]).max())
    assert abs(factor) < 1 and np.abs(eps[-1]).max() < np.abs(eps[0]).max()  # converges, as the factor says


def test_dynamics_error_follows_the_closed_form_recursion():
    """A true plant with other poles: eps_{k+1} = (I - beta G'_P G_P^+) eps_k (u_0 = 0 keeps u in the row space
    of G_P), with both G from scipy; the spectral radius below 1 says it converges."""
    num_t, den_t = [0.45, -0.1], np.polymul([1.0, -0.85], [1.0, -0.4])
    true = Plant.from_tf(num_t, den_t, DT, name="true")
    Gt = toeplitz(num_t, den_t)
    beta = 0.9
    ref = np.zeros((N, 1))
    op = law(gain=beta).design(lift(MODEL, N), ref)
    h = run_trials(lift(true, N), op, ref, n_trials=10)
    GP, GPt = G_REF[ROWS], Gt[ROWS]
    M = np.eye(ROWS.size) - beta * GPt @ np.linalg.pinv(GP)
    rho = max(abs(np.linalg.eigvals(M)))
    assert rho < 1
    eps = VALS - h.y[0][ROWS, 0]
    for k in range(1, 10):
        eps = M @ eps
        np.testing.assert_allclose(VALS - h.y[k][ROWS, 0], eps, rtol=0, atol=1e-9)
    assert np.abs(VALS - h.y[-1][ROWS, 0]).max() < 10 * rho ** 9 * np.abs(VALS).max()


def test_norm_optimal_point_to_point_is_its_closed_form():
    """criterion='norm_optimal' (Freeman et al.): u + (G^T Q_P G + R)^{-1} G^T Q_P eps, Q_P = Q on the targets;
    on gamma G the target error follows (I - gamma G_P (G^T Q_P G + R)^{-1} G_P^T Q) eps."""
    q, r, gamma = 2.0, 1e-3, 1.4
    op = PointToPoint(points=POINTS, windows=WINDOWS, criterion="norm_optimal", Q=q, R=r).design(lift(MODEL, N))
    assert op.tags().linear and not op.tags().constrained
    QP = np.zeros((N, N))
    QP[ROWS, ROWS] = q
    L = np.linalg.solve(G_REF.T @ QP @ G_REF + r * np.eye(N), G_REF.T @ QP)
    np.testing.assert_allclose(op.lifted_matrices()[0], L, rtol=0, atol=1e-9 * np.abs(L).max())
    rng = np.random.default_rng(2)
    u, e = rng.standard_normal((N, 1)), rng.standard_normal((N, 1))
    np.testing.assert_allclose(op.update(u, e).ravel(), (u + L @ e).ravel(), rtol=0, atol=1e-9)
    true = Plant.from_tf(list(gamma * np.asarray(NUM)), DEN, DT)
    ref = np.zeros((N, 1))
    ref[ROWS, 0] = VALS
    h = run_trials(lift(true, N), op, ref, n_trials=6)
    M = np.eye(ROWS.size) - gamma * G_REF[ROWS] @ L[:, ROWS]
    eps = h.e[0][ROWS, 0]
    for k in range(1, 6):
        eps = M @ eps
        np.testing.assert_allclose(h.e[k][ROWS, 0], eps, rtol=0, atol=1e-9)


@pytest.mark.parametrize("solver", ["auto", "CLARABEL"])
def test_targets_out_of_reach_of_the_bounds_are_infeasible(solver):
    op = law(bounds=(-0.05, 0.05), solver=solver).design(lift(MODEL, N), np.zeros((N, 1)))
    with pytest.raises(InfeasibleError, match="input bounds and target points"):
        op.update(np.zeros((N, 1)), np.zeros((N, 1)))


def test_targets_from_the_reference_need_no_reference_at_design():
    """targets=None: the target error is the trial's error at the samples (the reference's values)."""
    rng = np.random.default_rng(7)
    ref = rng.standard_normal((N, 1))
    op = PointToPoint(points=POINTS, windows=WINDOWS).design(lift(MODEL, N))
    assert not op.tags().requires_reference and op.targets_ is None
    u1 = op.update(np.zeros((N, 1)), ref)
    np.testing.assert_allclose((G_REF @ u1.ravel())[ROWS], ref.ravel()[ROWS], rtol=0, atol=1e-10)
    with_ref = PointToPoint(points=POINTS, windows=WINDOWS).design(lift(MODEL, N), ref)
    np.testing.assert_array_equal(with_ref.targets_.ravel(), ref.ravel()[ROWS])


def test_bad_points_windows_and_targets_are_named():
    tr = lift(MODEL, N)
    ref = np.zeros((N, 1))
    with pytest.raises(OutOfRangeError, match=r"points\[1\].*not on an output sample"):
        PointToPoint(points=[0.2, 0.2049]).design(tr)
    with pytest.raises(OutOfRangeError, match=r"points\[0\].*outside the trial"):
        PointToPoint(points=[0.0]).design(tr)  # the first output sample is at r T = 0.01 s
    with pytest.raises(OutOfRangeError, match=r"windows\[0\].*no output sample"):
        PointToPoint(windows=[(0.2001, 0.2002)]).design(tr)
    with pytest.raises(ArgumentError, match=r"points\[0\] and windows\[0\]"):
        PointToPoint(points=[0.5], windows=[(0.45, 0.55)]).design(tr)
    with pytest.raises(ArgumentError, match="points and/or windows"):
        PointToPoint().design(tr)
    with pytest.raises(OutOfRangeError, match=r"windows\[0\] starts after"):
        PointToPoint(windows=[(0.5, 0.4)])
    with pytest.raises(DimensionError, match=r"windows\[0\]"):
        PointToPoint(windows=[(0.5, 0.4, 0.3)])
    with pytest.raises(DimensionError, match="targets.*3 in all"):
        law().set_params(targets=[1.0, 2.0])
    with pytest.raises(DimensionError, match="targets rows must have 1"):
        PointToPoint(points=[0.2], targets=[[1.0, 2.0]]).design(tr, ref)
    with pytest.raises(ArgumentError, match="needs the reference"):
        law().design(tr)
    with pytest.raises(ArgumentTypeError, match="points"):
        PointToPoint(points=0.2)
    with pytest.raises(ChoiceError, match="criterion"):
        law(criterion="fastest")
    with pytest.raises(OutOfRangeError, match="gain"):
        law(gain=2.0)
    with pytest.raises(ArgumentError, match="Q weighs"):
        law(Q=1.0)
    with pytest.raises(ArgumentError, match="gain is the energy law's"):
        law(criterion="norm_optimal", gain=0.5)
    with pytest.raises(ArgumentError, match="q_filter with bounds"):
        law(bounds=(-1, 1), q_filter={"cutoff": 5.0, "order": 2})
    with pytest.raises(ChoiceError, match="RICCATI_IPM"):
        law(bounds=(-1, 1), solver="RICCATI_IPM").design(tr, ref)
    with pytest.raises(ArgumentError, match="one linear"):
        PointToPoint(points=POINTS, criterion="norm_optimal", solver="CLARABEL")
    with pytest.raises(CapabilityError, match="not linear"):
        law().design(tr, ref).lifted_matrices()


# ---------------------------------------------------------------------------- the study (problems/point_to_point.toml)
def test_study_reference_passes_through_the_targets():
    """The NOILC trajectory: quintic moves (10 s^3 - 15 s^4 + 6 s^5, which is 1/2 at s = 1/2) reach each window's
    level at its start and hold it; the via point sits half way through the return move."""
    from workbench.studies import point_to_point as study

    t = np.linspace(0.0, 1.0, 1001)
    y = study.reference(t, [(0.40, 0.45), (0.90, 0.95)], [1.0, 0.0])
    np.testing.assert_allclose(y[(t >= 0.40) & (t <= 0.45)], 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[t >= 0.90], 0.0, rtol=0, atol=1e-12)
    assert y[np.argmin(abs(t - 0.675))] == pytest.approx(0.5, abs=1e-12)
    assert y[np.argmin(abs(t - 0.2))] == pytest.approx(0.5, abs=1e-12)
    from workbench.exceptions import ProblemError

    with pytest.raises(ProblemError, match="follow each other"):
        study.reference(t, [(0.5, 0.6), (0.55, 0.7)], [1.0, 0.0])


def test_study_target_map_predicts_the_true_machine():
    """The study's least-energy map M = I - beta G'_P G_P^+ against the same map built here from scipy's impulse
    responses of the model and true loops (not workbench.lifted), and against five trials of the unbounded law
    simulated here by those impulse-response matrices (not run_trials)."""
    from workbench.studies import point_to_point as study

    st = study.setup()
    (_, M), _ = study.target_maps(st)
    n, r = st["N"], st["model"].r

    def lifted_G(loop) -> np.ndarray:  # y(i + r) against u(l), from scipy's impulse response of the loop
        _, (h,) = sig.dimpulse((loop.A, loop.B, loop.C, loop.D, loop.dt), n=n + r)
        h = h.ravel()
        idx = np.arange(n)[:, None] + r - np.arange(n)[None, :]
        return np.where(idx >= r, h[np.clip(idx, 0, None)], 0.0)  # causal: u(l) acts on y(i + r) for l <= i

    Gm, Gt = lifted_G(st["model"].plant), lifted_G(st["true"].plant)
    op = PointToPoint(points=st["points"], windows=st["windows"], targets=st["targets"], gain=st["gain"])
    op.design(st["model"], st["reference"])
    rows = op.samples_
    M_ref = np.eye(rows.size) - st["gain"] * Gt[rows] @ np.linalg.pinv(Gm[rows])
    np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-8 * np.abs(M_ref).max())
    u = np.zeros((n, 1))
    eps = op.targets_[:, 0] - (Gt @ u[:, 0])[rows]
    for _ in range(4):
        u = op.update(u, st["reference"] - Gt @ u)
        eps = M_ref @ eps
        np.testing.assert_allclose(op.targets_[:, 0] - (Gt @ u[:, 0])[rows], eps, rtol=0, atol=1e-7)


@pytest.mark.slow
def test_study_report_builds_and_keeps_the_bounds(tmp_path):
    import json

    from workbench.studies import point_to_point as study

    out = study.build_report(tmp_path)
    numbers = json.loads((out / "numbers.json").read_text())
    lo, hi = numbers["setup"]["bounds"]
    for r in numbers["runs"]:
        if r["bounded"]:
            assert max(r["max_input"]) <= max(abs(lo), abs(hi)) * (1 + 1e-7), r["name"]
        assert r["target_error"][0] == pytest.approx(max(abs(v) for v in numbers["setup"]["targets"]))  # u_1 = 0
    assert {"target_errors.png", "tracking.png", "inputs_p2p.png", "inputs_noilc.png"} <= {p.name for p in out.iterdir()}


def test_two_outputs_targets_per_channel_and_dependent_rows():
    """Targets of a single-input, two-output plant as (ny,) rows; outputs that are multiples of each other make the
    target rows dependent: consistent targets are met, inconsistent ones are infeasible at the update."""
    A, B = [[0.9, 0.1], [0.0, 0.7]], [[0.0], [1.0]]
    two = Plant.from_ss(A, B, [[1.0, 0.0], [0.0, 1.0]], dt=DT)
    tr = lift(two, 30)
    op = PointToPoint(points=[0.15, 0.25], targets=[[1.0, 0.2], [0.5, -0.1]]).design(tr, np.zeros((30, 2)))
    u1 = op.update(np.zeros((30, 1)), np.zeros((30, 2)))
    y = tr.response(u1)
    np.testing.assert_allclose(y[op.samples_], [[1.0, 0.2], [0.5, -0.1]], rtol=0, atol=1e-9)
    # second output = 2 x the first: the two target rows of a sample are dependent. Consistent targets (y2 = 2 y1)
    # are met, against numpy's lstsq minimum-norm solution of the stacked rows; inconsistent ones are infeasible at
    # the update, with the tolerance named
    same = Plant.from_ss(A, B, [[1.0, 0.0], [2.0, 0.0]], dt=DT)
    trs = lift(same, 30)
    op = PointToPoint(points=[0.15], targets=[[1.0, 2.0]]).design(trs, np.zeros((30, 2)))
    u1 = op.update(np.zeros((30, 1)), np.zeros((30, 2)))
    # the lifted two-output G by hand from the Markov parameters: C B = 0, C A B != 0 (relative degree 2), so the
    # output sample i (at (i + 2) T) is sum_j C A^(i + 1 - j) B u(j)
    An, Bn, Cn = np.array(A), np.array(B), np.array([[1.0, 0.0], [2.0, 0.0]])
    assert not np.any(Cn @ Bn) and np.all(Cn @ An @ Bn) and trs.r == 2
    Gs = np.zeros((60, 30))
    for i in range(30):
        for j in range(i + 1):
            Gs[2 * i:2 * i + 2, j] = (Cn @ np.linalg.matrix_power(An, i + 1 - j) @ Bn).ravel()
    want = np.linalg.lstsq(Gs[op.rows_], [1.0, 2.0], rcond=None)[0]
    np.testing.assert_allclose(u1.ravel(), want, rtol=0, atol=1e-9 * np.abs(want).max())
    np.testing.assert_allclose(trs.response(u1)[op.samples_], [[1.0, 2.0]], rtol=0, atol=1e-9)
    bad = PointToPoint(points=[0.15], targets=[[1.0, 1.0]]).design(trs, np.zeros((30, 2)))
    with pytest.raises(InfeasibleError, match=r"dependent.*rank 1.*inconsistent.*> 1e-08"):
        bad.update(np.zeros((30, 1)), np.zeros((30, 2)))


def test_windows_outside_the_trial_are_refused_not_clipped():
    """The output grid runs from 0.01 s to 0.60 s: a window reaching past either end is named, not cut to the trial."""
    tr = lift(MODEL, N)
    for w in [(0.45, 5.0), (-0.1, 0.05), (0.59, 0.6000001)]:
        with pytest.raises(OutOfRangeError, match=r"windows\[0\].*outside the trial"):
            PointToPoint(windows=[w]).design(tr)
    op = PointToPoint(windows=[(0.55, 0.6)]).design(tr)  # up to the last sample: every sample of 0.55..0.60 s
    np.testing.assert_array_equal(op.samples_, np.arange(54, 60))


def test_norm_optimal_without_a_definite_input_weight_is_refused():
    """The error weighted at m < N samples leaves G_P^T Q G_P singular: R = 0 with no S has no unique input."""
    with pytest.raises(OutOfRangeError, match="R .or R . S. must be positive definite"):
        law(criterion="norm_optimal", R=0.0)
    with pytest.raises(OutOfRangeError, match="positive definite"):
        law(criterion="norm_optimal", R=np.diag([1.0, 0.0]).reshape(1, 2, 2).repeat(3, axis=0))
    law(criterion="norm_optimal", R=0.0, S=1e-3)  # S makes the sum definite
    law(criterion="energy", R=0.0)  # the energy law's S (default 1) is definite


def test_equality_families_need_equal_finite_sides():
    """cvxpy and PIQP pose an equality row from its lower side alone: a family whose sides differ is refused."""
    from workbench.convex import ConstraintFamily
    from workbench.exceptions import NonFiniteError

    A = np.eye(2)
    with pytest.raises(ArgumentError, match="lower == upper.*row 1"):
        ConstraintFamily("t", A, np.zeros(2), np.array([0.0, 1.0]), lambda u, e: 0.0, equality=True)
    with pytest.raises(NonFiniteError, match="finite"):
        ConstraintFamily("t", A, np.array([0.0, -np.inf]), np.array([0.0, np.inf]), lambda u, e: 0.0, equality=True)
    with pytest.raises(DimensionError, match="one shape"):
        ConstraintFamily("t", A, np.zeros(2), np.zeros(3), lambda u, e: 0.0, equality=True)
    ConstraintFamily("t", A, np.zeros(2), np.array([0.0, 1.0]), lambda u, e: 0.0)  # inequalities: any sides
