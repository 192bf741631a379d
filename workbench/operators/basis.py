r"""Basis-function iterative learning control: the feedforward as a combination of functions of the reference.

Instead of one free input sample per time step, the feedforward is parametrised by a few coefficients,

.. math:: u = \Psi(r)\, \theta, \qquad \Psi(r) = \big[\psi_1(r) \ \cdots\ \psi_{n_b}(r)\big] \in \mathbb R^{N \times n_b},

whose columns are functions of the reference :math:`r`: its derivatives (velocity, acceleration, jerk,
snap feedforward, as in motion control) or functions the user gives. The coefficients are learned from
trials, and because :math:`\Psi` is rebuilt from whatever reference comes next, the learned
:math:`\theta` *extrapolates* to a new task, where a free-input law (NOILC) must relearn (van de Wijdeven
and Bosgra, 2010, "Using basis functions in iterative learning control: trial invariance and
convergence"; Bolder and Oomen, 2015, "Rational basis functions in iterative learning control - with
experimental verification on a motion system", IEEE TCST 23(2); Oomen, 2020, "Learning for advanced motion
control": flexibility to varying tasks).

With :math:`e_k = r - y_k` and the lifted model :math:`G` (:mod:`workbench.lifted`), the two updates in
parameter space are

* **norm-optimal** (the norm-optimal ILC of Amann, Owens and Rogers, 1996, restricted to the span of
  :math:`\Psi`, as in both basis-function papers): the minimiser of
  :math:`\|e_{k+1}\|_{Q}^2 + \|\theta_{k+1} - \theta_k\|_{R}^2` for the model,

  .. math:: \theta_{k+1} = \theta_k + \gamma\,(\Psi^T G^T Q G \Psi + R)^{-1} \Psi^T G^T Q\, e_k;

* **inverse** (least squares): :math:`\theta_{k+1} = \theta_k + \gamma\,(G \Psi)^{+} e_k`.

Both are linear in the error, :math:`u_{k+1} = u_k + L_0 e_k` with the rank-:math:`n_b` matrix
:math:`L_0 = \gamma \Psi M`, :math:`M` the :math:`n_b \times N` map above. On the model with
:math:`\gamma = 1` and :math:`R = 0`, the error of every trial after the first is the part of
:math:`e_1` orthogonal (in the :math:`Q` inner product) to the range of :math:`G\Psi`: learning stops at
the best the basis can do, in one trial. :math:`G\Psi` is computed column by column with
:meth:`~workbench.lifted.LiftedSystem.apply` (no dense :math:`G`): the design costs :math:`n_b` trial
simulations and an :math:`O(N n_b^2)` factorisation; each update is :math:`O(N n_b)`.

**The pairing.** The lifted error sample ``i`` is :math:`r(i + \rho) - y(i + \rho)` (:math:`\rho` the
relative degree) and is paired with :math:`u(i)`; the reference the law receives is already on that
output grid (``lifted.t_output``), so column :math:`j` of :math:`\Psi` at row ``i`` is
:math:`\psi_j` of the reference at :math:`t = (i + \rho) T`: the reference shifted by the relative degree,
so that :math:`G \Psi \theta` tracks :math:`r` up to the half-sample shift of a zero-order hold (and, in a
loop, the controller's :math:`-k_p T/2`), which the learned :math:`\theta` absorbs.

**The derivatives** (:func:`derivative`) are finite differences of the sampled reference, second order
in :math:`T` at every sample: the central stencil of :math:`2\lceil n/2 \rceil + 1` points in the
interior, and near each end the one-sided window of :math:`n + 2` samples inside the trial (nothing is
assumed about the reference outside it). The weights solve the Taylor (Vandermonde) conditions of
Fornberg (1988), so the derivative of order :math:`n` is exact for a polynomial reference of degree
:math:`\le n + 1`; a derivative of order :math:`n` needs at least :math:`n + 2` samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla

from .._validation import as_real_array, positive_float
from ..exceptions import ArgumentError, ArgumentTypeError, ChoiceError, DimensionError, NotDesignedError, OutOfRangeError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from .base import LearningOperator
from .registry import register

__all__ = ["DERIVATIVES", "RANK_TOLERANCE", "RULES", "BasisFunctionILC", "derivative", "stencil_weights"]

#: The named bases: the derivative order of the reference each one is.
DERIVATIVES = {"position": 0, "velocity": 1, "acceleration": 2, "jerk": 3, "snap": 4}
#: The parameter-space update rules.
RULES = ("norm_optimal", "inverse")
#: The basis (unit columns) and ``G Psi`` are refused as rank deficient when their smallest singular value is
#: at most this fraction of the largest (:math:`\sqrt\epsilon`: a condition number above ~7e7 leaves the
#: coefficients with fewer than half the digits of the data).
RANK_TOLERANCE = math.sqrt(np.finfo(float).eps)

#: A basis function: a name of :data:`DERIVATIVES`, a callable ``f(t, r) -> (N,)`` of the output times and the
#: reference, or a fixed ``(N,)`` array.
Basis = str | Callable[[np.ndarray, np.ndarray], Any] | np.ndarray | Sequence[float]


def stencil_weights(offsets: Sequence[float] | np.ndarray, order: int, dt: float = 1.0) -> np.ndarray:
    r"""Finite-difference weights :math:`w` with :math:`f^{(n)}(t_i) \approx \sum_k w_k f(t_i + s_k T)`.

    The weights satisfy the Taylor conditions :math:`\sum_k w_k s_k^j = n!\, \delta_{jn} / T^n` for
    :math:`j = 0, \dots, m - 1` (``m`` offsets; Fornberg, 1988, "Generation of finite difference formulas on
    arbitrarily spaced grids", Math. Comp. 51): exact for polynomials of degree ``< m``.
    """
    s = np.asarray(offsets, dtype=float)
    if s.ndim != 1 or s.size <= order or len(set(s.tolist())) != s.size:
        raise ArgumentError(f"stencil_weights: need more than {order} distinct offsets for a derivative of order"
                            f" {order}; got {s.tolist()}")
    V = np.vander(s, increasing=True).T  # V[j, k] = s_k^j
    rhs = np.zeros(s.size)
    rhs[order] = math.factorial(order)
    return np.linalg.solve(V, rhs) / dt**order


def derivative(signal: Any, order: int, dt: float) -> np.ndarray:
    """The derivative of ``order`` of a sampled signal ``(N,)``, second order in ``dt`` at every sample
    (central stencil inside, one-sided windows of ``order + 2`` samples at the ends; module docstring).

    Raises
    ------
    DimensionError
        Fewer than ``order + 2`` samples.
    """
    owner = "derivative"
    x = as_real_array(owner, "signal", signal, ndim=1)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
        raise ArgumentError(f"{owner}: order must be an integer >= 0; got {order!r}")
    dt = positive_float(owner, "dt", dt)
    if order == 0:
        return x.copy()
    N, width = x.size, order + 2
    if N < width:
        raise DimensionError(f"{owner}: a derivative of order {order} needs at least {width} samples (second-order"
                             f" stencils at the ends); the signal has {N}")
    h = (order + 1) // 2
    out = np.empty(N)
    wc = stencil_weights(np.arange(-h, h + 1), order, dt)
    if N > 2 * h:
        out[h:N - h] = np.correlate(x, wc, mode="valid")  # sum_k wc[k] x[i - h + k]
    for i in [*range(min(h, N)), *range(max(N - h, h), N)]:
        start = min(max(i - width // 2, 0), N - width)
        out[i] = stencil_weights(np.arange(start, start + width) - i, order, dt) @ x[start:start + width]
    return out


def _is_array_basis(b: object) -> bool:
    return not isinstance(b, str) and not callable(b)


@register
class BasisFunctionILC(LearningOperator):
    r"""Basis-function ILC, :math:`u = \Psi(r)\theta` with :math:`\theta` learned by the norm-optimal or the
    inverse update in parameter space (see the module docstring).

    Parameters
    ----------
    bases : sequence
        The columns of :math:`\Psi`, in order: names of :data:`DERIVATIVES` (``"position"``, ``"velocity"``,
        ``"acceleration"``, ``"jerk"``, ``"snap"``: the reference's derivatives on the paired grid), callables
        ``f(t, r) -> (N,)`` of the output times ``lifted.t_output`` and the reference ``(N,)``, or fixed
        ``(N,)`` arrays (which do not change with the reference).
    rule : {"norm_optimal", "inverse"}
        The update of :math:`\theta` (the module docstring; ``rule``, since ``update`` is the law's method).
    Q : float or (N,) array
        Weight of the error (a scalar, or one weight per sample), ``> 0`` / ``>= 0``; norm-optimal only.
    R : float, (n_b,) or (n_b, n_b) array
        Weight of the parameter change, positive semidefinite; norm-optimal only (``R = 0`` is the
        weighted least-squares step).
    gain : float
        Learning gain, :math:`0 < \gamma < 2` (monotone on the model in that range; refused outside it).
    q_filter : LearningFilter, QFilterSpec or python-control transfer function, optional
        The robustness filter of every law, :math:`u_{k+1} = Q(u_k + \Psi \Delta\theta)`; it takes the input out
        of the span of :math:`\Psi`, so ``theta_`` is then the coefficients before the filter, and
        :meth:`feedforward` and :meth:`retarget` apply no filter (:math:`\Psi\theta` as it is).

    Attributes
    ----------
    basis_ : ndarray ``(N, n_b)``
        :math:`\Psi` on the trial.
    basis_names_ : list of str
    lifted_basis_ : ndarray ``(N, n_b)``
        :math:`G \Psi` on the model (one simulation per column).
    parameter_map_ : ndarray ``(n_b, N)``
        :math:`M`: :math:`\Delta\theta = \gamma M e`.
    condition_ : float
        2-norm condition number of :math:`\sqrt{Q} G \Psi` with unit-norm columns of :math:`\Psi`.
    theta_ : ndarray ``(n_b,)``
        The coefficients: zero after ``design``, those of :math:`u_{k+1}` after each ``update``
        (:math:`\Psi^+ u_k + \Delta\theta_k`), kept by :meth:`retarget`.
    off_basis_ : float
        After an update, :math:`\|u_{k+1} - \Psi \theta_{k+1}\|_2`: the part of the input outside the span
        (zero when the trials start from an input in the span, e.g. zero).

    Examples
    --------
    For the lag :math:`1/(s + 1)` the continuous inverse is :math:`u = y + \dot y`: the bases ``position`` and
    ``velocity`` with the coefficients (1, 1). One inverse update finds coefficients close to those (the
    zero-order hold shifts the sampled inverse), and the error left is what the two bases cannot represent:
    later updates keep it.

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> r = np.sin(np.pi * trial.t_output / 5)[:, None] ** 2
    >>> law = wb.BasisFunctionILC(bases=["position", "velocity"], rule="inverse").design(trial, r)
    >>> u = np.zeros((50, 1))
    >>> for k in range(3):
    ...     e = r - trial.response(u)
    ...     print(f"{np.linalg.norm(e):.4f}")
    ...     u = law.update(u, e)
    4.3301
    0.0770
    0.0770
    >>> print(np.round(law.theta_, 2))
    [1.02 0.95]
    """

    _tags = {"causal": False, "multi_input": False, "multi_output": False, "uses_reference": True,
             "requires_reference": True}
    _width_note = ": the basis functions are of one reference channel, for one input"

    def __init__(self, bases: Sequence[Basis] = ("velocity", "acceleration", "jerk", "snap"),
                 rule: str = "norm_optimal", Q: float | Sequence[float] | np.ndarray = 1.0,
                 R: float | Sequence[float] | np.ndarray = 0.0, gain: float = 1.0,
                 q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.bases, self.rule, self.Q, self.R, self.gain, self.q_filter = bases, rule, Q, R, gain, q_filter
        if isinstance(bases, str | bytes) or not isinstance(bases, Sequence) or isinstance(bases, np.ndarray):
            raise ArgumentTypeError(f"{owner}: bases must be a list of basis functions (names of {list(DERIVATIVES)},"
                                    f" callables f(t, r) or arrays), e.g. ['acceleration']; got {type(bases).__name__}")
        if len(bases) == 0:
            raise ArgumentError(f"{owner}: bases is empty: give at least one basis function")
        names = [b for b in bases if isinstance(b, str)]
        for j, b in enumerate(bases):
            if isinstance(b, str):
                if b not in DERIVATIVES:
                    raise ChoiceError(f"{owner}: bases[{j}] = {b!r} is not a named basis; the names are"
                                      f" {list(DERIVATIVES)} (or give a callable f(t, r) or an array)")
            elif not callable(b):
                as_real_array(owner, f"bases[{j}]", b, ndim=1)
        if len(set(names)) != len(names):
            raise ArgumentError(f"{owner}: bases names a function twice ({names}): the columns would be dependent")
        if not isinstance(rule, str):
            raise ArgumentTypeError(f"{owner}: rule must be one of {RULES}; got {type(rule).__name__}")
        if rule not in RULES:
            raise ChoiceError(f"{owner}: rule must be one of {RULES}; got {rule!r}")
        q = as_real_array(owner, "Q", Q)
        if q.ndim > 1 or np.any(q < 0) or not np.any(q > 0):
            raise OutOfRangeError(f"{owner}: Q must be a scalar > 0 or one weight >= 0 per sample (not all zero);"
                                  f" got {np.asarray(Q)!r}"[:300])
        r = as_real_array(owner, "R", R)
        if r.ndim > 2 or (r.ndim < 2 and np.any(r < 0)):
            raise OutOfRangeError(f"{owner}: R must be a scalar >= 0, a diagonal >= 0 or a symmetric positive"
                                  f" semidefinite matrix; got {np.asarray(R)!r}"[:300])
        if r.ndim == 2 and (r.shape[0] != r.shape[1] or not np.allclose(r, r.T)
                            or np.linalg.eigvalsh(0.5 * (r + r.T)).min() < -1e-12 * max(1.0, np.abs(r).max())):
            raise OutOfRangeError(f"{owner}: R must be a symmetric positive semidefinite matrix; got shape {r.shape}")
        self._gain = positive_float(owner, "gain", gain)
        if not self._gain < 2.0:
            raise OutOfRangeError(f"{owner}: gain must be in (0, 2) (on the model the error in the span of G Psi"
                                  f" contracts by |1 - gain| per trial); got {gain}")
        if rule == "inverse" and (np.any(q != 1.0) or np.any(r != 0.0)):
            raise ArgumentError(f"{owner}: Q and R weight the norm-optimal update; rule='inverse' is the unweighted"
                                " least-squares step (G Psi)^+ e: leave Q = 1 and R = 0, or use rule='norm_optimal'")
        check_q_filter(owner, q_filter)

    def _more_tags(self) -> dict[str, Any]:
        reads = any(not _is_array_basis(b) for b in self.bases)  # fixed arrays do not read the reference
        return {"uses_reference": reads, "requires_reference": reads}

    # ------------------------------------------------------------------ the basis
    def _basis(self, owner: str, lifted: LiftedSystem, reference: np.ndarray | None) -> tuple[np.ndarray, list[str]]:
        N, t = lifted.N, lifted.t_output
        cols, names = [], []
        for j, b in enumerate(self.bases):
            if isinstance(b, str):
                assert reference is not None  # requires_reference
                order = DERIVATIVES[b]
                if N < order + 2 and order:
                    raise DimensionError(f"{owner}: the basis {b!r} (derivative of order {order}) needs a reference of"
                                         f" at least {order + 2} samples; the trial has {N}")
                cols.append(derivative(reference[:, 0], order, lifted.dt))
                names.append(b)
            elif callable(b):
                assert reference is not None
                value = as_real_array(owner, f"bases[{j}](t, r)", b(t.copy(), reference[:, 0].copy()))
                if value.shape not in ((N,), (N, 1)):
                    raise DimensionError(f"{owner}: bases[{j}](t, r) must return {N} samples; got shape {value.shape}")
                cols.append(value.reshape(N))
                names.append(getattr(b, "__name__", f"bases[{j}]"))
            else:
                value = as_real_array(owner, f"bases[{j}]", b, ndim=1)
                if value.size != N:
                    raise DimensionError(f"{owner}: bases[{j}] is a fixed array of {value.size} samples; the trial has {N}")
                cols.append(value)
                names.append(f"bases[{j}]")
        return np.column_stack(cols), names

    def _zero_floor(self, lifted: LiftedSystem, reference: np.ndarray | None, N: int) -> np.ndarray:
        r"""Per column, the 2-norm below which it is round-off: for a derivative of order :math:`n`,
        :math:`10^3 \epsilon \sqrt N \max|r| \max_w \sum_k |w_k|` (the largest stencil of :func:`derivative`,
        :math:`\sim 2^n / T^n`); 0 for the position, callables and arrays (then only an exact zero is refused)."""
        floor = np.zeros(len(self.bases))
        for j, b in enumerate(self.bases):
            order = DERIVATIVES.get(b, 0) if isinstance(b, str) else 0
            if order and reference is not None:
                width, h = order + 2, (order + 1) // 2
                stencils = [np.arange(-h, h + 1), *(np.arange(width) - i for i in range(width))]
                wsum = max(float(np.abs(stencil_weights(o, order, lifted.dt)).sum()) for o in stencils)
                floor[j] = 1e3 * np.finfo(float).eps * math.sqrt(N) * float(np.abs(reference[:, 0]).max()) * wsum
        return floor

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        r"""Build :math:`\Psi`, :math:`G\Psi` (by simulation) and the parameter map :math:`M`."""
        owner = f"{type(self).__name__}.design"
        Psi, names = self._basis(owner, lifted, reference)
        N, nb = Psi.shape
        scale = np.linalg.norm(Psi, axis=0)
        floor = self._zero_floor(lifted, reference, N)
        zero = [names[j] for j in range(nb) if scale[j] <= floor[j]]
        if zero:
            raise ArgumentError(f"{owner}: the basis function(s) {zero} are zero on this reference up to the round-off"
                                " of their finite differences (e.g. the velocity of a constant, the acceleration of a"
                                " ramp): the coefficients cannot be learned")
        q = np.broadcast_to(as_real_array(owner, "Q", self.Q), (N,)) if np.ndim(self.Q) == 0 else \
            as_real_array(owner, "Q", self.Q, ndim=1)
        if q.shape != (N,):
            raise DimensionError(f"{owner}: Q has {q.size} per-sample weights; the trial has {N} samples")
        Rm = as_real_array(owner, "R", self.R)
        Rm = Rm * np.eye(nb) if Rm.ndim == 0 else (np.diag(Rm) if Rm.ndim == 1 else Rm)
        if Rm.shape != (nb, nb):
            raise DimensionError(f"{owner}: R must be a scalar, {nb} diagonal entries or a {nb} x {nb} matrix"
                                 f" (one per basis function {names}); got shape {Rm.shape}")
        Psi_s = Psi / scale  # unit columns: the conditioning of the solve, not of the physical units
        s_psi = np.linalg.svd(Psi_s, compute_uv=False)
        tol = RANK_TOLERANCE
        if s_psi[-1] <= tol * s_psi[0]:
            raise ArgumentError(f"{owner}: the basis {names} is rank deficient on this reference (singular values of the"
                                f" normalised columns {s_psi.tolist()}): two functions are dependent; drop one")
        GPsi = np.column_stack([lifted.apply(Psi[:, j])[:, 0] for j in range(nb)])
        GPsi_s = GPsi / scale
        sq = np.sqrt(q)[:, None]
        s = np.linalg.svd(sq * GPsi_s, compute_uv=False)
        self.condition_ = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
        R_s = Rm / np.outer(scale, scale)
        if self.rule == "inverse" or not np.any(R_s):
            if s[-1] <= tol * s[0]:
                raise ArgumentError(f"{owner}: G Psi is rank deficient (condition number {self.condition_:.3g}): the"
                                    " least-squares step is not unique; use rule='norm_optimal' with R > 0")
        if self.rule == "inverse":
            Qr, Rr = np.linalg.qr(GPsi_s)  # (G Psi)^+ = diag(1/c) Rr^{-1} Qr^T
            M_s = sla.solve_triangular(Rr, Qr.T)
        else:
            W = GPsi_s.T * q  # Psi_s^T G^T Q
            M_s = sla.cho_solve(sla.cho_factor(W @ GPsi_s + R_s), W)
        self.basis_, self.basis_names_ = Psi, names
        self.lifted_basis_ = GPsi
        self.parameter_map_ = M_s / scale[:, None]
        self._pinv_basis = np.linalg.pinv(Psi)  # theta of an input in the span: Psi^+ u
        self.theta_ = np.zeros(nb)
        self.off_basis_ = 0.0

    # ------------------------------------------------------------------ the update
    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray]) -> np.ndarray:
        r""":math:`u_k + \Psi \Delta\theta`, :math:`\Delta\theta = \gamma M e_k`; records ``theta_``."""
        dtheta = self._gain * (self.parameter_map_ @ e[:, 0])
        u_next = u[:, 0] + self.basis_ @ dtheta
        self.theta_ = self._pinv_basis @ u[:, 0] + dtheta
        self.off_basis_ = float(np.linalg.norm(u_next - self.basis_ @ self.theta_))
        return u_next[:, None]

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        r"""``(L0, None)`` with the rank-:math:`n_b` :math:`L_0 = \gamma \Psi M` (dense ``N x N``: for small trials;
        the update itself never forms it)."""
        self._check_designed("lifted_matrices")
        if "L0" not in self._cache:
            self._cache["L0"] = self._gain * (self.basis_ @ self.parameter_map_)
        return self._cache["L0"], None

    # ------------------------------------------------------------------ a new task
    def feedforward(self, theta: Any = None) -> np.ndarray:
        r"""The input :math:`\Psi \theta` ``(N, 1)`` on the designed trial (``theta_`` by default)."""
        self._check_designed("feedforward")
        th = self.theta_ if theta is None else as_real_array(f"{type(self).__name__}.feedforward", "theta", theta, ndim=1)
        if th.shape != (self.basis_.shape[1],):
            raise DimensionError(f"{type(self).__name__}.feedforward: theta must have {self.basis_.shape[1]} entries"
                                 f" ({self.basis_names_}); got {th.size}")
        return (self.basis_ @ th)[:, None]

    def retarget(self, reference: Any, lifted: LiftedSystem | None = None) -> BasisFunctionILC:
        r"""Change the task and keep the coefficients: rebuild :math:`\Psi` (and :math:`M`) for a new reference
        (on a new trial ``lifted`` of another length, or the designed one), keeping ``theta_``; then
        :meth:`feedforward` is :math:`\Psi(r_{\mathrm{new}})\theta`, the extrapolated first input on the new task.

        Raises
        ------
        NotDesignedError
            Before :meth:`design` (there are no coefficients to keep).

        A refused new task (any error of the design) leaves the law unchanged: the old basis and ``theta_``.
        The Q-filter is not applied to :math:`\Psi(r_{\mathrm{new}})\theta`.
        """
        if not self.is_designed:
            raise NotDesignedError(f"{type(self).__name__}.retarget: design (and learn) first; there is no theta to keep")
        theta, before = self.theta_.copy(), dict(self.__dict__)
        try:
            self.design(self.lifted_ if lifted is None else lifted, reference)
        except Exception:
            self.__dict__.clear()  # a refused task leaves the law as it was, theta_ included
            self.__dict__.update(before)
            raise
        self.theta_ = theta
        return self
