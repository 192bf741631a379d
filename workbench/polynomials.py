r"""Polynomials in :math:`z`: the arithmetic behind position and velocity learning.

With a position and a velocity output, the plant of Suzuki et al., eq. (22), is

.. math::

    G(z) = \frac{g_n(z)}{d_g(z)} \begin{pmatrix} g_1(z) \\ g_2(z) \end{pmatrix},
    \qquad
    H(z) = \frac{\begin{pmatrix} h_1(z) & h_2(z) \end{pmatrix}}{d_h(z)}
    \quad\text{(eq. (23))},

and the learning factor :math:`\lambda_1 = 1 - H G` of eq. (24) only depends on the sum
:math:`h_1 g_1 + h_2 g_2`. When :math:`g_1` and :math:`g_2` are coprime, the Bezout (or
Diophantine) identity, Suzuki et al., eq. (25),

.. math::

    h_1(z)\, g_1(z) + h_2(z)\, g_2(z) = a(z)

has a solution for every polynomial :math:`a` (Wolovich, 1974), so that eq. (26),
:math:`\lambda_1 = 1 - g_n a / (d_h d_g)`, has the zeros of :math:`g_n a` placed where the
designer wants them. This module solves that identity with the Sylvester resultant matrix and
tells coprime pairs from pairs with a (numerically) common zero.

Conventions
-----------
* A polynomial is a 1-D array of real coefficients, **highest power first** (the
  :func:`numpy.polyval` convention): ``[1.0, 2.05]`` is :math:`z + 2.05`.
* Results are trimmed: leading coefficients that are exactly zero are removed. The zero
  polynomial is ``array([0.0])`` and has degree ``-1``, so that "``deg h < 0``" means ``h = 0``.
* Inputs go through :func:`workbench._validation.as_real_array`: a scalar is a constant
  polynomial, anything not 0- or 1-dimensional raises :class:`~workbench.exceptions.DimensionError`,
  NaN or infinity raises :class:`~workbench.exceptions.NonFiniteError`.

References
----------
T. Suzuki, S. Okuma, Y. Uchikawa et al., section 4.1, eqs. (22)-(26).

W. A. Wolovich, *Linear Multivariable Systems*, Springer-Verlag, 1974 (reference [17] of
Suzuki et al.): the polynomial equation :math:`h_1 g_1 + h_2 g_2 = a` and the resultant.

J. J. Sylvester, "A method of determining by mere inspection the derivatives from two equations
of any degree", *Philosophical Magazine* 16 (1840), pp. 132-135: the resultant matrix.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ._validation import as_real_array
from .exceptions import (  # noqa: F401 - re-exported
    ConjugatePairError,
    CoprimenessError,
    DimensionError,
    InaccurateSolutionWarning,
    NonFiniteError,
    SolverFailure,
    WorkbenchError,
)

__all__ = [
    "COMMON_ZERO_TOL", "COND_WARN", "RESIDUAL_WARN", "BezoutSolution", "ConjugatePairError",
    "Coprimeness", "CoprimenessError", "add", "bezout", "bezout_family", "convolution_matrix",
    "coprimeness", "degree", "diophantine", "divide", "mul", "poly_from_roots", "sub", "sylvester",
    "trim",
]

#: Default threshold on the smallest singular value of the scaled Sylvester matrix (see
#: :func:`coprimeness`) at or below which ``g1`` and ``g2`` are declared to share a zero. It
#: sits far above rounding (about ``1e-16`` for an exact common zero) and below the ``~1e-9``
#: of two zeros ``1e-9`` apart, which are reported as coprime but ill-conditioned.
COMMON_ZERO_TOL = 1e-12

#: Default condition number of the scaled Sylvester matrix above which a solution of the Bezout
#: identity comes with an :class:`~workbench.exceptions.InaccurateSolutionWarning`: past it,
#: about half of the sixteen significant digits of ``h1, h2`` may be lost.
COND_WARN = 1e8

#: Relative residual ``||h1 g1 + h2 g2 - a|| / ||a||`` above which a solution is flagged with an
#: :class:`~workbench.exceptions.InaccurateSolutionWarning` (the placed zeros would be off).
RESIDUAL_WARN = 1e-9


# ----------------------------------------------------------------------------------------------
# basic arithmetic


def _as_poly(owner: str, name: str, p: object) -> np.ndarray:
    """A trimmed float coefficient array (highest power first), or an error naming ``owner.name``."""
    arr = as_real_array(owner, name, p)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise DimensionError(
            f"{owner}: {name} must be a 1-D array of coefficients (highest power first); "
            f"got shape {arr.shape}"
        )
    return _trim_exact(arr)


def _trim_exact(p: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(p)
    if nz.size == 0:
        return np.zeros(1)
    return np.array(p[nz[0]:], dtype=float)


def _norm(p: np.ndarray) -> float:
    return float(np.linalg.norm(p))


def trim(p: object, tol: float = 0.0) -> np.ndarray:
    r"""Remove negligible leading coefficients.

    Parameters
    ----------
    p : array_like
        Coefficients, highest power first.
    tol : float, optional
        Relative threshold, ``0 <= tol < 1``: leading coefficients with
        :math:`|p_k| \le \mathrm{tol}\cdot\max_j |p_j|` are dropped. The default ``0`` drops only
        exact zeros.

    Returns
    -------
    ndarray
        A new array whose first coefficient is non-zero, or ``array([0.0])`` for the zero
        polynomial.

    Examples
    --------
    >>> trim([0.0, 1e-20, 1.0, 2.0], tol=1e-15)
    array([1., 2.])
    """
    arr = _as_poly("trim", "p", p)
    tol = float(tol)
    if not (0.0 <= tol < 1.0):
        raise NonFiniteError(f"trim: tol must be a number in [0, 1); got {tol}")
    if tol == 0.0:
        return arr
    big = np.abs(arr) > tol * np.max(np.abs(arr))
    return _trim_exact(np.where(np.cumsum(big) > 0, arr, 0.0))


def degree(p: object) -> int:
    """Degree of a polynomial after exact trimming; ``-1`` for the zero polynomial.

    >>> degree([0.0, 3.0, 0.0, 1.0]), degree([0.0])
    (2, -1)
    """
    arr = _as_poly("degree", "p", p)
    return -1 if arr[0] == 0.0 else arr.size - 1


def _deg(p: np.ndarray) -> int:
    return -1 if p[0] == 0.0 else p.size - 1


def add(p: object, q: object) -> np.ndarray:
    """The sum ``p + q`` (trimmed)."""
    return _trim_exact(np.polyadd(_as_poly("add", "p", p), _as_poly("add", "q", q)))


def sub(p: object, q: object) -> np.ndarray:
    """The difference ``p - q`` (trimmed)."""
    return _trim_exact(np.polysub(_as_poly("sub", "p", p), _as_poly("sub", "q", q)))


def mul(p: object, q: object) -> np.ndarray:
    r"""The product ``p q`` (:func:`numpy.polymul`, trimmed): the convolution of the coefficients,

    .. math::

        (p q)_k = \sum_{i + j = k} p_i\, q_j .
    """
    return _trim_exact(np.polymul(_as_poly("mul", "p", p), _as_poly("mul", "q", q)))


def divide(p: object, q: object) -> tuple[np.ndarray, np.ndarray]:
    r"""Euclidean division: ``(quotient, remainder)`` with :math:`p = \text{quotient}\cdot q +
    \text{remainder}` and :math:`\deg \text{remainder} < \deg q`.

    Unlike :func:`numpy.polydiv`, which drops remainder coefficients below an absolute
    ``1e-8``, nothing is dropped here but exact zeros, so the result does not depend on the
    scale of the coefficients.

    Raises
    ------
    ZeroDivisionError
        If ``q`` is the zero polynomial.
    """
    p = _as_poly("divide", "p", p)
    q = _as_poly("divide", "q", q)
    dq, dp = _deg(q), _deg(p)
    if dq < 0:
        raise ZeroDivisionError("divide: q must be a non-zero polynomial; got the zero polynomial")
    if dp < dq:
        return np.zeros(1), p
    r = p.copy()
    quo = np.empty(dp - dq + 1)
    for k in range(dp - dq + 1):
        c = r[k] / q[0]
        quo[k] = c
        r[k:k + dq + 1] -= c * q
    rem = r[dp - dq + 1:]
    return _trim_exact(quo), (_trim_exact(rem) if rem.size else np.zeros(1))


def convolution_matrix(p: object, k: int) -> np.ndarray:
    r"""The matrix of multiplication by ``p`` on polynomials with ``k`` coefficients.

    For :math:`x` with ``k`` coefficients (degree :math:`< k`), highest power first,
    ``convolution_matrix(p, k) @ x`` are the ``deg p + k`` coefficients of :math:`p x`. Column
    ``j`` holds the coefficients of :math:`p(z) z^{k-1-j}`: ``C[i + j, j] = p[i]``.

    Parameters
    ----------
    p : array_like
        A non-zero polynomial, highest power first.
    k : int
        Number of coefficients of the factor, ``k >= 0``.

    Returns
    -------
    ndarray of shape ``(deg p + k, k)``
    """
    p = _as_poly("convolution_matrix", "p", p)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise DimensionError(f"convolution_matrix: k must be a non-negative integer; got {k!r}")
    return _conv(p, int(k))


def _conv(p: np.ndarray, k: int, rows: int | None = None) -> np.ndarray:
    """``(rows, k)`` convolution matrix; extra rows (``rows > len(p) + k - 1``) are zeros on top."""
    n_own = p.size + k - 1 if k > 0 else max(p.size - 1, 0)
    rows = n_own if rows is None else rows
    out = np.zeros((rows, k))
    off = rows - n_own
    for j in range(k):
        out[off + j:off + j + p.size, j] = p
    return out


# ----------------------------------------------------------------------------------------------
# Sylvester matrix and coprimeness


def _nonzero_pair(owner: str, g1: object, g2: object) -> tuple[np.ndarray, np.ndarray]:
    g1 = _as_poly(owner, "g1", g1)
    g2 = _as_poly(owner, "g2", g2)
    for name, g in (("g1", g1), ("g2", g2)):
        if _deg(g) < 0:
            raise CoprimenessError(
                f"{owner}: {name} must be a non-zero polynomial; got the zero polynomial, which "
                "shares every zero of the other one (gcd(g, 0) = g)"
            )
    return g1, g2


def sylvester(g1: object, g2: object) -> np.ndarray:
    r"""The Sylvester (resultant) matrix of :math:`g_1` and :math:`g_2`, laid out for the Bezout
    identity.

    With :math:`n = \deg g_1`, :math:`m = \deg g_2`, the returned matrix is the square
    :math:`(n+m)\times(n+m)`

    .. math::

        S(g_1, g_2) = \bigl[\, T_m(g_1) \;\big|\; T_n(g_2) \,\bigr],

    where :math:`T_k(g)` is the :func:`convolution_matrix` of :math:`g` on :math:`k`
    coefficients: the first :math:`m` columns are :math:`g_1` shifted down one row at a time,
    the last :math:`n` columns are :math:`g_2` shifted likewise. Hence, for :math:`h_1` with
    :math:`\deg h_1 < m` (``m`` coefficients) and :math:`h_2` with :math:`\deg h_2 < n`
    (``n`` coefficients), all highest power first,

    .. math::

        S(g_1, g_2) \begin{pmatrix} h_1 \\ h_2 \end{pmatrix} = h_1 g_1 + h_2 g_2
        \quad\text{(its } n + m \text{ coefficients, highest power first)},

    so the Diophantine equation :math:`h_1 g_1 + h_2 g_2 = a` with :math:`\deg a < n + m`
    (Suzuki et al., eq. (25)) is the linear system :math:`S x = a` (``a`` padded with leading
    zeros to ``n + m`` coefficients).

    This is the transpose of the classical Sylvester matrix (whose *rows* are shifted copies
    of :math:`g_1` and :math:`g_2`), so its determinant is the resultant with the classical
    sign,

    .. math::

        \det S(g_1, g_2) = \operatorname{Res}(g_1, g_2)
        = \operatorname{lc}(g_1)^{m}\, \operatorname{lc}(g_2)^{n}
          \prod_{i=1}^{n}\prod_{j=1}^{m} (r_i - s_j),

    with :math:`r_i` the roots of :math:`g_1`, :math:`s_j` those of :math:`g_2` and
    :math:`\operatorname{lc}` the leading coefficient. It vanishes if and only if :math:`g_1`
    and :math:`g_2` have a common zero (Sylvester, 1840; Wolovich, 1974).

    Parameters
    ----------
    g1, g2 : array_like
        Non-zero polynomials, highest power first. A constant gives an empty block; two
        constants give a ``0 x 0`` matrix (determinant 1).

    Returns
    -------
    ndarray of shape ``(n + m, n + m)``

    Raises
    ------
    CoprimenessError
        If ``g1`` or ``g2`` is the zero polynomial.

    Examples
    --------
    >>> S = sylvester([1.0, 2.0], [1.0, 3.0])   # (z + 2), (z + 3): Res = (-2) - (-3) = 1
    >>> S
    array([[1., 1.],
           [2., 3.]])
    >>> float(np.linalg.det(S))
    1.0
    """
    g1, g2 = _nonzero_pair("sylvester", g1, g2)
    return _sylvester(g1, g2)


def _sylvester(g1: np.ndarray, g2: np.ndarray) -> np.ndarray:
    n, m = _deg(g1), _deg(g2)
    return np.hstack([_conv(g1, m, n + m), _conv(g2, n, n + m)])


@dataclass(frozen=True, eq=False)
class Coprimeness:
    r"""How far two polynomials are from sharing a zero.

    Attributes
    ----------
    coprime : bool
        ``smallest_singular_value > tol``: no numerically common zero.
    smallest_singular_value : float
        :math:`\sigma_{\min}` of the scaled Sylvester matrix :math:`S(g_1/\|g_1\|_2,\,
        g_2/\|g_2\|_2)` (see :func:`sylvester`), a relative measure: any perturbation
        :math:`(\delta g_1, \delta g_2)` of the normalized pair that creates a common zero has
        :math:`(\|\delta g_1\|_1^2 + \|\delta g_2\|_1^2)^{1/2} \ge \sigma_{\min}`. It is ``1``
        when both are constants (empty matrix).
    condition_number : float
        :math:`\sigma_{\max}/\sigma_{\min}` of the same matrix (``inf`` when singular): the
        sensitivity of ``h1, h2`` in the Bezout identity.
    common_zeros : ndarray of complex
        Approximate common zeros when ``coprime`` is false (empty otherwise), from the left null
        space of the Sylvester matrix, which is spanned by the Vandermonde vectors
        :math:`(z_0^{n+m-1}, \dots, z_0, 1)` of the common zeros, then polished by Gauss-Newton
        on :math:`(g_1(z), g_2(z))`.
        A simple common zero comes out to about machine precision; a multiple one (a repeated
        factor of the greatest common divisor) only to about :math:`\sqrt{\varepsilon}`, as
        its copies split.
    nearest_roots : tuple of complex or None
        The root of ``g1`` and the root of ``g2`` closest to each other (``None`` if one is a
        constant).
    root_distance : float
        Their relative distance :math:`|r - s| / \max(1, |r|, |s|)` (``inf`` if none).
    message : str
        A sentence that names the common (or nearly common) zero.
    """

    coprime: bool
    smallest_singular_value: float
    condition_number: float
    common_zeros: np.ndarray
    nearest_roots: tuple[complex, complex] | None
    root_distance: float
    message: str


def _fmt_zero(z: complex) -> str:
    z = complex(z)
    small = 1e-12 * max(1.0, abs(z))
    if abs(z.imag) <= small:
        return f"{z.real + 0.0:.12g}"
    if abs(z.real) <= small:
        return f"{z.imag:.12g}j"
    return f"{z.real:.12g}{z.imag:+.12g}j"


def _rel_eval(g: np.ndarray, z: complex) -> float:
    """``|g(z)| / sum_k |g_k| |z|^k``: the relative backward error of ``z`` as a root of ``g``."""
    den = float(np.polyval(np.abs(g), abs(z)))
    return float(abs(np.polyval(g, z)) / den) if den > 0 else 0.0


def _polish(g1: np.ndarray, g2: np.ndarray, z: complex, steps: int = 4) -> complex:
    """Gauss-Newton on ``(g1(z)/||g1||, g2(z)/||g2||)``; a step is kept only if it helps."""
    w1, w2 = _norm(g1), _norm(g2)
    d1, d2 = np.polyder(g1) if g1.size > 1 else np.zeros(1), np.polyder(g2) if g2.size > 1 else np.zeros(1)

    def cost(x: complex) -> float:
        return max(_rel_eval(g1, x), _rel_eval(g2, x))

    best = cost(z)
    for _ in range(steps):
        f = np.array([np.polyval(g1, z) / w1, np.polyval(g2, z) / w2])
        jac = np.array([np.polyval(d1, z) / w1, np.polyval(d2, z) / w2])
        jj = float(np.vdot(jac, jac).real)
        if jj == 0.0:
            break
        cand = z - np.vdot(jac, f) / jj
        if np.isreal(z):
            cand = complex(cand.real)
        c = cost(cand)
        if not c < best:
            break
        z, best = cand, c
    return complex(z)


def _common_zeros(g1: np.ndarray, g2: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
    """Common zeros from the ``k`` left singular vectors of the smallest singular values."""
    y = u[:, -k:]
    if y.shape[0] < 2:
        return np.zeros(0, dtype=complex)
    # Y[:-1] = Y[1:] M for Vandermonde columns (z^(N-1), ..., 1): the eigenvalues of M are the zeros
    mshift = np.linalg.lstsq(y[1:], y[:-1], rcond=None)[0]
    zs = np.linalg.eigvals(mshift)
    zs = np.array([_polish(g1, g2, z) for z in zs], dtype=complex)
    # real polynomials: make conjugates exact and real zeros real
    small = 1e-12 * np.maximum(1.0, np.abs(zs))
    zs = np.where(np.abs(zs.imag) <= small, zs.real + 0j, zs)
    zs = np.where(np.abs(zs.real) <= small, 1j * zs.imag, zs)
    return zs[np.lexsort((zs.imag, zs.real))]


def _nearest_roots(g1: np.ndarray, g2: np.ndarray) -> tuple[tuple[complex, complex] | None, float]:
    if _deg(g1) < 1 or _deg(g2) < 1:
        return None, float("inf")
    r, s = np.roots(g1), np.roots(g2)
    dist = np.abs(r[:, None] - s[None, :]) / np.maximum(
        1.0, np.maximum(np.abs(r)[:, None], np.abs(s)[None, :])
    )
    i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
    return (complex(r[i]), complex(s[j])), float(dist[i, j])


def _coprimeness(g1: np.ndarray, g2: np.ndarray, tol: float, cond_warn: float) -> Coprimeness:
    n, m = _deg(g1), _deg(g2)
    nearest, rdist = _nearest_roots(g1, g2)
    if n + m == 0:
        return Coprimeness(True, 1.0, 1.0, np.zeros(0, dtype=complex), None, float("inf"),
                           "g1 and g2 are non-zero constants, hence coprime")
    s = _sylvester(g1 / _norm(g1), g2 / _norm(g2))
    u, sv, _ = np.linalg.svd(s)
    smin, smax = float(sv[-1]), float(sv[0])
    cond = smax / smin if smin > 0 else float("inf")
    if smin > tol:
        if nearest is not None and cond > cond_warn:
            text = (f"g1 and g2 nearly share a zero: z = {_fmt_zero(nearest[0])} of g1 and "
                    f"z = {_fmt_zero(nearest[1])} of g2 are {rdist:.3g} apart (relative); the scaled "
                    f"Sylvester matrix has smallest singular value {smin:.3g} (> tol {tol:.3g}) and "
                    f"condition number {cond:.3g}, so h1, h2 of the Bezout identity are large and sensitive")
        else:
            text = (f"g1 and g2 are coprime: smallest singular value of the scaled Sylvester matrix "
                    f"{smin:.3g} > tol {tol:.3g}, condition number {cond:.3g}")
            if nearest is not None:
                text += (f"; nearest roots z = {_fmt_zero(nearest[0])} of g1 and "
                         f"z = {_fmt_zero(nearest[1])} of g2 (relative distance {rdist:.3g})")
        return Coprimeness(True, smin, cond, np.zeros(0, dtype=complex), nearest, rdist, text)
    k = int(np.sum(sv <= tol))
    zs = _common_zeros(g1, g2, u, k)
    parts = [f"z = {_fmt_zero(z)} (|g1(z)|/|g1|(|z|) = {_rel_eval(g1, z):.2g}, "
             f"|g2(z)|/|g2|(|z|) = {_rel_eval(g2, z):.2g})" for z in zs]
    what = "the zero" if len(zs) == 1 else "the zeros"
    text = (f"g1 and g2 share {what} {', '.join(parts)}, where |g|(x) = sum_k |g_k| x^k; smallest "
            f"singular value of the scaled Sylvester matrix {smin:.3g} <= tol {tol:.3g}")
    return Coprimeness(False, smin, cond, zs, nearest, rdist, text)


def _check_tol(owner: str, name: str, value: object, allow_inf: bool = False) -> float:
    """A non-negative real threshold (``inf`` allowed only where ``allow_inf``)."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DimensionError(f"{owner}: {name} must be a non-negative real number; got {value!r}") from None
    if np.isnan(x) or x < 0 or (np.isinf(x) and not allow_inf):
        raise NonFiniteError(f"{owner}: {name} must be a finite non-negative number; got {x}")
    return x


def coprimeness(g1: object, g2: object, tol: float = COMMON_ZERO_TOL,
                cond_warn: float = COND_WARN) -> Coprimeness:
    r"""Decide whether :math:`g_1` and :math:`g_2` are coprime, and name a common zero if not.

    The test is on the Sylvester matrix of the normalized pair (see :func:`sylvester`),

    .. math::

        \sigma_{\min}\bigl(S(g_1/\|g_1\|_2,\; g_2/\|g_2\|_2)\bigr) > \mathrm{tol},

    whose determinant is the resultant, zero exactly when there is a common zero. Normalizing
    makes the test invariant to scaling ``g1`` or ``g2``; the singular value, unlike the
    determinant, does not shrink with the degree or the spread of the roots.

    Parameters
    ----------
    g1, g2 : array_like
        Non-zero polynomials, highest power first.
    tol : float, optional
        Threshold on the smallest singular value (default :data:`COMMON_ZERO_TOL`).
    cond_warn : float, optional
        Condition number above which the message says the pair *nearly* shares a zero
        (default :data:`COND_WARN`).

    Returns
    -------
    Coprimeness

    Raises
    ------
    CoprimenessError
        If ``g1`` or ``g2`` is the zero polynomial.

    Examples
    --------
    >>> c = coprimeness([1.0, -0.5, -0.5], [1.0, -1.3, 0.3])   # (z-1)(z+0.5), (z-1)(z-0.3)
    >>> c.coprime, c.common_zeros.real.round(12)
    (False, array([1.]))
    """
    g1, g2 = _nonzero_pair("coprimeness", g1, g2)
    return _coprimeness(g1, g2, _check_tol("coprimeness", "tol", tol),
                        _check_tol("coprimeness", "cond_warn", cond_warn, allow_inf=True))


# ----------------------------------------------------------------------------------------------
# the Bezout identity


@dataclass(frozen=True, eq=False)
class BezoutSolution:
    r"""The minimal solution of :math:`h_1 g_1 + h_2 g_2 = a` and the family around it.

    Attributes
    ----------
    h1, h2 : ndarray
        The solution with :math:`\deg h_2 < \deg g_1` (see :func:`diophantine`).
    g1, g2, a : ndarray
        The data, trimmed.
    condition_number : float
        Condition number of the scaled Sylvester matrix (:attr:`Coprimeness.condition_number`).

    Notes
    -----
    Every solution is :meth:`general` of some polynomial :math:`q` (Wolovich, 1974): since
    :math:`g_1, g_2` are coprime, :math:`(\delta h_1) g_1 = -(\delta h_2) g_2` forces
    :math:`g_2 \mid \delta h_1`.
    """

    h1: np.ndarray
    h2: np.ndarray
    g1: np.ndarray
    g2: np.ndarray
    a: np.ndarray
    condition_number: float = float("nan")

    def __post_init__(self) -> None:
        for name in ("h1", "h2", "g1", "g2", "a"):
            arr = _as_poly("BezoutSolution", name, getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def general(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        r"""The solution of the family with free polynomial :math:`q`:

        .. math::

            \bigl(h_1 + q\, g_2,\; h_2 - q\, g_1\bigr), \qquad
            (h_1 + q g_2)\, g_1 + (h_2 - q g_1)\, g_2 = h_1 g_1 + h_2 g_2 = a .
        """
        q = _as_poly("BezoutSolution.general", "q", q)
        return add(self.h1, mul(q, self.g2)), sub(self.h2, mul(q, self.g1))

    def _res(self) -> np.ndarray:
        return np.polysub(np.polyadd(np.polymul(self.h1, self.g1), np.polymul(self.h2, self.g2)), self.a)

    @property
    def residual(self) -> float:
        r""":math:`\|h_1 g_1 + h_2 g_2 - a\|_2 / \|a\|_2` (the absolute norm when :math:`a = 0`)."""
        na = _norm(self.a)
        r = _norm(self._res())
        return r / na if na > 0 else r

    @property
    def backward_error(self) -> float:
        r""":math:`\|h_1 g_1 + h_2 g_2 - a\| / (\|a\| + \|h_1\|\|g_1\| + \|h_2\|\|g_2\|)` (2-norms of
        the coefficients): the relative error a backward stable solver guarantees to be
        :math:`O(\varepsilon)`, however ill-conditioned the pair."""
        den = _norm(self.a) + _norm(self.h1) * _norm(self.g1) + _norm(self.h2) * _norm(self.g2)
        r = _norm(self._res())
        return r / den if den > 0 else r


def _solve(owner: str, g1: object, g2: object, a: object, tol: object, cond_warn: object,
           stacklevel: int) -> BezoutSolution:
    g1, g2 = _nonzero_pair(owner, g1, g2)
    a = _as_poly(owner, "a", a)
    tol = _check_tol(owner, "tol", tol)
    cond_warn = _check_tol(owner, "cond_warn", cond_warn, allow_inf=True)
    cop = _coprimeness(g1, g2, tol, cond_warn)
    if not cop.coprime:
        raise CoprimenessError(
            f"{owner}: g1 and g2 must be coprime; {cop.message}. Then h1 g1 + h2 g2 is divisible by "
            "their common factor and cannot equal an arbitrary a(z) (Suzuki et al., eq. (25))",
            cop,
        )
    n, m, da = _deg(g1), _deg(g2), _deg(a)
    if da < 0:
        return BezoutSolution(np.zeros(1), np.zeros(1), g1, g2, a, cop.condition_number)

    # unknowns: h1 with k1 coefficients, h2 with n; equations: the N coefficients of the sum
    k1 = max(da - n, m - 1) + 1
    big_n = k1 + n
    n1, n2, na = _norm(g1), _norm(g2), _norm(a)
    # column scaling: every column is a shifted copy of g/||g||_2, so all columns have norm 1
    mat = np.hstack([_conv(g1 / n1, k1, big_n), _conv(g2 / n2, n, big_n)])
    rhs = np.concatenate([np.zeros(big_n - a.size), a / na])
    # row scaling by powers of two (exact in floating point): row infinity-norms in [0.5, 1)
    rown = np.max(np.abs(mat), axis=1)
    _, expo = np.frexp(np.where(rown > 0, rown, 1.0))
    d = np.ldexp(1.0, -expo)
    mat_s, rhs_s = d[:, None] * mat, d * rhs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sla.LinAlgWarning)
        lu = sla.lu_factor(mat_s, check_finite=False)
        x = sla.lu_solve(lu, rhs_s, check_finite=False)
        x = x + sla.lu_solve(lu, rhs_s - mat_s @ x, check_finite=False)  # one refinement step
    if not np.all(np.isfinite(x)):
        raise SolverFailure(
            f"{owner}: the Sylvester system gave non-finite coefficients (condition number "
            f"{cop.condition_number:.3g}); {cop.message}"
        )
    h1 = _trim_exact(x[:k1] * (na / n1))
    h2 = _trim_exact(x[k1:] * (na / n2)) if n > 0 else np.zeros(1)
    sol = BezoutSolution(h1, h2, g1, g2, a, cop.condition_number)
    res = sol.residual
    if cop.condition_number > cond_warn or res > RESIDUAL_WARN:
        warnings.warn(
            f"{owner}: inaccurate solution of h1 g1 + h2 g2 = a (condition number "
            f"{cop.condition_number:.3g}, cond_warn {cond_warn:.3g}; relative residual "
            f"||h1 g1 + h2 g2 - a|| / ||a|| = {res:.3g}, limit {RESIDUAL_WARN:.3g}): {cop.message}",
            InaccurateSolutionWarning, stacklevel=stacklevel,
        )
    return sol


def diophantine(g1: object, g2: object, a: object, *, tol: float = COMMON_ZERO_TOL,
                cond_warn: float = COND_WARN) -> BezoutSolution:
    r"""Solve the Diophantine (Bezout) equation :math:`h_1 g_1 + h_2 g_2 = a` and return the family.

    Convention (minimal degree in :math:`h_2`)
        For coprime :math:`g_1, g_2` with :math:`n = \deg g_1`, :math:`m = \deg g_2`, there is
        exactly one solution with

        .. math::

            \deg h_2 < n = \deg g_1 ,

        and it has :math:`\deg h_1 \le \max(\deg a - n,\; m - 1)`:

        * if :math:`\deg a < n + m`, it is the classical solution with :math:`\deg h_1 < m` and
          :math:`\deg h_2 < n`, i.e. the solution of the Sylvester system
          :math:`S(g_1, g_2)\,(h_1; h_2) = a` (see :func:`sylvester`);
        * if :math:`\deg a \ge n + m`, then :math:`\deg h_1 = \deg a - n`; equivalently, with
          :math:`a = Q g_1 g_2 + R` (Euclidean division, :math:`\deg R < n + m`) and
          :math:`(h_1^R, h_2^R)` the classical solution for :math:`R`, it is
          :math:`(h_1^R + Q g_2,\; h_2^R)`. In terms of any solution :math:`(s, t)` of
          :math:`s g_1 + t g_2 = 1` (extended Euclid): :math:`h_2 = (t a) \bmod g_1` and
          :math:`h_1 = (a - h_2 g_2)/g_1`.

        Uniqueness: two solutions differ by :math:`(q g_2, -q g_1)`, and
        :math:`\deg(q g_1) < n` forces :math:`q = 0`.

    Method
        A single square linear system of size :math:`N = \max(\deg a + 1, n + m)`: the unknown
        coefficients of :math:`h_1` (:math:`K = N - n`) and :math:`h_2` (:math:`n`) multiply

        .. math::

            M = \bigl[\, T_K(g_1) \;\big|\; T_n(g_2) \,\bigr] \in \mathbb{R}^{N\times N},

        with :math:`T_n(g_2)` padded with :math:`N - n - m` zero rows on top. :math:`M` is
        block lower triangular, :math:`\det M = \operatorname{lc}(g_1)^{K-m}
        \operatorname{Res}(g_1, g_2)`, so it is non-singular exactly when the pair is coprime.
        It is equilibrated before the LU solve: ``g1``, ``g2`` and ``a`` are divided by their
        2-norms (every column then has norm 1) and the rows are scaled by powers of two (no
        rounding). One step of iterative refinement follows, then the residual is checked.

    Parameters
    ----------
    g1, g2 : array_like
        The two output polynomials of Suzuki et al., eq. (22), highest power first.
    a : array_like
        The wanted polynomial :math:`a(z)` of eq. (25), e.g. :func:`poly_from_roots` of the
        zeros to be placed (all at 0 for deadbeat learning, :math:`a = z^k`).
    tol : float, optional
        Common-zero threshold of :func:`coprimeness` (default :data:`COMMON_ZERO_TOL`).
    cond_warn : float, optional
        Condition number above which a warning is issued (default :data:`COND_WARN`).

    Returns
    -------
    BezoutSolution
        ``h1``, ``h2``, the data, and :meth:`BezoutSolution.general` for the whole family
        :math:`(h_1 + q g_2,\; h_2 - q g_1)`.

    Raises
    ------
    CoprimenessError
        If ``g1`` and ``g2`` share a zero (the message names it) or one is the zero polynomial.
    SolverFailure
        If the solve produced non-finite numbers.

    Warns
    -----
    InaccurateSolutionWarning
        If the scaled Sylvester matrix has a condition number above ``cond_warn`` (the pair
        nearly shares a zero; the message gives the condition number and the nearest roots), or
        if the relative residual exceeds :data:`RESIDUAL_WARN`.
    """
    return _solve("diophantine", g1, g2, a, tol, cond_warn, stacklevel=3)


def bezout_family(g1: object, g2: object, a: object, *, tol: float = COMMON_ZERO_TOL,
                  cond_warn: float = COND_WARN) -> BezoutSolution:
    """Same as :func:`diophantine`: the minimal solution and the family ``general(q)``."""
    return _solve("bezout_family", g1, g2, a, tol, cond_warn, stacklevel=3)


def bezout(g1: object, g2: object, a: object, *, tol: float = COMMON_ZERO_TOL,
           cond_warn: float = COND_WARN) -> tuple[np.ndarray, np.ndarray]:
    r"""Polynomials :math:`h_1, h_2` with :math:`h_1 g_1 + h_2 g_2 = a` (Suzuki et al., eq. (25)).

    Returns the unique solution with :math:`\deg h_2 < \deg g_1` (and then
    :math:`\deg h_1 \le \max(\deg a - \deg g_1,\; \deg g_2 - 1)`); see :func:`diophantine` for
    the convention, the method, the errors and the warnings, and :func:`bezout_family` for the
    other solutions.

    Parameters
    ----------
    g1, g2, a : array_like
        Coefficients, highest power first.
    tol, cond_warn : float, optional
        As in :func:`diophantine`.

    Returns
    -------
    h1, h2 : ndarray
        Coefficients, highest power first, trimmed (the zero polynomial is ``array([0.0])``).

    Examples
    --------
    Deadbeat learning, :math:`a = z^3`, with the shapes of Suzuki et al., section 4:

    >>> g1 = mul([1.0, 2.05], [1.0, 0.103])
    >>> g2 = mul([1.0, 0.363], [1.0, -1.0])
    >>> h1, h2 = bezout(g1, g2, [1.0, 0.0, 0.0, 0.0])
    >>> np.allclose(add(mul(h1, g1), mul(h2, g2)), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    True
    """
    sol = _solve("bezout", g1, g2, a, tol, cond_warn, stacklevel=3)
    return np.array(sol.h1), np.array(sol.h2)


# ----------------------------------------------------------------------------------------------
# zero placement


def poly_from_roots(roots: object, gain: float = 1.0, tol: float = 1e-9) -> np.ndarray:
    r"""The real polynomial :math:`\mathrm{gain}\cdot\prod_i (z - r_i)`, for placing zeros.

    Real roots give factors :math:`z - r`, a conjugate pair :math:`p, \bar p` gives
    :math:`z^2 - 2\,\mathrm{Re}(p)\, z + |p|^2`, so the coefficients are real by construction.

    Parameters
    ----------
    roots : array_like of complex
        The zeros, each complex one together with its conjugate (in any order).
    gain : float, optional
        Leading coefficient (finite, non-zero).
    tol : float, optional
        A root with :math:`|\mathrm{Im}\, r| \le \mathrm{tol}\cdot\max(1, |r|)` counts as real;
        two roots pair up as conjugates when :math:`|r - \bar s| \le \mathrm{tol}\cdot\max(1, |r|)`
        (the pair is then replaced by its mean).

    Returns
    -------
    ndarray
        Real coefficients, highest power first (``[gain]`` for no roots).

    Raises
    ------
    ConjugatePairError
        If a complex root has no conjugate partner.
    """
    owner = "poly_from_roots"
    try:
        r = np.atleast_1d(np.array(roots, dtype=complex))
    except (TypeError, ValueError) as exc:
        raise DimensionError(f"{owner}: roots must be an array of numbers; got {roots!r} ({exc})") from None
    if r.ndim != 1:
        raise DimensionError(f"{owner}: roots must be 1-dimensional; got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise NonFiniteError(f"{owner}: roots must be finite; got {r}")
    g = float(as_real_array(owner, "gain", gain))
    if g == 0.0:
        raise NonFiniteError(f"{owner}: gain must be non-zero; got {g}")
    tol = _check_tol(owner, "tol", tol)
    scale = np.maximum(1.0, np.abs(r))
    is_real = np.abs(r.imag) <= tol * scale
    p = np.array([g])
    for x in r[is_real]:
        p = np.polymul(p, [1.0, -x.real])
    upper = [x for x in r[~is_real] if x.imag > 0]
    lower = [x for x in r[~is_real] if x.imag < 0]
    for x in upper:
        if lower:
            dist = np.abs(np.conj(np.array(lower)) - x)
            j = int(np.argmin(dist))
            if dist[j] <= tol * max(1.0, abs(x)):
                y = lower.pop(j)
                c = 0.5 * (x + np.conj(y))
                p = np.polymul(p, [1.0, -2.0 * c.real, abs(c) ** 2])
                continue
        raise ConjugatePairError(
            f"{owner}: complex roots must come in conjugate pairs for a real polynomial; "
            f"z = {_fmt_zero(x)} has no partner z = {_fmt_zero(np.conj(x))} within tol {tol:.3g}"
        )
    if lower:
        x = lower[0]
        raise ConjugatePairError(
            f"{owner}: complex roots must come in conjugate pairs for a real polynomial; "
            f"z = {_fmt_zero(x)} has no partner z = {_fmt_zero(np.conj(x))} within tol {tol:.3g}"
        )
    return np.asarray(p, dtype=float)
