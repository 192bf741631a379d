"""Verdicts: three states with a tolerance, against closed forms of designs where the criteria disagree."""

from __future__ import annotations

import numpy as np
import pytest

from tests.reference import lifted_plant
from workbench import Plant, PType, learning_criterion, lift, lifted_criteria, run_trials
from workbench.exceptions import ArgumentError, NonFiniteError, OutOfRangeError
from workbench.operators import FilterOperator
from workbench.verdict import MARGIN, Verdict, asymptotic_verdict, classify, combined_reason, monotone_verdict


# --------------------------------------------------------------------------- the margin
@pytest.mark.parametrize("value", [1.0 - 1e-15, 1.0, 1.0 + 1e-15, 1.0 - 0.99 * MARGIN, 1.0 + 0.99 * MARGIN])
def test_values_within_the_margin_of_one_are_marginal(value):
    assert classify(value) == "marginal"
    assert asymptotic_verdict(spectral_radius=value).state == "marginal"
    assert monotone_verdict(induced_norm=value).state == "marginal"
    assert asymptotic_verdict(spectral_radius=value).converges is None


@pytest.mark.parametrize("value, state", [(1.0 - 2 * MARGIN, "converges"), (1.0 + 2 * MARGIN, "fails"), (0.0, "converges"),
                                          (np.inf, "fails")])
def test_values_beyond_the_margin_decide(value, state):
    assert classify(value) == state
    assert asymptotic_verdict(spectral_radius=value).state == state


def test_a_zero_tolerance_is_the_strict_comparison():
    assert classify(1.0 - 1e-15, tolerance=0.0) == "converges" and classify(1.0 + 1e-15, tolerance=0.0) == "fails"
    assert classify(1.0, tolerance=0.0) == "marginal"


def test_the_reason_states_the_value_the_bound_and_the_tolerance():
    v = asymptotic_verdict(spectral_radius=0.98)
    assert isinstance(v, Verdict) and (v.value, v.tolerance, v.criterion) == (0.98, MARGIN, "spectral radius")
    assert v.reason == "spectral radius 0.98 < 1 - 1e-06: converges"
    m = monotone_verdict(induced_norm=3.1)
    assert m.reason == "induced norm 3.1 > 1 + 1e-06: not monotone, a transient grows first"
    assert "1 - 7.19e-09 within 1e-06 of 1: marginal" in asymptotic_verdict(spectral_radius=1 - 7.19e-9).reason
    both = combined_reason(v, m)
    assert both.startswith(v.reason + "; " + m.reason) and "converges after a transient growth" in both


def test_bad_values_are_refused_naming_the_argument():
    with pytest.raises(NonFiniteError, match="spectral_radius is NaN"):
        asymptotic_verdict(spectral_radius=float("nan"))
    with pytest.raises(OutOfRangeError, match="induced_norm must be >= 0"):
        monotone_verdict(induced_norm=-0.1)
    with pytest.raises(OutOfRangeError, match=r"tolerance must be a finite number in \[0, 1\); got -1"):
        classify(0.5, tolerance=-1)
    with pytest.raises(ArgumentError, match="needs spectral_radius= or criterion="):
        asymptotic_verdict()


# --------------------------------------------------------------------------- the criteria disagree
A, B, DT = 0.9, 0.1, 0.01
FO = Plant.from_tf([B], [1.0, -A], DT)  # G(z) = b / (z - a), relative degree 1
GAIN = 5.0


def test_criterion_above_one_but_induced_norm_below_one_on_a_short_trial():
    r"""P-type with gain 5 on b/(z - a): 1 - g z G = ((1 - g b) z - a)/(z - a) peaks at z = 1 with
    |1 - g b/(1 - a)| = 4; on N = 2 samples, M = [[1 - g b, 0], [-g a b, 1 - g b]], whose norm is
    (sqrt(c^2 + 4 d^2) + |c|)/2 with d = 1 - g b = 0.5, c = g a b = 0.45."""
    op = PType(GAIN).design(lift(FO, 2))
    crit = learning_criterion(FO, op.filter_).value
    np.testing.assert_allclose(crit, abs(1 - GAIN * B / (1 - A)), rtol=1e-8)
    lc = lifted_criteria(lift(FO, 2).G, op.lifted_matrices()[0])
    d, c = 1 - GAIN * B, GAIN * A * B
    np.testing.assert_allclose(lc.spectral_radius, d, rtol=1e-14)
    np.testing.assert_allclose(lc.induced_norm, (np.sqrt(c**2 + 4 * d**2) + c) / 2, rtol=1e-12)
    asym = asymptotic_verdict(spectral_radius=lc.spectral_radius, criterion=crit, causal=True, N=2)
    mono = monotone_verdict(induced_norm=lc.induced_norm, criterion=crit, causal=True, N=2)
    assert (asym.state, mono.state) == ("converges", "converges")
    assert "long-trial condition" in asym.reason and "over this 2-sample trial the spectral radius decides" in asym.reason
    assert "bounds the induced norm of a causal law from above" in mono.reason and "not on a long one" in mono.reason
    # on a long trial the induced norm approaches the criterion (bounded by it): not monotone there
    long = lifted_criteria(lift(FO, 300).G, PType(GAIN).design(lift(FO, 300)).lifted_matrices()[0])
    assert 3.9 < long.induced_norm <= crit * (1 + 1e-9)
    assert monotone_verdict(induced_norm=long.induced_norm, criterion=crit, causal=True).state == "fails"


A2, ALPHA, N2 = 0.99, 0.17, 200
FO2 = Plant.from_tf([1 - A2], [1.0, -A2], DT)


def _two_lead_fir():
    r"""H(z) = (z - a)(alpha z + 1 - alpha)/b leads by 2 samples, so H G = alpha z + 1 - alpha and
    |1 - H G| = alpha |1 - z| <= 2 alpha = 0.34 (at z = -1)."""
    num = np.polymul([1.0, -A2], [ALPHA, 1 - ALPHA]) / (1 - A2)
    return num, FilterOperator(num=num.tolist(), den=[1.0]).design(lift(FO2, N2))


def test_a_two_lead_fir_with_criterion_below_one_is_not_monotone_but_converges():
    num, op = _two_lead_fir()
    crit = learning_criterion(FO2, op.filter_).value
    np.testing.assert_allclose(crit, 2 * ALPHA, rtol=1e-8)
    # the lifted map by hand: u(i) += c2 e(i + 1) + c1 e(i) + c0 e(i - 1) (e(i) = dy(i + 1)), errors outside are 0
    c2, c1, c0 = num
    L = c2 * np.eye(N2, k=1) + c1 * np.eye(N2) + c0 * np.eye(N2, k=-1)
    G = lifted_plant(FO2.A, FO2.B, FO2.C, N2, r=1)
    M = np.eye(N2) - G @ L
    lc = lifted_criteria(lift(FO2, N2).G, op.lifted_matrices()[0])
    np.testing.assert_allclose(lc.induced_norm, np.linalg.norm(M, 2), rtol=1e-10)
    np.testing.assert_allclose(lc.spectral_radius, np.max(np.abs(np.linalg.eigvals(M))), rtol=1e-8)
    assert lc.induced_norm > 1.1 and lc.spectral_radius < 0.4
    asym = asymptotic_verdict(spectral_radius=lc.spectral_radius, criterion=crit, causal=False, N=N2)
    mono = monotone_verdict(induced_norm=lc.induced_norm, criterion=crit, causal=False, N=N2)
    assert (asym.state, mono.state) == ("converges", "fails")
    assert "does not bound the induced norm of a non-causal law" in mono.reason
    # and it converges: the error falls by orders of magnitude over the trials
    h = run_trials(lift(FO2, N2), op, np.ones((N2, 1)), 40)
    assert h.l2_error[-1] < 1e-8 * h.l2_error[0]


def test_the_criterion_alone_decides_only_as_the_long_trial_view():
    v = asymptotic_verdict(criterion=0.5)
    assert v.state == "converges" and v.criterion == "frequency criterion" and "long-trial" in v.reason
    assert monotone_verdict(criterion=0.5, causal=True).state == "converges"
