"""Conformance of every learning operator to the one interface, against hand-built references.

Every operator is checked on the Kim-Bien plant (A = [[0, 1], [-1, -2]], B = [0, 1]^T,
C = [0, 1]) sampled at 1 ms over N = 200 samples, and the Arimoto family also on the
single-input two-output version of that plant (C = I, a (1, 2) gain). The expected lifted
matrices are written out by hand from the laws (identity and down-shift), and Kim and Bien's
eq. (21) (and eq. (5) with the forward difference) is re-implemented as a loop over samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from tests.reference import lifted_plant
from workbench import (
    Arimoto,
    DimensionError,
    DType,
    KimBien,
    LiftedSystem,
    ModelInverse,
    NormOptimal,
    NotDesignedError,
    PDType,
    Plant,
    PType,
    lift,
    vec,
)

T = 0.001
N = 200
KB_A = np.array([[0.0, 1.0], [-1.0, -2.0]])
KB_B = np.array([[0.0], [1.0]])

SISO = Plant.from_ss(KB_A, KB_B, [[0.0, 1.0]], name="Kim-Bien").discretize(T)
SIMO = Plant.from_ss(KB_A, KB_B, np.eye(2), name="Kim-Bien pos+vel").discretize(T)
CB = float((SISO.C @ SISO.B)[0, 0])

I_N = np.eye(N)
S_N = np.eye(N, k=-1)  # (S x)(i) = x(i - 1)


def simo_pd(p, d):
    """Hand-built (N, 2N) matrix of du(i) = p e(i) + d (e(i) - e(i-1)) / T, sample-major columns."""
    L = np.zeros((N, 2 * N))
    for i in range(N):
        for j in range(2):
            L[i, 2 * i + j] = p[j] + d[j] / T
            if i:
                L[i, 2 * (i - 1) + j] = -d[j] / T
    return L


@dataclass
class Case:
    name: str
    make: Any  # () -> operator
    plant: Plant
    L0: np.ndarray
    L1: np.ndarray | None = None


G_KB, LAM, PHI, THETA = 0.7 / CB, 2.0, 0.5, 0.8
G_REF = lifted_plant(SISO.A, SISO.B, SISO.C, N, 1)
G_REF_SIMO = lifted_plant(SIMO.A, SIMO.B, SIMO.C, N, 1)
NOILC_L0 = np.linalg.solve(G_REF.T @ G_REF + 1e-6 * I_N, G_REF.T)
_QS = np.kron(I_N, np.diag([1.0, 1e-2]))
NOILC_L0_SIMO = np.linalg.solve(G_REF_SIMO.T @ _QS @ G_REF_SIMO + 1e-6 * I_N, G_REF_SIMO.T @ _QS)
CASES = [
    Case("PType", lambda: PType(0.9 / CB), SISO, 0.9 / CB * I_N),
    Case("DType", lambda: DType(0.4), SISO, 0.4 / T * (I_N - S_N)),
    Case("PDType", lambda: PDType(p=200.0, d=0.3), SISO, 200.0 * I_N + 0.3 / T * (I_N - S_N)),
    Case("Arimoto", lambda: Arimoto(p=150.0, d=0.2), SISO, 150.0 * I_N + 0.2 / T * (I_N - S_N)),
    Case("KimBien-discrete", lambda: KimBien(G_KB, LAM, PHI, THETA, time="discrete"), SISO,
         G_KB * (I_N + (LAM + PHI) * S_N), -G_KB * PHI * THETA * S_N),
    Case("KimBien-continuous", lambda: KimBien(0.7, LAM, PHI, THETA, time="continuous"), SISO,
         0.7 * (I_N / T + (LAM + PHI - 1 / T) * S_N), -0.7 * PHI * THETA * S_N),
    Case("Arimoto-simo", lambda: Arimoto(p=[[100.0, 20.0]], d=[[0.1, 0.05]]), SIMO,
         simo_pd([100.0, 20.0], [0.1, 0.05])),
    Case("PDType-simo", lambda: PDType(p=np.array([[5.0, -3.0]]), d=np.array([[0.0, 0.02]])), SIMO,
         simo_pd([5.0, -3.0], [0.0, 0.02])),
    Case("PType-simo", lambda: PType([[100.0, 20.0]]), SIMO, simo_pd([100.0, 20.0], [0.0, 0.0])),
    Case("DType-simo", lambda: DType([[0.1, 0.05]]), SIMO, simo_pd([0.0, 0.0], [0.1, 0.05])),
    # the lifted (time-varying) laws, against numpy's inverse of the loop-built lifted plant
    Case("NormOptimal", lambda: NormOptimal(Q=1.0, R=1e-6), SISO, NOILC_L0),
    Case("NormOptimal-simo", lambda: NormOptimal(Q=[1.0, 1e-2], R=1e-6), SIMO, NOILC_L0_SIMO),
    Case("ModelInverse", lambda: ModelInverse(), SISO, np.linalg.inv(G_REF)),
    Case("ModelInverse-regularised", lambda: ModelInverse(rho=1e-6), SISO,
         np.linalg.solve(G_REF.T @ G_REF + 1e-6 * I_N, G_REF.T)),
]
IDS = [c.name for c in CASES]
# the laws that are LTI learning filters (NormOptimal and ModelInverse are time-varying over the trial)
FILTER_CASES = [c for c in CASES if not c.name.startswith(("NormOptimal", "ModelInverse"))]

_LIFTED: dict[str, LiftedSystem] = {}


def lifted_for(plant: Plant) -> LiftedSystem:
    if plant.name not in _LIFTED:
        _LIFTED[plant.name] = lift(plant, N)
    return _LIFTED[plant.name]


def signals(case: Case, seed: int = 0):
    rng = np.random.default_rng(seed)
    p = case.plant
    return rng.standard_normal((N, p.nu)), rng.standard_normal((N, p.ny)), rng.standard_normal((N, p.ny))


# --------------------------------------------------------------------------- the interface


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_update_and_lifted_matrices_before_design_raise(case):
    op = case.make()
    assert not op.is_designed
    u, e, ep = signals(case)
    with pytest.raises(NotDesignedError, match="design"):
        op.update(u, e)
    with pytest.raises(NotDesignedError):
        op.lifted_matrices()


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_design_returns_self_and_output_shape(case):
    op = case.make()
    lifted = lifted_for(case.plant)
    assert op.design(lifted) is op and op.is_designed and op.lifted_ is lifted
    u, e, ep = signals(case)
    out = op.update(u, e, history=[ep])
    assert out.shape == (N, case.plant.nu)
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_update_is_deterministic_and_does_not_mutate_inputs(case):
    op = case.make().design(lifted_for(case.plant))
    u, e, ep = signals(case, seed=3)
    copies = [a.copy() for a in (u, e, ep)]
    first = op.update(u, e, history=[ep])
    second = op.update(u, e, history=[ep])
    again = case.make().design(lifted_for(case.plant)).update(u, e, history=[ep])
    assert np.array_equal(first, second) and np.array_equal(first, again)
    for a, c in zip((u, e, ep), copies, strict=True):
        assert np.array_equal(a, c)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_lifted_matrices_equal_hand_built_law(case):
    op = case.make().design(lifted_for(case.plant))
    L0, L1 = op.lifted_matrices()
    scale = np.max(np.abs(case.L0))
    np.testing.assert_allclose(L0, case.L0, rtol=0, atol=1e-12 * scale)
    if case.L1 is None:
        assert L1 is None
    else:
        np.testing.assert_allclose(L1, case.L1, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_update_equals_lifted_law(case):
    """u_{k+1} = u_k + L0 e_k + L1 e_{k-1}, with L0, L1 of lifted_matrices() and by hand."""
    op = case.make().design(lifted_for(case.plant))
    L0, L1 = op.lifted_matrices()
    nu = case.plant.nu
    u, e, ep = signals(case, seed=5)
    got = op.update(u, e, history=[ep])
    uses_prev = op.n_past > 1
    expected = vec(u) + L0 @ vec(e) + (L1 @ vec(ep) if uses_prev else 0.0)
    by_hand = vec(u) + case.L0 @ vec(e) + (case.L1 @ vec(ep) if case.L1 is not None else 0.0)
    scale = np.max(np.abs(by_hand))
    np.testing.assert_allclose(vec(got), expected, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(vec(got), by_hand, rtol=0, atol=1e-11 * scale)
    assert got.shape == (N, nu)
    # without history (the first trial) e_{k-1} is zero
    np.testing.assert_allclose(vec(op.update(u, e)), vec(u) + case.L0 @ vec(e), rtol=0, atol=1e-11 * scale)


@pytest.mark.parametrize("case", FILTER_CASES, ids=[c.name for c in FILTER_CASES])
def test_L0_equals_filter_lifted_at_relative_degree_shift(case):
    op = case.make().design(lifted_for(case.plant))
    r = op.lifted_.r
    assert r == 1
    L0, L1 = op.lifted_matrices()
    np.testing.assert_allclose(op.filter_.lifted(N, shift=r), L0, rtol=0, atol=1e-12 * np.max(np.abs(L0)))
    if isinstance(op, KimBien):
        np.testing.assert_allclose(op.filter_previous_.lifted(N, shift=r), L1, rtol=0,
                                   atol=1e-12 * np.max(np.abs(L0)))
    assert op.filter_.channels == case.plant.ny and op.filter_.dt == T


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_wrong_shapes_raise_dimension_error(case):
    op = case.make().design(lifted_for(case.plant))
    nu, ny = case.plant.nu, case.plant.ny
    u, e, ep = signals(case)
    bad = [
        (np.zeros((N, nu + 1)), e),
        (np.zeros((N - 1, nu)), e),
        (u, np.zeros((N, ny + 1))),
        (u, np.zeros((N + 1, ny))),
        (u, np.zeros((ny, N))),
    ]
    for bu, be in bad:
        with pytest.raises(DimensionError):
            op.update(bu, be)
    if op.n_past > 1:
        with pytest.raises(DimensionError, match="history"):
            op.update(u, e, history=[np.zeros((N - 1, ny))])


def test_one_dimensional_signals_accepted_for_single_channel():
    op = PType(1.0).design(lifted_for(SISO))
    rng = np.random.default_rng(1)
    u, e = rng.standard_normal(N), rng.standard_normal(N)
    np.testing.assert_array_equal(op.update(u, e), op.update(u[:, None], e[:, None]))
    assert op.update(u, e).shape == (N, 1)


def test_design_rejects_non_lifted_and_bad_gains():
    with pytest.raises(TypeError):
        PType(1.0).design(SISO)
    with pytest.raises(TypeError):
        KimBien(1.0).design(SISO)
    with pytest.raises(DimensionError, match=r"\(1, 2\)"):
        PType(3.0).design(lifted_for(SIMO))  # a non-zero scalar is ambiguous for two outputs
    with pytest.raises(DimensionError):
        Arimoto(p=[[1.0, 2.0, 3.0]]).design(lifted_for(SIMO))
    with pytest.raises(ValueError, match="time"):
        KimBien(1.0, time="hybrid")


def test_kim_bien_rejects_relative_degree_two():
    plant = Plant.from_tf([1.0], [1.0, -1.1, 0.3], T)  # h_1 = CB = 0
    lifted = lift(plant, 50)
    assert lifted.r == 2
    for time in ("discrete", "continuous"):
        with pytest.raises(DimensionError, match="relative degree"):
            KimBien(1.0, time=time).design(lifted)
    # the Arimoto family handles it by pairing u(i) with y(i + 2)
    op = PType(1.0).design(lifted)
    np.testing.assert_allclose(op.filter_.lifted(50, shift=2), np.eye(50), atol=1e-15)


# --------------------------------------------------------------------------- Kim and Bien by hand


def kim_bien_loop(u, e, e_prev, gamma, lam, phi, theta, time, h):
    r"""Eq. (21) (or eq. (5) with the forward difference) as a loop over samples.

    ``e(i) = dy(i + 1)`` is the lifted error, so ``dy = [0, e(0), ..., e(N-1)]`` (reset: dy(0) = 0)
    and likewise for the previous trial (zero when it is missing).
    """
    gamma, lam, phi, theta = (np.atleast_2d(np.asarray(g, dtype=float)) for g in (gamma, lam, phi, theta))
    n, m = e.shape
    dy = np.vstack([np.zeros((1, m)), e])
    dyp = np.zeros_like(dy) if e_prev is None else np.vstack([np.zeros((1, m)), e_prev])
    out = np.array(u, dtype=float, copy=True)
    for i in range(n):
        lead = dy[i + 1] if time == "discrete" else (dy[i + 1] - dy[i]) / h
        out[i] = u[i] + gamma @ (lead + lam @ dy[i] + phi @ (dy[i] - theta @ dyp[i]))
    return out


@pytest.mark.parametrize("time", ["discrete", "continuous"])
@pytest.mark.parametrize(("lam", "phi", "theta"), [(0.0, 0.0, 0.0), (2.0, 0.5, 0.8), (-1.0, 3.0, -0.4)])
def test_kim_bien_update_equals_hand_written_loop_siso(time, lam, phi, theta):
    gamma = 0.7 / CB if time == "discrete" else 0.7
    op = KimBien(gamma, lam, phi, theta, time=time).design(lifted_for(SISO))
    rng = np.random.default_rng(9)
    u, e, ep = rng.standard_normal((N, 1)), rng.standard_normal((N, 1)), rng.standard_normal((N, 1))
    for prev in (ep, None):
        got = op.update(u, e, history=None if prev is None else [prev])
        ref = kim_bien_loop(u, e, prev, gamma, lam, phi, theta, time, T)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11 * np.max(np.abs(ref)))


@pytest.mark.parametrize("time", ["discrete", "continuous"])
def test_kim_bien_update_equals_hand_written_loop_square_mimo(time):
    """Non-commuting 2x2 gains: checks the order Gamma (. + Lambda . + Phi (. - Theta .))."""
    rng = np.random.default_rng(21)
    A = np.array([[0.9, 0.1, 0.0], [0.0, 0.7, 0.2], [0.1, 0.0, 0.5]])
    B = rng.standard_normal((3, 2))
    C = rng.standard_normal((2, 3))
    plant = Plant.from_ss(A, B, C, dt=0.01)
    n = 40
    lifted = lift(plant, n)
    assert lifted.r == 1
    gamma = 0.5 * np.linalg.inv(C @ B)
    lam, phi, theta = (rng.standard_normal((2, 2)) for _ in range(3))
    op = KimBien(gamma, lam, phi, theta, time=time).design(lifted)
    u, e, ep = rng.standard_normal((n, 2)), rng.standard_normal((n, 2)), rng.standard_normal((n, 2))
    got = op.update(u, e, history=[ep])
    ref = kim_bien_loop(u, e, ep, gamma, lam, phi, theta, time, 0.01)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11 * np.max(np.abs(ref)))
    L0, L1 = op.lifted_matrices()
    np.testing.assert_allclose(vec(got), vec(u) + L0 @ vec(e) + L1 @ vec(ep), rtol=0,
                               atol=1e-11 * np.max(np.abs(ref)))


def test_arimoto_family_ignores_history():
    op = PDType(p=100.0, d=0.1).design(lifted_for(SISO))
    rng = np.random.default_rng(2)
    u, e, ep = rng.standard_normal((N, 1)), rng.standard_normal((N, 1)), rng.standard_normal((N, 1))
    assert op.n_past == 1
    np.testing.assert_array_equal(op.update(u, e, history=[ep]), op.update(u, e))


# --------------------------------------------------------------------------- the contract: tags, params, new laws


def test_norm_optimal_refuses_a_negative_weight_in_its_constructor():
    from workbench.exceptions import OutOfRangeError

    with pytest.raises(OutOfRangeError, match=r"NormOptimal: R must be >= 0"):
        NormOptimal(R=-1.0)
    with pytest.raises(OutOfRangeError, match="ModelInverse: rho"):
        ModelInverse(rho=-1e-3)


def test_tags_follow_the_hyperparameters():
    from workbench.convex import Bounds

    assert NormOptimal().tags().linear and not NormOptimal().tags().constrained
    con = NormOptimal(bounds=Bounds(-1.0, 1.0)).tags()
    assert con.constrained and not con.linear and not con.requires_reference
    out = NormOptimal(output_bounds=(-1.0, 1.0)).tags()
    assert out.requires_reference and out.uses_reference
    assert not NormOptimal(S=1e-3).tags().linear  # affine in u_k: no (L0, L1)
    assert KimBien(1.0).tags().two_trial and KimBien(1.0).n_past == 2 and not hasattr(KimBien, "n_past_")
    assert "n_past" not in vars(KimBien)
    assert ModelInverse().tags().causal and not ModelInverse(rho=1e-3).tags().causal
    assert PType(1.0).tags().learning_filter and PType(1.0).tags().causal


def test_constructor_type_hints_are_the_schema():
    """registry.parameters resolves every annotation (the problem schema is generated from them)."""
    import typing

    from workbench.operators import registry

    hints = {p.name: p.annotation for p in registry.parameters("KimBien")}
    assert typing.get_args(hints["time"]) == ("discrete", "continuous")
    assert float in typing.get_args(hints["gamma"])
    by_name = {p.name: p for p in registry.parameters("PType")}
    assert by_name["gain"].default == 1.0 and not by_name["gain"].required
    assert registry.parameters("OptimalFilter")[0].required  # n_causal
    for kind, _ in registry.all_operators():
        params = registry.parameters(kind)
        assert all(not isinstance(p.annotation, str) for p in params), kind  # resolved, not strings


def test_run_trials_designs_with_the_reference_so_output_bounds_hold():
    """Output bounds need the reference at design: run_trials passes it; the model is the plant, so the
    predicted output bound holds on every trial after the first (up to the solver's tolerance)."""
    from workbench import run_trials

    lifted = lift(SISO, 60)
    ref = np.full((60, 1), 1.0)
    cap = 0.8
    hist = run_trials(lifted, NormOptimal(Q=1.0, R=1e-6, output_bounds=(-np.inf, cap)), ref, 4)
    assert np.max(hist.y[1:]) <= cap + 1e-6
    assert np.max(hist.y[-1]) > cap - 1e-3  # the bound is active: without it the output would reach 1


def test_filter_operator_from_polynomials_equals_the_filter_and_old_import_path():
    from workbench.designs import FilterOperator as Old
    from workbench.exceptions import ArgumentError
    from workbench.filters import LearningFilter
    from workbench.operators import FilterOperator, registry

    assert Old is FilterOperator and registry.operator_class("Filter") is FilterOperator
    num, den = [0.4, -0.1, 0.05], [1.0, -0.3]
    lifted = lifted_for(SISO)
    a = FilterOperator(num=num, den=den, name="f").design(lifted)
    b = FilterOperator(LearningFilter.from_tf(num, den, T)).design(lifted)
    L0a, _ = a.lifted_matrices()
    np.testing.assert_array_equal(L0a, b.lifted_matrices()[0])
    assert a.filter_.dt == T and a.filter_.name == "f"
    # by hand: H = z^2 (0.4 - 0.1 z^-1 + 0.05 z^-2) / (z (1 - 0.3 z^-1)) leads 1 = r: causal
    c = np.zeros(N)  # impulse response of (0.4 - 0.1 q + 0.05 q^2) / (1 - 0.3 q)
    for k in range(N):
        c[k] = (0.4, -0.1, 0.05)[k] if k < 3 else 0.0
        if k:
            c[k] += 0.3 * c[k - 1]
    by_hand = sum(np.diag(np.full(N - k, c[k]), -k) for k in range(N))
    np.testing.assert_allclose(L0a, by_hand, rtol=0, atol=1e-12)
    assert a.tags().causal
    with pytest.raises(ArgumentError, match="not both"):
        FilterOperator(b.filter_, num=num, den=den)
    with pytest.raises(ArgumentError, match="num and den"):
        FilterOperator(num=num)


def test_position_inverse_is_eq_21_on_the_position_channel():
    """H = d_g / g1 (scipy's ss2tf of the position channel); on a position + velocity trial only the
    position error is used; H G_position = 1 on the model."""
    import scipy.signal as sig

    from workbench.operators import PositionInverse

    num, den = sig.ss2tf(SIMO.A, SIMO.B, SIMO.C, SIMO.D)
    op = PositionInverse().design(lifted_for(SIMO))
    H = op.filter_
    z = np.exp(1j * np.linspace(0.01, np.pi, 50))
    want = np.polyval(den, z) / np.polyval(num[0], z)
    np.testing.assert_allclose(H.evaluate(z)[:, 0, 0], want, rtol=1e-9)
    L0, _ = op.lifted_matrices()
    assert np.all(L0[:, 1::2] == 0.0)  # the velocity columns
    rng = np.random.default_rng(4)
    u, e = rng.standard_normal((N, 1)), rng.standard_normal((N, 2))
    np.testing.assert_allclose(op.update(u, e), u + H.apply(e[:, :1], shift=1), rtol=0, atol=1e-12)
    # a two-output model designed on its position-only trial (what the suzuki_joint study does)
    single = PositionInverse(model=SIMO).design(lift(SIMO.output(0), 4))
    np.testing.assert_allclose(single.filter_.evaluate(z), H.evaluate(z), rtol=1e-12)


def test_bezout_operators_equal_their_functions_and_place_the_zeros():
    import scipy.signal as sig

    from workbench.operators import BezoutOperator, OptimalBezoutOperator, PseudoInverseOperator
    from workbench.operators.bezout import bezout_operator, optimal_bezout_operator, pseudo_inverse_operator

    lifted = lifted_for(SIMO)
    num, den = sig.ss2tf(SIMO.A, SIMO.B, SIMO.C, SIMO.D)  # independent of model_polynomials
    z = np.exp(1j * np.linspace(0.0, np.pi, 64))
    G = np.stack([np.polyval(num[j], z) / np.polyval(den, z) for j in range(2)], axis=1)
    placed = BezoutOperator(a_zeros=[0.5, -0.2]).design(lifted)
    ref = bezout_operator(SIMO, a_zeros=[0.5, -0.2])
    np.testing.assert_allclose(placed.filter_.evaluate(z), ref.filter.evaluate(z), rtol=1e-12)
    # H G = g_n a / d_g: the zeros of h1 g1 + h2 g2 (a polynomial, d_h = 1) include the placed ones
    a_poly = np.polyadd(np.polymul(placed.design_.h1, num[0]), np.polymul(placed.design_.h2, num[1]))
    roots = np.roots(np.trim_zeros(np.where(np.abs(a_poly) > 1e-12 * np.abs(a_poly).max(), a_poly, 0.0), "f"))
    for z0 in (0.5, -0.2):
        assert np.min(np.abs(roots - z0)) < 1e-6
    pinv = PseudoInverseOperator().design(lifted)
    np.testing.assert_allclose(pinv.filter_.evaluate(z), pseudo_inverse_operator(SIMO).filter.evaluate(z), rtol=1e-12)
    HG = np.sum(pinv.filter_.evaluate(z)[:, 0, :] * G, axis=1)
    np.testing.assert_allclose(HG, 1.0, atol=1e-9)  # eq. (28): H G_m = 1
    best = OptimalBezoutOperator(n_grid=128).design(lifted)
    fn = optimal_bezout_operator(SIMO, [SIMO], n_grid=128)
    np.testing.assert_allclose(best.filter_.evaluate(z), fn.filter.evaluate(z), rtol=1e-9, atol=1e-12)
    for op in (placed, pinv, best):
        assert op.tags().learning_filter and not op.tags().multi_input


def _fd_gauss_newton_step(tr, u, e, Q, R, h=1e-6):
    """The Gauss-Newton step with the trial's Jacobian by central differences of the simulated outputs."""
    n = u.size
    J = np.zeros((tr.N * tr.ny, n))
    for k in range(n):
        du = np.zeros(n)
        du[k] = h
        J[:, k] = (vec(tr.response(u + du.reshape(u.shape))) - vec(tr.response(u - du.reshape(u.shape)))) / (2 * h)
    return np.linalg.solve(J.T @ (Q * J) + R * np.eye(n), J.T @ (Q * vec(e)))


def test_gauss_newton_step_equals_the_finite_difference_jacobian_step():
    from tests.unit.test_conformance import nonlinear_trial
    from workbench.operators import GaussNewtonILC

    tr = nonlinear_trial()
    op = GaussNewtonILC(Q=1.0, R=1e-4).design(tr)
    rng = np.random.default_rng(11)
    u = 0.3 * rng.standard_normal((tr.N, 1))
    e = np.sin(np.arange(tr.N) / 3.0)[:, None] - tr.response(u)
    got = vec(op.update(u, e) - u)
    want = _fd_gauss_newton_step(tr, u, e, 1.0, 1e-4)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 * np.max(np.abs(want)))
    assert op.certificate_.max_residual < 1e-9
    # an observed trajectory is used instead of the simulation: the model's own one gives the same step
    np.testing.assert_allclose(op.observe(u, tr.simulate(u)).update(u, e), u + want.reshape(-1, 1), atol=1e-6)
    # another trajectory (the plant's, when it differs from the model) changes the linearisation
    shifted = op.observe(u, tr.simulate(u) + 0.05).update(u, e)
    fresh = GaussNewtonILC(Q=1.0, R=1e-4).design(tr).update(u, e)
    assert np.max(np.abs(shifted - fresh)) > 1e-3 * np.max(np.abs(fresh - u))


def test_gauss_newton_learns_the_nonlinear_trial():
    """Monotone-ish learning on the tiny nonlinear plant: the error falls by orders of magnitude."""
    from tests.unit.test_conformance import nonlinear_trial
    from workbench.operators import GaussNewtonILC

    tr = nonlinear_trial()
    op = GaussNewtonILC(Q=1.0, R=1e-8).design(tr)
    yd = 0.5 * np.sin(np.arange(1, tr.N + 1) / 4.0)[:, None]
    u = np.zeros((tr.N, 1))
    errs = []
    for _ in range(5):
        e = yd - tr.response(u)
        errs.append(np.max(np.abs(e)))
        u = op.update(u, e)
    assert errs[-1] < 1e-6 * errs[0]


def test_norm_optimal_refuses_an_unknown_solver_even_without_constraints():
    """An unknown solver name is never ignored, even where no solver is called (the banded path)."""
    import workbench as wb
    from workbench.exceptions import ChoiceError

    trial = wb.lift(wb.Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=0.1), 10)
    with pytest.raises(ChoiceError, match="NOPE"):
        wb.NormOptimal(solver="NOPE").design(trial)
    assert wb.NormOptimal(solver="OSQP").design(trial).method_ == "banded"  # installed: accepted, unused
