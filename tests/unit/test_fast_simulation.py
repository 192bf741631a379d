"""The compiled simulation paths (workbench._sim_kernels) against the NumPy loops they replace, and the
strided ``block_toeplitz`` against the fancy-indexing gather it replaces.

Random plants (seeded) include marginally stable (poles on the unit circle) and lightly damped ones,
several inputs and outputs, ``D != 0``, ``x0 != 0`` and a state disturbance. Agreement is to round-off:
``rtol = 1e-10`` relative to the scale of the reference signal. Every compiled test also runs with the
compiled path switched off (``_jit.available`` patched to False), where the NumPy loop must take over.
"""

from __future__ import annotations

import numpy as np
import pytest

import workbench.lifted as wl
from workbench import Plant, _jit, _sim_kernels, lift, vec
from workbench.exceptions import ArgumentError, DimensionError

RTOL = 1e-10


def _assert_rel(actual, desired, rtol=RTOL):
    """Agreement relative to the largest entry of the reference (the signal's scale)."""
    desired = np.asarray(desired, dtype=float)
    scale = float(np.max(np.abs(desired))) if desired.size else 1.0
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * max(scale, 1e-300))


@pytest.fixture(params=["compiled", "fallback"])
def mode(request, monkeypatch):
    """Run the test compiled (every length, COMPILED_MIN_SAMPLES = 0) and with numba switched off."""
    if request.param == "compiled":
        if not _jit.available():
            pytest.skip("numba is not installed")
        monkeypatch.setattr(_sim_kernels, "COMPILED_MIN_SAMPLES", 0)
    else:
        monkeypatch.setattr(_jit, "available", lambda: False)
    return request.param


KINDS = ("stable", "marginal", "light", "mimo", "mimo_marginal", "static")


def random_plant(kind: str, seed: int) -> Plant:
    """A random sampled plant: eigenvalues chosen by ``kind``, then a well-conditioned change of basis."""
    rng = np.random.default_rng(seed)
    nu = ny = 2 if kind.startswith("mimo") else 1
    if kind == "static":
        return Plant.from_ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[rng.standard_normal()]], dt=0.1)
    blocks = []
    if kind == "stable":
        blocks = [np.array([[rng.uniform(-0.9, 0.9)]]) for _ in range(rng.integers(1, 4))]
    elif kind in ("marginal", "mimo_marginal"):  # an integrator and an undamped oscillator
        th = rng.uniform(0.05, 0.5)
        blocks = [np.array([[1.0]]), np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]),
                  np.array([[rng.uniform(-0.5, 0.5)]])]
    elif kind == "light":  # a pole pair at radius 0.9995, and a triple real pole (clustered)
        th, rho = rng.uniform(0.01, 0.3), 0.9995
        blocks = [rho * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]),
                  np.array([[0.99, 1.0, 0.0], [0.0, 0.99, 1.0], [0.0, 0.0, 0.99]])]
    else:  # mimo
        blocks = [np.array([[rng.uniform(-0.9, 0.9)]]) for _ in range(3)]
        th = rng.uniform(0.1, 1.0)
        blocks.append(0.95 * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
    nx = sum(b.shape[0] for b in blocks)
    J = np.zeros((nx, nx))
    i = 0
    for b in blocks:
        J[i : i + b.shape[0], i : i + b.shape[0]] = b
        i += b.shape[0]
    Q, _ = np.linalg.qr(rng.standard_normal((nx, nx)))
    V = Q @ np.diag(rng.uniform(0.5, 2.0, nx))
    A = V @ J @ np.linalg.inv(V)
    B, C, D = rng.standard_normal((nx, nu)), rng.standard_normal((ny, nx)), rng.standard_normal((ny, nu))
    return Plant.from_ss(A, B, C, D, dt=0.01)


# ---------------------------------------------------------------------------- Plant.simulate
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 1])
def test_simulate_agrees_with_the_numpy_loop(kind, seed, mode):
    p = random_plant(kind, seed)
    rng = np.random.default_rng(100 + seed)
    n = 1500
    u = rng.standard_normal((n, p.nu))
    x0 = rng.standard_normal(p.nx)
    w = rng.standard_normal((n, p.nx))
    for args in ({}, {"x0": x0}, {"w": w}, {"x0": x0, "w": w}):
        res = p.simulate(u, **args)
        X_ref, y_ref = _sim_kernels.simulate_reference(p.A, p.B, p.C, p.D, u, args.get("x0", np.zeros(p.nx)),
                                                       args.get("w"))
        assert res.x.shape == (n + 1, p.nx) and res.y.shape == (n, p.ny)
        _assert_rel(res.y, y_ref)
        if p.nx:
            _assert_rel(res.x, X_ref)
        if mode == "fallback":  # the NumPy loop itself
            np.testing.assert_array_equal(res.y, y_ref)


def test_simulate_kernel_python_function_agrees_with_the_numpy_loop():
    """The kernel's own Python function (what numba compiles) on a short MIMO case with everything on."""
    p = random_plant("mimo", 3)
    rng = np.random.default_rng(3)
    u, x0, w = rng.standard_normal((40, 2)), rng.standard_normal(p.nx), rng.standard_normal((40, p.nx))
    X, y = _sim_kernels._simulate_kernel.py_func(p.A, p.B, p.C, p.D, u, x0, w, True)
    X_ref, y_ref = _sim_kernels.simulate_reference(p.A, p.B, p.C, p.D, u, x0, w)
    _assert_rel(X, X_ref)
    _assert_rel(y, y_ref)


def test_short_signals_take_the_numpy_loop(monkeypatch):
    """Below COMPILED_MIN_SAMPLES nothing is compiled (no numba import for a short simulation)."""
    p = random_plant("stable", 4)
    u = np.ones((_sim_kernels.COMPILED_MIN_SAMPLES - 1, 1))
    called = []
    monkeypatch.setattr(_sim_kernels, "_simulate_kernel", lambda *a: called.append(a))
    res = p.simulate(u)
    assert not called
    np.testing.assert_array_equal(res.y, _sim_kernels.simulate_reference(p.A, p.B, p.C, p.D, u, np.zeros(p.nx))[1])


# ---------------------------------------------------------------------------- G u, G^T e, response
def _dense_G(p: Plant, N: int, r: int) -> np.ndarray:
    """The lifted matrix from the NumPy Markov loop and the original fancy-indexing gather."""
    return _gather(_sim_kernels.markov_reference(p.A, p.B, p.C, p.D, N + r), N, r)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("delay", [0, 2])
def test_lifted_products_agree_with_the_dense_G(kind, delay, mode, monkeypatch):
    """apply, apply_adjoint and response on N = 300 by simulation against the dense G (relative degree
    raised by ``delay`` extra samples of pure delay, so that r = 0 .. 3 occur)."""
    p = random_plant(kind, 7 + delay)
    if delay:
        # z^-delay in front of the plant: d_1(i+1) = u(i), d_k(i+1) = d_(k-1)(i); the plant reads d_delay
        nd = delay * p.nu
        last = np.eye(p.nu, nd, nd - p.nu)  # picks d_delay out of the chain
        A = np.block([[p.A, p.B @ last], [np.zeros((nd, p.nx)), np.eye(nd, nd, -p.nu)]])
        B = np.vstack([np.zeros((p.nx, p.nu)), np.eye(nd, p.nu)])
        C = np.hstack([p.C, p.D @ last])
        p = Plant.from_ss(A, B, C, np.zeros((p.ny, p.nu)), dt=p.dt)
    N = 300
    monkeypatch.setattr(wl, "DENSE_LIMIT", 0)
    rng = np.random.default_rng(11)
    x0 = rng.standard_normal(p.nx)
    L = lift(p, N, x0=x0)
    r = L.r
    u, e, w = rng.standard_normal((N, p.nu)), rng.standard_normal((N, p.ny)), rng.standard_normal((N, p.nx))
    G = _dense_G(p, N, r)
    _assert_rel(vec(L.apply(u)), G @ vec(u))
    _assert_rel(vec(L.apply_adjoint(e)), G.T @ vec(e))
    # the free response C A^(i+r) x0 and the disturbance map by the NumPy loop on the padded trial
    pad = np.zeros((r, p.nu))
    _, y_free = _sim_kernels.simulate_reference(p.A, p.B, p.C, p.D, np.vstack([u, pad]), x0)
    _assert_rel(L.response(u), y_free[r:])
    _, y_w = _sim_kernels.simulate_reference(p.A, p.B, p.C, p.D, np.vstack([u, pad]), x0,
                                             np.vstack([w, np.zeros((r, p.nx))]))
    _assert_rel(L.response(u, w=w), y_w[r:])
    assert "G" not in L._cache and "Gw" not in L._cache
    # and the dense path of the same lifted system gives the same products
    monkeypatch.setattr(wl, "DENSE_LIMIT", 4000)
    monkeypatch.setattr(_sim_kernels, "COMPILED_MIN_SAMPLES", 10**9)
    D = lift(p, N, x0=x0)
    _assert_rel(D.apply(u), L.apply(u))
    _assert_rel(D.apply_adjoint(e), L.apply_adjoint(e))
    _assert_rel(D.response(u, w=w), L.response(u, w=w))
    assert "G" in D._cache


def test_adjoint_kernel_python_function_agrees_with_the_dense_G():
    """(with r the relative degree: the sweep counts on h_k = 0 for k < r, as the lifted G does)"""
    q = random_plant("mimo", 5)
    N = 30
    e = np.random.default_rng(5).standard_normal((N, q.ny))
    for p in (q, Plant.from_ss(q.A, q.B, q.C, dt=q.dt)):  # D != 0 (r = 0) and D = 0 (r = 1)
        r = p.relative_degree
        G = _gather(_sim_kernels.markov_reference(p.A, p.B, p.C, p.D, N + r), N, r)
        _assert_rel(vec(_sim_kernels._adjoint_kernel.py_func(p.A, p.B, p.C, p.D, e, r)), G.T @ vec(e))


def test_long_trials_use_the_simulation_without_building_G(monkeypatch):
    """Within DENSE_LIMIT but with the compiled loop available, one product does not build G (O(N^2))."""
    if not _jit.available():
        pytest.skip("numba is not installed")
    N = _sim_kernels.COMPILED_MIN_SAMPLES
    L = lift(random_plant("stable", 8), N)
    assert not L._use_dense()
    L.apply(np.ones((N, 1)))
    assert "G" not in L._cache
    _ = L.G
    assert L._use_dense()  # once built, G stays the path (the dense and the simulated products agree)


# ---------------------------------------------------------------------------- Markov parameters
@pytest.mark.parametrize("kind", KINDS)
def test_markov_agrees_with_the_numpy_loop(kind, mode):
    p = random_plant(kind, 9)
    n = 2000
    h = p.markov(n)
    ref = _sim_kernels.markov_reference(p.A, p.B, p.C, p.D, n)
    peak = np.max(np.abs(ref))
    ref[np.abs(ref) < 1e-150 * peak] = 0.0  # Plant.markov's flush
    _assert_rel(h, ref)


def test_markov_stops_early_and_flushes(mode):
    p = Plant.from_ss([[0.3, 0.1], [0.0, -0.2]], [[1.0], [0.5]], [[1.0, 1.0]], dt=1.0)
    h = p.markov(5000)[:, 0, 0]
    tiny = np.finfo(float).tiny
    assert not np.any((h != 0) & (np.abs(h) < tiny))
    assert np.all(h[700:] == 0.0) and np.all(h[1:50] != 0.0)


# ---------------------------------------------------------------------------- block_toeplitz
def _gather(h, N, shift, first=None):
    """The original construction: one fancy-indexing gather into an (N, N, p, q) block array."""
    p, q = h.shape[1:]
    k = np.arange(N)[:, None] - np.arange(N)[None, :] + shift
    keep = k >= (shift if first is None else first)
    blocks = np.where(keep[:, :, None, None], h[np.clip(k, 0, None)], 0.0)
    return blocks.transpose(0, 2, 1, 3).reshape(N * p, N * q)


@pytest.mark.parametrize(("p", "q"), [(1, 1), (2, 1), (1, 2), (3, 2)])
def test_block_toeplitz_equals_the_gather(p, q):
    rng = np.random.default_rng(p * 10 + q)
    for N in (1, 2, 5, 17):
        for shift in range(4):
            for first in (None, 0, 1, 2, 3, 6):
                for extra in (0, 3):
                    h = rng.standard_normal((N + shift + extra, p, q))
                    np.testing.assert_array_equal(wl.block_toeplitz(h, N, shift, first), _gather(h, N, shift, first))


def test_block_toeplitz_refuses_bad_input():
    h = np.ones((5, 1, 1))
    with pytest.raises(DimensionError, match="N \\+ shift = 6"):
        wl.block_toeplitz(h, 4, 2)
    with pytest.raises(DimensionError, match="shape"):
        wl.block_toeplitz(np.ones((5, 1)), 4, 0)
    with pytest.raises(ArgumentError, match="shift"):
        wl.block_toeplitz(h, 3, -1)
    with pytest.raises(ArgumentError, match="first"):
        wl.block_toeplitz(h, 3, 1, first=-1)


def test_read_only_inputs_share_the_compiled_signature(monkeypatch):
    """A plant's matrices are read-only and a caller's signal may be: the kernels see writeable copies,
    so numba compiles (and caches) one signature per kernel, not one per combination of flags."""
    if not _jit.available():
        pytest.skip("numba is not installed")
    monkeypatch.setattr(_sim_kernels, "COMPILED_MIN_SAMPLES", 0)
    p = random_plant("mimo", 12)
    u = np.random.default_rng(12).standard_normal((50, 2))
    frozen = u.copy()
    frozen.setflags(write=False)
    a, b = p.simulate(u), p.simulate(frozen)
    np.testing.assert_array_equal(a.y, b.y)
    assert len(_sim_kernels._simulate_kernel.compile().signatures) == 1
    assert not frozen.flags.writeable  # the caller's array is left as it was


def test_uncopied_signals_are_still_checked():
    """A float64 array is read without a copy; NaN and inf are still refused with the usual errors, and a
    finite signal whose sum overflows is accepted (the full check decides)."""
    from workbench.exceptions import NonFiniteError

    p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=1.0)
    for bad in (np.array([1.0, np.nan]), np.array([[np.inf], [0.0]]), np.array([np.inf, -np.inf])):
        assert _sim_kernels.finite_signal(bad, 1) is None
        with pytest.raises(NonFiniteError, match=r"\bu\b"):
            p.simulate(bad)
        with pytest.raises(NonFiniteError, match=r"\bu\b"):
            lift(p, bad.shape[0]).apply(bad)
    big = np.array([1e308, 1e308, 0.0])
    assert _sim_kernels.finite_signal(big, 1) is None
    np.testing.assert_array_equal(p.simulate(big).y[:, 0], [0.0, 1e308, 1.5e308])
    u = np.arange(6.0)
    assert _sim_kernels.finite_signal(u, 1).base is u  # a view, not a copy
    assert _sim_kernels.finite_signal(u, 2) is None and _sim_kernels.finite_signal(u.reshape(3, 2), 2, 4) is None
    assert _sim_kernels.finite_signal(u.astype(np.float32), 1) is None
