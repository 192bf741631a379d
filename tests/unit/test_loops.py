"""Unit tests of workbench.loops (ClosedLoop, PID) and of python-control objects at every entry point.

The references are independent of the loop's own state-space algebra: python-control's
``feedback`` and ``c2d`` (its own interconnection and scipy's samplers), its ``forced_response``
simulations (Markov parameters read off unit pulses), the closed forms of the PID and of Tustin's
map, and a numpy brute force over a dense frequency grid.
"""

from __future__ import annotations

import pickle

import control as ct
import numpy as np
import pytest

from workbench import (
    PID,
    ClosedLoop,
    LearningFilter,
    Plant,
    PType,
    as_plant,
    learning_criterion,
    lift,
    lifted_criteria,
    run_trials,
)
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    ChoiceError,
    DimensionError,
    ImproperError,
    NonFiniteError,
    OutOfRangeError,
    TimeDomainError,
    UnstableSystemError,
)
from workbench.stability import criterion_response

T = 0.05  # s
N = 60  # samples per trial

# a lightly damped plant with a zero and a third pole, relative degree 2
NUM_P = [0.5, 1.0]
DEN_P = list(np.polymul([1.0, 0.6, 1.0], [0.2, 1.0]))
PID_GAINS = dict(kp=1.5, ki=0.4, kd=0.3, tf=0.05)


def _plant() -> Plant:
    return Plant.from_tf(NUM_P, DEN_P, name="servo")


def _pulse_markov(sys, n: int) -> np.ndarray:
    """Markov parameters ``(n, ny, nu)`` of a discrete python-control system, read off unit pulses."""
    t = np.arange(n) * sys.dt
    h = np.empty((n, sys.noutputs, sys.ninputs))
    for j in range(sys.ninputs):
        U = np.zeros((sys.ninputs, n))
        U[j, 0] = 1.0
        y = np.asarray(ct.forced_response(sys, T=t, U=U).outputs).reshape(sys.noutputs, n)
        h[:, :, j] = y.T
    return h


def _relative_degree(h: np.ndarray) -> int:
    scale = np.max(np.abs(h))
    return int(np.flatnonzero(np.max(np.abs(h), axis=(1, 2)) > 1e-12 * scale)[0])


def _toeplitz(h: np.ndarray, N: int, r: int) -> np.ndarray:
    """The lifted matrix written out block by block (no shared code with lifted.block_toeplitz)."""
    ny, nu = h.shape[1:]
    G = np.zeros((N * ny, N * nu))
    for i in range(N):
        for j in range(i + 1):
            G[i * ny : (i + 1) * ny, j * nu : (j + 1) * nu] = h[i - j + r]
    return G


def _assert_rel(a, b, tol):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.max(np.abs(b)), 1e-300)
    assert np.max(np.abs(a - b)) <= tol * scale, np.max(np.abs(a - b)) / scale


def _reference_loop(P: Plant, K: Plant, learn_at: str, how: str):
    """The sampled loop by python-control: ``feedback`` of the parts, sampled by ``c2d``."""
    Pc, Kc = P.to_control(), K.to_control()
    if how == "zoh":  # close in continuous time, sample the loop
        loop = ct.feedback(Pc, Kc) if learn_at == "input" else ct.feedback(Pc * Kc, np.eye(P.ny))
        return ct.c2d(loop, T, "zoh")
    Pd = ct.c2d(Pc, T, "zoh")
    Kd = ct.c2d(Kc, T, "tustin") if how == "tustin" else Kc  # "discrete": K is already sampled
    return ct.feedback(Pd, Kd) if learn_at == "input" else ct.feedback(Pd * Kd, np.eye(P.ny))


def _mimo_parts() -> tuple[Plant, Plant]:
    """A coupled 2x2 plant and a 2x2 PI controller (both continuous)."""
    A = np.array([[-1.0, 0.3, 0.0], [0.0, -2.0, 0.5], [0.2, 0.0, -3.0]])
    B = np.array([[1.0, 0.0], [0.5, 1.0], [0.0, 2.0]])
    C = np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 1.0]])
    P = Plant.from_ss(A, B, C, name="mimo")
    K = Plant.from_ss(np.zeros((2, 2)), np.eye(2), 0.5 * np.eye(2), [[1.0, 0.2], [0.0, 0.5]], name="pi2")
    return P, K


# ----------------------------------------------------------------------------- lifted vs python-control
CASES = [
    (learn_at, how) for learn_at in ("input", "reference") for how in ("zoh", "tustin", "discrete")
]


def _loop(P, K, learn_at, how):
    if how == "discrete":
        return ClosedLoop(P, K.discretize(T, "tustin"), learn_at=learn_at)
    return ClosedLoop(P, K, learn_at=learn_at, method=how, dt=T)


class TestAgainstControl:
    @pytest.mark.parametrize(("learn_at", "how"), CASES)
    def test_siso_lifted_G_equals_feedback_c2d(self, learn_at, how):
        P, K = _plant(), PID(**PID_GAINS)
        K_ref = K.discretize(T, "tustin") if how == "discrete" else K
        loop = _loop(P, K, learn_at, how)
        ref = _reference_loop(P, K_ref, learn_at, "zoh" if how == "zoh" else "tustin" if how == "tustin" else "d")
        h = _pulse_markov(ref, N + 3)
        r = _relative_degree(h)
        lifted = lift(loop, N)
        assert lifted.r == r == loop.relative_degree == 1  # ZOH turns the relative degree 2 into 1
        _assert_rel(lifted.G, _toeplitz(h, N, r), 1e-10)
        _assert_rel(loop.markov(N + 3), h, 1e-10)
        assert loop.is_discrete and loop.dt == T and loop.is_stable()

    @pytest.mark.parametrize(("learn_at", "how"), CASES)
    def test_mimo_lifted_G_equals_feedback_c2d(self, learn_at, how):
        P, K = _mimo_parts()
        K_ref = K.discretize(T, "tustin") if how == "discrete" else K
        loop = _loop(P, K, learn_at, how)
        ref = _reference_loop(P, K_ref, learn_at, "zoh" if how == "zoh" else "tustin" if how == "tustin" else "d")
        h = _pulse_markov(ref, N + 2)
        r = _relative_degree(h)
        assert (loop.nu, loop.ny) == (2, 2)
        _assert_rel(lift(loop, N).G, _toeplitz(h, N, r), 1e-10)
        assert loop.relative_degree == r

    @pytest.mark.parametrize("learn_at", ["input", "reference"])
    def test_continuous_loop_equals_feedback(self, learn_at):
        P, K = _plant(), PID(**PID_GAINS)
        loop = ClosedLoop(P, K, learn_at=learn_at)
        Pc, Kc = P.to_control(), K.to_control()
        ref = ct.feedback(Pc, Kc) if learn_at == "input" else ct.feedback(Pc * Kc, 1)
        w = np.logspace(-2, 3, 61)
        g = np.asarray(ct.frequency_response(ref, w).complex).reshape(-1)
        _assert_rel(loop.frequency_response(w)[:, 0, 0], g, 1e-10)
        # closed forms of the two sites from the parts' responses
        Gp, Cw = P.frequency_response(w)[:, 0, 0], K.frequency_response(w)[:, 0, 0]
        closed = Gp / (1 + Gp * Cw) if learn_at == "input" else Gp * Cw / (1 + Gp * Cw)
        _assert_rel(loop.frequency_response(w)[:, 0, 0], closed, 1e-10)
        # G/(1+GC) keeps the plant's relative degree 2; G C/(1+GC) with a proper PID too
        assert not loop.is_discrete and loop.relative_degree == P.relative_degree == 2
        np.testing.assert_allclose(np.sort_complex(loop.poles()), np.sort_complex(ct.poles(ref)), rtol=1e-9)

    def test_discretize_equals_dt_argument_and_keeps_the_parts(self):
        P, K = _plant(), PID(**PID_GAINS)
        for method in ("zoh", "tustin"):
            cont = ClosedLoop(P, K, learn_at="reference", method=method, name="l")
            d = cont.discretize(T)
            assert isinstance(d, ClosedLoop) and d.allclose(ClosedLoop(P, K, "reference", method, "l", dt=T))
            assert d.plant is P and d.controller is K and d.learn_at == "reference" and d.method == method
        # the two samplings differ (ZOH of the loop vs Tustin controller), by O(T) at most
        hz = ClosedLoop(P, K, method="zoh", dt=T).markov(40)
        ht = ClosedLoop(P, K, method="tustin", dt=T).markov(40)
        assert 1e-6 < np.max(np.abs(hz - ht)) / np.max(np.abs(hz)) < 0.2

    def test_algebraic_loop_is_solved_exactly(self):
        # plant and controller both with feedthrough: (I + Dc Dp) u = ... solved, as feedback does
        P = Plant.from_tf([1.0, 3.0], [1.0, 1.0], name="lead")  # D = 1
        K = PID(kp=0.8, ki=0.5)  # D = 0.8
        for learn_at in ("input", "reference"):
            loop = ClosedLoop(P, K, learn_at=learn_at, dt=T, method="tustin")
            ref = _reference_loop(P, K, learn_at, "tustin")
            _assert_rel(loop.markov(30), _pulse_markov(ref, 30), 1e-10)
            assert loop.relative_degree == 0

    def test_ill_posed_loop_is_refused(self):
        P = Plant.from_ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], name="gain")
        with pytest.raises(ArgumentError, match=r"ill-posed.*D_plant = \[\[1\.0\]\].*D_controller = \[\[-1\.0\]\]"):
            ClosedLoop(P, PID(-1.0))


# ----------------------------------------------------------------------------- simulation
class TestSimulation:
    @pytest.mark.parametrize(("learn_at", "how"), CASES)
    def test_response_equals_forced_response(self, learn_at, how):
        P, K = _plant(), PID(**PID_GAINS)
        K_ref = K.discretize(T, "tustin") if how == "discrete" else K
        loop = _loop(P, K, learn_at, how)
        ref = _reference_loop(P, K_ref, learn_at, "zoh" if how == "zoh" else "tustin" if how == "tustin" else "d")
        rng = np.random.default_rng(3)
        u = np.sin(0.2 * np.arange(N))[:, None] + 0.1 * rng.standard_normal((N, 1))
        # feedback(P, K) keeps the state order [x_plant, x_controller] but feeds +y to K and
        # subtracts its output, so its controller state is minus ClosedLoop's; the series P * K
        # of the reference site reorders the states, so that site starts at rest
        x0 = rng.standard_normal(loop.nx) if learn_at == "input" else np.zeros(loop.nx)
        L = lift(loop, N, x0=x0)
        t = np.arange(N + L.r) * T
        x0_ref = np.r_[x0[: P.nx], -x0[P.nx :]]
        resp = ct.forced_response(ref, T=t, U=np.r_[u[:, 0], np.zeros(L.r)], X0=x0_ref)
        y_ref = np.asarray(resp.outputs).reshape(-1)[L.r :]
        _assert_rel(L.response(u)[:, 0], y_ref, 1e-10)

    def test_run_trials_on_a_loop_follows_the_error_recursion(self):
        # e_{k+1} = (I - gamma G) e_k with G from python-control's loop (Markov parameters)
        P, K = _plant(), PID(**PID_GAINS)
        loop = ClosedLoop(P, K, learn_at="reference", dt=T, name="servo loop")
        h = _pulse_markov(_reference_loop(P, K, "reference", "zoh"), N + 2)
        r = _relative_degree(h)
        gamma = 1.0  # spectral radius |1 - gamma h_r| < 1; slow transient growth (induced norm > 1)
        M = np.eye(N) - gamma * _toeplitz(h, N, r)
        ref = np.sin(np.pi * np.arange(1, N + 1) / N)[:, None] ** 2
        hist = run_trials(loop, PType(gain=gamma), ref, 5)
        e = ref[:, 0]
        for k in range(5):
            _assert_rel(hist.e[k, :, 0], e, 1e-9)
            e = M @ e


# ----------------------------------------------------------------------------- PID
class TestPID:
    W = np.logspace(-2, 2.5, 41)

    def test_continuous_closed_form_and_control_tf(self):
        kp, ki, kd, tf = 2.0, 0.7, 0.4, 0.02
        c = PID(kp, ki, kd, tf=tf)
        s = 1j * self.W
        closed = kp + ki / s + kd * s / (tf * s + 1)
        _assert_rel(c.frequency_response(self.W)[:, 0, 0], closed, 1e-12)
        # the same over one denominator s (tf s + 1), by python-control
        ref = ct.tf([kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0])
        g = np.asarray(ct.frequency_response(ref, self.W).complex).reshape(-1)
        _assert_rel(c.frequency_response(self.W)[:, 0, 0], g, 1e-12)
        assert (c.nx, c.nu, c.ny, c.dt, c.name) == (2, 1, 1, None, "PID")
        np.testing.assert_allclose(np.sort(c.poles().real), [-1 / tf, 0.0], atol=1e-12)

    @pytest.mark.parametrize(("kp", "ki", "kd", "n_states"), [(1.0, 0.0, 0.0, 0), (1.0, 2.0, 0.0, 1), (0.0, 0.0, 0.5, 1)])
    def test_terms_that_are_absent_have_no_state(self, kp, ki, kd, n_states):
        c = PID(kp, ki, kd, tf=0.1)
        assert c.nx == n_states
        s = 1j * self.W
        _assert_rel(c.frequency_response(self.W)[:, 0, 0], kp + ki / s + kd * s / (0.1 * s + 1), 1e-12)

    @pytest.mark.parametrize("dt", [0.001, 0.05])
    def test_discrete_by_tustin(self, dt):
        kp, ki, kd, tf = 2.0, 0.7, 0.4, 0.02
        c = PID(kp, ki, kd, tf=tf, dt=dt)
        w = np.linspace(0.01, 0.99 * np.pi / dt, 50)
        z = np.exp(1j * w * dt)
        s = 2 / dt * (z - 1) / (z + 1)
        closed = kp + ki / s + kd * s / (tf * s + 1)
        _assert_rel(c.frequency_response(w)[:, 0, 0], closed, 1e-10)
        ref = ct.c2d(ct.tf([kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0]), dt, "tustin")
        _assert_rel(c.frequency_response(w)[:, 0, 0], np.asarray(ref(z)).reshape(-1), 1e-9)
        assert c.dt == dt

    def test_bad_arguments(self):
        with pytest.raises(ImproperError, match=r"kd=0\.5.*tf > 0.*improper.*tf=None"):
            PID(1.0, kd=0.5)
        with pytest.raises(OutOfRangeError, match=r"PID 'PID': tf must be > 0; got -0\.1"):
            PID(1.0, kd=0.5, tf=-0.1)
        with pytest.raises(NonFiniteError, match=r"PID 'PID': ki must be finite"):
            PID(1.0, ki=np.nan)
        with pytest.raises(OutOfRangeError, match=r"dt must be > 0"):
            PID(1.0, dt=0.0)
        with pytest.raises(DimensionError, match=r"kp must be 0-dimensional"):
            PID([1.0, 2.0])


# ----------------------------------------------------------------------------- criteria on a loop
class TestCriteria:
    def test_p_type_criterion_on_a_loop_equals_a_dense_grid(self):
        loop = ClosedLoop(_plant(), PID(**PID_GAINS), learn_at="reference", dt=T, name="ref loop")
        L = lift(loop, N)
        h_r = loop.markov(L.r + 1)[L.r, 0, 0]
        gamma = 1.0  # the loop's DC gain is 1 (integral action); P-type with one sample of lead
        op = PType(gain=gamma).design(L)
        exact = learning_criterion(loop, op.filter_)
        # brute force: |1 - gamma z^r G(z)| with G from python-control's own loop, on 200001 points
        ref = _reference_loop(_plant(), PID(**PID_GAINS), "reference", "zoh")
        w = np.linspace(0.0, np.pi / T, 200_001)
        z = np.exp(1j * w * T)
        brute = np.abs(1 - gamma * z**L.r * np.asarray(ref(z)).reshape(-1))
        assert abs(exact.value - brute.max()) <= 1e-6 * brute.max()
        assert abs(exact.frequency - w[np.argmax(brute)]) <= 2 * (w[1] - w[0]) + 1e-6 * np.pi / T
        # the lifted map of the causal law is triangular: its spectral radius is |1 - gamma h_r|
        L0, _ = op.lifted_matrices()
        lc = lifted_criteria(L.G, L0)
        assert lc.spectral_radius == pytest.approx(abs(1 - gamma * h_r), rel=1e-12)
        h = _pulse_markov(ref, N + 1)
        M = np.eye(N) - gamma * _toeplitz(h, N, L.r)
        assert lc.induced_norm == pytest.approx(np.linalg.norm(M, 2), rel=1e-9)
        # this design is the disagreeing kind: asymptotically convergent, not monotone
        assert lc.spectral_radius < 1 < lc.induced_norm and exact.value > 1

    def test_unstable_loop_is_built_and_the_criterion_names_its_poles(self):
        # positive feedback (kp < 0 against the plant's DC gain 1): a real loop pole outside the circle
        loop = ClosedLoop(_plant(), PID(kp=-3.0), dt=T, name="hot")
        poles = _reference_loop(_plant(), PID(kp=-3.0), "input", "zoh").poles()
        bad = poles[np.abs(poles) >= 1]
        assert bad.size and not loop.is_stable()
        assert "UNSTABLE" in repr(loop)
        H = LearningFilter.from_fir([0.1], lead=1, dt=T)
        with pytest.raises(UnstableSystemError, match=r"ClosedLoop 'hot' is unstable") as info:
            learning_criterion(loop, H)
        msg = str(info.value)
        for p in bad:
            assert f"{complex(p):.6g}"[:6] in msg  # every unstable loop pole is listed
        assert "controller 'PID' does not stabilise the plant 'servo'" in msg
        # lifting still works (a finite trial of an unstable loop is a finite matrix)
        assert lift(loop, 10).G.shape == (10, 10)


# ----------------------------------------------------------------------------- python-control in, same results out
class TestControlObjectsEverywhere:
    def _pair(self):
        P = Plant.from_tf([0.3, 0.1], np.polymul([1.0, -0.6], [1.0, -0.3]), dt=T, name="pd")
        return P, ct.tf([0.3, 0.1], list(np.polymul([1.0, -0.6], [1.0, -0.3])), T)

    def test_as_plant(self):
        P, tf = self._pair()
        assert as_plant(P) is P
        assert as_plant(P, name="x").name == "x"
        q = as_plant(tf, name="from tf")
        assert isinstance(q, Plant) and q.dt == T and q.name == "from tf"
        w = np.linspace(0.1, np.pi / T, 17)
        _assert_rel(q.frequency_response(w), P.frequency_response(w), 1e-12)
        with pytest.raises(ArgumentTypeError, match=r"as_plant: plant must be a workbench Plant.*got numpy.ndarray"):
            as_plant(np.eye(2))
        with pytest.raises(TimeDomainError, match="dt=True"):
            as_plant(ct.tf([1.0], [1.0, -0.5], True))

    def test_lift_criterion_run_trials_take_control_objects(self):
        P, tf = self._pair()
        for obj in (tf, ct.ss(tf)):
            _assert_rel(lift(obj, N).G, lift(P, N).G, 1e-12)
            H = LearningFilter.from_fir([1.0 / 0.3], lead=1, dt=T)
            assert learning_criterion(obj, H).value == pytest.approx(learning_criterion(P, H).value, rel=1e-10)
            w = np.linspace(0.1, 3.0, 7)
            _assert_rel(criterion_response(obj, H, w), criterion_response(P, H, w), 1e-12)
            ref = np.ones((N, 1))
            a = run_trials(obj, PType(gain=1.0), ref, 3)
            b = run_trials(P, PType(gain=1.0), ref, 3)
            _assert_rel(a.e, b.e, 1e-12)
        with pytest.raises(ArgumentTypeError, match=r"lift: plant must be"):
            lift("plant", N)
        with pytest.raises(ArgumentTypeError, match=r"learning_criterion: plant must be"):
            learning_criterion([1.0, 2.0], H)

    def test_closed_loop_takes_control_objects(self):
        P, K = _plant(), PID(**PID_GAINS)
        a = ClosedLoop(P.to_control(), ct.tf([0.3 + 1.5 * 0.05, 1.5 + 0.4 * 0.05, 0.4], [0.05, 1.0, 0.0]),
                       learn_at="reference", dt=T)
        b = ClosedLoop(P, K, learn_at="reference", dt=T)
        _assert_rel(a.markov(50), b.markov(50), 1e-10)
        Kd = ct.c2d(K.to_control(), T, "tustin")
        c = ClosedLoop(P.to_control(), Kd)
        _assert_rel(c.markov(50), ClosedLoop(P, K, method="tustin", dt=T).markov(50), 1e-10)

    def test_from_control_mimo_and_discrete(self):
        # a 2x2 transfer matrix, continuous and discrete, realised through slycot
        num = [[[1.0], [2.0, 1.0]], [[1.0, 0.0], [3.0]]]
        den = [[[1.0, 1.0], [1.0, 2.0, 1.0]], [[1.0, 3.0], [1.0, 4.0]]]
        for dt, w in ((0, np.logspace(-1, 1, 9)), (T, np.linspace(0.1, 0.9 * np.pi / T, 9))):
            sys = ct.tf(num, den, dt)
            p = Plant.from_control(sys)
            assert (p.nu, p.ny, p.dt) == (2, 2, None if dt == 0 else T)
            ref = np.moveaxis(np.asarray(ct.frequency_response(sys, w).complex), -1, 0)
            _assert_rel(p.frequency_response(w), ref, 1e-10)


# ----------------------------------------------------------------------------- bad input and small facts
class TestErrorsAndFacts:
    def test_bad_arguments_name_the_loop_and_the_argument(self):
        P, K = _plant(), PID(1.0)
        with pytest.raises(ChoiceError, match=r"ClosedLoop 'x': learn_at must be one of \('input', 'reference'\); got 'output'"):
            ClosedLoop(P, K, learn_at="output", name="x")
        with pytest.raises(ChoiceError, match=r"method must be one of \('zoh', 'tustin'\); got 'foh'"):
            ClosedLoop(P, K, method="foh")
        with pytest.raises(ChoiceError, match=r"tustin.*already discrete \(dt=0\.05\)"):
            ClosedLoop(P, PID(1.0, dt=T), method="tustin")
        with pytest.raises(DimensionError, match=r"2 input\(s\) and 1 output\(s\); got a controller with 1 input"):
            ClosedLoop(Plant.from_tf([[1.0], [1.0, 0.0]], [1.0, 1.0, 1.0]), K)  # 1 input, 2 outputs
        with pytest.raises(TimeDomainError, match=r"plant dt=0\.05, controller dt=0\.1"):
            ClosedLoop(P.discretize(T), PID(1.0, dt=0.1))
        with pytest.raises(TimeDomainError, match=r"controller dt=0\.05, dt=0\.1"):
            ClosedLoop(P, PID(1.0, dt=T), dt=0.1)
        with pytest.raises(ArgumentTypeError, match=r"ClosedLoop: controller must be a workbench Plant"):
            ClosedLoop(P, 3.0)
        with pytest.raises(TimeDomainError, match="discretize"):
            ClosedLoop(P, K, dt=T).discretize(T)
        with pytest.raises(ChoiceError, match="the loop's own method 'zoh'"):
            ClosedLoop(P, K).discretize(T, method="tustin")
        with pytest.raises(TimeDomainError, match="lift needs a discrete-time plant"):
            lift(ClosedLoop(P, K), N)

    def test_discrete_plant_with_continuous_controller(self):
        # the controller is sampled at the plant's period by the loop's method
        P, K = _plant(), PID(**PID_GAINS)
        a = ClosedLoop(P.discretize(T), K, method="tustin")
        _assert_rel(a.markov(40), ClosedLoop(P, K, method="tustin", dt=T).markov(40), 1e-12)
        b = ClosedLoop(P.discretize(T), K, method="zoh")
        ref = ct.feedback(ct.c2d(P.to_control(), T, "zoh"), ct.c2d(K.to_control(), T, "zoh"))
        _assert_rel(b.markov(40), _pulse_markov(ref, 40), 1e-10)

    def test_immutable_picklable_concise_repr(self):
        loop = ClosedLoop(_plant(), PID(**PID_GAINS), learn_at="reference", dt=T, name="l")
        with pytest.raises(AttributeError):
            loop.learn_at = "input"
        back = pickle.loads(pickle.dumps(loop))
        assert isinstance(back, ClosedLoop) and back.allclose(loop) and back.learn_at == "reference"
        text = repr(loop)
        assert text == (
            "<ClosedLoop 'l': plant 'servo' + controller 'PID', learning at the reference, 5 states,"
            " 1 input(s), 1 output(s), discrete, dt=0.05 (zoh), stable>"
        )
        renamed = loop.with_name("m")
        assert isinstance(renamed, ClosedLoop) and renamed.name == "m" and renamed.allclose(loop)


def test_laws_take_a_python_control_model():
    """A law's ``model`` may be a python-control system: the same design as with the Plant."""
    import control

    import workbench as wb

    tf = control.tf([0.2], [1.0, -0.7], 0.01)
    model = wb.Plant.from_control(tf)
    trial = wb.lift(wb.Plant.from_tf([0.25], [1.0, -0.65], dt=0.01), 40)
    e = np.linspace(0.0, 1.0, 40)[:, None]
    for law in (wb.ModelInverse, wb.PositionInverse):
        a = law(model=tf).design(trial).update(np.zeros((40, 1)), e)
        b = law(model=model).design(trial).update(np.zeros((40, 1)), e)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)
    # the exact inverse of the model: G_model @ du = e on the model's lifted matrix
    du = wb.ModelInverse(model=tf).design(trial).update(np.zeros((40, 1)), e)
    np.testing.assert_allclose(wb.lift(model, 40).G @ du[:, 0], e[:, 0], rtol=1e-10, atol=1e-12)
    with pytest.raises(wb.exceptions.ArgumentTypeError, match="python-control"):
        wb.ModelInverse(model="servo")
