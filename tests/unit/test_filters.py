"""Unit tests of workbench.filters.LearningFilter: construction, leads, frequency and impulse
responses, the causal part, and the lifted (trial) matrix against hand-built references.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig
from hypothesis import given
from hypothesis import strategies as st

from workbench import DimensionError, LearningFilter, NonFiniteError, Plant, TimeDomainError, lift, vec
from workbench.exceptions import ArgumentError, ArgumentTypeError, CapabilityError, OutOfRangeError

DT = 0.01
W = np.linspace(0.1, 0.99 * np.pi / DT, 31)

# Suzuki et al.'s eq. (21): H(z) = (z - d1)(z - d2) / (e0 (z - e1)), lead one
D1, D2, E0, E1 = -0.9, 0.4, 0.05, 0.8


def _suzuki() -> LearningFilter:
    num = np.poly([D1, D2])
    den = E0 * np.poly([E1])
    return LearningFilter.from_tf(num, den, DT, name="inverse")


def _suzuki_taps(n: int) -> np.ndarray:
    """Closed form of the impulse response of z^-1 H(z), a power series in q = z^-1:
    (1 - (d1 + d2) q + d1 d2 q^2) / (e0 (1 - e1 q))."""
    k = np.arange(n)
    c = E1**k
    c[1:] -= (D1 + D2) * E1 ** (k[1:] - 1)
    c[2:] += D1 * D2 * E1 ** (k[2:] - 2)
    return c / E0


def _fir_reference(taps, lead: int, shift: int, N: int) -> np.ndarray:
    """The lifted matrix of z^lead sum_q c_q z^-q: tap c_q on the diagonal l - i = lead - shift - q."""
    L = np.zeros((N, N))
    for q, c in enumerate(taps):
        L += c * np.eye(N, k=lead - shift - q)
    return L


def _noncausal_reference(c: np.ndarray, m: int, N: int) -> np.ndarray:
    """Entry (i, l) = c[i - l + m] where that index is in range, built with explicit loops."""
    L = np.zeros((N, N))
    for i in range(N):
        for col in range(N):
            k = i - col + m
            if 0 <= k < c.size:
                L[i, col] = c[k]
    return L


# ---------------------------------------------------------------------------- construction
class TestConstruction:
    def test_from_tf_single_channel(self):
        F = _suzuki()
        assert F.channels == 1
        assert F.dt == DT and F.name == "inverse"
        np.testing.assert_allclose(F.num[0], [1.0, -(D1 + D2), D1 * D2], rtol=1e-15)
        np.testing.assert_allclose(F.den[0], [E0, -E0 * E1], rtol=1e-15)
        assert F.leads == [1] and F.lead == 1
        assert "lead 1" in repr(F)

    def test_arrays_are_read_only(self):
        F = _suzuki()
        with pytest.raises(ValueError):
            F.num[0][0] = 2.0

    def test_leading_zeros_are_trimmed(self):
        F = LearningFilter.from_tf([0.0, 0.0, 1.0, 2.0], [0.0, 1.0, -0.5], DT)
        np.testing.assert_array_equal(F.num[0], [1.0, 2.0])
        np.testing.assert_array_equal(F.den[0], [1.0, -0.5])
        assert F.leads == [0] and F.lead == 0

    @pytest.mark.parametrize(
        ("num", "den", "leads", "lead"),
        [
            ([1.0, 0.0, 0.0], [1.0], [2], 2),  # z^2
            ([1.0], [1.0, -0.5], [-1], 0),  # a strictly causal filter has lead 0
            ([2.0], [1.0], [0], 0),
            ([[1.0, 0.0, 0.0, 0.0], [1.0]], [1.0, 0.2], [2, -1], 2),
        ],
    )
    def test_leads(self, num, den, leads, lead):
        F = LearningFilter.from_tf(num, den, DT)
        assert F.leads == leads
        assert F.lead == lead

    def test_two_channels_shared_denominator(self):
        F = LearningFilter.from_tf([[1.0, -0.5], [2.0, 0.0, 0.3]], [1.0, -0.2], DT)
        assert F.channels == 2
        np.testing.assert_array_equal(F.den[0], F.den[1])
        assert F.leads == [0, 1] and F.lead == 1

    def test_two_channels_own_denominators(self):
        F = LearningFilter.from_tf([[1.0], [1.0, 0.0]], [[1.0, -0.5], [1.0, 0.3, 0.1]], DT)
        np.testing.assert_array_equal(F.den[1], [1.0, 0.3, 0.1])
        assert F.leads == [-1, -1] and F.lead == 0

    def test_two_channels_as_array(self):
        F = LearningFilter.from_tf(np.array([[1.0, 2.0], [3.0, 4.0]]), [1.0, 0.0], DT)
        assert F.channels == 2
        np.testing.assert_array_equal(F.num[1], [3.0, 4.0])

    def test_poles_and_stability(self):
        F = _suzuki()
        np.testing.assert_allclose(F.poles()[0], [E1], rtol=1e-14)
        assert F.is_stable()
        assert not LearningFilter.from_tf([1.0], [1.0, -1.01], DT).is_stable()
        assert LearningFilter.from_fir([1.0, 2.0], 1, DT).is_stable()  # FIR: poles at 0 or none
        G = LearningFilter.from_tf([[1.0], [1.0]], [[1.0, -0.5], [1.0, 0.0, 1.0]], DT)
        np.testing.assert_allclose(np.sort(np.abs(G.poles()[1])), [1.0, 1.0], rtol=1e-12)
        assert not G.is_stable()


class TestFromFir:
    @pytest.mark.parametrize("lead", [0, 1, 2, 5])
    def test_frequency_response_is_the_fir_sum(self, lead):
        taps = np.array([0.5, -1.0, 2.0, 0.25])
        F = LearningFilter.from_fir(taps, lead=lead, dt=DT)
        assert F.lead == lead
        z = np.exp(1j * W * DT)
        ref = z**lead * sum(c * z ** (-q) for q, c in enumerate(taps))
        np.testing.assert_allclose(F.frequency_response(W)[:, 0, 0], ref, rtol=1e-12)

    def test_impulse_response_is_the_taps(self):
        taps = [0.5, -1.0, 2.0]
        F = LearningFilter.from_fir(taps, lead=1, dt=DT)
        np.testing.assert_allclose(F.impulse_response(6)[:, 0], [0.5, -1.0, 2.0, 0.0, 0.0, 0.0], atol=1e-15)

    def test_two_channels(self):
        taps = np.array([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]])
        F = LearningFilter.from_fir(taps, lead=1, dt=DT)
        assert F.channels == 2
        z = np.exp(1j * W * DT)
        H = F.frequency_response(W)
        for j in range(2):
            ref = z * sum(c * z ** (-q) for q, c in enumerate(taps[j]))
            np.testing.assert_allclose(H[:, 0, j], ref, rtol=1e-12)

    def test_zero_channel(self):
        F = LearningFilter.from_fir([[1.0, 2.0], [0.0, 0.0]], lead=1, dt=DT)
        np.testing.assert_array_equal(F.frequency_response(W)[:, 0, 1], 0.0)
        np.testing.assert_array_equal(F.impulse_response(5)[:, 1], 0.0)

    def test_lead_must_be_an_integer(self):
        with pytest.raises(DimensionError, match="lead"):
            LearningFilter.from_fir([1.0], lead=1.5, dt=DT)
        with pytest.raises(DimensionError, match="lead"):
            LearningFilter.from_fir([1.0], lead=True, dt=DT)

    def test_non_finite_taps(self):
        with pytest.raises(NonFiniteError, match="taps"):
            LearningFilter.from_fir([1.0, np.nan], lead=0, dt=DT)


class TestValidation:
    def test_nan(self):
        with pytest.raises(NonFiniteError, match=r"num\[0\]"):
            LearningFilter.from_tf([1.0, np.nan], [1.0], DT)
        with pytest.raises(NonFiniteError, match=r"den\[0\]"):
            LearningFilter.from_tf([1.0], [1.0, np.inf], DT)

    def test_zero_polynomials(self):
        with pytest.raises(DimensionError, match=r"num\[0\]"):
            LearningFilter.from_tf([0.0], [1.0], DT)
        with pytest.raises(DimensionError, match=r"den\[1\]"):
            LearningFilter.from_tf([[1.0], [1.0]], [[1.0], [0.0, 0.0]], DT)

    def test_denominator_count(self):
        with pytest.raises(DimensionError, match="denominator"):
            LearningFilter.from_tf([[1.0], [1.0], [1.0]], [[1.0], [1.0]], DT)

    def test_two_dimensional_polynomial(self):
        with pytest.raises(DimensionError, match=r"num\[0\]"):
            LearningFilter.from_tf([[[1.0]]], [1.0], DT)

    @pytest.mark.parametrize(("dt", "error"), [(0.0, OutOfRangeError), (-0.1, OutOfRangeError), (np.nan, NonFiniteError)])
    def test_dt(self, dt, error):
        with pytest.raises(error, match="dt"):
            LearningFilter.from_tf([1.0], [1.0], dt)

    def test_apply_shape(self):
        F = LearningFilter.from_tf([[1.0], [1.0]], [1.0], DT)
        with pytest.raises(DimensionError, match=r"\be\b"):
            F.apply(np.ones(5))
        with pytest.raises(DimensionError, match=r"\be\b"):
            F.apply(np.ones((5, 3)))
        with pytest.raises(NonFiniteError, match=r"\be\b"):
            F.apply(np.full((5, 2), np.nan))

    @pytest.mark.parametrize(("N", "error"), [(0, OutOfRangeError), (-3, OutOfRangeError), (2.5, ArgumentTypeError)])
    def test_lifted_N(self, N, error):
        with pytest.raises(error, match=r"\bN\b"):
            _suzuki().lifted(N)

    def test_impulse_response_n(self):
        with pytest.raises(OutOfRangeError, match=r"\bn\b"):
            _suzuki().impulse_response(0)


# ---------------------------------------------------------------------------- responses
class TestFrequencyResponse:
    def test_suzuki_closed_form(self):
        F = _suzuki()
        z = np.exp(1j * W * DT)
        ref = (z - D1) * (z - D2) / (E0 * (z - E1))
        H = F.frequency_response(W)
        assert H.shape == (W.size, 1, 1)
        np.testing.assert_allclose(H[:, 0, 0], ref, rtol=1e-12)

    def test_equals_scipy_freqz(self):
        # z^lead * (the causal part in powers of z^-1), evaluated by scipy
        num, den = [2.0, -1.0, 0.3, 0.1], [1.5, -0.6]
        F = LearningFilter.from_tf(num, den, DT)
        assert F.lead == 2
        b, a = np.array(num), np.array([1.5, -0.6, 0.0, 0.0])  # z^-2 H in powers of z^-1
        _, h = sig.freqz(b, a, worN=W * DT)
        np.testing.assert_allclose(F.frequency_response(W)[:, 0, 0], np.exp(2j * W * DT) * h, rtol=1e-12)

    def test_two_channels(self):
        F = LearningFilter.from_tf([[1.0, -0.5], [2.0, 0.0, 0.3]], [[1.0, -0.2], [1.0, 0.4]], DT)
        z = np.exp(1j * W * DT)
        H = F.frequency_response(W)
        assert H.shape == (W.size, 1, 2)
        np.testing.assert_allclose(H[:, 0, 0], (z - 0.5) / (z - 0.2), rtol=1e-12)
        np.testing.assert_allclose(H[:, 0, 1], (2 * z**2 + 0.3) / (z + 0.4), rtol=1e-12)

    def test_evaluate(self):
        F = _suzuki()
        z = np.array([2.0, -1.5j, 0.3 + 0.4j])
        ref = (z - D1) * (z - D2) / (E0 * (z - E1))
        np.testing.assert_allclose(F.evaluate(z)[:, 0, 0], ref, rtol=1e-13)


class TestImpulseResponse:
    def test_suzuki_closed_form(self):
        F = _suzuki()
        c = F.impulse_response(40)
        assert c.shape == (40, 1)
        np.testing.assert_allclose(c[:, 0], _suzuki_taps(40), rtol=1e-12, atol=1e-14)

    def test_equals_scipy_dimpulse(self):
        # z^-lead H as a proper transfer function in z; dimpulse gives its impulse response
        num, den = [1.0, 0.2, -0.3, 0.05], [2.0, -1.0, 0.1]
        F = LearningFilter.from_tf(num, den, DT)
        assert F.lead == 1
        # (dt = 1 for scipy: its time grid for dt = 0.01 can come out one sample short)
        _, (h,) = sig.dimpulse((num, np.polymul(den, [1.0, 0.0]), 1.0), n=30)
        np.testing.assert_allclose(F.impulse_response(30)[:, 0], h[:, 0], rtol=1e-12, atol=1e-14)

    def test_strictly_causal_filter_is_not_shifted(self):
        # lead 0 for H = 1/(z - 0.5): c = (0, 1, 0.5, 0.25, ...)
        F = LearningFilter.from_tf([1.0], [1.0, -0.5], DT)
        ref = np.r_[0.0, 0.5 ** np.arange(9)]
        np.testing.assert_allclose(F.impulse_response(10)[:, 0], ref, rtol=1e-14)

    def test_two_channels_use_the_common_lead(self):
        # channel 0 leads by 0, channel 1 by 2: both are delayed by lead = 2
        F = LearningFilter.from_tf([[1.0], [1.0, 0.0, 0.0]], [1.0], DT)
        c = F.impulse_response(5)
        np.testing.assert_allclose(c[:, 0], [0.0, 0.0, 1.0, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(c[:, 1], [1.0, 0.0, 0.0, 0.0, 0.0], atol=1e-15)


class TestCausalPart:
    @pytest.mark.parametrize(
        ("num", "den"),
        [
            (np.poly([D1, D2]), E0 * np.poly([E1])),
            ([1.0, 0.0, 0.0], [1.0]),
            ([0.3, -0.1], [1.0, -0.7, 0.1]),
            ([2.0], [1.0]),
        ],
    )
    def test_frequency_response_is_delayed_H(self, num, den):
        F = LearningFilter.from_tf(num, den, DT)
        P = F.causal_part()
        assert isinstance(P, Plant) and P.dt == DT and (P.nu, P.ny) == (1, 1)
        z = np.exp(1j * W * DT)
        ref = z ** (-F.lead) * np.polyval(num, z) / np.polyval(den, z)
        np.testing.assert_allclose(P.frequency_response(W)[:, 0, 0], ref, rtol=1e-10)

    def test_markov_parameters_are_the_impulse_response(self):
        F = _suzuki()
        h = F.causal_part().markov(30)[:, 0, 0]
        np.testing.assert_allclose(h, _suzuki_taps(30), rtol=1e-11, atol=1e-13)

    def test_two_channels(self):
        nums = [[1.0, -0.5], [2.0, 0.0, 0.3]]
        dens = [[1.0, -0.2], [1.0, 0.4]]
        F = LearningFilter.from_tf(nums, dens, DT)
        P = F.causal_part()
        assert (P.nu, P.ny) == (2, 1)
        z = np.exp(1j * W * DT)
        G = P.frequency_response(W)
        for j in range(2):
            ref = z ** (-1) * np.polyval(nums[j], z) / np.polyval(dens[j], z)
            np.testing.assert_allclose(G[:, 0, j], ref, rtol=1e-10)
        # and a simulation of it is the sum of the two filtered channels (lfilter reference)
        e = np.random.default_rng(0).standard_normal((25, 2))
        y = P.simulate(e).y[:, 0]
        ref_y = sig.lfilter([0.0, 1.0, -0.5], [1.0, -0.2], e[:, 0]) + sig.lfilter(
            [2.0, 0.0, 0.3], [1.0, 0.4, 0.0], e[:, 1]
        )
        np.testing.assert_allclose(y, ref_y, rtol=1e-11, atol=1e-12)


# ---------------------------------------------------------------------------- the lifted filter
class TestLifted:
    @pytest.mark.parametrize("lead", [0, 1, 3])
    @pytest.mark.parametrize("shift", [0, 1, 2, 5])
    def test_fir_taps_on_the_diagonals(self, lead, shift):
        taps = np.array([1.0, -2.0, 0.5, 0.25])
        F = LearningFilter.from_fir(taps, lead=lead, dt=DT)
        N = 9
        L = F.lifted(N, shift)
        assert L.shape == (N, N)
        np.testing.assert_allclose(L, _fir_reference(taps, lead, shift, N), rtol=0, atol=1e-15)

    def test_pure_lead_shifts_the_error(self):
        # H = z: du(i) = e(i + 1), the last sample has no future error (taken as zero)
        F = LearningFilter.from_tf([1.0, 0.0], [1.0], DT)
        e = np.arange(1.0, 7.0)
        np.testing.assert_allclose(F.apply(e)[:, 0], [2.0, 3.0, 4.0, 5.0, 6.0, 0.0], atol=0)
        np.testing.assert_allclose(F.lifted(6) @ e, [2.0, 3.0, 4.0, 5.0, 6.0, 0.0], atol=0)
        # with shift 1 (a plant of relative degree 1), H = z acts as the identity on e(i) = y(i + 1)
        np.testing.assert_allclose(F.lifted(6, shift=1), np.eye(6), atol=0)

    @pytest.mark.parametrize("shift", [0, 1, 2, 4])
    def test_suzuki_against_closed_form(self, shift):
        F = _suzuki()
        N = 15
        m = F.lead - shift
        ref = _noncausal_reference(_suzuki_taps(N + max(m, 0)), m, N)
        np.testing.assert_allclose(F.lifted(N, shift), ref, rtol=1e-12, atol=1e-13)

    @pytest.mark.parametrize("shift", [0, 1, 2, 4])
    def test_apply_equals_lifted(self, shift):
        F = _suzuki()
        N = 30
        e = np.random.default_rng(shift).standard_normal(N)
        ref = _noncausal_reference(_suzuki_taps(N + max(F.lead - shift, 0)), F.lead - shift, N) @ e
        out = F.apply(e, shift)
        assert out.shape == (N, 1)
        np.testing.assert_allclose(out[:, 0], ref, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(out[:, 0], F.lifted(N, shift) @ e, rtol=1e-11, atol=1e-11)

    def test_two_channel_rows(self):
        nums = [[1.0, -0.5], [2.0, 0.0, 0.3]]
        dens = [[1.0, -0.2], [1.0, 0.4]]
        F = LearningFilter.from_tf(nums, dens, DT)
        N, shift = 12, 1
        L = F.lifted(N, shift)
        assert L.shape == (N, 2 * N)
        m = F.lead - shift
        # each channel: impulse response of z^-lead H_j by scipy, columns interleaved sample-major
        for j, (n_j, d_j) in enumerate(zip(nums, dens, strict=True)):
            _, (h,) = sig.dimpulse((n_j, np.polymul(d_j, [1.0, 0.0]), 1.0), n=N + max(m, 0))
            ref = _noncausal_reference(h[:, 0], m, N)
            np.testing.assert_allclose(L[:, j::2], ref, rtol=1e-12, atol=1e-14)
        E = np.random.default_rng(1).standard_normal((N, 2))
        np.testing.assert_allclose(F.apply(E, shift)[:, 0], L @ vec(E), rtol=1e-11, atol=1e-12)

    def test_two_channel_fir(self):
        taps = np.array([[1.0, 2.0, 3.0], [-1.0, 0.5, 0.25]])
        F = LearningFilter.from_fir(taps, lead=1, dt=DT)
        N = 8
        L = F.lifted(N, shift=0)
        for j in range(2):
            np.testing.assert_allclose(L[:, j::2], _fir_reference(taps[j], 1, 0, N), atol=1e-15)

    def test_shift_beyond_the_lead_delays(self):
        # shift > lead: the filter uses only past error, m = lead - shift < 0
        F = LearningFilter.from_fir([1.0], lead=0, dt=DT)
        np.testing.assert_allclose(F.lifted(5, shift=2), np.eye(5, k=-2), atol=0)
        e = np.arange(1.0, 6.0)
        np.testing.assert_allclose(F.apply(e, shift=2)[:, 0], [0.0, 0.0, 1.0, 2.0, 3.0], atol=0)

    @given(
        taps=st.lists(st.floats(-2, 2, allow_nan=False), min_size=1, max_size=6),
        lead=st.integers(0, 4),
        shift=st.integers(0, 4),
        N=st.integers(1, 12),
        seed=st.integers(0, 2**32 - 1),
    )
    def test_random_fir(self, taps, lead, shift, N, seed):
        F = LearningFilter.from_fir(taps, lead=lead, dt=DT)
        ref = _fir_reference(taps, lead, shift, N)
        np.testing.assert_allclose(F.lifted(N, shift), ref, rtol=1e-12, atol=1e-14)
        e = np.random.default_rng(seed).standard_normal(N)
        np.testing.assert_allclose(F.apply(e, shift)[:, 0], ref @ e, rtol=1e-10, atol=1e-12)

    def test_filter_cancels_plant_in_the_lifted_domain(self):
        # Suzuki's idea: H = 1/G for a plant of relative degree one gives H G = I on a trial
        G = Plant.from_tf([0.5, -0.2], [1.0, -1.1, 0.3], dt=DT)  # zero at 0.4, r = 1
        F = LearningFilter.from_tf([1.0, -1.1, 0.3], [0.5, -0.2], DT)  # lead 1
        N = 20
        Gl = lift(G, N).G
        np.testing.assert_allclose(F.lifted(N, shift=1) @ Gl, np.eye(N), rtol=0, atol=1e-10)


# ---------------------------------------------------------------------------- Q-filters and python-control
class TestQFilter:
    def _butter(self, order, cutoff, dt=DT):
        return sig.butter(order, cutoff, fs=1.0 / dt)

    def test_causal_spec_is_scipys_butterworth(self):
        from workbench.filters import q_filter

        Q = q_filter({"cutoff": 7.0, "order": 3, "zero_phase": False}, DT)
        b, a = self._butter(3, 7.0)
        N = 40
        x = np.random.default_rng(0).standard_normal((N, 1))
        np.testing.assert_allclose(Q.apply(x)[:, 0], sig.lfilter(b, a, x[:, 0]), rtol=0, atol=1e-13)
        assert Q.is_causal and not Q.zero_phase
        # the -3 dB point is the cutoff
        assert abs(Q.frequency_response([2 * np.pi * 7.0])[0, 0, 0]) == pytest.approx(2**-0.5, rel=1e-9)

    def test_zero_phase_is_forward_backward_and_FtF(self):
        from workbench.filters import q_filter

        Q = q_filter({"cutoff": 7.0, "order": 3}, DT)  # zero_phase defaults to True
        b, a = self._butter(3, 7.0)
        N = 50
        x = np.random.default_rng(1).standard_normal((N, 1))
        want = sig.lfilter(b, a, sig.lfilter(b, a, x[:, 0])[::-1])[::-1]  # forward, then backward, from rest
        np.testing.assert_allclose(Q.apply(x)[:, 0], want, rtol=0, atol=1e-13)
        imp = np.zeros(N)
        imp[0] = 1.0
        F = sla.toeplitz(sig.lfilter(b, a, imp), np.zeros(N))
        np.testing.assert_allclose(Q.lifted(N), F.T @ F, rtol=0, atol=1e-14)
        np.testing.assert_allclose(Q.lifted(N) @ x[:, 0], Q.apply(x)[:, 0], rtol=0, atol=1e-13)
        assert not Q.is_causal
        # |F|^2 on the unit circle: real, 1 at DC, 1/2 at the cutoff
        r = Q.frequency_response([0.0, 2 * np.pi * 7.0])[:, 0, 0]
        np.testing.assert_allclose(r, [1.0, 0.5], rtol=1e-9, atol=1e-12)
        with pytest.raises(ArgumentError, match="zero-phase"):
            Q.lifted(N, shift=1)

    def test_filters_and_control_systems_pass_through(self):
        import control as ct

        from workbench.filters import q_filter

        f = LearningFilter.from_fir([0.25, 0.5, 0.25], lead=1, dt=DT)
        assert q_filter(f, DT) is f
        b, a = self._butter(2, 5.0)
        g = q_filter(ct.tf(b, a, DT), DT)
        np.testing.assert_allclose(g.num[0], b, rtol=1e-12)
        with pytest.raises(TimeDomainError, match="dt"):
            q_filter(f, 2 * DT)

    @pytest.mark.parametrize("spec, err, match", [
        ({"cutoff": 5.0}, ArgumentError, "order"),
        ({"cutoff": 5.0, "order": 2, "zerophase": True}, ArgumentError, "unknown key"),
        ({"cutoff": 50.0, "order": 2}, OutOfRangeError, "Nyquist"),
        ({"cutoff": -1.0, "order": 2}, OutOfRangeError, "cutoff"),
        ({"cutoff": "5 Hz", "order": 2}, ArgumentTypeError, "cutoff"),
        ({"cutoff": 5.0, "order": 0}, OutOfRangeError, "order"),
        ({"cutoff": 5.0, "order": 2.5}, ArgumentTypeError, "order"),
        ({"cutoff": 5.0, "order": 2, "zero_phase": "yes"}, ArgumentTypeError, "zero_phase"),
    ])
    def test_bad_specs_name_the_key(self, spec, err, match):
        from workbench.filters import q_filter

        with pytest.raises(err, match=match):
            q_filter(spec, DT)

    def test_bad_filters(self):
        from workbench.filters import q_filter

        with pytest.raises(DimensionError, match="one-channel"):
            q_filter(LearningFilter.from_fir([[1.0], [0.5]], lead=0, dt=DT), DT)
        with pytest.raises(ArgumentTypeError, match="q_filter must be"):
            q_filter([1.0, 0.5], DT)
        with pytest.raises(DimensionError, match="zero-phase filter has one channel"):
            LearningFilter((np.ones(1), np.ones(1)), (np.ones(1), np.ones(1)), DT, zero_phase=True)


class TestControlInterop:
    def test_round_trip_and_responses_match_python_control(self):
        import control as ct

        for f in (_suzuki(), LearningFilter.from_fir([0.5, 0.2, -0.1], lead=2, dt=DT),
                  LearningFilter.from_fir([[1.0, -0.5], [0.2, 0.1]], lead=1, dt=DT)):
            sys = f.to_control()
            assert isinstance(sys, ct.TransferFunction) and sys.dt == DT and sys.ninputs == f.channels
            z = np.exp(1j * W * DT)
            want = np.stack([[sys[0, j](zk) for j in range(f.channels)] for zk in z])  # python-control's own
            np.testing.assert_allclose(f.frequency_response(W)[:, 0, :], want, rtol=1e-10)
            back = LearningFilter.from_control(sys)
            np.testing.assert_allclose(back.frequency_response(W), f.frequency_response(W), rtol=1e-12)
            assert back.leads == f.leads

    def test_from_state_space_and_refusals(self):
        import control as ct

        ss = ct.ss([[0.5]], [[1.0]], [[2.0]], [[1.0]], DT)  # (z + 1.5) / (z - 0.5)
        f = LearningFilter.from_control(ss)
        np.testing.assert_allclose(f.evaluate([2.0])[0, 0, 0], 3.5 / 1.5, rtol=1e-12)
        with pytest.raises(TimeDomainError, match="continuous"):
            LearningFilter.from_control(ct.tf([1.0], [1.0, 1.0]))
        with pytest.raises(TimeDomainError, match="unspecified"):
            LearningFilter.from_control(ct.tf([1.0], [1.0, 0.5], True))
        with pytest.raises(DimensionError, match="one output"):
            LearningFilter.from_control(ct.tf([[[1.0]], [[1.0]]], [[[1.0, 0.5]], [[1.0, 0.5]]], DT))
        with pytest.raises(ArgumentTypeError, match="TransferFunction"):
            LearningFilter.from_control([1.0, 0.5])
        from workbench.filters import q_filter

        with pytest.raises(CapabilityError, match="zero-phase"):
            q_filter({"cutoff": 5.0, "order": 2}, DT).to_control()


@pytest.mark.parametrize("seed", range(6))
def test_recursive_filter_equals_scipy_lfilter(seed):
    """Our difference-equation filter (convolution + banded forward substitution) against scipy.signal.lfilter,
    on random stable filters of orders 0..5 with a[0] != 1 and trailing zeros in a."""
    from workbench.filters import recursive_filter

    rng = np.random.default_rng(seed)
    order = seed
    poles = rng.uniform(0.2, 0.95, order) * np.exp(1j * rng.uniform(0, np.pi, order))
    poles = np.concatenate([poles[: order // 2], poles[: order // 2].conj(), np.abs(poles[order // 2: order])])
    a = np.atleast_1d(np.real(np.poly(poles))) * rng.uniform(0.5, 2.0)
    a = np.concatenate([a, np.zeros(seed % 2)])
    b = rng.standard_normal(rng.integers(1, 5))
    x = rng.standard_normal(3000)
    ref = sig.lfilter(b, a, x)
    np.testing.assert_allclose(recursive_filter(b, a, x), ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    assert recursive_filter(b, a, np.zeros(0)).shape == (0,)
