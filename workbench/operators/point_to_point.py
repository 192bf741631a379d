r"""Point-to-point iterative learning control: only chosen output samples must reach their targets.

Many tasks (a pick-and-place move, a robot passing through via-points, a stage that must dwell at a
position while a tool acts) fix the output at a few instants or windows and leave the rest of the trial
free. Let :math:`P` select the rows of the lifted error at those samples (one row per sample and output
channel), :math:`\varepsilon_k = P (y^* - y_k)` the error against the targets :math:`y^*`, and
:math:`G_P = P G` the selected rows of the lifted model. Two convex programmes per trial, both on the
solver paths of :class:`~workbench.operators.norm_optimal.NormOptimal`:

* **minimum input energy** (``criterion="energy"``, the default): the input of least weighted energy
  whose predicted target error is a fraction :math:`1 - \beta` of the last one,

  .. math::

      u_{k+1} = \arg\min_u \ \|u\|_S^2 + \|u - u_k\|_R^2
      \quad \text{s.t.} \quad G_P (u - u_k) = \beta\, \varepsilon_k, \quad u \in \mathcal U,

  with input and slew-rate bounds :math:`\mathcal U`. The model's prediction is corrected by the measured
  error each trial (:math:`y_{k+1} \approx y_k + G (u_{k+1} - u_k)`, only the *increment* comes from the
  model). Unbounded, with ``R = 0`` and ``S = I``, the update is
  :math:`u_{k+1} = \Pi u_k + \beta G_P^+ \varepsilon_k` (:math:`G_P^+ = G_P^T (G_P G_P^T)^{-1}`,
  :math:`\Pi = G_P^+ G_P`), and on a plant :math:`G'` the target error obeys
  :math:`\varepsilon_{k+1} = (I - \beta G'_P G_P^+)\,\varepsilon_k` when :math:`u_k` lies in the row space of
  :math:`G_P` (then :math:`\Pi u_k = u_k`; e.g. from :math:`u_1 = 0`, since every update stays there). The
  targets are met on the true plant in the limit when the spectral radius of that map is below 1: for a gain
  mismatch :math:`G' = \gamma G` it contracts by :math:`|1 - \beta\gamma|` per trial. This is the
  inverse-model point-to-point update with input energy as the auxiliary objective of Owens, Freeman and
  Chu (2014), "An inverse-model approach to multivariable norm optimal iterative learning control with
  auxiliary optimisation", Int. J. Control 87(8); the bounded programme is the constrained point-to-point
  setting of Freeman and Tan (2013), "Iterative learning control with mixed constraints for point-to-point
  tracking", IEEE Trans. Control Systems Technology 21(3).
* **norm-optimal point-to-point** (``criterion="norm_optimal"``; Freeman, Cai, Rogers and Lewin (2011),
  "Iterative learning control for multiple point-to-point tracking application", IEEE Trans. Control
  Systems Technology 19(3)): NOILC with the error weighted at the selected samples only,

  .. math:: u_{k+1} = \arg\min_u \ \|\varepsilon_{k+1}\|_Q^2 + \|u - u_k\|_R^2 \ (+ \|u\|_S^2),
            \quad \varepsilon_{k+1} = \varepsilon_k - G_P (u - u_k), \quad u \in \mathcal U,

  i.e. :class:`NormOptimal` with a weight :math:`Q` that is zero away from the targets. Unbounded,
  :math:`u_{k+1} = u_k + (G_P^T Q G_P + R)^{-1} G_P^T Q\, \varepsilon_k`, monotone in
  :math:`\|\varepsilon\|_Q` on the model but, unlike the energy law, with no preference among the inputs
  that meet the targets beyond the smallest change.

The energy law is the default: it is what point-to-point tasks ask for (meet the points, spend as little
input as possible, let the rest of the trial be free), it meets the targets exactly on the model in one
trial (``gain = 1``), and its infeasibility (the bounds too tight for the targets) is reported, not
traded off against the error. The targets enter as the equality rows ``target points`` (one row per
selected sample and channel: in the sparse state-space programme a row on one stage, :math:`C \Delta x(i + r)
+ D \Delta u(i)`), an ``equality`` :class:`~workbench.convex.ConstraintFamily`: PIQP's :math:`A x = b` below
the dynamics, cvxpy's ``==`` for clarabel. Without bounds the energy law is one linear KKT system
(:class:`TargetKKT`, ``backend_ == "kkt"``); a solver named in ``solver`` is used instead when asked.

Times are seconds on the output grid of the trial (``lifted.t_output``, :math:`(i + r) T`): a point must
lie on that grid (within :data:`TIME_TOLERANCE` of a period; no rounding to the nearest sample), a window
``(start, stop)`` takes every output sample with :math:`start \le t \le stop`.
"""

from __future__ import annotations

import numbers
import time
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .._validation import as_real_array, as_trial_signal
from ..convex import (
    BandedKKT,
    ConstraintFamily,
    ConvexProgramme,
    QuadraticProgramme,
    Solution,
    block_weights,
    lifted_programme,
)
from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    ChoiceError,
    DimensionError,
    InfeasibleError,
    OutOfRangeError,
    SolverFailure,
)
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem, unvec, vec
from ..structured_qp import PIQPProgramme
from .norm_optimal import BoundsLike, NormOptimal, Weight, check_bounds, check_solver_choice, check_weight
from .registry import register

__all__ = ["CONSISTENCY_TOLERANCE", "CRITERIA", "RANK_TOLERANCE", "TARGET_FAMILY", "TIME_TOLERANCE", "PointToPoint",
           "TargetKKT"]

CRITERIA = ("energy", "norm_optimal")
#: A point's time may differ from its output sample's by this fraction of the sampling period.
TIME_TOLERANCE = 1e-6
#: The name of the equality rows of the targets in the programme (and in infeasibility messages).
TARGET_FAMILY = "target points"
#: :class:`TargetKKT`: an eigenvalue of :math:`G_P W^{-1} G_P^T` at most this fraction of the largest is zero
#: (the target rows dependent on the model).
RANK_TOLERANCE = 1e-12
#: :class:`TargetKKT` with dependent rows: the targets are inconsistent (infeasible) when the part of the
#: right-hand side outside :math:`\mathrm{range}(G_P)` exceeds this fraction of its size.
CONSISTENCY_TOLERANCE = 1e-8


def _times(owner: str, name: str, value: object) -> list[float]:
    """A sequence of finite real times (s)."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ArgumentTypeError(f"{owner}: {name} must be a sequence of times in seconds; got {type(value).__name__}")
    out = []
    for j, t in enumerate(value):
        if isinstance(t, bool) or not isinstance(t, numbers.Real):
            raise ArgumentTypeError(f"{owner}: {name}[{j}] must be a real time in seconds; got {type(t).__name__}")
        if not np.isfinite(t):
            raise OutOfRangeError(f"{owner}: {name}[{j}] must be finite; got {t}")
        out.append(float(t))
    return out


def _windows(owner: str, value: object) -> list[tuple[float, float]]:
    """A sequence of ``(start, stop)`` pairs of times with ``start <= stop``."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise ArgumentTypeError(f"{owner}: windows must be a sequence of (start, stop) pairs in seconds; got"
                                f" {type(value).__name__}")
    out = []
    for j, w in enumerate(value):
        if isinstance(w, str | bytes) or not isinstance(w, Sequence | np.ndarray) or len(w) != 2:
            raise DimensionError(f"{owner}: windows[{j}] must be a (start, stop) pair of times; got {w!r}")
        start, stop = _times(owner, f"windows[{j}]", w)
        if start > stop:
            raise OutOfRangeError(f"{owner}: windows[{j}] starts after it stops ({start:.6g} s > {stop:.6g} s)")
        out.append((start, stop))
    return out


def _definite(R: Weight, S: Weight | None) -> bool:
    """True when ``R`` (+ ``S``) is positive definite in every block (scalar, diagonal, matrix or per-sample blocks)."""
    total = np.asarray(R, dtype=float)
    if S is not None:
        s = np.asarray(S, dtype=float)
        try:
            total = total + s if total.ndim == s.ndim or min(total.ndim, s.ndim) == 0 else None
        except ValueError:
            total = None
        if total is None:  # shapes that do not add here: either one definite is enough
            return _definite(R, None) or _definite(S, None)
    if total.ndim <= 1 or total.shape[-1] != total.shape[-2]:  # scalar, diagonal, per-sample diagonals
        return bool(np.all(total > 0))
    blocks = total.reshape(-1, total.shape[-2], total.shape[-1])
    return bool(np.all(np.linalg.eigvalsh(0.5 * (blocks + np.swapaxes(blocks, 1, 2))).min(axis=1) > 0))


class TargetKKT:
    r"""The energy law without bounds: one linear KKT system in the :math:`m` target multipliers.

    .. math::

        \min_{\Delta u}\ \|u_k + \Delta u\|_S^2 + \|\Delta u\|_R^2 \quad \text{s.t.}\quad G_P \Delta u = \beta\varepsilon_k
        \quad\Longrightarrow\quad \Delta u = a + W^{-1} G_P^T \lambda,\quad
        (G_P W^{-1} G_P^T)\,\lambda = \beta\varepsilon_k - G_P a,

    with :math:`W = S + R` (block diagonal, positive definite) and :math:`a = -W^{-1} S u_k` (Boyd and
    Vandenberghe, *Convex Optimization*, section 10.1.1, the KKT system of an equality-constrained QP,
    eliminated for the block-diagonal Hessian). The rows of :math:`G_P` are adjoint runs of the model on unit
    errors (``lifted.apply_adjoint``, O(N) each); the :math:`m \times m` matrix is factored once at design, by
    its eigendecomposition: dependent target rows (rank of :math:`G_P` below :math:`m`, :data:`RANK_TOLERANCE`)
    are solved with the pseudo-inverse (:math:`\Delta u` is unique all the same) and refused
    (:class:`~workbench.exceptions.InfeasibleError`, at ``solve``) only when the right-hand side is outside
    :math:`\mathrm{range}(G_P)` by more than :data:`CONSISTENCY_TOLERANCE` of its size. The
    solution is returned in the programme's own variables (the states of the sparse formulation from its
    dynamics, their multipliers from stationarity), so :func:`~workbench.convex.kkt_certificate` checks it like
    a solver's.
    """

    solver = "KKT"

    def __init__(self, owner: str, qp: QuadraticProgramme, lifted: LiftedSystem, rows: np.ndarray, S: np.ndarray,
                 R: np.ndarray, beta: float) -> None:
        t0 = time.perf_counter()
        N, nu, ny, m = lifted.N, lifted.nu, lifted.ny, rows.size
        GPt = np.empty((N * nu, m))
        for j, row in enumerate(rows):  # column j of G_P^T = G^T (unit error at the row)
            unit = np.zeros(N * ny)
            unit[row] = 1.0
            GPt[:, j] = vec(lifted.apply_adjoint(unvec(unit, ny)))
        Winv = np.linalg.inv(np.asarray(S) + np.asarray(R))
        WiGt = np.einsum("nij,njm->nim", Winv, GPt.reshape(N, nu, m)).reshape(N * nu, m)
        K = GPt.T @ WiGt
        K = 0.5 * (K + K.T)
        eig, V = np.linalg.eigh(K)  # rank revealing: K = V diag(eig) V^T, range(K) = range(G_P)
        keep = eig > RANK_TOLERANCE * max(float(eig.max()), np.finfo(float).tiny)
        self.rank = int(keep.sum())
        self.qp, self.beta, self.rows, self._owner = qp, beta, rows, owner
        self._GPt, self._WiGt, self._WiS = GPt, WiGt, Winv @ np.asarray(S)
        self._V, self._inv_eig = V[:, keep], 1.0 / eig[keep]  # K^+ = V_r diag(1/eig_r) V_r^T
        self._N, self._nu = N, nu
        if qp.A_eq is not None and qp.A_eq.shape[0]:
            A = sp.csr_matrix(qp.A_eq)
            n_in = qp.n_input
            self._Ax, self._Au = sp.csr_matrix(A[:, n_in:]), sp.csr_matrix(A[:, :n_in])  # Ax: identity diagonal
        else:
            self._Ax = self._Au = None
        self.build_time = time.perf_counter() - t0

    def solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        """The optimum for ``(u_k, e_k)`` (``e`` the error moved to the targets) as a :class:`Solution`."""
        t0 = time.perf_counter()
        qp, N, nu = self.qp, self._N, self._nu
        a = -np.einsum("nij,nj->ni", self._WiS, u.reshape(N, nu)).ravel()
        b = self.beta * e[self.rows] - self._GPt.T @ a
        coef = self._V.T @ b
        miss = float(np.linalg.norm(b - self._V @ coef))  # the part of b outside range(G_P)
        scale = float(np.linalg.norm(self.beta * e[self.rows]) + np.linalg.norm(self._GPt.T @ a))
        if self.rank < self.rows.size and miss > CONSISTENCY_TOLERANCE * max(scale, np.finfo(float).tiny):
            raise InfeasibleError(
                f"{self._owner}: the {self.rows.size} target rows are dependent on the model (G_P has rank {self.rank})"
                f" and this trial's targets are inconsistent with them (residual {miss:.3g}, relative"
                f" {miss / max(scale, np.finfo(float).tiny):.3g} > {CONSISTENCY_TOLERANCE:g}): no input meets them;"
                " drop a point or a channel")
        lam = self._V @ (self._inv_eig * coef)  # the least-norm multipliers; du is unique all the same
        du = a + self._WiGt @ lam
        fam = qp.families[-1]
        nu_f = -2.0 * lam  # the gradient of the objective is 2 G_P^T lambda; stationarity: grad + A_f^T nu_f = 0
        mult = {fam.name: (np.maximum(-nu_f, 0.0), np.maximum(nu_f, 0.0))}
        if self._Ax is None:
            z, nu_eq = du, None
        else:  # the states from the dynamics, their multipliers from stationarity in the states
            x = spla.spsolve_triangular(self._Ax, -(self._Au @ du), lower=True)
            z = np.concatenate([du, np.atleast_1d(x)])
            g = qp.P @ z + qp.linear(u, e) + fam.A.T @ nu_f
            nu_eq = spla.spsolve_triangular(sp.csr_matrix(self._Ax.T), -g[qp.n_input:], lower=False)
        wall = time.perf_counter() - t0
        return Solution(qp, u, e, z, nu_eq, mult, "optimal", wall, wall)


@register
class PointToPoint(NormOptimal):
    r"""Point-to-point ILC: chosen output samples reach their targets, the rest of the trial is free.

    Parameters
    ----------
    points : sequence of float, optional
        Times (s, on the output grid ``lifted.t_output``) at which the output must reach its target.
    windows : sequence of (start, stop), optional
        Time windows (s) in which the output must stay at its target (every output sample inside).
        At least one point or window is needed; no sample may be selected twice.
    targets : sequence, optional
        One target per point, then one per window: a scalar (every output channel) or ``(ny,)`` values.
        None: the reference's values at the selected samples (then the law needs no reference: the
        target error is the trial's error there). Given, the design needs the reference
        (``design(lifted, reference)``): the error at a sample is moved by ``target - reference``.
    criterion : {"energy", "norm_optimal"}
        ``"energy"`` (default): least :math:`\|u\|_S^2 + \|\Delta u\|_R^2` subject to the predicted target
        error :math:`(1 - \beta)\varepsilon_k`; ``"norm_optimal"``: Freeman et al.'s NOILC on the
        selected samples, :math:`\|\varepsilon_{k+1}\|_Q^2 + \|\Delta u\|_R^2 (+ \|u\|_S^2)`.
    gain : float
        :math:`\beta` of the energy law, ``0 < gain < 2`` (1: meet the targets on the model in one trial;
        smaller is more robust to a gain error of the model). Only with ``criterion="energy"``.
    Q : weight, optional
        The target-error weight of ``"norm_optimal"`` (default 1; only the selected samples count).
        Not taken by ``"energy"``, which meets the targets exactly.
    R : weight, optional
        The weight of the input change (defaults: 0 for ``"energy"``, 1e-4 for ``"norm_optimal"``).
    S : weight, optional
        The input-energy weight (default 1 for ``"energy"``, positive definite there; none for
        ``"norm_optimal"``).
    bounds, rate_bounds : Bounds or (lower, upper), optional
        Input and slew-rate bounds, as in :class:`NormOptimal`.
    solver, formulation, solver_options : as in :class:`NormOptimal`
        ``solver="auto"``: PIQP for the sparse programme (the target rows are stage-wise), else
        cvxpy + clarabel.
    q_filter : optional
        A robustness filter (not with bounds: ``Q(u + du)`` would leave them). With the energy law the
        filtered input meets the targets only approximately.

    Attributes
    ----------
    samples_ : ndarray of int
        The selected output samples (indices of ``lifted.t_output``), in the order of the entries.
    rows_ : ndarray of int
        Their rows in the lifted error (``sample * ny + channel``).
    targets_ : ndarray ``(n_samples, ny)`` or None
        The targets at the selected samples (None without targets and reference).
    offset_ : ndarray or None
        ``target - reference`` on the lifted error (zero away from the targets), None without targets.
    method_, backend_ : str
        ``"kkt"`` (the energy law without bounds, ``solver="auto"``), ``"piqp"`` / ``"PIQP"``, ``"cvxpy"`` /
        ``"cvxpy/<SOLVER>"``, or ``"banded"`` / ``"cholesky"`` (the unbounded norm-optimal law).
    programme_, formulation_, setup_time_ : as in :class:`NormOptimal`.
    certificate_, solution_, status_, objective_, solve_time_, solver_time_ : set by ``update``, as in :class:`NormOptimal`.
    predicted_error_ : ndarray ``(N, ny)``, set by ``update``
        The model's prediction of the next trial's error against the reference.
    predicted_target_error_ : ndarray ``(n_samples, ny)``, set by ``update``
        The model's prediction of the next trial's error at the targets.

    Raises
    ------
    InfeasibleError
        (from ``update``) The targets cannot be reached within the bounds on the model; the message names
        the families in conflict (``input bounds and target points``); or, unbounded, the target rows are
        dependent on the model and the targets inconsistent with them.
    OutOfRangeError
        A point or window outside the trial (at design); ``criterion="norm_optimal"`` without a positive
        definite ``R`` (or ``R + S``).

    Notes
    -----
    Tags: the energy law is tagged ``constrained`` even without bounds (its targets are equality rows of a
    programme, solved by :class:`TargetKKT`), and every law ``uses_reference``, though without ``targets``
    the reference is informational: the target error is then the trial's error at the selected samples.

    Examples
    --------
    Reach 1 at t = 2 s and 0 at t = 5 s with the least input energy: on the model (the energy law, ``gain=1``)
    the targets are met in one trial, by the minimum-norm input :math:`u = G_s^+ b` of the selected rows
    :math:`G_s` of ``G`` (numpy's pseudo-inverse agrees):

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> r = np.sin(np.pi * trial.t_output / 5)[:, None] ** 2
    >>> law = wb.PointToPoint(points=[2.0, 5.0], targets=[1.0, 0.0]).design(trial, r)
    >>> u = law.update(np.zeros((50, 1)), r - trial.response(np.zeros((50, 1))))
    >>> print(law.samples_, np.round(trial.t_output[law.samples_], 6), law.method_)
    [19 49] [2. 5.] kkt
    >>> print(np.allclose(trial.response(u)[law.samples_, 0], [1.0, 0.0]))
    True
    >>> print(np.allclose(u[:, 0], np.linalg.pinv(trial.G[law.samples_]) @ [1.0, 0.0]))
    True
    """

    _tags = {"causal": False, "uses_reference": True}

    def __init__(self, points: Sequence[float] | None = None, windows: Sequence[tuple[float, float]] | None = None,
                 targets: Sequence[float] | Sequence[Sequence[float]] | None = None,
                 criterion: Literal["energy", "norm_optimal"] = "energy", gain: float = 1.0,
                 Q: Weight | None = None, R: Weight | None = None, S: Weight | None = None,
                 bounds: BoundsLike = None, rate_bounds: BoundsLike = None, solver: str = "auto",
                 formulation: Literal["auto", "dense", "sparse"] = "auto",
                 solver_options: Mapping[str, Any] | None = None,
                 q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.points, self.windows, self.targets = points, windows, targets
        self.criterion, self.gain = criterion, gain
        self.Q, self.R, self.S = Q, R, S
        self.bounds, self.rate_bounds = bounds, rate_bounds
        self.solver, self.formulation, self.solver_options = solver, formulation, solver_options
        self.q_filter = q_filter
        # NormOptimal's constraint families read these; a point-to-point law has neither
        self.output_bounds = self.inequalities = None
        n_entries = 0
        if points is not None:
            n_entries += len(_times(owner, "points", points))
        if windows is not None:
            n_entries += len(_windows(owner, windows))
        if targets is not None:
            t = as_real_array(owner, "targets", targets)
            if t.ndim not in (1, 2) or t.shape[0] != n_entries:
                raise DimensionError(f"{owner}: targets must hold one value (or one (ny,) row) per point and window,"
                                     f" {n_entries} in all; got shape {t.shape}")
        if not isinstance(criterion, str):
            raise ArgumentTypeError(f"{owner}: criterion must be one of {CRITERIA}; got {type(criterion).__name__}")
        if criterion not in CRITERIA:
            raise ChoiceError(f"{owner}: criterion must be one of {CRITERIA}; got {criterion!r}")
        if isinstance(gain, bool) or not isinstance(gain, numbers.Real):
            raise ArgumentTypeError(f"{owner}: gain must be a real number in (0, 2); got {type(gain).__name__}")
        if not 0.0 < gain < 2.0:
            raise OutOfRangeError(f"{owner}: gain must be in (0, 2) (the target error contracts by |1 - gain| on the"
                                  f" model); got {gain}")
        if criterion == "norm_optimal" and gain != 1.0:
            raise ArgumentError(f"{owner}: gain is the energy law's; criterion 'norm_optimal' weighs the target error"
                                " with Q instead")
        if criterion == "energy" and Q is not None:
            raise ArgumentError(f"{owner}: Q weighs the target error of criterion 'norm_optimal'; criterion 'energy'"
                                " meets the targets exactly (its rate is gain)")
        for name, v in (("Q", Q), ("R", R), ("S", S)):
            if v is not None:
                check_weight(owner, name, v)
        if criterion == "norm_optimal" and not _definite(1e-4 if R is None else R, S):
            raise OutOfRangeError(f"{owner}: criterion 'norm_optimal' weighs the error at the targets only, so G_P^T Q G_P"
                                  " is singular: R (or R + S) must be positive definite for a unique input; got"
                                  f" R = {R!r}, S = {S!r}"[:400])
        for name, v in (("bounds", bounds), ("rate_bounds", rate_bounds)):
            check_bounds(owner, name, v)
        check_solver_choice(owner, solver, formulation, solver_options)
        check_q_filter(owner, q_filter)
        if not self.constrained and (solver != "auto" or solver_options is not None):
            raise ArgumentError(f"{owner}: criterion 'norm_optimal' without bounds is one linear (banded KKT) solve;"
                                " solver and solver_options choose the solver of a constrained programme: leave them"
                                " at their defaults or give bounds")
        if q_filter is not None and (bounds is not None or rate_bounds is not None):
            raise ArgumentError(f"{owner}: q_filter with bounds: Q(u + du) would leave the set the programme keeps u"
                                " in; give the bounds or the Q-filter")

    @property
    def constrained(self) -> bool:
        """True when each update is a constrained programme: the energy law (its target rows), or bounds."""
        return self.criterion == "energy" or self.bounds is not None or self.rate_bounds is not None

    def _more_tags(self) -> dict[str, Any]:
        # the energy law is affine in u_k (the projection Pi u_k); targets away from the reference add a constant
        linear = not self.constrained and self.S is None and self.targets is None
        return {"linear": linear, "constrained": self.constrained, "requires_reference": self.targets is not None}

    # ------------------------------------------------------------------ selection
    def _selection(self, owner: str, lifted: LiftedSystem) -> tuple[np.ndarray, list[np.ndarray]]:
        """The selected output samples (in entry order) and, per entry, its samples."""
        t = lifted.t_output
        dt, tol = lifted.dt, TIME_TOLERANCE * lifted.dt
        span = f"the output grid runs from {t[0]:.6g} s to {t[-1]:.6g} s in steps of {dt:.6g} s"
        entries: list[np.ndarray] = []
        labels: list[str] = []
        for j, p in enumerate(_times(owner, "points", self.points) if self.points is not None else []):
            i = int(np.rint(p / dt)) - lifted.r
            if not 0 <= i < lifted.N or abs(t[i] - p) > tol:
                where = "outside the trial" if not t[0] - tol <= p <= t[-1] + tol else "not on an output sample"
                raise OutOfRangeError(f"{owner}: points[{j}] = {p:.6g} s is {where}: {span}")
            entries.append(np.array([i]))
            labels.append(f"points[{j}]")
        for j, (a, b) in enumerate(_windows(owner, self.windows) if self.windows is not None else []):
            if not (t[0] - tol <= a and b <= t[-1] + tol):
                raise OutOfRangeError(f"{owner}: windows[{j}] = ({a:.6g} s, {b:.6g} s) reaches outside the trial: {span}")
            idx = np.flatnonzero((t >= a - tol) & (t <= b + tol))
            if idx.size == 0:
                raise OutOfRangeError(f"{owner}: windows[{j}] = ({a:.6g} s, {b:.6g} s) holds no output sample: {span}")
            entries.append(idx)
            labels.append(f"windows[{j}]")
        if not entries:
            raise ArgumentError(f"{owner}: give the points and/or windows where the output must reach its targets")
        owner_of: dict[int, str] = {}
        for lab, idx in zip(labels, entries, strict=True):
            for i in idx:
                if int(i) in owner_of:
                    raise ArgumentError(f"{owner}: {owner_of[int(i)]} and {lab} both select the output sample at"
                                        f" {t[i]:.6g} s; each sample may be a target once")
                owner_of[int(i)] = lab
        return np.concatenate(entries), entries

    # ------------------------------------------------------------------ design
    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Select the samples, build the programme of the criterion and its solver."""
        owner = f"{type(self).__name__}.design"
        t0 = time.perf_counter()
        N, nu, ny = lifted.N, lifted.nu, lifted.ny
        samples, entries = self._selection(owner, lifted)
        rows = (samples[:, None] * ny + np.arange(ny)).ravel()
        self.samples_, self.rows_ = samples, rows
        self.targets_, self.offset_ = None, None
        if self.targets is not None:
            tv = np.asarray(self.targets, dtype=float)
            if tv.ndim == 2 and tv.shape[1] != ny:
                raise DimensionError(f"{owner}: targets rows must have {ny} value(s) (one per output); got {tv.shape[1]}")
            per_entry = np.broadcast_to(tv.reshape(len(entries), -1), (len(entries), ny))
            tgt = np.concatenate([np.broadcast_to(per_entry[j], (idx.size, ny)) for j, idx in enumerate(entries)])
            assert reference is not None  # requires_reference: the template checked it
            self.targets_ = np.array(tgt)
            offset = np.zeros(N * ny)
            offset[rows] = (tgt - reference[samples]).ravel()
            self.offset_ = offset
        elif reference is not None:
            self.targets_ = reference[samples].copy()
        energy = self.criterion == "energy"
        sel = np.zeros((N, ny))
        sel[samples] = 1.0
        if energy:
            Qb = np.zeros((N, ny, ny))
            R = block_weights(owner, "R", 0.0 if self.R is None else self.R, N, nu, definite=False)
            S: np.ndarray | None = block_weights(owner, "S", 1.0 if self.S is None else self.S, N, nu, definite=True)
        else:
            Qb = block_weights(owner, "Q", 1.0 if self.Q is None else self.Q, N, ny, definite=False) * sel[:, :, None]
            R = block_weights(owner, "R", 1e-4 if self.R is None else self.R, N, nu, definite=False)
            S = None if self.S is None else block_weights(owner, "S", self.S, N, nu, definite=False)
        base = self._families(owner, N, nu, ny, None)
        beta = float(self.gain)

        def families(Y, Eu):
            fams = base(Y, Eu)
            if energy:  # 0 <= G_P du - beta eps_k <= 0: the predicted target error is (1 - beta) eps_k
                fams.append(ConstraintFamily(TARGET_FAMILY, Y[rows], np.zeros(rows.size), np.zeros(rows.size),
                                             lambda u, e: -beta * e[rows], equality=True))
            return fams

        form = "sparse" if self.formulation == "auto" else self.formulation
        qp = lifted_programme(lifted, Qb, R, S, form, families)
        self._weights = (Qb, R)
        self.programme_, self.formulation_ = qp, form
        self._solver = None
        self._cho = None
        self._L0 = None
        if energy and self.bounds is None and self.rate_bounds is None and self.solver == "auto" \
                and self.solver_options is None:
            self.method_ = self.backend_ = "kkt"  # equality rows only: one linear KKT system (TargetKKT)
            assert S is not None
            self._solver = TargetKKT(owner, qp, lifted, rows, S, R, beta)
        elif self.constrained:
            backend = self._backend(qp, nu)
            if backend == "RICCATI_IPM":
                raise ChoiceError(f"{owner}: solver 'RICCATI_IPM' takes bounds only, not the target rows; use 'auto',"
                                  " 'PIQP' or a cvxpy solver")
            if backend == "PIQP":
                self.method_ = "piqp"
                self._solver = PIQPProgramme(qp, dict(self.solver_options or {}))
            else:
                self.method_ = "cvxpy"
                self._solver = ConvexProgramme(qp, backend, dict(self.solver_options or {}))
            self.backend_ = backend if backend == "PIQP" else f"cvxpy/{backend}"
        else:
            if form == "dense":
                self.method_ = "cholesky"
                try:
                    self._cho = sla.cho_factor(qp.P, lower=True, check_finite=False)
                except np.linalg.LinAlgError as exc:
                    raise SolverFailure(f"{owner}: G_P^T Q G_P + R is not positive definite ({exc})") from exc
            else:
                self.method_ = "banded"
                self._solver = BandedKKT(qp)
            self.backend_ = self.method_
        self.setup_time_ = time.perf_counter() - t0

    # ------------------------------------------------------------------ update
    def target_error(self, e: Any) -> np.ndarray:
        r"""The error against the targets at the selected samples, :math:`\varepsilon = P (y^* - y)`, an
        ``(n_samples, ny)`` array, from a trial's error ``e = y_d - y`` ``(N, ny)``."""
        lifted = self._check_designed("target_error")
        ev = vec(as_trial_signal(f"{type(self).__name__}.target_error", "e", e, lifted.N, lifted.ny))
        if self.offset_ is not None:
            ev = ev + self.offset_
        return ev[self.rows_].reshape(-1, lifted.ny)

    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray]) -> np.ndarray:
        """Solve the trial's programme on the error moved to the targets; sets the certificate and predictions."""
        lifted = self.lifted_
        uv, ev = vec(u), vec(e)
        eps = ev if self.offset_ is None else ev + self.offset_
        sol = self._solve(uv, eps)
        qp = self.programme_
        dy = qp.output_map @ sol.z
        self.solution_ = sol
        self.status_ = sol.status
        self.solve_time_ = sol.wall_time
        self.solver_time_ = sol.solver_time
        self.predicted_error_ = unvec(ev - dy, lifted.ny)
        self.predicted_target_error_ = (eps - dy)[self.rows_].reshape(-1, lifted.ny)
        return u + unvec(qp.input_of(sol.z), lifted.nu)

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        r"""``(L0, None)`` with :math:`L_0 = (G^T Q_P G + R)^{-1} G^T Q_P` (``Q_P`` zero away from the targets):
        the unbounded norm-optimal criterion, targets from the reference, ``S`` unset."""
        self._check_designed("lifted_matrices")
        if not self.tags().linear:
            raise CapabilityError(
                f"{type(self).__name__}: this update is not linear in the error (tags().linear is False): the"
                " energy law is affine in u_k, bounds make it a programme's optimum, and targets away from the"
                " reference add a constant; no (L0, L1)")
        return super().lifted_matrices()
