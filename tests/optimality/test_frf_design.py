"""optimal_frf_filter / FRFFilter: the learning filter (and Q) designed from measured FRF data alone.

References are independent of the module:
- ``optimal_fir`` on the model (the data sampled on its own grid, radius 0): the same optimum;
- a second formulation in cvxpy (complex moduli ``cp.abs``, solved by Clarabel through cvxpy), for the H step
  and for the Q step's linear programme (the module uses its own cone matrices and HiGHS);
- brute-force sampling of plants inside every disc (random points on the boundary, and a fine phase sweep);
- filter responses by numpy polynomial evaluation of the taps (not LearningFilter.frequency_response);
- the exact H-infinity criterion of the sampled model (slycot) for data without noise.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from workbench import LearningFilter, Plant, lift
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    DimensionError,
    InfeasibleError,
    OutOfRangeError,
    TimeDomainError,
)
from workbench.frf import MeasuredFRF
from workbench.operators.frf_design import FRFFilter, optimal_frf_filter
from workbench.operators.optimal_filter import design_grid, optimal_fir
from workbench.stability import learning_criterion

DT = 0.01
# G(z) = 0.5 (z + 0.3) / ((z - 0.8)(z^2 - 0.6 z + 0.45)): relative degree 2, minimum phase (as test_optimal_filter)
NUM = 0.5 * np.poly([-0.3])
DEN = np.real(np.poly([0.8, 0.3 + 0.6j, 0.3 - 0.6j]))
PLANT = Plant.from_tf(NUM, DEN, dt=DT, name="r=2")
SIMO = Plant.from_tf([[0.2, 0.1], [1.0, -1.0]], np.real(np.poly([0.7, 0.5 + 0.3j, 0.5 - 0.3j])), dt=DT, name="simo")
W_LOG = np.geomspace(0.05, np.pi / DT, 160)


def g_true(w: np.ndarray) -> np.ndarray:
    z = np.exp(1j * w * DT)
    return np.polyval(NUM, z) / np.polyval(DEN, z)


def fir(taps: np.ndarray, lead: int, w: np.ndarray) -> np.ndarray:
    """``(m, channels)``: sum_l c_l e^{-j w (l - lead) T}, by numpy."""
    taps = np.atleast_2d(taps)
    return np.exp(-1j * np.outer(w, np.arange(taps.shape[1]) - lead) * DT) @ taps.T


def q_of(q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """q0 + 2 sum q_k cos(k w T), by numpy."""
    return q[0] + 2.0 * np.cos(np.outer(w, np.arange(1, q.size)) * DT) @ q[1:]


@pytest.fixture(scope="module")
def noisy() -> MeasuredFRF:
    """The plant's FRF with a seeded complex perturbation inside a stated radius (5 % of |G| + 0.005)."""
    rng = np.random.default_rng(3)
    g = g_true(W_LOG)
    radius = 0.05 * np.abs(g) + 0.005
    noise = radius * np.sqrt(rng.uniform(0, 1, W_LOG.size)) * np.exp(2j * np.pi * rng.uniform(0, 1, W_LOG.size))
    return MeasuredFRF(W_LOG, (g + 0.5 * noise)[:, None, None], DT, radius, name="noisy")


@pytest.fixture(scope="module")
def together(noisy) -> object:
    return optimal_frf_filter(noisy, 8, 2, q_taps=6, band=8.0, band_tol=0.02)


# --------------------------------------------------------------------------- radius 0: optimal_fir's optimum


@pytest.mark.parametrize("plant, n_c, n_nc", [(PLANT, 6, 2), (SIMO, 5, 1)])
def test_exact_data_on_optimal_fir_grid_reproduces_optimal_fir(plant, n_c, n_nc):
    ref = optimal_fir(plant, n_c, n_nc, n_grid=256)
    res = optimal_frf_filter(MeasuredFRF.from_plant(plant, design_grid(DT, 256)), n_c, n_nc)
    assert res.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-9)
    np.testing.assert_allclose(res.h_taps, ref.taps, rtol=0, atol=1e-6 * max(1.0, np.abs(ref.taps).max()))
    # the point criterion recomputed by numpy from the taps and the plant's own response
    g = plant.frequency_response(res.frequencies)[:, :, 0]
    hg = np.sum(fir(res.h_taps, n_nc, res.frequencies) * g, axis=1)
    assert np.max(np.abs(1 - hg)) == pytest.approx(res.point_criterion, rel=1e-9, abs=1e-12)
    assert res.Q is None and len(res.history) == 1 and res.history[0].certificate.max_residual < 1e-6


# --------------------------------------------------------------------------- robustness over the discs


def test_robust_design_holds_for_sampled_plants_inside_every_disc(noisy):
    res = optimal_frf_filter(noisy, 8, 2)
    t = res.objective
    h = fir(res.h_taps, 2, W_LOG)[:, 0]
    g, r = noisy.response[:, 0, 0], noisy.radius
    rng = np.random.default_rng(11)
    for _ in range(200):  # random plants with their response on the boundary of every disc
        delta = r * np.exp(2j * np.pi * rng.uniform(0, 1, W_LOG.size))
        assert np.max(np.abs(1 - h * (g + delta))) <= t * (1 + 1e-7)
    # a fine phase sweep finds the worst plant of each disc; the largest over the points reaches t
    phi = np.linspace(0, 2 * np.pi, 2049)
    worst = np.max(np.abs(1 - h[:, None] * (g[:, None] + r[:, None] * np.exp(1j * phi)[None, :])), axis=1)
    assert np.max(worst) <= t * (1 + 1e-7)
    assert np.max(worst) == pytest.approx(t, rel=1e-5)
    # and the true plant (inside the discs by construction) too
    assert np.max(np.abs(1 - h * g_true(W_LOG))) <= t * (1 + 1e-7)
    # the disc costs something: the nominal optimum (radius 0) is strictly smaller
    assert optimal_frf_filter(noisy.with_radius(None), 8, 2).objective < 0.9 * t


def test_h_step_optimum_equals_a_second_cvxpy_formulation(noisy):
    res = optimal_frf_filter(noisy, 8, 2)
    c = cp.Variable(10)
    Em = np.exp(-1j * np.outer(W_LOG, np.arange(10) - 2) * DT)
    hw = Em @ c
    g, r = noisy.response[:, 0, 0], noisy.radius
    prob = cp.Problem(cp.Minimize(cp.max(cp.abs(1 - cp.multiply(g, hw)) + cp.multiply(r, cp.abs(hw)))))
    prob.solve(solver="CLARABEL")
    assert prob.status == "optimal"
    assert res.objective == pytest.approx(prob.value, rel=1e-6)
    cert = res.history[0].certificate
    assert cert.max_residual < 1e-5 and cert.duality_gap < 1e-6  # complementarity summed over 2 x 160 cones


def test_q_fixed_weights_the_cones(noisy):
    """A fixed Q: the H step's optimum is max |Q| (|1 - HG| + r|H|), checked against cvxpy."""
    Q = LearningFilter.from_fir([0.2, 0.6, 0.2], lead=1, dt=DT)  # Q = 0.6 + 0.4 cos(wT), from 1 down to 0.2
    res = optimal_frf_filter(noisy, 8, 2, q_filter=Q)
    qa = np.abs(q_of(np.array([0.6, 0.2]), W_LOG))
    c = cp.Variable(10)
    hw = np.exp(-1j * np.outer(W_LOG, np.arange(10) - 2) * DT) @ c
    g, r = noisy.response[:, 0, 0], noisy.radius
    t = cp.Variable()
    prob = cp.Problem(cp.Minimize(t), [cp.multiply(qa, cp.abs(1 - cp.multiply(g, hw)))
                                       + cp.multiply(qa * r, cp.abs(hw)) <= t])
    prob.solve(solver="CLARABEL")
    assert prob.status == "optimal"
    # both at the solvers' default tolerances (a tight cvxpy solve gives 0.0765607, 3e-6 below either)
    assert res.objective == pytest.approx(prob.value, rel=1e-5)
    h = fir(res.h_taps, 2, W_LOG)[:, 0]
    achieved = np.max(qa * (np.abs(1 - h * g) + r * np.abs(h)))
    assert achieved <= res.objective * (1 + 1e-9) and achieved == pytest.approx(res.objective, rel=1e-5)
    assert res.objective < optimal_frf_filter(noisy, 8, 2).objective


# --------------------------------------------------------------------------- L and Q together


def test_alternation_is_monotone_and_meets_the_band(together, noisy):
    res = together
    v, t = res.values, res.objectives
    assert len(v) >= 3 and res.converged
    # the recorded values are monotone by the acceptance rule, so that is not tested; instead each recorded value is
    # recomputed by numpy from the step's own H and Q, and the solvers' optima t are tested to be monotone below
    g, r = noisy.response[:, 0, 0], noisy.radius
    for s in res.history:
        h = s.H.frequency_response(W_LOG)[:, 0, 0]
        qa = 1.0 if s.Q is None else np.abs(s.Q.frequency_response(W_LOG)[:, 0, 0])
        assert s.value == pytest.approx(np.max(qa * (np.abs(1 - h * g) + r * np.abs(h))), rel=1e-9)
    assert [s.kind for s in res.history[:3]] == ["H0", "Q", "H"]  # H0: the discs ignored, its t nominal
    assert t[0] <= v[0] and t[0] == pytest.approx(optimal_frf_filter(noisy.with_radius(None), 8, 2).objective,
                                                  rel=1e-6)
    assert np.all(np.diff(t[1:]) <= 1e-6 * t[1:-1])  # the solvers' optima: up to their tolerance
    np.testing.assert_allclose(v[1:], t[1:], rtol=1e-5)  # each iterate's value is its programme's optimum
    plain = optimal_frf_filter(noisy, 8, 2)  # Q = 1, robust
    assert v[-1] < 0.8 * plain.objective  # Q helps
    q = res.q_coefficients
    qw = q_of(q, W_LOG)
    band = W_LOG <= 8.0
    assert np.all(np.abs(qw[band] - 1) <= 0.02 + 1e-9)
    assert np.all(np.abs(qw) <= 1 + 1e-9)
    # the LearningFilter Q has this response (real: zero phase)
    np.testing.assert_allclose(res.Q.frequency_response(W_LOG)[:, 0, 0], qw, atol=1e-12)
    # final value by numpy on the points
    h = fir(res.h_taps, 2, W_LOG)[:, 0]
    g, r = noisy.response[:, 0, 0], noisy.radius
    val = np.abs(qw) * (np.abs(1 - h * g) + r * np.abs(h))
    assert np.max(val) == pytest.approx(res.point_criterion, rel=1e-12)
    assert res.point_criterion <= res.objective * (1 + 1e-7)
    assert res.point_criterion == pytest.approx(res.objective, rel=1e-6)


def test_q_step_equals_a_second_solver(together, noisy):
    """The last Q step's LP (HiGHS in the module) against cvxpy + Clarabel, for the same H."""
    res = together
    h = fir(res.h_taps, 2, W_LOG)[:, 0]
    g, r = noisy.response[:, 0, 0], noisy.radius
    cvec = np.abs(1 - h * g) + r * np.abs(h)
    q = cp.Variable(7)
    C = np.hstack([np.ones((W_LOG.size, 1)), 2 * np.cos(np.outer(W_LOG, np.arange(1, 7)) * DT)])
    qw = C @ q
    band = W_LOG <= 8.0
    prob = cp.Problem(cp.Minimize(cp.max(cp.multiply(cvec, cp.abs(qw)))),
                      [cp.abs(qw) <= 1, cp.abs(qw[band] - 1) <= 0.02])
    prob.solve(solver="CLARABEL")
    last = res.history[-1]
    assert last.kind == "Q"
    assert last.objective == pytest.approx(prob.value, rel=1e-6)
    assert last.certificate.max_residual < 1e-7


def test_criterion_on_data_and_on_the_true_plant(together, noisy):
    """A's criterion on the data (points + disc) agrees with ours at the points; the exact criterion of the
    true plant (inside the discs) is below the design's t up to what lies between the points."""
    res = together
    crit = learning_criterion(noisy, res.L, q_filter=res.Q)
    assert crit.method == "frf"
    assert crit.sampled_max == pytest.approx(res.point_criterion, rel=1e-9)
    assert crit.value >= crit.sampled_max
    exact = learning_criterion(PLANT, res.L, q_filter=res.Q, method="exact").value
    dense = np.geomspace(W_LOG[0], W_LOG[-1], 20000)
    h = fir(res.h_taps, 2, dense)[:, 0]
    assert exact >= np.max(np.abs(q_of(res.q_coefficients, dense) * (1 - h * g_true(dense)))) - 1e-9
    assert exact <= crit.value + 1e-9  # the true plant lies in the discs: A's bound holds for it


def test_stop_band_is_met_or_infeasible(noisy):
    res = optimal_frf_filter(noisy, 8, 2, q_taps=10, band=5.0, stop=(150.0, 0.3))
    qw = q_of(res.q_coefficients, W_LOG)
    assert np.all(np.abs(qw[W_LOG >= 150.0]) <= 0.3 + 1e-9)
    assert np.all(np.diff(res.values) <= 1e-12 * res.values[:-1])
    with pytest.raises(InfeasibleError, match="no zero-phase Q with 2 coefficient"):
        optimal_frf_filter(noisy, 8, 2, q_taps=2, band=5.0, band_tol=0.01, stop=(6.0, 0.01))


# --------------------------------------------------------------------------- the law


def test_law_uses_the_data_only_and_applies_q(together, noisy):
    tr = lift(PLANT, 60)
    law = FRFFilter(8, 2, q_taps=6, band=8.0, frf=noisy).design(tr)
    np.testing.assert_allclose(law.filter_.evaluate(np.exp(1j * W_LOG * DT)),
                               together.L.evaluate(np.exp(1j * W_LOG * DT)), atol=1e-9)
    assert not law.tags().causal
    # the update is Q (u + H e) with errors outside the trial zero: by numpy convolution
    rng = np.random.default_rng(5)
    u, e = rng.standard_normal((60, 1)), rng.standard_normal((60, 1))
    r = tr.r
    taps = law.taps_[0]
    ep = np.concatenate([np.zeros(20), e[:, 0], np.zeros(20)])
    # Delta u(i) = sum_l c_l dy(i + lead - l) = sum_l c_l e(i + lead - l - r), e(i) = dy(i + r)
    du = np.array([sum(taps[l] * ep[20 + i + (2 - l) - r] for l in range(10)) for i in range(60)])  # noqa: E741
    v = np.concatenate([np.zeros(20), u[:, 0] + du, np.zeros(20)])
    q = law.result_.q_coefficients
    qq = np.concatenate([q[:0:-1], q])
    K = q.size - 1
    want = np.array([sum(qq[k] * v[20 + i + K - k] for k in range(2 * K + 1)) for i in range(60)])
    np.testing.assert_allclose(law.update(u, e)[:, 0], want, atol=1e-10)
    with pytest.raises(TimeDomainError, match="dt"):
        FRFFilter(8, 2, frf=noisy).design(lift(Plant.from_tf(NUM, DEN, dt=2 * DT), 30))


def test_law_without_data_samples_the_model():
    tr = lift(PLANT, 40)
    law = FRFFilter(6, 2, n_grid=256).design(tr)
    ref = optimal_fir(PLANT, 6, 2, n_grid=256)
    assert law.result_.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-9)


# --------------------------------------------------------------------------- bad input


def test_bad_input_is_named(noisy):
    two_in = MeasuredFRF(W_LOG, np.ones((W_LOG.size, 1, 2)), DT)
    with pytest.raises(DimensionError, match="one input"):
        optimal_frf_filter(two_in, 4, 1)
    with pytest.raises(ArgumentTypeError, match="MeasuredFRF"):
        optimal_frf_filter(PLANT, 4, 1)
    with pytest.raises(OutOfRangeError, match="radius"):
        noisy.with_radius(-noisy.radius)
    with pytest.raises(OutOfRangeError, match="Nyquist"):
        optimal_frf_filter(noisy, 4, 1, q_taps=3, band=1.01 * np.pi / DT)
    with pytest.raises(OutOfRangeError, match="holds no measured frequency"):
        optimal_frf_filter(noisy, 4, 1, q_taps=3, band=0.01)
    with pytest.raises(ArgumentError, match="needs band"):
        optimal_frf_filter(noisy, 4, 1, q_taps=3)
    with pytest.raises(ArgumentError, match="not both"):
        optimal_frf_filter(noisy, 4, 1, q_taps=3, band=5.0, q_filter={"cutoff": 3.0, "order": 2})
    with pytest.raises(ArgumentError, match="need q_taps"):
        optimal_frf_filter(noisy, 4, 1, band=5.0)
    with pytest.raises(OutOfRangeError, match="band_tol"):
        optimal_frf_filter(noisy, 4, 1, q_taps=3, band=5.0, band_tol=1.0)
    with pytest.raises(OutOfRangeError, match="stop"):
        optimal_frf_filter(noisy, 4, 1, q_taps=3, band=5.0, stop=(4.0, 0.1))
    with pytest.raises(OutOfRangeError, match="n_causal"):
        optimal_frf_filter(noisy, 0, 0)
    with pytest.raises(ArgumentError, match="not both"):
        FRFFilter(4, 1, q_taps=3, band=5.0, q_filter={"cutoff": 3.0, "order": 2})


def test_law_refuses_data_of_another_plant_shape(noisy):
    """Data of a one-input two-output plant on a one-output trial: a 2-channel H on a 1-channel trial must not be
    designed (its lifted matrix would have the wrong shape)."""
    two_out = MeasuredFRF.from_plant(SIMO, W_LOG)
    with pytest.raises(DimensionError, match=r"2x1 .*plant 1x1"):
        FRFFilter(4, 1, frf=two_out).design(lift(PLANT, 20))
    law = FRFFilter(4, 1, frf=noisy).design(lift(PLANT, 20))  # the matching data design
    assert law.lifted_matrices()[0].shape == (20, 20)


# --------------------------------------------------------------------------- the study's data path


def test_study_measurement_covers_the_true_loop_and_reads_back():
    from workbench.studies import frf_design as study

    st = study.setup()
    data, facts = study.measure(st)
    P = st["true"]  # the true loop's response by the resolvent, written out here
    z = np.exp(1j * data.omega * P.dt)
    g = np.array([(P.C @ np.linalg.solve(zi * np.eye(P.nx) - P.A, P.B))[0, 0] + P.D[0, 0] for zi in z])
    over = np.abs(data.response[:, 0, 0] - g) / data.radius
    assert np.all(over <= 1.0) and facts["noise_over_radius"] == pytest.approx(over.max(), rel=1e-9)
    zero = np.flatnonzero(data.radius >= np.abs(data.response[:, 0, 0]))
    assert facts["disc_holds_zero_from_hz"] == pytest.approx(data.omega[zero[0]] / (2 * np.pi))
    back, diff = study.round_trip(data)
    assert diff <= 1e-12 * np.abs(data.response).max()
    np.testing.assert_allclose(back.response, data.response, rtol=1e-12, atol=0)


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::workbench.exceptions.InaccurateSolutionWarning")  # Clarabel's AlmostSolved,
def test_study_check_certifies_the_data_design_on_the_true_loop():
    """(an H step of the servo's data ends 'almost solved' with our KKT residual below 1e-7)"""
    from workbench.studies import frf_design as study

    rows = {r["design"]: r for r in study.check()}
    together = rows["FRF data, L and Q together"]
    assert together["criterion_true"] < 1 and together["state"] == "converges"
    assert together["criterion_data_points"] < 1
    assert rows["FRF data, Q = 1"]["criterion_data_points"] >= 1 - 1e-6  # discs holding 0: no H certifies
