"""Unit tests of workbench.inversion: stable inversion (Chen and Paden 1996) as in Wang and Chen,
section 3.1, eqs. (6)-(17), continuous and sampled.

The reproduction check simulates the plant with the stable-inverse input from the returned initial
state. Both examples of Wang and Chen are open-loop unstable (poles 7.41 and 3.63): an open-loop
simulation over the whole trial amplifies rounding by about exp(7.4 * 42) = 1e135, so the whole
trial is simulated with a stabilising state feedback around the desired trajectory,
u = u_d + K (x_d - x) (the set-up of the paper's Step 2; it changes nothing when (x_d, u_d) solve
the plant equations and passes any error in u_d on through a gain of order one), and the plant
alone over half-second windows restarted from x_d (exp(7.4 * 0.5) = 40 amplifies the ~h^2 error of the
first-order hold of the check itself; over 1 s windows it reaches 7e-7 at h = 1 ms).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp
from scipy.signal import place_poles

from workbench import DimensionError, InaccurateSolutionWarning, Plant, TimeDomainError, WorkbenchError, lift
from workbench.inversion import InversionError, StableInverseResult, stable_inverse, stable_inverse_discrete

PI = math.pi


# ---------------------------------------------------------------------------- the examples
def _cosines(const: float, terms: list[tuple[float, float]]):
    """y(t) = const + sum a cos(w t) and its first derivative, as y_d(t, k)."""

    def y_d(t, k):
        t = np.asarray(t, dtype=float)
        if k == 0:
            return const + sum(a * np.cos(w * t) for a, w in terms)
        if k == 1:
            return sum(-a * w * np.sin(w * t) for a, w in terms)
        raise ValueError(k)

    return y_d


# Example 1: the printed 4-digit coefficients are 44/(3 pi), 4/(3 pi), 40/(3 pi), pi/2 and pi/20
EX1_PRINTED = (4.6685, [(-0.4244, 1.5708), (-4.2441, 0.1571)])
EX1 = (44 / (3 * PI), [(-4 / (3 * PI), PI / 2), (-40 / (3 * PI), PI / 20)])
# Example 2: printed -0.2759 - 0.0424 cos(1.5708 t) - 0.2122 cos(0.3142 t) - 0.1061 cos(0.6283 t) is -0.64 at
# t = 0; y_d(0) = 0 needs + on the last two cosines (0.2759 = -0.0424 + 0.2122 + 0.1061): 13/(15 pi), ...
EX2_PRINTED = (-0.2759, [(-0.0424, 1.5708), (-0.2122, 0.3142), (-0.1061, 0.6283)])
EX2 = (-13 / (15 * PI), [(-2 / (15 * PI), PI / 2), (10 / (15 * PI), PI / 10), (5 / (15 * PI), PI / 5)])


def _example1() -> Plant:
    return Plant.from_ss([[0, 1], [3, 7]], [[0], [1]], [[10, -1]], name="Wang-Chen 1")


def _example2() -> Plant:
    return Plant.from_ss([[0, 1, 0], [0, 0, 1], [1, 2, 3]], [[0], [0], [1]], [[-21, -4, 1]], name="Wang-Chen 2")


# ---------------------------------------------------------------------------- simulation checks
def _foh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold step: x(k+1) = Phi x(k) + G0 v(k) + G1 (v(k+1) - v(k))."""
    n, m = B.shape
    Z = np.zeros((n + 2 * m, n + 2 * m))
    Z[:n, :n], Z[:n, n : n + m], Z[n : n + m, n + m :] = A, B, np.eye(m)
    E = sla.expm(Z * h)
    return E[:n, :n], E[:n, n : n + m], E[:n, n + m :] / h


def _closed_loop_error(plant: Plant, res: StableInverseResult) -> float:
    """sup |y - y_d| / sup |y_d| on the extended grid, simulated (Plant.simulate, first-order hold)
    from x(-pre) = res.x[0] with u = res.u + K (res.x - x), K placing the plant's poles mirrored
    into the left half-plane."""
    h = res.t[1] - res.t[0]
    p = plant.poles()
    K = place_poles(plant.A, plant.B, -np.abs(p.real) + 1j * p.imag).gain_matrix
    Phi, G0, G1 = _foh(plant.A - plant.B @ K, plant.B, h)
    v = res.u[:, None] + res.x @ K.T
    w = np.vstack([np.diff(v, axis=0) @ G1.T, np.zeros((1, plant.nx))])
    sim = Plant.from_ss(Phi, G0, plant.C - plant.D @ K, plant.D, dt=h).simulate(v, x0=res.x[0], w=w)
    return float(np.max(np.abs(sim.y[:, 0] - res.y)) / np.max(np.abs(res.y)))


def _open_loop_error(plant: Plant, res: StableInverseResult, window: float = 0.5) -> float:
    """The plant alone (first-order hold of res.u) over windows of `window` s, each started from x_d."""
    h = res.t[1] - res.t[0]
    L = int(round(window / h))
    starts = np.arange(0, res.t.size - L, L)
    Phi, G0, G1 = _foh(plant.A, plant.B, h)
    X = res.x[starts].copy()
    err = 0.0
    for k in range(L + 1):
        i = starts + k
        y = X @ plant.C[0] + plant.D[0, 0] * res.u[i]
        err = max(err, float(np.max(np.abs(y - res.y[i]))))
        if k < L:
            X = X @ Phi.T + res.u[i, None] @ G0.T + (res.u[i + 1] - res.u[i])[:, None] @ G1.T
    return err / float(np.max(np.abs(res.y)))


def _tail_size(res: StableInverseResult, k: int) -> float:
    """|u|, |x| at sample k relative to their peaks."""
    return max(abs(res.u[k]) / np.max(np.abs(res.u)), np.max(np.abs(res.x[k])) / np.max(np.abs(res.x)))


# ---------------------------------------------------------------------------- example 1
def test_example1_desired_output_vanishes_with_its_derivative_at_0_and_40():
    const, terms = EX1
    for (a, w), (ap, wp) in zip(terms, EX1_PRINTED[1], strict=True):
        assert abs(a - ap) < 6e-5 and abs(w - wp) < 6e-5
    assert abs(const - EX1_PRINTED[0]) < 6e-5
    y_d = _cosines(*EX1)
    for k in (0, 1):
        assert np.max(np.abs(y_d(np.array([0.0, 40.0]), k))) < 1e-13
    # with the 4-digit coefficients y_d'(40) is 6e-4: the inverse then has a jump at T, and says so
    t = np.linspace(0, 40, 4001)
    assert abs(_cosines(*EX1_PRINTED)(40.0, 1)) > 1e-4
    with pytest.warns(InaccurateSolutionWarning, match=r"y_d\^\(1\)"):
        stable_inverse(_example1(), _cosines(*EX1_PRINTED), t)


def test_example1_stable_inverse_reproduces_y_d_with_pre_actuation():
    plant = _example1()
    np.testing.assert_allclose(np.sort(plant.poles().real), [-0.4051, 7.4051], atol=1e-4)
    t = np.linspace(0, 40, 40001)  # 1 ms
    res = stable_inverse(plant, _cosines(*EX1), t)
    assert (res.n_stable, res.n_unstable, res.causal, res.r) == (0, 1, False, 1)
    # the zero at +10 is unstable for the inverse: pre-actuation of ln(1e10)/10 s, no post-actuation
    assert res.pre == pytest.approx(math.log(1e10) / 10, abs=2e-3) and res.post == 0.0
    assert res.t[0] == pytest.approx(-res.pre) and res.t[-1] == pytest.approx(40.0)
    assert res.x.shape == (res.t.size, 2) and res.u.shape == res.y.shape == res.t.shape
    before = res.t < 0
    assert np.max(np.abs(res.u[before])) > 5e-3 * np.max(np.abs(res.u))  # non-zero before t = 0
    assert np.max(np.abs(res.u)) < 5.0 and _tail_size(res, 0) < 1e-10  # bounded, negligible tail
    np.testing.assert_array_equal(res.y[before], 0.0)
    # the check: simulating the plant from x(-pre) with u reproduces y_d
    assert _closed_loop_error(plant, res) < 1e-6
    assert _open_loop_error(plant, res) < 1e-6
    # and it fails without the pre-actuation (the plant at rest at t = 0, u cut to t >= 0)
    cut = StableInverseResult(t=res.t, u=np.where(before, 0.0, res.u), x=np.where(before[:, None], 0.0, res.x),
                              y=res.y, pre=res.pre, post=0.0, n_stable=0, n_unstable=1, causal=False, r=1)
    assert _closed_loop_error(plant, cut) > 1e-3


def test_example1_sampled_y_d_and_derivative_arrays():
    plant, y_d = _example1(), _cosines(*EX1)
    t = np.linspace(0, 40, 4001)
    ref = stable_inverse(plant, y_d, t)
    both = stable_inverse(plant, np.column_stack([y_d(t, 0), y_d(t, 1)]), t)
    np.testing.assert_array_equal(both.u, ref.u)
    spline = stable_inverse(plant, y_d(t, 0), t)  # y alone: derivative from a quintic spline
    np.testing.assert_allclose(spline.u, ref.u, rtol=0, atol=1e-7 * np.max(np.abs(ref.u)))


# ---------------------------------------------------------------------------- example 2
def test_example2_stable_inverse_reproduces_y_d_with_pre_and_post_actuation():
    plant = _example2()
    z = plant.zeros().invariant
    np.testing.assert_allclose(np.sort(z.real), [-3, 7], atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(plant.poles()), [-0.3137 - 0.4211j, -0.3137 + 0.4211j, 3.6274], atol=1e-4)
    y_d = _cosines(*EX2)
    assert abs(_cosines(*EX2_PRINTED)(0.0, 0) + 0.6366) < 1e-4  # as printed, y_d(0) = -0.64
    for k in (0, 1):
        assert np.max(np.abs(y_d(np.array([0.0, 20.0]), k))) < 1e-13
    t = np.linspace(0, 20, 20001)
    res = stable_inverse(plant, y_d, t)
    assert (res.n_stable, res.n_unstable, res.causal) == (1, 1, False)
    assert res.pre == pytest.approx(math.log(1e10) / 7, abs=2e-3)
    assert res.post == pytest.approx(math.log(1e10) / 3, abs=2e-3)
    assert np.max(np.abs(res.u[res.t < 0])) > 1e-2 * np.max(np.abs(res.u))
    assert np.max(np.abs(res.u[res.t > 20])) > 1e-2 * np.max(np.abs(res.u))  # post-actuation
    assert _tail_size(res, 0) < 1e-10 and _tail_size(res, -1) < 1e-10
    assert _closed_loop_error(plant, res) < 1e-6
    assert _open_loop_error(plant, res) < 1e-6
    with pytest.warns(InaccurateSolutionWarning, match=r"y_d\^\(0\) is -0.637"):
        stable_inverse(plant, _cosines(*EX2_PRINTED), t[::10])


# ---------------------------------------------------------------------------- minimum phase
def _bump(T: float, m: int):
    """y = (t (T - t))^m / (T/2)^(2m): its derivatives up to m - 1 vanish at 0 and T."""
    poly = np.polynomial.Polynomial([0, T, -1]) ** m / (T / 2) ** (2 * m)
    return lambda t, k: poly.deriv(k)(np.asarray(t, dtype=float)) if k else poly(np.asarray(t, dtype=float))


def test_minimum_phase_inverse_is_causal_and_equals_the_classical_inverse():
    # (s + 2) / ((s - 1)(s^2 + s + 4)): unstable, minimum phase, relative degree 2
    plant = Plant.from_tf([1, 2], np.polymul([1, -1], [1, 1, 4]))
    T = 10.0
    y_d = _bump(T, 3)
    t = np.linspace(0, T, 1001)
    res = stable_inverse(plant, y_d, t)
    assert (res.n_stable, res.n_unstable, res.causal, res.r, res.pre) == (1, 0, True, 2, 0.0)
    assert res.t[0] == 0.0 and res.post == pytest.approx(math.log(1e10) / 2, abs=0.011)
    # classical inversion: eqs. (8), (9) integrated forward from x(0) = 0
    A, B, C = plant.A, plant.B, plant.C
    hr = (C @ A @ B).item()
    CA2 = C @ A @ A
    Abar, Bbar, Cbar, Dbar = A - B @ CA2 / hr, B[:, 0] / hr, -CA2[0] / hr, 1 / hr
    ydd = lambda s: y_d(s, 2) if s <= T else 0.0  # noqa: E731
    sol = solve_ivp(lambda s, x: Abar @ x + Bbar * ydd(s), (0, res.t[-1]), np.zeros(3), method="DOP853",
                    t_eval=res.t, rtol=1e-12, atol=1e-14, max_step=0.05)
    x_cl = sol.y.T
    u_cl = x_cl @ Cbar + Dbar * np.array([ydd(s) for s in res.t])
    np.testing.assert_allclose(res.u, u_cl, rtol=0, atol=1e-8 * np.max(np.abs(u_cl)))
    np.testing.assert_allclose(res.x, x_cl, rtol=0, atol=1e-8 * np.max(np.abs(x_cl)))
    assert _closed_loop_error(plant, res) < 1e-5  # 10 ms grid: the hold of the check costs ~h^2
    padded = stable_inverse(plant, y_d, t, pre=1.0)
    assert padded.t[0] == pytest.approx(-1.0)
    np.testing.assert_array_equal(padded.u[padded.t < 0], 0.0)
    np.testing.assert_array_equal(padded.u[padded.t >= 0], res.u)


def test_biproper_plant_relative_degree_zero():
    # (s - 2) / (s + 1): D = 1, the zero at +2 needs pre-actuation; stable, so simulate open loop
    plant = Plant.from_tf([1, -2], [1, 1])
    t = np.linspace(0, 5, 5001)
    res = stable_inverse(plant, _bump(5.0, 2), t)
    assert (res.r, res.n_unstable, res.n_stable) == (0, 1, 0)
    assert res.pre == pytest.approx(math.log(1e10) / 2, abs=2e-3)
    Phi, G0, G1 = _foh(plant.A, plant.B, t[1] - t[0])
    w = np.vstack([np.diff(res.u)[:, None] @ G1.T, np.zeros((1, 1))])
    sim = Plant.from_ss(Phi, G0, plant.C, plant.D, dt=t[1] - t[0]).simulate(res.u, x0=res.x[0], w=w)
    assert np.max(np.abs(sim.y[:, 0] - res.y)) < 1e-6 * np.max(np.abs(res.y))


# ---------------------------------------------------------------------------- errors and options
def test_zero_on_the_imaginary_axis_raises_naming_it():
    plant = Plant.from_tf([1, 0, 1], np.poly([-1, -1, -1]))  # (s^2 + 1) / (s + 1)^3
    t = np.linspace(0, 1, 11)
    with pytest.raises(InversionError, match=r"imaginary axis.*s = .*[+-]1j") as info:
        stable_inverse(plant, _bump(1.0, 3), t)
    assert isinstance(info.value, WorkbenchError) and isinstance(info.value, ValueError)
    near = Plant.from_tf([1, 1e-11], [1, 1])  # zero at -1e-11: within 1e-9 of the axis
    with pytest.raises(InversionError, match="-1e-11"):
        stable_inverse(near, _bump(1.0, 1), t)
    on_circle = Plant.from_tf([1, 1], [1, 0, 0.25], dt=0.1)  # zero at z = -1
    with pytest.raises(InversionError, match="unit circle"):
        stable_inverse_discrete(on_circle, np.ones(5))


def test_wrong_kind_of_plant_or_signal_raises():
    t = np.linspace(0, 1, 11)
    with pytest.raises(TimeDomainError):
        stable_inverse(_example1().discretize(0.1), _bump(1.0, 2), t)
    with pytest.raises(TimeDomainError):
        stable_inverse_discrete(_example1(), np.ones(5))
    two_out = Plant.from_ss(_example1().A, _example1().B, np.eye(2))
    with pytest.raises(DimensionError, match="SISO"):
        stable_inverse(two_out, _bump(1.0, 2), t)
    with pytest.raises(DimensionError, match="uniform"):
        stable_inverse(_example1(), _bump(1.0, 2), t ** 2)
    with pytest.raises(DimensionError, match=r"shape \(11, 2\)"):
        stable_inverse(_example1(), np.zeros((11, 3)), t)


def test_explicit_tails_and_a_short_pre_actuation_warns():
    plant, t = _example1(), np.linspace(0, 40, 4001)
    res = stable_inverse(plant, _cosines(*EX1), t, pre=3.0, post=0.5)
    assert res.pre == pytest.approx(3.0) and res.post == pytest.approx(0.5)
    assert res.t.size == 4001 + 300 + 50 and np.all(res.u[res.t > 40] == 0.0)
    with pytest.warns(InaccurateSolutionWarning, match="pre-actuation"):
        stable_inverse(plant, _cosines(*EX1), t, pre=1.0)


# ---------------------------------------------------------------------------- sampled plants
def test_sampled_example1_reproduces_the_samples_and_matches_the_lifted_inverse():
    dt = 0.01
    pd = _example1().discretize(dt)  # zero at exp(10 dt) = 1.105, outside the unit circle
    N = 4000
    y = _cosines(*EX1)((np.arange(N) + 1) * dt, 0)  # y[i] = y_d((i + r) dt), r = 1
    res = stable_inverse_discrete(pd, y)
    assert (res.r, res.n_stable, res.n_unstable, res.causal) == (1, 0, 1, False)
    assert res.pre == pytest.approx(math.ceil(math.log(1e10) / math.log(1.1051958)) * dt)
    np.testing.assert_allclose(res.t, np.arange(-round(res.pre / dt), N + round(res.post / dt)) * dt)
    assert _tail_size(res, 0) < 1e-10
    # the model equations hold sample by sample, and the output paired with u(i) is y(i + 1)
    step = res.x[1:] - (res.x[:-1] @ pd.A.T + res.u[:-1, None] @ pd.B.T)
    assert np.max(np.abs(step)) < 1e-12 * np.max(np.abs(res.x))
    np.testing.assert_allclose(res.x[1:] @ pd.C[0], res.y[:-1], rtol=0, atol=1e-12 * np.max(np.abs(y)))
    # simulated from x[0] (stabilised around x_d, the sampled pole 1.077 amplifies rounding by 1e136)
    p = pd.poles()
    K = place_poles(pd.A, pd.B, np.minimum(np.abs(p), 1 / np.abs(p))).gain_matrix
    v = res.u[:, None] + res.x @ K.T
    y_cl = lift(Plant.from_ss(pd.A - pd.B @ K, pd.B, pd.C, dt=dt), res.t.size, x0=res.x[0]).response(v)[:, 0]
    assert np.max(np.abs(y_cl - res.y)) < 1e-9 * np.max(np.abs(y))
    # on a short trial, the lifted exact inverse from the same initial state is the same input
    ys = np.sin(PI * np.arange(50) / 49) ** 2
    short = stable_inverse_discrete(pd, ys)
    i0 = round(short.pre / dt)
    trial = lift(pd, 50, x0=short.x[i0])
    assert np.linalg.cond(trial.G) < 1e3
    u_lifted = np.linalg.solve(trial.G, ys - trial.d)
    np.testing.assert_allclose(short.u[i0 : i0 + 50], u_lifted, rtol=0, atol=1e-9 * np.max(np.abs(u_lifted)))
    # from rest, the lifted inverse is causal and grows like 1.105^i; the stable inverse stays bounded
    u_rest = np.linalg.solve(lift(pd, 50).G, ys)
    assert np.max(np.abs(u_rest)) > 10 * np.max(np.abs(short.u))


def test_sampled_sampling_zeros_lifted_G_over_the_extended_grid():
    # 1/(s+1)^3 sampled at 0.1 s: r = 1 and two sampling zeros, -3.46 (outside) and -0.25 (inside)
    pd = Plant.from_tf([1], np.poly([-1, -1, -1])).discretize(0.1)
    z = pd.zeros().invariant
    assert np.sum(np.abs(z) > 1) == 1 and np.sum(np.abs(z) < 1) == 1 and np.all(z.real < 0)
    y = np.sin(PI * np.arange(60) / 59) ** 2
    res = stable_inverse_discrete(pd, y)
    assert (res.r, res.n_stable, res.n_unstable) == (1, 1, 1) and res.pre > 0 and res.post > 0.1
    assert _tail_size(res, 0) < 1e-10 and _tail_size(res, -1) < 1e-10
    assert np.all(np.abs(np.diff(np.sign(res.u[: round(res.pre / 0.1)]))) > 0)  # alternating pre-actuation
    trial = lift(pd, res.t.size, x0=res.x[0])
    np.testing.assert_allclose(trial.G @ res.u + trial.d, res.y, rtol=0, atol=1e-9 * np.max(np.abs(y)))
    i0 = round(res.pre / 0.1)
    np.testing.assert_array_equal(res.y[i0 : i0 + 60], y)
    # sampled, any sequence is exactly invertible: one that does not vanish at the ends
    y_any = np.random.default_rng(0).standard_normal(40)
    res_any = stable_inverse_discrete(pd, y_any)
    trial = lift(pd, res_any.t.size, x0=res_any.x[0])
    np.testing.assert_allclose(trial.G @ res_any.u + trial.d, res_any.y, rtol=0, atol=1e-9 * np.max(np.abs(y_any)))
    # a second-order sampled plant (D = 0, C B = 0): relative degree 2
    p2 = Plant.from_ss([[0.9, 0.1], [0, 0.8]], [[0], [1]], [[1, 0]], dt=1.0)
    res2 = stable_inverse_discrete(p2, y)
    assert res2.r == 2 and res2.causal
    trial2 = lift(p2, res2.t.size, x0=res2.x[0])
    np.testing.assert_allclose(trial2.G @ res2.u + trial2.d, res2.y, rtol=0, atol=1e-12)
