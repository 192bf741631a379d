r"""Stable inversion of a linear SISO plant (Chen and Paden 1996), as used by Wang and Chen.

Wang and Chen, section 3.1, eqs. (6)-(17): for a plant

.. math:: \dot x = A x + B u, \qquad y = C x + D u \qquad (6), (7)

of relative degree :math:`r`, differentiate :math:`y` until :math:`u` appears,

.. math::

    y^{(k)} = C A^k x \;(k < r), \qquad y^{(r)} = C A^r x + h_r u, \qquad h_r = C A^{r-1} B
    \;(h_0 = D),

and solve for :math:`u`: the inverse system

.. math::

    \dot x = \bar A x + \bar B y^{(r)}, \quad u = \bar C x + \bar D y^{(r)}, \qquad
    \bar A = A - B C A^r / h_r,\; \bar B = B / h_r,\; \bar C = -C A^r / h_r,\; \bar D = 1 / h_r
    \qquad (8), (9).

A change of variables :math:`x = P z = P [z^c, z^s, z^u]` (10) splits it into the centre part
(:math:`r` integrators, :math:`z^c = [y, \dot y, \dots, y^{(r-1)}]`, eq. (15)), the stable part
(eigenvalues in the open left half-plane, eq. (12)) and the unstable part (open right half-plane,
eq. (13)); the eigenvalues of the last two are the zeros of the plant. With :math:`y_d` zero outside
:math:`[0, T]` (assumption A4) the bounded solution is

.. math::

    z^s(t) = 0 \;(t \le 0),\ \text{integrated forward}; \qquad
    z^u(t) = 0 \;(t \ge T),\ \text{integrated backward} \qquad (16), (17),

and :math:`u = [C^c\ C^s\ C^u] z + \bar D y^{(r)}` (14). So the inverse is non-causal: the unstable
part is non-zero before :math:`t = 0` (pre-actuation), the stable part decays after :math:`T`
(post-actuation).

How it is computed here
-----------------------
The centre part is not taken from an eigen-decomposition: the :math:`r`-fold eigenvalue 0 of
:math:`\bar A` is defective (one Jordan chain), and a numerical Schur form turns it into a cluster of
radius about :math:`\epsilon^{1/r}`, which a sort by the sign of the real part cannot classify.
Instead, the normal form (Byrnes and Isidori) gives the chain exactly:
:math:`\xi = O_r x` with :math:`O_r = [C; CA; \dots; CA^{r-1}]` (so :math:`\xi = z^c`), and
:math:`\eta = N x` with the rows of :math:`N` an orthonormal basis of the left null space of
:math:`[B, AB, \dots, A^{r-1} B]` (so :math:`N B = 0`). Then :math:`[O_r; N]` is invertible, and

.. math:: \dot\eta = F \eta + G \xi, \qquad x = M_\xi \xi + M_\eta \eta

(for :math:`r = 0`: :math:`\eta = x`, :math:`F = A - B C / D`, and :math:`G = B / D` acts on
:math:`y`). The eigenvalues of :math:`F` are the zeros of the plant; an ordered real Schur form
:math:`F = Q T Q^T` (``scipy.linalg.schur``, stable block first) and one Sylvester equation
:math:`T_{11} X - X T_{22} = -T_{12}` block-diagonalise it into :math:`z^s, z^u`. These are driven by
:math:`z^c` rather than by :math:`y^{(r)}` as in eqs. (12), (13); the two forms differ by a change of
variables :math:`z_{\text{paper}} = z - X_c z^c` that vanishes outside :math:`[0, T]` (where
:math:`z^c = 0`), so they have the same boundary conditions (16), (17) and give the same
:math:`x_d, u_d`. The gain: :math:`z^c` and its derivative :math:`[\dot y, \dots, y^{(r)}]` are both
known on the grid, so the input of the ODEs is held between samples by the cubic Hermite
interpolant, and the linear ODEs are integrated exactly for that input (one block matrix
exponential, Van Loan). The result is fourth-order accurate: the local error per unit time is about
:math:`h^4 / 384 \, \max |z^{c\,(4)}|` times the gain of the mode, :math:`10^{-10}` relative and below
for the examples of Wang and Chen on a 10 ms grid. For :math:`r = 0` the derivative of :math:`y` for
the Hermite hold comes from a quintic spline of the samples.

The sampled version (:func:`stable_inverse_discrete`) is the same split for
:math:`x(i+1) = A x(i) + B u(i)`: :math:`\xi(i) = [y(i), \dots, y(i+r-1)]`,
:math:`u(i) = (y(i+r) - C A^r x(i)) / h_r`, zeros inside the unit circle run forward, zeros outside
run backward; it is exact up to rounding.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.interpolate import make_interp_spline

from ._validation import as_real_array
from .exceptions import (
    ArgumentTypeError,
    DimensionError,
    InaccurateSolutionWarning,
    InversionError,  # noqa: F401 - re-exported
)
from .plants import Plant

__all__ = ["InversionError", "StableInverseResult", "stable_inverse", "stable_inverse_discrete"]

#: The neglected pre- and post-actuation tails are below this fraction of the peak of u and of x.
TAIL_TOL = 1e-10
#: A zero this close to the imaginary axis (continuous, times max(1, |z|)) or to the unit circle
#: (discrete) has no bounded inverse.
AXIS_TOL = 1e-9
#: y_d or a derivative at the ends of the trial above this fraction of its peak triggers a warning.
BOUNDARY_TOL = 1e-6
#: Longest tail (samples) the defaults may produce before giving up.
MAX_TAIL_SAMPLES = 5_000_000


@dataclass(frozen=True, eq=False)
class StableInverseResult:
    """A stable-inversion solution on the trial grid extended by the pre- and post-actuation.

    Attributes
    ----------
    t : ndarray
        ``(M,)`` times, from ``-pre`` to ``T + post`` (``i * dt`` of the input samples when discrete).
    u : ndarray
        ``(M,)`` the desired input :math:`u_d`.
    x : ndarray
        ``(M, n)`` the desired state :math:`x_d = P z` (eq. (10)) in the plant's own coordinates.
    y : ndarray
        ``(M,)`` the desired output: ``y_d`` on the trial, zero outside. For a sampled plant,
        ``y[k]`` is the output paired with ``u[k]``: the output at sample ``i + r`` (as in
        :func:`workbench.lift`).
    pre, post : float
        Length (s) of the pre-actuation before the trial and of the post-actuation after it.
    n_stable, n_unstable : int
        Dimensions of the stable and the unstable part (zeros in / out of the left half-plane or
        the unit disc).
    causal : bool
        True when there is no unstable part (then ``u = 0`` before the trial).
    r : int
        The relative degree.
    """

    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    y: np.ndarray
    pre: float
    post: float
    n_stable: int
    n_unstable: int
    causal: bool
    r: int


# ---------------------------------------------------------------------------- the normal form
@dataclass(frozen=True)
class _Split:
    """The inverse split into centre, stable and unstable parts (see the module docstring).

    ``x = Mc v_c + Ps zs + Pu zu`` (``Mc`` is empty for r = 0), ``zs' = As zs + Bs v``,
    ``zu' = Au zu + Bu v`` (or the sampled recursions), ``u = (y^(r) - cr x) / hr``.
    """

    r: int
    Mc: np.ndarray
    As: np.ndarray
    Bs: np.ndarray
    Ps: np.ndarray
    Au: np.ndarray
    Bu: np.ndarray
    Pu: np.ndarray
    cr: np.ndarray
    hr: float


def _fmt(z: complex) -> str:
    if abs(z.imag) <= 1e-12 * max(1.0, abs(z)):
        return f"{z.real:.6g}"
    return f"{z.real:.3g}{z.imag:+.6g}j"


def _check_siso(plant: object, owner: str) -> Plant:
    if not isinstance(plant, Plant):
        raise ArgumentTypeError(f"{owner}: plant must be a workbench Plant; got {type(plant).__name__}")
    if plant.nu != 1 or plant.ny != 1:
        raise DimensionError(
            f"{owner}: stable inversion needs a SISO plant (one input, one output); got {plant.nu} input(s)"
            f" and {plant.ny} output(s)"
        )
    return plant


def _split(plant: Plant, discrete: bool, owner: str) -> _Split:
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    n = plant.nx
    r = plant.relative_degree
    if r == 0:
        hr = float(D[0, 0])
        cr = C[0].copy()
        Mc = np.zeros((n, 0))
        Meta = np.eye(n)
        F = A - B @ C / hr
        G = B / hr
    else:
        rows, cols = [C[0]], [B[:, 0]]
        for _ in range(1, r):
            rows.append(rows[-1] @ A)
            cols.append(A @ cols[-1])
        Or = np.array(rows)
        R = np.array(cols).T
        N = sla.null_space(R.T).T  # (n - r, n), N B = 0
        if N.shape[0] != n - r:
            raise InversionError(f"{owner}: the input directions [B, AB, ...] are rank deficient")
        Tm = np.vstack([Or, N])
        Minv = np.linalg.solve(Tm, np.eye(n))
        Mc, Meta = Minv[:, :r], Minv[:, r:]
        cr = rows[-1] @ A
        hr = float(rows[-1] @ B[:, 0])
        F = N @ A @ Meta
        G = N @ A @ Mc
    m = F.shape[0]
    zeros = np.linalg.eigvals(F) if m else np.zeros(0, complex)
    if discrete:
        bad = [z for z in zeros if abs(abs(z) - 1.0) <= AXIS_TOL]
        where = "on the unit circle"
    else:
        bad = [z for z in zeros if abs(z.real) <= AXIS_TOL * max(1.0, abs(z))]
        where = "on the imaginary axis"
    if bad:
        var = "z" if discrete else "s"
        names = ", ".join(f"{var} = {_fmt(complex(z))}" for z in bad)
        raise InversionError(
            f"{owner}: the plant has a zero {where} ({names}); its inverse has a mode that neither"
            " decays forward nor backward in time, so there is no bounded stable inverse"
        )
    if m:
        T, Q, ns = sla.schur(F, output="real", sort="iuc" if discrete else "lhp")
        expected = int(np.sum(np.abs(zeros) < 1.0)) if discrete else int(np.sum(zeros.real < 0))
        if ns != expected:  # pragma: no cover - reordering changed an eigenvalue across the boundary
            raise InversionError(f"{owner}: the ordered Schur form misclassified a zero (zeros {zeros})")
    else:
        T, Q, ns = np.zeros((0, 0)), np.zeros((0, 0)), 0
    T11, T12, T22 = T[:ns, :ns], T[:ns, ns:], T[ns:, ns:]
    X = sla.solve_sylvester(T11, -T22, -T12) if 0 < ns < m else np.zeros((ns, m - ns))
    Qs, Qu = Q[:, :ns], Q[:, ns:]
    Ps = Meta @ Qs
    Pu = Meta @ (Qs @ X + Qu)
    Bs = Qs.T @ G - X @ (Qu.T @ G)
    Bu = Qu.T @ G
    return _Split(r=r, Mc=Mc, As=T11, Bs=Bs, Ps=Ps, Au=T22, Bu=Bu, Pu=Pu, cr=cr, hr=hr)


# ---------------------------------------------------------------------------- continuous time
def _hermite_step(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, ...]:
    r"""Exact step of :math:`\dot z = A z + B v` over ``h`` with ``v`` the cubic Hermite interpolant.

    Returns ``Phi, Hp0, Hp1, Hm0, Hm1`` with
    :math:`z(h) = \Phi z(0) + H_{p0} v(0) + H_{p1} v(h) + H_{m0} \dot v(0) + H_{m1} \dot v(h)`,
    from :math:`\Gamma_j = \int_0^h e^{A(h-s)} B\, s^j / j!\, ds` (one block exponential).
    """
    n, m = B.shape
    Z = np.zeros((n + 4 * m, n + 4 * m))
    Z[:n, :n] = A
    Z[:n, n : n + m] = B
    for j in range(3):
        Z[n + j * m : n + (j + 1) * m, n + (j + 1) * m : n + (j + 2) * m] = np.eye(m)
    E = sla.expm(Z * h)
    Phi = E[:n, :n]
    g0, g1, g2, g3 = (E[:n, n + j * m : n + (j + 1) * m] for j in range(4))
    Hp0 = g0 - 6 / h**2 * g2 + 12 / h**3 * g3
    Hp1 = 6 / h**2 * g2 - 12 / h**3 * g3
    Hm0 = g1 - 4 / h * g2 + 6 / h**2 * g3
    Hm1 = -2 / h * g2 + 6 / h**2 * g3
    return Phi, Hp0, Hp1, Hm0, Hm1


def _propagate(A: np.ndarray, B: np.ndarray, h: float, v: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """``z`` on the grid from ``z(0) = 0`` for ``z' = A z + B v`` (Hermite hold of v, exact)."""
    n, N = A.shape[0], v.shape[0]
    Z = np.zeros((N, n))
    if n == 0:
        return Z
    Phi, Hp0, Hp1, Hm0, Hm1 = _hermite_step(A, B, h)
    c = v[:-1] @ Hp0.T + v[1:] @ Hp1.T + dv[:-1] @ Hm0.T + dv[1:] @ Hm1.T
    Phi_T = Phi.T
    for k in range(N - 1):
        Z[k + 1] = Z[k] @ Phi_T + c[k]
    return Z


def _desired(y_d: object, t: np.ndarray, r: int, owner: str) -> tuple[np.ndarray, np.ndarray | None]:
    """``w = [y, y', ..., y^(r)]`` on the grid, and ``y'`` if r = 0 and it came from a spline."""
    N = t.size
    if callable(y_d):
        fun: Callable = y_d
        cols = []
        for k in range(r + 1):
            try:
                val = fun(t, k)
            except Exception as exc:
                raise InversionError(f"{owner}: y_d(t, {k}) failed: {exc!r}") from exc
            val = as_real_array(owner, f"y_d(t, {k})", val)
            try:
                cols.append(np.broadcast_to(val, (N,)).astype(float))
            except ValueError:
                raise DimensionError(f"{owner}: y_d(t, {k}) must return {N} values; got shape {val.shape}") from None
        w = np.column_stack(cols)
        return w, None
    arr = as_real_array(owner, "y_d", y_d)
    if arr.ndim == 2 and arr.shape == (N, r + 1):
        return arr.copy(), None
    if arr.ndim == 1 and arr.shape == (N,) or arr.ndim == 2 and arr.shape == (N, 1):
        if r > 4:
            raise InversionError(
                f"{owner}: relative degree {r} needs y_d's derivatives up to order {r}; a quintic spline of"
                " samples gives at most 4 usable ones: pass a callable or an (N, r + 1) array"
            )
        if N < 6:
            raise DimensionError(f"{owner}: a quintic spline of y_d needs at least 6 samples; got {N}")
        spl = make_interp_spline(t, arr.reshape(-1), k=5)
        w = np.column_stack([spl(t, k) for k in range(r + 1)])
        w[:, 0] = arr.reshape(-1)
        return w, (spl(t, 1) if r == 0 else None)
    raise DimensionError(
        f"{owner}: y_d must be a callable y_d(t, k), an array of shape ({N}, {r + 1}) of [y, ..., y^({r})],"
        f" or {N} samples of y; got an array of shape {arr.shape}"
    )


def _check_grid(t: object, owner: str) -> tuple[np.ndarray, float]:
    t = as_real_array(owner, "t", t)
    if t.ndim != 1 or t.size < 2:
        raise DimensionError(f"{owner}: t must be a 1-D grid of at least 2 times; got shape {t.shape}")
    d = np.diff(t)
    h = (t[-1] - t[0]) / (t.size - 1)
    if h <= 0 or np.max(np.abs(d - h)) > 1e-6 * h:
        raise DimensionError(f"{owner}: t must be uniform and increasing; steps range over [{d.min()}, {d.max()}]")
    return t, float(h)


def _tail(
    Phi: np.ndarray, z0: np.ndarray, P: np.ndarray, cu: np.ndarray, n_min: int, n_fixed: int | None,
    x_peak: float, u_peak: float, owner: str, what: str, warn: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """States ``Phi^k z0`` (k = 1, 2, ...) mapped to ``x = P z`` and ``u = cu . x``.

    With ``n_fixed`` that many; otherwise at least ``n_min`` (from the slowest eigenvalue) and on until
    the last is below ``TAIL_TOL`` of the peaks. Warns when a fixed length cuts off more than that.
    The size is bounded through ``|z|`` (not read off one sample), so that an oscillating tail is
    not stopped at a zero crossing.
    """
    n_x = P.shape[0]
    gx = float(np.linalg.norm(P, 2)) if P.size else 0.0
    gu = float(np.linalg.norm(cu @ P)) if P.size else 0.0

    def size(z: np.ndarray) -> float:
        nz = float(np.linalg.norm(z))
        return max(gx * nz / x_peak, gu * nz / u_peak)

    Z: list[np.ndarray] = []
    z = z0.copy()
    if z.size == 0 or not np.any(z):
        k = n_fixed if n_fixed is not None else 0
        return np.zeros((k, n_x)), np.zeros(k)
    target = n_fixed if n_fixed is not None else n_min
    while True:
        while len(Z) < target:
            z = Phi @ z
            Z.append(z)
        if n_fixed is not None:
            cut = size(Phi @ z)
            if warn and cut > TAIL_TOL:
                warnings.warn(
                    f"{owner}: the {what} asked for cuts off a tail of {cut:.3g} of the peak"
                    f" (more than {TAIL_TOL:g}); the inverse does not reproduce y_d to that level",
                    InaccurateSolutionWarning, stacklevel=3,
                )
            break
        if size(z) <= TAIL_TOL:
            break
        if target >= MAX_TAIL_SAMPLES:
            raise InversionError(
                f"{owner}: the {what} does not decay below {TAIL_TOL:g} of the peak within {MAX_TAIL_SAMPLES}"
                " samples (a zero very close to the stability boundary); give its length explicitly"
            )
        target = min(max(target + 1, int(target * 1.25)), MAX_TAIL_SAMPLES)
    Zs = np.array(Z).reshape(len(Z), -1)
    X = Zs @ P.T
    return X, X @ cu


def _n_samples(value: float | None, h: float, owner: str, name: str) -> int | None:
    if value is None:
        return None
    v = float(value)
    if not np.isfinite(v) or v < 0:
        raise DimensionError(f"{owner}: {name} must be a non-negative number of seconds; got {value!r}")
    return int(math.ceil(v / h - 1e-9))


def stable_inverse(plant: Plant, y_d: object, t: object, pre: float | None = None,
                   post: float | None = None) -> StableInverseResult:
    r"""The stable inverse of a continuous SISO plant (Wang and Chen eqs. (6)-(17); Chen and Paden 1996).

    Parameters
    ----------
    plant : Plant
        Continuous-time, one input, one output, relative degree ``r >= 0``, stable or unstable,
        with no zero on the imaginary axis (``InversionError`` names it otherwise).
    y_d : callable or ndarray
        The desired output and its derivatives up to order ``r`` on the grid: a callable
        ``y_d(t, k)`` returning :math:`y_d^{(k)}(t)` for ``k = 0..r``; an array ``(len(t), r + 1)``
        of :math:`[y, \dot y, \dots, y^{(r)}]`; or ``len(t)`` samples of :math:`y` alone, then
        differentiated by a quintic interpolating spline (``make_interp_spline(k=5)``), which limits
        the accuracy (errors of order :math:`h^{6-k}` in the k-th derivative, larger at the ends).
        ``y_d`` is zero outside the grid (assumption A4); if it or a derivative is not (near) zero
        at either end, ``InaccurateSolutionWarning``: the true inverse then has jumps there.
    t : ndarray
        Uniform grid on ``[0, T]``.
    pre, post : float, optional
        Lengths (s) of the pre-actuation (before ``t[0]``, the unstable part) and post-actuation
        (after ``t[-1]``, the stable part), rounded up to whole steps. By default long enough that
        the neglected tails are below ``TAIL_TOL = 1e-10`` of the peak of ``u`` and of ``x``: at least
        :math:`\ln(10^{10}) / \sigma` with :math:`\sigma` the smallest :math:`|\mathrm{Re}|` of the
        unstable (stable) zeros, longer if the tail is still larger there. A shorter length that
        cuts off more than that warns.

    Returns
    -------
    StableInverseResult
        On the grid extended to ``[-pre, T + post]``.

    Notes
    -----
    Method and accuracy: see the module docstring (normal form, ordered real Schur form plus a
    Sylvester equation, exact integration with a cubic Hermite hold of the input; fourth order in
    the step). Eqs. (16), (17): the stable part starts at zero at ``t = 0`` and runs forward, the
    unstable part ends at zero at ``t = T`` and runs backward; both are continued as free
    responses into the post- and pre-actuation.

    Examples
    --------
    The nonminimum-phase :math:`(1 - s)/(s + 1)^2` (a zero at :math:`s = +1`): its bounded inverse starts before
    the trial, by a pre-actuation long enough that the neglected tail is below :math:`10^{-10}`,
    :math:`\ln(10^{10}) / 1 = 23.03` s rounded up to whole steps. Simulating the plant on the inverse with scipy's
    ``lsim`` reproduces the desired output:

    >>> import numpy as np
    >>> from scipy.signal import lsim
    >>> import workbench as wb
    >>> from workbench.inversion import stable_inverse
    >>> plant = wb.Plant.from_tf([-1.0, 1.0], [1.0, 2.0, 1.0])
    >>> t = np.linspace(0, 10, 201)
    >>> res = stable_inverse(plant, np.sin(np.pi * t / 10) ** 4, t)
    >>> print(res.n_unstable, res.causal, f"{res.pre:.2f} {np.log(1e10):.2f}")
    1 False 23.05 23.03
    >>> _, y, _ = lsim(([-1.0, 1.0], [1.0, 2.0, 1.0]), res.u, res.t - res.t[0])
    >>> print(np.abs(y - res.y).max() < 1e-3)
    True
    """
    owner = "stable_inverse"
    plant = _check_siso(plant, owner)
    plant.require_continuous(owner)
    t, h = _check_grid(t, owner)
    sp = _split(plant, discrete=False, owner=owner)
    r, n, N = sp.r, plant.nx, t.size
    n_pre_req = _n_samples(pre, h, owner, "pre")
    n_post_req = _n_samples(post, h, owner, "post")

    w, dy_spline = _desired(y_d, t, r, owner)
    # A4: y_d and its derivatives vanish at the ends
    off = []
    for k in range(r + 1):
        peak = float(np.max(np.abs(w[:, k])))
        if peak > 0 and max(abs(w[0, k]), abs(w[-1, k])) > BOUNDARY_TOL * peak:
            off.append(f"y_d^({k}) is {w[0, k]:.3g} at t = {t[0]:g} and {w[-1, k]:.3g} at t = {t[-1]:g} (peak {peak:.3g})")
    if off:
        warnings.warn(
            f"{owner}: {'; '.join(off)}; y_d is taken as zero outside the grid (Wang and Chen, A4), so the"
            " inverse has jumps there and reproduces them only approximately",
            InaccurateSolutionWarning, stacklevel=2,
        )
    # the input of the zero dynamics and its derivative
    if r == 0:
        v = w[:, :1]
        dv = (dy_spline if dy_spline is not None else make_interp_spline(t, w[:, 0], k=min(5, N - 1))(t, 1))[:, None]
    else:
        v, dv = w[:, :r], w[:, 1:]
    Zs = _propagate(sp.As, sp.Bs, h, v, dv)
    # backward: tau = -t, dz/dtau = -Au z - Bu v(-tau), dv/dtau = -v'
    Zu = _propagate(-sp.Au, -sp.Bu, h, v[::-1], -dv[::-1])[::-1]
    X = v @ sp.Mc.T if r else np.zeros((N, n))
    X = X + Zs @ sp.Ps.T + Zu @ sp.Pu.T
    U = (w[:, r] - X @ sp.cr) / sp.hr
    cu = -sp.cr / sp.hr
    x_peak = max(float(np.max(np.abs(X), initial=0.0)), 1e-300)
    u_peak = max(float(np.max(np.abs(U))), 1e-300)

    ns, nu = sp.As.shape[0], sp.Au.shape[0]
    zs = np.linalg.eigvals(sp.As) if ns else np.zeros(0)
    zu = np.linalg.eigvals(sp.Au) if nu else np.zeros(0)
    log_tol = math.log(1.0 / TAIL_TOL)
    n_post_min = int(math.ceil(log_tol / (np.min(-zs.real) * h))) if ns else 0
    n_pre_min = int(math.ceil(log_tol / (np.min(zu.real) * h))) if nu else 0
    Phi_s = sla.expm(sp.As * h)
    Phi_u = sla.expm(-sp.Au * h)
    Xpost, Upost = _tail(Phi_s, Zs[-1], sp.Ps, cu, n_post_min, n_post_req, x_peak, u_peak, owner, "post-actuation")
    Xpre, Upre = _tail(Phi_u, Zu[0], sp.Pu, cu, n_pre_min, n_pre_req, x_peak, u_peak, owner, "pre-actuation")
    n_pre, n_post = Xpre.shape[0], Xpost.shape[0]
    t_ext = np.concatenate([t[0] - h * np.arange(n_pre, 0, -1), t, t[-1] + h * np.arange(1, n_post + 1)])
    x_ext = np.vstack([Xpre[::-1], X, Xpost])
    u_ext = np.concatenate([Upre[::-1], U, Upost])
    y_ext = np.concatenate([np.zeros(n_pre), w[:, 0], np.zeros(n_post)])
    return _result(t_ext, u_ext, x_ext, y_ext, n_pre * h, n_post * h, ns, nu, r)


def _result(t, u, x, y, pre, post, ns, nu, r) -> StableInverseResult:
    for a in (t, u, x, y):
        a.setflags(write=False)
    return StableInverseResult(t=t, u=u, x=x, y=y, pre=float(pre), post=float(post), n_stable=int(ns),
                               n_unstable=int(nu), causal=nu == 0, r=int(r))


# ---------------------------------------------------------------------------- discrete time
def stable_inverse_discrete(plant_d: Plant, y: object, pre: float | None = None,
                            post: float | None = None) -> StableInverseResult:
    r"""The stable inverse of a sampled SISO plant: the discrete counterpart of Wang and Chen eqs. (6)-(17).

    For :math:`x(i+1) = A x(i) + B u(i)`, :math:`y(i) = C x(i) + D u(i)` of relative degree
    :math:`r` (the first non-zero Markov parameter :math:`h_r`):
    :math:`\xi(i) = [y(i), \dots, y(i+r-1)] = O_r x(i)` (the centre part, a chain of delays),
    :math:`u(i) = (y(i+r) - C A^r x(i)) / h_r`, and the zero dynamics
    :math:`\eta(i+1) = F \eta(i) + G \xi(i)` (for :math:`r = 0`, :math:`G` acts on :math:`y(i)`)
    split by an ordered real Schur form into the zeros inside the unit circle, run forward from
    zero before the trial, and those outside, run backward from zero after it (Chen and Paden 1996).
    Exact up to rounding: no derivatives, no interpolation.

    Parameters
    ----------
    plant_d : Plant
        Sampled (``dt`` set), one input, one output, no zero on the unit circle.
    y : array_like
        ``(N,)`` desired outputs paired with the inputs as in :func:`workbench.lift`: ``y[i]`` is
        the output at sample ``i + r``, driven by ``u(i)``. Zero outside the trial.
    pre, post : float, optional
        Seconds of pre-actuation (before sample 0) and post-actuation (after sample ``N - 1``),
        rounded up to whole samples; by default until the tails are below ``TAIL_TOL`` of the peak.
        The post-actuation is at least ``r dt`` by default: the ``r`` outputs after the trial must be
        held at zero too (``(r + 1) dt`` with a stable part, whose free response then decays).

    Returns
    -------
    StableInverseResult
        ``t = i dt`` for the input samples ``i = -n_pre .. N - 1 + n_post``; ``x[k]`` is the state at
        sample ``i``, ``y[k]`` the output at sample ``i + r`` (``y`` on the trial, zero elsewhere).
        Driving the model from ``x[0]`` with ``u`` gives ``y``.
    """
    owner = "stable_inverse_discrete"
    plant_d = _check_siso(plant_d, owner)
    dt = plant_d.require_discrete(owner)
    yv = as_real_array(owner, "y", y)
    if yv.ndim == 2 and yv.shape[1] == 1:
        yv = yv[:, 0]
    if yv.ndim != 1 or yv.size < 1:
        raise DimensionError(f"{owner}: y must be a 1-D sequence of desired outputs; got shape {yv.shape}")
    sp = _split(plant_d, discrete=True, owner=owner)
    r, n, N = sp.r, plant_d.nx, yv.size
    n_pre_req = _n_samples(pre, dt, owner, "pre")
    n_post_req = _n_samples(post, dt, owner, "post")

    # core samples i = 0 .. N + r; Y(j) = output at sample j = yv[j - r]
    K = N + r + 1
    ypad = np.concatenate([np.zeros(r), yv, np.zeros(r + 1)])  # ypad[j] = Y(j), j = 0 .. N + 2r
    if r == 0:
        v = ypad[:K, None]
    else:
        v = np.column_stack([ypad[k : k + K] for k in range(r)])  # xi(i) = [Y(i), ..., Y(i + r - 1)]
    ns, nu = sp.As.shape[0], sp.Au.shape[0]
    Zs = np.zeros((K, ns))
    if ns:
        cs = v @ sp.Bs.T
        AsT = sp.As.T
        for i in range(K - 1):
            Zs[i + 1] = Zs[i] @ AsT + cs[i]
    Zu = np.zeros((K, nu))
    if nu:
        Ainv = np.linalg.inv(sp.Au)
        cu_in = v @ (Ainv @ sp.Bu).T
        AiT = Ainv.T
        for i in range(K - 2, -1, -1):
            Zu[i] = Zu[i + 1] @ AiT - cu_in[i]
    X = v @ sp.Mc.T if r else np.zeros((K, n))
    X = X + Zs @ sp.Ps.T + Zu @ sp.Pu.T
    Yr = ypad[r : r + K]  # Y(i + r) = yv[i]
    U = (Yr - X @ sp.cr) / sp.hr
    if ns == 0:  # the last core sample only starts the stable tail: without one, x = 0 and u = 0 there
        X, U, Yr, K = X[:-1], U[:-1], Yr[:-1], K - 1
    cu = -sp.cr / sp.hr
    x_peak = max(float(np.max(np.abs(X), initial=0.0)), 1e-300)
    u_peak = max(float(np.max(np.abs(U))), 1e-300)

    log_tol = math.log(1.0 / TAIL_TOL)
    if ns:
        rho = float(np.max(np.abs(np.linalg.eigvals(sp.As))))
        n_post_min = ns if rho == 0 else int(math.ceil(log_tol / -math.log(rho))) + ns
    else:
        n_post_min = 0
    if nu:
        rho = 1.0 / float(np.min(np.abs(np.linalg.eigvals(sp.Au))))
        n_pre_min = int(math.ceil(log_tol / -math.log(rho)))
        Phi_u = np.linalg.inv(sp.Au)
    else:
        n_pre_min, Phi_u = 0, np.zeros((0, 0))
    core_after = K - N  # samples of the core after the last given one (r + 1, or r without a stable part)
    truncate = n_post_req is not None and n_post_req < core_after
    # a post-actuation shorter than the core: one tail sample, then cut (and warn) below
    n_tail_req = None if n_post_req is None else (1 if truncate else n_post_req - core_after)
    Xpost, Upost = _tail(sp.As, Zs[-1], sp.Ps, cu, n_post_min, n_tail_req, x_peak, u_peak, owner, "post-actuation",
                         warn=not truncate)
    Xpre, Upre = _tail(Phi_u, Zu[0], sp.Pu, cu, n_pre_min, n_pre_req, x_peak, u_peak, owner, "pre-actuation")
    n_pre = Xpre.shape[0]
    x_ext = np.vstack([Xpre[::-1], X, Xpost])
    u_ext = np.concatenate([Upre[::-1], U, Upost])
    y_ext = np.concatenate([np.zeros(n_pre), Yr, np.zeros(Xpost.shape[0])])
    if truncate:
        assert n_post_req is not None
        keep = n_pre + N + n_post_req
        dropped = max(float(np.max(np.abs(x_ext[keep:]))) / x_peak, float(np.max(np.abs(u_ext[keep:]))) / u_peak)
        if dropped > TAIL_TOL:
            warnings.warn(
                f"{owner}: the post-actuation of {n_post_req} samples cuts off {dropped:.3g} of the peak",
                InaccurateSolutionWarning, stacklevel=2,
            )
        x_ext, u_ext, y_ext = x_ext[:keep], u_ext[:keep], y_ext[:keep]
    M = u_ext.size
    idx = np.arange(-n_pre, M - n_pre)
    n_post = M - n_pre - N
    return _result(idx * dt, u_ext, x_ext, y_ext, n_pre * dt, n_post * dt, ns, nu, r)
