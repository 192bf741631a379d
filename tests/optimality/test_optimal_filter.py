"""OptimalFilter / optimal_fir: the FIR filter minimising Suzuki et al.'s criterion (eq. (15)) by an SOCP.

References are independent of the module: a second cvxpy formulation (complex moduli, SCS), plant and
filter responses by numpy polynomial evaluation, truncated model inverses by scipy's lfilter as feasible
points, the exact H-infinity re-check, the maximum modulus bound at an unstable zero (eqs. (16)-(17)),
lifted matrices written out sample by sample.

Measured on Suzuki's joint (true plant, inductance kept; n_noncausal = 1 = r, 20 causal taps, 2048 points):
2 ms position 1.00000001 (>= 1: eq. (17)), position + velocity 3e-12 (exact criterion 6e-15: an FIR Bezout
inverse h1 g1 + h2 g2 = d_g exists); 12 ms position 0.69573, position + velocity 2e-12; 30 ms position 1.632e-4,
position + velocity 1e-11. At 2 ms with one or two more samples of lead the position optimum is
1/|z0| = 0.48841 and 1/|z0|^2 = 0.23854.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import pytest
import scipy.signal as sig
from hypothesis import given, settings
from hypothesis import strategies as st

import workbench as wb
from reports.suzuki_stability import joint_models
from workbench import (
    DimensionError,
    InaccurateSolutionWarning,
    NonFiniteError,
    NotDesignedError,
    Plant,
    SolverFailure,
    TimeDomainError,
    UnstableSystemError,
    lift,
    vec,
)
from workbench.convex import Certificate, KKTCertificate, SOCPCertificate, check_status
from workbench.exceptions import ArgumentTypeError, InfeasibleError, OutOfRangeError
from workbench.operators import optimal_filter as of
from workbench.operators.optimal_filter import OptimalFilter, optimal_fir
from workbench.problems import load_problem
from workbench.stability import unstable_zero_bound

KKT_TOL = 1e-6
DT = 0.01

# G(z) = 0.5 (z + 0.3) / ((z - 0.8)(z^2 - 0.6 z + 0.45)): relative degree 2, minimum phase
NUM = 0.5 * np.poly([-0.3])
DEN = np.real(np.poly([0.8, 0.3 + 0.6j, 0.3 - 0.6j]))
PLANT = Plant.from_tf(NUM, DEN, dt=DT, name="r=2")
# one input, two outputs (a position-like and a velocity-like channel over one denominator)
SIMO = Plant.from_tf([[0.2, 0.1], [1.0, -1.0]], np.real(np.poly([0.7, 0.5 + 0.3j, 0.5 - 0.3j])), dt=DT, name="simo")


# --------------------------------------------------------------------------- independent numpy helpers


def tf_response(num, den, w, dt=DT):
    z = np.exp(1j * np.asarray(w) * dt)
    return np.polyval(num, z) / np.polyval(den, z)


def plant_response(plant: Plant, w) -> np.ndarray:
    """``(m, ny)`` by the resolvent, written out here (not Plant.frequency_response)."""
    z = np.exp(1j * np.asarray(w) * plant.dt)
    out = np.empty((z.size, plant.ny), dtype=complex)
    for i, zi in enumerate(z):
        out[i] = (plant.C @ np.linalg.solve(zi * np.eye(plant.nx) - plant.A, plant.B))[:, 0] + plant.D[:, 0]
    return out


def fir_response(taps, lead, w, dt=DT):
    """``(m, channels)``: sum_k c_k e^{-j w k T} with k = l - lead."""
    taps = np.atleast_2d(taps)
    k = np.arange(taps.shape[1]) - lead
    return np.exp(-1j * np.outer(w, k) * dt) @ taps.T


def grid_max(HG):
    return float(np.max(np.abs(1.0 - HG)))


def check_certificate(res):
    c = res.certificate
    assert res.status == "optimal"
    assert c.max_residual < KKT_TOL, c
    for name in ("stationarity_t", "stationarity_taps", "stationarity_slack", "primal_feasibility",
                 "dual_feasibility", "complementary_slackness", "duality_gap"):
        assert 0.0 <= getattr(c, name) <= c.max_residual


@pytest.fixture(scope="module")
def suzuki():
    prob = load_problem("suzuki_joint")
    return {T: joint_models(prob, T) for T in (0.002, 0.012, 0.030)}


# --------------------------------------------------------------------------- optimality


def test_optimum_agrees_with_second_solver_and_formulation():
    """A formulation written here (cp.abs of complex residuals, no scaling) solved by SCS at 1e-9."""
    res = optimal_fir(PLANT, 3, 2, n_grid=256)
    check_certificate(res)
    w = res.frequencies
    k = np.arange(-2, 3)
    A = tf_response(NUM, DEN, w)[:, None] * np.exp(-1j * np.outer(w, k) * DT)
    c = cp.Variable(k.size)
    prob = cp.Problem(cp.Minimize(cp.max(cp.abs(1 - A @ c))))
    prob.solve(solver="SCS", eps_abs=1e-9, eps_rel=1e-9, max_iters=200_000)
    assert prob.status == "optimal"
    np.testing.assert_allclose(res.objective, prob.value, rtol=1e-5)
    np.testing.assert_allclose(res.grid_criterion, grid_max(A @ res.taps[0]), rtol=1e-12)
    # and the same problem through the module with SCS itself
    scs = optimal_fir(PLANT, 3, 2, n_grid=256, solver="SCS", solver_options={"eps_abs": 1e-9, "eps_rel": 1e-9,
                                                                            "max_iters": 200_000})
    np.testing.assert_allclose(scs.objective, res.objective, rtol=1e-5)


@st.composite
def minimum_phase_plants(draw):
    """``(num, den, r)``: poles in |z| <= 0.9, zeros in |z| <= 0.85, relative degree 1 or 2."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(1, 4))
    r = draw(st.integers(1, min(2, n)))

    def roots(count, radius):
        out = []
        while len(out) < count:
            if count - len(out) >= 2 and rng.random() < 0.5:
                z = rng.uniform(0.1, radius) * np.exp(1j * rng.uniform(0.1, np.pi - 0.1))
                out += [z, np.conj(z)]
            else:
                out.append(rng.uniform(-radius, radius))
        return out

    gain = rng.uniform(0.2, 5.0) * rng.choice([-1.0, 1.0])
    return gain * np.atleast_1d(np.real(np.poly(roots(n - r, 0.85)))), np.real(np.poly(roots(n, 0.9))), r


@settings(max_examples=25)
@given(minimum_phase_plants(), st.integers(1, 10))
def test_optimum_never_above_truncated_model_inverse(case, n_causal):
    """Any FIR of the same length is feasible: here the truncated impulse response of z^r / G."""
    num, den, r = case
    plant = Plant.from_tf(num, den, dt=DT)
    assert plant.relative_degree == r
    res = optimal_fir(plant, n_causal, r, n_grid=512)
    check_certificate(res)
    # G = z^-r N(z^-1) / D(z^-1), so the causal part of 1/G is D/N in powers of z^-1
    n_taps = n_causal + r
    impulse = np.zeros(n_taps)
    impulse[0] = 1.0
    inv_taps = sig.lfilter(den, num, impulse)
    w = res.frequencies
    G = tf_response(num, den, w)
    feasible = grid_max(fir_response(inv_taps, r, w)[:, 0] * G)
    assert res.objective <= feasible + 1e-7
    # the reported grid value is the optimum, and the exact criterion is never below it
    assert res.grid_criterion == pytest.approx(grid_max(fir_response(res.taps, r, w)[:, 0] * G), rel=1e-9, abs=1e-12)
    assert abs(res.objective - res.grid_criterion) <= 1e-7
    assert res.criterion.value >= res.grid_criterion - 1e-9
    assert res.gap == pytest.approx(res.criterion.value - res.grid_criterion, abs=1e-15)


def test_exact_recheck_gap_is_small_on_a_dense_grid(suzuki):
    G = suzuki[0.012].G.output(0)
    res = optimal_fir(G, 12, 1, n_grid=4096)
    check_certificate(res)
    assert res.criterion.method == "exact"
    assert res.criterion.value >= res.grid_criterion - 1e-9
    assert res.gap <= 1e-6 * res.criterion.value
    op = OptimalFilter(12, 1, n_grid=4096).design(lift(G, 20))
    assert op.criterion_.value >= op.result_.grid_criterion - 1e-9
    np.testing.assert_allclose(op.taps_, res.taps, rtol=1e-6, atol=1e-9 * np.max(np.abs(res.taps)))


def test_one_certificate_vocabulary_for_the_socp_and_the_qp():
    """SOCPCertificate and KKTCertificate share the residual names and max_residual (convex.RESIDUALS)."""
    import dataclasses

    from workbench.convex import RESIDUALS

    res = optimal_fir(PLANT, 3, 2, n_grid=64)
    c = res.certificate
    assert isinstance(c, SOCPCertificate) and isinstance(c, Certificate) and issubclass(KKTCertificate, Certificate)
    names = {f.name for f in dataclasses.fields(Certificate)}
    assert set(RESIDUALS) <= names
    assert set(RESIDUALS) <= {f.name for f in dataclasses.fields(KKTCertificate)}
    assert c.max_residual == max(getattr(c, n) for n in RESIDUALS)
    # stationarity is the worst of its parts; the former names read the same numbers
    assert c.stationarity == max(c.stationarity_t, c.stationarity_taps, c.stationarity_slack)
    assert c.complementary_slackness == c.complementarity
    # the objective the certificate saw is the SOCP optimum t
    assert c.objective == pytest.approx(res.objective, rel=1e-12)
    assert abs(c.objective - c.dual_objective) <= c.duality_gap * max(1.0, abs(c.objective)) * (1 + 1e-9)
    d = c.as_dict()
    assert d["max_residual"] == c.max_residual and set(RESIDUALS) <= set(d)


def test_kkt_certificate_detects_wrong_dual_sign():
    """cvxpy's SOC duals lie in the cone with Lagrangian c'y - z's; negated duals must fail the check."""
    # min t s.t. |(1 - x, 1)| <= t: optimum x = 1, t = 1, dual z = (1, (0, -1)) with z's = 0
    cones = [of._cone(np.array([[1.0, 0.0]]), 0.0, [np.array([[0.0, -1.0]]), np.zeros((1, 2))], [1.0, 1.0])]
    slices = {"t": slice(0, 1), "taps": slice(1, 2), "slack": slice(2, 2)}
    y, c = np.array([1.0, 1.0]), np.array([1.0, 0.0])
    good = of._kkt(c, y, cones, [(np.array([1.0]), np.array([[0.0], [-1.0]]))], slices)
    bad = of._kkt(c, y, cones, [(np.array([-1.0]), np.array([[0.0], [1.0]]))], slices)
    assert good.max_residual < 1e-15
    assert bad.stationarity_t > 0.5 and bad.dual_feasibility > 0.5 and bad.duality_gap > 0.5
    # and cvxpy's own duals of that problem pass
    t, x = cp.Variable(), cp.Variable()
    soc = cp.SOC(cp.reshape(t, (1,), order="F"), cp.vstack([cp.reshape(1 - x, (1,), order="F"), np.ones(1)]), axis=0)
    cp.Problem(cp.Minimize(t), [soc]).solve(solver="CLARABEL")
    z0, z1 = soc.dual_value
    assert z0[0] > 0.99 and z1[1, 0] < -0.99  # z0 >= ||z1||: in the cone, not its negative
    assert of._kkt(c, np.array([t.value, x.value]), cones, [soc.dual_value], slices).max_residual < 1e-7


# --------------------------------------------------------------------------- Suzuki's joint


def test_unstable_sampling_zero_blocks_position_learning_at_2ms(suzuki):
    """Eqs. (16)-(17): with lead r, |1 - H(z0) G(z0)| = 1 at the zero z0 outside the circle."""
    G = suzuki[0.002].G.output(0)
    assert G.relative_degree == 1
    assert unstable_zero_bound(G) > 2.0
    res = optimal_fir(G, 20, 1, n_grid=2048)
    check_certificate(res)
    assert res.objective >= 1 - 1e-6
    assert res.criterion.value >= 1 - 1e-9


@pytest.mark.parametrize("m", [1, 2])
def test_extra_lead_beats_the_unstable_zero_bound_exactly(suzuki, m):
    """With m more samples of lead than r, 1 - HG has a pole at infinity and eq. (17) no longer applies;
    the infimum over stable H is |z0|^-m (max modulus for w^m - F, F(1/z0) = 0), reached by HG = 1 - (z/z0)^m."""
    G = suzuki[0.002].G.output(0)
    bound = unstable_zero_bound(G) ** -m
    res = optimal_fir(G, 20, 1 + m, n_grid=2048)
    check_certificate(res)
    assert bound - 1e-6 <= res.objective <= bound + 1e-5
    assert res.criterion.value >= bound * (1 - 1e-7)


def test_lead_below_relative_degree_cannot_learn():
    """With lead < r, HG vanishes at z = infinity, so |1 - HG| = 1 there and, by maximum modulus, sup >= 1."""
    assert SIMO.relative_degree == 2
    for plant in (SIMO, PLANT):
        res = optimal_fir(plant, 6, 1, n_grid=256)
        assert res.objective >= 1 - 1e-6 and res.criterion.value >= 1 - 1e-9
        assert optimal_fir(plant, 6, 2, n_grid=256).objective < 0.5


def test_position_velocity_learning_meets_the_criterion_at_2ms(suzuki):
    G = suzuki[0.002].G
    assert G.ny == 2
    res = optimal_fir(G, 20, 1, n_grid=2048)
    check_certificate(res)
    assert res.filter.channels == 2 and res.taps.shape == (2, 21)
    assert res.objective < 1 and res.criterion.value < 1
    assert res.criterion.value < 1e-6  # h1 g1 + h2 g2 = d_g has an FIR solution: an exact inverse


def test_position_learning_meets_the_criterion_at_30ms(suzuki):
    G = suzuki[0.030].G.output(0)
    assert unstable_zero_bound(G) < 1
    res = optimal_fir(G, 20, 1, n_grid=2048)
    check_certificate(res)
    assert res.objective < 1e-3 and res.criterion.value < 1e-3


def test_robust_position_velocity_design_from_model_and_joint(suzuki):
    """Designed on G' (no inductance) with the true joint in ``plants``: both inverted well at 2 ms."""
    G, Gm, _, _ = suzuki[0.002]
    res = optimal_fir(Gm, 20, 1, plants=[G], n_grid=2048)
    check_certificate(res)
    assert res.robust_criterion < 1e-2
    assert wb.learning_criterion(G, res.filter).value <= res.objective + 1e-6


# --------------------------------------------------------------------------- the filter and the operator


@pytest.mark.parametrize(("plant", "n_causal", "n_noncausal"),
                         [(PLANT, 3, 2), (PLANT, 5, 0), (PLANT, 0, 4), (SIMO, 4, 2), (SIMO, 0, 3)])
def test_filter_frequency_response_is_sum_of_taps(plant, n_causal, n_noncausal):
    res = optimal_fir(plant, n_causal, n_noncausal, n_grid=128)
    assert res.taps.shape == (plant.ny, n_causal + n_noncausal) and res.lead == n_noncausal
    w = np.linspace(0, np.pi / DT, 301)
    np.testing.assert_allclose(res.filter.frequency_response(w)[:, 0, :], fir_response(res.taps, n_noncausal, w),
                               rtol=1e-10, atol=1e-10 * np.max(np.abs(res.taps)))
    HG = np.sum(fir_response(res.taps, n_noncausal, res.frequencies) * plant_response(plant, res.frequencies), axis=1)
    assert res.grid_criterion == pytest.approx(grid_max(HG), rel=1e-9)


def hand_lifted(taps, lead, r, N):
    """du(i) = sum_k c_k dy(i - k), dy(i') = e(i' - r): the (N, N ny) matrix, sample-major columns."""
    ny, n_taps = taps.shape
    L = np.zeros((N, N * ny))
    for i in range(N):
        for j in range(ny):
            for tap in range(n_taps):
                col = i - (tap - lead) - r
                if 0 <= col < N:
                    L[i, col * ny + j] += taps[j, tap]
    return L


@pytest.mark.parametrize(("plant", "n_causal", "n_noncausal"), [(PLANT, 3, 2), (PLANT, 4, 3), (SIMO, 3, 2)])
def test_operator_conforms_to_interface(plant, n_causal, n_noncausal):
    N = 40
    lifted = lift(plant, N)
    op = OptimalFilter(n_causal, n_noncausal, n_grid=128)
    with pytest.raises(NotDesignedError):
        op.lifted_matrices()
    assert op.design(lifted) is op and op.is_designed
    assert op.filter_ is op.result_.filter and op.criterion_ is op.result_.criterion
    L0, L1 = op.lifted_matrices()
    assert L1 is None and L0.shape == (N, N * plant.ny)
    np.testing.assert_allclose(L0, op.filter_.lifted(N, shift=lifted.r), rtol=0, atol=0)
    np.testing.assert_allclose(L0, hand_lifted(op.taps_, n_noncausal, lifted.r, N), rtol=0,
                               atol=1e-12 * np.max(np.abs(op.taps_)))
    rng = np.random.default_rng(4)
    u, e = rng.standard_normal((N, 1)), rng.standard_normal((N, plant.ny))
    np.testing.assert_allclose(vec(op.update(u, e)), vec(u) + L0 @ vec(e), rtol=0, atol=1e-11 * np.max(np.abs(L0)))
    assert op.get_params()["n_causal"] == n_causal
    with pytest.raises(TypeError):
        op.design(plant)


# --------------------------------------------------------------------------- robustness and options


def perturbed_plants():
    """The r = 2 plant with gain and pole changes."""
    return [Plant.from_tf(1.2 * NUM, DEN, dt=DT), Plant.from_tf(0.8 * NUM, np.real(np.poly([0.75, 0.35 + 0.55j,
                                                                                              0.35 - 0.55j])), dt=DT)]


def test_robust_design_bounds_every_plant():
    plants = perturbed_plants()
    nominal = optimal_fir(PLANT, 6, 2, n_grid=1024)
    res = optimal_fir(PLANT, 6, 2, plants=plants, n_grid=1024)
    check_certificate(res)
    t = res.objective
    assert t >= nominal.objective - 1e-8 and t > 2 * nominal.objective  # robustness costs here
    w = res.frequencies
    H = fir_response(res.taps, 2, w)[:, 0]
    grids = [grid_max(H * plant_response(p, w)[:, 0]) for p in (PLANT, *plants)]
    assert max(grids) <= t + 1e-7 and max(grids) >= t - 1e-6  # the bound is active on some plant
    exact = [wb.learning_criterion(p, res.filter).value for p in (PLANT, *plants)]
    assert max(exact) <= t + 1e-6
    assert res.robust_criterion == pytest.approx(max(exact), rel=1e-12)
    assert nominal.robust_criterion is None


def test_exchange_method_ends_at_the_whole_grid_optimum():
    """The exchange method (default) and one SOCP over all 1024 points give the same optimum."""
    plants = perturbed_plants()
    ex = optimal_fir(PLANT, 6, 2, plants=plants, n_grid=1024)
    full = optimal_fir(PLANT, 6, 2, plants=plants, n_grid=1024, exchange=False)
    for res in (ex, full):
        check_certificate(res)  # a certificate of the whole-grid SOCP in both cases
    assert ex.iterations > 1 and ex.working_frequencies.size < ex.frequencies.size / 10
    assert full.iterations == 1 and full.working_frequencies.size == full.frequencies.size
    np.testing.assert_array_equal(ex.frequencies, full.frequencies)
    assert ex.objective == pytest.approx(full.objective, rel=1e-7)  # (the robust taps are not unique)
    # the working set holds the points where the bound is active
    w, H = ex.frequencies, fir_response(ex.taps, 2, ex.frequencies)[:, 0]
    worst = np.max([np.abs(1 - H * plant_response(p, w)[:, 0]) for p in (PLANT, *plants)], axis=0)
    assert w[np.argmax(worst)] in ex.working_frequencies


def test_exchange_iteration_limit_warns(monkeypatch):
    monkeypatch.setattr(of, "MAX_EXCHANGES", 1)
    with pytest.warns(InaccurateSolutionWarning, match="exchange"):
        optimal_fir(PLANT, 6, 2, plants=perturbed_plants(), n_grid=1024)


def test_uncertainty_guarantee_holds_for_sampled_perturbations():
    def W(w):
        return 0.05 + 0.4 * w / (np.pi / DT)

    plants = perturbed_plants()[:1]
    res = optimal_fir(PLANT, 6, 2, plants=plants, uncertainty=W, n_grid=512)
    check_certificate(res)
    w = res.frequencies
    t, Wg = res.objective, W(w)
    H = fir_response(res.taps, 2, w)[:, 0]
    rng = np.random.default_rng(7)
    worst = 0.0
    for p in (PLANT, *plants):
        HG = H * plant_response(p, w)[:, 0]
        delta = Wg * np.sqrt(rng.uniform(size=(400, w.size))) * np.exp(2j * np.pi * rng.uniform(size=(400, w.size)))
        assert np.max(np.abs(1 - HG * (1 + delta))) <= t + 1e-7
        # the worst Delta, aligned against 1 - HG, reaches |1 - HG| + W |HG|
        aligned = -Wg * np.exp(1j * (np.angle(1 - HG) - np.angle(HG)))
        worst = max(worst, np.max(np.abs(1 - HG * (1 + aligned))))
        assert np.max(np.abs(1 - HG) + Wg * np.abs(HG)) <= t + 1e-7
    assert worst >= t - 1e-6  # the guarantee is tight
    assert t > optimal_fir(PLANT, 6, 2, plants=plants, n_grid=512).objective + 1e-3


def test_uncertainty_of_one_or_more_forces_the_trivial_bound():
    """|1 - HG| + W |HG| >= 1 for W >= 1: the optimum is 1 (e.g. H = 0)."""
    res = optimal_fir(PLANT, 4, 2, uncertainty=1.0, n_grid=256)
    assert res.objective == pytest.approx(1.0, abs=1e-6)


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate:UserWarning")  # cvxpy's own
@pytest.mark.parametrize(("plant", "bound"), [(PLANT, 2.0), (SIMO, 1.0)], ids=["siso", "simo"])
def test_hf_bound_respected_and_active(plant, bound):
    """||H|| <= bound above w_from; then |1 - HG| >= 1 - bound ||G|| there (Cauchy-Schwarz), which decides t.

    That optimum is degenerate (only the Nyquist point is active, many taps reach it): Clarabel may stop
    at "AlmostSolved" (optimal_inaccurate), so the test relies on our KKT certificate.
    """
    w_from = 0.5 * np.pi / DT
    free = optimal_fir(plant, 6, 2, n_grid=512)
    w = free.frequencies
    assert np.max(np.linalg.norm(fir_response(free.taps, 2, w)[w >= w_from], axis=1)) > bound  # would violate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InaccurateSolutionWarning)
        res = optimal_fir(plant, 6, 2, hf_bound=(w_from, bound), n_grid=512)
    assert res.status in ("optimal", "optimal_inaccurate") and res.certificate.max_residual < KKT_TOL
    w = res.frequencies
    band = w >= w_from
    assert w_from in w
    Hn = np.linalg.norm(fir_response(res.taps, 2, w), axis=1)  # ||(h1, ..., h_ny)|| per frequency
    assert np.max(Hn[band]) <= bound * (1 + 1e-7)
    assert np.max(Hn[band]) >= bound * (1 - 1e-5)
    lower = 1 - bound * np.min(np.linalg.norm(plant_response(plant, w[band]), axis=1))
    assert lower - 1e-7 <= res.objective <= lower + 1e-6
    assert res.objective >= free.objective - 1e-8


def test_hf_bound_agrees_with_independent_formulation():
    """A notch in |G| below w_from makes the bound shape the whole optimum (not just the Nyquist point)."""
    zero = 0.9 * np.exp(0.3j * np.pi)
    num = np.real(np.poly([zero, np.conj(zero)]))
    plant = Plant.from_tf(num, DEN, dt=DT)
    w_from, bound = 0.35 * np.pi / DT, 1.0
    res = optimal_fir(plant, 8, 2, hf_bound=(w_from, bound), n_grid=512)
    check_certificate(res)
    w = res.frequencies
    k = np.arange(-2, 8)
    E = np.exp(-1j * np.outer(w, k) * DT)
    c = cp.Variable(k.size)
    band = w >= w_from
    prob = cp.Problem(cp.Minimize(cp.max(cp.abs(1 - (tf_response(num, DEN, w)[:, None] * E) @ c))),
                      [cp.abs(E[band] @ c) <= bound])
    prob.solve(solver="CLARABEL")  # SCS needs ~20 s here; the formulation (unscaled, complex) is the reference
    assert prob.status == "optimal"
    np.testing.assert_allclose(res.objective, prob.value, rtol=1e-5)
    assert res.objective > optimal_fir(plant, 8, 2, n_grid=512).objective + 0.1  # the bound costs
    assert np.max(np.abs(fir_response(res.taps, 2, w)[band, 0])) <= bound * (1 + 1e-7)


def test_hf_bound_zero_everywhere_gives_the_zero_filter():
    """Every request is feasible (H = 0, t = 1); hf_bound = (0, 0) leaves only that."""
    res = optimal_fir(PLANT, 4, 2, hf_bound=(0.0, 0.0), n_grid=256)
    check_certificate(res)
    assert res.objective == pytest.approx(1.0, abs=1e-7)
    assert np.max(np.abs(res.taps)) < 1e-6


# --------------------------------------------------------------------------- errors and status


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(OutOfRangeError, match="n_causal"):
        OptimalFilter(-1, 1)
    with pytest.raises(ArgumentTypeError, match="n_noncausal"):
        OptimalFilter(2, 1.5)
    with pytest.raises(OutOfRangeError, match="at least one tap"):
        OptimalFilter(0, 0)
    with pytest.raises(OutOfRangeError, match="n_grid"):
        OptimalFilter(2, 1, n_grid=1)
    with pytest.raises(OutOfRangeError, match="n_grid"):
        OptimalFilter(2, 1, n_grid=0)
    with pytest.raises(OutOfRangeError, match="uncertainty"):
        OptimalFilter(2, 1, uncertainty=-0.1)
    with pytest.raises(OutOfRangeError, match="bound"):
        OptimalFilter(2, 1, hf_bound=(10.0, -1.0))
    with pytest.raises(NonFiniteError, match="w_from"):
        OptimalFilter(2, 1, hf_bound=(np.nan, 1.0))
    with pytest.raises(DimensionError, match="hf_bound"):
        OptimalFilter(2, 1, hf_bound=(1.0,))
    with pytest.raises(SolverFailure, match="solver"):
        OptimalFilter(2, 1, solver="NO_SUCH_SOLVER")
    with pytest.raises(TypeError, match="plants"):
        OptimalFilter(2, 1, plants=PLANT)
    with pytest.raises(TypeError, match="exchange"):
        OptimalFilter(2, 1, exchange="yes")
    with pytest.raises(DimensionError, match=r"pi/T"):
        optimal_fir(PLANT, 2, 1, hf_bound=(2 * np.pi / DT, 1.0))


def test_bad_plants_raise_clear_errors():
    other_dt = Plant.from_tf(NUM, DEN, dt=2 * DT)
    with pytest.raises(TimeDomainError, match=r"plants\[0\]"):
        optimal_fir(PLANT, 3, 2, plants=[other_dt])
    with pytest.raises(DimensionError, match=r"plants\[1\].*output"):
        optimal_fir(PLANT, 3, 2, plants=[PLANT, SIMO])
    two_inputs = Plant.from_ss(np.diag([0.5, 0.2]), np.eye(2), [[1.0, 1.0]], dt=DT)
    with pytest.raises(DimensionError, match="one input"):
        optimal_fir(two_inputs, 3, 1)
    with pytest.raises(UnstableSystemError, match="unstable"):
        optimal_fir(Plant.from_tf([1.0], [1.0, -1.1], dt=DT), 3, 1)
    with pytest.raises(TimeDomainError):
        optimal_fir(Plant.from_tf([1.0], [1.0, 1.0]), 3, 1)
    with pytest.raises(DimensionError, match="uncertainty"):
        optimal_fir(PLANT, 3, 2, uncertainty=lambda w: np.ones(3), n_grid=64)
    with pytest.raises(TimeDomainError):
        OptimalFilter(3, 2, plants=[other_dt]).design(lift(PLANT, 20))


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate:UserWarning")  # cvxpy's own
def test_solver_status_handling():
    with pytest.raises(SolverFailure, match="OSQP"):  # installed, but no second-order cones
        optimal_fir(PLANT, 3, 2, n_grid=64, solver="OSQP")
    with pytest.warns(InaccurateSolutionWarning, match="optimal_inaccurate"):
        res = optimal_fir(PLANT, 3, 2, n_grid=64, solver="SCS", solver_options={"max_iters": 10})
    assert res.status == "optimal_inaccurate"
    # the one status handling of convex.py, for the SOCPs and the QPs: cvxpy's status constants
    for status in (cp.settings.INFEASIBLE, cp.settings.UNBOUNDED, cp.settings.USER_LIMIT, cp.settings.SOLVER_ERROR,
                   cp.settings.INFEASIBLE_OR_UNBOUNDED, None):
        with pytest.raises(SolverFailure, match=repr(status)):
            check_status("optimal_fir", status, "X")
    for status in (cp.settings.INFEASIBLE, cp.settings.INFEASIBLE_INACCURATE):
        with pytest.raises(InfeasibleError, match="X returned status"):
            check_status("optimal_fir", status, "X")
    with pytest.warns(InaccurateSolutionWarning, match="largest residual 0.5"):
        check_status("optimal_fir", cp.settings.OPTIMAL_INACCURATE, "X", certificate=res.certificate.__class__(
            0.5, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0))
    check_status("optimal_fir", cp.settings.OPTIMAL, "X")  # no error, no warning
