"""Unit tests of workbench.polynomials: arithmetic, the Sylvester matrix, coprimeness and the
Bezout identity h1 g1 + h2 g2 = a of Suzuki et al., eq. (25).

References are independent of the module: the resultant as a product over the roots
(numpy.roots), sympy's exact extended Euclidean algorithm over the rationals, and the identity
itself recomputed with numpy.polymul.
"""

from __future__ import annotations

import doctest
import re
import warnings
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from workbench import DimensionError, InaccurateSolutionWarning, NonFiniteError
from workbench import polynomials as P
from workbench.polynomials import (
    BezoutSolution,
    ConjugatePairError,
    CoprimenessError,
    bezout,
    coprimeness,
    diophantine,
    poly_from_roots,
    sylvester,
)

REL = 1e-10  # relative accuracy demanded of the identity and of the comparisons


def _identity_error(h1, g1, h2, g2, a) -> float:
    """||h1 g1 + h2 g2 - a|| / (||a|| + ||h1|| ||g1|| + ||h2|| ||g2||), computed with numpy only."""
    res = np.polysub(np.polyadd(np.polymul(h1, g1), np.polymul(h2, g2)), a)
    nrm = np.linalg.norm
    return float(nrm(res) / (nrm(a) + nrm(h1) * nrm(g1) + nrm(h2) * nrm(g2)))


def _forward_error(h1, g1, h2, g2, a) -> float:
    res = np.polysub(np.polyadd(np.polymul(h1, g1), np.polymul(h2, g2)), a)
    return float(np.linalg.norm(res) / np.linalg.norm(a))


def _deg(p) -> int:
    p = np.trim_zeros(np.asarray(p, dtype=float), "f")
    return p.size - 1 if p.size else -1


def _random_roots(rng, k: int, radius: float = 2.0) -> list[complex]:
    out: list[complex] = []
    while len(out) < k:
        if k - len(out) >= 2 and rng.random() < 0.5:
            z = rng.uniform(0.1, radius) * np.exp(1j * rng.uniform(0.2, np.pi - 0.2))
            out += [z, np.conj(z)]
        else:
            out.append(complex(rng.uniform(-radius, radius)))
    return out


@st.composite
def coprime_problems(draw, max_deg: int = 4, min_sep: float = 0.2):
    """(g1, g2, a): g1, g2 from random real roots and conjugate pairs, the roots of g1 at least
    ``min_sep`` from those of g2; a random of degree 0 .. deg g1 + deg g2 + 3."""
    n = draw(st.integers(0, max_deg))
    m = draw(st.integers(0, max_deg))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    while True:
        r, s = _random_roots(rng, n), _random_roots(rng, m)
        if n == 0 or m == 0 or np.min(np.abs(np.subtract.outer(r, s))) >= min_sep:
            break
    c1 = rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 2.0)
    c2 = rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 2.0)
    g1 = c1 * np.real(np.poly(r)) if n else np.array([c1])
    g2 = c2 * np.real(np.poly(s)) if m else np.array([c2])
    da = draw(st.integers(0, n + m + 3))
    a = rng.standard_normal(da + 1)
    a[0] = np.sign(a[0]) * max(abs(a[0]), 0.1)
    return g1, g2, a, r, s


# ----------------------------------------------------------------------------------------------
# arithmetic


def test_trim_and_degree():
    np.testing.assert_array_equal(P.trim([0.0, 0.0, 1.0, 0.0, 2.0]), [1.0, 0.0, 2.0])
    np.testing.assert_array_equal(P.trim([0.0, 0.0]), [0.0])
    np.testing.assert_array_equal(P.trim([1e-20, 1.0, 2.0], tol=1e-15), [1.0, 2.0])
    np.testing.assert_array_equal(P.trim([1e-3, 1.0, 2.0], tol=1e-15), [1e-3, 1.0, 2.0])
    assert P.degree([0.0, 3.0, 0.0, 1.0]) == 2
    assert P.degree([5.0]) == 0
    assert P.degree([0.0]) == -1
    assert P.degree(7.0) == 0


def test_add_sub_mul():
    np.testing.assert_array_equal(P.add([1.0, 2.0], [3.0, 4.0, 5.0]), [3.0, 5.0, 7.0])
    np.testing.assert_array_equal(P.sub([1.0, 2.0, 3.0], [1.0, 0.0, 0.0]), [2.0, 3.0])  # trimmed
    np.testing.assert_array_equal(P.mul([1.0, -1.0], [1.0, 1.0]), [1.0, 0.0, -1.0])
    np.testing.assert_array_equal(P.mul([0.0], [1.0, 1.0]), [0.0])


def test_divide_identity_and_no_absolute_threshold():
    rng = np.random.default_rng(3)
    for _ in range(20):
        p, d = rng.standard_normal(rng.integers(1, 8)), rng.standard_normal(rng.integers(1, 5))
        q, r = P.divide(p, d)
        assert _deg(r) < _deg(d)
        back = np.trim_zeros(np.polyadd(np.polymul(q, d), r), "f")
        scale = np.abs(p).max() + np.abs(q).max() * np.abs(d).max() * d.size
        np.testing.assert_allclose(back, np.trim_zeros(p, "f"), rtol=0, atol=1e-13 * scale)
        qn, rn = np.polydiv(p, d)
        np.testing.assert_allclose(q, qn, rtol=1e-12, atol=1e-13)
    # a remainder of size 1e-9 survives (numpy.polydiv drops leading remainder terms below 1e-8)
    q, r = P.divide(1e-9 * np.array([1.0, 3.0, 5.0]), [1.0, 1.0])
    np.testing.assert_allclose(q, [1e-9, 2e-9], rtol=1e-14)
    np.testing.assert_allclose(r, [3e-9], rtol=1e-14)
    with pytest.raises(ZeroDivisionError):
        P.divide([1.0, 2.0], [0.0])


def test_input_validation():
    with pytest.raises(DimensionError, match="g1 must be a 1-D array"):
        bezout([[1.0, 2.0]], [1.0, 3.0], [1.0])
    with pytest.raises(NonFiniteError, match="a must be finite"):
        bezout([1.0, 2.0], [1.0, 3.0], [1.0, np.nan])
    with pytest.raises(CoprimenessError, match="g2 must be a non-zero polynomial"):
        bezout([1.0, 2.0], [0.0, 0.0], [1.0])
    with pytest.raises(NonFiniteError, match="tol"):
        coprimeness([1.0, 2.0], [1.0, 3.0], tol=-1.0)


# ----------------------------------------------------------------------------------------------
# Sylvester matrix


def test_sylvester_small_example_and_sign():
    s = sylvester([1.0, 2.0], [1.0, 3.0])  # (z + 2), (z + 3)
    np.testing.assert_array_equal(s, [[1.0, 1.0], [2.0, 3.0]])
    assert np.linalg.det(s) == pytest.approx(1.0, rel=1e-14)  # (-2) - (-3)
    # Res(g2, g1) = (-1)^(n m) Res(g1, g2)
    cases = (([2.0, -1.0, 3.0], [1.0, 0.5, -2.0, 1.0], 1.0), ([2.0, -1.0], [1.0, 0.5, -2.0, 1.0], -1.0))
    for g1, g2, sign in cases:
        det12, det21 = np.linalg.det(sylvester(g1, g2)), np.linalg.det(sylvester(g2, g1))
        assert abs(det12) > 1.0
        assert det21 == pytest.approx(sign * det12, rel=1e-12)
    # hand-written layout for n = 2, m = 1: columns g1 | g2, g2 shifted
    np.testing.assert_array_equal(
        sylvester([1.0, 2.0, 3.0], [4.0, 5.0]),
        [[1.0, 4.0, 0.0], [2.0, 5.0, 4.0], [3.0, 0.0, 5.0]],
    )


@given(coprime_problems(max_deg=5, min_sep=0.05))
def test_sylvester_determinant_is_resultant_from_roots(problem):
    g1, g2, _, r, s = problem
    n, m = len(r), len(s)
    ref = g1[0] ** m * g2[0] ** n * np.prod(np.subtract.outer(np.asarray(r), np.asarray(s)))
    det = np.linalg.det(sylvester(g1, g2)) if n + m else 1.0
    assert abs(ref.imag) <= 1e-9 * abs(ref)
    assert det == pytest.approx(ref.real, rel=1e-8)


@given(coprime_problems())
def test_sylvester_layout_maps_h_to_the_sum(problem):
    g1, g2, _, r, s = problem
    n, m = len(r), len(s)
    if n + m == 0:
        assert sylvester(g1, g2).shape == (0, 0)
        return
    rng = np.random.default_rng(len(r) + 10 * len(s))
    h1, h2 = rng.standard_normal(m), rng.standard_normal(n)
    lhs = sylvester(g1, g2) @ np.concatenate([h1, h2])
    ref = np.zeros(n + m)
    for part in (np.polymul(h1, g1) if m else [], np.polymul(h2, g2) if n else []):
        part = np.asarray(part, dtype=float)
        ref[n + m - part.size:] += part
    np.testing.assert_allclose(lhs, ref, rtol=0, atol=1e-13 * (1 + np.abs(ref).max()))


# ----------------------------------------------------------------------------------------------
# the Bezout identity


@given(coprime_problems())
def test_bezout_identity_and_minimal_degree(problem):
    g1, g2, a, r, s = problem
    n, m = len(r), len(s)
    h1, h2 = bezout(g1, g2, a)  # a warning would be an error here (pyproject filterwarnings)
    assert _identity_error(h1, g1, h2, g2, a) < REL
    assert _forward_error(h1, g1, h2, g2, a) < 1e-8  # well-separated roots: condition number < 1e6
    assert _deg(h2) < n or (n == 0 and _deg(h2) == -1)
    assert _deg(h1) <= max(_deg(a) - n, m - 1)


@given(coprime_problems(), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_general_solution_and_uniqueness_of_the_minimal_one(problem, dq, seed):
    g1, g2, a, r, _ = problem
    sol = diophantine(g1, g2, a)
    assert isinstance(sol, BezoutSolution)
    assert sol.backward_error < REL
    q = np.random.default_rng(seed).standard_normal(dq + 1)
    H1, H2 = sol.general(q)
    np.testing.assert_allclose(H1, np.polyadd(sol.h1, np.polymul(q, g2)), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(H2, np.polysub(sol.h2, np.polymul(q, g1)), rtol=1e-14, atol=1e-14)
    assert _identity_error(H1, g1, H2, g2, a) < REL
    # the minimal solution is recovered from any member: h2 = H2 mod g1
    if len(r) > 0:
        _, rem = P.divide(H2, g1)
        scale = 1.0 + np.abs(H2).max()
        padded = np.zeros(len(r))
        padded[len(r) - rem.size:] = rem
        ref = np.zeros(len(r))
        ref[len(r) - sol.h2.size:] = sol.h2
        np.testing.assert_allclose(padded, ref, rtol=0, atol=1e-9 * scale)


def _sympy_minimal(g1, g2, a):
    """The minimal solution by exact extended Euclid over QQ: h2 = (t a) mod g1, h1 = (a - h2 g2)/g1."""
    z = sp.symbols("z")
    G1, G2, A = (sp.Poly([sp.Rational(str(c)) for c in p], z, domain="QQ") for p in (g1, g2, a))
    s, t, h = G1.gcdex(G2)
    assert h == sp.Poly(1, z, domain="QQ"), "the test pair must be coprime"
    assert s * G1 + t * G2 == h
    H2 = (t * A).rem(G1)
    H1, rest = (A - H2 * G2).div(G1)
    assert rest.is_zero
    return (np.array([float(c) for c in H1.all_coeffs()]), np.array([float(c) for c in H2.all_coeffs()]))


SYMPY_CASES = [
    # Suzuki-shaped: (z + 2.05)(z + 0.103), (z + 0.363)(z - 1), deadbeat a = z^3
    ([1, "2.153", "0.21115"], [1, "-0.637", "-0.363"], [1, 0, 0, 0]),
    # deg a >= deg g1 + deg g2
    ([2, 0, -1, "0.5"], [1, 0, "0.3333"], [1, -2, 0, 3, 0, 1, "-0.25", 4]),
    ([1, "-0.5"], [3, 0, 1, 2], [1, "0.2", 0, 0, -1]),
    # constant g1, constant g2
    (["2.5"], [1, 0, "-0.25"], [1, 0, 0, 1]),
    ([1, 1, 1], ["-0.75"], [1, 0, 0, 0, 0, -2]),
    # deg a small
    ([1, 3, 2, "0.125"], [1, -1, "0.5"], ["0.5"]),
]


@pytest.mark.parametrize(("g1", "g2", "a"), SYMPY_CASES)
def test_bezout_matches_sympy_extended_euclid(g1, g2, a):
    f = [np.array([float(Fraction(str(c))) for c in p]) for p in (g1, g2, a)]
    ref1, ref2 = _sympy_minimal(g1, g2, a)
    h1, h2 = bezout(*f)
    assert h1.shape == ref1.shape and h2.shape == ref2.shape
    for got, ref in ((h1, ref1), (h2, ref2)):
        np.testing.assert_allclose(got, ref, rtol=REL, atol=REL * np.abs(ref).max())


def test_bezout_returns_plain_tuple_of_writable_arrays():
    out = bezout([1.0, 2.0], [1.0, 3.0], [1.0, 0.0])
    assert isinstance(out, tuple) and len(out) == 2
    h1, h2 = out
    h1[0] += 0.0  # writable
    # (z + 2) h1 + (z + 3) h2 = z with constants: h1 = 3, h2 = -2
    np.testing.assert_allclose(h1, [3.0], rtol=1e-14)
    np.testing.assert_allclose(h2, [-2.0], rtol=1e-14)
    assert np.all(bezout([1.0, 2.0], [1.0, 3.0], [0.0])[0] == 0.0)


def test_constant_g1_gives_zero_h2():
    h1, h2 = bezout([4.0], [1.0, 1.0], [2.0, 6.0, 8.0])
    np.testing.assert_allclose(h1, [0.5, 1.5, 2.0], rtol=1e-14)
    np.testing.assert_array_equal(h2, [0.0])


@pytest.mark.paper
@pytest.mark.parametrize(
    "placed", [[0.5, 0.2 + 0.3j, 0.2 - 0.3j], [0.1, -0.4, 0.3, 0.6 + 0.2j, 0.6 - 0.2j, 0.0]]
)
def test_suzuki_shaped_zero_placement(placed):
    """Suzuki et al., eqs. (25)-(26): with position and velocity, the zeros of h1 g1 + h2 g2 = a go
    anywhere. g1, g2 of degree 2 with an unstable zero -2.05 in g1 and the zero 1 in g2."""
    g1 = P.mul([1.0, 2.05], [1.0, 0.103])
    g2 = P.mul([1.0, 0.363], [1.0, -1.0])
    a = poly_from_roots(placed)
    h1, h2 = bezout(g1, g2, a)
    total = np.polyadd(np.polymul(h1, g1), np.polymul(h2, g2))
    np.testing.assert_allclose(total, a, rtol=0, atol=1e-13)
    got = np.sort_complex(np.roots(total))
    want = np.sort_complex(np.array(placed, dtype=complex))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert _deg(h2) < 2


@pytest.mark.paper
def test_suzuki_shaped_deadbeat():
    g1 = P.mul([1.0, 2.05], [1.0, 0.103])
    g2 = P.mul([1.0, 0.363], [1.0, -1.0])
    h1, h2 = bezout(g1, g2, [1.0, 0.0, 0.0, 0.0])
    total = np.polyadd(np.polymul(h1, g1), np.polymul(h2, g2))
    np.testing.assert_allclose(total, [1.0, 0.0, 0.0, 0.0], rtol=0, atol=1e-14)
    assert _deg(h1) <= 1 and _deg(h2) <= 1
    # a triple zero at 0 is computed only to about eps^(1/3)
    assert np.max(np.abs(np.roots(total))) < 1e-4


# ----------------------------------------------------------------------------------------------
# common zeros


def test_common_zero_raises_and_names_it():
    g1 = P.mul([1.0, -1.0], [1.0, 0.5])  # (z - 1)(z + 0.5)
    g2 = P.mul([1.0, -1.0], [1.0, -0.3])  # (z - 1)(z - 0.3)
    with pytest.raises(CoprimenessError, match=r"share the zero z = 1\b") as info:
        bezout(g1, g2, [1.0, 0.0, 0.0])
    assert isinstance(info.value, ValueError)
    np.testing.assert_allclose(info.value.coprimeness.common_zeros, [1.0], rtol=0, atol=1e-12)
    c = coprimeness(g1, g2)
    assert not c.coprime and c.smallest_singular_value < 1e-14
    assert re.search(r"\|g1\(z\)\|/\|g1\|\(\|z\|\) = [0-9.e+-]+", c.message)
    with pytest.raises(CoprimenessError, match="z = 1"):
        diophantine(g1, g2, [1.0])


def test_common_complex_pair_found():
    common = [1.0, 0.0, 0.5]  # zeros +-j / sqrt(2)
    c = coprimeness(P.mul(common, [1.0, -0.2]), P.mul(common, [1.0, 0.7, 0.1]))
    assert not c.coprime
    want = [-1j / np.sqrt(2), 1j / np.sqrt(2)]
    np.testing.assert_allclose(np.sort_complex(c.common_zeros), want, rtol=0, atol=1e-10)
    assert "0.707106781187j" in c.message


def test_nearly_common_zero_warns_with_condition_number():
    g1 = P.mul([1.0, -1.0], [1.0, 0.5])
    g2 = P.mul([1.0, -(1.0 + 1e-9)], [1.0, -0.3])
    c = coprimeness(g1, g2)
    assert c.coprime and c.condition_number > 1e8
    assert c.root_distance == pytest.approx(1e-9, rel=1e-3)
    with pytest.warns(InaccurateSolutionWarning, match=r"condition number [0-9.]+e\+0?9") as rec:
        sol = diophantine(g1, g2, [1.0, 0.0, 0.0])
    assert "z = 1 of g1" in str(rec[0].message) and "1.000000001 of g2" in str(rec[0].message)
    assert sol.backward_error < 1e-12  # backward stable even here; h1, h2 are ~1e9
    with pytest.warns(InaccurateSolutionWarning):
        bezout(g1, g2, [1.0, 0.0, 0.0])


@pytest.mark.parametrize("dist", [1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13, 1e-15, 0.0])
def test_never_a_large_residual_in_silence(dist):
    """Two zeros ``dist`` apart: the solver raises, warns, or returns an accurate solution."""
    g1 = P.mul([1.0, -0.9], [1.0, 0.5, 0.2])
    g2 = P.mul([1.0, -(0.9 + dist)], [1.0, -0.3])
    a = poly_from_roots([0.1, 0.2, -0.1, 0.3])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            sol = diophantine(g1, g2, a)
        except CoprimenessError:
            assert dist < 1e-11
            return
    flagged = any(issubclass(w.category, InaccurateSolutionWarning) for w in rec)
    if not flagged:
        assert sol.residual <= 1e-9
        assert dist >= 1e-7


# ----------------------------------------------------------------------------------------------
# zero placement


def test_poly_from_roots_real_and_pairs():
    roots = [0.5, 0.2 - 0.3j, -0.1, 0.2 + 0.3j, 1j, -1j]
    p = poly_from_roots(roots, gain=2.0)
    assert p.dtype == float and p[0] == 2.0
    np.testing.assert_allclose(np.sort_complex(np.roots(p)), np.sort_complex(np.array(roots)), atol=1e-12)
    np.testing.assert_array_equal(poly_from_roots([]), [1.0])
    np.testing.assert_allclose(poly_from_roots([1.0, 1.0]), [1.0, -2.0, 1.0], rtol=1e-15)


def test_poly_from_roots_refuses_unpaired_complex():
    with pytest.raises(ConjugatePairError, match=r"0\.2\+0\.3j"):
        poly_from_roots([0.2 + 0.3j, 0.5])
    with pytest.raises(ConjugatePairError, match=r"0\.2\+0\.3j"):
        poly_from_roots([0.2 - 0.3j, 0.2 - 0.3j, 0.2 + 0.3j])
    with pytest.raises(ConjugatePairError):
        poly_from_roots([0.2 + 0.3j, 0.2 - 0.31j])


def test_docstring_examples():
    result = doctest.testmod(P, extraglobs={"np": np}, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 5 and result.failed == 0
