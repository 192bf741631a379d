"""No silent wrong number (issue 13, section 5): verdicts within MARGIN of 1 are marginal, guards cannot be
switched off, and sampling periods that make a model numerically meaningless are refused.

References are closed forms: a static plant G = g with an FIR gain H = h has sup |1 - H G| = |1 - h g| at every
frequency; the lifted map of G = I, L0 = l I is (1 - l) I (spectral radius and induced norm 1 - l); Kim and Bien's
rho = |1 - gamma C B| for one input; the ZOH of a pole s is exp(s T).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench import Plant, PType, kim_bien_conditions, learning_criterion, lift, lifted_criteria, run_trials
from workbench.exceptions import (
    ArgumentTypeError,
    DimensionError,
    NonFiniteError,
    OutOfRangeError,
    SamplingPeriodError,
    UnstableSystemError,
)
from workbench.filters import LearningFilter
from workbench.verdict import MARGIN

DT = 0.01
#: A distance from 1 well inside MARGIN (1e-6) and far above rounding (1e-16).
TINY = 1e-9


# ---------------------------------------------------------------------------- marginal, never satisfied
@pytest.mark.parametrize(("h", "state", "satisfied"), [
    (0.5, "satisfied", True),           # |1 - 0.5| = 0.5
    (TINY, "marginal", False),          # 1 - 1e-9: below 1, but within MARGIN
    (-TINY, "marginal", False),         # 1 + 1e-9
    (2.0 + 10 * MARGIN, "violated", False),  # |1 - h| = 1 + 1e-5
])
def test_criterion_within_margin_of_one_is_marginal(h, state, satisfied):
    plant = Plant.from_tf([1.0], [1.0], dt=DT)  # G = 1
    res = learning_criterion(plant, LearningFilter.from_fir([h], 0, DT), method="grid")
    assert res.value == pytest.approx(abs(1.0 - h), rel=1e-12)
    assert res.state == state and res.satisfied is satisfied
    if state == "marginal":
        assert "marginal" in repr(res)


@pytest.mark.parametrize(("gain", "state"), [(0.5, "converges"), (TINY, "marginal"), (-TINY, "marginal"),
                                             (-1e-3, "fails")])
def test_lifted_criteria_within_margin_of_one_are_marginal(gain, state):
    n = 6
    G = np.eye(n)
    crit = lifted_criteria(G, gain * np.eye(n))
    assert crit.spectral_radius == pytest.approx(abs(1.0 - gain), rel=1e-13)
    assert crit.induced_norm == pytest.approx(abs(1.0 - gain), rel=1e-13)
    assert crit.asymptotic_state == crit.monotone_state == state
    assert crit.asymptotic is crit.monotone is (state == "converges")


def test_lifted_criteria_full_matrix_near_one():
    # a non-triangular map with eigenvalues 1 - 1e-9 and 0.3 (similarity of a diagonal matrix): "eig" path
    rng = np.random.default_rng(3)
    S = rng.standard_normal((2, 2)) + 2 * np.eye(2)
    M = S @ np.diag([1.0 - TINY, 0.3]) @ np.linalg.inv(S)
    crit = lifted_criteria(np.eye(2), np.eye(2) - M)
    assert crit.method == "eig"
    assert crit.spectral_radius == pytest.approx(1.0 - TINY, abs=1e-13)
    assert crit.asymptotic_state == "marginal" and not crit.asymptotic


@pytest.mark.parametrize(("rho", "state"), [(0.5, "satisfied"), (1.0 - TINY, "marginal"), (1.0 + 1e-3, "violated")])
def test_kim_bien_within_margin_of_one_is_marginal(rho, state):
    plant = Plant.from_tf([0.5], [1.0, -0.2], DT)  # A = 0.2, B = 1, C = 0.5: C B = 0.5
    cb = float((plant.C @ plant.B)[0, 0])
    gamma = (1.0 - rho) / cb  # rho = |1 - gamma C B|
    cond = kim_bien_conditions(plant, gamma, 0.0, 0.0, 0.0, 50)
    assert cond.rho == pytest.approx(rho, abs=1e-15)
    assert cond.state == state and cond.satisfied is (state == "satisfied")
    if state != "satisfied":
        assert math.isnan(cond.lambda_bound)


# ---------------------------------------------------------------------------- plant stability
def test_pole_within_margin_of_the_unit_circle_is_marginal():
    # the roots of (z - (1 - 1e-12)): modulus below 1, so a strict < 1 called it stable
    p = Plant.from_tf([1.0], np.poly([1.0 - 1e-12, 0.5]), dt=DT, name="near")
    assert float(np.max(np.abs(p.poles()))) < 1.0
    assert not p.is_stable() and p.stability == "marginal"
    assert p.is_stable(margin=0.0)  # the explicit strict test is still available
    np.testing.assert_allclose(np.abs(p.unstable_poles()), [1.0 - 1e-12], rtol=1e-9)
    with pytest.raises(UnstableSystemError, match=r"Plant 'near' is unstable"):
        p.require_stable("test")
    assert Plant.from_tf([1.0], np.poly([0.9]), dt=DT).stability == "stable"
    assert Plant.from_tf([1.0], np.poly([1.1]), dt=DT).stability == "unstable"
    # continuous: an integrator computed as -1e-17 is marginal; the margin scales with the fastest pole
    c = Plant.from_ss(np.diag([-1e-17, -1e3]), np.ones(2), np.ones((1, 2)))
    assert not c.is_stable() and c.stability == "marginal"
    assert Plant.from_tf([1.0], [1.0, 1.0]).stability == "stable"


@pytest.mark.parametrize("margin", [-0.1, float("nan"), True, "0.1"])
def test_bad_stability_margin(margin):
    p = Plant.from_tf([1.0], [1.0, -0.5], dt=DT)
    with pytest.raises((OutOfRangeError, ArgumentTypeError), match="margin"):
        p.is_stable(margin=margin)


# ---------------------------------------------------------------------------- parameters that switch a guard off
def _run(threshold):
    plant = Plant.from_tf([0.5], [1.0, -0.2], DT)
    lifted = lift(plant, 20)
    return run_trials(lifted, PType(1.0), np.ones((20, 1)), 3, divergence_threshold=threshold)


@pytest.mark.parametrize(("threshold", "cls", "fragment"), [
    (float("nan"), NonFiniteError, "divergence_threshold is NaN, which would switch the divergence guard off"),
    (-1.0, OutOfRangeError, r"divergence_threshold must be > 0 .*got -1\.0"),
    (0.0, OutOfRangeError, r"divergence_threshold must be > 0"),
    (True, ArgumentTypeError, r"divergence_threshold must be a positive real number \(or inf\); got bool"),
    ("1e12", ArgumentTypeError, r"divergence_threshold must be a positive real number"),
])
def test_divergence_threshold_refused(threshold, cls, fragment):
    with pytest.raises(cls, match=fragment):
        _run(threshold)


def test_divergence_threshold_inf_still_runs():
    # G L0 = 0.5 (C B = 0.5, gain 1): e_k(0) = 0.5^k at the first sample, a closed form
    h = _run(float("inf"))
    np.testing.assert_allclose(h.e[:, 0, 0], [1.0, 0.5, 0.25], rtol=1e-12)
    assert h.diverged_at is None


def test_dt_true_is_not_a_period():
    with pytest.raises(ArgumentTypeError, match=r"dt must be a sampling period .* got the bool True"):
        Plant.from_tf([1.0], [1.0, -0.5], dt=True)
    with pytest.raises(ArgumentTypeError, match=r"discretize: T must be a sampling period .* bool True"):
        Plant.from_tf([1.0], [1.0, 1.0]).discretize(True)


@pytest.mark.parametrize("num", [[], [[]], [[1.0], []]])
def test_empty_numerator(num):
    with pytest.raises(DimensionError, match=r"num(\[\d\])? (is an empty polynomial|must be a polynomial or a non-empty)"):
        Plant.from_tf(num, [1.0, 1.0])


def test_sampling_period_too_small():
    p = Plant.from_tf([1.0], [1.0, 3.0, 2.0])  # poles -1, -2: the fastest |s| = 2
    with pytest.raises(SamplingPeriodError, match=r"too small .*\|s\| = 2 rad/s.*every pole maps to exp\(s T\) = 1"
                       r" within rounding .*choose T >= 5e-11 s"):
        p.discretize(1e-300)
    # just above the bound the sampled pole keeps its distance from 1: 1 - exp(-2 T) ~ 2 T, to 1e-5 relative
    T = 1e-9
    d = p.discretize(T)
    np.testing.assert_allclose(np.sort(1.0 - np.abs(d.poles())), -np.expm1(-np.array([1.0, 2.0]) * T), rtol=1e-5)
    # within MARGIN of the unit circle (1 - 2e-9): marginal, as a mode that contracts by 2e-9 per sample
    assert d.stability == "marginal" and not d.is_stable() and d.is_stable(margin=0.0)
    assert p.discretize(1e-3).stability == "stable"


def test_sampling_period_too_large():
    p = Plant.from_tf([1.0], [1.0, 1.0])  # pole -1
    with pytest.raises(SamplingPeriodError, match=r"too large .*every pole maps to 0 .*choose T <= 36\s?s"):
        p.discretize(1e3)
    np.testing.assert_allclose(p.discretize(30.0).poles(), [math.exp(-30.0)], rtol=1e-10)
    # an integrator keeps a pole at 1: a long period is still a model
    integ = Plant.from_tf([1.0], [1.0, 1.0, 0.0]).discretize(1e3)
    np.testing.assert_allclose(np.sort(np.abs(integ.poles())), [0.0, 1.0], atol=1e-12)
    with pytest.raises(SamplingPeriodError, match=r"grows by exp\(800\) per sample.*overflow"):
        Plant.from_tf([1.0], [1.0, -1.0]).discretize(800.0)


def test_sampling_period_rule_also_for_tustin():
    with pytest.raises(SamplingPeriodError, match="too small"):
        Plant.from_tf([1.0], [1.0, 1.0]).discretize(1e-300, method="tustin")


def test_coefficients_whose_squares_overflow_are_refused():
    with pytest.raises(OutOfRangeError, match=r"num divided by the leading coefficient of den has a coefficient of"
                       r" magnitude 1e\+308, beyond 1e\+150"):
        Plant.from_tf([1e308], [1.0, 12.0, 20.0])
    with pytest.raises(OutOfRangeError, match=r"Plant: A has an entry of magnitude 1e\+200, beyond 1e\+150"):
        Plant.from_ss([[1e200]], [[1.0]], [[1.0]], dt=DT)
    # an unstable pole sampled just inside the bound: exp(300) ~ 1.9e130 is a valid (if extreme) model
    np.testing.assert_allclose(Plant.from_tf([1.0], [1.0, -1.0]).discretize(300.0).poles(), [math.exp(300.0)],
                               rtol=1e-10)


def test_lifted_criteria_and_kim_bien_refuse_what_would_hang_or_reach_lapack():
    with pytest.raises(NonFiniteError, match=r"lifted_criteria: G holds NaN or inf"):
        lifted_criteria(np.array([[np.nan]]), np.eye(1))
    with pytest.raises(NonFiniteError, match=r"lifted_criteria: L0 holds NaN or inf"):
        lifted_criteria(np.eye(2), np.full((2, 2), np.inf))
    cont = Plant.from_tf([1.0], [1.0, 1.0])
    with pytest.raises(OutOfRangeError, match=r"kim_bien_conditions: horizon \(T, s\) must be > 0; got -1"):
        kim_bien_conditions(cont, 0.5, 1.0, 0.0, 0.0, -1.0)
