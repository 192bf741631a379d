"""Unit tests of workbench.plants: constructors, sampling, poles and zeros, Markov parameters,
relative degree, frequency response, simulation and input validation.

Every number is checked against an independent reference: a closed form, scipy.signal or
python-control (with slycot for the zeros of non-square systems).
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig
from hypothesis import given

from tests.strategies import stable_discrete_plants
from workbench import (
    DimensionError,
    ImproperError,
    NonFiniteError,
    Plant,
    PlantZeros,
    TimeDomainError,
    UnstableSystemError,
)
from workbench.exceptions import ArgumentError, ArgumentTypeError, ChoiceError, OutOfRangeError

W = np.logspace(-2, 2, 41)  # rad/s, continuous plants
T = 0.05
W_D = np.linspace(0.05, 0.99 * np.pi / T, 37)  # rad/s, below Nyquist for T

# a third-order continuous plant without cancellations
NUM3 = [2.0, 3.0, 7.0]
DEN3 = [1.0, 4.0, 6.0, 3.0]


def _fr_control(sys, w):
    """python-control's complex response, shape (len(w), ny, nu)."""
    resp = ct.frequency_response(sys, np.asarray(w, dtype=float))
    g = np.asarray(resp.complex)
    if g.ndim == 1:  # SISO
        g = g[:, None, None]
    else:
        g = np.moveaxis(g, -1, 0)
    return g


def _assert_rel(actual, desired, rtol):
    """Relative agreement, with the absolute floor scaled to the largest entry."""
    desired = np.asarray(desired)
    scale = np.max(np.abs(desired)) if desired.size else 1.0
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * scale)


def _sorted(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((np.round(z.imag, 8), np.round(z.real, 8)))]


# ---------------------------------------------------------------------------- constructors
class TestFromSS:
    def test_matrices_are_stored_as_given(self):
        A = [[0.0, 1.0], [-2.0, -3.0]]
        B = [[0.0], [1.0]]
        C = [[1.0, 0.0]]
        p = Plant.from_ss(A, B, C, [[0.5]], dt=None, name="p")
        np.testing.assert_array_equal(p.A, A)
        np.testing.assert_array_equal(p.B, B)
        np.testing.assert_array_equal(p.C, C)
        np.testing.assert_array_equal(p.D, [[0.5]])
        assert (p.nx, p.nu, p.ny) == (2, 1, 1)
        assert p.dt is None and not p.is_discrete
        assert p.name == "p"

    def test_defaults_and_promotion(self):
        # 1-D B and C, D omitted
        p = Plant.from_ss(np.diag([0.1, 0.2]), [1.0, 2.0], [3.0, 4.0], dt=0.1)
        assert p.B.shape == (2, 1) and p.C.shape == (1, 2) and p.D.shape == (1, 1)
        np.testing.assert_array_equal(p.B[:, 0], [1.0, 2.0])
        np.testing.assert_array_equal(p.D, np.zeros((1, 1)))
        assert p.dt == 0.1 and p.is_discrete

    def test_scalar_D_is_broadcast(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0], [2.0]], 0.25, dt=1.0)
        np.testing.assert_array_equal(p.D, [[0.25], [0.25]])

    def test_arrays_are_read_only_copies(self):
        A = np.array([[0.5]])
        p = Plant.from_ss(A, [[1.0]], [[1.0]], dt=1.0)
        A[0, 0] = 0.9
        assert p.A[0, 0] == 0.5
        with pytest.raises(ValueError):
            p.A[0, 0] = 1.0

    def test_frequency_response_equals_control(self):
        rng = np.random.default_rng(0)
        A = rng.standard_normal((4, 4)) - 4 * np.eye(4)
        B = rng.standard_normal((4, 1))
        C = rng.standard_normal((2, 4))
        D = rng.standard_normal((2, 1))
        p = Plant.from_ss(A, B, C, D)
        _assert_rel(p.frequency_response(W), _fr_control(ct.ss(A, B, C, D), W), 1e-10)

    def test_to_control_round_trip(self):
        rng = np.random.default_rng(1)
        A, B = rng.standard_normal((3, 3)), rng.standard_normal((3, 1))
        C, D = rng.standard_normal((2, 3)), rng.standard_normal((2, 1))
        p = Plant.from_ss(A, B, C, D, dt=0.2)
        sys = p.to_control()
        assert sys.dt == 0.2
        np.testing.assert_array_equal(sys.A, A)
        np.testing.assert_array_equal(sys.D, D)
        back = Plant.from_control(sys)
        assert back.allclose(p, rtol=0, atol=0)
        assert Plant.from_ss(A, B, C, D).to_control().dt == 0

    def test_allclose(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=0.1)
        assert p.allclose(Plant.from_ss([[0.5 + 1e-12]], [[1.0]], [[1.0]], dt=0.1))
        assert not p.allclose(Plant.from_ss([[0.6]], [[1.0]], [[1.0]], dt=0.1))
        assert not p.allclose(Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=0.2))
        assert not p.allclose(Plant.from_ss(np.eye(2) * 0.5, [1.0, 0], [1.0, 0], dt=0.1))

    def test_output_and_with_name(self):
        p = Plant.from_ss(np.diag([0.1, 0.2]), [1.0, 1.0], [[1.0, 0.0], [0.0, 1.0]], dt=0.1, name="a")
        q = p.output(1)
        assert q.ny == 1 and q.name == "a" and q.dt == 0.1
        np.testing.assert_array_equal(q.C, [[0.0, 1.0]])
        assert p.with_name("b").name == "b"
        assert p.with_name("b").allclose(p, rtol=0)
        assert "2 states" in repr(p) and "discrete" in repr(p)


class TestFromTF:
    def test_siso_frequency_response_equals_control(self):
        p = Plant.from_tf(NUM3, DEN3)
        assert p.nx == 3 and p.dt is None
        _assert_rel(p.frequency_response(W), _fr_control(ct.tf(NUM3, DEN3), W), 1e-10)

    def test_biproper_and_non_monic(self):
        num, den = [3.0, 1.0, 2.0], [2.0, 5.0, 4.0]
        p = Plant.from_tf(num, den)
        np.testing.assert_allclose(p.D, [[1.5]], rtol=1e-15)
        _assert_rel(p.frequency_response(W), _fr_control(ct.tf(num, den), W), 1e-10)

    def test_leading_zeros_are_ignored(self):
        p = Plant.from_tf([0.0, 0.0, 1.0, 2.0], [0.0, 1.0, 3.0, 5.0])
        assert p.nx == 2
        _assert_rel(p.frequency_response(W), _fr_control(ct.tf([1, 2], [1, 3, 5]), W), 1e-10)

    def test_discrete(self):
        num, den = [0.3, -0.1], [1.0, -1.2, 0.5]
        p = Plant.from_tf(num, den, dt=T)
        assert p.dt == T
        _assert_rel(p.frequency_response(W_D), _fr_control(ct.tf(num, den, T), W_D), 1e-10)

    def test_two_outputs_over_common_denominator(self):
        den = [1.0, 10.0, 31.0, 30.0]
        nums = [[1.0, 1.0], [1.0, 5.0, 4.0]]
        p = Plant.from_tf(nums, den)
        assert (p.ny, p.nu, p.nx) == (2, 1, 3)
        ref = ct.tf([[nums[0]], [nums[1]]], [[den], [den]])
        _assert_rel(p.frequency_response(W), _fr_control(ref, W), 1e-10)

    def test_two_outputs_as_array(self):
        p = Plant.from_tf(np.array([[0.0, 1.0], [1.0, 0.0]]), [1.0, 2.0, 1.0])  # 1/(s+1)^2, s/(s+1)^2
        assert p.ny == 2
        s = 1j * W
        ref = np.stack([1 / (s + 1) ** 2, s / (s + 1) ** 2], axis=1)[:, :, None]
        _assert_rel(p.frequency_response(W), ref, 1e-12)

    def test_static_gain(self):
        p = Plant.from_tf([3.0], [2.0], dt=0.1)
        assert p.nx == 0
        np.testing.assert_allclose(p.D, [[1.5]], rtol=1e-15)
        np.testing.assert_allclose(p.frequency_response([0.1, 1.0, 3.0])[:, 0, 0], 1.5, rtol=1e-15)
        assert p.relative_degree == 0
        np.testing.assert_allclose(p.markov(3)[:, 0, 0], [1.5, 0.0, 0.0], atol=0)

    def test_closed_form_first_order(self):
        a, k = 3.0, 2.0
        p = Plant.from_tf([k], [1.0, a])
        s = 1j * W
        _assert_rel(p.frequency_response(W)[:, 0, 0], k / (s + a), 1e-12)

    def test_improper_raises(self):
        with pytest.raises(ImproperError, match=r"num\[0\]"):
            Plant.from_tf([1.0, 0.0, 0.0], [1.0, 1.0])
        with pytest.raises(ImproperError, match=r"num\[1\]"):
            Plant.from_tf([[1.0], [1.0, 2.0, 3.0]], [1.0, 1.0])

    def test_zero_denominator_raises(self):
        with pytest.raises(DimensionError, match="den"):
            Plant.from_tf([1.0], [0.0, 0.0])

    def test_nan_raises(self):
        with pytest.raises(NonFiniteError, match="den"):
            Plant.from_tf([1.0], [1.0, np.nan])
        with pytest.raises(NonFiniteError, match=r"num\[0\]"):
            Plant.from_tf([np.inf], [1.0, 1.0])


class TestFromControl:
    def test_from_tf_continuous(self):
        sys = ct.tf(NUM3, DEN3)
        p = Plant.from_control(sys, name="g")
        assert p.dt is None and p.name == "g"
        _assert_rel(p.frequency_response(W), _fr_control(sys, W), 1e-10)

    def test_from_tf_discrete(self):
        sys = ct.tf([0.2, 0.1], [1.0, -1.1, 0.3], T)
        p = Plant.from_control(sys)
        assert p.dt == T
        _assert_rel(p.frequency_response(W_D), _fr_control(sys, W_D), 1e-10)

    def test_from_ss_keeps_matrices(self):
        rng = np.random.default_rng(2)
        A, B = rng.standard_normal((3, 3)), rng.standard_normal((3, 1))
        C, D = rng.standard_normal((2, 3)), np.zeros((2, 1))
        sys = ct.ss(A, B, C, D, 0.01)
        p = Plant.from_control(sys)
        np.testing.assert_array_equal(p.A, A)
        np.testing.assert_array_equal(p.B, B)
        np.testing.assert_array_equal(p.C, C)
        assert p.dt == 0.01
        _assert_rel(p.frequency_response(W), _fr_control(sys, W), 1e-10)

    def test_unspecified_sampling_period_raises(self):
        with pytest.raises(TimeDomainError, match="dt"):
            Plant.from_control(ct.tf([1.0], [1.0, -0.5], True))

    def test_wrong_type_raises(self):
        with pytest.raises(TypeError, match="sys"):
            Plant.from_control((np.eye(1), np.eye(1), np.eye(1), np.eye(1)))


# ---------------------------------------------------------------------------- input validation
class TestValidation:
    @pytest.mark.parametrize(
        ("kwargs", "name"),
        [
            ({"A": np.ones((2, 3)), "B": np.ones((2, 1)), "C": np.ones((1, 2))}, "A"),
            ({"A": np.eye(2), "B": np.ones((3, 1)), "C": np.ones((1, 2))}, "B"),
            ({"A": np.eye(2), "B": np.ones((2, 1)), "C": np.ones((1, 3))}, "C"),
            ({"A": np.eye(2), "B": np.ones((2, 1)), "C": np.ones((1, 2)), "D": np.ones((2, 2))}, "D"),
            ({"A": np.eye(2), "B": np.ones((2, 1)), "C": np.ones((2, 2)), "D": [1.0, 2.0, 3.0]}, "D"),
        ],
    )
    def test_mismatched_shapes_name_the_argument(self, kwargs, name):
        with pytest.raises(DimensionError, match=rf"\b{name}\b"):
            Plant.from_ss(**kwargs)

    def test_no_outputs_raises(self):
        with pytest.raises(DimensionError, match="output"):
            Plant.from_ss(np.eye(2), np.ones((2, 1)), np.zeros((0, 2)))

    @pytest.mark.parametrize("name", ["A", "B", "C", "D"])
    def test_non_finite_names_the_argument(self, name):
        m = {"A": np.eye(2) * 0.5, "B": np.ones((2, 1)), "C": np.ones((1, 2)), "D": np.zeros((1, 1))}
        m[name] = m[name].copy()
        m[name].flat[0] = np.nan
        with pytest.raises(NonFiniteError, match=rf"\b{name}\b"):
            Plant.from_ss(**m)

    def test_non_numeric_raises(self):
        with pytest.raises(DimensionError, match="A"):
            Plant.from_ss("abc", [[1.0]], [[1.0]])

    @pytest.mark.parametrize(("dt", "error"), [(0.0, OutOfRangeError), (-1.0, OutOfRangeError), (np.nan, NonFiniteError)])
    def test_bad_dt(self, dt, error):
        with pytest.raises(error, match="dt"):
            Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=dt)

    def test_output_index(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=1.0)
        with pytest.raises(DimensionError, match="output index"):
            p.output(1)
        with pytest.raises(DimensionError, match="output index"):
            p.output(-1)

    @pytest.mark.parametrize(("n", "error"), [(0, OutOfRangeError), (-1, OutOfRangeError), (2.0, ArgumentTypeError),
                                              (True, ArgumentTypeError)])
    def test_markov_needs_positive_int(self, n, error):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=1.0)
        with pytest.raises(error, match="markov"):
            p.markov(n)

    def test_frequency_response_w(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=1.0)
        with pytest.raises(DimensionError, match="w"):
            p.frequency_response(np.ones((2, 2)))
        with pytest.raises(NonFiniteError, match="w"):
            p.frequency_response([1.0, np.nan])

    def test_zero_transfer_function_has_no_relative_degree(self):
        p = Plant.from_ss(np.diag([0.5, 0.2]), [[1.0], [0.0]], [[0.0, 1.0]], dt=1.0)
        with pytest.raises(DimensionError, match="zero transfer function"):
            _ = p.relative_degree


# ---------------------------------------------------------------------------- sampling
class TestDiscretize:
    def test_equals_scipy_cont2discrete_and_control_c2d(self):
        rng = np.random.default_rng(3)
        A = rng.standard_normal((4, 4)) - 2 * np.eye(4)
        B = rng.standard_normal((4, 1))
        C = rng.standard_normal((2, 4))
        D = rng.standard_normal((2, 1))
        p = Plant.from_ss(A, B, C, D, name="x").discretize(0.07)
        Ad, Bd, Cd, Dd, dt = sig.cont2discrete((A, B, C, D), 0.07, method="zoh")
        assert p.dt == 0.07 and dt == 0.07 and p.name == "x"
        np.testing.assert_allclose(p.A, Ad, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(p.B, Bd, rtol=1e-12, atol=1e-14)
        np.testing.assert_array_equal(p.C, Cd)
        np.testing.assert_array_equal(p.D, Dd)
        sysd = ct.c2d(ct.ss(A, B, C, D), 0.07, method="zoh")
        np.testing.assert_allclose(p.A, sysd.A, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(p.B, sysd.B, rtol=1e-12, atol=1e-14)
        w = np.linspace(0.05, 0.99 * np.pi / 0.07, 37)
        _assert_rel(p.frequency_response(w), _fr_control(sysd, w), 1e-10)

    def test_closed_form_double_integrator(self):
        p = Plant.from_ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]]).discretize(0.3)
        np.testing.assert_allclose(p.A, [[1.0, 0.3], [0.0, 1.0]], rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(p.B, [[0.045], [0.3]], rtol=1e-14, atol=1e-15)

    def test_closed_form_first_order_lag(self):
        a, k, h = 2.0, 5.0, 0.1
        p = Plant.from_tf([k], [1.0, a]).discretize(h)
        e = np.exp(-a * h)
        # G(z) = k (1 - e^{-ah}) / (a (z - e^{-ah}))
        z = np.exp(1j * W_D * h)
        _assert_rel(p.frequency_response(W_D)[:, 0, 0], k * (1 - e) / (a * (z - e)), 1e-12)
        np.testing.assert_allclose(p.poles(), [e], rtol=1e-14)

    def test_multi_input(self):
        rng = np.random.default_rng(4)
        A, B = rng.standard_normal((3, 3)) - np.eye(3), rng.standard_normal((3, 2))
        C = rng.standard_normal((2, 3))
        p = Plant.from_ss(A, B, C).discretize(0.2)
        Ad, Bd, *_ = sig.cont2discrete((A, B, C, np.zeros((2, 2))), 0.2)
        np.testing.assert_allclose(p.A, Ad, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(p.B, Bd, rtol=1e-12, atol=1e-14)

    def test_discrete_plant_raises(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=0.1, name="pd")
        with pytest.raises(TimeDomainError, match="discretize"):
            p.discretize(0.1)

    def test_bad_period_and_method(self):
        p = Plant.from_tf([1.0], [1.0, 1.0])
        with pytest.raises(OutOfRangeError, match=r"\bT\b"):
            p.discretize(-0.1)
        with pytest.raises(NonFiniteError, match=r"\bT\b"):
            p.discretize(np.nan)
        with pytest.raises(ChoiceError, match="method.*'zoh' or 'tustin'.*'foh'"):
            p.discretize(0.1, method="foh")

    @pytest.mark.parametrize("T", [0.01, 0.3])
    def test_tustin_equals_scipy_and_the_bilinear_map(self, T):
        # against scipy's bilinear transform of the same realisation, and against the closed form
        # C_d(z) = C(s) at s = (2/T)(z - 1)/(z + 1) on the unit circle
        p = Plant.from_tf(NUM3, DEN3)
        d = p.discretize(T, method="tustin")
        Ad, Bd, Cd, Dd, _ = sig.cont2discrete((p.A, p.B, p.C, p.D), T, method="bilinear")
        for mine, ref in ((d.A, Ad), (d.B, Bd), (d.C, Cd), (d.D, Dd)):
            np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-14)
        z = np.exp(1j * W_D * T)
        s = 2 / T * (z - 1) / (z + 1)
        closed = np.polyval(NUM3, s) / np.polyval(DEN3, s)
        np.testing.assert_allclose(d.frequency_response(W_D)[:, 0, 0], closed, rtol=1e-10)
        assert d.dt == T

    def test_tustin_pole_at_two_over_T_is_refused(self):
        p = Plant.from_ss([[20.0]], [[1.0]], [[1.0]], name="fast")
        with pytest.raises(ArgumentError, match=r"fast.*tustin.*2/T = 20"):
            p.discretize(0.1, method="tustin")


# ---------------------------------------------------------------------------- poles and zeros
class TestPoles:
    def test_roots_of_denominator_sorted_by_modulus(self):
        p = Plant.from_tf([1.0], np.poly([-0.5, -3.0, -1.0 + 2j, -1.0 - 2j]).real)
        poles = p.poles()
        np.testing.assert_allclose(_sorted(poles), _sorted([-0.5, -3.0, -1 + 2j, -1 - 2j]), rtol=1e-10)
        assert np.all(np.diff(np.abs(poles)) <= 1e-12)
        assert p.is_stable() and not p.is_stable(margin=0.6)

    def test_discrete_stability(self):
        p = Plant.from_tf([1.0], np.poly([0.9, -0.5]), dt=1.0)
        np.testing.assert_allclose(np.abs(p.poles()), [0.9, 0.5], rtol=1e-12)
        assert p.is_stable() and not p.is_stable(margin=0.2)
        assert not Plant.from_tf([1.0], [1.0, -1.0], dt=1.0).is_stable()
        assert not Plant.from_tf([1.0], [1.0, 0.0, 0.0]).is_stable()  # double integrator

    def test_discretized_poles_are_exp_of_continuous(self):
        pc = Plant.from_tf([1.0], np.poly([-1.0, -2.0 + 1j, -2.0 - 1j]).real)
        pd = pc.discretize(0.1)
        np.testing.assert_allclose(_sorted(pd.poles()), _sorted(np.exp(0.1 * pc.poles())), rtol=1e-12)

    def test_static_gain_has_no_poles(self):
        p = Plant.from_tf([2.0], [1.0])
        assert p.poles().size == 0 and p.is_stable()

    def test_unstable_poles_and_require_stable_name_them(self):
        # discrete: on or outside the unit circle (1.0 and -1.25 of the chosen roots); continuous:
        # the closed right half-plane (0 and 0.5 +- 2j)
        # (diagonal A: eigenvalues exact; roots of a polynomial put the pole at 1 at 1 - 1e-16)
        pd = Plant.from_ss(np.diag([0.5, 1.0, -1.25]), np.ones(3), np.ones((1, 3)), dt=0.1, name="pd")
        np.testing.assert_allclose(_sorted(pd.unstable_poles()), _sorted([1.0, -1.25]), rtol=1e-10)
        with pytest.raises(UnstableSystemError, match=r"my step: Plant 'pd' is unstable \(pole of modulus 1\.25;"
                           r" 2 pole\(s\) on or outside the unit circle: -1\.25\+0j, 1\+0j\)"):
            pd.require_stable("my step")
        pc = Plant.from_tf([1.0], np.poly([-1.0, 0.0, 0.5 + 2j, 0.5 - 2j]).real, name="pc")
        np.testing.assert_allclose(_sorted(pc.unstable_poles()), _sorted([0.0, 0.5 + 2j, 0.5 - 2j]), atol=1e-10)
        with pytest.raises(UnstableSystemError, match=r"3 pole\(s\) in the closed right half-plane"):
            pc.require_stable("x")
        Plant.from_tf([1.0], [1.0, 0.5], dt=0.1).require_stable("a stable plant passes")


class TestZeros:
    def test_siso_continuous(self):
        p = Plant.from_tf(np.poly([-1.0, 2.0]), np.poly([-3.0, -4.0, -5.0]))
        z = p.zeros()
        assert isinstance(z, PlantZeros)
        np.testing.assert_allclose(_sorted(z.invariant), _sorted([-1.0, 2.0]), rtol=1e-10)
        assert len(z.per_output) == 1
        np.testing.assert_allclose(_sorted(z.per_output[0]), _sorted([-1.0, 2.0]), rtol=1e-10)

    def test_biproper_siso(self):
        p = Plant.from_tf(2 * np.poly([-0.5, 0.3]), np.poly([0.1, 0.2]), dt=1.0)
        np.testing.assert_allclose(_sorted(p.zeros().invariant), [-0.5, 0.3], rtol=1e-10)

    def test_no_finite_zeros(self):
        p = Plant.from_tf([1.0], [1.0, 3.0, 2.0])
        assert p.zeros().invariant.size == 0

    def test_equals_control_on_random_siso(self):
        rng = np.random.default_rng(5)
        A = rng.standard_normal((5, 5))
        B, C = rng.standard_normal((5, 1)), rng.standard_normal((1, 5))
        p = Plant.from_ss(A, B, C, dt=0.1)
        ref = ct.zeros(ct.ss(A, B, C, 0, 0.1))
        assert ref.size == 4
        np.testing.assert_allclose(_sorted(p.zeros().invariant), _sorted(ref), rtol=1e-8, atol=1e-10)

    def test_two_outputs_shared_zero(self):
        # y1 = (s+1)/den, y2 = (s+1)(s+4)/den: only -1 is shared
        den = np.poly([-2.0, -3.0, -5.0])
        p = Plant.from_tf([[1.0, 1.0], list(np.poly([-1.0, -4.0]))], den)
        z = p.zeros()
        np.testing.assert_allclose(_sorted(z.per_output[0]), [-1.0], rtol=1e-10)
        np.testing.assert_allclose(_sorted(z.per_output[1]), [-4.0, -1.0], rtol=1e-10)
        np.testing.assert_allclose(_sorted(z.invariant), [-1.0], rtol=1e-10)
        ref = ct.zeros(ct.ss(p.A, p.B, p.C, p.D))
        np.testing.assert_allclose(_sorted(z.invariant), _sorted(ref), rtol=1e-10)

    def test_two_outputs_random_vs_control(self):
        rng = np.random.default_rng(6)
        A = rng.standard_normal((4, 4))
        B = rng.standard_normal((4, 1))
        C = rng.standard_normal((2, 4))
        C[1] = C[0] + 0.5 * rng.standard_normal(4)
        p = Plant.from_ss(A, B, C, dt=0.1)
        z = p.zeros()
        ref_inv = ct.zeros(ct.ss(A, B, C, np.zeros((2, 1)), 0.1))
        assert z.invariant.size == ref_inv.size
        np.testing.assert_allclose(_sorted(z.invariant), _sorted(ref_inv), rtol=1e-8, atol=1e-10)
        for j in range(2):
            ref_j = ct.zeros(ct.ss(A, B, C[j : j + 1], 0, 0.1))
            assert ref_j.size == 3
            np.testing.assert_allclose(_sorted(z.per_output[j]), _sorted(ref_j), rtol=1e-8, atol=1e-10)

    def test_two_outputs_position_velocity_has_no_invariant_zero(self):
        # a joint: position 1/(s(s+1)), velocity 1/(s+1) = s/(s(s+1)); they share no zero
        p = Plant.from_tf([[1.0], [1.0, 0.0]], [1.0, 1.0, 0.0])
        z = p.zeros()
        assert z.per_output[0].size == 0
        np.testing.assert_allclose(z.per_output[1], [0.0], atol=1e-12)
        assert z.invariant.size == 0

    def test_square_mimo(self):
        # diag(1/(s+1), (s+2)/(s+3)) realised as two decoupled blocks: one zero at -2
        A = np.diag([-1.0, -3.0])
        B = np.eye(2)
        C = np.array([[1.0, 0.0], [0.0, -1.0]])
        D = np.array([[0.0, 0.0], [0.0, 1.0]])
        p = Plant.from_ss(A, B, C, D)
        z = p.zeros()
        np.testing.assert_allclose(z.invariant, [-2.0], rtol=1e-10)
        np.testing.assert_allclose(_sorted(z.invariant), _sorted(ct.zeros(ct.ss(A, B, C, D))), rtol=1e-10)
        # per output: row 0 is (1/(s+1), 0), row 1 is (0, (s+2)/(s+3)); each as a 1x2 system
        for j in range(2):
            ref_j = ct.zeros(ct.ss(A, B, C[j : j + 1], D[j : j + 1]))
            np.testing.assert_allclose(_sorted(z.per_output[j]), _sorted(ref_j), rtol=1e-10, atol=1e-12)

    @pytest.mark.parametrize("h", [0.05, 0.01, 0.002])
    def test_sampling_zeros_of_triple_integrator_like_plant(self, h):
        # 1/(s(s+1)(s+2)), pole excess 3: as h -> 0 the sampled zeros tend to the roots of
        # z^2 + 4 z + 1, -2 -+ sqrt(3) (Astrom, Hagander and Sternby, 1984)
        pc = Plant.from_tf([1.0], [1.0, 3.0, 2.0, 0.0])
        pd = pc.discretize(h)
        z = np.sort(pd.zeros().invariant.real)
        np.testing.assert_allclose(pd.zeros().invariant.imag, 0.0, atol=1e-9)
        ref = ct.zeros(ct.c2d(ct.ss(pc.A, pc.B, pc.C, pc.D), h))
        np.testing.assert_allclose(z, np.sort(ref.real), rtol=1e-7)
        limit = np.array([-2.0 - np.sqrt(3.0), -2.0 + np.sqrt(3.0)])
        np.testing.assert_allclose(z, limit, atol=4 * h)  # O(h) from the limit (about 2.8 h here)
        assert abs(z[0]) > 1.0 > abs(z[1])  # a non-minimum-phase sampling zero
        assert pd.relative_degree == 1

    def test_sampling_zeros_converge(self):
        pc = Plant.from_tf([1.0], [1.0, 3.0, 2.0, 0.0])
        limit = -2.0 - np.sqrt(3.0)
        errs = [abs(np.min(pc.discretize(h).zeros().invariant.real) - limit) for h in (0.04, 0.02, 0.01)]
        assert errs[0] > errs[1] > errs[2]
        np.testing.assert_allclose(errs[0] / errs[1], 2.0, rtol=0.1)  # first order in h


# ---------------------------------------------------------------------------- Markov parameters
class TestMarkov:
    def test_equals_scipy_dimpulse(self):
        rng = np.random.default_rng(7)
        A = 0.4 * rng.standard_normal((4, 4))
        B, C, D = rng.standard_normal((4, 1)), rng.standard_normal((2, 4)), rng.standard_normal((2, 1))
        p = Plant.from_ss(A, B, C, D, dt=0.1)
        _, (h_ref,) = sig.dimpulse((A, B, C, D, 1.0), n=25)
        h = p.markov(25)
        assert h.shape == (25, 2, 1)
        _assert_rel(h[:, :, 0], h_ref, 1e-12)

    def test_multi_input_equals_dimpulse(self):
        rng = np.random.default_rng(8)
        A = 0.4 * rng.standard_normal((3, 3))
        B, C = rng.standard_normal((3, 2)), rng.standard_normal((2, 3))
        p = Plant.from_ss(A, B, C, dt=1.0)
        _, hs = sig.dimpulse((A, B, C, np.zeros((2, 2)), 1.0), n=12)
        h = p.markov(12)
        for k in range(2):
            _assert_rel(h[:, :, k], hs[k], 1e-12)

    def test_closed_form_first_order(self):
        a, b, c = 0.7, 2.0, 3.0
        p = Plant.from_ss([[a]], [[b]], [[c]], [[0.5]], dt=1.0)
        k = np.arange(1, 30)
        ref = np.concatenate([[0.5], c * b * a ** (k - 1)])
        np.testing.assert_allclose(p.markov(30)[:, 0, 0], ref, rtol=1e-13)

    def test_pure_delay(self):
        p = Plant.from_tf([1.0], [1.0, 0.0, 0.0, 0.0], dt=1.0)  # z^-3
        ref = np.zeros(20)
        ref[3] = 1.0
        np.testing.assert_array_equal(p.markov(20)[:, 0, 0], ref)

    def test_continuous_plant_gives_impulse_derivatives(self):
        # 1/(s + a): g(t) = e^{-at}, g^{(k-1)}(0+) = (-a)^{k-1}
        a = 1.5
        p = Plant.from_tf([1.0], [1.0, a])
        k = np.arange(1, 8)
        np.testing.assert_allclose(p.markov(8)[1:, 0, 0], (-a) ** (k - 1), rtol=1e-14)

    def test_long_stable_plant_has_no_subnormal_numbers(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=1.0)
        h = p.markov(3000)[:, 0, 0]
        tiny = np.finfo(float).tiny
        assert not np.any((h != 0) & (np.abs(h) < tiny))
        # the first ones are exact powers of 0.5
        np.testing.assert_array_equal(h[1:200], 0.5 ** np.arange(199))
        assert np.all(h[1000:] == 0.0)

    def test_nilpotent_plant(self):
        p = Plant.from_ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 1.0]], dt=1.0)
        np.testing.assert_array_equal(p.markov(30)[:, 0, 0], np.r_[0.0, 1.0, 1.0, np.zeros(27)])

    @given(stable_discrete_plants(max_states=5, max_outputs=2))
    def test_random_plants_vs_dimpulse(self, p):
        _, (h_ref,) = sig.dimpulse((p.A, p.B, p.C, p.D, 1.0), n=40)  # dt=1: a robust time grid
        _assert_rel(p.markov(40)[:, :, 0], h_ref, 1e-10)


# ---------------------------------------------------------------------------- relative degree
class TestRelativeDegree:
    @pytest.mark.parametrize(
        ("num", "den", "r"),
        [
            ([1.0], [1.0, 3.0, 2.0, 0.0], 3),
            ([1.0, 1.0], [1.0, 3.0, 2.0, 0.0], 2),
            ([1.0, 0.0, 1.0], [1.0, 3.0, 2.0, 0.0], 1),
            ([2.0, 0.0, 0.0, 1.0], [1.0, 3.0, 2.0, 0.0], 0),
            ([1.0, 2.0], [1.0, 3.0], 0),
        ],
    )
    def test_pole_excess_of_transfer_function(self, num, den, r):
        assert Plant.from_tf(num, den).relative_degree == r
        assert Plant.from_tf(num, den, dt=0.1).relative_degree == r

    def test_discrete_delays(self):
        for k in range(1, 5):
            den = np.r_[1.0, -0.5, np.zeros(k - 1)]  # z^{-k} / (1 - 0.5 z^{-1})
            p = Plant.from_tf([1.0], den, dt=1.0)
            assert p.relative_degree == k
            h = p.markov(k + 2)[:, 0, 0]
            assert np.all(h[:k] == 0) and h[k] != 0

    def test_nonzero_D_gives_zero(self):
        p = Plant.from_ss(np.diag([0.5, 0.2]), [[1.0], [1.0]], [[0.0, 0.0]], [[1e-3]], dt=1.0)
        assert p.relative_degree == 0

    def test_per_output(self):
        p = Plant.from_tf([[1.0], [1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 5.0]], [1.0, 3.0, 3.0, 1.0])
        assert p.relative_degrees == [3, 2, 1, 0]
        assert p.relative_degree == 0
        assert p.output(0).relative_degree == 3

    def test_position_velocity_joint(self):
        # position 1/(s(s+1)) and velocity s/(s(s+1)); sampled: both of relative degree 1
        pc = Plant.from_tf([[1.0], [1.0, 0.0]], [1.0, 1.0, 0.0])
        assert pc.relative_degrees == [2, 1]
        assert pc.relative_degree == 1
        assert pc.discretize(0.01).relative_degrees == [1, 1]

    def test_cancelled_first_markov_parameter(self):
        # C B = 0 exactly by construction, C A B != 0
        A = np.array([[0.5, 0.1], [0.0, 0.3]])
        B = np.array([[1.0], [1.0]])
        C = np.array([[1.0, -1.0]])
        p = Plant.from_ss(A, B, C, dt=1.0)
        assert (C @ B).item() == 0.0 and (C @ A @ B).item() != 0.0
        assert p.relative_degree == 2

    @given(stable_discrete_plants(max_states=4, max_outputs=2, relative_degree_one=True))
    def test_random_plants_with_nonzero_CB(self, p):
        assert p.relative_degree == 1
        assert p.relative_degrees[0] == 1


# ---------------------------------------------------------------------------- frequency response
class TestFrequencyResponse:
    def test_shapes(self):
        p = Plant.from_tf([[1.0], [1.0, 0.0]], [1.0, 1.0, 0.0])
        assert p.frequency_response(W).shape == (W.size, 2, 1)
        assert p.frequency_response(1.0).shape == (1, 2, 1)

    def test_discrete_equals_control(self):
        rng = np.random.default_rng(9)
        A = 0.3 * rng.standard_normal((5, 5))
        B, C, D = rng.standard_normal((5, 1)), rng.standard_normal((2, 5)), rng.standard_normal((2, 1))
        p = Plant.from_ss(A, B, C, D, dt=T)
        _assert_rel(p.frequency_response(W_D), _fr_control(ct.ss(A, B, C, D, T), W_D), 1e-10)

    def test_discrete_equals_closed_form(self):
        # C (zI - A)^-1 B + D evaluated with a dense inverse, z = e^{jwT}
        rng = np.random.default_rng(10)
        A = 0.3 * rng.standard_normal((3, 3))
        B, C, D = rng.standard_normal((3, 1)), rng.standard_normal((1, 3)), rng.standard_normal((1, 1))
        p = Plant.from_ss(A, B, C, D, dt=T)
        ref = [(C @ np.linalg.inv(np.exp(1j * w * T) * np.eye(3) - A) @ B + D) for w in W_D]
        _assert_rel(p.frequency_response(W_D), np.array(ref), 1e-11)

    def test_evaluate_equals_transfer_function(self):
        p = Plant.from_tf(NUM3, DEN3)
        s = np.array([0.3 + 0.1j, -0.2 + 2j, 5.0, 1j])
        ref = np.polyval(NUM3, s) / np.polyval(DEN3, s)
        _assert_rel(p.evaluate(s)[:, 0, 0], ref, 1e-12)

    def test_continuous_lightly_damped(self):
        wn, zeta = 10.0, 0.01
        p = Plant.from_tf([wn**2], [1.0, 2 * zeta * wn, wn**2])
        w = np.array([1.0, 9.9, 10.0, 10.1, 100.0])
        ref = wn**2 / (wn**2 - w**2 + 2j * zeta * wn * w)
        _assert_rel(p.frequency_response(w)[:, 0, 0], ref, 1e-10)
        np.testing.assert_allclose(abs(p.frequency_response([wn])[0, 0, 0]), 1 / (2 * zeta), rtol=1e-10)

    def test_mimo_equals_control(self):
        rng = np.random.default_rng(11)
        A = rng.standard_normal((4, 4)) - 3 * np.eye(4)
        B, C = rng.standard_normal((4, 2)), rng.standard_normal((3, 4))
        D = rng.standard_normal((3, 2))
        p = Plant.from_ss(A, B, C, D)
        _assert_rel(p.frequency_response(W), _fr_control(ct.ss(A, B, C, D), W), 1e-10)

    def test_ill_conditioned_similarity(self):
        # a badly scaled realisation of a well-behaved plant: the response must not change
        A0 = np.diag([-1.0, -2.0, -3.0])
        B0, C0 = np.ones((3, 1)), np.array([[1.0, -2.0, 1.5]])
        S = np.diag([1e-3, 1.0, 1e3])
        p = Plant.from_ss(S @ A0 @ np.linalg.inv(S), S @ B0, C0 @ np.linalg.inv(S))
        s = 1j * W
        ref = 1 / (s + 1) - 2 / (s + 2) + 1.5 / (s + 3)
        _assert_rel(p.frequency_response(W)[:, 0, 0], ref, 1e-10)


# ---------------------------------------------------------------------------- simulation
class TestSimulate:
    def test_equals_scipy_dlsim(self):
        rng = np.random.default_rng(12)
        A = 0.4 * rng.standard_normal((3, 3))
        B, C, D = rng.standard_normal((3, 1)), rng.standard_normal((2, 3)), rng.standard_normal((2, 1))
        p = Plant.from_ss(A, B, C, D, dt=0.1)
        u = rng.standard_normal((30, 1))
        x0 = rng.standard_normal(3)
        _, y_ref, x_ref = sig.dlsim((A, B, C, D, 0.1), u, x0=x0)
        res = p.simulate(u, x0=x0)
        assert res.y.shape == (30, 2) and res.x.shape == (31, 3)
        _assert_rel(res.y, y_ref, 1e-12)
        _assert_rel(res.x[:30], x_ref, 1e-12)
        np.testing.assert_allclose(res.x[30], A @ x_ref[29] + B @ u[29], rtol=1e-12)

    def test_one_dimensional_input(self):
        p = Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=1.0)
        y = p.simulate(np.ones(4)).y[:, 0]
        np.testing.assert_allclose(y, [0.0, 1.0, 1.5, 1.75], rtol=1e-15)

    def test_state_disturbance(self):
        rng = np.random.default_rng(13)
        A = 0.4 * rng.standard_normal((3, 3))
        B, C = rng.standard_normal((3, 1)), rng.standard_normal((1, 3))
        p = Plant.from_ss(A, B, C, dt=0.1)
        u, w = rng.standard_normal((20, 1)), rng.standard_normal((20, 3))
        # x(i+1) = A x + B u + w: the disturbance as three extra inputs with B_w = I
        _, y_ref, _ = sig.dlsim((A, np.hstack([B, np.eye(3)]), C, np.zeros((1, 4)), 0.1), np.hstack([u, w]))
        _assert_rel(p.simulate(u, w=w).y, y_ref, 1e-12)

    def test_errors(self):
        p = Plant.from_ss(np.eye(2) * 0.5, [1.0, 1.0], [1.0, 0.0], dt=1.0)
        with pytest.raises(DimensionError, match=r"\bu\b"):
            p.simulate(np.ones((5, 2)))
        with pytest.raises(DimensionError, match="x0"):
            p.simulate(np.ones(5), x0=np.ones(3))
        with pytest.raises(DimensionError, match=r"\bw\b"):
            p.simulate(np.ones(5), w=np.ones((5, 1)))
        with pytest.raises(NonFiniteError, match=r"\bu\b"):
            p.simulate([1.0, np.nan])
        with pytest.raises(TimeDomainError, match="simulate"):
            Plant.from_tf([1.0], [1.0, 1.0]).simulate(np.ones(3))

    def test_require_discrete_and_continuous(self):
        pc = Plant.from_tf([1.0], [1.0, 1.0], name="c")
        pd = pc.discretize(0.1)
        assert pd.require_discrete("x") == 0.1
        pc.require_continuous("x")
        with pytest.raises(TimeDomainError, match="'c'.*needs a discrete-time plant"):
            pc.require_discrete("stuff")
        with pytest.raises(TimeDomainError, match="needs a continuous-time plant"):
            pd.require_continuous("stuff")


def test_static_mimo_gain():
    """A plant without states evaluates to D everywhere and has no Markov parameters past h_0."""
    D = np.array([[1.0, 2.0], [3.0, 4.0]])
    p = Plant.from_ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), D, dt=1.0)
    g = p.evaluate([1.0, 1j, -1.0])
    assert g.shape == (3, 2, 2)
    np.testing.assert_array_equal(g, np.broadcast_to(D, (3, 2, 2)))
    np.testing.assert_allclose(sla.norm(p.markov(3)[1:]), 0.0, atol=0)
