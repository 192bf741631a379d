"""``workbench.riccati.RiccatiSweep`` against the banded KKT solve of the same sparse programme: the same
optimum, the same multipliers, the same objective and a certificate as small, on seeded random stable
plants (SISO, MIMO, D = 0 and D != 0, relative degree 0, 1 and 2) with random time-varying weights; the
compiled and the Python sweeps agree; a bad R is refused."""

from __future__ import annotations

import numpy as np
import pytest

import workbench as wb
from workbench import _jit
from workbench.convex import BandedKKT, block_weights, lifted_programme
from workbench.exceptions import ArgumentError, DimensionError
from workbench.riccati import RiccatiSweep


def _plant(seed: int, nx: int, nu: int, ny: int, kind: str) -> wb.Plant:
    """A random stable plant: spectral radius 0.9; ``kind`` "D" (D != 0, r = 0), "r1" (CB != 0) or "r2"
    (CB = 0, r = 2: C is projected off the range of B)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((nx, nx))
    A *= 0.9 / max(np.abs(np.linalg.eigvals(A)).max(), 1e-3)
    B = rng.standard_normal((nx, nu))
    C = rng.standard_normal((ny, nx))
    D = np.zeros((ny, nu))
    if kind == "D":
        D = rng.standard_normal((ny, nu))
    elif kind == "r2":
        C = C - (C @ B) @ np.linalg.pinv(B)
    return wb.Plant.from_ss(A, B, C, D, dt=0.01)


def _spd(rng, N: int, w: int, scale: float, floor: float) -> np.ndarray:
    """``N`` random symmetric positive definite ``(w, w)`` blocks, eigenvalues from ``floor * scale`` up."""
    X = rng.standard_normal((N, w, w))
    return scale * (X @ X.transpose(0, 2, 1) / w + floor * np.eye(w))


CASES = [  # (seed, nx, nu, ny, kind, with S); few distinct shapes: numba compiles the sweeps once per shape
    (1, 1, 1, 1, "r1", False),
    (2, 3, 1, 1, "r1", True),
    (3, 5, 1, 1, "r2", False),
    (4, 2, 1, 1, "D", True),
    (5, 4, 2, 2, "r1", False),
    (6, 4, 2, 2, "D", False),
    (7, 4, 2, 2, "r2", True),
    (8, 3, 1, 2, "r1", True),
    (9, 3, 2, 1, "r1", False),
    (10, 3, 1, 2, "D", False),
    (11, 3, 2, 1, "D", True),
    (12, 3, 1, 2, "r2", False),
    (13, 4, 1, 1, "D", False),
]


def _problem(seed, nx, nu, ny, kind, with_S, N=40):
    plant = _plant(seed, nx, nu, ny, kind)
    lifted = wb.lift(plant, N)
    assert lifted.r == {"D": 0, "r1": 1, "r2": 2}[kind]
    rng = np.random.default_rng(100 + seed)
    Q = block_weights("test", "Q", _spd(rng, N, ny, 1.0, 0.1), N, ny, definite=False)
    R = block_weights("test", "R", _spd(rng, N, nu, 1e-2, 0.1), N, nu, definite=True)
    S = block_weights("test", "S", _spd(rng, N, nu, 1e-3, 0.0), N, nu, definite=False) if with_S else None
    qp = lifted_programme(lifted, Q, R, S, "sparse", lambda Y, Eu: [])
    u = rng.standard_normal(N * nu)
    e = rng.standard_normal(N * ny)
    return lifted, qp, Q, R, S, u, e


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize("case", CASES, ids=[f"nx{c[1]}-{c[2]}in{c[3]}out-{c[4]}{'-S' if c[5] else ''}" for c in CASES])
def test_sweep_agrees_with_the_banded_kkt_solve(case):
    lifted, qp, Q, R, S, u, e = _problem(*case)
    ref = BandedKKT(qp).solve(u, e)
    sweep = RiccatiSweep(qp, lifted, Q, R, S)
    got = sweep.solve(u, e)
    assert got.z.shape == ref.z.shape and got.nu.shape == ref.nu.shape
    assert _rel(got.z, ref.z) < 1e-9
    assert _rel(got.nu, ref.nu) < 1e-9
    assert got.objective == pytest.approx(ref.objective, rel=1e-11)
    cert, cert_ref = got.certificate, ref.certificate
    assert cert.max_residual < 1e-11
    assert cert.max_residual <= max(100 * cert_ref.max_residual, 1e-12)
    # the solution is the optimum: any feasible perturbation (through the dynamics) costs more
    rng = np.random.default_rng(0)
    dz = RiccatiSweep(qp, lifted, Q, R, S).solve(np.zeros_like(u), rng.standard_normal(e.size)).z
    for step in (1e-3, -1e-3):
        assert qp.objective(got.z + step * dz, u, e) > got.objective


def test_sweep_is_reusable_and_linear_in_the_trial_data():
    lifted, qp, Q, R, S, u, e = _problem(2, 3, 1, 1, "r1", True)
    sweep = RiccatiSweep(qp, lifted, Q, R, S)
    first = sweep.solve(u, e)
    a = first.z.copy()
    second = sweep.solve(2 * u, 2 * e)
    np.testing.assert_allclose(second.z, 2 * a, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sweep.solve(u, e).z, a, rtol=0, atol=0)
    # the multipliers are computed on first access, each from its own solve's data
    assert "_nu" in first.__dict__ and first.__dict__["_nu"] is None
    np.testing.assert_allclose(second.nu, 2 * first.nu, rtol=1e-12, atol=1e-14 * np.abs(first.nu).max())
    assert first.nu is first.nu and first.certificate.max_residual < 1e-11


def test_time_varying_model_agrees_with_the_banded_kkt_solve():
    N = 30
    lifted = wb.lift(_plant(21, 4, 2, 2, "r1"), N)
    T = N + lifted.r - 1
    rng = np.random.default_rng(21)
    A_t = lifted.plant.A[None] * (1 + 0.2 * rng.standard_normal((T, 1, 1)))
    B_t = lifted.plant.B[None] + 0.1 * rng.standard_normal((T, 4, 2))
    Q = block_weights("test", "Q", _spd(rng, N, 2, 1.0, 0.1), N, 2, definite=False)
    R = block_weights("test", "R", _spd(rng, N, 2, 1e-2, 0.1), N, 2, definite=True)
    qp = lifted_programme(lifted, Q, R, None, "sparse", lambda Y, Eu: [], time_varying=(A_t, B_t))
    u, e = rng.standard_normal(2 * N), rng.standard_normal(2 * N)
    ref = BandedKKT(qp).solve(u, e)
    got = RiccatiSweep(qp, lifted, Q, R, time_varying=(A_t, B_t)).solve(u, e)
    assert _rel(got.z, ref.z) < 1e-9 and _rel(got.nu, ref.nu) < 1e-9
    assert got.certificate.max_residual < 1e-11
    with pytest.raises(DimensionError, match="time_varying"):
        RiccatiSweep(qp, lifted, Q, R, time_varying=(A_t[1:], B_t))


def test_short_trials_one_and_two_samples():
    for N, kind in ((1, "D"), (1, "r1"), (2, "D"), (2, "r2")):
        lifted = wb.lift(_plant(31, 3, 1, 1, kind), N)
        rng = np.random.default_rng(N)
        Q = block_weights("test", "Q", 1.0, N, 1, definite=False)
        R = block_weights("test", "R", 1e-2, N, 1, definite=True)
        qp = lifted_programme(lifted, Q, R, None, "sparse", lambda Y, Eu: [])
        u, e = rng.standard_normal(N), rng.standard_normal(N)
        ref = BandedKKT(qp).solve(u, e)
        got = RiccatiSweep(qp, lifted, Q, R).solve(u, e)
        assert _rel(got.z, ref.z) < 1e-9
        assert (got.nu is None) == (ref.nu is None)
        if ref.nu is not None:
            assert _rel(got.nu, ref.nu) < 1e-9


def test_static_gain_without_states():
    N = 10
    lifted = wb.lift(wb.Plant.from_ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[2.0]], dt=0.01), N)
    Q = block_weights("test", "Q", 1.0, N, 1, definite=False)
    R = block_weights("test", "R", 0.1, N, 1, definite=True)
    qp = lifted_programme(lifted, Q, R, None, "sparse", lambda Y, Eu: [])
    u, e = np.ones(N), np.arange(N, dtype=float)
    got = RiccatiSweep(qp, lifted, Q, R).solve(u, e)
    assert got.nu is None
    np.testing.assert_allclose(got.z, 2 * e / (4 + 0.1), rtol=1e-14)  # (G^T Q G + R)^{-1} G^T Q e, G = 2 I


@pytest.mark.parametrize("nu, ny", [(1, 1), (2, 2)])
def test_long_trial_near_the_stability_boundary(nu, ny):
    """N = 3000 of a lightly damped plant (poles at radius 0.999): no drift along the sweep."""
    N = 3000
    rng = np.random.default_rng(40 + nu)
    th = rng.uniform(0.01, 0.2, 2)
    A = np.zeros((4, 4))
    for k in range(2):
        c, s = 0.999 * np.cos(th[k]), 0.999 * np.sin(th[k])
        A[2 * k:2 * k + 2, 2 * k:2 * k + 2] = [[c, -s], [s, c]]
    lifted = wb.lift(wb.Plant.from_ss(A, rng.standard_normal((4, nu)), rng.standard_normal((ny, 4)), dt=0.01), N)
    Q = block_weights("test", "Q", _spd(rng, N, ny, 1.0, 0.1), N, ny, definite=False)
    R = block_weights("test", "R", 1e-3, N, nu, definite=True)
    qp = lifted_programme(lifted, Q, R, None, "sparse", lambda Y, Eu: [])
    u, e = rng.standard_normal(N * nu), np.sin(np.linspace(0, 20, N * ny))
    ref = BandedKKT(qp).solve(u, e)
    got = RiccatiSweep(qp, lifted, Q, R).solve(u, e)
    assert _rel(got.z, ref.z) < 1e-9 and _rel(got.nu, ref.nu) < 1e-9
    assert got.certificate.max_residual < 1e-11
    assert got.objective == pytest.approx(ref.objective, rel=1e-11)


def test_compiled_and_python_sweeps_agree(monkeypatch):
    lifted, qp, Q, R, S, u, e = _problem(7, 4, 2, 2, "r2", True)
    fast = RiccatiSweep(qp, lifted, Q, R, S)
    monkeypatch.setattr(_jit, "available", lambda: False)
    slow = RiccatiSweep(qp, lifted, Q, R, S)
    assert not slow.compiled
    a, b = fast.solve(u, e), slow.solve(u, e)
    np.testing.assert_allclose(slow.K, fast.K, rtol=1e-12, atol=1e-13 * np.abs(fast.K).max())
    assert _rel(a.z, b.z) < 1e-12 and _rel(a.nu, b.nu) < 1e-12


@pytest.mark.skipif(not _jit.available(), reason="numba is not installed")
def test_the_compiled_path_is_taken_when_numba_is_there():
    lifted, qp, Q, R, S, u, e = _problem(1, 1, 1, 1, "r1", False)
    assert RiccatiSweep(qp, lifted, Q, R, S).compiled


def test_a_semidefinite_or_indefinite_R_is_refused_naming_R():
    lifted, qp, Q, R, S, u, e = _problem(5, 4, 2, 2, "r1", False)
    bad = R.copy()
    bad[7] = np.diag([1.0, 0.0])
    with pytest.raises(ArgumentError, match=r"R must be positive definite; the block of sample 7"):
        RiccatiSweep(qp, lifted, Q, bad)
    bad[7] = np.diag([1.0, -1.0])
    with pytest.raises(ArgumentError, match=r"R must be positive definite"):
        RiccatiSweep(qp, lifted, Q, bad)
    nan = R.copy()
    nan[0, 0, 0] = np.nan
    with pytest.raises(ArgumentError, match="R holds NaN"):
        RiccatiSweep(qp, lifted, Q, nan)


def test_wrong_programme_or_shapes_are_refused():
    lifted, qp, Q, R, S, u, e = _problem(2, 3, 1, 1, "r1", True)
    dense = lifted_programme(lifted, Q, R, S, "dense", lambda Y, Eu: [])
    with pytest.raises(ArgumentError, match="'sparse' formulation"):
        RiccatiSweep(dense, lifted, Q, R, S)
    with pytest.raises(DimensionError, match="R must be"):
        RiccatiSweep(qp, lifted, Q, R[:-1], S)
    other = wb.lift(lifted.plant, lifted.N + 1)
    with pytest.raises(DimensionError, match="variables"):
        RiccatiSweep(qp, other, Q, R, S)
    sweep = RiccatiSweep(qp, lifted, Q, R, S)
    with pytest.raises(DimensionError, match="lifted vectors"):
        sweep.solve(u[:-1], e)
