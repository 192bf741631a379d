r"""Norm-optimal iterative learning control (NOILC) as a convex programme over the lifted trial.

Amann, Owens and Rogers (1996): the next input minimises the predicted error of the next trial
and the change of input,

.. math::

    u_{k+1} = \arg\min_u \ \|e_{k+1}\|_Q^2 + \|u - u_k\|_R^2 + \|u\|_S^2,
    \qquad e_{k+1} = e_k - G (u - u_k),

subject to input bounds, slew-rate bounds on :math:`u(i+1) - u(i)`, bounds on the predicted
output :math:`y_{k+1} = y_d - e_{k+1}` and general linear inequalities :math:`F u \le g`. On the
model, :math:`u = u_k` is feasible whenever :math:`u_k` is, so :math:`\|e_{k+1}\|_Q^2 +
\|u_{k+1} - u_k\|_R^2 \le \|e_k\|_Q^2` (with ``S = 0``): the error norm never increases, for any
plant. Unconstrained, the update is the linear law

.. math:: u_{k+1} = u_k + (G^T Q G + R)^{-1} G^T Q\, e_k,

computed by the banded KKT system (:class:`~workbench.convex.BandedKKT`, no dense matrix), or
on request by a cached Cholesky factor of the dense :math:`G^T Q G + R`. With stage-wise constraints
(input, rate and output bounds, linear rows coupling at most two consecutive samples) on the sparse
state-space programme, PIQP solves it each trial, set up once and updated
(:class:`~workbench.structured_qp.PIQPProgramme`; timed against cvxpy + clarabel in
``benchmarks/noilc.py``); any other constrained programme is posed once in cvxpy and re-solved by
clarabel (:class:`~workbench.convex.ConvexProgramme`), the general path and the cross-check.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .. import _jit
from .._sim_kernels import worth_compiling
from .._validation import as_real_array
from ..convex import (
    BandedKKT,
    Bounds,
    ConstraintFamily,
    ConvexProgramme,
    KKTCertificate,
    QuadraticProgramme,
    Solution,
    block_diagonal,
    block_weights,
    lifted_programme,
)
from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    ChoiceError,
    DimensionError,
    NonFiniteError,
    NotDesignedError,
    OutOfRangeError,
    SolverFailure,
)
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem, unvec, vec
from ..riccati import RiccatiSweep
from ..riccati import compiled as riccati_compiled
from ..structured_qp import PIQPProgramme, piqp_available
from .base import LearningOperator
from .registry import register

__all__ = ["FORMULATIONS", "NormOptimal", "difference_matrix", "stage_wise"]

FORMULATIONS = ("auto", "dense", "sparse")

#: A weight: a scalar, per-channel diagonal, matrix, or per-sample array (:func:`~workbench.convex.block_weights`).
Weight = float | Sequence[float] | Sequence[Sequence[float]] | np.ndarray
#: Bounds on a trial signal: ``Bounds(lower, upper)`` or a ``(lower, upper)`` pair of scalars or arrays.
BoundsLike = Bounds | tuple[float, float] | Sequence[float] | None


def _bounds(owner: str, name: str, value: object) -> Bounds | None:
    """``value`` as :class:`~workbench.convex.Bounds` (None stays None); a pair is ``Bounds(lower, upper)``."""
    if value is None or isinstance(value, Bounds):
        return value
    if isinstance(value, tuple | list) and len(value) == 2:
        return Bounds(value[0], value[1])
    if isinstance(value, tuple | list):
        raise DimensionError(f"{owner}: {name} must be Bounds(lower, upper) or a (lower, upper) pair; got {len(value)}"
                             " values")
    raise ArgumentTypeError(f"{owner}: {name} must be Bounds(lower, upper) or a (lower, upper) pair; got"
                            f" {type(value).__name__}")


def check_solver_choice(owner: str, solver: object, formulation: object, solver_options: object) -> None:
    """The constructor checks of a programme's solver, formulation and solver options (types and choices)."""
    if not isinstance(solver, str):
        raise ArgumentTypeError(f"{owner}: solver must be 'auto', 'PIQP' or a cvxpy solver name (a str); got"
                                f" {type(solver).__name__}")
    if not isinstance(formulation, str):
        raise ArgumentTypeError(f"{owner}: formulation must be one of {FORMULATIONS}; got {type(formulation).__name__}")
    if formulation not in FORMULATIONS:
        raise ChoiceError(f"{owner}: formulation must be one of {FORMULATIONS}; got {formulation!r}")
    if solver_options is not None and not isinstance(solver_options, Mapping):
        raise ArgumentTypeError(f"{owner}: solver_options must be a mapping; got {type(solver_options).__name__}")


def check_bounds(owner: str, name: str, value: object) -> Bounds | None:
    """Validate bounds where their shape does not need the trial: real numbers (``-inf``/``inf`` free a
    side, NaN refused)."""
    b = _bounds(owner, name, value)
    if b is None:
        return None
    for side, v in (("lower", b.lower), ("upper", b.upper)):
        if v is None:
            continue
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise ArgumentTypeError(f"{owner}: {name}.{side} must be real numbers; got {type(v).__name__}") from None
        if np.isnan(a).any():
            raise NonFiniteError(f"{owner}: {name}.{side} holds NaN")
    return b  # lower <= upper is checked sample by sample at design (InfeasibleError names the sample)


def check_weight(owner: str, name: str, W: object) -> None:
    """A weight is real, finite and, where its layout is known without the trial, positive semidefinite:
    a scalar ``>= 0``, a vector (a diagonal) ``>= 0``, ``(N, w, w)`` blocks symmetric PSD (a 2-D array
    is a matrix or a per-sample diagonal: checked at design by :func:`~workbench.convex.block_weights`)."""
    w = as_real_array(owner, name, W)
    if w.ndim in (0, 1) and np.any(w < 0):
        raise OutOfRangeError(f"{owner}: {name} must be >= 0 (a positive semidefinite weight); got min {w.min():.6g}")
    if w.ndim == 3:
        if w.shape[1] != w.shape[2]:
            raise DimensionError(f"{owner}: {name} blocks must be square; got shape {w.shape}")
        block_weights(owner, name, w, w.shape[0], w.shape[1], definite=False)
    if w.ndim > 3:
        raise DimensionError(f"{owner}: {name} must have at most 3 dimensions; got shape {w.shape}")


def difference_matrix(N: int, width: int) -> sp.csr_matrix:
    """The ``((N-1) width, N width)`` map of a lifted signal to ``v(i+1) - v(i)``."""
    D = sp.diags([-np.ones(N - 1), np.ones(N - 1)], [0, 1], shape=(N - 1, N), format="csr")
    return sp.kron(D, sp.identity(width), format="csr")


def stage_wise(fam: ConstraintFamily, nu: int) -> bool:
    """True unless ``fam`` holds general ``inequalities`` rows of which one couples the inputs of samples more than
    one apart (bounds on inputs, rates and outputs are stage-wise by construction). The inputs come first in the
    decision vector, ``nu`` per sample."""
    if fam.name != "linear inequalities":
        return True
    A = sp.csr_matrix(fam.A)
    if A.nnz == 0:
        return True
    rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
    sample = A.indices // nu
    first = np.full(A.shape[0], np.iinfo(np.int64).max)
    last = np.full(A.shape[0], -1)
    np.minimum.at(first, rows, sample)
    np.maximum.at(last, rows, sample)
    return bool(np.all(last - first <= 1))


@register
class NormOptimal(LearningOperator):
    r"""Norm-optimal ILC, :math:`\min \|e_{k+1}\|_Q^2 + \|u_{k+1}-u_k\|_R^2 (+ \|u_{k+1}\|_S^2)`.

    Parameters
    ----------
    Q, R, S : float or array
        Weights of the error, the input change and (optionally) the input: scalars, per-channel
        diagonals, per-channel matrices, or per-sample ``(N, width)`` / ``(N, width, width)``
        arrays (:func:`~workbench.convex.block_weights`), positive semidefinite. ``R`` positive
        definite is the usual choice (a unique optimum and monotone convergence); ``R = 0`` is
        allowed where :math:`G^T Q G` is definite (the constrained lifted inverse). For a plant
        with two outputs (position and velocity), ``Q`` is ``(2,)`` or ``(2, 2)``.
    bounds, rate_bounds, output_bounds : Bounds or (lower, upper), optional
        On :math:`u_{k+1}(i)`, on :math:`u_{k+1}(i+1) - u_{k+1}(i)` (per-sample arrays ``(N - 1, nu)``),
        and on the predicted output
        :math:`y_d(i + r) - e_{k+1}(i)` (which needs the reference: ``design(lifted, reference)``).
    inequalities : (F, g), optional
        General linear inequalities :math:`F\, \mathrm{vec}(u_{k+1}) \le g` (dense or sparse ``F``).
    solver : str
        The solver of the constrained programme: ``"auto"`` (PIQP where it applies, else cvxpy + clarabel;
        see Notes), ``"PIQP"`` (forced; ``solver_options`` are PIQP settings), ``"RICCATI_IPM"`` (opt-in: the
        Riccati-factored interior point of :class:`~workbench.riccati_ipm.RiccatiIPM` for stage-wise constraints,
        which hands a trial it cannot solve to PIQP; PIQP without numba, with a notice) or a cvxpy solver name
        (``"CLARABEL"``, ``"OSQP"``, ...).
    formulation : {"auto", "dense", "sparse"}
        ``"auto"`` is ``"sparse"``: the banded KKT solve without constraints, the sparse
        state-space programme with them, both faster than their dense counterparts at every trial
        length measured, from N = 50 up (``benchmarks/noilc.py``). ``"dense"``: the cached Cholesky factor of
        :math:`G^T Q G + R`, or the dense lifted programme.

    Notes
    -----
    ``solver="auto"`` (the default) takes PIQP (:class:`~workbench.structured_qp.PIQPProgramme`) for the sparse
    formulation when every constraint is stage-wise (bounds on inputs, rates and outputs; general
    ``inequalities`` rows coupling at most two consecutive samples) and no ``solver_options`` are given;
    otherwise cvxpy + clarabel (:class:`~workbench.convex.ConvexProgramme`; ``solver_options`` are then
    clarabel's, as with the former default ``"CLARABEL"``), and also when piqp is not installed (with a
    one-line notice).

    Attributes
    ----------
    formulation_ : str
        ``"dense"`` or ``"sparse"``.
    method_ : str
        ``"cholesky"``, ``"banded"`` or ``"riccati"`` (no solver: the banded KKT solve, or the compiled Riccati
        sweep of :mod:`workbench.riccati` on long trials), ``"cvxpy"``, ``"piqp"`` or ``"riccati_ipm"``.
    backend_ : str
        What solves each update: ``"PIQP"``, ``"RICCATI_IPM"``, ``"cvxpy/<SOLVER>"`` (e.g.
        ``"cvxpy/CLARABEL"``), or the ``method_`` of an unconstrained update.
    programme_ : QuadraticProgramme
    setup_time_ : float
    certificate_ : KKTCertificate, set by ``update``
        Residuals of the last solve.
    status_, objective_, predicted_error_, solve_time_, solver_time_ : set by ``update``

    Examples
    --------
    Without constraints each update is the closed form
    :math:`u_{k+1} = u_k + (G^T Q G + R)^{-1} G^T Q e_k` (Amann, Owens and Rogers, 1996), here checked against
    a dense numpy solve, and the error falls monotonically:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> ref = np.sin(np.pi * trial.t_output / 5)[:, None] ** 2
    >>> op = wb.NormOptimal(Q=1.0, R=1e-3).design(trial)
    >>> e0 = ref - trial.response(np.zeros((50, 1)))
    >>> u1 = op.update(np.zeros((50, 1)), e0)
    >>> G = trial.G
    >>> print(np.allclose(u1, np.linalg.solve(G.T @ G + 1e-3 * np.eye(50), G.T @ e0)), op.method_)
    True banded
    >>> u = np.zeros((50, 1))
    >>> for k in range(3):
    ...     e = ref - trial.response(u)
    ...     print(f"{np.linalg.norm(e):.4f}")
    ...     u = op.update(u, e)
    4.3301
    0.0073
    0.0001

    With input bounds each update is a quadratic programme; its solution is certified by its own KKT residuals:

    >>> bounded = wb.NormOptimal(Q=1.0, R=1e-3, bounds=wb.InputBounds(-1.2, 1.2)).design(trial)
    >>> u = np.zeros((50, 1))
    >>> for k in range(4):
    ...     u = bounded.update(u, ref - trial.response(u))
    >>> print(bounded.status_, bounded.certificate_.max_residual < 1e-8, f"{u.max():.4f}")
    optimal True 1.2000
    """

    _tags = {"causal": False}

    def __init__(self, Q: Weight = 1.0, R: Weight = 1e-4, S: Weight | None = None, bounds: BoundsLike = None,
                 rate_bounds: BoundsLike = None, output_bounds: BoundsLike = None,
                 inequalities: tuple[np.ndarray | sp.spmatrix, np.ndarray] | None = None, solver: str = "auto",
                 formulation: Literal["auto", "dense", "sparse"] = "auto",
                 solver_options: Mapping[str, Any] | None = None, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.Q, self.R, self.S = Q, R, S
        self.q_filter = q_filter
        self.bounds, self.rate_bounds, self.output_bounds = bounds, rate_bounds, output_bounds
        self.inequalities = inequalities
        self.solver, self.formulation, self.solver_options = solver, formulation, solver_options
        for name, v in (("Q", Q), ("R", R)) + ((("S", S),) if S is not None else ()):
            check_weight(owner, name, v)
        for name, v in (("bounds", bounds), ("rate_bounds", rate_bounds), ("output_bounds", output_bounds)):
            check_bounds(owner, name, v)
        if inequalities is not None and (not isinstance(inequalities, tuple | list) or len(inequalities) != 2):
            raise ArgumentTypeError(f"{owner}: inequalities must be a pair (F, g) for F vec(u) <= g; got"
                                    f" {type(inequalities).__name__}")
        check_solver_choice(owner, solver, formulation, solver_options)
        check_q_filter(owner, q_filter)
        if q_filter is not None and self.constrained:
            raise ArgumentError(f"{owner}: q_filter with constraints: Q(u + du) would leave the set the programme"
                                " keeps u in; give the constraints or the Q-filter")

    @property
    def constrained(self) -> bool:
        """True if any constraint is set (then each update is a solver call)."""
        return any(c is not None for c in (self.bounds, self.rate_bounds, self.output_bounds, self.inequalities))

    def _more_tags(self) -> dict[str, Any]:
        # with S the update is affine in u_k (no (L0, L1) form); with constraints it is a programme's optimum
        return {"linear": not self.constrained and self.S is None, "constrained": self.constrained,
                "uses_reference": self.output_bounds is not None, "requires_reference": self.output_bounds is not None}

    # ------------------------------------------------------------------ design
    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Build the programme (and factor it, without constraints) for one trial."""
        owner = f"{type(self).__name__}.design"
        t0 = time.perf_counter()
        N, nu, ny = lifted.N, lifted.nu, lifted.ny
        Q = block_weights(owner, "Q", self.Q, N, ny, definite=False)
        R = block_weights(owner, "R", self.R, N, nu, definite=False)
        S = None if self.S is None else block_weights(owner, "S", self.S, N, nu, definite=False)
        ref = None if self.output_bounds is None else vec(reference)  # requires_reference: checked by design
        families = self._families(owner, N, nu, ny, ref)
        # benchmarks/noilc.py: the sparse programme is faster than the dense one from N = 50 up,
        # and the banded solve faster than the Cholesky one at every N measured
        form = "sparse" if self.formulation == "auto" else self.formulation
        qp = lifted_programme(lifted, Q, R, S, form, families)
        self._weights = (Q, R)
        self.programme_ = qp
        self.formulation_ = form
        self._solver: ConvexProgramme | PIQPProgramme | BandedKKT | RiccatiSweep | None = None
        self._cho = None
        self._L0: np.ndarray | None = None
        if not self.constrained and self.solver not in ("auto", "CLARABEL", "RICCATI_IPM"):  # unused, never ignored
            if self.solver == "PIQP":
                if not piqp_available():
                    raise ChoiceError(f"{owner}: solver 'PIQP' needs the piqp package, which does not import")
            else:
                import cvxpy as cp

                if self.solver.upper() not in cp.installed_solvers():
                    raise ChoiceError(f"{owner}: solver {self.solver!r} is not 'auto', 'PIQP' or an installed cvxpy"
                                      f" solver; installed: {', '.join(cp.installed_solvers())}")
        if self.constrained:
            backend = self._backend(qp, nu)
            if backend == "RICCATI_IPM":  # opt-in: the Riccati-factored interior point (workbench.riccati_ipm)
                from ..riccati_ipm import RiccatiIPM

                self.method_ = "riccati_ipm"
                self._solver = RiccatiIPM(qp, dict(self.solver_options or {}))
            elif backend == "PIQP":
                self.method_ = "piqp"
                self._solver = PIQPProgramme(qp, dict(self.solver_options or {}))
            else:
                self.method_ = "cvxpy"
                self._solver = ConvexProgramme(qp, backend, dict(self.solver_options or {}))
            self.backend_ = backend if backend in ("PIQP", "RICCATI_IPM") else f"cvxpy/{backend}"
        elif form == "dense":
            self.method_ = "cholesky"
            try:
                self._cho = sla.cho_factor(qp.P, lower=True, check_finite=False)
            except np.linalg.LinAlgError as exc:
                raise SolverFailure(f"{owner}: G^T Q G + R is not positive definite ({exc})") from exc
        else:
            self._solver = self._sweep(qp, lifted, Q, R, S)
            self.method_ = "riccati" if self._solver is not None else "banded"
            if self._solver is None:
                self._solver = BandedKKT(qp)
        if not self.constrained:
            self.backend_ = self.method_
        self.setup_time_ = time.perf_counter() - t0

    @staticmethod
    def _sweep(qp: QuadraticProgramme, lifted: LiftedSystem, Q: np.ndarray, R: np.ndarray,
               S: np.ndarray | None) -> RiccatiSweep | None:
        """The compiled Riccati sweep of the unconstrained trial (:class:`~workbench.riccati.RiccatiSweep`),
        or None for the banded KKT solve: on trials too short to be worth numba's import
        (:func:`~workbench._sim_kernels.worth_compiling`), without numba, and where the sweep does not
        apply (R only semidefinite, which the banded solve allows with Q > 0; a direct feedthrough D != 0
        with r >= 1)."""
        if not worth_compiling(lifted.N) or not riccati_compiled():
            return None
        try:
            return RiccatiSweep(qp, lifted, Q, R, S)
        except ArgumentError:
            return None

    def _backend(self, qp: QuadraticProgramme, nu: int) -> str:
        """The solver of the constrained programme: ``"RICCATI_IPM"``, ``"PIQP"`` or a cvxpy solver name (see
        ``solver``); ``"RICCATI_IPM"`` without numba is PIQP, with a notice."""
        if self.solver == "PIQP" and not piqp_available():
            raise ChoiceError(f"{type(self).__name__}.design: solver 'PIQP' needs the piqp package, which does not import")
        if self.solver == "RICCATI_IPM":
            from ..riccati_ipm import compiled as ipm_compiled

            if ipm_compiled():
                return "RICCATI_IPM"
            _jit.notice("NormOptimal: solver 'RICCATI_IPM'", "PIQP", "its kernels need numba")
            return "PIQP"
        if self.solver != "auto":
            return self.solver
        if self.solver_options is not None or qp.formulation != "sparse" or not all(stage_wise(f, nu) for f in qp.families):
            return "CLARABEL"
        if not piqp_available():
            _jit.notice("NormOptimal: the constrained update", "cvxpy + clarabel", "piqp is not installed")
            return "CLARABEL"
        return "PIQP"

    def _families(self, owner: str, N: int, nu: int, ny: int, ref: np.ndarray | None):
        """The constraint families as a function of the output map ``Y`` and input map ``E_u``."""
        specs = []
        bounds, rate_bounds, output_bounds = (_bounds(owner, n, v) for n, v in (
            ("bounds", self.bounds), ("rate_bounds", self.rate_bounds), ("output_bounds", self.output_bounds)))
        if bounds is not None:
            lo, hi = bounds.arrays(owner, "bounds", N, nu)
            specs.append(("input bounds", None, lo, hi, lambda u, e: u))
        if rate_bounds is not None:
            if N < 2:
                raise DimensionError(f"{owner}: rate_bounds need a trial of at least 2 samples")
            Dm = difference_matrix(N, nu)
            lo, hi = rate_bounds.arrays(owner, "rate_bounds", N - 1, nu)
            specs.append(("rate bounds", Dm, lo, hi, lambda u, e, Dm=Dm: Dm @ u))
        if self.inequalities is not None:
            F, g = self.inequalities
            F = sp.csr_matrix(F) if sp.issparse(F) else as_real_array(owner, "inequalities F", F, ndim=2)
            g = as_real_array(owner, "inequalities g", g, ndim=1)
            if F.shape[1] != N * nu or F.shape[0] != g.size:
                raise DimensionError(
                    f"{owner}: inequalities F must be (m, {N * nu}) with g of length m; got F {F.shape}, g {g.shape}"
                )
            specs.append(("linear inequalities", F, np.full(g.size, -np.inf), g, lambda u, e, F=F: F @ u))
        out_spec = None
        if output_bounds is not None:
            lo, hi = output_bounds.arrays(owner, "output_bounds", N, ny)
            out_spec = (lo, hi)

        def families(Y, Eu):
            fams = []
            for name, M, lo, hi, off in specs:
                A = Eu if M is None else M @ Eu
                fams.append(ConstraintFamily(name, A, lo, hi, off))
            if out_spec is not None:
                fams.append(ConstraintFamily("output bounds", Y, out_spec[0], out_spec[1], lambda u, e: ref - e))
            return fams

        return families

    # ------------------------------------------------------------------ update
    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray]) -> np.ndarray:
        """Solve the trial's programme; sets ``certificate_``, ``status_``, ``objective_``, times."""
        lifted = self.lifted_
        uv, ev = vec(u), vec(e)
        sol = self._solve(uv, ev)
        qp = self.programme_
        du = qp.input_of(sol.z)
        self.solution_ = sol
        self.status_ = sol.status
        self.solve_time_ = sol.wall_time
        self.solver_time_ = sol.solver_time
        self.predicted_error_ = unvec(ev - qp.output_map @ sol.z, lifted.ny)
        return u + unvec(du, lifted.nu)

    @property
    def certificate_(self) -> KKTCertificate:
        """KKT residuals and duality gap of the last solve (computed on first access)."""
        if not hasattr(self, "solution_"):
            raise NotDesignedError(f"{type(self).__name__}.certificate_: no update has been solved yet")
        return self.solution_.certificate

    @property
    def objective_(self) -> float:
        r"""Objective of the last solve, :math:`\|e_{k+1}\|_Q^2 + \|\Delta u\|_R^2 (+ \|u_{k+1}\|_S^2)`."""
        if not hasattr(self, "solution_"):
            raise NotDesignedError(f"{type(self).__name__}.objective_: no update has been solved yet")
        return self.solution_.objective

    def _solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        qp: QuadraticProgramme = self.programme_
        if self._cho is not None:
            t0 = time.perf_counter()
            z = sla.cho_solve(self._cho, -qp.linear(u, e), check_finite=False)
            wall = time.perf_counter() - t0
            return Solution(qp, u, e, z, None, {}, "optimal", wall, wall)
        assert self._solver is not None
        return self._solver.solve(u, e)

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        r"""``(L0, None)`` with :math:`L_0 = (G^T Q G + R)^{-1} G^T Q` (unconstrained, ``S = 0`` only)."""
        lifted = self._check_designed("lifted_matrices")
        if self.constrained:
            raise CapabilityError(f"{type(self).__name__}: a constrained update is not a linear law (no L0;"
                                  " tags().linear is False)")
        if self.S is not None:
            raise CapabilityError(
                f"{type(self).__name__}: with S the update is affine in u_k, u_(k+1) = (I - M S) u_k + L0 e_k;"
                " it has no (L0, L1) form"
            )
        if self._L0 is None:
            G = lifted.G
            Qb, Rb = self._weights
            QG = block_diagonal(Qb) @ G
            H = G.T @ QG + block_diagonal(Rb).toarray()
            self._L0 = sla.cho_solve(sla.cho_factor(H, lower=True), QG.T)
        return self._L0, None
