"""The learning loop: histories against scipy simulations and independently built lifted maps."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import scipy.signal as sig

from tests.reference import lifted_plant
from workbench import (
    Arimoto,
    DimensionError,
    KimBien,
    LearningDivergenceWarning,
    NormOptimal,
    Plant,
    PType,
    TimeDomainError,
    lift,
    run_trials,
)
from workbench.exceptions import ArgumentTypeError, InputGrowthWarning
from workbench.operators.gradient import ModelFree
from workbench.signals import HeldNoise, WhiteNoise, polynomial
from workbench.simulation.trials import GROWTH_FACTOR, input_growth

T = 0.001
N = 200
KB = Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], [[0.0, 1.0]]).discretize(T)
KB_SIMO = Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], np.eye(2)).discretize(T)
CB = float((KB.C @ KB.B)[0, 0])
# a first-order plant with fast decay: P-type learning converges monotonically for |1 - g b| < 1 - ...
FO_A, FO_B, FO_DT = 0.2, 0.5, 0.01
FO = Plant.from_tf([FO_B], [1.0, -FO_A], FO_DT)


# KB_GROWS: the P-type gains ~1/CB on the Kim-Bien plant (CB ~ T) make I - G L0 (nearly) nilpotent, but the
# transient on the way grows the input by orders of magnitude at the trial's end: a true InputGrowthWarning,
# ignored in the tests of other things (the warning is tested at the end of this file).


def ref_kb(plant: Plant = KB, n: int = N) -> np.ndarray:
    t = (np.arange(n) + 1) * plant.dt
    y = 12 * t * (1 - t)  # Kim and Bien's reference on the output grid
    return np.repeat(y[:, None], plant.ny, axis=1)


def dlsim_paired(plant: Plant, u: np.ndarray, r: int, x0=None, w=None) -> np.ndarray:
    """``y(i + r)`` for ``i = 0..N-1`` by scipy.signal.dlsim (a state disturbance as extra inputs)."""
    A, B, C, D = (np.array(m) for m in (plant.A, plant.B, plant.C, plant.D))
    n = u.shape[0]
    inputs = np.vstack([u, np.zeros((r, u.shape[1]))])
    if w is not None:
        B = np.hstack([B, np.eye(A.shape[0])])
        D = np.hstack([D, np.zeros((C.shape[0], A.shape[0]))])
        inputs = np.hstack([inputs, np.vstack([w, np.zeros((r, A.shape[0]))])])
    _, y, _ = sig.dlsim((A, B, C, D, plant.dt), inputs, x0=x0)
    y = np.asarray(y).reshape(n + r, -1)
    return y[r:]


# --------------------------------------------------------------------------- shapes and bookkeeping


@pytest.mark.parametrize("plant", [KB, KB_SIMO], ids=["siso", "simo"])
def test_history_shapes_and_bookkeeping(plant):
    K = 4
    op = PType(0.5 / CB) if plant.ny == 1 else Arimoto(p=[[5.0, 0.3 / CB]], d=[[0.0, 0.0]])
    ref = ref_kb(plant)
    with warnings.catch_warnings():  # the gain 0.5 / CB (CB ~ T) grows a real transient at the trial's end
        warnings.simplefilter("ignore", InputGrowthWarning)
        h = run_trials(plant, op, ref, K)
    nu, ny = plant.nu, plant.ny
    assert h.n_trials == K and h.diverged_at is None
    assert h.u.shape == (K, N, nu)
    assert h.y.shape == h.e.shape == h.e_measured.shape == (K, N, ny)
    assert h.t.shape == (N,) and h.reference.shape == (N, ny)
    assert h.sup_error.shape == h.l2_error.shape == (K,)
    assert h.iae.shape == (K, ny)
    np.testing.assert_allclose(h.t, (np.arange(N) + 1) * T, rtol=1e-14)
    np.testing.assert_array_equal(h.reference, ref)
    np.testing.assert_array_equal(h.u[0], np.zeros((N, nu)))
    np.testing.assert_allclose(h.e, ref[None] - h.y, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(h.e_measured, h.e)  # no noise
    E = h.e
    np.testing.assert_allclose(h.sup_error, [np.max(np.abs(E[k])) for k in range(K)], rtol=1e-14)
    np.testing.assert_allclose(h.l2_error, [np.sqrt(np.sum(E[k] ** 2)) for k in range(K)], rtol=1e-13)
    # integral of the absolute error: T sum_i |e(i)|, per trial and output
    iae = np.array([[T * sum(abs(E[k, i, j]) for i in range(N)) for j in range(ny)] for k in range(K)])
    np.testing.assert_allclose(h.iae, iae, rtol=1e-12)


@pytest.mark.filterwarnings("ignore::workbench.exceptions.InputGrowthWarning")  # real transients at the end (KB_GROWS)
def test_reference_callable_with_a_lifted_system_and_u0():
    lifted = lift(KB, N)
    u0 = np.full((N, 1), 0.3)
    h = run_trials(lifted, PType(0.5 / CB), polynomial([-12, 12, 0]), 3, u0=u0)
    np.testing.assert_allclose(h.reference[:, 0], 12 * h.t * (1 - h.t), rtol=1e-13, atol=1e-15)
    np.testing.assert_array_equal(h.u[0], u0)
    with pytest.raises(TypeError):
        run_trials(KB, PType(1.0), polynomial([1.0, 0.0]), 2)  # with a Plant the length is unknown


# --------------------------------------------------------------------------- against scipy


@pytest.mark.filterwarnings("ignore::workbench.exceptions.InputGrowthWarning")  # real transients at the end (KB_GROWS)
@pytest.mark.parametrize("plant", [KB, KB_SIMO, FO], ids=["kim-bien", "simo", "first-order"])
def test_recorded_output_equals_dlsim_of_applied_input(plant):
    n = 120
    op = PType(0.8 / CB) if plant is KB else (Arimoto(p=[[2.0, 0.5 / CB]], d=[[0.0, 0.0]])
                                              if plant is KB_SIMO else PType(0.8 / FO_B))
    ref = np.sin(np.linspace(0, 3, n))[:, None] * np.ones((1, plant.ny))
    h = run_trials(plant, op, ref, 5)
    r = plant.relative_degree
    for k in range(h.n_trials):
        y = dlsim_paired(plant, h.u[k], r)
        np.testing.assert_allclose(h.y[k], y, rtol=1e-10, atol=1e-12 * max(1.0, np.max(np.abs(y))))


R2 = Plant.from_tf([1.0], [1.0, -1.1, 0.3], 0.01)  # relative degree 2


@pytest.mark.filterwarnings("ignore::workbench.exceptions.InputGrowthWarning")  # real transients at the end (KB_GROWS)
@pytest.mark.parametrize(("plant", "x0"), [(KB, [0.2, -0.5]), (R2, [0.1, 0.3])], ids=["r=1", "r=2"])
@pytest.mark.parametrize("n", [100, 4100], ids=["dense", "long"])
def test_nonzero_initial_state_and_state_disturbance_match_dlsim(plant, x0, n):
    """A state disturbance w(i) enters x(i + 1); beyond DENSE_LIMIT the trial is simulated."""
    x0 = np.array(x0)
    r = plant.relative_degree
    lifted = lift(plant, n, x0=x0)
    w = np.random.default_rng(4).standard_normal((n, 2)) * 1e-3
    cb = float(plant.markov(r + 1)[r, 0, 0])
    h = run_trials(lifted, PType(0.5 / cb), np.zeros((n, 1)), 3, disturbance=w)
    for k in range(3):
        y = dlsim_paired(plant, h.u[k], r, x0=x0, w=w)
        np.testing.assert_allclose(h.y[k], y, rtol=1e-9, atol=1e-12 * max(1.0, np.max(np.abs(y))))


@pytest.mark.filterwarnings("ignore::workbench.exceptions.InputGrowthWarning")  # real transients at the end (KB_GROWS)
@pytest.mark.parametrize(("plant", "n", "trials"), [(FO, 60, 12), (KB, N, 4)],
                         ids=["first-order", "kim-bien"])
def test_p_type_with_gain_one_over_cb_follows_the_lifted_error_map(plant, n, trials):
    r"""e_{k+1} = (I - G L0) e_k with G from Markov parameters C A^{k-1} B and L0 = I / CB.

    I - G / CB is strictly lower triangular (nilpotent): after k trials the first k samples of
    the error are zero (up to rounding).
    """
    cb = float((plant.C @ plant.B)[0, 0])
    t = (np.arange(n) + 1) * plant.dt
    ref = np.sin(2 * np.pi * t / t[-1])[:, None] + 0.5
    h = run_trials(plant, PType(1.0 / cb), ref, trials)
    assert h.n_trials == trials
    G = lifted_plant(plant.A, plant.B, plant.C, n, r=1)
    M = np.eye(n) - G / cb
    assert np.max(np.abs(np.diag(M))) < 1e-12 and np.max(np.abs(np.triu(M, 1))) == 0
    # e_{k+1} = r - G u_{k+1} carries rounding of the size of r: the tolerance is relative to both
    scale = max(np.max(np.abs(ref)), np.max(np.abs(h.e)))
    for k in range(trials - 1):
        pred = M @ h.e[k, :, 0]
        np.testing.assert_allclose(h.e[k + 1, :, 0], pred, rtol=0, atol=1e-10 * scale)
    for k in range(1, trials):
        assert np.max(np.abs(h.e[k, :k, 0])) <= 1e-10 * scale
    # the first-order plant's map has norm < 1: the error decreases monotonically
    if plant is FO:
        assert np.all(np.diff(h.l2_error) < 0)


@pytest.mark.filterwarnings("ignore::workbench.exceptions.InputGrowthWarning")  # real transients at the end (KB_GROWS)
def test_kim_bien_in_the_loop_uses_the_previous_measured_error():
    n = 80
    lifted = lift(KB, n)
    op = KimBien(0.7 / CB, lam=1.0, phi=0.5, theta=0.8)
    noise = WhiteNoise(1e-3)
    h = run_trials(lifted, op, ref_kb(KB, n), 5, noise=noise, seed=8)
    S = np.eye(n, k=-1)
    g = 0.7 / CB
    L0, L1 = g * (np.eye(n) + 1.5 * S), -g * 0.4 * S
    em = h.e_measured[:, :, 0]
    np.testing.assert_allclose(h.u[1, :, 0], h.u[0, :, 0] + L0 @ em[0], rtol=1e-12, atol=1e-12)
    for k in range(1, 4):
        np.testing.assert_allclose(h.u[k + 1, :, 0], h.u[k, :, 0] + L0 @ em[k] + L1 @ em[k - 1],
                                   rtol=1e-10, atol=1e-10 * np.max(np.abs(h.u[k + 1])))


# --------------------------------------------------------------------------- noise and seeds


class RecordingNoise:
    """A noise generator that records what it hands out."""

    def __init__(self, std: float):
        self.std, self.drawn, self.trials = std, [], []

    def __call__(self, k, rng, shape):
        v = rng.standard_normal(shape) * self.std
        self.drawn.append(v)
        self.trials.append(k)
        return v


def test_measurement_noise_reaches_the_law_not_the_true_error():
    n = 60
    gain = 0.6 / FO_B
    noise = RecordingNoise(0.05)
    ref = np.ones((n, 1))
    h = run_trials(FO, PType(gain), ref, 6, noise=noise, seed=1)
    assert noise.trials == list(range(6))
    for k in range(6):
        v = noise.drawn[k]
        y_true = dlsim_paired(FO, h.u[k], 1)
        np.testing.assert_allclose(h.y[k], y_true, rtol=1e-12, atol=1e-14)  # y without noise
        np.testing.assert_allclose(h.e[k], ref - y_true, rtol=1e-12, atol=1e-14)  # the true error
        np.testing.assert_allclose(h.e_measured[k], h.e[k] - v, rtol=0, atol=1e-15)
        if k < 5:  # the law saw the measured error
            np.testing.assert_allclose(h.u[k + 1], h.u[k] + gain * h.e_measured[k], rtol=0, atol=1e-14)
    assert not np.allclose(h.e_measured, h.e)
    np.testing.assert_allclose(h.sup_error, np.max(np.abs(h.e), axis=(1, 2)))


@pytest.mark.parametrize("noise", [WhiteNoise(0.01), HeldNoise(0.02, hold=5)], ids=["white", "held"])
def test_same_seed_same_history_different_seed_different(noise):
    n = 60
    run = lambda seed: run_trials(FO, PType(0.5 / FO_B), np.ones((n, 1)), 5, noise=noise, seed=seed)  # noqa: E731
    a, b, c = run(123), run(123), run(124)
    for f in ("u", "y", "e", "e_measured", "l2_error", "iae"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.allclose(a.e_measured, c.e_measured)
    assert not np.allclose(a.u[1:], c.u[1:])
    np.testing.assert_array_equal(a.u[0], c.u[0])  # the first input does not depend on the noise
    np.testing.assert_array_equal(a.e[0], c.e[0])


# --------------------------------------------------------------------------- divergence


def _divergent_run(n_trials, **kwargs):
    # |1 - g b| = |1 - 4| = 3 > 1: the diagonal of I - G L0 alone grows the error 3x per trial
    return run_trials(FO, PType(4.0 / FO_B), np.ones((50, 1)), n_trials, **kwargs)


def test_divergence_warns_names_the_trial_and_stops_before_it():
    with pytest.warns(LearningDivergenceWarning, match=r"diverged at trial \d+ of 200") as rec:
        h = _divergent_run(200)
    k = h.diverged_at
    assert k is not None and 0 < k < 200
    assert h.n_trials == k and h.u.shape[0] == h.e.shape[0] == h.sup_error.shape[0] == k
    msg = str(rec[0].message)
    assert re.search(rf"trial {k + 1} of 200", msg) and f"the {k} trial(s) before it" in msg
    assert np.all(h.sup_error <= 1e12) and np.all(np.isfinite(h.e))
    assert h.sup_error[-1] > 1e11 / 3  # the last recorded trial was within one growth step
    # the recorded trials are those of a shorter run that stops before the blow-up
    short = _divergent_run(k)
    assert short.diverged_at is None
    np.testing.assert_array_equal(short.e, h.e)


def test_divergence_by_overflow_with_no_threshold():
    with pytest.warns(LearningDivergenceWarning, match=r"diverged at trial \d+.*not finite") as rec:
        h = _divergent_run(5000, divergence_threshold=np.inf)
    assert [type(w.message) for w in rec] == [LearningDivergenceWarning]  # no RuntimeWarning
    assert h.diverged_at is not None and h.n_trials == h.diverged_at
    assert np.all(np.isfinite(h.e)) and np.all(np.isfinite(h.u))
    last = h.e[-1, :, 0]
    assert np.max(np.abs(last)) > 1e250
    # finite errors have finite norms (scaled by hand: no overflow in the squares)
    m = np.max(np.abs(last))
    assert h.l2_error[-1] == pytest.approx(m * np.sqrt(np.sum((last / m) ** 2)), rel=1e-12)
    assert np.all(np.isfinite(h.l2_error)) and np.all(np.isfinite(h.iae))


def test_divergence_warning_is_an_error_by_default_in_the_suite():
    with pytest.raises(LearningDivergenceWarning):
        _divergent_run(200)


def test_convergent_gain_does_not_warn():
    h = run_trials(FO, PType(0.8 / FO_B), np.ones((50, 1)), 60)
    assert h.diverged_at is None and h.n_trials == 60
    assert h.sup_error[-1] < 1e-8 * h.sup_error[0]


# --------------------------------------------------------------------------- model and true plant
FO_MODEL = Plant.from_tf([FO_B], [1.0, -FO_A], FO_DT, name="model")
FO_TRUE_B = 1.5 * FO_B  # the true plant's gain is 50 % above the model's
FO_TRUE = Plant.from_tf([FO_TRUE_B], [1.0, -FO_A], FO_DT, name="true first order")
NM = 40


def _fo_ref(n: int = NM) -> np.ndarray:
    return np.ones((n, 1))


def test_a_law_designed_on_the_model_runs_on_the_true_plant():
    """e_{k+1} = (I - g G_true) e_k with G_true built from the true plant's Markov parameters, not the model's."""
    g = 0.8 / FO_B
    op = PType(g).design(lift(FO_MODEL, NM), _fo_ref())
    h = run_trials(FO_TRUE, op, _fo_ref(), 6)  # a Plant: lifted over the reference's length
    assert (h.plant, h.model, h.on_model) == ("true first order", "model", False)
    G_true = lifted_plant(FO_TRUE.A, FO_TRUE.B, FO_TRUE.C, NM, r=1)
    G_model = lifted_plant(FO_MODEL.A, FO_MODEL.B, FO_MODEL.C, NM, r=1)
    M_true, M_model = np.eye(NM) - g * G_true, np.eye(NM) - g * G_model
    for k in range(5):
        np.testing.assert_allclose(h.e[k + 1, :, 0], M_true @ h.e[k, :, 0], rtol=0, atol=1e-12)
    assert np.max(np.abs(h.e[1, :, 0] - M_model @ h.e[0, :, 0])) > 0.1  # the model's map would be another history
    # the first sample contracts by the diagonal 1 - g b_true = 1 - 0.8 * 1.5 = -0.2 per trial
    np.testing.assert_allclose(h.e[1:, 0, 0] / h.e[:-1, 0, 0], 1 - g * FO_TRUE_B, rtol=1e-12)
    on_model = run_trials(lift(FO_MODEL, NM), PType(g), _fo_ref(), 2)
    assert on_model.on_model and on_model.plant == on_model.model == "model"


def test_run_trials_with_two_arguments_uses_the_designed_reference_and_ten_trials():
    ref = _fo_ref() * 0.3
    op = PType(0.5 / FO_B).design(lift(FO_MODEL, NM), ref)
    h = run_trials(lift(FO_TRUE, NM), op)
    assert h.n_trials == 10
    np.testing.assert_array_equal(h.reference, ref)
    np.testing.assert_allclose(h.e[0], ref, rtol=0, atol=0)  # u_0 = 0, x0 = 0: the first error is the reference
    with pytest.raises(ValueError, match="give the reference"):
        run_trials(lift(FO_TRUE, NM), PType(1.0).design(lift(FO_MODEL, NM)))


def test_a_python_control_true_plant_gives_the_same_history():
    import control as ct

    op = PType(0.8 / FO_B).design(lift(FO_MODEL, NM), _fo_ref())
    h_wb = run_trials(FO_TRUE, op, _fo_ref(), 4)
    h_ct = run_trials(ct.tf([FO_TRUE_B], [1.0, -FO_A], FO_DT), op, _fo_ref(), 4)
    np.testing.assert_allclose(h_ct.e, h_wb.e, rtol=0, atol=1e-13)
    np.testing.assert_allclose(h_ct.u, h_wb.u, rtol=0, atol=1e-12)


@pytest.mark.parametrize("true, error, words", [
    (lift(FO_TRUE, NM + 1), DimensionError, r"N = 40 on the model, 41 on the plant"),
    (lift(Plant.from_tf([FO_TRUE_B], [1.0, -FO_A, 0.0], FO_DT, name="delayed"), NM), DimensionError,
     r"r = 1 on the model, 2 on the plant"),
    (lift(Plant.from_ss(FO.A, FO.B, np.vstack([FO.C, FO.C]), dt=FO_DT, name="two outputs"), NM), DimensionError,
     r"ny = 1 on the model, 2 on the plant"),
    (lift(Plant.from_tf([FO_TRUE_B], [1.0, -FO_A], 2 * FO_DT, name="slow"), NM), TimeDomainError,
     r"dt = 0.01 s and cannot run on .* dt = 0.02 s"),
], ids=["N", "relative-degree", "outputs", "period"])
def test_a_trial_of_another_shape_or_period_is_refused_naming_both(true, error, words):
    op = PType(1.0).design(lift(FO_MODEL, NM))
    with pytest.raises(error, match=words) as exc:
        run_trials(true, op, np.ones((true.N, true.ny)), 2)
    assert "'model'" in str(exc.value) and repr(true.plant.name) in str(exc.value)


class DlsimTrial:
    """The trial protocol on its own simulator: a sampled plant run by scipy.signal.dlsim (not the lifted G)."""

    def __init__(self, plant: Plant, n: int, name: str):
        self.plant_, self.N, self.name = plant, n, name
        self.nu, self.ny, self.r, self.dt = plant.nu, plant.ny, plant.relative_degree, plant.dt
        self.x0 = np.zeros(plant.nx)
        self.t_output = (np.arange(n) + self.r) * plant.dt

    def response(self, u, w=None):
        assert w is None
        return dlsim_paired(self.plant_, np.asarray(u), self.r)


def test_any_trial_object_of_the_protocol_runs():
    op = NormOptimal(Q=1.0, R=1e-3).design(lift(FO_MODEL, NM), _fo_ref())
    h = run_trials(DlsimTrial(FO_TRUE, NM, "dlsim true plant"), op, _fo_ref(), 5)
    ref_h = run_trials(lift(FO_TRUE, NM), NormOptimal(Q=1.0, R=1e-3).design(lift(FO_MODEL, NM), _fo_ref()),
                       _fo_ref(), 5)
    assert h.plant == "dlsim true plant" and h.model == "model"
    np.testing.assert_allclose(h.e, ref_h.e, rtol=0, atol=1e-10)
    with pytest.raises(ArgumentTypeError, match=r"got dict without N, nu, ny, r, dt, t_output, x0, response"):
        run_trials({}, PType(1.0), _fo_ref(), 2)


def test_max_input_and_plant_runs_per_trial():
    h = run_trials(FO_TRUE, PType(0.8 / FO_B).design(lift(FO_MODEL, NM)), _fo_ref(), 5)
    np.testing.assert_array_equal(h.max_input, [np.max(np.abs(h.u[k])) for k in range(5)])
    assert h.max_input[0] == 0.0 and h.plant_runs.tolist() == [1] * 5


def test_model_free_measures_the_true_plants_adjoint_and_counts_its_runs():
    """ModelFree's update is u + step G_true^T e (measured on the true plant: 1 extra run per trial)."""
    step = 0.5
    op = ModelFree(step).design(lift(FO_MODEL, NM), _fo_ref())
    h = run_trials(FO_TRUE, op, _fo_ref(), 4)
    assert h.plant_runs.tolist() == [1 + op.tags().experiments] * 4 == [2] * 4
    G_true = lifted_plant(FO_TRUE.A, FO_TRUE.B, FO_TRUE.C, NM, r=1)
    for k in range(3):
        np.testing.assert_allclose(h.u[k + 1, :, 0], h.u[k, :, 0] + step * G_true.T @ h.e[k, :, 0], rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- input growth
SERVO = Plant.from_tf([20.0], [1.0, 12.0, 20.0]).discretize(0.01)  # the example_servo plant at 10 ms
T_SERVO = (np.arange(200) + 1) * 0.01


def test_input_growing_at_the_trials_end_warns():
    """P-type with gain 50 on the servo: |1 - 50 z G| peaks at 49, a transient runs to the trial's end and grows."""
    ref = (0.5 * T_SERVO - 0.25 * T_SERVO**2)[:, None]
    with pytest.warns(InputGrowthWarning, match=r"sample 200 of 200 \(the last 10\)") as rec:
        h = run_trials(SERVO, PType(50.0), ref, 8)
    peak = np.abs(h.u[-1, :, 0])
    assert np.argmax(peak) >= 190 and peak.max() > GROWTH_FACTOR * np.max(np.abs(h.u[1]))  # the rule, by hand
    assert h.input_growth == str(rec[0].message).split(": ", 1)[1]


def test_a_slowly_learned_input_with_its_peak_at_the_end_does_not_warn():
    """P-type with gain 0.5 on y_d = t^2: the peak of u is at the trial's end and grows, but less than 10x."""
    ref = (T_SERVO**2)[:, None]
    h = run_trials(SERVO, PType(0.5), ref, 10)  # an InputGrowthWarning would be an error here
    assert np.argmax(np.abs(h.u[-1, :, 0])) >= 190
    assert 1.5 * h.max_input[1] < h.max_input[-1] < GROWTH_FACTOR * h.max_input[1]
    assert h.input_growth is None


def test_input_growth_rule_on_constructed_inputs():
    K, n = 3, 100
    u = np.ones((K, n, 1))
    u[0] = 0.0  # the first trial applies zero: the growth is measured from trial 2
    u[2, -1, 0] = 10.5  # the last sample holds the peak, 10.5 times trial 2's
    assert "sample 100 of 100" in input_growth(u)
    u[2, -1, 0] = 9.5  # not more than 10x
    assert input_growth(u) is None
    u[2, -6, 0] = 20.0  # the peak in sample 95: outside the last 5 samples
    assert input_growth(u) is None
    assert input_growth(np.zeros((K, n, 1))) is None
    with pytest.raises(DimensionError):
        input_growth(np.ones((n, 1)))

