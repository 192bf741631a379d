r"""Convex programmes over the lifted trial, and the certificates of their solutions.

Every learning update of :mod:`workbench.operators.norm_optimal` and
:mod:`workbench.operators.inverse` is one quadratic programme in a decision vector :math:`z`,

.. math::

    \min_z \ \tfrac12 z^T P z + q(\theta)^T z + c(\theta)
    \quad \text{s.t.} \quad A_{eq} z = 0, \qquad
    l_f - o_f(\theta) \le A_f z \le h_f - o_f(\theta) \quad (f = 1..F),

whose data :math:`q`, :math:`o_f` depend affinely on the last trial :math:`\theta = (u_k, e_k)`
and whose matrices :math:`P, A_{eq}, A_f` do not. So the programme is built once, with
:math:`q` and the bounds as cvxpy ``Parameter`` objects (disciplined parametrised programming),
and each trial only sets their values and re-solves (Agrawal et al., 2019).

Two formulations of the same optimum (:func:`lifted_programme`):

* **dense lifted**: :math:`z = \Delta u` and the predicted output increment :math:`G z`, with
  the dense ``N ny x N nu`` lifted plant :math:`G` (Amann, Owens and Rogers' supervector form);
* **sparse state space**: :math:`z = (\Delta u, \Delta x(1..T))` with the dynamics
  :math:`\Delta x(t+1) = A \Delta x(t) + B \Delta u(t)` as sparse equality constraints, so the
  KKT system is banded in time and no ``N x N`` matrix is formed.

In cvxpy the sparse programme is posed in :math:`\hat z = z - z_0(\theta)`, with :math:`z_0` a minimiser of
the objective without the dynamics (:math:`P z_0 + q = 0`, found sample by sample:
``QuadraticProgramme.shift``): the objective :math:`\tfrac12 \hat z^T P \hat z` is then fixed and the trial's
data enter only the right-hand sides, :math:`A_{eq} \hat z = -A_{eq} z_0` and the shifted bounds, so no
residual variables are needed (``N nu + T nx`` variables, ``T nx`` equalities). The stage-wise programmes
also go to PIQP (:class:`~workbench.structured_qp.PIQPProgramme`), several times faster.

Without inequality constraints the optimum solves one linear KKT system; :class:`BandedKKT`
factors it once (LAPACK ``gbtrf`` on the time-ordered banded matrix) and solves it per trial in
:math:`O(N n^2)`. :func:`kkt_certificate` checks any solution from its primal and dual values
with our own arithmetic: the solver's word is not taken for optimality.

cvxpy's dual convention (checked in ``tests/optimality``): the Lagrangian is
:math:`f + \nu^T A_{eq} z + \lambda_h^T (A z - h) + \lambda_l^T (l - A z)` with
:math:`\lambda \ge 0`; for an infeasible problem clarabel returns a Farkas certificate in the
dual values, which :meth:`ConvexProgramme.solve` uses to name the conflicting constraints.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg.lapack as lapack
import scipy.sparse as sp

from ._validation import as_real_array
from .exceptions import (
    ArgumentError,
    ChoiceError,
    DimensionError,
    InaccurateSolutionWarning,
    InfeasibleError,
    NonFiniteError,
    OutOfRangeError,
    SolverFailure,
)

__all__ = [
    "BandedKKT", "Bounds", "Certificate", "ConstraintFamily", "ConvexProgramme", "InputBounds", "KKTCertificate",
    "ProgrammeChecks", "QuadraticProgramme", "SOCPCertificate", "Solution", "block_diagonal", "block_sqrt", "block_weights",
    "check_status", "kkt_certificate", "lifted_programme",
]

Matrix = np.ndarray | sp.spmatrix | sp.sparray


# ---------------------------------------------------------------------------- weights and bounds
def block_weights(owner: str, name: str, W, N: int, width: int, definite: bool) -> np.ndarray:
    r"""A weight of the lifted trial as ``N`` symmetric blocks, an ``(N, width, width)`` array.

    Accepted: a scalar (:math:`w I`), a ``(width,)`` diagonal per channel, a ``(width, width)``
    matrix for every sample, an ``(N, width)`` per-sample diagonal (an ``(N,)`` vector when
    ``width == 1``), or ``(N, width, width)`` blocks. ``definite`` requires positive definite
    blocks (positive semidefinite otherwise); the message names the first offending sample.
    """
    w = as_real_array(owner, name, W)
    if w.ndim == 0:
        blocks = np.broadcast_to(float(w) * np.eye(width), (N, width, width))
    elif w.ndim == 1 and w.shape == (width,):
        blocks = np.broadcast_to(np.diag(w), (N, width, width))
    elif w.ndim == 1 and width == 1 and w.shape == (N,):
        blocks = w.reshape(N, 1, 1)
    elif w.ndim == 2 and w.shape == (width, width) and N == width > 1:
        raise DimensionError(
            f"{owner}: {name} of shape ({width}, {width}) is ambiguous for N = {width} samples of {width} channels"
            f" (one matrix, or a per-sample diagonal?); pass ({N}, {width}, {width}) blocks"
        )
    elif w.ndim == 2 and w.shape == (width, width):
        blocks = np.broadcast_to(w, (N, width, width))
    elif w.ndim == 2 and w.shape == (N, width):
        blocks = np.einsum("ij,jk->ijk", w, np.eye(width))
    elif w.ndim == 3 and w.shape == (N, width, width):
        blocks = w
    else:
        raise DimensionError(
            f"{owner}: {name} must be a scalar, ({width},), ({width}, {width}), ({N}, {width}) or"
            f" ({N}, {width}, {width}) for {N} samples of {width} channel(s); got shape {w.shape}"
        )
    if not np.allclose(blocks, blocks.transpose(0, 2, 1), rtol=1e-12, atol=0.0):
        raise DimensionError(f"{owner}: {name} must be symmetric")
    unique = blocks[:1] if blocks.strides[0] == 0 else blocks
    eig = np.linalg.eigvalsh(unique)
    scale = max(float(np.abs(eig).max()), np.finfo(float).tiny)
    bad = eig.min(axis=1) <= 0.0 if definite else eig.min(axis=1) < -1e-12 * scale
    if np.any(bad):
        i = int(np.argmax(bad))
        kind = "positive definite" if definite else "positive semidefinite"
        raise OutOfRangeError(
            f"{owner}: {name} must be {kind}; the block of sample {i} has eigenvalue {eig[i].min():.3g}"
        )
    return np.ascontiguousarray(blocks, dtype=float)


def block_sqrt(blocks: np.ndarray) -> np.ndarray:
    """Symmetric square roots of ``(N, w, w)`` positive semidefinite blocks (by ``eigh``)."""
    unique = blocks[:1] if blocks.strides[0] == 0 else blocks
    lam, V = np.linalg.eigh(unique)
    root = np.einsum("nij,nj,nkj->nik", V, np.sqrt(np.clip(lam, 0.0, None)), V)
    return np.broadcast_to(root, blocks.shape) if unique.shape[0] == 1 else root


def block_diagonal(blocks: np.ndarray) -> sp.csr_matrix:
    """The sparse block-diagonal matrix of ``(N, p, q)`` blocks (sample-major lifted ordering)."""
    N, p, q = blocks.shape
    bsr = sp.bsr_matrix((blocks, np.arange(N), np.arange(N + 1)), shape=(N * p, N * q))
    return bsr.tocsr()


@dataclass(frozen=True)
class Bounds:
    """Elementwise bounds ``lower <= v <= upper`` on a trial signal.

    ``lower`` and ``upper`` are scalars, per-channel ``(width,)`` or per-sample ``(n, width)``
    arrays (``n = N`` for inputs and outputs, ``N - 1`` for rate bounds); ``-inf`` / ``inf`` (or
    None) leave that side free. Used for input bounds (``InputBounds``), slew-rate bounds on
    ``u(i+1) - u(i)`` and output bounds.
    """

    lower: object = None
    upper: object = None

    def arrays(self, owner: str, name: str, n: int, width: int) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` as ``(n * width,)`` lifted vectors; checks ``lower <= upper``."""
        out = []
        for side, v, free in (("lower", self.lower, -np.inf), ("upper", self.upper, np.inf)):
            if v is None:
                out.append(np.full(n * width, free))
                continue
            a = np.asarray(v, dtype=float)
            if np.isnan(a).any():
                raise NonFiniteError(f"{owner}: {name}.{side} holds NaN")
            if a.ndim == 0 or a.shape == (width,):
                a = np.broadcast_to(a, (n, width))
            elif a.shape == (n,) and width == 1:
                a = a.reshape(n, 1)
            elif a.shape != (n, width):
                raise DimensionError(
                    f"{owner}: {name}.{side} must be a scalar, ({width},) or ({n}, {width}); got shape {a.shape}"
                )
            out.append(np.ascontiguousarray(a, dtype=float).reshape(-1))
        lo, hi = out
        for side, v, bad in (("lower", lo, np.inf), ("upper", hi, -np.inf)):
            if np.any(v == bad):
                i = int(np.argmax(v == bad))
                raise InfeasibleError(f"{owner}: {name}.{side} is {bad} at sample {i // width}, channel {i % width}:"
                                      " no value satisfies it")
        if np.any(lo > hi):
            i = int(np.argmax(lo > hi))
            raise InfeasibleError(
                f"{owner}: {name} are infeasible: lower {lo[i]:.6g} > upper {hi[i]:.6g} at sample {i // width},"
                f" channel {i % width}"
            )
        return lo, hi


#: The bounds of the input ``u_{k+1}`` (DESIGN.md's name).
InputBounds = Bounds


# ---------------------------------------------------------------------------- the programme data
@dataclass(frozen=True)
class ConstraintFamily:
    r"""Rows :math:`l \le A z + o(\theta) \le h` of one kind (e.g. "input bounds").

    Only rows with a finite side enter the programme; ``offset(u_k, e_k)`` gives :math:`o`.
    ``equality=True`` (with ``lower == upper``, finite) poses the rows as equalities :math:`A z + o = l`
    (e.g. the targets of point-to-point ILC): cvxpy's ``==`` and PIQP's :math:`A x = b`, not two opposite
    inequalities, which leave an interior point no strictly feasible interior. Their multiplier :math:`\nu`
    (Lagrangian :math:`\nu^T (A z + o - l)`) is reported split, :math:`\lambda_h = \max(\nu, 0)`,
    :math:`\lambda_l = \max(-\nu, 0)`, so :func:`kkt_certificate` checks it like any two-sided row.
    """

    name: str
    A: Matrix
    lower: np.ndarray
    upper: np.ndarray
    offset: Callable[[np.ndarray, np.ndarray], np.ndarray]
    equality: bool = False

    def __post_init__(self) -> None:
        # the solvers pose equality rows from ``lower`` alone: both sides must say the same, on every row
        if not self.equality:
            return
        lo, hi = np.asarray(self.lower, dtype=float), np.asarray(self.upper, dtype=float)
        if lo.shape != hi.shape:
            raise DimensionError(f"ConstraintFamily {self.name!r}: equality rows need lower and upper of one shape;"
                                 f" got {lo.shape} and {hi.shape}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise NonFiniteError(f"ConstraintFamily {self.name!r}: equality rows need finite sides on every row")
        if not np.array_equal(lo, hi):
            i = int(np.argmax(lo.ravel() != hi.ravel()))
            raise ArgumentError(f"ConstraintFamily {self.name!r}: equality rows need lower == upper on every row;"
                                f" row {i} has {lo.ravel()[i]:.6g} and {hi.ravel()[i]:.6g}")


@dataclass(frozen=True, eq=False)
class QuadraticProgramme:
    r"""The data of one trial's programme in least-squares form; lifted vectors ``u``, ``e``.

    .. math:: \min_z \|M z - m(u_k, e_k)\|^2 = \tfrac12 z^T P z + q^T z + c,
              \quad P = 2 M^T M,\ q = -2 M^T m,\ c = m^T m,

    subject to :math:`A_{eq} z = 0` and the constraint families. ``target(u, e)`` is :math:`m`;
    ``input_of(z)`` extracts :math:`\Delta u`; ``output_map`` maps ``z`` to :math:`\Delta y`.
    """

    formulation: str
    M: Matrix
    target: Callable[[np.ndarray, np.ndarray], np.ndarray]
    n_input: int
    output_map: Matrix
    A_eq: sp.csc_matrix | sp.csr_matrix | None
    families: tuple[ConstraintFamily, ...]
    #: time index of every decision variable and equality row, for the banded ordering
    z_time: np.ndarray = field(repr=False)
    eq_time: np.ndarray | None = field(default=None, repr=False)
    #: rows of ``M`` where the target ``m`` can be nonzero (None: all); the others have ``m = 0`` for every trial
    target_rows: np.ndarray | None = field(default=None, repr=False)
    #: ``shift(u, e)``: a point :math:`z_0` with :math:`P z_0 + q = 0` (a minimiser without the equalities), or None
    shift: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = field(default=None, repr=False)
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of decision variables."""
        return self.M.shape[1]

    @property
    def P(self) -> Matrix:
        """The Hessian :math:`2 M^T M` (computed once)."""
        if "P" not in self._cache:
            M = self.M
            self._cache["P"] = sp.csc_matrix(2.0 * (M.T @ M)) if sp.issparse(M) else 2.0 * (M.T @ M)
        return self._cache["P"]

    def linear(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The linear term :math:`q = -2 M^T m`."""
        return -2.0 * (self.M.T @ self.target(u, e))

    def constant(self, u: np.ndarray, e: np.ndarray) -> float:
        """The constant :math:`c = m^T m`."""
        m = self.target(u, e)
        return float(m @ m)

    def input_of(self, z: np.ndarray) -> np.ndarray:
        """The input increment :math:`\\Delta u` (a lifted vector) inside ``z``."""
        return z[: self.n_input]

    def objective(self, z: np.ndarray, u: np.ndarray, e: np.ndarray) -> float:
        """Value of the objective at ``z``, constant included."""
        r = self.M @ z - self.target(u, e)
        return float(r @ r)


def lifted_programme(
    lifted,
    Q: np.ndarray,
    R: np.ndarray,
    S: np.ndarray | None,
    formulation: str,
    families: Callable[[Matrix, Matrix], list[ConstraintFamily]],
    time_varying: tuple[np.ndarray, np.ndarray] | None = None,
) -> QuadraticProgramme:
    r"""The norm-optimal programme of one trial (Amann, Owens and Rogers, 1996):

    .. math::

        \min_{\Delta u}\ \|e_k - \Delta y\|_Q^2 + \|\Delta u\|_R^2 + \|u_k + \Delta u\|_S^2,
        \qquad \Delta y = G \Delta u,

    with ``Q``, ``R``, ``S`` as ``(N, w, w)`` blocks, in least-squares form with
    :math:`M = (Q^{1/2} Y;\ R^{1/2} E_u;\ S^{1/2} E_u)` and
    :math:`m = (Q^{1/2} e_k;\ 0;\ -S^{1/2} u_k)`. ``formulation`` is ``"dense"`` (``z = du``,
    :math:`Y = G`) or ``"sparse"`` (``z = (du, dx)``, the dynamics as equalities, ``Y`` the
    sparse output map). ``families(Y, E_u)`` returns the constraint families.

    ``time_varying = (A_t, B_t)``, arrays ``(T, nx, nx)`` and ``(T, nx, nu)`` with
    ``T = N + r - 1``, replaces the plant's ``A, B`` by a linear time-varying model
    :math:`\Delta x(t+1) = A_t \Delta x(t) + B_t \Delta u(t)` (a nonlinear plant linearised along
    a trajectory; sparse formulation only). ``C, D``, ``N`` and ``r`` come from ``lifted``.
    """
    plant = lifted.plant
    N, r, nu, ny, nx = lifted.N, lifted.r, plant.nu, plant.ny, plant.nx
    if time_varying is not None and formulation != "sparse":
        raise ArgumentError(
            f"lifted_programme: time_varying needs formulation 'sparse' (a time-varying model has no dense G here);"
            f" got {formulation!r}"
        )
    if formulation == "dense":
        Y: Matrix = lifted.G
        Eu: Matrix = sp.identity(N * nu, format="csr")
        A_eq = None
        z_time = np.repeat(np.arange(N), nu)
        eq_time = None
    elif formulation == "sparse":
        # states dx(1..T); dx(0) = 0 and du(t) = 0 for t >= N; output sample i is time i + r
        T = max(N + r - 1, 0)
        n = N * nu + T * nx

        def xcol(t) -> np.ndarray:
            return N * nu + (np.asarray(t) - 1) * nx

        def coo(blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]], shape) -> sp.csr_matrix:
            """Sparse matrix from (row block starts, column block starts, block) triples."""
            rows, cols, vals = [], [], []
            for r0, c0, block in blocks:
                p, q = block.shape[-2:]  # one block for every row start, or one per row start
                ii, jj = np.meshgrid(np.arange(p), np.arange(q), indexing="ij")
                rows.append((r0[:, None, None] + ii).ravel())
                cols.append((c0[:, None, None] + jj).ravel())
                vals.append(np.broadcast_to(block, (r0.size, p, q)).ravel())
            mat = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape)
            mat.sum_duplicates()
            return mat

        # dynamics row block t (t = 0..T-1): dx(t+1) - A dx(t) - B du(t) = 0
        t = np.arange(T)
        tA, tB = t[t >= 1], t[t < N]
        if time_varying is None:
            A_blocks, B_blocks = -plant.A, -plant.B
        else:
            A_t, B_t = (np.asarray(m, dtype=float) for m in time_varying)
            if A_t.shape != (T, nx, nx) or B_t.shape[1:] != (nx, nu) or B_t.shape[0] < tB.size:
                raise DimensionError(
                    f"lifted_programme: time_varying needs A_t ({T}, {nx}, {nx}) and B_t (>= {tB.size}, {nx}, {nu});"
                    f" got {A_t.shape} and {B_t.shape}"
                )
            A_blocks, B_blocks = -A_t[tA], -B_t[tB]
        # compressed by column: the layout PIQP takes (one copy of the dynamics at long trials, not two)
        A_eq = coo([(t * nx, xcol(t + 1), np.eye(nx)), (tA * nx, xcol(tA), A_blocks), (tB * nx, tB * nu, B_blocks)],
                   (T * nx, n)).tocsc()
        # output increment dy(i) = C dx(i + r) + D du(i + r)
        i = np.arange(N)
        ix = i[i + r >= 1]
        out_blocks = [(ix * ny, xcol(ix + r), plant.C)]
        if np.any(plant.D):
            out_blocks.append((i * ny, i * nu, plant.D))
        Y = coo(out_blocks, (N * ny, n))
        Eu = sp.eye(N * nu, n, format="csr")
        z_time = np.concatenate([np.repeat(np.arange(N), nu), np.repeat(np.arange(1, T + 1), nx)])
        eq_time = np.repeat(np.arange(T), nx)
    else:
        raise ChoiceError(f"lifted_programme: formulation must be 'dense' or 'sparse'; got {formulation!r}")

    Qh = block_diagonal(block_sqrt(Q))
    Rh = block_diagonal(block_sqrt(R))
    Sh = None if S is None else block_diagonal(block_sqrt(S))
    parts = [Qh @ Y, Rh @ Eu] + ([] if Sh is None else [Sh @ Eu])
    M: Matrix = np.vstack([np.asarray(p.todense()) if sp.issparse(p) else p for p in parts]) \
        if formulation == "dense" else sp.vstack(parts, format="csr")
    zeros_r = np.zeros(N * nu)

    def target(u: np.ndarray, e: np.ndarray) -> np.ndarray:
        m = [Qh @ e, zeros_r]
        if Sh is not None:
            m.append(-(Sh @ u))
        return np.concatenate(m)

    shift = None
    if formulation == "sparse":
        shift = _stage_shift(block_sqrt(Q), block_sqrt(R), None if S is None else block_sqrt(S), plant.C, plant.D,
                             r, N * nu, n, xcol)
    return QuadraticProgramme(
        formulation=formulation, M=M, target=target, n_input=N * nu, output_map=Y, A_eq=A_eq,
        families=tuple(families(Y, Eu)), z_time=z_time, eq_time=eq_time,
        target_rows=np.concatenate([np.arange(N * ny)] + ([] if Sh is None else [N * ny + N * nu + np.arange(N * nu)])),
        shift=shift,
    )


def _stage_shift(Qh: np.ndarray, Rh: np.ndarray, Sh: np.ndarray | None, C: np.ndarray, D: np.ndarray, r: int,
                 n_input: int, n: int, xcol: Callable) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    r"""The map :math:`(u_k, e_k) \mapsto z_0` to a minimiser of :math:`\|M z - m\|^2` without the dynamics
    (so :math:`P z_0 + q = 0`) of the sparse formulation.

    Without :math:`A_{eq}` the least squares separate by output sample :math:`i`: the rows
    :math:`Q_i^{1/2}(C \Delta x(i + r) + D \Delta u(i))`, :math:`R_i^{1/2} \Delta u(i)`, :math:`S_i^{1/2} \Delta u(i)`
    with targets :math:`Q_i^{1/2} e_i, 0, -S_i^{1/2} u_i` involve only :math:`v_i = (\Delta u(i), \Delta x(i + r))`,
    and :math:`v_i = B_i^+ t_i` (Moore-Penrose, the minimum-norm least-squares solution, whose gradient is zero
    even where :math:`B_i` is rank deficient). States of no output sample (times ``1..r-1``) stay 0.
    """
    N, ny, _ = Qh.shape
    nu, nx = Rh.shape[1], C.shape[1]
    blocks = [Qh, Rh] + ([] if Sh is None else [Sh])
    same = all(b.strides[0] == 0 for b in blocks) and r >= 1  # one block for every sample
    m = 1 if same else N
    rows = ny + nu + (0 if Sh is None else nu)
    Bm = np.zeros((m, rows, nu + nx))
    Bm[:, :ny, :nu] = Qh[:m] @ D
    Bm[:, :ny, nu:] = Qh[:m] @ C
    Bm[:, ny:ny + nu, :nu] = Rh[:m]
    if Sh is not None:
        Bm[:, ny + nu:, :nu] = Sh[:m]
    if r == 0:
        Bm[0, :, nu:] = 0.0  # output 0 is at time 0, where dx(0) = 0 is no variable
    K = np.linalg.pinv(Bm)
    KQ = K[:, :, :ny] @ Qh[:m]  # v_i = KQ_i e_i + KS_i u_i
    KS = None if Sh is None else -(K[:, :, ny + nu:] @ Sh[:m])
    i = np.arange(N)
    has_x = i + r >= 1
    xpos = (xcol(i[has_x] + r)[:, None] + np.arange(nx)).ravel()

    def shift(u: np.ndarray, e: np.ndarray) -> np.ndarray:
        E = e.reshape(N, ny)
        v = np.einsum("nij,nj->ni", KQ, E) if not same else E @ KQ[0].T
        if KS is not None:
            U = u.reshape(N, nu)
            v = v + (np.einsum("nij,nj->ni", KS, U) if not same else U @ KS[0].T)
        z0 = np.zeros(n)
        z0[:n_input] = v[:, :nu].ravel()
        z0[xpos] = v[has_x, nu:].ravel()
        return z0

    return shift


# ---------------------------------------------------------------------------- certificates
#: The residual fields every certificate has (one vocabulary for the QPs and the SOCPs).
RESIDUALS = ("stationarity", "primal_feasibility", "dual_feasibility", "complementarity", "duality_gap")


@dataclass(frozen=True)
class Certificate:
    r"""Our own check of the Karush-Kuhn-Tucker conditions of a convex programme at a solver's answer.

    The solver's word is not taken for optimality: each field is a scaled residual, 0 at an exact
    primal-dual optimum (Boyd and Vandenberghe, *Convex Optimization*, section 5.5.3), computed from the
    primal and dual values with our own arithmetic. The same names for every programme:

    Attributes
    ----------
    stationarity : float
        The gradient of the Lagrangian in the primal variables.
    primal_feasibility : float
        The largest violation of a constraint (equality, bound or cone).
    dual_feasibility : float
        The largest violation of the dual cone (a negative multiplier, a dual outside its cone).
    complementarity : float
        The complementary slackness :math:`|\lambda_i s_i|` (or :math:`|z_i^T s_i|` for cones).
    duality_gap : float
        Primal minus dual objective, relative.
    objective, dual_objective : float
        The primal and dual objectives at the point checked.
    """

    stationarity: float
    primal_feasibility: float
    dual_feasibility: float
    complementarity: float
    duality_gap: float
    objective: float
    dual_objective: float

    @property
    def max_residual(self) -> float:
        """The largest of the five scaled residuals (:data:`RESIDUALS`)."""
        return max(getattr(self, name) for name in RESIDUALS)

    def as_dict(self) -> dict[str, object]:
        """For ``numbers.json``: the residuals, ``max_residual`` and the objectives."""
        out: dict[str, object] = {name: getattr(self, name) for name in RESIDUALS}
        out.update(max_residual=self.max_residual, objective=self.objective, dual_objective=self.dual_objective)
        return out


@dataclass(frozen=True)
class KKTCertificate(Certificate):
    r"""The :class:`Certificate` of a quadratic programme (:func:`kkt_certificate`), each residual scaled by
    the size of the data it involves.

    stationarity
        :math:`\|P z + q + A_{eq}^T \nu + \sum_f A_f^T (\lambda_{h,f} - \lambda_{l,f})\|_\infty`
    primal_feasibility
        the largest violation of an equality or a bound, each row scaled by its own size
    dual_feasibility
        the most negative multiplier of an inequality (:math:`\lambda \ge 0`), or the largest
        multiplier on a side without a bound
    complementarity
        :math:`\max_i |\lambda_i\, s_i|` over inequality rows with slack :math:`s_i`
    duality_gap
        :math:`|f(z) - g(\nu, \lambda)| / \max(1, |f|, |g|)`, with the QP dual
        :math:`g = -\tfrac12 z^T P z - \sum_f (h_f^T \lambda_{h,f} - l_f^T \lambda_{l,f}) + c`
    active
        Rows at a bound, per constraint family.
    """

    active: dict[str, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        """For ``numbers.json``."""
        out = super().as_dict()
        out["active"] = dict(self.active)
        return out


@dataclass(frozen=True)
class SOCPCertificate(Certificate):
    r"""The :class:`Certificate` of a second-order cone programme :math:`\min c^T y` s.t.
    :math:`s_i = M_i y + q_i \in K_i` (the grid cones of :func:`~workbench.operators.optimal_filter.optimal_fir`),
    with Lagrangian :math:`c^T y - \sum_i z_i^T s_i` and :math:`z_i \in K_i` (cvxpy's sign for ``cp.SOC``).

    stationarity
        the largest of ``stationarity_parts``: :math:`|(c - \sum_i M_i^T z_i)_j|` over the larger of 1 and
        the sum of the absolute values of its terms, per group of variables
    primal_feasibility
        :math:`\max_i (\|s_{i,1}\| - s_{i,0})^+` over :math:`\max(1, \max |s|)`
    dual_feasibility
        :math:`\max_i (\|z_{i,1}\| - z_{i,0})^+` over :math:`\max(1, \max |z|)`
    complementarity
        :math:`\sum_i |z_i^T s_i|` over :math:`\max(1, |c^T y|)`
    duality_gap
        :math:`|c^T y + \sum_i z_i^T q_i|` over :math:`\max(1, |c^T y|)`
    stationarity_parts
        The stationarity of each group of variables, e.g. ``{"t": ..., "taps": ..., "slack": ...}``.
    """

    stationarity_parts: dict[str, float] = field(default_factory=dict)

    # the names of the former SOCP certificate of operators/optimal_filter.py
    @property
    def stationarity_t(self) -> float:
        """``stationarity_parts["t"]`` (the epigraph variable)."""
        return self.stationarity_parts.get("t", 0.0)

    @property
    def stationarity_taps(self) -> float:
        """``stationarity_parts["taps"]``."""
        return self.stationarity_parts.get("taps", 0.0)

    @property
    def stationarity_slack(self) -> float:
        """``stationarity_parts["slack"]`` (0 without slacks)."""
        return self.stationarity_parts.get("slack", 0.0)

    @property
    def complementary_slackness(self) -> float:
        """The former name of :attr:`complementarity`."""
        return self.complementarity

    def as_dict(self) -> dict[str, object]:
        """For ``numbers.json``."""
        out = super().as_dict()
        out["stationarity_parts"] = dict(self.stationarity_parts)
        return out


def _inf(v) -> float:
    v = np.asarray(v)
    return float(np.abs(v).max()) if v.size else 0.0


def kkt_certificate(
    qp: QuadraticProgramme,
    u: np.ndarray,
    e: np.ndarray,
    z: np.ndarray,
    nu: np.ndarray | None,
    multipliers: dict[str, tuple[np.ndarray, np.ndarray]],
    active_tol: float = 1e-7,
) -> KKTCertificate:
    """The :class:`KKTCertificate` of ``z`` with equality multipliers ``nu`` and, per family,
    ``(lambda_lower, lambda_upper)`` over its rows (zeros for a free side)."""
    q = qp.linear(u, e)
    Pz = qp.P @ z
    grad_terms = [Pz, q]
    primal = 0.0
    if qp.A_eq is not None and qp.A_eq.shape[0]:
        nu = np.zeros(qp.A_eq.shape[0]) if nu is None else nu
        grad_terms.append(qp.A_eq.T @ nu)
        primal = _inf(qp.A_eq @ z) / max(1.0, _inf(z))
    dual_feas = comp = 0.0
    dual_bound_term = 0.0
    active: dict[str, int] = {}
    for fam in qp.families:
        lam_l, lam_h = multipliers[fam.name]
        o = fam.offset(u, e)
        Az = fam.A @ z
        grad_terms.append(fam.A.T @ (lam_h - lam_l))
        lo, hi = fam.lower - o, fam.upper - o
        fin_l, fin_h = np.isfinite(lo), np.isfinite(hi)
        # row by row: one large bound must not hide a violation of a tight one
        row_scale = np.maximum.reduce([np.ones_like(Az), np.abs(Az), np.where(fin_l, np.abs(lo), 0.0),
                                       np.where(fin_h, np.abs(hi), 0.0)])
        viol = np.maximum(0.0, np.maximum(np.where(fin_h, Az - hi, 0.0), np.where(fin_l, lo - Az, 0.0)))
        primal = max(primal, _inf(viol / row_scale))
        lam_scale = max(1.0, _inf(lam_l), _inf(lam_h))
        # lambda >= 0, and zero on a side without a bound (it would be a force from nowhere)
        bad = np.concatenate([np.maximum(0.0, -lam_l), np.maximum(0.0, -lam_h),
                              np.abs(np.where(fin_l, 0.0, lam_l)), np.abs(np.where(fin_h, 0.0, lam_h))])
        dual_feas = max(dual_feas, _inf(bad) / lam_scale)
        s_h = np.where(fin_h, hi - Az, 0.0)
        s_l = np.where(fin_l, Az - lo, 0.0)
        comp = max(comp, _inf(lam_h * s_h), _inf(lam_l * s_l))
        dual_bound_term += float(np.where(fin_h, hi, 0.0) @ lam_h - np.where(fin_l, lo, 0.0) @ lam_l)
        at_h = fin_h & (np.abs(hi - Az) <= active_tol * row_scale)
        at_l = fin_l & (np.abs(Az - lo) <= active_tol * row_scale)
        active[fam.name] = int(np.sum(at_h | at_l))  # an equality row (lo == hi) counts once
    grad = np.sum(grad_terms, axis=0)
    stationarity = _inf(grad) / max(1.0, *(_inf(g) for g in grad_terms))
    c = qp.constant(u, e)
    f = float(0.5 * z @ Pz + q @ z + c)
    g = float(-0.5 * z @ Pz - dual_bound_term + c)
    gap = abs(f - g) / max(1.0, abs(f), abs(g))
    comp = comp / max(1.0, abs(f))
    return KKTCertificate(
        stationarity=stationarity, primal_feasibility=primal, dual_feasibility=dual_feas,
        complementarity=comp, duality_gap=gap, objective=f, dual_objective=g, active=active,
    )


# ---------------------------------------------------------------------------- solving
@dataclass(frozen=True, eq=False)
class Solution:
    """One solve: the decision vector, the multipliers, the status and the times (s).

    The :class:`KKTCertificate` is computed on first access to ``certificate`` (it costs about a
    third of a banded solve, so the fast path does not pay for it unless asked).
    """

    qp: QuadraticProgramme = field(repr=False)
    u: np.ndarray = field(repr=False)
    e: np.ndarray = field(repr=False)
    z: np.ndarray
    nu: np.ndarray | None
    multipliers: dict[str, tuple[np.ndarray, np.ndarray]] = field(repr=False)
    status: str
    wall_time: float
    solver_time: float | None

    @cached_property
    def certificate(self) -> KKTCertificate:
        """Our own KKT check of this solution (see :func:`kkt_certificate`)."""
        return kkt_certificate(self.qp, self.u, self.e, self.z, self.nu, self.multipliers)

    @property
    def objective(self) -> float:
        """The objective at the solution, constant included."""
        return self.qp.objective(self.z, self.u, self.e)


class STATUS:
    """cvxpy's status names (``cvxpy.settings``, checked in ``tests/optimality/test_structured_qp.py``), the
    vocabulary of every solve's status here."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    INFEASIBLE_INACCURATE = "infeasible_inaccurate"
    INFEASIBLE_OR_UNBOUNDED = "infeasible_or_unbounded"


_STATUS_HINTS = {
    "user_limit": ": its iteration or time limit was reached (raise solver_options max_iter / time_limit)",
    "unbounded": ": the objective is unbounded below (a weight that is not positive semidefinite?)",
    "unbounded_inaccurate": ": the objective looks unbounded below (check the weights)",
}


def check_status(owner: str, status: str | None, solver: str, what: str = "programme",
                 certificate: Certificate | None = None,
                 infeasible: Callable[[str], str] | None = None, stacklevel: int = 3) -> None:
    """The one handling of a cvxpy status for every programme of the workbench.

    ``cvxpy.settings.OPTIMAL`` passes; ``OPTIMAL_INACCURATE`` warns
    (:class:`~workbench.exceptions.InaccurateSolutionWarning`, with our certificate's largest residual when
    given); an infeasible status (``cvxpy.settings.INF_OR_UNB`` minus the unbounded ones) raises
    :class:`~workbench.exceptions.InfeasibleError` (the message from ``infeasible(status)`` when given);
    anything else, ``user_limit`` and the unbounded statuses included (solution present or not), raises
    :class:`~workbench.exceptions.SolverFailure` naming the status.
    """
    cps = STATUS  # cvxpy's status names, without importing cvxpy (PIQP's path does not need it)
    if status == cps.OPTIMAL:
        return
    if status == cps.OPTIMAL_INACCURATE:
        kkt = "" if certificate is None else f" (our KKT check: largest residual {certificate.max_residual:.2g})"
        warnings.warn(f"{owner}: solver {solver} returned status {status!r} on the {what}{kkt}; see its certificate",
                      InaccurateSolutionWarning, stacklevel=stacklevel)
        return
    if status in (cps.INFEASIBLE, cps.INFEASIBLE_INACCURATE, cps.INFEASIBLE_OR_UNBOUNDED) and infeasible is not None:
        raise InfeasibleError(infeasible(status))
    if status in (cps.INFEASIBLE, cps.INFEASIBLE_INACCURATE):
        raise InfeasibleError(f"{owner}: solver {solver} returned status {status!r} on the {what}")
    hint = _STATUS_HINTS.get(str(status), "")
    raise SolverFailure(f"{owner}: solver {solver} returned status {status!r} on the {what} (wanted"
                        f" {cps.OPTIMAL!r}){hint}")


class ProgrammeChecks:
    """What every solver of a :class:`QuadraticProgramme` shares: the scale of a solve's data and the check
    of a claimed infeasibility against two candidate points. A subclass sets ``qp``, ``solver`` (its name),
    ``scale_`` (at each solve) and ``_infeasibility_message(status)``."""

    qp: QuadraticProgramme
    solver: str
    scale_: float

    @staticmethod
    def scale_of(m: np.ndarray, sides) -> float:
        r"""The scale :math:`\sigma` of one solve: :math:`\|m\|_\infty`, else the largest finite constraint
        side (``m = 0``), else 1; a power of 2, so that dividing by it is exact."""
        big = float(np.max(np.abs(m))) if m.size else 0.0
        if not (big > 0 and np.isfinite(big)):
            vals = [np.abs(v[np.isfinite(v)]) for _, lo, _, hi in sides for v in (lo, hi) if v is not None]
            vals = [v for v in vals if v.size]
            big = max((float(v.max()) for v in vals), default=0.0)
        if not (big > 0 and np.isfinite(big)):
            return 1.0
        return float(2.0 ** np.round(np.log2(big)))

    def feasible_point(self, u: np.ndarray, e: np.ndarray, rtol: float = 1e-9) -> str | None:
        r"""Which of two candidate inputs meets every constraint of the programme at ``(u_k, e_k)``, if any.

        ``"the previous input"`` (:math:`\Delta u = 0`, so :math:`z = 0`: the dynamics of the increment are
        homogeneous) or ``"u = 0"`` (:math:`\Delta u = -u_k`, the states of the sparse formulation from
        :math:`A_{eq} z = 0`); None when neither does. A constraint counts as met within ``rtol`` times the
        size of its sides. Used to refuse a solver's claim of infeasibility that a point disproves.
        """
        qp = self.qp
        n_in = qp.n_input
        cands = [("the previous input", np.zeros(qp.n))]
        du = -np.asarray(u, dtype=float)
        if qp.A_eq is None or not qp.A_eq.shape[0]:
            cands.append(("u = 0", np.concatenate([du, np.zeros(qp.n - n_in)])))
        else:
            import scipy.sparse.linalg as spla

            A_eq = sp.csc_matrix(qp.A_eq)
            Au, Ax = A_eq[:, :n_in], A_eq[:, n_in:]
            if Ax.shape[0] == Ax.shape[1]:
                x = spla.spsolve(sp.csc_matrix(Ax), -(Au @ du))
                cands.append(("u = 0", np.concatenate([du, np.atleast_1d(x)])))
        for name, z in cands:
            ok = np.all(np.isfinite(z))
            for fam in qp.families:
                if not ok:
                    break
                o = fam.offset(u, e)
                v = fam.A @ z + o
                size = np.maximum(1.0, np.maximum(np.abs(np.where(np.isfinite(fam.lower), fam.lower, 0)),
                                                  np.abs(np.where(np.isfinite(fam.upper), fam.upper, 0))))
                tol = rtol * size
                ok = bool(np.all(v >= fam.lower - tol) and np.all(v <= fam.upper + tol))
            if ok:
                return name
        return None

    def _checked_infeasibility(self, status: str, u: np.ndarray, e: np.ndarray) -> str:
        """The message of a certified infeasibility; ``SolverFailure`` when a feasible point disproves it."""
        point = self.feasible_point(u, e)
        if point is not None:
            raise SolverFailure(
                f"{self.solver}: the {self.qp.formulation} programme was reported {status} (on data scaled by"
                f" {self.scale_:.3g}), but {point} meets every constraint: the claim is a numerical failure,"
                " not an infeasibility (rescale the weights or bounds, or try another solver)"
            )
        return self._infeasibility_message(status)

    def _infeasibility_message(self, status: str) -> str:  # pragma: no cover - each solver names its own
        raise NotImplementedError


class ConvexProgramme(ProgrammeChecks):
    """A :class:`QuadraticProgramme` posed once in cvxpy (DPP) and re-solved per trial.

    Parameters
    ----------
    qp : QuadraticProgramme
    solver : str
        A cvxpy solver name (default ``"CLARABEL"``).
    solver_options : dict, optional
        Passed to ``Problem.solve``.
    """

    def __init__(self, qp: QuadraticProgramme, solver: str = "CLARABEL", solver_options: dict | None = None) -> None:
        import cvxpy as cp

        if solver not in cp.installed_solvers():
            raise SolverFailure(f"ConvexProgramme: solver {solver!r} is not installed; have {cp.installed_solvers()}")
        self.qp = qp
        self.solver = solver
        self.solver_options = dict(solver_options or {})
        t0 = time.perf_counter()
        # the solver's variable is z / sigma, sigma the scale of each solve's data (see solve); clarabel
        # equilibrates the rows and columns of the matrices itself
        z = cp.Variable(qp.n, name="z")
        has_eq = qp.A_eq is not None and qp.A_eq.shape[0] > 0
        self._eq = self._b = self._m = None
        self.shifted = qp.shift is not None and has_eq
        if self.shifted:
            # z = z_hat + z_0(theta) with P z_0 + q = 0 (QuadraticProgramme.shift): the objective is the fixed
            # 1/2 z_hat' P z_hat, the trial's data enter the equalities A_eq z_hat = -A_eq z_0 and the bounds'
            # sides only; no residual variables (N nu + T nx variables and T nx equalities)
            objective = 0.5 * cp.quad_form(z, cp.psd_wrap(qp.P))
            self._b = cp.Parameter(qp.A_eq.shape[0], name="b")
            self._eq = qp.A_eq @ z == self._b
            cons = [self._eq]
        else:
            # ||M z - m||^2 with a residual variable only where the target m can be nonzero (the Q and S rows;
            # the R rows have m = 0 and enter as the fixed quadratic z' M_R^T M_R z)
            rows = np.arange(qp.M.shape[0]) if qp.target_rows is None else np.asarray(qp.target_rows)
            rest = np.setdiff1d(np.arange(qp.M.shape[0]), rows)
            self._target_rows = rows
            w = cp.Variable(rows.size, name="residual")
            self._m = cp.Parameter(rows.size, name="m")
            objective = cp.sum_squares(w)
            if rest.size:
                M_rest = qp.M[rest]
                P_rest = sp.csc_matrix(M_rest.T @ M_rest) if sp.issparse(M_rest) else M_rest.T @ M_rest
                objective = objective + cp.quad_form(z, cp.psd_wrap(P_rest))
            cons = [qp.M[rows] @ z - w == self._m]
            if has_eq:
                self._eq = qp.A_eq @ z == 0
                cons.append(self._eq)
        # (a parameter in the objective instead, q'z or inside the square, makes cvxpy 1.9's coefficient
        # extractor form a dense (n x n_params) matrix: 24 GB at N = 1e4)
        self._rows: list[tuple[ConstraintFamily, np.ndarray, np.ndarray, object, object, object, object]] = []
        for fam in qp.families:
            lo_rows = np.flatnonzero(np.isfinite(fam.lower))
            hi_rows = np.flatnonzero(np.isfinite(fam.upper))
            lo_p = hi_p = c_lo = c_hi = None
            if fam.equality:  # A z == the "lower" side (= upper): in the lower slot, no upper rows
                hi_rows = hi_rows[:0]
                lo_p = cp.Parameter(lo_rows.size, name=f"{fam.name} value")
                c_lo = fam.A[lo_rows] @ z == lo_p
                cons.append(c_lo)
                self._rows.append((fam, lo_rows, hi_rows, lo_p, hi_p, c_lo, c_hi))
                continue
            if lo_rows.size:
                lo_p = cp.Parameter(lo_rows.size, name=f"{fam.name} lower")
                c_lo = fam.A[lo_rows] @ z >= lo_p
                cons.append(c_lo)
            if hi_rows.size:
                hi_p = cp.Parameter(hi_rows.size, name=f"{fam.name} upper")
                c_hi = fam.A[hi_rows] @ z <= hi_p
                cons.append(c_hi)
            self._rows.append((fam, lo_rows, hi_rows, lo_p, hi_p, c_lo, c_hi))
        self.problem = cp.Problem(cp.Minimize(objective), cons)
        self._z = z
        self.build_time = time.perf_counter() - t0
        self.compile_time: float | None = None

    def solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        r"""Set the parameters from ``(u_k, e_k)``, solve the scaled programme, check the status and certify.

        The programme is homogeneous in its data: with :math:`z = \sigma \hat z`,

        .. math:: \min \|M z - m\|^2,\ l \le A z \le h \iff
                  \min \|M \hat z - m/\sigma\|^2,\ l/\sigma \le A \hat z \le h/\sigma

        (the objective times :math:`\sigma^2`, the multipliers :math:`\lambda = \sigma \hat\lambda`, by the
        Lagrangian of the module's docstring). The solver sees the scaled data with :math:`\sigma =
        \|m\|_\infty` (the objective of order 1; the largest finite constraint side when ``m = 0``): its
        absolute tolerances then mean the same at every scale, where an error of order 1e7 against bounds
        of 1e8 made clarabel call a feasible programme infeasible. A claimed infeasibility is then checked:
        if the previous input (:math:`z = 0`) or :math:`u = 0` meets every constraint (:meth:`feasible_point`),
        the claim is wrong and ``SolverFailure`` is raised (a numerical failure), never ``InfeasibleError``.

        Raises ``SolverFailure`` unless the status is optimal (naming the constraint families of
        the infeasibility certificate); warns ``InaccurateSolutionWarning`` on ``optimal_inaccurate``.
        """
        t0 = time.perf_counter()
        qp = self.qp
        m = qp.target(u, e)
        sides = []
        for fam, lo_rows, hi_rows, lo_p, hi_p, _, _ in self._rows:
            o = fam.offset(u, e)
            sides.append((lo_p, None if lo_p is None else fam.lower[lo_rows] - o[lo_rows],
                          hi_p, None if hi_p is None else fam.upper[hi_rows] - o[hi_rows]))
        sigma = self.scale_of(m, sides)
        self.scale_ = sigma
        z0 = None
        if self.shifted:
            z0 = qp.shift(u, e)
            self._b.value = -(qp.A_eq @ z0) / sigma
            for k, ((fam, lo_rows, hi_rows, *_), (lo_p, lo_v, hi_p, hi_v)) in enumerate(zip(self._rows, sides,
                                                                                             strict=True)):
                Az0 = fam.A @ z0
                sides[k] = (lo_p, None if lo_v is None else lo_v - Az0[lo_rows],
                            hi_p, None if hi_v is None else hi_v - Az0[hi_rows])
        else:
            self._m.value = m[self._target_rows] / sigma
        for lo_p, lo_v, hi_p, hi_v in sides:
            if lo_p is not None:
                lo_p.value = lo_v / sigma
            if hi_p is not None:
                hi_p.value = hi_v / sigma
        first = self.compile_time is None
        try:
            self.problem.solve(solver=self.solver, **self.solver_options)
        except Exception as exc:  # cvxpy raises SolverError for a crashed solver
            raise SolverFailure(f"{self.solver} failed on the {qp.formulation} programme: {exc}") from exc
        status = self.problem.status
        check_status("ConvexProgramme.solve", status, self.solver, f"{qp.formulation} programme",
                     infeasible=lambda st: self._checked_infeasibility(st, u, e), stacklevel=4)
        z = sigma * np.asarray(self._z.value, dtype=float)
        if z0 is not None:
            z = z + z0
        nu = None if self._eq is None else sigma * np.asarray(self._eq.dual_value, dtype=float)
        wall = time.perf_counter() - t0
        if first:
            self.compile_time = wall
        stats = self.problem.solver_stats
        return Solution(qp, u, e, z, nu, self._multipliers(sigma), status, wall,
                        None if stats is None else stats.solve_time)

    def _multipliers(self, sigma: float = 1.0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        out = {}
        for fam, lo_rows, hi_rows, _, _, c_lo, c_hi in self._rows:
            m = fam.lower.size
            lam_l, lam_h = np.zeros(m), np.zeros(m)
            if c_lo is not None:
                lam_l[lo_rows] = sigma * np.asarray(c_lo.dual_value, dtype=float)
            if c_hi is not None:
                lam_h[hi_rows] = sigma * np.asarray(c_hi.dual_value, dtype=float)
            if fam.equality:  # cvxpy's dual nu of A z == l (Lagrangian nu' (A z - l)), split into the two sides
                lam_l, lam_h = np.maximum(-lam_l, 0.0), np.maximum(lam_l, 0.0)
            out[fam.name] = (lam_l, lam_h)
        return out

    def _infeasibility_message(self, status: str) -> str:
        """Name an irreducible set of conflicting families.

        Clarabel's Farkas certificate gives the candidates (interior-point certificates are dense,
        so it may name families that play no part); a deletion filter then drops each family whose
        removal leaves the rest infeasible (one feasibility solve per candidate, on failure only).
        """
        import cvxpy as cp

        cons = {fam.name: [c for c in (c_lo, c_hi) if c is not None] for fam, _, _, _, _, c_lo, c_hi in self._rows}
        weight = {n: sum(float(np.abs(c.dual_value).sum()) for c in cs if c.dual_value is not None)
                  for n, cs in cons.items()}
        keep = [n for n, w in weight.items() if w > 0] or list(cons)
        base = [] if self._eq is None else [self._eq]

        def infeasible(names: list[str]) -> bool:
            prob = cp.Problem(cp.Minimize(0), base + [c for n in names for c in cons[n]])
            try:
                prob.solve(solver=self.solver, **self.solver_options)
            except Exception:  # noqa: BLE001 - a crashed feasibility solve proves nothing: keep the family
                return False
            return prob.status in (cp.settings.INFEASIBLE, cp.settings.INFEASIBLE_INACCURATE)

        for name in list(keep):
            rest = [n for n in keep if n != name]
            if rest and infeasible(rest):
                keep = rest
        which = " and ".join(keep) if len(keep) > 1 else keep[0] + " alone"
        return (
            f"{self.solver}: the {self.qp.formulation} programme is {status}: {which} cannot be met"
            f" for this trial (together with the plant's dynamics); loosen them"
        )


class BandedKKT:
    r"""The unconstrained programme's KKT system, factored once in banded form.

    .. math:: \begin{pmatrix} P & A_{eq}^T \\ A_{eq} & 0 \end{pmatrix}
              \begin{pmatrix} z \\ \nu \end{pmatrix} = \begin{pmatrix} -q \\ 0 \end{pmatrix}

    With the variables and multipliers ordered by time the matrix is banded, with a bandwidth of
    a few state dimensions, so LAPACK's ``gbtrf`` factors it in :math:`O(N n^3)` and ``gbtrs``
    solves each trial in :math:`O(N n^2)` (the banded equivalent of the Riccati sweep of Amann,
    Owens and Rogers). The matrix is indefinite; partial pivoting keeps the solve stable.
    """

    def __init__(self, qp: QuadraticProgramme) -> None:
        if qp.families:
            raise ArgumentError(f"BandedKKT: qp must have no inequality constraints; it has {len(qp.families)} families")
        t0 = time.perf_counter()
        self.qp = qp
        n = qp.n
        m = 0 if qp.A_eq is None else qp.A_eq.shape[0]
        K = sp.bmat([[sp.csr_matrix(qp.P), None if m == 0 else qp.A_eq.T],
                     [None if m == 0 else qp.A_eq, None]], format="coo") if m else sp.coo_matrix(qp.P)
        # order by time; within one time: inputs, multipliers, states (key 3t, 3t+1, 3t+2)
        key = np.concatenate([
            np.where(np.arange(n) < qp.n_input, 3 * qp.z_time, 3 * (qp.z_time - 1) + 2),
            3 * qp.eq_time + 1 if m else np.zeros(0, dtype=int),
        ])
        order = np.argsort(key, kind="stable")
        pos = np.empty_like(order)
        pos[order] = np.arange(order.size)
        rows, cols = pos[K.row], pos[K.col]
        keep = K.data != 0
        rows, cols, data = rows[keep], cols[keep], K.data[keep]
        self.kl = int(max(0, (rows - cols).max()))
        self.ku = int(max(0, (cols - rows).max()))
        size = order.size
        ab = np.zeros((2 * self.kl + self.ku + 1, size), order="F")
        ab[self.kl + self.ku + rows - cols, cols] = data  # no duplicates: bmat of summed blocks
        lu, piv, info = lapack.dgbtrf(ab, self.kl, self.ku)
        if info != 0:
            raise SolverFailure(f"BandedKKT: the KKT matrix is singular (LAPACK dgbtrf info {info});"
                                " is R positive definite?")
        self._lu, self._piv, self._order, self._pos = lu, piv, order, pos
        self.size = size
        self.factor_time = time.perf_counter() - t0

    def solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        """The unconstrained optimum for ``(u_k, e_k)`` and its certificate."""
        t0 = time.perf_counter()
        qp = self.qp
        rhs = np.zeros(self.size)
        rhs[self._pos[: qp.n]] = -qp.linear(u, e)
        x, info = lapack.dgbtrs(self._lu, self.kl, self.ku, rhs, self._piv)
        if info != 0:
            raise SolverFailure(f"BandedKKT: LAPACK dgbtrs info {info}")
        z = x[self._pos[: qp.n]]
        nu = x[self._pos[qp.n:]] if qp.A_eq is not None and qp.A_eq.shape[0] else None
        wall = time.perf_counter() - t0
        return Solution(qp, u, e, z, nu, {}, "optimal", wall, wall)
