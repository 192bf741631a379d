"""Fast criteria (issue 14): the structured lifted criteria against the dense reference, the exact criterion on
slycot against python-control's linfnorm, and the SOCP filter on Clarabel directly against the cvxpy path."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from workbench import Plant, lift
from workbench.stability import (
    DENSE_SIZE,
    NORM_RTOL,
    LiftedCriteria,
    _Factor,
    _golub_kahan,
    lifted_criteria,
)
from workbench.verdict import MARGIN

N_LONG = DENSE_SIZE + 64  # past the dense size: the structured path


def _stable_plant(rng, order: int = 3, dt: float = 0.01, ny: int = 1, nu: int = 1) -> Plant:
    poles = rng.uniform(0.2, 0.9, order) * rng.choice([-1, 1], order)
    A = np.diag(poles) + np.triu(rng.standard_normal((order, order)) * 0.1, 1)
    B = rng.standard_normal((order, nu))
    C = rng.standard_normal((ny, order))
    return Plant(A, B, C, np.zeros((ny, nu)), dt)


def _fir_toeplitz(taps: np.ndarray, N: int, lead: int) -> np.ndarray:
    """Banded Toeplitz with entry (i, l) = taps[i - l + lead] (``lead`` super-diagonals)."""
    col = np.zeros(N)
    row = np.zeros(N)
    for k, c in enumerate(taps):
        d = k - lead
        if d >= 0 and d < N:
            col[d] = c
        elif d < 0 and -d < N:
            row[-d] = c
    row[0] = col[0]
    return sla.toeplitz(col, row)


def _agree(fast: LiftedCriteria, ref: LiftedCriteria, rho_rel: float = 1e-10) -> None:
    assert fast.spectral_radius == pytest.approx(ref.spectral_radius, rel=rho_rel, abs=1e-13)
    # the Lanczos value is a lower bound (to rounding) and the stated error covers the gap to the dense norm
    lo, hi = fast.induced_norm_bounds
    assert lo <= ref.induced_norm * (1 + 1e-12) + 1e-14
    assert ref.induced_norm <= hi * (1 + 1e-12) + 1e-14
    assert fast.induced_norm_error <= 0.1 * MARGIN * max(1.0, ref.induced_norm)  # far inside the verdict margin
    assert fast.induced_norm == pytest.approx(ref.induced_norm, rel=1e-8)
    assert fast.asymptotic_state == ref.asymptotic_state and fast.monotone_state == ref.monotone_state


@pytest.mark.parametrize("seed", range(4))
def test_causal_toeplitz_law_matches_dense(seed):
    rng = np.random.default_rng(seed)
    tr = lift(_stable_plant(rng), N_LONG)
    h_r = tr.G[0, 0]
    taps = np.r_[rng.uniform(0.2, 1.6) / h_r, rng.standard_normal(3) * 0.1 / abs(h_r)]
    L0 = _fir_toeplitz(taps, N_LONG, 0)
    fast, ref = lifted_criteria(tr.G, L0), lifted_criteria(tr.G, L0, method="dense")
    assert fast.method == ref.method == "triangular" and fast.norm_method == "lanczos" and ref.norm_method == "dense"
    _agree(fast, ref, rho_rel=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_time_varying_block_triangular_mimo_matches_dense(seed):
    """Block lower triangular (2 x 2 blocks), not Toeplitz: the eigenvalues of the diagonal blocks."""
    rng = np.random.default_rng(10 + seed)
    N, m = N_LONG // 2, 2
    mask = np.kron(np.tril(np.ones((N, N))), np.ones((m, m))).astype(bool)
    G = np.where(mask, rng.standard_normal((N * m, N * m)) * 0.02, 0.0)
    L0 = np.where(mask, rng.standard_normal((N * m, N * m)) * 0.02, 0.0)
    for i in range(N):  # diagonal blocks with complex eigenvalues of I - G_ii L0_ii
        s = slice(i * m, (i + 1) * m)
        G[s, s] = rng.standard_normal((m, m))
        L0[s, s] = rng.standard_normal((m, m)) * 0.5
    fast, ref = lifted_criteria(G, L0, N=N), lifted_criteria(G, L0, method="dense")
    assert fast.method == "triangular" and ref.method == "eig"  # the dense path sees no scalar triangle
    _agree(fast, ref, rho_rel=1e-9)


def test_two_trial_and_q_filtered_causal_maps_match_dense():
    rng = np.random.default_rng(5)
    tr = lift(_stable_plant(rng), N_LONG)
    h_r = tr.G[0, 0]
    L0 = _fir_toeplitz(np.array([0.8 / h_r, 0.1 / h_r]), N_LONG, 0)
    L1 = _fir_toeplitz(np.array([0.3 / h_r, -0.05 / h_r]), N_LONG, 0)
    _agree(lifted_criteria(tr.G, L0, L1), lifted_criteria(tr.G, L0, L1, method="dense"))
    Q = _fir_toeplitz(np.array([0.6, 0.3, 0.1]), N_LONG, 0)  # causal Q
    fast = lifted_criteria(tr.G, L0, Q=Q)
    assert fast.map == "input" and fast.method == "triangular"
    _agree(fast, lifted_criteria(tr.G, L0, Q=Q, method="dense"))
    fast2 = lifted_criteria(tr.G, L0, L1, Q=Q)
    _agree(fast2, lifted_criteria(tr.G, L0, L1, Q=Q, method="dense"))


@pytest.mark.parametrize("weight", [1e-2, 1e-6])
def test_symmetric_norm_optimal_map_matches_dense(weight):
    rng = np.random.default_rng(7)
    G = lift(_stable_plant(rng), N_LONG).G
    L0 = np.linalg.solve(G.T @ G + weight * np.eye(N_LONG), G.T)
    fast, ref = lifted_criteria(G, L0), lifted_criteria(G, L0, method="dense")
    assert fast.method == "symmetric" and ref.method == "eig"
    assert fast.spectral_radius == pytest.approx(ref.spectral_radius, rel=1e-12)
    assert fast.induced_norm == pytest.approx(ref.induced_norm, rel=1e-12)
    assert fast.spectral_radius_error <= 1e-12


def test_non_causal_non_symmetric_map_keeps_dense_eigenvalues():
    rng = np.random.default_rng(8)
    tr = lift(_stable_plant(rng), N_LONG)
    h_r = tr.G[0, 0]
    L0 = _fir_toeplitz(np.array([0.2 / h_r, 0.5 / h_r, 0.1 / h_r]), N_LONG, 1)  # one sample of lead beyond r
    fast, ref = lifted_criteria(tr.G, L0), lifted_criteria(tr.G, L0, method="dense")
    assert fast.method == ref.method == "eig" and fast.norm_method == "lanczos"
    _agree(fast, ref)


@pytest.mark.parametrize("two_trial", [False, True])
def test_non_causal_map_with_a_contracting_norm_reports_the_norm_bound(two_trial):
    """A non-causal, non-symmetric map whose induced norm is below 1: the spectral radius is reported as the bound
    rho <= ||M0|| (two-trial: (a + sqrt(a^2 + 4b)) / 2), which holds against the dense eigenvalues and gives the same
    verdicts; no dense eigenvalue problem is solved."""
    a = np.real(np.poly([0.9, 0.5 + 0.3j, 0.5 - 0.3j]))
    tr = lift(Plant.from_tf([1.0], a, dt=0.01), N_LONG)  # all-pole: G^-1 is banded
    G = tr.G
    L0 = 0.5 * np.linalg.inv(G) + 0.1 / np.linalg.norm(G, 2) * np.eye(N_LONG, k=1)  # one super-diagonal: non-causal
    L1 = 0.1 * np.linalg.inv(G) if two_trial else None
    fast, ref = lifted_criteria(G, L0, L1), lifted_criteria(G, L0, L1, method="dense")
    assert fast.method == "bound" and ref.method == "eig" and fast.norm_method == "lanczos"
    assert ref.spectral_radius <= fast.spectral_radius < 1 - MARGIN
    if not two_trial:
        lo, hi = fast.induced_norm_bounds
        assert fast.spectral_radius == pytest.approx(hi, rel=1e-12)
    assert fast.induced_norm == pytest.approx(ref.induced_norm, rel=1e-8)
    assert fast.asymptotic_state == ref.asymptotic_state and fast.monotone_state == ref.monotone_state


@pytest.mark.parametrize(("p", "q"), [(1, 1), (2, 1), (1, 2), (2, 3)])
def test_fft_products_of_block_toeplitz_factors_match_dense(p, q):
    rng = np.random.default_rng(p * 10 + q)
    N = 80
    t = rng.standard_normal((2 * N - 1, p, q))  # blocks t_{-(N-1)} .. t_{N-1}
    k = np.arange(N)[:, None] - np.arange(N)[None, :] + N - 1
    A = t[k].transpose(0, 2, 1, 3).reshape(N * p, N * q)
    f = _Factor(A, p, q)
    assert f.toeplitz and not f.lower
    x, y = rng.standard_normal(N * q), rng.standard_normal(N * p)
    np.testing.assert_allclose(f.mv(x), A @ x, rtol=0, atol=1e-12 * np.abs(A).sum(axis=1).max() * np.abs(x).max())
    np.testing.assert_allclose(f.rmv(y), A.T @ y, rtol=0, atol=1e-12 * np.abs(A).sum(axis=0).max() * np.abs(y).max())
    A[3 * p, 5 * q] += 1.0  # one entry off the pattern: not Toeplitz, dense products
    assert not _Factor(A, p, q).toeplitz


def test_golub_kahan_brackets_the_norm_of_random_matrices():
    rng = np.random.default_rng(2)
    for n in (5, 40, 300):
        A = rng.standard_normal((n, n)) @ np.diag(rng.uniform(0, 1, n) ** 3)
        theta, err, steps = _golub_kahan(A.__matmul__, A.T.__matmul__, n)
        true = np.linalg.norm(A, 2)
        assert theta <= true * (1 + 1e-12) and true <= theta + err + 1e-12 * true
        assert err <= NORM_RTOL * theta and steps <= n


def test_verdict_widens_to_marginal_by_the_stated_error():
    near = 1.0 - 3 * MARGIN  # converges with no error; within the margin once the error is 5 MARGIN
    exact = LiftedCriteria(near, near, True, True, "triangular")
    assert exact.monotone_state == exact.asymptotic_state == "converges"
    loose = LiftedCriteria(near, near, False, False, "symmetric", norm_method="lanczos",
                           induced_norm_error=5 * MARGIN, spectral_radius_error=5 * MARGIN)
    assert loose.monotone_state == loose.asymptotic_state == "marginal"
    huge = LiftedCriteria(0.5, 0.5, False, False, "symmetric", induced_norm_error=2.0)
    assert huge.monotone_state == "marginal"


def test_bad_method_and_trial_length():
    from workbench.exceptions import ChoiceError, DimensionError

    with pytest.raises(ChoiceError, match="method"):
        lifted_criteria(np.eye(3), np.eye(3), method="arpack")
    G = np.eye(2 * N_LONG)
    with pytest.raises(DimensionError, match="N = 7"):
        lifted_criteria(G, G, N=7)


# --------------------------------------------------------------------------- the exact criterion on slycot


def _random_filter(rng, channels: int, dt: float, lead: int):
    from workbench import LearningFilter

    taps = rng.standard_normal((channels, lead + 3)) * 0.4
    return LearningFilter.from_fir(taps, lead=lead, dt=dt, name="random FIR")


def _cases():
    from workbench import LearningFilter

    rng = np.random.default_rng(20)
    dt = 0.01
    out = []
    for k in range(4):  # SISO: FIR with a lead, and an IIR filter
        G = _stable_plant(rng, order=2 + k % 2, dt=dt)
        out.append((G, _random_filter(rng, 1, dt, lead=k % 3), None))
    iir = LearningFilter.from_tf([0.6, -0.2, 0.05], [1.0, -0.3], dt)  # lead 1
    out.append((_stable_plant(rng, dt=dt), iir, None))
    out.append((_stable_plant(rng, dt=dt, ny=2), _random_filter(rng, 2, dt, lead=1), None))  # SIMO
    Gm = _stable_plant(rng, order=3, dt=dt, ny=2, nu=2)  # square MIMO, rows with different leads
    out.append((Gm, [_random_filter(rng, 2, dt, lead=1), _random_filter(rng, 2, dt, lead=2)], None))
    for zero_phase in (False, True):  # with a robustness filter
        out.append((_stable_plant(rng, dt=dt), _random_filter(rng, 1, dt, lead=2),
                    {"cutoff": 8.0, "order": 2, "zero_phase": zero_phase}))
    out.append((Gm, [_random_filter(rng, 2, dt, lead=1), _random_filter(rng, 2, dt, lead=1)],
                {"cutoff": 10.0, "order": 2}))
    return out


@pytest.mark.parametrize("case", range(10))
def test_exact_criterion_on_slycot_equals_python_control_linfnorm(case):
    import control as ct

    from workbench.stability import (
        _as_rows,
        _check_pair,
        _criterion_exact,
        _criterion_system,
        _q_of,
        criterion_response,
        learning_criterion,
    )

    plant, H, q = _cases()[case]
    rows = _as_rows(H)
    form = _check_pair(plant, rows)
    Q = _q_of(plant, q)
    ours, w_ours = _criterion_exact(plant, rows, form, Q)
    sys, _ = _criterion_system(plant, rows, form, Q)
    ref, w_ref = ct.linfnorm(sys, tol=1e-12)
    assert ours == pytest.approx(ref, rel=1e-9)
    # the peaks may differ where two are equal: compare the function's values there, not the frequencies
    f = criterion_response(plant, rows, [w_ours, w_ref], q)
    assert f[0] == pytest.approx(ours, rel=1e-8) and f[1] == pytest.approx(ref, rel=1e-8)
    # and the public function, against its grid cross-check (the grid never exceeds the true supremum)
    exact = learning_criterion(plant, H, q_filter=q)
    grid = learning_criterion(plant, H, method="grid", q_filter=q)
    assert exact.value == pytest.approx(ours, rel=1e-12)
    assert grid.value <= exact.value * (1 + 1e-9) and grid.value == pytest.approx(exact.value, rel=1e-6)


def test_exact_criterion_of_a_static_loop():
    """No states at all (a static plant, a one-tap causal filter): the norm is the gain, no AB13DD call."""
    from workbench import LearningFilter, learning_criterion

    G = Plant(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.5]]), 0.01)
    H = LearningFilter.from_fir([[1.2]], lead=0, dt=0.01)
    res = learning_criterion(G, H)
    assert res.value == pytest.approx(abs(1 - 0.6), rel=1e-14) and res.frequency == 0.0


# --------------------------------------------------------------------------- the SOCP filter on Clarabel directly


def _fir_both_ways(monkeypatch, *args, **kwargs):
    import workbench.operators.optimal_filter as of

    direct = of.optimal_fir(*args, **kwargs)
    monkeypatch.setattr(of, "DIRECT_CLARABEL", False)
    via_cvxpy = of.optimal_fir(*args, **kwargs)
    monkeypatch.setattr(of, "DIRECT_CLARABEL", True)
    return direct, via_cvxpy


@pytest.mark.parametrize("seed", range(3))
def test_optimal_fir_on_clarabel_directly_equals_the_cvxpy_path(monkeypatch, seed):
    rng = np.random.default_rng(30 + seed)
    plant = _stable_plant(rng, order=3, dt=0.01)
    options = {} if seed != 2 else {"uncertainty": 0.1, "plants": (_stable_plant(rng, order=3, dt=0.01),),
                                    "hf_bound": (200.0, 50.0)}
    direct, ref = _fir_both_ways(monkeypatch, plant, 6, 1 + seed % 2, n_grid=256, **options)
    tol = 1e-6 * max(1.0, abs(ref.objective))  # both solve the same SOCP: equal to the solver's tolerance
    assert direct.objective == pytest.approx(ref.objective, abs=tol)
    assert direct.status == "optimal" and ref.status == "optimal"
    # the same certificate (our KKT check of each answer) is small for both
    assert direct.certificate.max_residual < 1e-5 and ref.certificate.max_residual < 1e-5
    assert direct.iterations >= 1 and direct.criterion.value == pytest.approx(ref.criterion.value, rel=1e-5, abs=1e-7)
    np.testing.assert_array_equal(direct.working_frequencies.size > 0, True)


def test_optimal_filter_design_without_cvxpy_import():
    """The default design (Clarabel) runs without importing cvxpy or python-control (a fresh interpreter)."""
    import subprocess
    import sys

    code = ("import sys; from workbench import OptimalFilter, lift, Plant;"
            "p = Plant.from_tf([0.2], [1.0, -0.8], 0.01); OptimalFilter(6, 1, n_grid=128).design(lift(p, 50));"
            "print('cvxpy' in sys.modules, 'control' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_clarabel_option_that_is_no_setting_is_refused():
    from workbench.exceptions import SolverFailure
    from workbench.operators.optimal_filter import optimal_fir

    plant = Plant.from_tf([0.2], [1.0, -0.8], 0.01)
    with pytest.raises(SolverFailure, match="no Clarabel setting"):
        optimal_fir(plant, 4, 1, n_grid=64, solver_options={"eps_abs": 1e-9})


def test_check_row_verdicts_widen_by_the_stated_errors():
    from workbench.designs import _verdicts

    row = {"criterion": None, "spectral_radius": 1.0 - 3 * MARGIN, "induced_norm": 1.0 - 3 * MARGIN}
    sharp = _verdicts(row, True, 1000, MARGIN)
    assert sharp["asymptotic"] == sharp["monotone"] == "converges" and sharp["converges"] is True
    loose = _verdicts({**row, "spectral_radius_error": 0.0, "induced_norm_error": 5 * MARGIN}, True, 1000, MARGIN)
    assert loose["asymptotic"] == "converges" and loose["monotone"] == "marginal"
    assert loose["tolerance"] == MARGIN  # the row keeps the margin it states; only the verdict widened
    bound = _verdicts({**row, "spectral_radius_method": "bound"}, False, 1000, MARGIN)
    assert "spectral radius <= induced norm" in bound["reason"] and "spectral radius <=" not in sharp["reason"]


def test_worst_of_a_plant_set_keeps_the_widest_error_and_the_bound():
    from workbench.designs import _worst

    rows = [{"design": "d", "kind": "k", "T": 0.01, "N": 1000, "criterion": None, "spectral_radius": r,
             "induced_norm": r, "spectral_radius_error": 0.0, "induced_norm_error": err, "spectral_radius_method": m}
            for r, err, m in ((0.5, 5 * MARGIN, "triangular"), (1.0 - 3 * MARGIN, 0.0, "bound"))]
    out = _worst(rows, False, MARGIN)
    assert out["induced_norm_error"] == 5 * MARGIN and out["spectral_radius_method"] == "bound"
    assert out["monotone"] == "marginal" and out["asymptotic"] == "converges"
    assert "spectral radius <= induced norm" in out["reason"]


def test_a_diagonal_map_is_triangular_not_symmetric():
    """Causal and symmetric (a static plant, a P-type gain): the diagonal decides, no dense eigenvalues."""
    G = np.diag(np.linspace(0.5, 1.5, N_LONG))
    res = lifted_criteria(G, 0.8 * np.eye(N_LONG))
    assert res.method == "triangular" and res.norm_method == "lanczos"
    want = np.max(np.abs(1 - 0.8 * np.diag(G)))
    assert res.spectral_radius == pytest.approx(want, rel=1e-14)
    assert res.induced_norm == pytest.approx(want, rel=1e-10)


def test_fast_fft_length_is_scipys():
    import scipy.fft as sfft

    from workbench.stability import _fast_len

    assert [_fast_len(n) for n in range(1, 3000)] == [sfft.next_fast_len(n, real=True) for n in range(1, 3000)]
