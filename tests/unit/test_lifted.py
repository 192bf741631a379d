"""Unit tests of workbench.lifted: the lifted trial y = G u + d against time-domain simulation
by scipy.signal.dlsim and python-control, the adjoint, the long-trial (simulation) paths and
the state-disturbance map.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import scipy.signal as sig
from hypothesis import given
from hypothesis import strategies as st

import workbench.lifted as wl
from tests.strategies import stable_discrete_plants
from workbench import DimensionError, LiftedSystem, NonFiniteError, Plant, TimeDomainError, lift, unvec, vec
from workbench.exceptions import ArgumentTypeError, OutOfRangeError


def _assert_rel(actual, desired, rtol=1e-10):
    """Relative agreement, the absolute floor scaled to the largest entry of the reference."""
    desired = np.asarray(desired, dtype=float)
    scale = np.max(np.abs(desired)) if desired.size else 1.0
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * max(scale, 1e-300))


def _dlsim(p: Plant, u, x0=None, w=None):
    """Reference simulation by scipy.signal.dlsim; a state disturbance w enters as extra inputs
    with B_w = I (so that x(i+1) = A x(i) + B u(i) + w(i))."""
    u = np.asarray(u, dtype=float).reshape(len(u), -1)
    B, D = p.B, p.D
    if w is not None:
        B = np.hstack([B, np.eye(p.nx)])
        D = np.hstack([D, np.zeros((p.ny, p.nx))])
        u = np.hstack([u, w])
    _, y, _ = sig.dlsim((p.A, B, p.C, D, 1.0), u, x0=x0)  # dt is irrelevant to the samples
    return np.asarray(y).reshape(len(u), p.ny)


def _trial_reference(p: Plant, u, r: int, x0=None, w=None):
    """y(r), ..., y(N - 1 + r) for inputs u(0..N-1), padded with zeros past the trial."""
    N = len(u)
    u_ext = np.vstack([np.asarray(u, dtype=float).reshape(N, -1), np.zeros((r, p.nu))])
    w_ext = None if w is None else np.vstack([w, np.zeros((r, p.nx))])
    return _dlsim(p, u_ext, x0=x0, w=w_ext)[r:]


def _G_reference(p: Plant, N: int, r: int) -> np.ndarray:
    """G column by column: the response to a unit impulse at each input sample (dlsim)."""
    G = np.zeros((N * p.ny, N * p.nu))
    for col in range(N * p.nu):
        u = np.zeros(N * p.nu)
        u[col] = 1.0
        G[:, col] = vec(_trial_reference(p, unvec(u, p.nu), r))
    return G


@st.composite
def plants_of_higher_relative_degree(draw):
    """A random stable plant with C B = 0 (relative degree two or more)."""
    p = draw(stable_discrete_plants(max_states=4, max_outputs=2))
    if p.nx < 2:
        return Plant.from_ss(p.A, p.B, p.C, dt=p.dt)  # nothing to cancel with one state
    b = p.B[:, 0]
    C = p.C - np.outer(p.C @ b, b) / (b @ b)
    return Plant.from_ss(p.A, p.B, C, dt=p.dt)


def _plant_r(r: int) -> Plant:
    """A stable discrete plant of relative degree r with two states beyond the delays."""
    den = np.polymul(np.poly([0.6, -0.3 + 0.4j, -0.3 - 0.4j]).real, np.r_[1.0, np.zeros(max(r - 2, 0))])
    num = [1.0, -0.5] if r >= 2 else [1.0, 0.2, -0.5]
    if r == 0:
        num = [0.7, 1.0, 0.2, -0.5]
    return Plant.from_tf(num, den, dt=0.01)


# ---------------------------------------------------------------------------- structure
class TestStructure:
    @pytest.mark.parametrize("r", [0, 1, 2, 3, 4])
    def test_shape_lower_block_toeplitz_and_first_block(self, r):
        p = _plant_r(r)
        assert p.relative_degree == r
        N = 12
        L = lift(p, N)
        assert isinstance(L, LiftedSystem)
        assert L.r == r and L.N == N and (L.ny, L.nu) == (1, 1)
        G = L.G
        assert G.shape == (N, N)
        np.testing.assert_array_equal(np.triu(G, 1), 0.0)
        _, (h,) = sig.dimpulse((p.A, p.B, p.C, p.D, 1.0), n=N + r)
        for k in range(N):
            np.testing.assert_allclose(np.diag(G, -k), h[k + r, 0], rtol=1e-12, atol=1e-15)
        assert G[0, 0] != 0.0  # h_r: invertible for one input and one output

    def test_two_outputs_block_layout(self):
        rng = np.random.default_rng(0)
        A = np.diag([0.5, -0.2, 0.7])
        B = rng.standard_normal((3, 1))
        C = rng.standard_normal((2, 3))
        p = Plant.from_ss(A, B, C, dt=0.1)
        N = 7
        G = lift(p, N).G
        assert G.shape == (N * 2, N)
        h = p.markov(N + 1)
        for i in range(N):
            for col in range(N):
                block = G[2 * i : 2 * i + 2, col]
                if col > i:
                    np.testing.assert_array_equal(block, 0.0)
                else:  # block (i, l) = h_{i - l + r} = C A^{i - l} B
                    ref = C @ np.linalg.matrix_power(A, i - col) @ B
                    np.testing.assert_allclose(block, ref[:, 0], rtol=1e-12, atol=1e-15)
                    np.testing.assert_allclose(block, h[i - col + 1, :, 0], rtol=1e-12, atol=1e-15)

    def test_mixed_relative_degrees_use_the_smallest(self):
        # position 1/(z-0.5)^2 (r = 2) and velocity (z-1)/(z-0.5)^2 (r = 1)
        p = Plant.from_tf([[1.0], [1.0, -1.0]], np.poly([0.5, 0.5]), dt=0.1)
        assert p.relative_degrees == [2, 1]
        L = lift(p, 6)
        assert L.r == 1
        G = L.G
        assert G[0, 0] == 0.0 and G[1, 0] == 1.0  # h_1 = (0, 1)
        _assert_rel(G, _G_reference(p, 6, 1), 1e-12)

    def test_times(self):
        L = lift(_plant_r(2), 5)
        np.testing.assert_allclose(L.t_input, 0.01 * np.arange(5), rtol=1e-15)
        np.testing.assert_allclose(L.t_output, 0.01 * (np.arange(5) + 2), rtol=1e-15)
        assert L.dt == 0.01
        assert L.name == "" and lift(_plant_r(2).with_name("servo"), 5).name == "servo"

    def test_vec_is_sample_major(self):
        s = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
        np.testing.assert_array_equal(vec(s), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        np.testing.assert_array_equal(unvec(vec(s), 2), s)

    def test_block_toeplitz(self):
        h = np.arange(1.0, 1.0 + 5 * 2).reshape(5, 2, 1)  # h_k = (2k+1, 2k+2)
        T = wl.block_toeplitz(h, 3, 1)
        ref = np.array(
            [[3, 0, 0], [4, 0, 0], [5, 3, 0], [6, 4, 0], [7, 5, 3], [8, 6, 4]], dtype=float
        )
        np.testing.assert_array_equal(T, ref)

    def test_G_is_cached(self):
        L = lift(_plant_r(1), 10)
        assert L.G is L.G


# ---------------------------------------------------------------------------- against simulation
class TestAgainstSimulation:
    @given(p=stable_discrete_plants(max_states=4, max_outputs=2), seed=st.integers(0, 2**32 - 1))
    def test_G_u_equals_dlsim(self, p, seed):
        N = 25
        L = lift(p, N)
        r = p.relative_degree
        assert L.G.shape == (N * p.ny, N)
        u = np.random.default_rng(seed).standard_normal((N, 1))
        ref = _trial_reference(p, u, r)
        _assert_rel(unvec(L.G @ vec(u), p.ny), ref, 1e-10)
        _assert_rel(L.apply(u), ref, 1e-10)

    @given(p=plants_of_higher_relative_degree(), seed=st.integers(0, 2**32 - 1))
    def test_higher_relative_degree_equals_dlsim(self, p, seed):
        N = 20
        r = p.relative_degree
        L = lift(p, N)
        u = np.random.default_rng(seed).standard_normal((N, 1))
        assert r >= 2 or p.nx < 2
        y = _dlsim(p, np.vstack([u, np.zeros((r, 1))]))
        _assert_rel(L.apply(u), y[r:], 1e-10)
        # the outputs skipped by the shift are zero from rest (to rounding: C B is ~1e-17, not 0)
        rounding = np.linalg.norm(p.C) * np.linalg.norm(p.B) * np.max(np.abs(u))
        np.testing.assert_allclose(y[:r], 0.0, atol=1e-12 * max(np.max(np.abs(y)), rounding))

    @pytest.mark.parametrize("r", [0, 1, 2, 3])
    def test_equals_control_forced_response(self, r):
        p = _plant_r(r)
        N = 40
        u = np.sin(0.3 * np.arange(N)) + 0.1 * np.arange(N) / N
        u_ext = np.r_[u, np.zeros(r)]
        resp = ct.forced_response(ct.ss(p.A, p.B, p.C, p.D, p.dt), T=np.arange(N + r) * p.dt, U=u_ext)
        ref = np.asarray(resp.outputs).reshape(-1)[r:]
        _assert_rel(lift(p, N).apply(u)[:, 0], ref, 1e-10)

    def test_G_equals_impulse_reference(self):
        p = _plant_r(2)
        N = 15
        _assert_rel(lift(p, N).G, _G_reference(p, N, 2), 1e-12)

    def test_sampled_continuous_plant(self):
        pc = Plant.from_tf([1.0], [1.0, 3.0, 2.0, 0.0])  # 1/(s(s+1)(s+2)), not stable
        pd = pc.discretize(0.05)
        N = 50
        L = lift(pd, N)
        assert L.r == 1
        u = np.cos(np.arange(N) * 0.2)
        sysd = ct.c2d(ct.tf([1.0], [1.0, 3.0, 2.0, 0.0]), 0.05)
        resp = ct.forced_response(sysd, T=np.arange(N + 1) * 0.05, U=np.r_[u, 0.0])
        _assert_rel(L.apply(u)[:, 0], np.asarray(resp.outputs)[1:], 1e-9)

    def test_one_dimensional_input_accepted(self):
        p = _plant_r(1)
        u = np.linspace(-1.0, 1.0, 9)
        L = lift(p, 9)
        np.testing.assert_array_equal(L.apply(u), L.apply(u[:, None]))


class TestFreeResponse:
    @given(p=stable_discrete_plants(max_states=4, max_outputs=2), seed=st.integers(0, 2**32 - 1))
    def test_d_equals_free_response(self, p, seed):
        N = 20
        x0 = np.random.default_rng(seed).standard_normal(p.nx)
        L = lift(p, N, x0=x0)
        r = L.r
        ref = _dlsim(p, np.zeros((N + r, 1)), x0=x0)[r:]
        assert L.d.shape == (N * p.ny,)
        _assert_rel(unvec(L.d, p.ny), ref, 1e-10)
        # closed form C A^{i + r} x0
        cf = np.array([p.C @ np.linalg.matrix_power(p.A, i + r) @ x0 for i in range(N)])
        _assert_rel(unvec(L.d, p.ny), cf, 1e-9)

    def test_zero_initial_state_by_default(self):
        L = lift(_plant_r(2), 10)
        np.testing.assert_array_equal(L.d, 0.0)
        np.testing.assert_array_equal(L.x0, np.zeros(L.plant.nx))

    def test_response_is_G_u_plus_d(self):
        p = _plant_r(2)
        rng = np.random.default_rng(3)
        x0 = rng.standard_normal(p.nx)
        N = 30
        u = rng.standard_normal(N)
        L = lift(p, N, x0=x0)
        _assert_rel(L.response(u), _trial_reference(p, u, 2, x0=x0), 1e-10)

    def test_x0_is_read_only(self):
        x0 = np.array([1.0, 2.0, 3.0])
        L = lift(_plant_r(1), 5, x0=x0)
        x0[0] = 10.0
        assert L.x0[0] == 1.0
        with pytest.raises(ValueError):
            L.x0[0] = 3.0


class TestAdjoint:
    @given(p=stable_discrete_plants(max_states=4, max_outputs=2), seed=st.integers(0, 2**32 - 1))
    def test_adjoint_equals_G_transpose(self, p, seed):
        N = 15
        L = lift(p, N)
        rng = np.random.default_rng(seed)
        e = rng.standard_normal((N, p.ny))
        Gref = _G_reference(p, N, L.r)
        out = L.apply_adjoint(e)
        assert out.shape == (N, 1)
        _assert_rel(vec(out), Gref.T @ vec(e), 1e-10)
        # <G u, e> = <u, G^T e>
        u = rng.standard_normal((N, 1))
        lhs = vec(_trial_reference(p, u, L.r)) @ vec(e)
        np.testing.assert_allclose(lhs, vec(u) @ vec(out), rtol=1e-9, atol=1e-9 * np.linalg.norm(Gref))

    def test_adjoint_one_output_1d(self):
        p = _plant_r(2)
        L = lift(p, 10)
        e = np.arange(10.0)
        _assert_rel(L.apply_adjoint(e)[:, 0], _G_reference(p, 10, 2).T @ e, 1e-12)


# ---------------------------------------------------------------------------- state disturbance
class TestDisturbance:
    @pytest.mark.parametrize("r", [0, 1, 2, 3])
    def test_response_with_w_equals_simulation(self, r):
        p = _plant_r(r)
        N = 25
        rng = np.random.default_rng(r)
        u, w, x0 = rng.standard_normal(N), rng.standard_normal((N, p.nx)), rng.standard_normal(p.nx)
        L = lift(p, N, x0=x0)
        _assert_rel(L.response(u, w=w), _trial_reference(p, u, r, x0=x0, w=w), 1e-10)

    @pytest.mark.parametrize("r", [1, 2, 3])
    def test_G_disturbance_columns(self, r):
        p = _plant_r(r)
        N = 8
        Gw = lift(p, N).G_disturbance
        assert Gw.shape == (N, N * p.nx)
        for col in range(N * p.nx):
            w = np.zeros(N * p.nx)
            w[col] = 1.0
            ref = _trial_reference(p, np.zeros(N), r, w=unvec(w, p.nx))
            np.testing.assert_allclose(Gw[:, col], ref[:, 0], rtol=1e-12, atol=1e-14)

    @given(p=plants_of_higher_relative_degree(), seed=st.integers(0, 2**32 - 1))
    def test_random_plants(self, p, seed):
        N = 15
        rng = np.random.default_rng(seed)
        u, w = rng.standard_normal(N), rng.standard_normal((N, p.nx))
        L = lift(p, N)
        _assert_rel(L.response(u, w=w), _trial_reference(p, u, L.r, w=w), 1e-10)


# ---------------------------------------------------------------------------- long trials
class TestLongTrials:
    """With DENSE_LIMIT below N, apply / apply_adjoint / response simulate instead of using G."""

    @pytest.mark.parametrize("r", [0, 1, 2, 3])
    def test_long_paths_equal_dense_and_simulation(self, r, monkeypatch):
        p = _plant_r(r)
        N = 60
        rng = np.random.default_rng(10 + r)
        u, e = rng.standard_normal((N, 1)), rng.standard_normal((N, 1))
        w, x0 = rng.standard_normal((N, p.nx)), rng.standard_normal(p.nx)
        dense = lift(p, N, x0=x0)
        ref_apply = dense.apply(u)
        ref_adj = dense.apply_adjoint(e)
        ref_resp = dense.response(u, w=w)
        monkeypatch.setattr(wl, "DENSE_LIMIT", 10)
        long = lift(p, N, x0=x0)
        assert not long._use_dense()
        out_apply, out_adj, out_resp = long.apply(u), long.apply_adjoint(e), long.response(u, w=w)
        assert "G" not in long._cache  # really the simulation path
        _assert_rel(out_apply, ref_apply, 1e-10)
        _assert_rel(out_adj, ref_adj, 1e-10)
        _assert_rel(out_resp, ref_resp, 1e-10)
        # and against the independent references
        _assert_rel(out_apply, _trial_reference(p, u, r), 1e-10)
        _assert_rel(vec(out_adj), _G_reference(p, N, r).T @ vec(e), 1e-10)
        _assert_rel(out_resp, _trial_reference(p, u, r, x0=x0, w=w), 1e-10)
        _assert_rel(long.response(u), _trial_reference(p, u, r, x0=x0), 1e-10)

    @given(p=stable_discrete_plants(max_states=4, max_outputs=2), seed=st.integers(0, 2**32 - 1))
    def test_random_plants(self, p, seed):
        N = 30
        rng = np.random.default_rng(seed)
        u, e = rng.standard_normal((N, 1)), rng.standard_normal((N, p.ny))
        dense = lift(p, N)
        G = dense.G
        original = wl.DENSE_LIMIT
        wl.DENSE_LIMIT = 5  # (monkeypatch is function-scoped; hypothesis runs many examples)
        try:
            long = lift(p, N)
            out_apply, out_adj = long.apply(u), long.apply_adjoint(e)
            assert "G" not in long._cache
        finally:
            wl.DENSE_LIMIT = original
        _assert_rel(vec(out_apply), G @ vec(u), 1e-10)
        _assert_rel(vec(out_adj), G.T @ vec(e), 1e-10)

    def test_cached_G_keeps_the_dense_path(self, monkeypatch):
        monkeypatch.setattr(wl, "DENSE_LIMIT", 3)
        L = lift(_plant_r(1), 12)
        assert not L._use_dense()
        _ = L.G
        assert L._use_dense()


# ---------------------------------------------------------------------------- errors
class TestErrors:
    def test_continuous_plant(self):
        with pytest.raises(TimeDomainError, match="lift"):
            lift(Plant.from_tf([1.0], [1.0, 1.0]), 10)

    @pytest.mark.parametrize(("N", "error"), [(0, OutOfRangeError), (-1, OutOfRangeError), (2.5, ArgumentTypeError),
                                              (True, ArgumentTypeError)])
    def test_bad_N(self, N, error):
        with pytest.raises(error, match=r"\bN\b"):
            lift(_plant_r(1), N)

    def test_bad_x0(self):
        with pytest.raises(DimensionError, match="x0"):
            lift(_plant_r(1), 5, x0=np.ones(7))
        with pytest.raises(NonFiniteError, match="x0"):
            lift(_plant_r(1), 5, x0=[np.nan, 0.0, 0.0])

    def test_zero_plant(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[0.0]], dt=1.0)
        with pytest.raises(DimensionError, match="zero transfer function"):
            lift(p, 5)

    @pytest.mark.parametrize("dense_limit", [4000, 2])
    def test_signal_shapes(self, dense_limit, monkeypatch):
        monkeypatch.setattr(wl, "DENSE_LIMIT", dense_limit)
        p = Plant.from_tf([[1.0], [1.0, 0.0]], np.poly([0.5, 0.2]), dt=0.1)
        L = lift(p, 6)
        with pytest.raises(DimensionError, match=r"\bu\b"):
            L.apply(np.ones(5))
        with pytest.raises(DimensionError, match=r"\bu\b"):
            L.response(np.ones((6, 2)))
        with pytest.raises(DimensionError, match=r"\be\b"):
            L.apply_adjoint(np.ones(6))  # two outputs: e must be (6, 2)
        with pytest.raises(NonFiniteError, match=r"\bu\b"):
            L.apply(np.full(6, np.nan))
        with pytest.raises(DimensionError, match=r"\bw\b"):
            L.response(np.ones(6), w=np.ones((6, 3)))
        with pytest.raises(DimensionError, match=r"\bw\b"):
            L.response(np.ones(6), w=np.ones((5, 2)))
