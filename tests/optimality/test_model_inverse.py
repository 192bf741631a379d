"""The lifted model inverse: dead-beat on the model, its regularised and constrained programmes,
the conditioning warning for nonminimum-phase models, against numpy references."""

from __future__ import annotations

import numpy as np
import pytest

from tests.reference import lifted_plant
from workbench import (
    DimensionError,
    InaccurateSolutionWarning,
    LearningFilter,
    ModelInverse,
    Plant,
    TimeDomainError,
    lift,
    vec,
)
from workbench.operators.inverse import condition_number

DT = 0.1
MP = Plant.from_tf([1.0, -0.5], [1.0, -1.2, 0.5], dt=DT, name="minimum phase")
NMP = Plant.from_tf([1.0, -1.5], [1.0, -1.2, 0.5], dt=DT, name="zero at 1.5")


def test_exact_inverse_is_dead_beat_on_the_model():
    N = 200
    lifted = lift(MP, N)
    ref = np.sin(np.linspace(0, 4 * np.pi, N))[:, None]
    op = ModelInverse().design(lifted)
    u = np.zeros((N, 1))
    e0 = ref - lifted.response(u)
    u1 = op.update(u, e0)
    e1 = ref - lifted.response(u1)
    assert np.abs(e1).max() <= 1e-12 * np.abs(e0).max()
    G = lifted_plant(MP.A, MP.B, MP.C, N, 1)
    np.testing.assert_allclose(vec(u1), np.linalg.solve(G, vec(e0)), atol=1e-10 * np.abs(u1).max())


def test_gain_gives_geometric_convergence_on_the_model():
    N = 100
    lifted = lift(MP, N)
    ref = np.ones((N, 1))
    op = ModelInverse(gain=0.5).design(lifted)
    u = np.zeros((N, 1))
    e = ref - lifted.response(u)
    for _ in range(3):
        u = op.update(u, e)
        e_next = ref - lifted.response(u)
        np.testing.assert_allclose(e_next, 0.5 * e, atol=1e-12)
        e = e_next


def test_nonminimum_phase_model_warns_with_the_condition_number():
    N = 100
    with pytest.warns(InaccurateSolutionWarning, match=r"condition number 1\.\d+e\+1[6-9]"):
        op = ModelInverse().design(lift(NMP, N))
    # the estimate is within a factor of 10 of the exact 1-norm condition number (where numpy can
    # still compute it: a shorter trial)
    G = lift(NMP, 30).G
    est = condition_number(G, lower_triangular=True)
    exact = np.linalg.cond(G, 1)
    assert exact / 10 <= est <= exact * 1.0001
    assert op.condition_ > 1e16
    # the minimum-phase model is well conditioned and does not warn (warnings are errors here)
    assert ModelInverse().design(lift(MP, N)).condition_ < 1e3


def test_regularised_inverse_is_the_least_squares_programme():
    N = 80
    lifted = lift(NMP, N)
    G = lifted_plant(NMP.A, NMP.B, NMP.C, N, 1)
    e = np.random.default_rng(0).standard_normal((N, 1))
    u = np.zeros((N, 1))
    op = ModelInverse(rho=1e-2, condition_limit=np.inf).design(lifted)
    ref = np.linalg.solve(G.T @ G + 1e-2 * np.eye(N), G.T @ vec(e))
    np.testing.assert_allclose(vec(op.update(u, e)), ref, atol=1e-9 * np.abs(ref).max())
    assert op.certificate_.max_residual < 1e-10


def test_constrained_inverse_respects_bounds_with_a_certificate():
    N = 80
    lifted = lift(MP, N)
    e = 3.0 * np.random.default_rng(1).standard_normal((N, 1))
    op = ModelInverse(bounds=(-0.5, 0.5), rate_bounds=(-0.2, 0.2)).design(lifted)
    u1 = op.update(np.zeros((N, 1)), e)
    assert u1.min() >= -0.5 - 1e-7 and u1.max() <= 0.5 + 1e-7
    assert np.abs(np.diff(u1[:, 0])).max() <= 0.2 + 1e-7
    assert op.certificate_.max_residual < 1e-6
    assert op.certificate_.active["input bounds"] > 0


def test_q_filter_is_applied_to_the_next_input():
    N = 60
    lifted = lift(MP, N)
    qf = LearningFilter.from_fir([0.25, 0.5, 0.25], lead=1, dt=DT, name="Q")
    e = np.random.default_rng(2).standard_normal((N, 1))
    u = np.random.default_rng(3).standard_normal((N, 1))
    op = ModelInverse(q_filter=qf).design(lifted)
    G = lifted_plant(MP.A, MP.B, MP.C, N, 1)
    v = vec(u) + np.linalg.solve(G, vec(e))
    expected = 0.5 * v
    expected[1:] += 0.25 * v[:-1]
    expected[:-1] += 0.25 * v[1:]
    np.testing.assert_allclose(vec(op.update(u, e)), expected, atol=1e-10 * np.abs(expected).max())
    # the shared mechanism: (L0, L1) stay the increment's (G^-1), lifted_q is Q's tridiagonal matrix
    L0, L1 = op.lifted_matrices()
    assert L1 is None
    np.testing.assert_allclose(L0, np.linalg.inv(G), rtol=0, atol=1e-9 * np.abs(L0).max())
    Qm = 0.5 * np.eye(N) + 0.25 * np.eye(N, k=1) + 0.25 * np.eye(N, k=-1)
    np.testing.assert_allclose(op.lifted_q(), Qm, rtol=0, atol=1e-15)
    assert not op.tags().causal  # Q reads u(i + 1)


def test_a_separate_model_is_used_and_checked():
    N = 50
    plant = Plant.from_tf([1.1, -0.5], [1.0, -1.2, 0.5], dt=DT)  # 10% gain error
    op = ModelInverse(model=MP).design(lift(plant, N))
    L0, _ = op.lifted_matrices()
    np.testing.assert_allclose(L0 @ lift(MP, N).G, np.eye(N), atol=1e-10)
    with pytest.raises(TimeDomainError, match="sampling period"):
        ModelInverse(model=Plant.from_tf([1.0, -0.5], [1.0, -1.2, 0.5], dt=0.2)).design(
            lift(plant, N))
    with pytest.raises(DimensionError, match="relative degree"):
        ModelInverse(model=Plant.from_tf([1.0], [1.0, -1.2, 0.5], dt=DT)).design(lift(plant, N))
    two = Plant.from_ss(MP.A, MP.B, np.vstack([MP.C, MP.C]), dt=DT)
    with pytest.raises(DimensionError, match="as many inputs as outputs"):
        ModelInverse().design(lift(two, N))
    with pytest.raises(ValueError, match="gain must be 1"):
        ModelInverse(gain=0.5, bounds=(-1, 1))
    with pytest.raises(ValueError, match="rho"):
        ModelInverse(rho=-1.0)


def test_gain_applies_to_the_regularised_inverse():
    N = 20
    lifted = lift(MP, N)
    e = np.random.default_rng(0).standard_normal((N, 1))
    G = lifted_plant(MP.A, MP.B, MP.C, N, 1)
    ref = 0.5 * np.linalg.solve(G.T @ G + 1e-3 * np.eye(N), G.T @ vec(e))
    op = ModelInverse(rho=1e-3, gain=0.5).design(lifted)
    np.testing.assert_allclose(vec(op.update(np.zeros((N, 1)), e)), ref, atol=1e-10 * np.abs(ref).max())
    np.testing.assert_allclose(op.lifted_matrices()[0] @ vec(e), ref, atol=1e-10 * np.abs(ref).max())


def test_mixed_relative_degrees_refuse_the_exact_inverse():
    p = Plant.from_ss([[0.9, 1.0, 0.0], [0.0, 0.8, 0.0], [0.0, 0.0, 0.5]], [[0, 0], [1, 0], [0, 1]],
                      [[1, 0, 0], [0, 0, 1]], dt=DT)
    assert sorted(p.relative_degrees) == [1, 2]
    with pytest.raises(DimensionError, match="different relative degrees"):
        ModelInverse().design(lift(p, 10))
    op = ModelInverse(rho=1e-3).design(lift(p, 10))
    assert np.all(np.isfinite(op.update(np.zeros((10, 2)), np.ones((10, 2)))))


def test_stable_inverse_law_is_dead_beat_on_a_minimum_phase_model_and_bounded_on_nmp():
    from workbench.operators import StableInverseLaw

    N = 60
    lifted = lift(MP, N)
    ref = np.sin(np.linspace(0, 2 * np.pi, N))[:, None] ** 2
    op = StableInverseLaw().design(lifted)
    u1 = op.update(np.zeros((N, 1)), ref - lifted.response(np.zeros((N, 1))))
    assert np.abs(ref - lifted.response(u1)).max() < 1e-10 and op.dropped_ == 0.0
    # equals the exact lifted inverse there (minimum phase: nothing to pre-actuate)
    np.testing.assert_allclose(op.lifted_matrices()[0], np.linalg.inv(lifted.G), atol=1e-9)
    # nonminimum phase: bounded (the exact lifted inverse has condition ~1e16 here), pre-actuation dropped
    L = lift(NMP, N)
    u = StableInverseLaw().design(L).update(np.zeros((N, 1)), ref)
    assert np.abs(u).max() < 1e3
