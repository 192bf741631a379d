r"""Suzuki et al., Table 3 and Fig. 4(a): learning with the position signal only.

G(z) = b0 (z - b1)(z - b2) / ((z - c1)(z - c2)(z - c3))   (eq. (20))
H(z) = (z - d1)(z - d2) / (e0 (z - e1))                     (eq. (21), leads by one sample)

Table 3 values at T = 2, 12 and 30 ms, with two misprints corrected (see
/work/shared/papers/README.md): b0 at 12 ms is 9.19e-5 (printed 9.19e-6, which is e0 at 2 ms)
and b2 at 30 ms is -4.81e-4 (printed -4.81e4). The paper's claims (section 3.2, Fig. 4(a)):
the criterion (15) sup |1 - H G| < 1 fails at T = 2 ms, in the high-frequency range, and
holds at the larger sampling periods.

The reference evaluates the factored forms directly on a dense grid (200 001 points on
[0, pi/T], then two zoomed grids around the best point); nothing of the workbench is used for it.
Values measured when this test was written (exact method and reference agree to ~1e-12):

    T = 2 ms:  sup = 2.31027 at w = 1570.80 rad/s = pi/T  (NOT satisfied)
    T = 12 ms: sup = 0.993421 at w = 83.790 rad/s          (satisfied, barely)
    T = 30 ms: sup = 0.881256 at w = 53.515 rad/s          (satisfied)

The bands asserted below on these numbers are only a regression guard; the independent
comparison is the check.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.reference import dense_sup
from workbench import LearningFilter, Plant, learning_criterion

pytestmark = pytest.mark.paper

TABLE3 = {
    0.002: dict(b0=1.86e-6, b1=-2.05, b2=-0.103, c=(0.865 + 0.149j, 0.865 - 0.149j, 0.0968),
                d1=0.475, d2=0.807, e0=9.19e-6, e1=-0.899),
    0.012: dict(b0=9.19e-5, b1=-0.981, b2=-0.00425, c=(0.546 + 0.449j, 0.546 - 0.449j, 0.0156),
                d1=0.0114, d2=0.276, e0=2.12e-4, e1=-0.536),
    0.030: dict(b0=4.68e-4, b1=-0.642, b2=-4.81e-4, c=(0.279 + 0.511j, 0.279 - 0.511j, 0.00378),
                d1=1.61e-6, d2=0.040, e0=7.58e-4, e1=-0.250),
}
PRINTED = {0.012: ("b0", 9.19e-6), 0.030: ("b2", -4.81e4)}  # the misprints, for the DC check

# regression bands only (see the module docstring)
BANDS = {0.002: (2.2, 2.4), 0.012: (0.990, 0.997), 0.030: (0.87, 0.89)}


def G_of(p):
    c1, c2, c3 = p["c"]
    return lambda z: p["b0"] * (z - p["b1"]) * (z - p["b2"]) / ((z - c1) * (z - c2) * (z - c3))


def H_of(p):
    return lambda z: (z - p["d1"]) * (z - p["d2"]) / (p["e0"] * (z - p["e1"]))


def build(T, p):
    num = p["b0"] * np.poly([p["b1"], p["b2"]])
    den = np.real(np.poly(list(p["c"])))
    plant = Plant.from_tf(num, den, T, name=f"Suzuki joint, T={T * 1e3:g} ms")
    H = LearningFilter.from_tf(np.poly([p["d1"], p["d2"]]), p["e0"] * np.poly([p["e1"]]), T, name="eq. (21)")
    return plant, H


def reference(T, p):
    G, H = G_of(p), H_of(p)
    f = lambda w: np.abs(1 - H(np.exp(1j * w * T)) * G(np.exp(1j * w * T)))  # noqa: E731
    return dense_sup(f, 0.0, np.pi / T), f


@pytest.mark.parametrize("T", sorted(TABLE3), ids=lambda T: f"{T * 1e3:g}ms")
def test_criterion_exact_matches_independent_dense_grid(T):
    p = TABLE3[T]
    plant, H = build(T, p)
    assert H.lead == 1
    (ref, w_ref), f = reference(T, p)
    ex = learning_criterion(plant, H, method="exact")
    gr = learning_criterion(plant, H, method="grid")
    assert ex.value == pytest.approx(ref, rel=1e-6)
    assert gr.value == pytest.approx(ref, rel=1e-6)
    assert f(np.array([ex.frequency]))[0] == pytest.approx(ref, rel=1e-6)
    lo, hi = BANDS[T]
    assert lo < ex.value < hi  # regression guard only


def test_position_learning_fails_at_2ms_near_nyquist():
    T = 0.002
    p = TABLE3[T]
    (ref, w_ref), _ = reference(T, p)
    assert ref > 1  # the independent evaluation supports the claim ...
    assert w_ref == pytest.approx(np.pi / T, rel=0.01)  # ... at high frequency
    res = learning_criterion(*build(T, p))
    assert not res.satisfied and res.value > 1
    assert res.frequency == pytest.approx(np.pi / T, rel=0.01)
    # only the high-frequency range fails (from about 0.86 pi/T on); at low frequency H inverts a
    # model of G: |1 - H G| is about 0.005 at w = 0
    _, f = reference(T, p)
    assert np.all(f(np.linspace(0, 0.8 * np.pi / T, 2000)) < 1)
    assert f(np.array([0.0]))[0] < 0.01


@pytest.mark.parametrize("T", [0.012, 0.030], ids=["12ms", "30ms"])
def test_position_learning_holds_at_larger_sampling_periods(T):
    p = TABLE3[T]
    (ref, _), _ = reference(T, p)
    assert ref < 1
    res = learning_criterion(*build(T, p))
    assert res.satisfied and res.value < 1


def test_unstable_sampling_zero_at_2ms_only():
    """Eq. (20): at 2 ms, b1 = -2.05 is outside the unit circle (section 3.1); not at 12 or 30 ms."""
    for T, p in TABLE3.items():
        plant, _ = build(T, p)
        z = plant.zeros().invariant
        np.testing.assert_allclose(np.sort(z.real), np.sort([p["b1"], p["b2"]]), rtol=1e-8)
        assert (np.max(np.abs(z)) > 1) == (T == 0.002)


@pytest.mark.parametrize("T", [0.012, 0.030], ids=["12ms", "30ms"])
def test_corrected_values_make_h_invert_g_at_dc_and_printed_ones_do_not(T):
    """H is the inverse of a model of G, so |1 - H(1) G(1)| is small; the printed digits break that."""
    p = TABLE3[T]
    assert abs(1 - H_of(p)(1.0) * G_of(p)(1.0)) < 0.01
    key, printed = PRINTED[T]
    q = dict(p, **{key: printed})
    assert abs(1 - H_of(q)(1.0) * G_of(q)(1.0)) > 0.5
