r"""The trial's quadratic programme on PIQP, a sparse proximal interior-point solver (Schwan, Jiang, Kuhn and
Jones, "PIQP: A Proximal Interior-Point Quadratic Programming Solver", IEEE CDC 2023).

PIQP solves

.. math::

    \min_x \ \tfrac12 x^T P x + c^T x \quad \text{s.t.} \quad A x = b, \quad
    h_l \le G x \le h_u, \quad x_l \le x \le x_u,

with the Lagrangian :math:`\tfrac12 x^T P x + c^T x + y^T (A x - b) + z_u^T (G x - h_u) + z_l^T (h_l - G x)
+ z_{bu}^T (x - x_u) + z_{bl}^T (x_l - x)` (checked in ``tests/optimality/test_structured_qp.py``), the sign
convention of :mod:`workbench.convex`. The sparse state-space programme of
:func:`~workbench.convex.lifted_programme` is banded in time, and PIQP's sparse :math:`LDL^T` factors its
KKT system in :math:`O(N n^3)` (AMD ordering) without forming anything dense. :class:`PIQPProgramme` maps
the programme once: :math:`P` and the dynamics :math:`A_{eq} z = 0` as they are, bounds on single
variables (the input bounds) to :math:`x_l, x_u`, the rows of an ``equality`` family (the targets of
point-to-point ILC) below the dynamics in :math:`A x = b`, every other constraint row to :math:`G`; the solver is set
up when the programme is built (at design) and only ``update``\ d (the linear term and the bounds) per trial. The solution
carries the multipliers in :mod:`workbench.convex`'s format, so :func:`~workbench.convex.kkt_certificate`
checks it with the same arithmetic as the cvxpy path.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .convex import ConstraintFamily, ProgrammeChecks, QuadraticProgramme, Solution, check_status
from .exceptions import ArgumentError, SolverFailure

__all__ = ["PIQPProgramme", "bounded_scale", "piqp_available"]

#: PIQP's status -> the cvxpy status name the workbench's status handling (check_status) reads
_STATUS = {
    "PIQP_SOLVED": "optimal",
    "PIQP_PRIMAL_INFEASIBLE": "infeasible",
    "PIQP_DUAL_INFEASIBLE": "unbounded",
    "PIQP_MAX_ITER_REACHED": "user_limit",
}
#: the largest ratio of a constraint side to the scale sigma of a solve's data (see PIQPProgramme._data)
SIDE_RATIO = 2.0**20
#: the largest residual of our certificate at which an iteration-limited solve counts as an inaccurate optimum
INACCURATE_TOLERANCE = 1e-5


def bounded_scale(sigma: float, big: float) -> float:
    r"""The scale :math:`\sigma` raised (by a power of 2) until the largest finite constraint side ``big`` is at most
    :data:`SIDE_RATIO` times it. An interior point's duality gap carries sides / sigma times the multipliers: with
    sides 1e9 times the data (a converged error against its bounds) the gap stalls above its tolerance; sides at
    most SIDE_RATIO times sigma keep it solvable (the objective data then >= 1 / SIDE_RATIO of its scale)."""
    if big > SIDE_RATIO * sigma:
        return float(2.0 ** np.round(np.log2(big / SIDE_RATIO)))
    return sigma


_WARM: list[bool] = []


def _warm_up(piqp) -> None:
    """Once per process, a one-variable QP through PIQP (about 10 ms): the first solve of a process pays for the
    library's pages and first allocations, which would otherwise land on the first trial (benchmarks/noilc.py: the
    first trial at N = 1e3 took 1.6-2x a later one; design is where one-time costs belong)."""
    if _WARM:
        return
    _WARM.append(True)
    one = sp.csc_matrix(np.ones((1, 1)))
    s = piqp.SparseSolver()
    s.setup(one, np.ones(1), None, None, None, None, None, -np.ones(1), np.ones(1))
    s.solve()


def piqp_available() -> bool:
    """True if the ``piqp`` package imports."""
    try:
        import piqp  # noqa: F401
    except Exception:  # noqa: BLE001 - a broken install is the same as none
        return False
    return True


def _box_columns(fam: ConstraintFamily, n: int) -> np.ndarray | None:
    """The variable of each row if every row of ``fam.A`` is one variable with coefficient 1, else None."""
    A = sp.csr_matrix(fam.A)
    if A.shape[1] != n or A.nnz != A.shape[0] or not np.all(np.diff(A.indptr) == 1) or not np.all(A.data == 1.0):
        return None
    return A.indices.copy()


class PIQPProgramme(ProgrammeChecks):
    """A :class:`~workbench.convex.QuadraticProgramme` solved by PIQP's sparse interface, re-solved per trial.

    The interface of :class:`~workbench.convex.ConvexProgramme`: ``solve(u, e) -> Solution`` with the same
    scaling of the data by :math:`\\sigma` (:meth:`~workbench.convex.ProgrammeChecks.scale_of`), the same
    statuses and errors (``InfeasibleError`` naming the families in conflict, checked against a feasible
    point; ``SolverFailure`` naming PIQP's status; ``InaccurateSolutionWarning`` when the iteration limit
    stops a solve whose certificate is below :data:`INACCURATE_TOLERANCE`), ``build_time`` (PIQP's setup
    included) and ``compile_time`` (the first solve).

    Parameters
    ----------
    qp : QuadraticProgramme
    solver_options : dict, optional
        PIQP settings by name (``eps_abs``, ``eps_rel``, ``max_iter``, ``kkt_solver`` as a name such as
        ``"sparse_ldlt"``, ...); an unknown name is refused.
    """

    solver = "PIQP"

    def __init__(self, qp: QuadraticProgramme, solver_options: dict | None = None) -> None:
        import piqp

        t0 = time.perf_counter()
        self.qp = qp
        self.solver_options = dict(solver_options or {})
        self._piqp = piqp
        self._settings = self._checked_settings(self.solver_options)
        n = qp.n
        self._P = qp.P if sp.isspmatrix_csc(qp.P) else sp.csc_matrix(qp.P)  # PIQP reads its upper triangle
        has_eq = qp.A_eq is not None and qp.A_eq.shape[0] > 0
        self._A = (qp.A_eq if sp.isspmatrix_csc(qp.A_eq) else sp.csc_matrix(qp.A_eq)) if has_eq else None
        self._b = np.zeros(qp.A_eq.shape[0]) if has_eq else None
        # equality families: their rows below the dynamics in A x = b (b per trial, from the family's offset)
        self._n_dyn = qp.A_eq.shape[0] if has_eq else 0
        self._eqs: list[tuple[ConstraintFamily, np.ndarray, int]] = []  # (family, its rows, offset in A)
        eq_blocks, m_eq = [], self._n_dyn
        for fam in qp.families:
            if fam.equality:
                rows = np.flatnonzero(np.isfinite(fam.lower))
                self._eqs.append((fam, rows, m_eq))
                eq_blocks.append(sp.csr_matrix(fam.A)[rows])
                m_eq += rows.size
        if eq_blocks:
            self._A = sp.csc_matrix(sp.vstack(([self._A] if has_eq else []) + eq_blocks, format="csr"))
            self._b = np.zeros(m_eq)
        # one family of single-variable rows (the input bounds) to x_l, x_u; every other row to G
        self._box: tuple[ConstraintFamily, np.ndarray] | None = None
        self._rows: list[tuple[ConstraintFamily, np.ndarray, int]] = []  # (family, its rows in G, offset in G)
        blocks, m = [], 0
        for fam in qp.families:
            if fam.equality:
                continue
            cols = _box_columns(fam, n) if self._box is None else None
            if cols is not None and np.unique(cols).size == cols.size:
                self._box = (fam, cols)
                continue
            rows = np.flatnonzero(np.isfinite(fam.lower) | np.isfinite(fam.upper))
            self._rows.append((fam, rows, m))
            if rows.size:
                blocks.append(sp.csr_matrix(fam.A)[rows])
            m += rows.size
        self._G = sp.csc_matrix(sp.vstack(blocks, format="csr")) if blocks else None
        self._m_G = m
        self._solver = None
        # PIQP's setup (its ordering and symbolic factorisation: 2.4 s of a 4 s solve at N = 1e5) here, with the
        # families' sides at zero offset (the same finite pattern as every trial's) and c = 0: every trial, the
        # first included, is then an update and a solve
        placeholder = {"c": np.zeros(n), "h_l": np.full(m, -np.inf), "h_u": np.full(m, np.inf), "x_l": None,
                       "x_u": None}
        for fam, rows, off in self._rows:
            placeholder["h_l"][off:off + rows.size] = fam.lower[rows]
            placeholder["h_u"][off:off + rows.size] = fam.upper[rows]
        if self._box is not None:
            fam, cols = self._box
            placeholder["x_l"], placeholder["x_u"] = np.full(n, -np.inf), np.full(n, np.inf)
            placeholder["x_l"][cols], placeholder["x_u"][cols] = fam.lower, fam.upper
        try:
            self._setup(placeholder)
        except Exception as exc:  # noqa: BLE001 - PIQP raises ValueError/RuntimeError on bad data
            raise SolverFailure(f"PIQP could not set up the {qp.formulation} programme: {exc}") from exc
        self.build_time = time.perf_counter() - t0
        self.compile_time: float | None = None

    # ------------------------------------------------------------------ settings
    def _checked_settings(self, options: dict) -> dict:
        """The options as PIQP setting values; an unknown name or a bad ``kkt_solver`` raises ArgumentError."""
        piqp = self._piqp
        known = {a for a in dir(piqp.SparseSolver().settings) if not a.startswith("_")}
        out = {}
        for key, value in options.items():
            if key not in known:
                raise ArgumentError(f"PIQPProgramme: unknown PIQP setting {key!r}; known: {', '.join(sorted(known))}")
            if key == "kkt_solver" and isinstance(value, str):
                if not hasattr(piqp.KKTSolver, value):
                    raise ArgumentError(f"PIQPProgramme: kkt_solver {value!r} is not one of PIQP's KKT solvers")
                value = getattr(piqp.KKTSolver, value)
            out[key] = value
        return out

    # ------------------------------------------------------------------ solving
    def _data(self, u: np.ndarray, e: np.ndarray) -> tuple[float, dict[str, np.ndarray | None]]:
        r"""The scale :math:`\sigma` and PIQP's vectors of one trial (``c``, ``h_l``, ``h_u``, ``x_l``, ``x_u``),
        divided by :math:`\sigma`."""
        qp = self.qp
        m = qp.target(u, e)
        sides = []
        h_l, h_u = np.full(self._m_G, -np.inf), np.full(self._m_G, np.inf)
        for fam, rows, off in self._rows:
            o = fam.offset(u, e)
            lo, hi = fam.lower[rows] - o[rows], fam.upper[rows] - o[rows]
            h_l[off:off + rows.size], h_u[off:off + rows.size] = lo, hi
            sides.append((None, lo, None, hi))
        x_l = x_u = None
        if self._box is not None:
            fam, cols = self._box
            o = fam.offset(u, e)
            x_l, x_u = np.full(qp.n, -np.inf), np.full(qp.n, np.inf)
            x_l[cols], x_u[cols] = fam.lower - o, fam.upper - o
            sides.append((None, x_l[cols], None, x_u[cols]))
        b = None
        if self._eqs:
            b = np.zeros(self._b.size)
            for fam, rows, off in self._eqs:
                b[off:off + rows.size] = fam.lower[rows] - fam.offset(u, e)[rows]
            sides.append((None, b[self._n_dyn:], None, b[self._n_dyn:]))
        big = max((float(np.abs(v[np.isfinite(v)]).max(initial=0.0)) for _, lo, _, hi in sides for v in (lo, hi)),
                  default=0.0)
        sigma = bounded_scale(self.scale_of(m, sides), big)
        data = {"c": qp.linear(u, e), "h_l": h_l, "h_u": h_u, "x_l": x_l, "x_u": x_u, "b": b}
        for v in data.values():
            if v is not None:
                v /= sigma  # in place: these arrays are this solve's own (no n-vector copies at long trials)
        return sigma, data

    def solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        r"""Update PIQP (set up at construction) with the data of ``(u_k, e_k)`` scaled by :math:`\sigma`, solve,
        check the status and return the :class:`~workbench.convex.Solution` (:math:`z = \sigma \hat z`, the
        multipliers :math:`\sigma \hat\lambda`, as in :meth:`~workbench.convex.ConvexProgramme.solve`)."""
        t0 = time.perf_counter()
        qp = self.qp
        sigma, d = self._data(u, e)
        self.scale_ = sigma
        first = self.compile_time is None
        try:
            if self._solver is None:  # a failed update left no solver
                self._setup(d)
            else:
                kw = {"c": d["c"]}
                if self._m_G:
                    kw.update(h_l=d["h_l"], h_u=d["h_u"])
                if self._box is not None:
                    kw.update(x_l=d["x_l"], x_u=d["x_u"])
                if d["b"] is not None:
                    kw.update(b=d["b"])
                self._solver.update(**kw)
            t1 = time.perf_counter()
            raw = self._solver.solve()
            solver_time = time.perf_counter() - t1
        except Exception as exc:  # noqa: BLE001 - PIQP raises ValueError/RuntimeError on bad data
            self._solver = None
            raise SolverFailure(f"PIQP failed on the {qp.formulation} programme: {exc}") from exc
        name = raw.name
        res = self._solver.result
        z = sigma * np.array(res.x, dtype=float)
        nu = sigma * np.array(res.y, dtype=float) if self._A is not None else None
        mult = self._multipliers(res, sigma)
        if self._eqs:  # y holds the dynamics' multipliers, then the equality families' (in mult)
            nu = nu[:self._n_dyn] if self._n_dyn else None
        status = _STATUS.get(name, name)
        sol = Solution(qp, u, e, z, nu, mult, "optimal", 0.0, solver_time)
        if status == "user_limit" and sol.certificate.max_residual <= INACCURATE_TOLERANCE:
            status = "optimal_inaccurate"
        what = f"{qp.formulation} programme (PIQP status {name}, {res.info.iter} iterations)"
        check_status("PIQPProgramme.solve", status, "PIQP", what,
                     certificate=sol.certificate if status == "optimal_inaccurate" else None,
                     infeasible=lambda st: self._checked_infeasibility(st, u, e), stacklevel=4)
        wall = time.perf_counter() - t0
        if first:
            self.compile_time = wall
        return Solution(qp, u, e, z, nu, mult, status, wall, solver_time)

    def _setup(self, d: dict[str, np.ndarray | None]) -> None:
        """A new PIQP sparse solver with the settings, the matrices and the vectors ``d``."""
        _warm_up(self._piqp)
        solver = self._piqp.SparseSolver()
        for key, value in self._settings.items():
            setattr(solver.settings, key, value)
        G, h_l, h_u = (self._G, d["h_l"], d["h_u"]) if self._m_G else (None, None, None)
        solver.setup(self._P, d["c"], self._A, self._b if d.get("b") is None else d["b"], G, h_l, h_u, d["x_l"],
                     d["x_u"])
        self._solver = solver

    def _multipliers(self, res, sigma: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """PIQP's multipliers as ``{family: (lambda_lower, lambda_upper)}`` over each family's rows."""
        out = {}
        z_l, z_u = np.asarray(res.z_l, dtype=float), np.asarray(res.z_u, dtype=float)
        for fam, rows, off in self._rows:
            lam_l, lam_h = np.zeros(fam.lower.size), np.zeros(fam.lower.size)
            lam_l[rows] = sigma * z_l[off:off + rows.size]
            lam_h[rows] = sigma * z_u[off:off + rows.size]
            out[fam.name] = (self._clean(fam.lower, lam_l), self._clean(fam.upper, lam_h))
        if self._box is not None:
            fam, cols = self._box
            out[fam.name] = (self._clean(fam.lower, sigma * np.asarray(res.z_bl, dtype=float)[cols]),
                             self._clean(fam.upper, sigma * np.asarray(res.z_bu, dtype=float)[cols]))
        for fam, rows, off in self._eqs:  # y of A x = b (Lagrangian y' (A x - b)), split into the two sides
            y = sigma * np.asarray(res.y, dtype=float)[off:off + rows.size]
            lam_l, lam_h = np.zeros(fam.lower.size), np.zeros(fam.lower.size)
            lam_l[rows], lam_h[rows] = np.maximum(-y, 0.0), np.maximum(y, 0.0)
            out[fam.name] = (lam_l, lam_h)
        return {fam.name: out[fam.name] for fam in self.qp.families}  # the families' order

    @staticmethod
    def _clean(side: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Zero on a side without a bound (PIQP keeps its multiplier there at 0 to round-off)."""
        return np.where(np.isfinite(side), lam, 0.0)

    # ------------------------------------------------------------------ infeasibility
    def _feasible(self, fams: list[ConstraintFamily], u: np.ndarray, e: np.ndarray) -> bool | None:
        """Whether the dynamics and the constraint families ``fams`` admit a point (a PIQP feasibility solve
        on the same scaled data); None when the solve neither finds a point nor certifies infeasibility."""
        sub = PIQPProgramme(QuadraticProgramme(
            formulation=self.qp.formulation, M=sp.csr_matrix((0, self.qp.n)), target=lambda u_, e_: np.zeros(0),
            n_input=self.qp.n_input, output_map=self.qp.output_map, A_eq=self.qp.A_eq, families=tuple(fams),
            z_time=self.qp.z_time, eq_time=self.qp.eq_time), self.solver_options)
        _, d = sub._data(u, e)  # scaled by its own sigma (the largest side): feasibility does not change
        solver = self._piqp.SparseSolver()
        for key, value in self._settings.items():
            setattr(solver.settings, key, value)
        G, h_l, h_u = (sub._G, d["h_l"], d["h_u"]) if sub._m_G else (None, None, None)
        solver.setup(sub._P, d["c"], sub._A, sub._b if d["b"] is None else d["b"], G, h_l, h_u, d["x_l"], d["x_u"])
        name = solver.solve().name
        return True if name == "PIQP_SOLVED" else False if name == "PIQP_PRIMAL_INFEASIBLE" else None

    def _infeasibility_message(self, status: str) -> str:
        """Name an irreducible set of conflicting families by a deletion filter (one PIQP feasibility solve per
        family, on failure only): a family whose removal leaves the rest infeasible is dropped."""
        u, e = self._failed
        keep = list(self.qp.families)
        for fam in list(keep):
            rest = [f for f in keep if f is not fam]
            if rest and self._feasible(rest, u, e) is False:
                keep = rest
        names = [f.name for f in keep]
        which = " and ".join(names) if len(names) > 1 else names[0] + " alone"
        return (f"PIQP: the {self.qp.formulation} programme is {status}: {which} cannot be met for this trial"
                " (together with the plant's dynamics); loosen them")

    def _checked_infeasibility(self, status: str, u: np.ndarray, e: np.ndarray) -> str:
        self._failed = (u, e)
        return super()._checked_infeasibility(status, u, e)

