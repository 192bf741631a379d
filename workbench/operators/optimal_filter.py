r"""An FIR learning filter that minimises Suzuki et al.'s learning criterion, by second-order cone programming.

The filter leads the error by ``n_noncausal`` samples and has ``n_causal`` taps at delays ``>= 0``,

.. math:: H(z) = \sum_{k=-n_{nc}}^{n_c - 1} c_k\, z^{-k},

one tap vector per error channel (a row :math:`H = (h_1, h_2)` for position and velocity errors, so
that :math:`H G = h_1 g_1 + h_2 g_2`). Its coefficients minimise the learning criterion of Suzuki et
al. (eq. (15); eq. (9) with one output),

.. math:: \min_{c,\,t}\ t \quad \text{s.t.}\quad |1 - H(e^{j\omega_i T}) G(e^{j\omega_i T})| \le t
   \quad \text{for every grid frequency } \omega_i \in [0, \pi/T].

:math:`H G` is affine in the taps, so each grid point is one second-order cone
:math:`\|(\mathrm{Re}, \mathrm{Im})(1 - H G)\|_2 \le t` (solved by Clarabel called directly on the assembled cone
matrices by default, any other cone solver through cvxpy, by an exchange method over the grid that ends at the
whole-grid optimum; see :func:`optimal_fir`).
Options keep it an SOCP:

- ``plants``: more plants sharing ``t`` (min-max over a plant set);
- ``uncertainty`` :math:`W(\omega) \ge 0`: :math:`|1 - HG| + W |HG| \le t`, which guarantees
  :math:`|1 - H G (1 + \Delta)| \le t` for every :math:`|\Delta(e^{j\omega T})| \le W(\omega)`
  AT THE GRID FREQUENCIES (two cones per point, with a slack :math:`s \ge |HG|`); between grid points
  nothing is guaranteed and nothing re-checks it (a lightly damped plant on a 128-point grid showed
  0.72 where t = 0.30): use a dense grid. ``hf_bound`` is likewise enforced on the grid only;
- ``hf_bound = (w_from, b)``: :math:`\|H(e^{j\omega T})\|_2 \le b` for :math:`\omega \ge w_{from}`.

Caveat (Suzuki et al., eqs. (16)-(17)): an unstable zero :math:`z_0` of :math:`G` forces
:math:`\sup |1 - HG| \ge 1` only for filters that lead by at most the relative degree ``r``
(then :math:`1 - HG` is analytic on :math:`|z| \ge 1` including infinity). With ``m`` extra
samples of lead the bound becomes :math:`|z_0|^{-m}`, e.g. reached by
:math:`H G = 1 - (z/z_0)^m`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._validation import as_real_array, positive_int
from ..convex import SOCPCertificate, check_status
from ..exceptions import (
    ArgumentTypeError,
    DimensionError,
    InaccurateSolutionWarning,
    NonFiniteError,
    OutOfRangeError,
    SolverFailure,
    TimeDomainError,
    UnstableSystemError,
)
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from ..plants import Plant
from ..stability import CriterionResult, learning_criterion
from .base import FilterLaw
from .registry import register

__all__ = ["OptimalFilter", "OptimalFirResult", "SOCPCertificate", "design_grid", "optimal_fir"]

#: Decades of logarithmic grid below the Nyquist frequency (added to the linear grid).
LOG_DECADES = 4.0
#: Tap directions with a singular value below this times the largest are dropped (they change no cone).
RANK_TOL = 1e-10
#: The exchange method adds grid points whose cones are violated by more than this times max(1, t).
EXCHANGE_TOL = 1e-9
#: At most this many SOCPs in the exchange method.
MAX_EXCHANGES = 50

#: Solve with Clarabel's own interface on the assembled cone matrices (no cvxpy compile) when the solver is
#: ``"CLARABEL"``; False sends every solve through cvxpy (the reference the tests compare with).
DIRECT_CLARABEL = True
#: Clarabel's statuses in cvxpy's vocabulary (as cvxpy's Clarabel interface maps them).
_CLARABEL_STATUS = {
    "Solved": "optimal", "AlmostSolved": "optimal_inaccurate", "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate", "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate", "MaxIterations": "user_limit", "MaxTime": "user_limit",
}

#: ``uncertainty`` of :func:`optimal_fir`: a weight, a function of the frequencies, or None.
Uncertainty = float | Callable[[np.ndarray], np.ndarray] | None


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class OptimalFirResult:
    r"""What :func:`optimal_fir` found.

    Attributes
    ----------
    filter : LearningFilter
        :math:`H(z)`, one channel per plant output (``LearningFilter.from_fir(taps, lead, dt)``).
    taps : ndarray
        ``(ny, n_taps)``; ``taps[j, l]`` is :math:`c_{l - \mathrm{lead}}` of channel ``j``.
    lead : int
        ``n_noncausal``: the samples of future error the filter may use.
    objective : float
        The SOCP optimum ``t``: the grid criterion, robust over ``plants`` and ``uncertainty``.
    grid_criterion : float
        :math:`\max_i |1 - HG|` of the nominal plant over the grid (numpy, from the taps).
    criterion : CriterionResult
        Exact re-check on the nominal plant (``learning_criterion(..., method="exact")``).
    robust_criterion : float or None
        Largest exact criterion over the nominal and ``plants`` (``None`` without ``plants``).
    gap : float
        ``criterion.value - grid_criterion``: what the grid missed (``>= 0`` up to rounding).
    frequencies : ndarray
        The design grid (rad/s), from 0 to :math:`\pi/T`.
    status : str
        The solve's status in cvxpy's words (``"optimal"`` or ``"optimal_inaccurate"``; Clarabel's mapped alike).
    certificate : SOCPCertificate
        Our KKT check of the solver's answer.
    solve_time : float
        Wall time of the solves (s), summed over the SOCPs: Clarabel's, or ``Problem.solve`` with cvxpy's compilation.
    working_frequencies : ndarray
        The grid points whose cones the last SOCP held (all of ``frequencies`` without exchange).
    iterations : int
        SOCPs solved (1 without exchange).
    """

    filter: LearningFilter
    taps: np.ndarray
    lead: int
    objective: float
    grid_criterion: float
    criterion: CriterionResult
    robust_criterion: float | None
    gap: float
    frequencies: np.ndarray
    status: str
    certificate: SOCPCertificate
    solve_time: float
    working_frequencies: np.ndarray
    iterations: int


# --------------------------------------------------------------------------- validation


def _nonneg_int(owner: str, name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ArgumentTypeError(f"{owner}: {name} must be a non-negative integer; got {type(value).__name__} {value!r}")
    if value < 0:
        raise OutOfRangeError(f"{owner}: {name} must be a non-negative integer; got {value!r}")
    return int(value)


def _nonneg_float(owner: str, name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ArgumentTypeError(f"{owner}: {name} must be a real number; got {type(value).__name__} {value!r}") from None
    if not np.isfinite(x):
        raise NonFiniteError(f"{owner}: {name} must be finite and >= 0; got {x}")
    if x < 0:
        raise OutOfRangeError(f"{owner}: {name} must be >= 0; got {x}")
    return x


def _check_options(owner: str, n_causal, n_noncausal, plants, uncertainty, hf_bound, n_grid, solver, solver_options):
    """Validate the hyperparameters; returns them normalised."""
    n_c = _nonneg_int(owner, "n_causal", n_causal)
    n_nc = _nonneg_int(owner, "n_noncausal", n_noncausal)
    if n_c + n_nc < 1:
        raise OutOfRangeError(f"{owner}: n_causal + n_noncausal must be >= 1 (at least one tap); got {n_c} + {n_nc}")
    n_grid = positive_int(owner, "n_grid", n_grid)
    if n_grid < 2:
        raise OutOfRangeError(f"{owner}: n_grid must be >= 2 (the grid holds 0 and pi/T); got {n_grid}")
    if isinstance(plants, Plant) or not isinstance(plants, Sequence):
        raise ArgumentTypeError(f"{owner}: plants must be a sequence of Plant; got {type(plants).__name__}")
    plants = tuple(plants)
    for k, p in enumerate(plants):
        if not isinstance(p, Plant):
            raise ArgumentTypeError(f"{owner}: plants[{k}] must be a Plant; got {type(p).__name__}")
    if uncertainty is not None and not callable(uncertainty):  # a number, or refused here
        uncertainty = _nonneg_float(owner, "uncertainty", uncertainty)
    if hf_bound is not None:
        if isinstance(hf_bound, str) or not isinstance(hf_bound, Sequence) or len(hf_bound) != 2:
            raise DimensionError(f"{owner}: hf_bound must be a pair (w_from [rad/s], bound); got {hf_bound!r}")
        hf_bound = (_nonneg_float(owner, "hf_bound[0] (w_from)", hf_bound[0]),
                    _nonneg_float(owner, "hf_bound[1] (bound)", hf_bound[1]))
    if not isinstance(solver, str):
        raise ArgumentTypeError(f"{owner}: solver must be the name of a cvxpy solver (a str); got {type(solver).__name__}")
    if _direct_clarabel(solver):
        pass  # solved by Clarabel directly: no cvxpy import (see _GridSOCP.solve)
    elif solver.upper() not in _cvxpy_solvers():
        raise SolverFailure(f"{owner}: solver must be the name of an installed cvxpy solver {_cvxpy_solvers()};"
                            f" got {solver!r}")
    if solver_options is not None and not isinstance(solver_options, Mapping):
        raise ArgumentTypeError(f"{owner}: solver_options must be a mapping; got {type(solver_options).__name__}")
    return n_c, n_nc, plants, uncertainty, hf_bound, n_grid, solver.upper(), dict(solver_options or {})


def _direct_clarabel(solver: str) -> bool:
    """True if the SOCPs go to Clarabel's own interface (``solver`` names Clarabel, :data:`DIRECT_CLARABEL`, and
    clarabel imports); otherwise through cvxpy."""
    return solver.upper() == "CLARABEL" and DIRECT_CLARABEL and _clarabel_available()


def _clarabel_available() -> bool:
    try:
        import clarabel  # noqa: F401
    except ImportError:
        return False
    return True


def _cvxpy_solvers() -> list[str]:
    import cvxpy as cp

    return cp.installed_solvers()


def _check_plant(owner: str, what: str, p: Plant, ref: Plant | None = None) -> None:
    dt = p.require_discrete(owner)
    if p.nu != 1:
        raise DimensionError(f"{owner}: {what} must have one input (a row H = (h_1, ..., h_ny)); got {p.nu} inputs")
    if ref is not None:
        if not np.isclose(dt, ref.dt, rtol=1e-12, atol=0):
            raise TimeDomainError(f"{owner}: {what} has dt={dt}, the design plant dt={ref.dt}")
        if p.ny != ref.ny:
            raise DimensionError(f"{owner}: {what} must have {ref.ny} output(s) like the design plant; got {p.ny}")
    if not p.is_stable():
        raise UnstableSystemError(f"{owner}: {what} {p.name!r} is unstable (largest |pole|"
                                  f" {np.max(np.abs(p.poles())):.6g}); the criterion needs a stable plant")


# --------------------------------------------------------------------------- the SOCP


def design_grid(dt: float, n_grid: int, extra: Sequence[float] = ()) -> np.ndarray:
    r"""Linear points on :math:`[0, \pi/T]` (both ends included) united with log-spaced points
    over ``LOG_DECADES`` decades below :math:`\pi/T`, plus ``extra`` points; sorted, unique."""
    w_n = np.pi / dt
    n_lin = max(2, n_grid - n_grid // 2)
    lin = np.linspace(0.0, w_n, n_lin)
    log = np.geomspace(w_n * 10.0**-LOG_DECADES, w_n, n_grid - n_lin, endpoint=False)
    extra = [x for x in extra if 0.0 <= x <= w_n]
    return np.unique(np.concatenate([lin, log, extra]))


@dataclass(frozen=True, eq=False)
class _Cones:
    """Cones ``(U y + u0, V[k] y + v0[k])``: ``U`` (m, n) sparse, ``V`` list of (m, n) sparse."""

    U: sp.csr_matrix
    u0: np.ndarray
    V: list[sp.csr_matrix]
    v0: list[np.ndarray]
    freq: np.ndarray  # grid index of each row


def _cone(U, u0, V, v0, freq: np.ndarray | None = None) -> _Cones:
    m = U.shape[0]
    return _Cones(sp.csr_matrix(U), np.broadcast_to(np.asarray(u0, float), (m,)).copy(),
                  [sp.csr_matrix(v) for v in V], [np.broadcast_to(np.asarray(b, float), (m,)).copy() for b in v0],
                  np.arange(m) if freq is None else np.asarray(freq))


def _kkt(c: np.ndarray, y: np.ndarray, cones: list[_Cones], duals: list, slices: dict[str, slice]) -> SOCPCertificate:
    """Residuals of the KKT conditions (see :class:`SOCPCertificate`)."""
    grad = c.astype(float).copy()
    absterm = np.abs(c).astype(float)
    primal = dual = comp = dual_obj = 0.0
    s_max = z_max = 1.0
    for cone, (z0, Z1) in zip(cones, duals, strict=True):
        z0 = np.asarray(z0, float).reshape(-1)
        Z1 = np.asarray(Z1, float).reshape(len(cone.V), -1)
        su = cone.U @ y + cone.u0
        sv = np.stack([V @ y + b for V, b in zip(cone.V, cone.v0, strict=True)])
        grad -= cone.U.T @ z0 + sum(V.T @ z for V, z in zip(cone.V, Z1, strict=True))
        absterm += abs(cone.U).T @ np.abs(z0) + sum(abs(V).T @ np.abs(z) for V, z in zip(cone.V, Z1, strict=True))
        primal = max(primal, float(np.max(np.linalg.norm(sv, axis=0) - su, initial=0.0)))
        dual = max(dual, float(np.max(np.linalg.norm(Z1, axis=0) - z0, initial=0.0)))
        comp += float(np.sum(np.abs(z0 * su + np.sum(Z1 * sv, axis=0))))
        dual_obj -= float(z0 @ cone.u0 + sum(z @ b for z, b in zip(Z1, cone.v0, strict=True)))
        s_max = max(s_max, float(np.max(np.abs(su))), float(np.max(np.abs(sv))))
        z_max = max(z_max, float(np.max(np.abs(z0))), float(np.max(np.abs(Z1))))
    rel = np.abs(grad) / np.maximum(absterm, 1.0)  # ||c|| = 1: inactive cones' tiny terms are not amplified
    obj = float(c @ y)
    scale = max(1.0, abs(obj))

    def part(name: str) -> float:
        r = rel[slices[name]]
        return float(np.max(r)) if r.size else 0.0

    parts = {name: part(name) for name in ("t", "taps", "slack")}
    return SOCPCertificate(
        stationarity=max(parts.values()), primal_feasibility=primal / s_max, dual_feasibility=dual / z_max,
        complementarity=comp / scale, duality_gap=abs(obj - dual_obj) / scale, objective=obj,
        dual_objective=dual_obj, stationarity_parts=parts,
    )


def optimal_fir(
    plant: Plant,
    n_causal: int,
    n_noncausal: int,
    plants: Sequence[Plant] = (),
    uncertainty: Uncertainty = None,
    hf_bound: tuple[float, float] | None = None,
    n_grid: int = 1024,
    solver: str = "CLARABEL",
    solver_options: Mapping[str, Any] | None = None,
    exchange: bool = True,
) -> OptimalFirResult:
    r"""The FIR learning filter minimising Suzuki et al.'s criterion (eq. (15)) on a frequency grid.

    .. math:: \min_{c,t}\ t \ \text{ s.t. }\ |1 - H G_p| + W |H G_p| \le t \ \ (\text{every grid } \omega,
       \text{ every plant } p), \quad \|H\| \le b \ \ (\omega \ge w_{from}),

    with :math:`H(z) = \sum_{k=-n_{nc}}^{n_c-1} c_k z^{-k}` (``W = 0`` without ``uncertainty``).
    See the module docstring for the options.

    Parameters
    ----------
    plant : Plant
        The nominal stable sampled plant, one input, one or more outputs.
    n_causal, n_noncausal : int
        Taps at delays ``0 .. n_causal - 1`` and at leads ``1 .. n_noncausal``.
    plants : sequence of Plant
        Further plants (same ``dt``, one input, same outputs) the bound ``t`` must also hold for.
    uncertainty : float or callable, optional
        Multiplicative bound :math:`W(\omega) \ge 0` (a number, or ``w [rad/s] -> weights``).
    hf_bound : (float, float), optional
        ``(w_from [rad/s], bound)``: :math:`\|H(e^{j\omega T})\|_2 \le` ``bound`` for grid :math:`\omega \ge` ``w_from``.
    n_grid : int
        About how many grid frequencies (half linear, half logarithmic; see :func:`design_grid`).
    solver : str
        ``"CLARABEL"`` (default: Clarabel's own interface, no cvxpy) or another cvxpy solver name that handles
        second-order cones (SCS, ...), solved through cvxpy.
    solver_options : mapping, optional
        Clarabel's settings (``DefaultSettings`` attributes, e.g. ``{"tol_gap_rel": 1e-10}``), or for another solver
        passed to ``Problem.solve`` (e.g. ``{"eps_abs": 1e-9}`` for SCS).
    exchange : bool
        Solve by the exchange method (default): start from a subset of the grid, add the grid points
        whose cones the answer violates (local maxima), re-solve, until none is violated by more than
        ``EXCHANGE_TOL``. It ends at the optimum of the whole-grid SOCP, but each SOCP has tens of cones
        instead of thousands of nearly parallel ones, which keeps the interior-point solver accurate
        (on a dense grid Clarabel often stalls at "AlmostSolved"). ``False``: one SOCP over the whole grid.
        Either way the certificate is for the whole-grid SOCP (cones left out have zero duals).

    Raises
    ------
    SolverFailure
        When the solver fails or returns any status but ``"optimal"`` (``"optimal_inaccurate"``
        only warns, :class:`~workbench.exceptions.InaccurateSolutionWarning`). The problem is
        always feasible (``H = 0`` with ``t = 1``), so this is never infeasibility.
    """
    owner = "optimal_fir"
    n_c, n_nc, plants, uncertainty, hf_bound, n_grid, solver, options = _check_options(
        owner, n_causal, n_noncausal, plants, uncertainty, hf_bound, n_grid, solver, solver_options)
    if not isinstance(exchange, (bool, np.bool_)):
        raise ArgumentTypeError(f"{owner}: exchange must be True or False; got {exchange!r}")
    if not isinstance(plant, Plant):
        raise ArgumentTypeError(f"{owner}: plant must be a Plant; got {type(plant).__name__}")
    _check_plant(owner, "plant", plant)
    for k, p in enumerate(plants):
        _check_plant(owner, f"plants[{k}]", p, plant)
    dt, ny, n_taps = float(plant.dt), plant.ny, n_c + n_nc
    if hf_bound is not None and hf_bound[0] > np.pi / dt:
        raise DimensionError(f"{owner}: hf_bound w_from must be <= pi/T = {np.pi / dt:.6g} rad/s (no grid point"
                             f" above it); got {hf_bound[0]}")
    w = design_grid(dt, n_grid, () if hf_bound is None else (hf_bound[0],))
    m = w.size
    W = None
    if uncertainty is not None:
        W = uncertainty(w.copy()) if callable(uncertainty) else uncertainty
        W = np.broadcast_to(as_real_array(owner, "uncertainty(w)", W), (m,)).copy() if np.ndim(W) == 0 \
            else as_real_array(owner, "uncertainty(w)", W)
        if W.shape != (m,):
            raise DimensionError(f"{owner}: uncertainty(w) must return shape ({m},) for {m} frequencies; got {W.shape}")
        if np.any(W < 0):
            raise NonFiniteError(f"{owner}: uncertainty weights must be >= 0; got min {W.min():.6g}")

    # H(e^{jwT}) G_p(e^{jwT}) = A_p x with taps c = x * scale (channel j, tap l at column j * n_taps + l)
    real = (w == 0.0) | (w == np.pi / dt)  # real responses there: drop the rounding
    E = np.exp(-1j * np.outer(w, np.arange(n_taps) - n_nc) * dt)  # (m, n_taps)
    E[real] = np.round(E[real].real)
    Gs = [p.frequency_response(w)[:, :, 0] for p in (plant, *plants)]  # (m, ny) each
    for g in Gs:
        g[real] = g[real].real
    rms = np.sqrt(np.mean(np.concatenate([np.abs(g) ** 2 for g in Gs]), axis=0))
    scale = np.repeat(1.0 / np.where(rms > 0, rms, 1.0), n_taps)  # unit RMS gain per channel
    A = [(g[:, :, None] * E[:, None, :]).reshape(m, ny * n_taps) * scale for g in Gs]
    band = None if hf_bound is None else np.flatnonzero(w >= hf_bound[0])
    socp = _GridSOCP(A, E, scale, real, W, band, None if hf_bound is None else hf_bound[1])

    status, yv, duals, solve_time, iterations, work = _solve_exchange(socp, band, exchange, solver, options, owner)
    certificate = _kkt(socp.cost, yv, socp.cones, duals, socp.slices)
    check_status(owner, status, solver, "SOCP", certificate=certificate)

    taps = (yv[socp.slices["taps"]] * scale).reshape(ny, n_taps)
    filt = LearningFilter.from_fir(taps, lead=n_nc, dt=dt, name=f"optimal FIR ({n_nc} + {n_c} taps)")
    HG = np.sum(Gs[0] * (E @ taps.T), axis=1)
    grid_criterion = float(np.max(np.abs(1.0 - HG)))
    crit = learning_criterion(plant, filt, method="exact")
    robust = max([crit.value] + [learning_criterion(p, filt, method="exact").value for p in plants]) if plants else None
    return OptimalFirResult(
        filter=filt, taps=taps, lead=n_nc, objective=float(yv[0]), grid_criterion=grid_criterion, criterion=crit,
        robust_criterion=robust, gap=crit.value - grid_criterion, frequencies=w, status=status,
        certificate=certificate, solve_time=solve_time, working_frequencies=w[work], iterations=iterations,
    )


def _solve_exchange(socp: _GridSOCP, band: np.ndarray | None, exchange: bool, solver: str, options: dict,
                    owner: str) -> tuple[str, np.ndarray, list, float, int, np.ndarray]:
    """Solve ``socp`` over its whole grid: ``(status, y, duals, seconds, SOCPs solved, working points)``.

    Exchange (cutting-plane) method: solve on a subset of the grid, add the grid points where the answer
    violates a cone (local maxima of the violation), repeat. It ends at the whole-grid optimum. Without
    ``exchange``: one SOCP over the whole grid.
    """
    m = socp.m
    work = np.ones(m, dtype=bool)
    if exchange:
        work[:] = False
        work[np.linspace(0, m - 1, min(m, 4 * (socp.n_x + 1) + 8)).round().astype(int)] = True
        if band is not None:
            work[band[0]] = True
    solve_time, iterations = 0.0, 0
    while True:
        status, yv, duals, seconds = socp.solve(work, solver, options, owner)
        solve_time += seconds
        iterations += 1
        viol = socp.violation(yv)
        left, right = np.r_[-np.inf, viol[:-1]], np.r_[viol[1:], -np.inf]
        bad = (viol > EXCHANGE_TOL * max(1.0, abs(yv[0]))) & ~work
        new = bad & (viol >= left) & (viol >= right)
        if bad.any() and not new.any():  # violated points beside working ones: add the worst of them
            new = bad & (viol == viol[bad].max())
        if not new.any():
            break
        if iterations >= MAX_EXCHANGES:
            warnings.warn(f"{owner}: the exchange method stopped after {iterations} SOCPs with grid cones violated by"
                          f" up to {viol.max():.3g}; try exchange=False", InaccurateSolutionWarning, stacklevel=3)
            break
        work |= new
    return status, yv, duals, solve_time, iterations, work


class _GridSOCP:
    r"""The cones of :func:`optimal_fir` on the whole grid, over ``y = (t, x, s)``,

    .. math:: q_i \|1 - A_{p,i} x\| \le t - W_i s_{p,i}, \qquad \|(B_{p,i,1} x, \dots)\| \le s_{p,i}
       \quad (\text{every grid point } i, \text{ plant } p).

    ``x``: the scaled taps, :math:`A_{p,i} x = H G_p` at grid point ``i``; ``s``: one slack per plant and grid
    point (only with ``W``). By default :math:`q = 1` and :math:`B = A` (the multiplicative disc
    :math:`s \ge |HG|` of ``uncertainty``); ``weight`` gives a known :math:`q_i = |Q(e^{j\omega_i T})|` and
    ``slack_maps`` other :math:`B` (e.g. the taps' own response :math:`H`, for an additive disc of radius
    :math:`W_i / q_i` around measured data: :mod:`workbench.operators.frf_design`).
    Each cone row carries its grid index, so that a subset of the grid can be solved (:meth:`solve`).
    """

    def __init__(self, A: list[np.ndarray], E: np.ndarray, scale: np.ndarray, real: np.ndarray,
                 W: np.ndarray | None, band: np.ndarray | None, bound: float | None,
                 weight: np.ndarray | None = None, slack_maps: list[list[np.ndarray]] | None = None) -> None:
        m, n_x = A[0].shape
        ny, n_taps = n_x // E.shape[1], E.shape[1]
        self.m, self.n_x, self.n_plants = m, n_x, len(A)
        self.n_s = self.n_plants * m if W is not None else 0
        n = 1 + n_x + self.n_s
        self.slices = {"t": slice(0, 1), "taps": slice(1, 1 + n_x), "slack": slice(1 + n_x, n)}
        self.cost = np.zeros(n)
        self.cost[0] = 1.0
        self.A, self.real, self.cones = A, real, []
        self.slack_maps = [[Ap] for Ap in A] if slack_maps is None else slack_maps

        def on(block, cols: slice) -> sp.csr_matrix:
            out = sp.lil_matrix((block.shape[0], n))
            out[:, cols] = block
            return out.tocsr()

        every, ones_t, taps = np.arange(m), on(np.ones((m, 1)), self.slices["t"]), self.slices["taps"]
        for p, Ap in enumerate(A):
            re, im = on(Ap.real, taps), on(Ap.imag, taps)
            if weight is None:  # (1 - HG)
                err = [(-re, 1.0, False), (-im, 0.0, True)]
            else:  # q (1 - HG)
                qd = sp.diags(weight)
                err = [(-(qd @ re), weight, False), (-(qd @ im), 0.0, True)]
            if W is None:  # ||q (1 - HG)|| <= t
                self._add(ones_t, 0.0, err, every)
            else:  # ||(B_1 x, B_2 x, ...)|| <= s,  ||q (1 - HG)|| <= t - W s
                eye_s = on(sp.eye(m), slice(1 + n_x + p * m, 1 + n_x + (p + 1) * m))
                parts = [part for Bk in self.slack_maps[p]
                         for part in ((on(Bk.real, taps), 0.0, False), (on(Bk.imag, taps), 0.0, True))]
                self._add(eye_s, 0.0, parts, every)
                self._add(ones_t - sp.diags(W) @ eye_s, 0.0, err, every)
        if band is not None:  # ||(h_1, ..., h_ny)(e^{jwT})|| <= bound
            parts = []
            for j in range(ny):
                Bj = np.zeros((band.size, n_x), dtype=complex)
                Bj[:, j * n_taps:(j + 1) * n_taps] = E[band] * scale[j * n_taps]
                parts += [(on(Bj.real, taps), 0.0, False), (on(Bj.imag, taps), 0.0, True)]
            self._add(sp.csr_matrix((band.size, n)), bound, parts, band)

        # Taps that change no cone (e.g. h_1 = q g_2, h_2 = -q g_1 for two outputs over one denominator) make
        # the optimal set unbounded and the solver fail: solve over the row space Q of the cones' tap maps.
        rows = np.vstack([V[:, taps].toarray() for c in self.cones for V in c.V])
        _, sv, vt = np.linalg.svd(rows, full_matrices=False)
        self.Q = vt[: int(np.sum(sv > RANK_TOL * sv[0]))].T if sv.size and sv[0] > 0 else np.zeros((n_x, 0))

    def _add(self, U, u0, parts: list[tuple[sp.csr_matrix, float | np.ndarray, bool]], rows: np.ndarray) -> None:
        """Cones ``(U y + u0, [V y + v0 for V, v0, is_imag in parts])`` at grid indices ``rows``; at 0 and
        pi/T without the (zero) imaginary rows."""
        U, u0 = sp.csr_matrix(U), np.broadcast_to(np.asarray(u0, float), (rows.size,))
        for sel, keep_imag in ((~self.real[rows], True), (self.real[rows], False)):
            if sel.any():
                kept = [(V[sel], np.broadcast_to(np.asarray(b, float), (rows.size,))[sel])
                        for V, b, imag in parts if keep_imag or not imag]
                self.cones.append(_cone(U[sel], u0[sel], [V for V, _ in kept], [b for _, b in kept], freq=rows[sel]))

    def solve(self, work: np.ndarray, solver: str, options: dict, owner: str):
        """The SOCP over the cones at the grid points ``work``: ``(status, y, duals of every cone, seconds)``.

        Cones left out get zero duals; their slacks ``s`` the least feasible value ``|HG|``. Clarabel by default
        directly on the assembled cones (:meth:`_solve_clarabel`), any other solver through cvxpy.
        """
        sub = [(k, np.flatnonzero(work[c.freq])) for k, c in enumerate(self.cones)]
        sub = [(k, r) for k, r in sub if r.size]
        s_used = np.concatenate([p * self.m + np.flatnonzero(work) for p in range(self.n_plants)]) if self.n_s else []
        embed = sp.block_diag([sp.eye(1), sp.csr_matrix(self.Q), sp.eye(self.n_s, format="csc")[:, s_used]],
                              format="csr")  # y = embed @ y_reduced
        if _direct_clarabel(solver):
            status, y, duals, seconds = self._solve_clarabel(sub, embed, options, owner)
        else:
            status, y, duals, seconds = self._solve_cvxpy(sub, embed, solver, options, owner)
        if self.n_s:
            x = y[self.slices["taps"]]
            for p, maps in enumerate(self.slack_maps):
                s_p = y[1 + self.n_x + p * self.m: 1 + self.n_x + (p + 1) * self.m]
                s_p[~work] = np.sqrt(sum(np.abs(Bk[~work] @ x) ** 2 for Bk in maps))
        return status, y, duals, seconds

    def _solve_clarabel(self, sub, embed, options: dict, owner: str):
        r"""The SOCP in Clarabel's standard form :math:`\min c^T y` s.t. :math:`A y + s = b`, :math:`s \in K`: each grid
        cone :math:`(u, v) = W y + w_0` becomes the rows :math:`A = -W`, :math:`b = w_0` of one second-order cone
        (Goulart and Chen, *Clarabel: an interior-point solver for conic programs with quadratic objectives*, 2024).
        Its duals :math:`z` satisfy :math:`c = W^T z` (with :math:`P = 0`), the convention of :func:`_kkt`."""
        import clarabel

        blocks, b_parts, cones = [], [], []
        for k, r in sub:
            c = self.cones[k]
            W = [c.U[r] @ embed] + [V[r] @ embed for V in c.V]  # each (|r|, n_red)
            w0 = [c.u0[r]] + [b[r] for b in c.v0]
            d = len(W)
            # interleave so that the d rows of each grid point's cone are contiguous
            stacked = sp.vstack(W, format="csr")
            order = (np.arange(r.size)[:, None] + r.size * np.arange(d)[None, :]).reshape(-1)
            blocks.append(stacked[order])
            b_parts.append(np.stack(w0, axis=1).reshape(-1))
            cones += [clarabel.SecondOrderConeT(d)] * r.size
        A = (-sp.vstack(blocks, format="csc")).tocsc()
        b = np.concatenate(b_parts)
        n_red = embed.shape[1]
        q = np.zeros(n_red)
        q[0] = 1.0
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        for key, value in options.items():
            if not hasattr(settings, key):
                raise SolverFailure(f"{owner}: solver_options key {key!r} is no Clarabel setting")
            setattr(settings, key, value)
        t0 = time.perf_counter()
        try:
            sol = clarabel.DefaultSolver(sp.csc_matrix((n_red, n_red)), q, A, b, cones, settings).solve()
        except Exception as exc:  # noqa: BLE001 - Clarabel raises its own panics as plain exceptions
            raise SolverFailure(f"{owner}: solver CLARABEL failed on the SOCP ({exc})") from exc
        seconds = time.perf_counter() - t0
        status = _CLARABEL_STATUS.get(str(sol.status).split(".")[-1], "solver_error")
        if status not in ("optimal", "optimal_inaccurate"):
            check_status(owner, status, "CLARABEL", "SOCP")
            raise SolverFailure(f"{owner}: solver CLARABEL returned status {status!r} without a solution")
        y = embed @ np.asarray(sol.x, dtype=float)
        z = np.asarray(sol.z, dtype=float)
        duals = [(np.zeros(c.freq.size), np.zeros((len(c.V), c.freq.size))) for c in self.cones]
        at = 0
        for k, r in sub:
            d = 1 + len(self.cones[k].V)
            zk = z[at:at + d * r.size].reshape(r.size, d)
            at += d * r.size
            duals[k][0][r] = zk[:, 0]
            duals[k][1][:, r] = zk[:, 1:].T
        return status, y, duals, seconds

    def _solve_cvxpy(self, sub, embed, solver: str, options: dict, owner: str):
        """The SOCP through cvxpy (any installed cone solver; the reference of the direct Clarabel path)."""
        import cvxpy as cp

        y_red = cp.Variable(embed.shape[1])
        cons = [cp.SOC((c.U[r] @ embed) @ y_red + c.u0[r],
                       cp.vstack([(V[r] @ embed) @ y_red + b[r] for V, b in zip(c.V, c.v0, strict=True)]), axis=0)
                for c, r in ((self.cones[k], r) for k, r in sub)]
        prob = cp.Problem(cp.Minimize(y_red[0]), cons)
        t0 = time.perf_counter()
        try:
            prob.solve(solver=solver, **options)
        except cp.error.SolverError as exc:
            raise SolverFailure(f"{owner}: solver {solver} failed on the SOCP ({exc})") from exc
        seconds = time.perf_counter() - t0
        if prob.status not in (cp.settings.OPTIMAL, cp.settings.OPTIMAL_INACCURATE) or y_red.value is None:
            check_status(owner, prob.status, solver, "SOCP")
            raise SolverFailure(f"{owner}: solver {solver} returned status {prob.status!r} without a solution")
        y = embed @ np.asarray(y_red.value, dtype=float)
        duals = [(np.zeros(c.freq.size), np.zeros((len(c.V), c.freq.size))) for c in self.cones]
        for (k, r), con in zip(sub, cons, strict=True):
            duals[k][0][r] = np.asarray(con.dual_value[0]).reshape(-1)
            duals[k][1][:, r] = np.asarray(con.dual_value[1]).reshape(len(self.cones[k].V), -1)
        return str(prob.status), y, duals, seconds

    def violation(self, y: np.ndarray) -> np.ndarray:
        """Largest ``||v|| - u`` over the cones at each grid point."""
        out = np.full(self.m, -np.inf)
        for c in self.cones:
            norm = np.linalg.norm(np.stack([V @ y + b for V, b in zip(c.V, c.v0, strict=True)]), axis=0)
            np.maximum.at(out, c.freq, norm - (c.U @ y + c.u0))
        return out


# --------------------------------------------------------------------------- the operator


@register
class OptimalFilter(FilterLaw):
    r"""Inverse-based learning with the FIR filter :math:`H(z) = \sum_{k=-n_{nc}}^{n_c-1} c_k z^{-k}`
    minimising :math:`\max_\omega |1 - H G|` (Suzuki et al., eq. (15)) on a grid, by :func:`optimal_fir`.

    The update is :math:`\Delta u(i) = \sum_k c_k\, \delta y(i - k) = \sum_k c_k\, e(i - r - k)` on the
    lifted error :math:`e(i) = \delta y(i + r)`, i.e. ``L0 = filter_.lifted(N, shift=r)`` (errors outside
    the trial are zero): causal in the lifted pairing when ``n_noncausal <= r``.

    Parameters are those of :func:`optimal_fir`; the design plant is ``lifted.plant``.

    Attributes
    ----------
    filter_ : LearningFilter
        :math:`H(z)`, one channel per plant output.
    taps_ : ndarray
        ``(ny, n_causal + n_noncausal)``, ``taps_[j, l]`` multiplying :math:`z^{n_{nc} - l}`.
    result_ : OptimalFirResult
        Optimum, exact criterion, grid, solver status, KKT certificate.
    criterion_ : CriterionResult
        ``result_.criterion``.

    Examples
    --------
    An FIR filter with 8 causal taps and 2 of lead for :math:`1/(s^2 + 3s + 2)` at 0.1 s: the grid optimum,
    the exact H-infinity re-check and a dense numpy grid of :math:`|1 - H G|` agree, below 1:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 3.0, 2.0]).discretize(0.1)
    >>> law = wb.OptimalFilter(n_causal=8, n_noncausal=2).design(wb.lift(plant, 50))
    >>> w = np.linspace(0, np.pi / 0.1, 20001)
    >>> dense = np.abs(1 - law.filter_.frequency_response(w)[:, 0, 0] * plant.frequency_response(w)[:, 0, 0]).max()
    >>> print(f"{law.result_.grid_criterion:.4f} {law.criterion_.value:.4f} {dense:.4f}", law.criterion_.satisfied)
    0.4892 0.4892 0.4892 True
    """


    def __init__(
        self,
        n_causal: int,
        n_noncausal: int,
        plants: Sequence[Plant] = (),
        uncertainty: float | Callable[[np.ndarray], np.ndarray] | None = None,
        hf_bound: tuple[float, float] | None = None,
        n_grid: int = 1024,
        solver: str = "CLARABEL",
        solver_options: Mapping[str, Any] | None = None,
        exchange: bool = True,
        q_filter: LearningFilter | QFilterSpec | None = None,
    ) -> None:
        owner = type(self).__name__
        self.q_filter = q_filter
        check_q_filter(owner, q_filter)
        self.n_causal, self.n_noncausal, self.plants, self.uncertainty = n_causal, n_noncausal, plants, uncertainty
        self.hf_bound, self.n_grid, self.solver, self.solver_options = hf_bound, n_grid, solver, solver_options
        self.exchange = exchange
        _check_options(owner, n_causal, n_noncausal, plants, uncertainty, hf_bound, n_grid, solver, solver_options)
        if not isinstance(exchange, (bool, np.bool_)):
            raise ArgumentTypeError(f"{owner}: exchange must be True or False; got {exchange!r}")

    def _more_tags(self) -> dict[str, Any]:
        # causal in the lifted pairing e(i) = dy(i + r) iff the filter leads by at most r samples
        r = self.lifted_.r if self.is_designed else 0
        return {"causal": self.n_noncausal <= r}

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Solve the SOCP for ``lifted.plant``."""
        res = optimal_fir(lifted.plant, self.n_causal, self.n_noncausal, plants=self.plants,
                          uncertainty=self.uncertainty, hf_bound=self.hf_bound, n_grid=self.n_grid,
                          solver=self.solver, solver_options=self.solver_options, exchange=bool(self.exchange))
        self.result_ = res
        self.filter_ = res.filter
        self.taps_ = res.taps
        self.criterion_ = res.criterion
