"""Learning stability criteria: Suzuki et al.'s H-infinity criterion, lifted criteria, Kim and Bien.

References are computed independently: transfer functions from ``scipy.signal.ss2tf`` and
``numpy.polyval`` maximised by brute force on a dense grid (``tests/reference.py``), dense
eigenvalues and 2-norms by numpy, and Kim and Bien's quantities by hand.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given
from hypothesis import strategies as st

from tests.reference import criterion_function, dense_sup, lifted_plant
from tests.strategies import stable_discrete_plants
from workbench import (
    DimensionError,
    KimBien,
    LearningFilter,
    Plant,
    PType,
    TimeDomainError,
    UnstableSystemError,
    kim_bien_conditions,
    learning_criterion,
    lift,
    lifted_criteria,
)
from workbench.stability import criterion_response

DT = 0.01
REL = 1e-6  # exact vs grid vs brute force, relative

# --------------------------------------------------------------------------- helpers


@st.composite
def stable_filters(draw, channels: int, dt: float = DT, max_poles: int = 2, max_lead: int = 3,
                   radius: float = 0.9):
    """A random stable learning filter row, possibly non-causal (lead up to ``max_lead``)."""
    nums, dens = [], []
    for _ in range(channels):
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        n_poles = draw(st.integers(0, max_poles))
        lead = draw(st.integers(0, max_lead))
        if n_poles == 2 and rng.random() < 0.5:
            r, th = rng.uniform(0.05, radius), rng.uniform(0.05, np.pi - 0.05)
            poles = [r * np.exp(1j * th), r * np.exp(-1j * th)]
        else:
            poles = list(rng.uniform(-radius, radius, n_poles))
        den = np.real(np.poly(poles)) if poles else np.ones(1)
        num = rng.standard_normal(n_poles + lead + 1) * rng.uniform(0.1, 1.0)
        nums.append(num)
        dens.append(den)
    return LearningFilter.from_tf(nums, dens, dt)


def polys(h: LearningFilter):
    """The raw polynomials of a filter row (the reference evaluates them itself)."""
    return [np.array(n) for n in h.num], [np.array(d) for d in h.den]


def reference_sup(plant: Plant, rows) -> tuple[float, float, object]:
    rows = rows if isinstance(rows, list) else [rows]
    f = criterion_function(plant, [polys(h) for h in rows])
    value, at = dense_sup(f, 0.0, np.pi / plant.dt)
    return value, at, f


def check_against_reference(plant: Plant, rows) -> None:
    ex = learning_criterion(plant, rows, method="exact")
    gr = learning_criterion(plant, rows, method="grid")
    ref, _, f = reference_sup(plant, rows)
    assert ex.method == "exact" and gr.method == "grid"
    assert ex.value == pytest.approx(gr.value, rel=REL)
    assert ex.value == pytest.approx(ref, rel=REL)
    assert gr.value == pytest.approx(ref, rel=REL)
    # neither method can beat a true supremum by more than rounding
    assert ref <= ex.value * (1 + 1e-9) + 1e-12
    # .frequency is where the supremum is reached
    w_n = np.pi / plant.dt
    for res in (ex, gr):
        assert -1e-9 * w_n <= res.frequency <= w_n * (1 + 1e-9)
        assert f(np.array([min(res.frequency, w_n)]))[0] == pytest.approx(ref, rel=REL)
        assert res.satisfied == (res.value < 1.0)


# --------------------------------------------------------------------------- exact vs grid vs brute


@given(data=st.data())
def test_exact_grid_and_brute_force_agree_on_random_stable_pairs(data):
    plant = data.draw(stable_discrete_plants(max_states=4, max_outputs=2, dt=DT))
    H = data.draw(stable_filters(plant.ny))
    check_against_reference(plant, H)
    assert learning_criterion(plant, H).form == ("siso" if plant.ny == 1 else "simo")


@pytest.mark.parametrize("lead", [1, 2, 4])
def test_non_causal_filter_agrees_with_brute_force(lead):
    rng = np.random.default_rng(lead)
    plant = Plant.from_tf([0.3, 0.1], np.real(np.poly([0.8 * np.exp(0.4j), 0.8 * np.exp(-0.4j), -0.3])), DT)
    H = LearningFilter.from_tf(rng.standard_normal(3 + lead) * 0.5, np.poly([0.5, -0.2]), DT)
    assert H.lead == lead
    check_against_reference(plant, H)


def test_criterion_response_matches_reference_function():
    rng = np.random.default_rng(7)
    plant = Plant.from_tf([[0.2, 0.1], [1.0, -1.0]], np.poly([0.7, 0.2]), DT)
    H = LearningFilter.from_tf([rng.standard_normal(3), rng.standard_normal(2)], [[1.0, -0.4], [1.0]], DT)
    _, _, f = reference_sup(plant, H)
    w = np.linspace(0, np.pi / DT, 501)
    np.testing.assert_allclose(criterion_response(plant, H, w), f(w), rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------- SIMO and MIMO forms


def test_simo_value_is_sup_of_one_minus_h1g1_minus_h2g2():
    """One input, two outputs: the criterion is |1 - h1 G1 - h2 G2|, not sigma_max(I - G H)."""
    den = np.poly([0.9, 0.5])
    g1, g2 = np.array([0.05, 0.04]), np.array([1.0, -1.0]) * 0.5  # position-like, velocity-like
    plant = Plant.from_tf([g1, g2], den, DT)
    h_num1, h_den1 = np.array([2.0, -1.5, 0.3]), np.array([1.0, 0.2])
    h_num2, h_den2 = np.array([0.8, -0.4]), np.array([1.0])
    H = LearningFilter.from_tf([h_num1, h_num2], [h_den1, h_den2], DT)
    res = learning_criterion(plant, H)
    assert res.form == "simo"

    def f(w):
        z = np.exp(1j * w * DT)
        G1, G2 = np.polyval(g1, z) / np.polyval(den, z), np.polyval(g2, z) / np.polyval(den, z)
        h1, h2 = np.polyval(h_num1, z) / np.polyval(h_den1, z), np.polyval(h_num2, z) / np.polyval(h_den2, z)
        return np.abs(1 - h1 * G1 - h2 * G2)

    ref, _ = dense_sup(f, 0, np.pi / DT)
    assert res.value == pytest.approx(ref, rel=REL)
    assert learning_criterion(plant, H, method="grid").value == pytest.approx(ref, rel=REL)

    # the SVD form would always be >= 1 for one input and two outputs (I - G H has eigenvalue 1)
    def svd_form(w):
        z = np.exp(1j * w * DT)
        dz = np.polyval(den, z)
        G = np.stack([np.polyval(g1, z) / dz, np.polyval(g2, z) / dz], axis=1)[:, :, None]
        h1 = np.polyval(h_num1, z) / np.polyval(h_den1, z)
        Hr = np.stack([h1, np.polyval(h_num2, z)], axis=1)[:, None, :]
        return np.linalg.svd(np.eye(2)[None] - G @ Hr, compute_uv=False)[:, 0]

    assert np.min(svd_form(np.linspace(0, np.pi / DT, 101))) >= 1 - 1e-12
    assert abs(res.value - dense_sup(svd_form, 0, np.pi / DT)[0]) > 1e-3


def _random_square_plant(rng, n: int, m: int = 2) -> Plant:
    poles = rng.uniform(-0.85, 0.85, n)
    V = rng.standard_normal((n, n)) + 3 * np.eye(n)
    A = V @ np.diag(poles) @ np.linalg.inv(V)
    return Plant.from_ss(A, rng.standard_normal((n, m)), rng.standard_normal((m, n)) * 0.5, dt=DT)


@pytest.mark.parametrize("seed", range(5))
def test_square_mimo_value_is_sup_sigma_max_of_i_minus_gh(seed):
    rng = np.random.default_rng(100 + seed)
    plant = _random_square_plant(rng, n=int(rng.integers(2, 5)))
    # two rows with different leads (0..2) and dynamics
    rows = []
    for k in range(2):
        lead = int(rng.integers(0, 3))
        rows.append(LearningFilter.from_tf(
            [rng.standard_normal(2 + lead) * 0.4, rng.standard_normal(1 + lead) * 0.4],
            [np.poly([rng.uniform(-0.8, 0.8)]), np.ones(1)], DT, name=f"row{k}"))
    res = learning_criterion(plant, rows)
    assert res.form == "mimo"
    check_against_reference(plant, rows)


def test_square_mimo_diagonal_static_case_by_hand():
    """G = diag(b1/(z-a1), b2/(z-a2)), H = diag(g1, g2) z: sigma_max = max of the two SISO sups."""
    a1, b1, g1, a2, b2, g2 = 0.5, 1.0, 0.8, -0.3, 0.5, 1.5
    plant = Plant.from_ss(np.diag([a1, a2]), np.diag([b1, b2]), np.eye(2), dt=DT)
    rows = [LearningFilter.from_fir([[g1], [0.0]], lead=1, dt=DT),
            LearningFilter.from_fir([[0.0], [g2]], lead=1, dt=DT)]

    def siso_sup(a, b, g):  # |(1 - g b) - a z^-1| / |1 - a z^-1| is monotone in cos(w T)
        c = 1 - g * b
        return max(abs(c - a) / abs(1 - a), abs(c + a) / abs(1 + a))

    expected = max(siso_sup(a1, b1, g1), siso_sup(a2, b2, g2))
    for method in ("exact", "grid"):
        assert learning_criterion(plant, rows, method=method).value == pytest.approx(expected, rel=1e-9)


# --------------------------------------------------------------------------- closed form


@pytest.mark.parametrize(
    ("a", "b", "gamma", "T", "at_nyquist"),
    [
        (0.6, 0.4, 1.5, 0.05, True),  # c = 0.4: |c - a|/(1 - a) = 0.5 < |c + a|/(1 + a) = 0.625
        (-0.5, 0.5, 1.0, 0.05, False),  # c = 0.5: 1/1.5 at w = 0, 0 at Nyquist
        (0.3, 2.0, 0.5, 0.01, False),  # gamma b = 1: a/(1 - a) at w = 0
        (-0.7, 1.0, 1.8, 0.002, True),  # c = -0.8: |c - a|/(1 - a) = 0.1/1.7, |c + a|/(1 + a) = 5
    ],
)
def test_closed_form_first_order_plant_with_one_step_lead(a, b, gamma, T, at_nyquist):
    r"""G = b/(z - a), H = gamma z: |1 - gamma b z/(z - a)| = |c - a e^{-jwT}| / |1 - a e^{-jwT}|,
    c = 1 - gamma b, a ratio monotone in cos(wT), so the sup is at w = 0 or w = pi/T."""
    c = 1 - gamma * b
    at_zero, at_pi = abs(c - a) / abs(1 - a), abs(c + a) / abs(1 + a)
    expected = at_pi if at_nyquist else at_zero
    assert (at_pi > at_zero) == at_nyquist
    G = Plant.from_tf([b], [1, -a], T)
    H = LearningFilter.from_tf([gamma, 0.0], [1.0], T)
    w_expected = np.pi / T if at_nyquist else 0.0
    for method in ("exact", "grid"):
        res = learning_criterion(G, H, method=method)
        assert res.value == pytest.approx(expected, rel=1e-9)
        assert res.frequency == pytest.approx(w_expected, abs=1e-6 * np.pi / T)
        assert res.satisfied == (expected < 1)


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize("method", ["exact", "grid"])
def test_unstable_plant_raises_and_names_the_pole(method):
    G = Plant.from_tf([1.0], np.poly([1.25, 0.5]), DT)
    H = LearningFilter.from_tf([1.0, 0.0], [1.0], DT)
    with pytest.raises(UnstableSystemError, match=r"unstable.*1\.25"):
        learning_criterion(G, H, method=method)


@pytest.mark.parametrize("method", ["exact", "grid"])
@pytest.mark.parametrize("den_roots", [[1.5], [0.2, -1.0], [1.125 * np.exp(0.3j), 1.125 * np.exp(-0.3j)]])
def test_unstable_or_marginal_filter_raises_and_names_the_poles(method, den_roots):
    G = Plant.from_tf([1.0], [1.0, -0.5], DT)
    H = LearningFilter.from_tf([1.0, 0.0, 0.0], np.real(np.poly(den_roots)), DT)
    bad = [p for p in den_roots if abs(p) >= 1]
    with pytest.raises(UnstableSystemError, match="unstable") as info:
        learning_criterion(G, H, method=method)
    msg = str(info.value)
    assert bad
    for p in bad:  # the message lists the offending poles (rounded to 6 digits)
        assert str(float(np.round(np.real(p), 6))) in msg


def test_wrong_channel_count_raises_dimension_error():
    siso = Plant.from_tf([1.0], [1.0, -0.5], DT)
    simo = Plant.from_tf([[1.0], [1.0, 0.0]], [1.0, -0.5], DT)
    one = LearningFilter.from_tf([1.0, 0.0], [1.0], DT)
    two = LearningFilter.from_tf([[1.0, 0.0], [0.5]], [1.0], DT)
    with pytest.raises(DimensionError, match="channel"):
        learning_criterion(siso, two)
    with pytest.raises(DimensionError, match="channel"):
        learning_criterion(simo, one)
    square = _random_square_plant(np.random.default_rng(1), n=2)
    with pytest.raises(DimensionError, match="row"):
        learning_criterion(square, [two])
    with pytest.raises(DimensionError, match="row"):
        learning_criterion(siso, [one, one])
    wide = Plant.from_ss(np.diag([0.5, 0.2, 0.1]), np.eye(3)[:, :2], np.eye(3), dt=DT)  # 2 in, 3 out
    three = LearningFilter.from_tf([[1.0], [1.0], [1.0]], [1.0], DT)
    with pytest.raises(DimensionError, match="neither single-input nor square"):
        learning_criterion(wide, [three, three])


def test_dt_mismatch_and_continuous_plant_raise_time_domain_error():
    G = Plant.from_tf([1.0], [1.0, -0.5], DT)
    with pytest.raises(TimeDomainError, match="dt"):
        learning_criterion(G, LearningFilter.from_tf([1.0, 0.0], [1.0], 2 * DT))
    Gc = Plant.from_tf([1.0], [1.0, 2.0])  # continuous
    with pytest.raises(TimeDomainError, match="continuous"):
        learning_criterion(Gc, LearningFilter.from_tf([1.0, 0.0], [1.0], DT))


def test_bad_h_type_and_method():
    G = Plant.from_tf([1.0], [1.0, -0.5], DT)
    with pytest.raises(TypeError):
        learning_criterion(G, np.array([1.0]))
    with pytest.raises(ValueError, match="method"):
        learning_criterion(G, LearningFilter.from_tf([1.0, 0.0], [1.0], DT), method="bisection")


# --------------------------------------------------------------------------- lifted criteria


def _kim_bien_plant(T: float = 0.001) -> Plant:
    return Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], [[0.0, 1.0]]).discretize(T)


@pytest.mark.parametrize("gamma_cb", [0.3, 1.0, 1.7, 2.5])
def test_lifted_first_order_law_spectral_radius_and_norm(gamma_cb):
    plant = _kim_bien_plant()
    N = 60
    A, B, C = plant.A, plant.B, plant.C
    G = lifted_plant(A, B, C, N, r=1)
    h1 = (C @ B)[0, 0]
    gamma = gamma_cb / h1
    L0 = gamma * np.eye(N)
    res = lifted_criteria(G, L0)
    assert res.method == "triangular"
    assert res.spectral_radius == pytest.approx(abs(1 - gamma * h1), rel=1e-12)
    assert res.induced_norm == pytest.approx(np.linalg.norm(np.eye(N) - G @ L0, 2), rel=1e-12)
    assert res.asymptotic == (abs(1 - gamma_cb) < 1)
    assert res.monotone == (res.induced_norm < 1)


def test_lifted_pd_law_diagonal_and_non_causal_eig_path():
    plant = Plant.from_tf([0.5], [1.0, -0.4], DT)  # h_r = 0.5, r = 1
    N = 40
    G = lifted_plant(plant.A, plant.B, plant.C, N, r=1)
    p, d = 0.6, 0.004
    S = np.eye(N, k=-1)
    L0 = p * np.eye(N) + d / DT * (np.eye(N) - S)
    res = lifted_criteria(G, L0)
    assert res.spectral_radius == pytest.approx(abs(1 - 0.5 * (p + d / DT)), rel=1e-12)
    # a non-causal L0 (one super-diagonal) is not triangular: dense eigenvalues
    L0n = 0.5 * np.eye(N) + 0.3 * np.eye(N, k=1)
    res_n = lifted_criteria(G, L0n)
    M = np.eye(N) - G @ L0n
    assert res_n.method == "eig"
    assert res_n.spectral_radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(M))), rel=1e-10)
    assert res_n.induced_norm == pytest.approx(np.linalg.norm(M, 2), rel=1e-12)


def test_lifted_dimension_error():
    with pytest.raises(DimensionError, match="L0"):
        lifted_criteria(np.eye(5), np.eye(4))


@pytest.mark.parametrize("seed", range(4))
def test_lifted_two_trial_triangular_formula_matches_dense_block_companion(seed):
    """Causal (lower-triangular) maps with distinct diagonals, including complex root pairs."""
    rng = np.random.default_rng(seed)
    N = 30
    G = np.tril(rng.standard_normal((N, N)) * 0.05, -1) + np.diag(rng.uniform(0.5, 1.5, N))
    L0 = np.tril(rng.standard_normal((N, N)) * 0.05, -1) + np.diag(rng.uniform(0.2, 1.8, N))
    L1 = np.tril(rng.standard_normal((N, N)) * 0.05, -1) + np.diag(rng.uniform(-0.8, 0.8, N))
    res = lifted_criteria(G, L0, L1)
    assert res.method == "triangular"
    M0, M1 = np.eye(N) - G @ L0, -G @ L1
    comp = np.block([[M0, M1], [np.eye(N), np.zeros((N, N))]])
    rho_dense = np.max(np.abs(np.linalg.eigvals(comp)))
    assert res.spectral_radius == pytest.approx(rho_dense, rel=1e-8)
    # and per diagonal entry by np.roots of lambda^2 - a lambda - b
    a, b = np.diag(M0), np.diag(M1)
    rho_roots = max(np.max(np.abs(np.roots([1.0, -ai, -bi]))) for ai, bi in zip(a, b, strict=True))
    assert res.spectral_radius == pytest.approx(rho_roots, rel=1e-12)
    assert np.any(a**2 + 4 * b < 0) and np.any(a**2 + 4 * b > 0)  # complex and real root pairs
    assert res.induced_norm == pytest.approx(np.linalg.norm(M0, 2) + np.linalg.norm(G @ L1, 2), rel=1e-12)


def test_lifted_two_trial_non_triangular_uses_eig():
    rng = np.random.default_rng(11)
    N = 20
    G = np.tril(rng.standard_normal((N, N)) * 0.1) + np.eye(N)
    L0 = 0.5 * np.eye(N) + 0.1 * np.eye(N, k=2)
    L1 = 0.2 * np.eye(N)
    res = lifted_criteria(G, L0, L1)
    comp = np.block([[np.eye(N) - G @ L0, -G @ L1], [np.eye(N), np.zeros((N, N))]])
    assert res.method == "eig"
    assert res.spectral_radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(comp))), rel=1e-10)


def test_lifted_kim_bien_law_spectral_radius_is_one_minus_gamma_cb():
    """L1 = -Gamma Phi Theta S is strictly lower triangular: the radius is |1 - Gamma c0 CB|."""
    plant = _kim_bien_plant()
    N = 30
    lifted = lift(plant, N)
    cb = (plant.C @ plant.B)[0, 0]
    op = KimBien(gamma=0.7 / cb, lam=2.0, phi=3.0, theta=0.5).design(lifted)
    L0, L1 = op.lifted_matrices()
    res = lifted_criteria(lifted.G, L0, L1)
    assert res.spectral_radius == pytest.approx(0.3, rel=1e-9)
    op2 = PType(0.7 / cb).design(lifted)
    assert lifted_criteria(lifted.G, op2.lifted_matrices()[0]).spectral_radius == pytest.approx(0.3, rel=1e-9)


# --------------------------------------------------------------------------- Kim and Bien


KB_A = np.array([[0.0, 1.0], [-1.0, -2.0]])
KB_B = np.array([[0.0], [1.0]])
KB_C = np.array([[0.0, 1.0]])


def _eq17(rho, h0, h1, a, lam, T):
    """Left side of Kim and Bien's eq. (17), typed from the paper."""
    f = (1 - np.exp((a - lam) * T)) / (lam - a)
    return (rho + h0 * f) + h1 * f


def _eq32(rho, h0, h1, a, lam, N):
    """Left side of Kim and Bien's eq. (32), typed from the paper."""
    f = (1 - a ** (-(lam - 1) * N)) / (a ** (lam - 1) - 1)
    return (rho + h0 * f) + h1 * f


@pytest.mark.parametrize(("lam", "phi", "theta"), [(0.0, 0.0, 0.0), (1.0, 0.5, 0.8), (5.0, -2.0, 0.3)])
def test_kim_bien_continuous_conditions_by_hand(lam, phi, theta):
    plant = Plant.from_ss(KB_A, KB_B, KB_C)
    gamma, T = 0.7, 1.0
    k = kim_bien_conditions(plant, gamma, lam, phi, theta, T)
    # CB = [0 1][0 1]^T = 1, so rho = |1 - 0.7| = 0.3
    assert k.rho == pytest.approx(0.3, rel=1e-14)
    # CA = [-1, -2]; Gamma (CA + (Lambda + Phi) C) = 0.7 [-1, lam + phi - 2]; ||B|| = 1
    assert k.h0 == pytest.approx(0.7 * np.hypot(1.0, lam + phi - 2.0), rel=1e-14)
    assert k.h1 == pytest.approx(0.7 * abs(phi * theta), rel=1e-14, abs=1e-15)
    # ||A||_2: A^T A = [[1, 2], [2, 5]], eigenvalues 3 +- 2 sqrt 2, so ||A|| = 1 + sqrt 2
    assert k.a == pytest.approx(1 + np.sqrt(2), rel=1e-14)
    assert k.time == "continuous" and k.lambda_side == "above" and k.satisfied
    lb = k.lambda_bound
    assert _eq17(k.rho, k.h0, k.h1, k.a, lb, T) == pytest.approx(1.0, abs=1e-9)
    assert k.rho + (k.h0 + k.h1) * k.factor(lb) == pytest.approx(1.0, abs=1e-9)
    assert _eq17(k.rho, k.h0, k.h1, k.a, lb + 0.1, T) < 1 < _eq17(k.rho, k.h0, k.h1, k.a, lb - 0.1, T)
    r, s, radius = k.recursion(lb + 0.5)
    assert r + s < 1 and radius < 1
    assert r == pytest.approx(k.rho + k.h0 * (1 - np.exp((k.a - lb - 0.5) * T)) / (lb + 0.5 - k.a), rel=1e-12)


@pytest.mark.parametrize(
    ("A", "side"),
    [([[1.1, 0.2], [0.0, 0.5]], "above"), ([[0.5, 0.2], [0.0, 0.3]], "below")],
)
@pytest.mark.parametrize("N", [5, 50, 200])
def test_kim_bien_discrete_conditions_by_hand(A, side, N):
    A = np.array(A)
    B, C = np.array([[0.0], [2.0]]), np.array([[1.0, 0.5]])  # CB = 1, ||B|| = 2, ||C|| = sqrt(5)/2
    plant = Plant.from_ss(A, B, C, dt=0.1)
    gamma, lam, phi, theta = 0.7, 0.3, 0.2, 0.5
    k = kim_bien_conditions(plant, gamma, lam, phi, theta, N)
    # rho = |1 - 0.7|;  CA + (lam + phi) C = [A00 + 0.5, A01 + A11 / 2 + 0.25]
    assert k.rho == pytest.approx(0.3, rel=1e-14)
    assert k.h0 == pytest.approx(0.7 * np.hypot(A[0, 0] + 0.5, A[0, 1] + A[1, 1] / 2 + 0.25) * 2, rel=1e-14)
    assert k.h1 == pytest.approx(0.7 * 0.2 * 0.5 * np.sqrt(5) / 2 * 2, rel=1e-14)
    assert k.a == pytest.approx(np.sqrt(np.max(np.linalg.eigvalsh(A.T @ A))), rel=1e-14)
    assert k.time == "discrete" and k.horizon == N and k.lambda_side == side
    lb = k.lambda_bound
    assert _eq32(k.rho, k.h0, k.h1, k.a, lb, N) == pytest.approx(1.0, abs=1e-9)
    assert k.rho + (k.h0 + k.h1) * k.factor(lb) == pytest.approx(1.0, abs=1e-9)
    assert k.beta_bound == pytest.approx(k.a ** (lb - 1), rel=1e-9)
    step = 0.5 if side == "above" else -0.5
    assert _eq32(k.rho, k.h0, k.h1, k.a, lb + step, N) < 1 < _eq32(k.rho, k.h0, k.h1, k.a, lb - step, N)
    assert k.recursion(lb + step)[2] < 1


def test_kim_bien_discrete_long_trial_emits_no_runtime_warning():
    """The bracket search may overflow the geometric sum to inf; that must stay silent."""
    plant = Plant.from_ss([[1.1, 0.2], [0.0, 0.5]], [[0.0], [1.0]], [[1.0, 1.0]], dt=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        k = kim_bien_conditions(plant, 0.7, 0.3, 0.2, 0.5, 1000)
    assert _eq32(k.rho, k.h0, k.h1, k.a, k.lambda_bound, 1000) == pytest.approx(1.0, abs=1e-9)


def test_kim_bien_sampled_plant_rho_uses_discrete_cb():
    plant = _kim_bien_plant(0.1)
    cb = (plant.C @ plant.B)[0, 0]
    k = kim_bien_conditions(plant, 0.7 / cb, 0.0, 0.0, 0.0, 10)
    assert k.rho == pytest.approx(0.3, rel=1e-12)
    assert k.a == pytest.approx(np.linalg.norm(sla.expm(KB_A * 0.1), 2), rel=1e-12)
    assert _eq32(k.rho, k.h0, k.h1, k.a, k.lambda_bound, 10) == pytest.approx(1.0, abs=1e-8)


def test_kim_bien_rho_not_below_one_and_degenerate_cases():
    plant = Plant.from_ss(KB_A, KB_B, KB_C)
    k = kim_bien_conditions(plant, 2.5, 0.0, 0.0, 0.0, 1.0)  # rho = |1 - 2.5| = 1.5
    assert k.rho == pytest.approx(1.5) and not k.satisfied and np.isnan(k.lambda_bound)
    # A = diag(-1, -2), C = [0 1]: CA = -2 C, so Lambda = 2, Phi = 0 gives h0 = h1 = 0
    diag = Plant.from_ss(np.diag([-1.0, -2.0]), KB_B, KB_C)
    k0 = kim_bien_conditions(diag, 0.7, 2.0, 0.0, 0.9, 1.0)
    assert k0.h0 == 0.0 and k0.h1 == 0.0 and k0.lambda_side == "any" and k0.satisfied
    wide = Plant.from_ss(KB_A, KB_B, np.eye(2))
    with pytest.raises(DimensionError):
        kim_bien_conditions(wide, 0.7, 0.0, 0.0, 0.0, 1.0)


# ---------------------------------------------------------------------------- with a robustness filter Q
Q_DT = 0.01
Q_PLANT = Plant.from_tf([0.5, -0.15], np.polymul([1.0, -0.8], [1.0, -0.5]), Q_DT, name="Q plant")
#: H = 0.25 z^3 (G(1) = 3.5): |1 - H G| < 1 at low frequency, > 1 at high frequency (where the low-pass Q helps)
Q_H = LearningFilter.from_fir([0.25], lead=3, dt=Q_DT, name="H")


def _butter(order: int, cutoff: float, dt: float):
    import scipy.signal as sig

    return sig.butter(order, cutoff, fs=1.0 / dt)


def _q_filtered_reference(plant, H, b, a, zero_phase: bool):
    """w -> |Q(e^{jwT})| |1 - H G| from raw polynomials (|B/A|^2 for a zero-phase Q), independent of workbench."""
    base = criterion_function(plant, [([H.num[0]], [H.den[0]])])

    def f(w):
        z = np.exp(1j * w * plant.dt)
        q = np.abs(np.polyval(b, z) / np.polyval(a, z))  # b, a have equal lengths: the same arrays in z
        return base(w) * (q**2 if zero_phase else q)

    return f


@pytest.mark.parametrize("zero_phase", [True, False])
@pytest.mark.parametrize("method", ["exact", "grid"])
def test_q_filtered_criterion_against_a_brute_force_grid(zero_phase, method):
    spec = {"cutoff": 6.0, "order": 3, "zero_phase": zero_phase}
    b, a = _butter(3, 6.0, Q_DT)
    want, at = dense_sup(_q_filtered_reference(Q_PLANT, Q_H, b, a, zero_phase), 0.0, np.pi / Q_DT)
    got = learning_criterion(Q_PLANT, Q_H, method=method, q_filter=spec)
    assert got.q_filtered and got.method == method
    assert got.value == pytest.approx(want, rel=1e-6)
    plain = learning_criterion(Q_PLANT, Q_H, method=method)
    assert plain.value > 1.0 > got.value  # the low-pass makes this design converge
    # criterion_response is the same function
    w = np.linspace(0, np.pi / Q_DT, 101)
    np.testing.assert_allclose(criterion_response(Q_PLANT, Q_H, w, q_filter=spec),
                               _q_filtered_reference(Q_PLANT, Q_H, b, a, zero_phase)(w), rtol=1e-10, atol=1e-13)


def test_q_filter_as_a_python_control_transfer_function():
    import control as ct

    b, a = _butter(2, 10.0, Q_DT)
    Q = ct.tf(b, a, Q_DT)
    want, _ = dense_sup(_q_filtered_reference(Q_PLANT, Q_H, b, a, zero_phase=False), 0.0, np.pi / Q_DT)
    assert learning_criterion(Q_PLANT, Q_H, q_filter=Q).value == pytest.approx(want, rel=1e-6)
    with pytest.raises(TimeDomainError, match="dt"):
        learning_criterion(Q_PLANT, Q_H, q_filter=ct.tf(b, a, 2 * Q_DT))


def test_q_filtered_criterion_of_a_square_mimo_plant_is_the_input_map():
    P = Plant.from_ss(np.diag([0.6, 0.3]), [[1.0, 0.2], [0.0, 1.0]], np.eye(2), dt=Q_DT)
    rows = [LearningFilter.from_fir([[0.9, 0.0], [0.0, 0.0]], lead=1, dt=Q_DT),
            LearningFilter.from_fir([[-0.2, 0.0], [0.8, 0.0]], lead=1, dt=Q_DT)]
    spec = {"cutoff": 8.0, "order": 2}
    b, a = _butter(2, 8.0, Q_DT)

    def f(w):
        z = np.exp(1j * w * Q_DT)
        out = []
        for zk in z:
            G = np.linalg.solve(zk * np.eye(2) - np.diag([0.6, 0.3]), [[1.0, 0.2], [0.0, 1.0]])
            Hm = np.array([[0.9 * zk, 0.0], [-0.2 * zk, 0.8 * zk]])
            q = abs(np.polyval(b, zk) / np.polyval(a, zk)) ** 2
            out.append(q * np.linalg.svd(np.eye(2) - Hm @ G, compute_uv=False)[0])
        return np.array(out)

    want, _ = dense_sup(f, 0.0, np.pi / Q_DT, n=4001)
    got = learning_criterion(P, rows, q_filter=spec)
    assert got.form == "mimo" and got.value == pytest.approx(want, rel=1e-6)


def test_lifted_criteria_with_q_against_numpy_on_the_explicit_input_map():
    N = 25
    rng = np.random.default_rng(4)
    G = lifted_plant(Q_PLANT.A, Q_PLANT.B, Q_PLANT.C, N, 1)
    L0 = 0.8 * np.eye(N) + 0.3 * np.eye(N, k=1)
    Q = 0.5 * np.eye(N) + 0.25 * np.eye(N, k=1) + 0.25 * np.eye(N, k=-1)
    M = Q @ (np.eye(N) - L0 @ G)
    c = lifted_criteria(G, L0, Q=Q)
    assert c.map == "input" and c.method == "eig"
    assert c.spectral_radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(M))), rel=1e-10)
    assert c.induced_norm == pytest.approx(np.linalg.svd(M, compute_uv=False)[0], rel=1e-12)
    # two trials: the companion [[Q (I - L0 G), -Q L1 G], [I, 0]]
    L1 = 0.1 * rng.standard_normal((N, N))
    M1 = -Q @ L1 @ G
    comp = np.block([[M, M1], [np.eye(N), np.zeros((N, N))]])
    c2 = lifted_criteria(G, L0, L1, Q=Q)
    assert c2.spectral_radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(comp))), rel=1e-10)
    assert c2.induced_norm == pytest.approx(np.linalg.norm(M, 2) + np.linalg.norm(M1, 2), rel=1e-12)
    # a causal Q and a causal L0: lower triangular, eigenvalues from the diagonal
    Qc = 0.6 * np.eye(N) + 0.4 * np.eye(N, k=-1)
    L0c = 0.9 * np.eye(N)
    ct_ = lifted_criteria(G, L0c, Q=Qc)
    assert ct_.method == "triangular"
    assert ct_.spectral_radius == pytest.approx(abs(0.6 * (1 - 0.9 * G[0, 0])), rel=1e-12)
    with pytest.raises(DimensionError, match="Q"):
        lifted_criteria(G, L0, Q=np.eye(N + 1))


def test_q_floor_is_the_limit_of_500_trials():
    from workbench import q_floor

    N = 60
    tr = lift(Q_PLANT, N)
    r = np.sin(np.linspace(0, 2 * np.pi, N))[:, None] + 0.5
    op = PType(gain=0.6, q_filter={"cutoff": 5.0, "order": 2}).design(tr)
    floor = q_floor(tr, op, r)
    u = np.zeros((N, 1))
    for _ in range(500):
        u = op.update(u, r - tr.response(u))
    e500 = r - tr.response(u)
    np.testing.assert_allclose(e500, floor, rtol=0, atol=1e-9)
    assert np.abs(floor).max() > 1e-2  # Q != 1: a nonzero floor
    # on another plant (model vs true) and without Q (floor zero: L G invertible)
    true = lift(Plant.from_tf([0.6, -0.18], np.polymul([1.0, -0.82], [1.0, -0.5]), Q_DT), N)
    np.testing.assert_allclose(q_floor(true, PType(gain=0.6).design(tr), r), 0.0, atol=1e-9)


def test_q_floor_refuses_diverging_and_nonlinear_laws_and_other_sizes():
    from workbench import Gradient, q_floor
    from workbench.exceptions import CapabilityError

    tr = lift(Q_PLANT, 30)
    r = np.ones((30, 1))
    with pytest.raises(UnstableSystemError, match="does not converge"):
        q_floor(tr, PType(gain=5.0).design(tr), r)  # |1 - 5 h_1| = 1.5
    with pytest.raises(CapabilityError, match="not a linear law"):
        q_floor(tr, Gradient().design(tr), r)
    with pytest.raises(DimensionError, match="designed on the trial"):
        q_floor(lift(Q_PLANT, 31), PType(gain=0.5).design(tr), np.ones((31, 1)))
