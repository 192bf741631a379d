"""What a typed problem derives, in one place (``Problem.periods``, ``sampled_plant``, ``trial_length``,
``reference_signal``, ``n_trials``, ``build_operator``), against independent references: closed forms,
scipy's zero-order hold, and the laws constructed directly; and the ``designs`` wrappers, which
must give the same."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

from workbench import designs
from workbench.lifted import lift
from workbench.operators import NormOptimal, PDType, PType
from workbench.operators.filter import FilterOperator
from workbench.problems import DEFAULT_N_TRIALS, ProblemError, load_problem
from workbench.verdict import MARGIN

BASE = """
[problem]
name = "typed"

[plant]
num = [20.0]
den = [1.0, 12.0, 20.0]

[sampling]
T = [0.01, 0.002]

[trial]
duration = 2.0

[reference]
kind = "polynomial"
coefficients = [-0.25, 0.5, 0.0]

[[design]]
name = "P"
kind = "PType"
p = 5.0

[[design]]
name = "PD"
kind = "PDType"
p = 2.0
d = 0.25

[[design]]
name = "NOILC"
kind = "NormOptimal"
Q = 2.0
R = 1e-5

[[design]]
name = "H"
kind = "Filter"
num = [0.5, 0.0]
den = [1.0]

[sources]
"plant" = "assumed"
"sampling" = "assumed"
"trial" = "assumed"
"reference" = "assumed"
"design" = "assumed"
"""


def load(tmp_path, text=BASE):
    p = tmp_path / "typed.toml"
    p.write_text(textwrap.dedent(text))
    return load_problem(p)


def test_periods_from_sampling_or_the_plant(tmp_path):
    assert load(tmp_path).periods == [0.01, 0.002]
    assert load(tmp_path, BASE.replace("T = [0.01, 0.002]", "T = 0.005")).periods == [0.005]
    discrete = BASE.replace("[sampling]\nT = [0.01, 0.002]\n", "").replace("den = [1.0, 12.0, 20.0]",
                                                                          "den = [1.0, -0.5]\ndt = 0.1")
    prob = load(tmp_path, discrete)
    assert prob.periods == [0.1] and designs.sampling_periods(prob) == [0.1]
    assert prob.sampled_plant(0.1).dt == 0.1
    with pytest.raises(ProblemError, match=r"\[plant\] dt: the plant is sampled at 0\.1 s; \[sampling\] asks for 0\.2 s"):
        prob.sampled_plant(0.2)
    with pytest.raises(ProblemError, match=r"\[sampling\] T: a continuous \[plant\] needs a sampling period"):
        load(tmp_path, BASE.replace("[sampling]\nT = [0.01, 0.002]\n", ""))


def test_trial_length_from_duration_or_N(tmp_path):
    prob = load(tmp_path)
    # N = duration / T: 2 s at 10 ms and at 2 ms
    assert [prob.trial_length(T) for T in prob.periods] == [200, 1000]
    assert designs.trial_length(prob, 0.002) == 1000
    assert load(tmp_path, BASE.replace("duration = 2.0", "N = 37")).trial_length(0.01) == 37
    with pytest.raises(ProblemError, match=r"\[trial\] duration: 2\.0 s is shorter than the period 5\.0 s"):
        prob.trial_length(5.0)
    with pytest.raises(ProblemError, match=r"\[trial\]: a problem with \[\[design\]\] entries needs duration"):
        load(tmp_path, BASE.replace("duration = 2.0", "n_trials = 3"))


def test_n_trials_default_and_given(tmp_path):
    assert load(tmp_path).n_trials == DEFAULT_N_TRIALS == 10
    assert load(tmp_path, BASE.replace("duration = 2.0", "duration = 2.0\nn_trials = 4")).n_trials == 4


@pytest.mark.parametrize("table, closed_form", [
    ('kind = "polynomial"\ncoefficients = [-0.25, 0.5, 0.0]', lambda t: 0.5 * t - 0.25 * t**2),
    ('kind = "polynomial"\ncoefficients = [3.0]', lambda t: np.full_like(t, 3.0)),
    ('kind = "sinusoid"\namplitude = 0.3\nfrequency = 2.0\nphase = 0.5', lambda t: 0.3 * np.sin(4 * np.pi * t + 0.5)),
    ('kind = "sinusoid"\nfrequency = 1.5', lambda t: np.sin(3 * np.pi * t)),  # amplitude 1, phase 0 by default
    ('kind = "step"\nvalue = -2.0', lambda t: np.full_like(t, -2.0)),
    ('kind = "step"', lambda t: np.ones_like(t)),
])
def test_reference_signals_against_their_closed_forms(tmp_path, table, closed_form):
    prob = load(tmp_path, BASE.replace('kind = "polynomial"\ncoefficients = [-0.25, 0.5, 0.0]', table))
    t = np.linspace(0.01, 2.0, 200)
    y = prob.reference_signal(t, 2)
    assert y.shape == (200, 2)
    np.testing.assert_allclose(y[:, 0], closed_form(t), rtol=1e-14, atol=1e-14)
    np.testing.assert_array_equal(y[:, 1], y[:, 0])
    np.testing.assert_array_equal(designs.reference_signal(prob, t, 2), y)


def zoh_markov(T: float, n: int) -> np.ndarray:
    """h_0 = D, h_k = C A^(k-1) B of scipy's zero-order-hold sample of 20 / (s^2 + 12 s + 20)."""
    A, B, C, D, _ = sig.cont2discrete(sig.tf2ss([20.0], [1.0, 12.0, 20.0]), T, method="zoh")
    h, v = [D[0, 0]], B
    for _ in range(n - 1):
        h.append((C @ v)[0, 0])
        v = A @ v
    return np.array(h)


def test_sampled_plant_is_scipys_zero_order_hold(tmp_path):
    prob = load(tmp_path)
    for T in prob.periods:
        np.testing.assert_allclose(prob.sampled_plant(T).markov(60)[:, 0, 0], zoh_markov(T, 60), rtol=1e-9, atol=1e-15)
        assert designs.sampled_plant(prob, T).dt == T


def _lists(x):
    if isinstance(x, dict):
        return {k: _lists(v) for k, v in x.items()}
    return [_lists(v) for v in x] if isinstance(x, (list, tuple)) else x


def _signals(lifted, seed=0):
    rng = np.random.default_rng(seed)
    return rng.standard_normal((lifted.N, lifted.nu)), rng.standard_normal((lifted.N, lifted.ny))


@pytest.mark.parametrize("name, direct", [
    ("P", lambda: PType(gain=5.0)),
    ("PD", lambda: PDType(p=2.0, d=0.25)),
    ("NOILC", lambda: NormOptimal(Q=2.0, R=1e-5)),
    ("H", lambda: FilterOperator(num=[0.5, 0.0], den=[1.0], name="H")),
])
def test_build_operator_equals_the_law_constructed_directly(tmp_path, name, direct):
    prob = load(tmp_path)
    T = 0.01
    lifted = lift(prob.sampled_plant(T), prob.trial_length(T))
    u, e = _signals(lifted)
    built = prob.build_operator(name, T)
    # the same hyperparameters (the typed view holds sequences as tuples: frozen)
    assert type(built) is type(direct()) and _lists(built.get_params()) == _lists(direct().get_params())
    got = built.design(lifted).update(u, e)
    np.testing.assert_allclose(got, direct().design(lifted).update(u, e), rtol=1e-12, atol=1e-14)
    # the same law through the designs wrapper, from the typed entry and from the raw table
    entry = prob.design(name)
    raw = next(d for d in prob.data["design"] if d["name"] == name)
    for spec in (entry, raw):
        np.testing.assert_allclose(designs.build_operator(spec, T).design(lifted).update(u, e), got, rtol=1e-12)


def test_build_operator_closed_forms(tmp_path):
    """P-type: u + p e (the error sample i is paired with u(i)); the filter 0.5 z: u + 0.5 e shifted one ahead."""
    prob = load(tmp_path)
    lifted = lift(prob.sampled_plant(0.01), prob.trial_length(0.01))
    u, e = _signals(lifted, 1)
    np.testing.assert_allclose(prob.build_operator("P", 0.01).design(lifted).update(u, e), u + 5.0 * e, rtol=1e-14)


def test_unknown_design_names_are_listed(tmp_path):
    with pytest.raises(ProblemError, match=r"no design 'Q'; designs: P, PD, NOILC, H"):
        load(tmp_path).build_operator("Q", 0.01)


def test_design_cases_pass_the_reference_to_design(tmp_path):
    """A norm-optimal law with output bounds needs the reference at design time (tag requires_reference)."""
    text = BASE.replace('Q = 2.0\nR = 1e-5', 'Q = 2.0\nR = 1e-5\noutput_bounds = [-1.0, 1.0]')
    prob = load(tmp_path, text)
    (case,) = designs.design_cases(prob, T=0.01, design="NOILC")
    assert case.operator.tags().requires_reference
    t = case.lifted.t_output
    np.testing.assert_allclose(case.operator.reference_[:, 0], 0.5 * t - 0.25 * t**2, rtol=1e-12, atol=1e-15)


def test_check_case_reads_the_tags_against_closed_forms(tmp_path):
    """P-type on a plant of relative degree one: L0 = p I, so I - G L0 is lower triangular with 1 - p g1 on
    its diagonal (spectral radius |1 - p g1|, g1 the first Markov parameter); Suzuki's criterion
    sup |1 - p z G(z)| on a dense grid of scipy's ZOH model; the induced norm is numpy's 2-norm."""
    prob = load(tmp_path)
    rows = {r["design"]: r for r in map(designs.check_case, designs.design_cases(prob, T=0.01))}
    assert all(list(r)[:8] == ["design", "kind", "T", "N", "criterion", "spectral_radius", "induced_norm", "converges"]
               for r in rows.values())  # the old keys first, in their order
    assert all(set(designs.CHECK_KEYS) <= set(r) for r in rows.values())
    h = zoh_markov(0.01, 201)  # h[0] = 0: relative degree one, g1 = h[1]
    numd, dend, _ = sig.cont2discrete(([20.0], [1.0, 12.0, 20.0]), 0.01, method="zoh")
    numd = numd.ravel()
    p = rows["P"]
    np.testing.assert_allclose(p["spectral_radius"], abs(1 - 5.0 * h[1]), rtol=1e-9)
    z = np.exp(1j * np.linspace(0, np.pi, 200001))
    G = np.polyval(numd, z) / np.polyval(dend, z)
    np.testing.assert_allclose(p["criterion"], np.max(np.abs(1 - 5.0 * z * G)), rtol=1e-6)  # H(z) = p z
    Gl = sla.toeplitz(h[1:201], np.zeros(200))  # the lifted G: g_(i-j+1) below the diagonal
    np.testing.assert_allclose(p["induced_norm"], np.linalg.norm(np.eye(200) - 5.0 * Gl, 2), rtol=1e-9)
    # the verdicts: the spectral radius decides asymptotic convergence, the induced norm monotone convergence
    assert p["asymptotic"] == ("converges" if p["spectral_radius"] < 1 - MARGIN else "fails")
    assert p["monotone"] == ("converges" if p["induced_norm"] < 1 - MARGIN else "fails")
    assert p["converges"] is (p["asymptotic"] == "converges") and p["tolerance"] == MARGIN and p["plant"] == "model"
    assert f"spectral radius {p['spectral_radius']:.6g}" in p["reason"]
    # NormOptimal (unconstrained): linear, no learning filter -> the lifted criteria only
    assert rows["NOILC"]["criterion"] is None and rows["NOILC"]["induced_norm"] < 1 and rows["NOILC"]["converges"]
    # a constrained law: neither criterion applies
    bounded = load(tmp_path, BASE.replace('Q = 2.0\nR = 1e-5', 'Q = 2.0\nR = 1e-5\nbounds = [-2.0, 2.0]'))
    (case,) = designs.design_cases(bounded, T=0.01, design="NOILC")
    row = designs.check_case(case)
    assert not case.operator.tags().linear
    assert (row["criterion"], row["spectral_radius"], row["induced_norm"], row["converges"]) == (None, None, None, None)


# --------------------------------------------------------------------------- model, true plants, the controller
VERIFY = BASE.replace('[sampling]\nT = [0.01, 0.002]', '[sampling]\nT = 0.01').replace('[[design]]\nname = "P"', """[true_plant]
num = [30.0]
den = [1.0, 12.0, 20.0]

[[plant_set]]
name = "light"
num = [14.0]
den = [1.0, 12.0, 20.0]

[[plant_set]]
name = "heavy"
A = [[0.0, 1.0], [-20.0, -12.0]]
B = [[0.0], [1.0]]
C = [[36.0, 0.0]]

[[design]]
name = "P\"""", 1).replace('"design" = "assumed"', '"design" = "assumed"\n"true_plant" = "assumed"\n"plant_set" = "assumed"')


def _zoh(num, den, T=0.01):
    n, d, _ = sig.cont2discrete((num, den), T, method="zoh")
    return n.ravel(), d


def _p_criterion(num, den, p=5.0, T=0.01):
    """sup |1 - p z G(z)| of a ZOH-sampled G on a dense grid (numpy, from scipy's sampled polynomials)."""
    n, d = _zoh(num, den, T)
    z = np.exp(1j * np.linspace(0, np.pi, 200001))
    return np.max(np.abs(1 - p * z * np.polyval(n, z) / np.polyval(d, z)))


def test_verification_plants_are_sampled_and_named(tmp_path):
    prob = load(tmp_path, VERIFY)
    vs = prob.verification_plants(0.01)
    assert [(v.role, v.name) for v in vs] == [("true", "true plant"), ("set", "light"), ("set", "heavy")]
    for v, (num, den) in zip(vs, [([30.0], [1, 12, 20]), ([14.0], [1, 12, 20]), ([36.0], [1, 12, 20])], strict=True):
        n, d = _zoh(num, den)
        w = np.linspace(1.0, 300.0, 7)
        z = np.exp(1j * w * 0.01)
        np.testing.assert_allclose(v.plant.frequency_response(w)[:, 0, 0], np.polyval(n, z) / np.polyval(d, z), rtol=1e-9)
    assert [p.name for p in prob.true_plants(0.01)] == ["true plant", "light", "heavy"]


def test_check_problem_on_the_model_each_true_plant_and_the_worst_of_the_set(tmp_path):
    prob = load(tmp_path, VERIFY)
    rows = [r for r in designs.check_problem(prob, run=False) if r["design"] == "P"]
    by_plant = {r["plant"]: r for r in rows}
    assert list(by_plant) == ["model", "true plant", "light", "heavy", "worst of the set (2)"]
    crit = {"model": _p_criterion([20.0], [1, 12, 20]), "true plant": _p_criterion([30.0], [1, 12, 20]),
            "light": _p_criterion([14.0], [1, 12, 20]), "heavy": _p_criterion([36.0], [1, 12, 20])}
    for name, c in crit.items():
        np.testing.assert_allclose(by_plant[name]["criterion"], c, rtol=1e-6)
    worst = by_plant["worst of the set (2)"]
    np.testing.assert_allclose(worst["criterion"], max(crit["light"], crit["heavy"]), rtol=1e-6)
    # the law is designed on the model: on every plant the lifted map's diagonal is 1 - p g1 of THAT plant
    for name, num in [("model", 20.0), ("true plant", 30.0), ("heavy", 36.0)]:
        n, _ = _zoh([num], [1, 12, 20])
        np.testing.assert_allclose(by_plant[name]["spectral_radius"], abs(1 - 5.0 * n[1]), rtol=1e-9)
    assert worst["spectral_radius"] == max(by_plant["light"]["spectral_radius"], by_plant["heavy"]["spectral_radius"])
    assert worst["asymptotic"] in ("converges", "marginal", "fails") and worst["reason"]


def test_check_problem_with_a_run_gives_max_input(tmp_path):
    prob = load(tmp_path, VERIFY.replace('[[design]]\nname = "PD"', '[[design]]\nname = "PD0"', 1))
    rows = designs.check_problem(prob, design="NOILC")
    model = next(r for r in rows if r["plant"] == "model")
    (case,) = designs.design_cases(prob, design="NOILC")
    h = designs.run_case(case, prob.n_trials)
    np.testing.assert_allclose(model["max_input"], np.max(np.abs(h.u)), rtol=1e-12)
    assert model["input_growth"] is False and model["diverged_at"] is None


PID_LOOP = BASE.replace('[sampling]\nT = [0.01, 0.002]', """[controller]
kind = "PID"
kp = 2.0
ki = 1.0
learn_at = "reference"

[sampling]
T = 0.01""").replace('"design" = "assumed"', '"design" = "assumed"\n"controller" = "assumed"')


def test_a_controller_closes_the_loop_around_the_model(tmp_path):
    """learn_at = "reference": y = G C / (1 + G C) v, sampled as a whole with a zero-order hold; against
    python-control's feedback and c2d."""
    import control as ct

    prob = load(tmp_path, PID_LOOP)
    loop = prob.sampled_plant(0.01)
    G = ct.tf([20.0], [1.0, 12.0, 20.0])
    C = ct.tf([2.0, 1.0], [1.0, 0.0])
    ref = ct.c2d(ct.feedback(G * C, 1), 0.01, method="zoh")
    w = np.linspace(0.5, 300.0, 9)
    np.testing.assert_allclose(loop.frequency_response(w)[:, 0, 0], ref(np.exp(1j * w * 0.01)), rtol=1e-8)
    assert loop.learn_at == "reference" and loop.dt == 0.01



FIR = """
[problem]
name = "fir"

[plant]
num = [0.01]
den = [1.0, -0.99]
dt = 0.01

[trial]
N = 200

[reference]
kind = "step"

[[design]]
name = "2-lead FIR"
kind = "Filter"
num = [17.0, 66.17, -82.17]
den = [1.0]

[sources]
"plant" = "assumed"
"trial" = "assumed"
"reference" = "assumed"
"design" = "assumed: (z - 0.99)(0.17 z + 0.83) / 0.01"
"""


def test_check_case_shows_a_converging_two_lead_fir_as_converging(tmp_path):
    """H G = 0.17 z + 0.83 on b/(z - a): the criterion is 2 * 0.17 (closed form) < 1, the finite trial's induced
    norm exceeds 1 (the non-causal filter truncated at the trial's end) and the spectral radius is below 1: the
    row says converges (the old all-bounds-below-1 rule said it fails) and not monotone, with the reason why."""
    (case,) = designs.design_cases(load(tmp_path, FIR))
    row = designs.check_case(case)
    np.testing.assert_allclose(row["criterion"], 0.34, rtol=1e-8)
    assert row["induced_norm"] > 1.1 and row["spectral_radius"] < 0.4
    assert (row["asymptotic"], row["monotone"], row["converges"]) == ("converges", "fails", True)
    assert "does not bound the induced norm of a non-causal law" in row["reason"]
