"""Least-squares identification of Wang and Chen, eqs. (31)-(35), and of lifted Markov parameters."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal

from workbench import Plant
from workbench.exceptions import DimensionError, WorkbenchError
from workbench.identification import (
    ChainEstimate,
    IdentificationError,
    estimate_chain,
    estimate_markov,
    estimate_output_map,
    first_order_filter,
)

EXAMPLE_1 = (np.array([3.0, 7.0]), np.array([10.0, -1.0]))          # Wang and Chen, example 1
EXAMPLE_2 = (np.array([1.0, 2.0, 3.0]), np.array([-21.0, -4.0, 1.0]))  # example 2


def chain_data(a, C, dt: float, T: float, x0):
    """Exact samples of the chain x_n' = x^T a + u under u = -k^T x + r(t), closed-loop poles -1, ..., -n.

    The closed loop is linear with a sum of sinusoids as input, so its solution is the free response
    (propagated by expm(A dt)) plus the sinusoidal steady state (frequency response): exact to rounding,
    independent of any ODE integrator.
    """
    n = a.size
    k = a + np.poly(-np.arange(1.0, n + 1))[1:][::-1]       # x_n' = x^T (a - k) + r
    A = np.diag(np.ones(n - 1), 1)
    A[-1] = a - k
    b = np.zeros(n)
    b[-1] = 1.0
    t = dt * np.arange(round(T / dt) + 1)
    tones = [(1.0, 1.3, 0.0), (0.5, 0.37, 1.1), (0.3, 3.1, 0.2)]  # r = sum amp sin(w t + phase)
    xp = np.zeros((t.size, n))
    for amp, w, ph in tones:
        g = np.linalg.solve(1j * w * np.eye(n) - A, b)
        xp += amp * np.imag(np.exp(1j * (w * t + ph))[:, None] * g[None, :])
    r = sum(amp * np.sin(w * t + ph) for amp, w, ph in tones)
    Phi = sla.expm(A * dt)
    xh = np.empty((t.size, n))
    xh[0] = np.asarray(x0, float) - xp[0]
    for i in range(t.size - 1):
        xh[i + 1] = Phi @ xh[i]
    x = xh + xp
    u = r - x @ k
    return t, x, u, x @ C


def rel_err(est, true):
    return float(np.max(np.abs(np.asarray(est) - true) / np.abs(true)))


# ------------------------------------------------------------------------------------------- the filter
def test_filter_is_lsim_with_linear_interpolation():
    t = np.linspace(0.0, 5.0, 501)
    v = np.column_stack([np.sin(3 * t) + t**2, np.exp(-t)])
    w = first_order_filter(t, v, 2.0)
    for j in range(2):
        _, ref, _ = scipy.signal.lsim(([1.0], [1.0, 2.0]), v[:, j], t)
        assert np.max(np.abs(w[:, j] - ref)) < 1e-12


def test_filter_exact_for_linear_data_on_a_nonuniform_grid():
    lam = 1.7
    t = np.sort(np.r_[0.0, 4.0, np.random.default_rng(3).uniform(0, 4, 200)])
    v = 1.0 + 2.0 * t                       # linear: the first-order hold is exact
    B = 2.0 / lam
    A0 = (1.0 - B) / lam
    exact = A0 + B * t - A0 * np.exp(-lam * t)
    assert np.max(np.abs(first_order_filter(t, v, lam) - exact)) < 1e-13


# ------------------------------------------------------------------------------------------- a (eqs. (31)-(34))
@pytest.mark.parametrize(("example", "dt", "x0"), [
    (EXAMPLE_1, 1e-3, [0.5, -0.3]),
    (EXAMPLE_2, 5e-4, [0.2, -0.1, 0.4]),
])
def test_chain_recovers_a_and_C(example, dt, x0):
    a, C = example
    t, x, u, y = chain_data(a, C, dt, 20.0, x0)
    est = estimate_chain(t, x, u, lam=2.0)
    assert isinstance(est, ChainEstimate)
    # x_n(0) != 0: the initial-condition term x_n(0) exp(-lam t) of the filtered equation is needed
    assert rel_err(est.a, a) < 1e-6          # measured 3.7e-8 (example 1), 1.4e-7 (example 2)
    np.testing.assert_array_equal(est.a, est.a_bar)
    assert est.condition < 10 and est.residual < 1e-6
    C_hat, res = estimate_output_map(x, y)
    assert C_hat.shape == C.shape and rel_err(C_hat, C) < 1e-10 and res < 1e-10


def test_chain_from_a_window_that_starts_in_motion():
    """t_0 != 0 and a state far from rest at t_0: the exp(-lam (t - t_0)) term carries the initial condition."""
    a, C = EXAMPLE_1
    t, x, u, _ = chain_data(a, C, 1e-3, 25.0, [2.0, 3.0])
    i0 = 5000 + int(np.argmax(np.abs(x[5000:10000, -1])))   # start between t = 5 and 10 where |x_n| is largest
    w = slice(i0, None)
    assert abs(x[i0, -1]) > 0.3
    assert rel_err(estimate_chain(t[w], x[w], u[w], lam=0.5).a, a) < 1e-6
    # the paper's eq. (33) without that term is wrong for this window: check that it matters here
    Fx = first_order_filter(t[w], x[w], 0.5)
    Z_paper = x[w][:, -1] - first_order_filter(t[w], u[w], 0.5)
    a_paper = np.linalg.lstsq(Fx, Z_paper, rcond=None)[0] - np.array([0.0, 0.5])
    assert rel_err(a_paper, a) > 1e-3


def test_memory_factor_combines_as_eq_31():
    a, C = EXAMPLE_1
    t, x, u, _ = chain_data(a, C, 1e-2, 10.0, [0.0, 0.0])
    fresh = estimate_chain(t, x, u, lam=1.0)
    a_prev = np.array([2.8, 6.8])
    est = estimate_chain(t, x, u, lam=1.0, a_prev=a_prev, memory=0.3)
    np.testing.assert_allclose(est.a_bar, fresh.a_bar, rtol=0, atol=0)
    np.testing.assert_allclose(est.a, 0.3 * a_prev + 0.7 * fresh.a_bar, rtol=1e-15, atol=1e-15)
    assert not np.allclose(est.a, est.a_bar)
    np.testing.assert_array_equal(estimate_chain(t, x, u, lam=1.0, a_prev=a_prev).a, fresh.a_bar)  # d = 0
    for bad in (1.0, -0.1, 1.5):
        with pytest.raises(DimensionError, match=r"\[0, 1\)"):
            estimate_chain(t, x, u, lam=1.0, a_prev=a_prev, memory=bad)
    with pytest.raises(DimensionError, match="a_prev"):
        estimate_chain(t, x, u, lam=1.0, memory=0.5)


def test_zero_input_and_zero_state_raise():
    t = np.linspace(0, 10, 1001)
    with pytest.raises(IdentificationError, match="condition number inf") as info:
        estimate_chain(t, np.zeros((t.size, 2)), np.zeros(t.size), lam=1.0)
    assert info.value.condition == np.inf
    assert isinstance(info.value, WorkbenchError) and isinstance(info.value, ValueError)
    with pytest.raises(IdentificationError, match="condition number"):
        estimate_output_map(np.zeros((t.size, 3)), np.zeros(t.size))


def test_collinear_regressor_raises_with_its_condition_number():
    t = np.linspace(0, 10, 1001)
    s = np.sin(t)
    with pytest.raises(IdentificationError, match="condition number") as info:
        estimate_chain(t, np.column_stack([s, 2 * s]), np.cos(t), lam=1.0)
    assert info.value.condition > 1e8
    with pytest.raises(IdentificationError, match="condition number"):
        estimate_output_map(np.column_stack([s, s + 1e-12 * t]), s)


def test_output_map_several_outputs():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((200, 3))
    C = rng.standard_normal((2, 3))
    C_hat, res = estimate_output_map(x, x @ C.T)
    assert C_hat.shape == (2, 3) and np.max(np.abs(C_hat - C)) < 1e-12 and res < 1e-12


# ------------------------------------------------------------------------------------------- Markov parameters
def random_stable_plant(seed: int, nx: int = 4, radius: float = 0.8) -> Plant:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((nx, nx))
    A *= radius / np.max(np.abs(np.linalg.eigvals(A)))
    return Plant.from_ss(A, rng.standard_normal((nx, 1)), rng.standard_normal((1, nx)), rng.standard_normal((1, 1)), dt=0.1)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_markov_exact_from_the_first_samples(seed):
    plant = random_stable_plant(seed)
    N, m = 200, 30
    rng = np.random.default_rng(100 + seed)
    u = np.r_[1.0, 0.3 * rng.standard_normal(N - 1)]            # dominated by u(0): well conditioned
    y = plant.simulate(u).y[:, 0]
    h = plant.markov(m)[:, 0, 0]
    est = estimate_markov(u, y, m)
    assert est.shape == (m,)
    assert np.max(np.abs(est - h)) < 1e-9 * np.max(np.abs(h))     # measured about 4e-16


def test_markov_fir_least_squares():
    rng = np.random.default_rng(7)
    h = rng.standard_normal(12)
    u = rng.standard_normal(300)                               # rich: well conditioned over 300 rows
    y = np.convolve(u, h)[:300]                                 # an FIR system, zero initial state
    est = estimate_markov(u[:, None], y[:, None], 12, fir=True)
    assert np.max(np.abs(est - h)) < 1e-12
    # an IIR plant is FIR to rounding once the tail 0.8^m has died out
    plant = random_stable_plant(5)
    y = plant.simulate(u).y[:, 0]
    est = estimate_markov(u, y, 160, fir=True)
    h = plant.markov(160)[:, 0, 0]
    assert np.max(np.abs(est - h)) < 1e-9 * np.max(np.abs(h))


def test_markov_rank_checks():
    # a random input over a long trial: the square Toeplitz system is hopelessly ill-conditioned
    u = np.random.default_rng(0).standard_normal(400)
    with pytest.raises(IdentificationError, match="ill-conditioned"):
        estimate_markov(u, np.convolve(u, 0.5 ** np.arange(400))[:400], 400)
    u = np.r_[0.0, np.ones(49)]                                # u(0) = 0: h_{m-1} does not appear in y(0..m-1)
    with pytest.raises(IdentificationError, match="condition number inf"):
        estimate_markov(u, np.ones(50), 10)
    with pytest.raises(IdentificationError, match="condition number"):
        estimate_markov(np.zeros(50), np.zeros(50), 10, fir=True)
    with pytest.raises(DimensionError, match="exceeds"):
        estimate_markov(np.ones(5), np.ones(5), 6)
