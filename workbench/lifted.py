r"""Lifted trials: one trial of ``N`` samples as one static map.

Over a trial of ``N`` input samples, a sampled plant of relative degree ``r`` is

.. math::

    \mathbf y = G\,\mathbf u + \mathbf d, \qquad
    G = \begin{pmatrix} h_r & & & \\ h_{r+1} & h_r & & \\ \vdots & & \ddots & \\
        h_{N+r-1} & \cdots & h_{r+1} & h_r \end{pmatrix}, \qquad
    \mathbf d_i = C A^{i+r} x_0,

with :math:`h_k` the Markov parameters, so that :math:`u(i)` pairs with :math:`y(i + r)` and
:math:`G` is square and, for one input and one output, invertible (Amann, Owens and Rogers'
"supervector" form; Kim and Bien's eq. (26) is its row ``i``). Trial signals are ``(N, width)``
arrays; lifted vectors stack them sample-major (:func:`vec`): entry ``i * width + j`` is channel
``j`` at sample ``i``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _jit, _sim_kernels
from ._limits import check_dense, check_samples, dense_bytes, get_memory_budget
from ._validation import as_real_array, as_trial_signal, check_shape, positive_int
from .exceptions import ArgumentError, DimensionError
from .plants import Plant, PlantLike, as_plant

__all__ = [
    "DENSE_LIMIT", "LiftedSystem", "block_toeplitz", "lift", "unvec", "vec",
]

#: Trials longer than this are applied by state-space simulation instead of the dense ``G``.
DENSE_LIMIT = 4000

_STRUCTURED_HINT = (
    "The structured path needs no dense matrix: LiftedSystem.apply / apply_adjoint / response simulate "
    "the state-space model (O(N) memory)."
)


def vec(signal: np.ndarray) -> np.ndarray:
    """Stack an ``(N, width)`` trial signal sample-major into a vector of length ``N * width``."""
    return np.ascontiguousarray(signal).reshape(-1)


def unvec(v: np.ndarray, width: int) -> np.ndarray:
    """Inverse of :func:`vec`: a lifted vector back to an ``(N, width)`` trial signal."""
    return np.asarray(v).reshape(-1, width)


def block_toeplitz(h: np.ndarray, N: int, shift: int, first: int | None = None) -> np.ndarray:
    r"""Block-Toeplitz matrix with block :math:`(i, l) = h_{i - l + \mathrm{shift}}` where
    :math:`i - l + \mathrm{shift} \ge \mathrm{first}`, zero elsewhere.

    ``first = shift`` (the default) keeps the blocks with ``i >= l``: the lower-triangular lifted
    plant. ``first = 0`` also keeps the ``shift`` super-diagonals that a map whose Markov
    parameters start at ``h_0`` needs (a state disturbance, for relative degree ``shift >= 2``).
    ``h`` has shape ``(>= N + shift, p, q)``; the result is ``(N p, N q)``.

    Built like ``scipy.linalg.toeplitz``, at its speed: the blocks are laid out once in reversed
    order, zero-padded, ``R[a, j q + b] = h_{N - 1 + shift - j}[a, b]`` (zero where the index is below
    ``first``), so that row ``a`` of block row ``i`` is the contiguous slice
    ``R[a, (N - 1 - i) q : (2 N - 1 - i) q]``; a strided view of ``R`` with a negative step along ``i``
    is the whole matrix, copied once (no temporary beyond ``G`` and the ``(2N - 1) p q`` of ``R``).
    """
    h = np.asarray(h, dtype=float)
    if h.ndim != 3:
        raise DimensionError(f"block_toeplitz: h must have shape (K, p, q); got {h.shape}")
    N = positive_int("block_toeplitz", "N", N)
    if isinstance(shift, bool) or not isinstance(shift, (int, np.integer)) or shift < 0:
        raise ArgumentError(f"block_toeplitz: shift must be an integer >= 0; got {shift!r}")
    lo = int(shift) if first is None else first
    if isinstance(lo, bool) or not isinstance(lo, (int, np.integer)) or lo < 0:
        raise ArgumentError(f"block_toeplitz: first must be an integer >= 0 or None; got {first!r}")
    K, p, q = h.shape
    top = N - 1 + int(shift)  # the largest index a block uses: h_{N - 1 + shift} at block (N - 1, 0)
    if K <= top:
        raise DimensionError(f"block_toeplitz: h must have at least N + shift = {top + 1} blocks; got {K}")
    # R[:, j, :] = h_{top - j} for j = 0 .. 2N - 2 (index top - j from N - 1 + shift down to shift - N + 1)
    R = np.zeros((p, 2 * N - 1, q))
    kept = max(0, min(2 * N - 1, top - lo + 1))  # j < kept  <=>  top - j >= first
    if kept:
        R[:, :kept, :] = h[top - kept + 1 : top + 1][::-1].transpose(1, 0, 2)
    R = R.reshape(p, (2 * N - 1) * q)
    step = R.strides[1]
    view = np.lib.stride_tricks.as_strided(R[:, (N - 1) * q :], shape=(N, p, N * q),
                                           strides=(-q * step, R.strides[0], step), writeable=False)
    out = np.empty((N, p, N * q))
    np.copyto(out, view)
    return out.reshape(N * p, N * q)


def _trial_signal(owner: str, name: str, value, N: int, width: int) -> np.ndarray:
    """``as_trial_signal``, without its copy when ``value`` is already a finite float64 ``(N, width)``
    array (the products only read it; see ``_sim_kernels.finite_signal``)."""
    ready = _sim_kernels.finite_signal(value, width, N)
    return ready if ready is not None else as_trial_signal(owner, name, value, N, width)


@dataclass(frozen=True, eq=False)
class LiftedSystem:
    """A sampled plant over one trial: ``y = G u + d`` (see the module docstring).

    Attributes
    ----------
    plant : Plant
        The sampled plant.
    N : int
        Input samples per trial.
    r : int
        Relative degree: ``u(i)`` pairs with ``y(i + r)``.
    x0 : ndarray
        Initial state of every trial (the identical-reset assumption).

    Examples
    --------
    The response to a unit step is :math:`G u + d`; for the sampled lag :math:`1/(s + 1)` it is the exact
    :math:`y(i + 1) = 1 - e^{-(i + 1) T}` on the output grid ``t_output``:

    >>> import numpy as np
    >>> import workbench as wb
    >>> trial = wb.lift(wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1), N=50)
    >>> y = trial.response(np.ones((50, 1)))
    >>> print(y.shape, np.round(trial.t_output[:3], 6))
    (50, 1) [0.1 0.2 0.3]
    >>> print(np.allclose(y[:, 0], 1 - np.exp(-trial.t_output)))
    True
    """

    plant: Plant
    N: int
    r: int
    x0: np.ndarray
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def name(self) -> str:
        """The name of the lifted plant (the trial protocol's ``name``, e.g. ``History.plant``)."""
        return self.plant.name

    @property
    def ny(self) -> int:
        """Outputs per sample."""
        return self.plant.ny

    @property
    def nu(self) -> int:
        """Inputs per sample."""
        return self.plant.nu

    @property
    def dt(self) -> float:
        """Sampling period (s)."""
        assert self.plant.dt is not None
        return self.plant.dt

    @property
    def t_input(self) -> np.ndarray:
        """Times of the input samples, ``i T`` for ``i = 0..N-1``."""
        return np.arange(self.N) * self.dt

    @property
    def t_output(self) -> np.ndarray:
        """Times of the output samples paired with the inputs, ``(i + r) T``."""
        return (np.arange(self.N) + self.r) * self.dt

    @property
    def G(self) -> np.ndarray:
        """The ``(N ny, N nu)`` lifted plant matrix (built on first use, then cached).

        Before allocating, ``2 * 8 (N ny)(N nu)`` bytes are checked against the memory budget
        (``workbench.set_memory_budget``; ``MemoryBudgetError`` beyond it): the rule of the former
        gather, which held a block array as large as ``G``; :func:`block_toeplitz` now holds ``G`` and
        O(N) more.
        """
        if "G" not in self._cache:
            check_dense("LiftedSystem.G", f"the dense ({self.N * self.ny}, {self.N * self.nu}) lifted plant",
                        2 * dense_bytes(self.N * self.ny, self.N * self.nu), _STRUCTURED_HINT)
            h = self.plant.markov(self.N + self.r)
            self._cache["G"] = block_toeplitz(h, self.N, self.r)
        return self._cache["G"]

    @property
    def G_disturbance(self) -> np.ndarray:
        r"""The ``(N ny, N nx)`` map of a state disturbance :math:`w(i)` (added to :math:`x(i+1)`)."""
        if "Gw" not in self._cache:
            p = self.plant
            check_dense("LiftedSystem.G_disturbance",
                        f"the dense ({self.N * p.ny}, {self.N * p.nx}) state-disturbance map",
                        2 * dense_bytes(self.N * p.ny, self.N * p.nx),
                        "LiftedSystem.response(u, w) simulates the state disturbance without it (O(N) memory).")
            if p.nx == 0:  # a static gain has no state to disturb
                self._cache["Gw"] = np.zeros((self.N * p.ny, 0))
                return self._cache["Gw"]
            h = Plant(p.A, np.eye(p.nx), p.C, np.zeros((p.ny, p.nx)), p.dt).markov(self.N + self.r)
            # w(l) reaches y(i + r) through h_{i - l + r} for every l < i + r: for r >= 2 that
            # includes r - 1 blocks above the diagonal (the input map G has none: h_k = 0, k < r)
            self._cache["Gw"] = block_toeplitz(h, self.N, self.r, first=0)
        return self._cache["Gw"]

    @property
    def d(self) -> np.ndarray:
        r"""Free response :math:`C A^{i+r} x_0` over the trial, a lifted vector of length ``N ny``."""
        if "d" not in self._cache:
            p = self.plant
            y = _sim_kernels.trial_output(p.A, p.B, p.C, p.D, np.zeros((self.N, p.nu)), self.r, x0=self.x0,
                                          what="LiftedSystem.response")
            self._cache["d"] = vec(y)
        return self._cache["d"]

    def _use_dense(self) -> bool:
        """The dense ``G`` when it is cached; else for short trials, unless the compiled simulation runs
        (:func:`_sim_kernels.worth_compiling` with numba: O(N) per product, where building ``G``
        for it would cost O(N^2))."""
        if "G" in self._cache:
            return True
        if self.N > DENSE_LIMIT:
            return False
        if _sim_kernels.worth_compiling(self.N) and _jit.available():
            return False
        # a short trial whose dense G would not fit the budget takes the structured path too
        return 2 * dense_bytes(self.N * self.ny, self.N * self.nu) <= get_memory_budget()

    def apply(self, u) -> np.ndarray:
        r""":math:`G \mathbf u` as an ``(N, ny)`` signal (zero initial state)."""
        u = _trial_signal("LiftedSystem.apply", "u", u, self.N, self.nu)
        if self._use_dense():
            return unvec(self.G @ vec(u), self.ny)
        p = self.plant
        return _sim_kernels.trial_output(p.A, p.B, p.C, p.D, u, self.r)

    def apply_adjoint(self, e) -> np.ndarray:
        r""":math:`G^T \mathbf e` as an ``(N, nu)`` signal.

        For long trials, the adjoint system :math:`(A^T, C^T, B^T, D^T)` run backwards in time: the
        backward sweep :math:`\lambda(l-1) = A^T \lambda(l) + C^T e(l - r)`,
        :math:`(G^T e)(l) = B^T \lambda(l) + D^T e(l - r)` from :math:`\lambda(N + r - 1) = 0`
        (:mod:`workbench._sim_kernels`).
        """
        e = _trial_signal("LiftedSystem.apply_adjoint", "e", e, self.N, self.ny)
        if self._use_dense():
            return unvec(self.G.T @ vec(e), self.nu)
        p = self.plant
        # (G^T e)(l) = sum_{i>=l} h_{i-l+r}^T e(i): an anti-causal filter with the shift r
        return _sim_kernels.trial_adjoint(p.A, p.B, p.C, p.D, e, self.r)

    def response(self, u, w=None) -> np.ndarray:
        r"""Output of a trial, :math:`G \mathbf u + \mathbf d` (+ :math:`G_w \mathbf w`), as ``(N, ny)``.

        ``w`` is a state disturbance of shape ``(N, nx)`` added to :math:`x(i+1)`.
        """
        u = _trial_signal("LiftedSystem.response", "u", u, self.N, self.nu)
        p = self.plant
        if w is not None:
            w = as_real_array("LiftedSystem.response", "w", w)
            check_shape("LiftedSystem.response", "w", w, (self.N, p.nx))
        # the dense path only when the disturbance map fits the budget too (else simulate, O(N) memory)
        w_fits = w is None or "Gw" in self._cache or 2 * dense_bytes(self.N * p.ny, self.N * p.nx) <= get_memory_budget()
        if self._use_dense() and w_fits:
            y = self.G @ vec(u) + self.d
            if w is not None:
                y = y + self.G_disturbance @ vec(w)
            return unvec(y, self.ny)
        return _sim_kernels.trial_output(p.A, p.B, p.C, p.D, u, self.r, x0=self.x0, w=w, what="LiftedSystem.response")


def lift(plant: PlantLike, N: int, x0=None, *, max_samples: int | None = None) -> LiftedSystem:
    """Lift a sampled plant over a trial of ``N`` input samples (see :class:`LiftedSystem`).

    ``plant`` is a :class:`~workbench.plants.Plant` (a :class:`~workbench.loops.ClosedLoop` too)
    or a discrete python-control ``StateSpace`` / ``TransferFunction`` (:func:`~workbench.plants.as_plant`).
    Raises ``TimeDomainError`` for a continuous plant, ``ArgumentTypeError`` for anything that is
    not a plant and ``DimensionError`` for a bad ``N`` or ``x0``. ``N`` beyond ``max_samples`` (default
    ``workbench._limits.MAX_SAMPLES`` = 10**7, or ``WORKBENCH_LIMITS="N=..."``) raises ``LimitError``.
    The dense ``G`` is built only on first use, within the memory budget (``MemoryBudgetError``
    otherwise; see ``workbench.set_memory_budget``).

    Examples
    --------
    The lag :math:`1/(s + 1)` sampled at 0.1 s over 50 samples: ``G`` is the lower-triangular Toeplitz matrix
    of the Markov parameters :math:`h_1, h_2, ...` (relative degree 1: ``u(i)`` pairs with ``y(i + 1)``):

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> print(trial.G.shape, trial.r)
    (50, 50) 1
    >>> print(np.allclose(trial.G[:, 0], plant.markov(51)[1:, 0, 0]), np.allclose(trial.G, np.tril(trial.G)))
    True True
    """
    plant = as_plant(plant, owner="lift")
    plant.require_discrete("lift")
    N = check_samples("lift", positive_int("lift", "N", N), max_samples)
    x = np.zeros(plant.nx) if x0 is None else as_real_array("lift", "x0", x0).reshape(-1)
    check_shape("lift", "x0", x, (plant.nx,))
    x.setflags(write=False)
    return LiftedSystem(plant=plant, N=N, r=plant.relative_degree, x0=x)
