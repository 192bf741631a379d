r"""The learning filter designed from measured frequency-response data alone: ``L`` and ``Q`` together.

**Data.** A :class:`~workbench.frf.MeasuredFRF` gives, at measured frequencies
:math:`0 \le \omega_i \le \pi/T`, the response :math:`G_i` of a plant with one input (``ny`` outputs) and a
radius :math:`r_i \ge 0` of an additive uncertainty disc, :math:`\|G_\mathrm{true}(e^{j\omega_i T}) - G_i\|_2 \le
r_i` (a disc for one output, a ball in :math:`\mathbb{C}^{n_y}` for several; Skogestad and Postlethwaite,
*Multivariable Feedback Control*, 2nd ed., section 7.4). No model is used.

**Criterion.** The law :math:`u_{k+1} = Q(u_k + H e_k)` converges in the long-trial view if
:math:`\sup_\omega |Q(1 - H G)| < 1` (Suzuki et al., eq. (15); with the robustness filter Norrlöf and
Gunnarsson, 2002). Over the disc of point :math:`i` the worst case is, by the triangle inequality (attained by
:math:`\delta` aligned with :math:`H^H` against the phase of :math:`1 - H G_i`),

.. math:: \max_{\|\delta\| \le r_i} |Q_i (1 - H_i (G_i + \delta))| = |Q_i| \big(|1 - H_i G_i| + r_i \|H_i\|_2\big),

so the robust design on the measured points is

.. math:: \min_{H, Q, t}\ t \quad \text{s.t.} \quad |Q_i| \big(|1 - H_i G_i| + r_i \|H_i\|_2\big) \le t
   \quad \text{at every measured } \omega_i,

with :math:`H(z) = \sum_{k=-n_{nc}}^{n_c-1} c_k z^{-k}` (the FIR of :func:`~workbench.operators.optimal_filter.
optimal_fir`) and the zero-phase symmetric FIR :math:`Q(e^{j\omega T}) = q_0 + 2 \sum_{k=1}^{K} q_k \cos(k\omega T)`
(real on the unit circle). Guarantees hold AT THE MEASURED POINTS only; between them the data say nothing
without a smoothness assumption (:func:`workbench.learning_criterion` on the data states its bound there).

**Not jointly convex.** :math:`Q(1 - HG)` is bilinear in the taps of ``Q`` and ``H``. Already for one point with
:math:`G = 1` and real scalars, :math:`f(q, h) = |q (1 - h)|` vanishes at :math:`(q, h) = (2, 1)` and :math:`(0,
-1)` but is 1 at their midpoint :math:`(1, 0)`: the sublevel set :math:`\{f \le 0\}` is not convex, so no convex
programme in :math:`(q, h)` represents the design. Hence alternation (block-coordinate descent):

(a) ``Q`` fixed: an SOCP in the taps of ``H`` (``optimal_fir``'s cones with the known weight :math:`|Q_i|` and a
    slack :math:`s_i \ge \|H_i\|_2`), solved by the same exchange method;
(b) ``H`` fixed, :math:`c_i = |1 - H_i G_i| + r_i\|H_i\|_2` known: :math:`\min t` s.t. :math:`-t \le c_i Q_i \le t`
    (a linear programme in :math:`(t, q)`, a special SOCP), with the requirement that keeps ``Q`` from
    collapsing to 0 (``Q = 0`` gives ``t = 0`` and no learning):

    .. math:: |Q_i - 1| \le \tau \ \ (\omega_i \le \omega_b), \qquad |Q_i| \le 1 \ \ (\text{every } i),
       \qquad [\,|Q_i| \le \ell \ \ (\omega_i \ge \omega_s)\,].

    Among the optimal ``Q`` a second LP takes the one with the least :math:`\sum_i |Q_i| c_i` (``t`` kept), so
    that ``Q`` is not left large where it does not bind ``t``; without it the alternation stalls (the H step
    bound by points where the discs hold 0 and ``Q`` sits at the level the band sets, the Q step bound by the
    band).

**Bound H where Q is small.** Where :math:`Q \approx 0` the criterion does not constrain ``H``: give ``hf_bound``
(e.g. ``(0, b)``: :math:`\|H\| \le b` at every measured point), else ``H`` grows there (taps ~1e3 on the
two-mass servo's data), the SOCP is badly scaled and its optimum loses digits (3e-3 relative, measured).

It starts from :math:`H_0`, the design for the measured responses without their discs (with the discs and
:math:`Q = 1` every point whose disc holds 0, :math:`r_i \ge |G_i|`, forces :math:`t \ge 1` whatever ``H``, and
the min-max would leave ``H`` undetermined). From there each step is feasible for the previous iterate's
values, so ``t`` is non-increasing; the alternation stops
when it decreases by less than ``tol`` times itself. It finds a stationary point of the alternation, not
necessarily the global optimum of the bilinear problem.

**The trade.** With ``Q`` the error does not converge to zero: :math:`u_\infty = Q(u_\infty + H e_\infty)`,
:math:`e_\infty = r - G u_\infty` give :math:`e_\infty = \frac{1 - Q}{1 - Q (1 - H G)}\, r`, so
:math:`|e_\infty / r| \le |1 - Q| / (1 - t)`: at most :math:`\tau / (1 - t)` in the band :math:`[0, \omega_b]`,
up to :math:`1/(1-t)` beyond it. A wider band tracks more of the reference and costs a larger ``t`` (slower,
less robust learning).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..convex import SOCPCertificate, check_status
from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    DimensionError,
    OutOfRangeError,
    SolverFailure,
    TimeDomainError,
)
from ..filters import LearningFilter, QFilterSpec, check_q_filter, q_filter_is_causal
from ..filters import q_filter as build_q_filter
from ..frf import MeasuredFRF
from ..lifted import LiftedSystem
from .base import FilterLaw
from .optimal_filter import (
    _check_options,
    _GridSOCP,
    _kkt,
    _nonneg_float,
    _nonneg_int,
    _solve_exchange,
    design_grid,
)
from .registry import register

__all__ = ["AlternationStep", "FRFFilter", "FRFDesignResult", "optimal_frf_filter", "robust_point_values"]

#: The band default: ``|Q - 1| <= BAND_TOL`` on ``[0, w_b]``.
BAND_TOL = 0.02
#: Alternations (one H step and one Q step each) at most.
N_ITER = 20
#: Stop when ``t`` decreases by less than this times ``t`` over one alternation.
ALT_TOL = 1e-4
#: A step is kept if the iterate's value exceeds the previous by at most this (relative): rounding of the numpy
#: evaluation, so that a step with the same optimum but a better-shaped Q (the second LP) is not refused.
VALUE_RTOL = 1e-12
#: ``scipy.optimize.linprog``'s status codes in cvxpy's vocabulary.
_HIGHS_STATUS = {0: "optimal", 1: "user_limit", 2: "infeasible", 3: "unbounded", 4: "solver_error"}


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class AlternationStep:
    """One step of the alternation.

    Attributes
    ----------
    kind : str
        ``"H"`` (SOCP in the taps of ``H``, ``Q`` fixed), ``"Q"`` (linear programme in ``Q``'s taps, ``H`` fixed)
        or ``"H0"`` (the start with a designed ``Q``: ``H`` for the measured responses without their discs;
        its ``objective`` is that nominal optimum, its ``value`` the robust one).
    objective : float
        The step's programme's optimum ``t`` as the solver returned it.
    value : float
        :math:`\\max_i |Q_i|(|1 - H_i G_i| + r_i \\|H_i\\|)` of the iterate after the step, by numpy: non-increasing
        along the history (up to ``VALUE_RTOL``).
    accepted : bool
        False when the solver's answer was worse than the previous iterate by its tolerance and the previous
        iterate was kept.
    H, Q : LearningFilter, LearningFilter or None
        The iterate after the step (``Q`` None: no robustness filter, :math:`Q = 1`).
    status : str
        The solver's status (cvxpy's words).
    certificate : SOCPCertificate
        Our KKT check of the step's programme (an LP is an SOCP with one-dimensional cones).
    """

    kind: str
    objective: float
    value: float
    accepted: bool
    H: LearningFilter
    Q: LearningFilter | None
    status: str
    certificate: SOCPCertificate


@dataclass(frozen=True, eq=False)
class FRFDesignResult:
    r"""What :func:`optimal_frf_filter` found.

    Attributes
    ----------
    L : LearningFilter
        :math:`H(z)`, one channel per output (``LearningFilter.from_fir(h_taps, lead, dt)``).
    Q : LearningFilter or None
        The robustness filter: designed (``q_taps > 0``: ``from_fir`` of the symmetric taps
        :math:`(q_K, \dots, q_1, q_0, q_1, \dots, q_K)` with lead ``K``), the given ``q_filter``, or None.
    h_taps : ndarray
        ``(ny, n_causal + n_noncausal)``; ``h_taps[j, l]`` multiplies :math:`z^{n_{nc} - l}` of channel ``j``.
    q_coefficients : ndarray or None
        :math:`(q_0, q_1, \dots, q_K)` of a designed ``Q``.
    lead : int
        ``n_noncausal``.
    objective : float
        The last step's ``t`` (the solver's).
    point_criterion : float
        :math:`\max_i |Q_i| (|1 - H_i G_i| + r_i \|H_i\|_2)`, by numpy from the taps: robust at the points.
    nominal_point_criterion : float
        :math:`\max_i |Q_i (1 - H_i G_i)|` on the measured responses (no disc).
    frequencies : ndarray
        The measured frequencies (rad/s).
    band : float or None
        :math:`\omega_b` (rad/s) of a designed ``Q``.
    history : tuple of AlternationStep
        Every step, in order (one ``"H"`` step without a designed ``Q``).
    converged : bool
        True if ``t`` stopped decreasing (by ``tol``) within ``n_iter`` alternations (always True without Q design).
    solve_time : float
        Wall time of the solver calls (s).
    """

    L: LearningFilter
    Q: LearningFilter | None
    h_taps: np.ndarray
    q_coefficients: np.ndarray | None
    lead: int
    objective: float
    point_criterion: float
    nominal_point_criterion: float
    frequencies: np.ndarray
    band: float | None
    history: tuple[AlternationStep, ...]
    converged: bool
    solve_time: float

    @property
    def objectives(self) -> np.ndarray:
        """The solver's ``t`` of every step of :attr:`history`."""
        return np.array([s.objective for s in self.history])

    @property
    def values(self) -> np.ndarray:
        """The iterate's value after every step of :attr:`history` (non-increasing up to ``VALUE_RTOL``)."""
        return np.array([s.value for s in self.history])


# --------------------------------------------------------------------------- helpers


def _as_frf(owner: str, frf: Any) -> MeasuredFRF:
    """A MeasuredFRF (a python-control ``FrequencyResponseData`` converted) with one input."""
    if not isinstance(frf, MeasuredFRF):
        ct = sys.modules.get("control")  # an FRD exists only once python-control is imported: no import here
        if ct is not None and isinstance(frf, ct.FrequencyResponseData):
            frf = MeasuredFRF.from_control(frf)
        else:
            raise ArgumentTypeError(f"{owner}: frf must be a MeasuredFRF (workbench.frf) or a python-control"
                                    f" FrequencyResponseData; got {type(frf).__name__}")
    if frf.nu != 1:
        raise DimensionError(f"{owner}: the data must have one input (a row H = (h_1, ..., h_ny)); got {frf.nu}"
                             f" inputs in {frf.name!r}")
    if frf.nw < 2:
        raise DimensionError(f"{owner}: needs at least 2 measured frequencies; got {frf.nw}")
    return frf


def fir_basis(w: np.ndarray, n_taps: int, lead: int, dt: float) -> np.ndarray:
    r"""``(m, n_taps)``: :math:`e^{-j\omega (l - \mathrm{lead}) T}`, the response of tap ``l``."""
    return np.exp(-1j * np.outer(w, np.arange(n_taps) - lead) * dt)


def cosine_basis(w: np.ndarray, K: int, dt: float) -> np.ndarray:
    r"""``(m, K + 1)``: columns :math:`1, 2\cos(\omega T), \dots, 2\cos(K \omega T)`, so that
    :math:`Q(e^{j\omega T}) = C q` for the symmetric FIR with coefficients :math:`q = (q_0, \dots, q_K)`."""
    k = np.arange(K + 1)
    C = 2.0 * np.cos(np.outer(w, k) * dt)
    C[:, 0] = 1.0
    return C


def symmetric_q(q: np.ndarray, dt: float) -> LearningFilter:
    r"""The zero-phase FIR :math:`Q(z) = q_0 + \sum_{k=1}^K q_k (z^k + z^{-k})` as a LearningFilter (lead ``K``)."""
    K = q.size - 1
    taps = np.concatenate([q[:0:-1], q])
    return LearningFilter.from_fir(taps, lead=K, dt=dt, name=f"designed zero-phase FIR Q ({2 * K + 1} taps)")


def robust_point_values(frf: MeasuredFRF, H: LearningFilter, Q: LearningFilter | None = None) -> np.ndarray:
    r""":math:`|Q_i| (|1 - H_i G_i| + r_i \|H_i\|_2)` at every measured point (``r = 0`` without a radius): the
    worst case of :math:`|Q (1 - H G)|` over each point's disc. By numpy from the filters' responses."""
    frf = _as_frf("robust_point_values", frf)
    w = frf.omega
    h = H.frequency_response(w)[:, 0, :]  # (m, ny)
    g = frf.response[:, :, 0]
    r = np.zeros(w.size) if frf.radius is None else frf.radius
    q = np.ones(w.size) if Q is None else np.abs(Q.frequency_response(w)[:, 0, 0])
    return q * (np.abs(1.0 - np.sum(h * g, axis=1)) + r * np.linalg.norm(h, axis=1))


def _check_pair(owner: str, name: str, value: object, nyquist: float) -> tuple[float, float]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != 2:
        raise DimensionError(f"{owner}: {name} must be a pair (w [rad/s], level); got {value!r}")
    w = _nonneg_float(owner, f"{name}[0] (w)", value[0])
    if w > nyquist:
        raise OutOfRangeError(f"{owner}: {name}[0] must be <= pi/T = {nyquist:.6g} rad/s; got {w:.6g}")
    return w, _nonneg_float(owner, f"{name}[1] (level)", value[1])


def _check_q_options(owner: str, q_taps, q_filter, band, band_tol, stop, n_iter, tol, exchange,
                     nyquist: float = np.inf) -> tuple[int, float | None, float, tuple[float, float] | None, int, float]:
    """Validate the options of the Q design (``nyquist``: the data's, once known); returns them normalised."""
    K = _nonneg_int(owner, "q_taps", q_taps)
    n_iter = _nonneg_int(owner, "n_iter", n_iter)
    if n_iter < 1:
        raise OutOfRangeError(f"{owner}: n_iter must be >= 1; got {n_iter}")
    tol = _nonneg_float(owner, "tol", tol)
    band_tol = _nonneg_float(owner, "band_tol", band_tol)
    if band_tol >= 1.0:
        raise OutOfRangeError(f"{owner}: band_tol must be in [0, 1) (|Q - 1| <= band_tol keeps Q away from 0);"
                              f" got {band_tol}")
    if not isinstance(exchange, (bool, np.bool_)):
        raise ArgumentTypeError(f"{owner}: exchange must be True or False; got {exchange!r}")
    check_q_filter(owner, q_filter)
    w_b = None if band is None else _nonneg_float(owner, "band", band)
    if w_b is not None and w_b > nyquist * (1 + 1e-12):
        raise OutOfRangeError(f"{owner}: band must be <= pi/T = {nyquist:.6g} rad/s (the Nyquist frequency); got"
                              f" {w_b:.6g}")
    stop = None if stop is None else _check_pair(owner, "stop", stop, nyquist)
    if K > 0:
        if q_filter is not None:
            raise ArgumentError(f"{owner}: give either q_taps > 0 (Q designed) or q_filter (Q fixed), not both")
        if w_b is None:
            raise ArgumentError(f"{owner}: a designed Q (q_taps = {K}) needs band (w_b, rad/s) where Q must pass;"
                                " without it Q = 0 minimises the criterion and nothing is learned")
        if stop is not None and stop[0] <= w_b:
            raise OutOfRangeError(f"{owner}: stop's w_s = {stop[0]:.6g} must lie above band = {w_b:.6g} rad/s")
    elif w_b is not None or stop is not None:
        raise ArgumentError(f"{owner}: band and stop shape a designed Q; they need q_taps > 0")
    return K, w_b, band_tol, stop, n_iter, tol


# --------------------------------------------------------------------------- the Q step (a linear programme)


def _q_step(c: np.ndarray, C: np.ndarray, band: np.ndarray, band_tol: float, stop: np.ndarray | None,
            stop_level: float, owner: str) -> tuple[str, np.ndarray, SOCPCertificate | None, float]:
    r"""min t over ``y = (t, q)`` s.t. :math:`-t \le c_i C_i q \le t`, :math:`-1 \le C_i q \le 1`,
    :math:`C_i q \ge 1 - \tau` on the band (its upper side :math:`1 + \tau` is implied by :math:`C_i q \le 1`),
    :math:`|C_i q| \le \ell` on the stop band, by HiGHS's dual simplex (``scipy.optimize.linprog``; Huangfu and
    Hall, *Parallelizing the dual revised simplex method*, 2018): a vertex, exact up to the simplex's
    tolerances, where an interior-point method stalls at "almost solved" on the nearly parallel rows of a dense
    low-frequency grid. Returns ``(status, y, certificate, seconds)`` (certificate None unless optimal).
    """
    from scipy.optimize import linprog

    m, n_q = C.shape
    cC = c[:, None] * C
    neg_t = -np.ones((m, 1))
    zero = np.zeros((m, 1))
    blocks = [np.hstack([neg_t, cC]), np.hstack([neg_t, -cC]), np.hstack([zero, C]), np.hstack([zero, -C]),
              np.hstack([zero[band], -C[band]])]
    rhs = [np.zeros(m), np.zeros(m), np.ones(m), np.ones(m), -np.full(band.size, 1.0 - band_tol)]
    if stop is not None:
        blocks += [np.hstack([zero[stop], C[stop]]), np.hstack([zero[stop], -C[stop]])]
        rhs += [np.full(stop.size, stop_level)] * 2
    A = np.vstack(blocks)
    b = np.concatenate(rhs)
    cost = np.zeros(1 + n_q)
    cost[0] = 1.0
    t0 = time.perf_counter()
    try:
        sol = linprog(cost, A_ub=A, b_ub=b, bounds=[(None, None)] * (1 + n_q), method="highs")
    except ValueError as exc:
        raise SolverFailure(f"{owner}: HiGHS (scipy.optimize.linprog) refused the Q step's linear programme"
                            f" ({exc})") from exc
    seconds = time.perf_counter() - t0
    status = _HIGHS_STATUS.get(sol.status, "solver_error")
    if status != "optimal":
        return status, np.full(1 + n_q, np.nan), None, seconds
    y = np.asarray(sol.x, dtype=float)
    z = -np.asarray(sol.ineqlin.marginals, dtype=float)  # HiGHS's marginals are d(objective)/d(b_ub) <= 0
    # KKT of min c^T y s.t. b - A y >= 0 with multipliers z >= 0: c + A^T z = 0, z^T (b - A y) = 0
    s = b - A @ y
    obj = float(cost @ y)
    scale = max(1.0, abs(obj))
    grad = cost + A.T @ z
    rel = np.abs(grad) / np.maximum(np.abs(cost) + np.abs(A.T) @ np.abs(z), 1.0)
    parts = {"t": float(rel[0]), "taps": float(np.max(rel[1:])), "slack": 0.0}
    cert = SOCPCertificate(
        stationarity=max(parts.values()), primal_feasibility=float(max(0.0, -s.min())) / max(1.0, np.abs(s).max()),
        dual_feasibility=float(max(0.0, -z.min())) / max(1.0, np.abs(z).max()),
        complementarity=float(np.sum(np.abs(z * s))) / scale, duality_gap=abs(obj + float(b @ z)) / scale,
        objective=obj, dual_objective=-float(b @ z), stationarity_parts=parts)
    # Second LP: among the Q with t <= t*, the least sum_i |Q_i| c_i (over y = (t, q, s), s_i >= |c_i Q_i|), so
    # that Q is not left large where it does not bind t: else the alternation stalls at the level the band
    # sets, with Q at that level where the discs hold 0 and no H step can lower c_i (module docstring).
    t_star = float(y[0])
    sl = -sp.eye(m, format="csr")
    A2 = sp.vstack([sp.hstack([sp.csr_matrix(A), sp.csr_matrix((A.shape[0], m))]),
                    sp.hstack([sp.csr_matrix(np.hstack([zero, cC])), sl]),
                    sp.hstack([sp.csr_matrix(np.hstack([zero, -cC])), sl])], format="csr")
    b2 = np.concatenate([b, np.zeros(2 * m)])
    cost2 = np.concatenate([np.zeros(1 + n_q), np.ones(m)])
    bounds = [(None, t_star)] + [(None, None)] * n_q + [(0.0, None)] * m
    t0 = time.perf_counter()
    sol2 = linprog(cost2, A_ub=A2, b_ub=b2, bounds=bounds, method="highs")
    seconds += time.perf_counter() - t0
    if sol2.status == 0 and float(np.max(np.abs(cC @ sol2.x[1:1 + n_q]))) <= t_star:
        y = np.asarray(sol2.x[:1 + n_q], dtype=float)
        y[0] = t_star
    return status, y, cert, seconds


# --------------------------------------------------------------------------- the design


def optimal_frf_filter(
    frf: MeasuredFRF | Any,
    n_causal: int,
    n_noncausal: int,
    q_taps: int = 0,
    q_filter: LearningFilter | QFilterSpec | None = None,
    band: float | None = None,
    band_tol: float = BAND_TOL,
    stop: tuple[float, float] | None = None,
    hf_bound: tuple[float, float] | None = None,
    n_iter: int = N_ITER,
    tol: float = ALT_TOL,
    solver: str = "CLARABEL",
    solver_options: Mapping[str, Any] | None = None,
    exchange: bool = True,
) -> FRFDesignResult:
    r"""The FIR learning filter (and a zero-phase FIR ``Q``) minimising the robust criterion on measured FRF data.

    .. math:: \min t \ \text{ s.t. }\ |Q_i| \big(|1 - H_i G_i| + r_i \|H_i\|_2\big) \le t \ \ \text{at every
       measured } \omega_i \quad [\,\|H(e^{j\omega T})\|_2 \le b \ \ (\omega_i \ge w_{from})\,]

    (module docstring: the worst case over each point's disc; alternation for ``L`` and ``Q`` together).

    Parameters
    ----------
    frf : MeasuredFRF or control.FrequencyResponseData
        One input, ``ny`` outputs; its ``radius`` (None: exact data) makes the design robust over the discs.
    n_causal, n_noncausal : int
        Taps of ``H`` at delays ``0 .. n_causal - 1`` and at leads ``1 .. n_noncausal``.
    q_taps : int
        ``K``: design the zero-phase ``Q`` with coefficients :math:`q_0, \dots, q_K` together with ``H``
        (needs ``band``); 0: no designed ``Q``.
    q_filter : LearningFilter, QFilterSpec or transfer function, optional
        A FIXED robustness filter: ``H`` minimises :math:`\max_i |Q_i|(\dots)` for it (step (a) once); not with
        ``q_taps > 0``.
    band : float, optional
        :math:`\omega_b` (rad/s): the designed ``Q`` must satisfy :math:`|Q - 1| \le` ``band_tol`` at the measured
        frequencies :math:`\le \omega_b` (where tracking is wanted); at least one measured point must lie there.
    band_tol : float
        :math:`\tau \in [0, 1)`.
    stop : (float, float), optional
        ``(w_s, level)``: also :math:`|Q| \le` ``level`` at the measured :math:`\omega \ge w_s` (a roll-off the user
        requires; may make the Q step infeasible with few taps: then :class:`InfeasibleError`).
    hf_bound : (float, float), optional
        ``(w_from, b)``: :math:`\|H\|_2 \le b` at the measured :math:`\omega \ge w_{from}` (as ``optimal_fir``).
    n_iter, tol : int, float
        At most ``n_iter`` alternations; stop when the value decreases by less than ``tol`` times itself over
        one alternation (or a step could not improve it).
    solver, solver_options, exchange :
        As :func:`~workbench.operators.optimal_filter.optimal_fir`, for the H steps' SOCPs (the Q steps' linear
        programmes go to HiGHS, ``scipy.optimize.linprog``, with its defaults).

    Raises
    ------
    ArgumentTypeError, DimensionError, OutOfRangeError, ArgumentError
        Bad data or options (several inputs, ``band`` beyond :math:`\pi/T` or holding no measured point,
        ``q_taps > 0`` without ``band`` or with ``q_filter``, ``band_tol`` outside ``[0, 1)``).
    InfeasibleError
        The ``stop`` requirement admits no ``Q`` with ``K`` taps together with the band.
    SolverFailure
        A solver failed or returned a status other than optimal.
    """
    owner = "optimal_frf_filter"
    frf = _as_frf(owner, frf)
    n_c, n_nc, _, _, hf_bound, _, solver, options = _check_options(
        owner, n_causal, n_noncausal, (), None, hf_bound, 2, solver, solver_options)
    dt, w, nyq = frf.dt, np.array(frf.omega), frf.nyquist
    K, w_b, band_tol, stop, n_iter, tol = _check_q_options(owner, q_taps, q_filter, band, band_tol, stop, n_iter,
                                                           tol, exchange, nyq)
    m, ny, n_taps = w.size, frf.ny, n_c + n_nc
    if hf_bound is not None and hf_bound[0] > nyq:
        raise OutOfRangeError(f"{owner}: hf_bound w_from must be <= pi/T = {nyq:.6g} rad/s; got {hf_bound[0]:.6g}")
    band_idx = stop_idx = None
    stop_level = 0.0
    if K > 0:
        band_idx = np.flatnonzero(w <= w_b)
        if band_idx.size == 0:
            raise OutOfRangeError(f"{owner}: band = {w_b:.6g} rad/s holds no measured frequency (the lowest is"
                                  f" {w[0]:.6g} rad/s): the Q requirement would constrain nothing")
        if stop is not None:
            w_s, stop_level = stop
            stop_idx = np.flatnonzero(w >= w_s)
            if stop_idx.size == 0:
                raise OutOfRangeError(f"{owner}: stop w_s = {w_s:.6g} rad/s holds no measured frequency")

    # the data: at 0 and pi/T a real response is taken exactly real (the cones drop their imaginary rows)
    G = np.array(frf.response[:, :, 0])
    ends = (w == 0.0) | np.isclose(w, nyq, rtol=1e-12, atol=0.0)
    real = ends & np.all(np.abs(G.imag) <= 1e-12 * np.maximum(np.abs(G).max(axis=1, keepdims=True), 1e-300), axis=1)
    G[real] = G[real].real
    r = np.zeros(m) if frf.radius is None else np.array(frf.radius)
    E = fir_basis(w, n_taps, n_nc, dt)
    E[real] = np.round(E[real].real)
    rms = np.sqrt(np.mean(np.abs(G) ** 2, axis=0))
    scale = np.repeat(1.0 / np.where(rms > 0, rms, 1.0), n_taps)  # unit RMS gain per channel
    A = (G[:, :, None] * E[:, None, :]).reshape(m, ny * n_taps) * scale  # H_i G_i = A_i x
    Hmaps = []  # channel j of H_i, in the scaled taps x
    for j in range(ny):
        Bj = np.zeros((m, ny * n_taps), dtype=complex)
        Bj[:, j * n_taps:(j + 1) * n_taps] = E * scale[j * n_taps]
        Hmaps.append(Bj)
    hf_idx = None if hf_bound is None else np.flatnonzero(w >= hf_bound[0])
    robust = bool(np.any(r > 0))

    C = cosine_basis(w, K, dt) if K > 0 else None
    q_coef: np.ndarray | None = None
    if K > 0:
        q_coef = np.zeros(K + 1)
        q_coef[0] = 1.0  # Q = 1: feasible for the band and |Q| <= 1
        Q_fixed: LearningFilter | None = None
    else:
        Q_fixed = None if q_filter is None else build_q_filter(q_filter, dt)
    history: list[AlternationStep] = []
    solve_time = 0.0

    def q_weight() -> np.ndarray | None:
        if q_coef is not None:
            return np.abs(C @ q_coef)
        return None if Q_fixed is None else np.abs(Q_fixed.frequency_response(w)[:, 0, 0])

    def current_q() -> LearningFilter | None:
        return symmetric_q(q_coef, dt) if q_coef is not None else Q_fixed

    def values(x: np.ndarray, q: np.ndarray | None) -> np.ndarray:  # |Q| (|1 - HG| + r ||H||) by numpy
        hn = np.sqrt(sum(np.abs(B @ x) ** 2 for B in Hmaps))
        return (1.0 if q is None else q) * (np.abs(1.0 - A @ x) + r * hn)

    if K > 0 and stop_idx is not None:  # Q = 1 violates the stop band: start from a feasible Q (H = 0, c = 1)
        status, y, cert, sec = _q_step(np.ones(m), C, band_idx, band_tol, stop_idx, stop_level, owner)
        solve_time += sec
        _q_status(owner, status, cert, K)
        q_coef = y[1:]

    # Each step starts from a point feasible for its programme at the previous value, so in exact arithmetic
    # the value never rises; a solver's answer may exceed it by its tolerance (~1e-7 relative): then the step
    # keeps the previous iterate (``accepted=False``), so the recorded values rise by at most VALUE_RTOL.
    # The start (Q designed): H0 designed on the measured responses WITHOUT the discs. The robust H step at
    # Q = 1 is useless wherever a disc holds 0 (r_i >= |G_i|, e.g. noise-dominated high frequencies): there
    # |1 - H (G_i + delta)| >= 1 for every H, so t >= 1 and the min-max leaves H undetermined (often 0),
    # and the Q step for H = 0 (c = 1 everywhere) returns a flat Q = 1 - band_tol: a stationary point.
    converged, value, x, H = K == 0, np.inf, np.zeros(ny * n_taps), None
    for it in range(n_iter):
        qw = q_weight()
        disc = robust and not (K > 0 and it == 0)
        W = None if not disc else (r if qw is None else qw * r)
        socp = _GridSOCP([A], E, scale, real, W, hf_idx, None if hf_bound is None else hf_bound[1],
                         weight=qw, slack_maps=[Hmaps] if disc else None)
        status, yv, duals, sec, _, _ = _solve_exchange(socp, hf_idx, bool(exchange), solver, options, owner)
        solve_time += sec
        cert = _kkt(socp.cost, yv, socp.cones, duals, socp.slices)
        check_status(owner, status, solver, "SOCP of the H step", certificate=cert)
        x_new = yv[socp.slices["taps"]]
        v_new = float(np.max(values(x_new, qw)))
        accepted = H is None or v_new <= value * (1 + VALUE_RTOL)
        if accepted:
            x, value = x_new, v_new
            H = LearningFilter.from_fir((x * scale).reshape(ny, n_taps), lead=n_nc, dt=dt,
                                        name=f"FRF-designed FIR ({n_nc} + {n_c} taps)")
        history.append(AlternationStep("H" if disc or not robust else "H0", float(yv[0]), value, accepted, H,
                                       current_q(), status, cert))
        if K == 0:
            break
        status, y, cert, sec = _q_step(values(x, None), C, band_idx, band_tol, stop_idx, stop_level, owner)
        solve_time += sec
        _q_status(owner, status, cert, K)
        v_new = float(np.max(values(x, np.abs(C @ y[1:]))))
        accepted = v_new <= value * (1 + VALUE_RTOL)
        if accepted:
            q_coef, value = y[1:], v_new
        history.append(AlternationStep("Q", float(y[0]), value, accepted, H, current_q(), status, cert))
        prev = history[-3].value if len(history) >= 3 else np.inf  # the value one alternation ago
        if prev - value <= tol * value or not accepted:
            converged = True
            break

    qw = q_weight()
    h_taps = (x * scale).reshape(ny, n_taps)
    return FRFDesignResult(
        L=H, Q=current_q(), h_taps=h_taps, q_coefficients=None if q_coef is None else q_coef.copy(),
        lead=n_nc, objective=history[-1].objective, point_criterion=float(np.max(values(x, qw))),
        nominal_point_criterion=float(np.max((1.0 if qw is None else qw) * np.abs(1.0 - A @ x))),
        frequencies=w, band=w_b, history=tuple(history), converged=converged,
        solve_time=solve_time,
    )


def _q_status(owner: str, status: str, cert: SOCPCertificate | None, K: int) -> None:
    check_status(owner, status, "HIGHS", "linear programme of the Q step", certificate=cert,
                 infeasible=lambda s: (f"{owner}: no zero-phase Q with {K} coefficient(s) meets the band and stop"
                                       f" requirements at the measured frequencies (solver status {s!r}): widen the"
                                       " transition, raise the stop level or add taps"))


# --------------------------------------------------------------------------- the operator


@register
class FRFFilter(FilterLaw):
    r"""The learning filter (and, with ``q_taps > 0``, its zero-phase ``Q``) designed from FRF data alone by
    :func:`optimal_frf_filter`: :math:`u_{k+1} = Q(u_k + H e_k)`, applied as every :class:`FilterLaw`
    (``L0 = filter_.lifted(N, shift=r)``).

    Where the data come from: ``frf`` (a :class:`~workbench.frf.MeasuredFRF`, given at construction, e.g. from
    :func:`workbench.load_frf`) is the ONLY plant information the design uses; the lifted model passed to
    ``design`` then only fixes the trial (its ``dt`` must equal the data's). Without ``frf`` the design
    samples ``lifted.plant`` at ``design_grid(dt, n_grid)`` (exact data, no disc): a model-based design
    with ``Q`` chosen together, for problem files, which cannot carry arrays.

    ``q_filter`` is, as for every law, applied after the update and does NOT change ``H`` (the conformance
    contract: the lifted ``L0`` is the same with and without it); a designed ``Q`` (``q_taps > 0``) takes
    its place and needs ``q_filter=None``.

    Attributes
    ----------
    filter_ : LearningFilter
        :math:`H(z)`.
    q_filter_ : LearningFilter or None
        The designed ``Q`` (``q_taps > 0``) or the given ``q_filter``'s.
    result_ : FRFDesignResult
        The alternation's history, certificates and point criteria.
    """

    def __init__(
        self,
        n_causal: int,
        n_noncausal: int,
        q_taps: int = 0,
        band: float | None = None,
        band_tol: float = BAND_TOL,
        stop: tuple[float, float] | None = None,
        hf_bound: tuple[float, float] | None = None,
        n_grid: int = 512,
        n_iter: int = N_ITER,
        tol: float = ALT_TOL,
        solver: str = "CLARABEL",
        solver_options: Mapping[str, Any] | None = None,
        exchange: bool = True,
        frf: MeasuredFRF | None = None,
        q_filter: LearningFilter | QFilterSpec | None = None,
    ) -> None:
        owner = type(self).__name__
        self.n_causal, self.n_noncausal, self.q_taps, self.band, self.band_tol = (
            n_causal, n_noncausal, q_taps, band, band_tol)
        self.stop, self.hf_bound, self.n_grid, self.n_iter, self.tol = stop, hf_bound, n_grid, n_iter, tol
        self.solver, self.solver_options, self.exchange, self.frf, self.q_filter = (
            solver, solver_options, exchange, frf, q_filter)
        _check_options(owner, n_causal, n_noncausal, (), None, hf_bound, n_grid, solver, solver_options)
        _check_q_options(owner, q_taps, q_filter, band, band_tol, stop, n_iter, tol, exchange)
        if frf is not None:
            _as_frf(owner, frf)

    def _more_tags(self) -> dict[str, Any]:
        tags = super()._more_tags()
        if self.q_taps and self.q_taps > 0:  # a designed zero-phase Q reads later samples
            tags["causal"] = False
        elif not q_filter_is_causal(self.q_filter):
            tags["causal"] = False
        return tags

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Design ``H`` (and ``Q``) from ``frf``, or from the model sampled on the design grid."""
        owner = f"{type(self).__name__}.design"
        if self.frf is not None:
            data = _as_frf(owner, self.frf)
            if not np.isclose(data.dt, lifted.dt, rtol=1e-12, atol=0.0):
                raise TimeDomainError(f"{owner}: the FRF data have dt={data.dt}, the trial dt={lifted.dt}")
            if data.ny != lifted.ny or data.nu != 1 or lifted.nu != 1:
                raise DimensionError(f"{owner}: the FRF data are {data.ny}x{data.nu} (outputs x inputs), the trial's"
                                     f" plant {lifted.ny}x{lifted.nu}; the data must describe the plant of the trial"
                                     " (one input, the same outputs)")
        else:
            data = MeasuredFRF.from_plant(lifted.plant, design_grid(lifted.dt, int(self.n_grid)), name="model")
        res = optimal_frf_filter(data, self.n_causal, self.n_noncausal, q_taps=self.q_taps, band=self.band,
                                 band_tol=self.band_tol, stop=self.stop, hf_bound=self.hf_bound, n_iter=self.n_iter,
                                 tol=self.tol, solver=self.solver, solver_options=self.solver_options,
                                 exchange=bool(self.exchange))
        self.result_ = res
        self.filter_ = res.L
        self.taps_ = res.h_taps
        if res.Q is not None:
            self.q_filter_ = res.Q
