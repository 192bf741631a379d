"""Adaptive backstepping of Wang and Chen, eqs. (25)-(30), with the signs corrected (see the module docstring)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.exceptions import ArgumentTypeError, DimensionError, NonFiniteError, OutOfRangeError, WorkbenchError
from workbench.simulation.feedback import AdaptiveBackstepping, BacksteppingTrial, GainError

PLANTS = {2: (np.array([3.0, 7.0]), np.array([10.0, -1.0])),         # Wang and Chen, example 1
          3: (np.array([1.0, 2.0, 3.0]), np.array([-21.0, -4.0, 1.0]))}  # example 2


def reference(t: np.ndarray, n: int, a_hat: np.ndarray):
    """A trajectory of the model: x_d = (r, r', ..., r^(n-1)), u_d = r^(n) - a_hat^T x_d, r smooth."""
    D = np.array([0.7**k * np.sin(0.7 * t + k * np.pi / 2) + 0.5 * 1.3**k * np.cos(1.3 * t + k * np.pi / 2)
                  for k in range(n + 1)]).T
    x_d = D[:, :n]
    return x_d, D[:, n] - x_d @ a_hat


@pytest.mark.parametrize(("n", "sign"), [(2, 1.0), (3, 1.0), (2, -1.0)])
def test_regulation_to_zero_with_adaptation(n, sign):
    """x_d = 0, u_d = 0, a_hat = a, x0 != 0, theta0 != a: xt -> 0 and theta stays bounded.

    ``sign = -1`` (a = [-3, -7], a stable plant) catches the psi^T theta of eqs. (25) and (30) counted twice:
    that loop is x_n' = x^T (a - 2 theta) + ..., and V grows about fourfold from this start.
    """
    a, C = PLANTS[n]
    a = sign * a
    ctl = AdaptiveBackstepping(n, 2.0, 1.0)
    t = np.linspace(0.0, 15.0, 1501)
    x0 = np.linspace(1.0, -0.5, n)
    theta0 = a + 0.5
    res = ctl.simulate(a, C, a, np.zeros((t.size, n)), np.zeros(t.size), t, x0, theta0)
    assert isinstance(res, BacksteppingTrial)
    assert res.x.shape == (t.size, n) and res.u.shape == (t.size, 1) and res.y.shape == (t.size, 1)
    np.testing.assert_allclose(res.y[:, 0], res.x @ C, rtol=0, atol=1e-12)
    e = np.linalg.norm(res.tracking_error, axis=1)
    assert np.max(e[t >= 12.0]) < 1e-6 * e[0]     # measured at t = 12: about 1e-11 (n = 2), 2e-7 (n = 3)
    # V(t) <= V(0) bounds the estimate: |a - theta| <= sqrt(2 V(0) lambda_max(Gamma))
    bound = np.sqrt(2 * res.V[0] * np.max(np.linalg.eigvalsh(ctl.Gamma)))
    assert np.max(np.linalg.norm(res.theta - a, axis=1)) <= bound * (1 + 1e-9)
    assert np.all(np.diff(res.V) <= 1e-10 * res.V[0])
    assert res.V[-1] < 0.5 * res.V[0]


@pytest.mark.parametrize("n", [2, 3])
def test_lyapunov_non_increasing_along_a_tracking_trial(n):
    """a_hat != a, theta0 != a, x_d a model trajectory: dV/dt = -sum c_i z_i^2 <= 0 (the derivation's claim)."""
    a, C = PLANTS[n]
    a_hat = a - 0.2
    ctl = AdaptiveBackstepping(n, [2.0, 1.5, 2.5][:n], np.diag([2.0, 1.0, 3.0][:n]))
    t = np.arange(0.0, 20.0 + 1e-9, 0.01)
    x_d, u_d = reference(t, n, a_hat)
    res = ctl.simulate(a, C, a_hat, x_d, u_d, t, x_d[0] + 0.5, a_hat, substeps=4)
    dV = np.diff(res.V)
    assert np.all(dV <= 1e-9 * res.V[0])                        # measured max dV/V0 about -3e-12 (n = 2)
    # and V decreases by the dissipation: V(0) - V(T) = int sum c_i z_i^2 dt (trapezoid on the grid)
    dissipation = np.trapezoid(np.sum(ctl.c * res.z**2, axis=1), t)
    assert abs((res.V[0] - res.V[-1]) - dissipation) < 1e-3 * res.V[0]
    e = np.linalg.norm(res.tracking_error, axis=1)
    assert e[-1] < 5e-2 * e[0]     # measured 1.3e-4 (n = 2), 1.0e-2 (n = 3): theta0 != a slows the convergence
    assert np.all(np.isfinite(res.theta)) and np.max(np.abs(res.theta)) < 20


def test_alphas_n2_match_the_hand_derivation():
    c1, c2 = 1.3, 2.7
    ctl = AdaptiveBackstepping(2, [c1, c2], np.eye(2))
    f = ctl.alphas()
    rng = np.random.default_rng(0)
    for _ in range(5):
        xt, x, th = rng.standard_normal(2), rng.standard_normal(2), rng.standard_normal(2)
        z, alpha = (np.asarray(v).ravel() for v in f(xt, x, th))
        z2 = xt[1] + c1 * xt[0]
        np.testing.assert_allclose(z, [xt[0], z2], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(alpha, [-c1 * xt[0], -c2 * z2 - xt[0] - c1 * xt[1] - x @ th], rtol=1e-14, atol=1e-14)


def test_alphas_n3_match_the_hand_derivation():
    c1, c2, c3 = 1.1, 0.6, 2.0
    f = AdaptiveBackstepping(3, [c1, c2, c3], 1.0).alphas()
    rng = np.random.default_rng(1)
    xt, x, th = rng.standard_normal(3), rng.standard_normal(3), rng.standard_normal(3)
    z, alpha = (np.asarray(v).ravel() for v in f(xt, x, th))
    a1 = -c1 * xt[0]
    z2 = xt[1] - a1
    a2 = -c2 * z2 - xt[0] - c1 * xt[1]       # d a1/d xt1 = -c1
    z3 = xt[2] - a2
    # a2 = -(1 + c1 c2) xt1 - (c1 + c2) xt2  ->  sum_j d a2/d xt_j xt_{j+1}
    a3 = -c3 * z3 - z2 - x @ th - (1 + c1 * c2) * xt[1] - (c1 + c2) * xt[2]
    np.testing.assert_allclose(z, [xt[0], z2, z3], rtol=1e-13)
    np.testing.assert_allclose(alpha, [a1, a2, a3], rtol=1e-13)


def test_closed_loop_is_the_plant_with_eq_25():
    """u = u_d + a_hat^T x_d + alpha_n equals eq. (25) with u2 = alpha_n + psi^T theta (psi^T theta counted once)."""
    n = 3
    ctl = AdaptiveBackstepping(n, [1.0, 2.0, 3.0], np.diag([1.0, 2.0, 0.5]))
    rng = np.random.default_rng(2)
    x, th, xd, ah, a = (rng.standard_normal(n) for _ in range(5))
    ud = float(rng.standard_normal())
    x_dot, th_dot, u = (np.asarray(v).ravel() for v in ctl.closed_loop()(x, th, xd, ud, ah, a))
    z, alpha = (np.asarray(v).ravel() for v in ctl.alphas()(x - xd, x, th))
    u2 = alpha[-1] + x @ th
    u25 = ud + u2 - (x - xd) @ th - (th - ah) @ xd
    np.testing.assert_allclose(u, [u25], rtol=1e-13)
    np.testing.assert_allclose(x_dot, np.r_[x[1:], x @ a + u25], rtol=1e-13)
    np.testing.assert_allclose(th_dot, ctl.Gamma @ x * z[-1], rtol=1e-13)


def test_first_order_plant():
    a = np.array([1.5])
    ctl = AdaptiveBackstepping(1, 3.0, 2.0)
    t = np.linspace(0, 8, 801)
    res = ctl.simulate(a, [1.0], a, np.zeros((t.size, 1)), np.zeros(t.size), t, [1.0], [0.0])
    assert abs(res.tracking_error[-1, 0]) < 1e-6 and np.all(np.diff(res.V) <= 1e-12)


@pytest.mark.parametrize(("c", "Gamma", "error", "match"), [
    ([1.0, -1.0], 1.0, GainError, "positive"),
    ([1.0, 0.0], 1.0, GainError, "positive"),
    ([1.0, 2.0, 3.0], 1.0, DimensionError, "shape"),
    ([1.0, np.nan], 1.0, NonFiniteError, "finite"),
    (1.0, [[1.0, 0.5], [0.0, 1.0]], GainError, "symmetric"),
    (1.0, [[1.0, 2.0], [2.0, 1.0]], GainError, "positive definite"),
    (1.0, -1.0, GainError, "positive definite"),
    (1.0, np.eye(3), DimensionError, "Gamma"),
])
def test_bad_gains_raise(c, Gamma, error, match):
    with pytest.raises(error, match=match) as info:
        AdaptiveBackstepping(2, c, Gamma)
    assert isinstance(info.value, WorkbenchError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize(("n", "error"), [(0, OutOfRangeError), (-1, OutOfRangeError), (1.5, ArgumentTypeError),
                                          (True, ArgumentTypeError)])
def test_bad_order_raises(n, error):
    with pytest.raises(error, match="n must be a positive integer"):
        AdaptiveBackstepping(n, 1.0, 1.0)


def test_simulate_checks_its_arguments():
    ctl = AdaptiveBackstepping(2, 1.0, 1.0)
    t = np.linspace(0, 1, 11)
    ok = {"a_true": [3, 7], "C_true": [10, -1], "a_hat": [3, 7], "x_d": np.zeros((11, 2)), "u_d": np.zeros(11),
          "t": t, "x0": [1, 0], "theta0": [0, 0]}
    for key, bad in [("x_d", np.zeros((10, 2))), ("a_hat", [1, 2, 3]), ("t", t[::-1]), ("C_true", [1, 2, 3])]:
        with pytest.raises(DimensionError):
            ctl.simulate(**{**ok, key: bad})
