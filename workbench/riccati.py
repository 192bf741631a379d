r"""The unconstrained norm-optimal trial as a Riccati sweep (a time-varying LQ tracking problem).

Amann, Owens and Rogers (1996) solve the norm-optimal update without forming :math:`G`: in the
state-space form of the trial the update is a linear-quadratic tracking problem whose optimality
conditions are a two-point boundary-value problem, decoupled by a Riccati feedback and a
feed-forward term. With the output shift ``r`` of :func:`~workbench.convex.lifted_programme`
(output sample ``i`` is time ``t = i + r``, :math:`\Delta x(0) = 0`, no input after ``t = N - 1``,
``T = N + r - 1`` the last state), the increment :math:`v_t = \Delta u(t)`, :math:`x_t = \Delta x(t)`
minimises

.. math::

    \sum_{i=0}^{N-1} \|e_i - C x_{i+r} - D v_i\|_{Q_i}^2 + \|v_i\|_{R_i}^2 + \|u_i + v_i\|_{S_i}^2,
    \qquad x_{t+1} = A_t x_t + B_t v_t .

Each stage cost is :math:`x^T Q^{xx}_t x + 2 x^T N_t v + v^T R^{vv}_t v + 2 q^{x\,T}_t x + 2 q^{v\,T}_t v`
with :math:`Q^{xx}_t = C^T Q_i C` (:math:`t \ge r`), :math:`N_t = C^T Q_t D`,
:math:`R^{vv}_t = D^T Q_t D + R_t + S_t`, :math:`q^x_t = -C^T Q_i e_i` and
:math:`q^v_t = -D^T Q_t e_t + S_t u_t` (the ``D`` terms only for ``r = 0``). The cost to go from
:math:`x_t` is :math:`x^T P_t x + 2 p_t^T x + \text{const}`; backwards from :math:`P_{T+1} = 0`,

.. math::

    H^{vv}_t = R^{vv}_t + B_t^T P_{t+1} B_t, \quad H^{vx}_t = N_t^T + B_t^T P_{t+1} A_t, \quad
    K_t = -(H^{vv}_t)^{-1} H^{vx}_t,

    P_t = Q^{xx}_t + A_t^T P_{t+1} A_t + H^{vx\,T}_t K_t,

which depends on the weights only: :meth:`RiccatiSweep.__init__` factors it once (``O(N n^3)``,
each :math:`H^{vv}_t` by Cholesky). Each trial is then one backward sweep for the feed-forward term,

.. math::

    g^v_t = q^v_t + B_t^T p_{t+1}, \quad k_t = -(H^{vv}_t)^{-1} g^v_t, \quad
    p_t = q^x_t + A_t^T p_{t+1} + K_t^T g^v_t,

and one forward sweep :math:`v_t = K_t x_t + k_t`, :math:`x_{t+1} = A_t x_t + B_t v_t` (``O(N n^2)``).
The costate :math:`\mu_t = P_t x_t + p_t` gives the multipliers of the dynamics rows of
:math:`A_{eq}` in :func:`~workbench.convex.kkt_certificate`'s convention, :math:`\nu_t = -2 \mu_{t+1}`
(the stationarity in :math:`x_{t+1}` of :math:`\|Mz - m\|^2 + \nu^T A_{eq} z`), so the same certificate
checks the sweep and :class:`~workbench.convex.BandedKKT`.

The sweeps are loops over time with small dense operations, compiled by numba
(:mod:`workbench._jit`); without numba the same functions run as Python (about 100x slower: the
banded LAPACK solve is then the faster path, :func:`compiled`).
"""

from __future__ import annotations

import time

import numpy as np

from . import _jit
from .convex import QuadraticProgramme, Solution
from .exceptions import ArgumentError, DimensionError, SolverFailure

__all__ = ["RiccatiSweep", "compiled"]


def compiled() -> bool:
    """True if the sweeps run compiled (numba available and not switched off)."""
    return _jit.available()


# ---------------------------------------------------------------------------- kernels
@_jit.njit
def _factor(A: np.ndarray, B: np.ndarray, Qxx: np.ndarray, Nxv: np.ndarray, Rvv: np.ndarray, N: int,
            P: np.ndarray, K: np.ndarray, L: np.ndarray) -> int:
    """The backward Riccati recursion of the module docstring, in place.

    ``A`` ``(1 or T, nx, nx)``, ``B`` ``(1 or T, nx, nu)`` (constant or per transition ``t -> t+1``),
    ``Qxx`` ``(T+1, nx, nx)``, ``Nxv`` ``(N, nx, nu)``, ``Rvv`` ``(N, nu, nu)``. Fills ``P`` ``(T+2, nx, nx)``
    (``P[T+1] = 0``), ``K`` ``(N, nu, nx)`` and the lower Cholesky factors ``L`` ``(N, nu, nu)`` of
    :math:`H^{vv}_t`. Returns -1, or the first time ``t`` whose :math:`H^{vv}_t` is not positive definite.
    """
    T = P.shape[0] - 2
    nx = P.shape[1]
    nu = K.shape[1]
    PA = np.zeros((nx, nx))
    Hvx = np.zeros((nu, nx))
    Hvv = np.zeros((nu, nu))
    P[T + 1] = 0.0
    for t in range(T, -1, -1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        nxt = t < T  # a transition t -> t+1 exists
        # PA = P_{t+1} A_t, then P_t <- Qxx + A^T PA
        for a in range(nx):
            for b in range(nx):
                s = 0.0
                if nxt:
                    for c in range(nx):
                        s += P[t + 1, a, c] * A[ia, c, b]
                PA[a, b] = s
        for a in range(nx):
            for b in range(nx):
                s = Qxx[t, a, b]
                if nxt:
                    for c in range(nx):
                        s += A[ia, c, a] * PA[c, b]
                P[t, a, b] = s
        if t < N:
            # Hvx = N^T + B^T P A, Hvv = Rvv + B^T P B
            for j in range(nu):
                for b in range(nx):
                    s = Nxv[t, b, j]
                    if nxt:
                        for c in range(nx):
                            s += B[ib, c, j] * PA[c, b]
                    Hvx[j, b] = s
                for m in range(nu):
                    s = Rvv[t, j, m]
                    if nxt:
                        for c in range(nx):
                            w = 0.0
                            for d in range(nx):
                                w += P[t + 1, c, d] * B[ib, d, m]
                            s += B[ib, c, j] * w
                    Hvv[j, m] = s
            # Cholesky Hvv = L L^T (symmetric part: round-off in B^T P B)
            for j in range(nu):
                for m in range(j + 1):
                    s = 0.5 * (Hvv[j, m] + Hvv[m, j])
                    for c in range(m):
                        s -= L[t, j, c] * L[t, m, c]
                    if j == m:
                        if not s > 0.0:
                            return t
                        L[t, j, j] = np.sqrt(s)
                    else:
                        L[t, j, m] = s / L[t, m, m]
                for m in range(j + 1, nu):
                    L[t, j, m] = 0.0
            # K = -Hvv^{-1} Hvx, column by column through L and L^T
            for b in range(nx):
                for j in range(nu):
                    s = -Hvx[j, b]
                    for c in range(j):
                        s -= L[t, j, c] * K[t, c, b]
                    K[t, j, b] = s / L[t, j, j]
                for j in range(nu - 1, -1, -1):
                    s = K[t, j, b]
                    for c in range(j + 1, nu):
                        s -= L[t, c, j] * K[t, c, b]
                    K[t, j, b] = s / L[t, j, j]
            # P_t += Hvx^T K
            for a in range(nx):
                for b in range(nx):
                    s = 0.0
                    for j in range(nu):
                        s += Hvx[j, a] * K[t, j, b]
                    P[t, a, b] += s
        # symmetric to round-off
        for a in range(nx):
            for b in range(a):
                s = 0.5 * (P[t, a, b] + P[t, b, a])
                P[t, a, b] = s
                P[t, b, a] = s
    return -1


@_jit.njit
def _sweep(A: np.ndarray, B: np.ndarray, WC: np.ndarray, WD: np.ndarray, S: np.ndarray, P: np.ndarray,
           K: np.ndarray, L: np.ndarray, e: np.ndarray, u: np.ndarray, r: int, p: np.ndarray, v: np.ndarray,
           x: np.ndarray, nu_eq: np.ndarray) -> None:
    """One trial: the backward feed-forward sweep and the forward sweep of the module docstring, in place.

    ``WC`` ``(N, nx, ny)`` is :math:`C^T Q_i`, ``WD`` ``(N or 0, nu, ny)`` :math:`D^T Q_i` (empty without
    ``D``), ``S`` ``(N or 0, nu, nu)``; ``e`` ``(N, ny)``, ``u`` ``(N, nu)``; ``p`` ``(T+2, nx)`` is work
    space. Writes ``v`` ``(N, nu)``, the states ``x`` ``(T, nx)`` (:math:`x_1 .. x_T`) and the multipliers
    ``nu_eq`` ``(T, nx)`` of the dynamics rows.
    """
    N, nu = v.shape
    T = p.shape[0] - 2
    nx = p.shape[1]
    ny = e.shape[1]
    hasD = WD.shape[0] > 0
    hasS = S.shape[0] > 0
    gv = np.zeros(nu)
    xt = np.zeros(nx)
    xn = np.zeros(nx)
    for a in range(nx):
        p[T + 1, a] = 0.0
    # backward: p_t and k_t (kept in v)
    for t in range(T, -1, -1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        nxt = t < T
        i = t - r
        for a in range(nx):
            s = 0.0
            if nxt:
                for b in range(nx):
                    s += A[ia, b, a] * p[t + 1, b]
            if i >= 0:
                for c in range(ny):
                    s -= WC[i, a, c] * e[i, c]
            p[t, a] = s
        if t < N:
            for j in range(nu):
                s = 0.0
                if nxt:
                    for b in range(nx):
                        s += B[ib, b, j] * p[t + 1, b]
                if hasS:
                    for m in range(nu):
                        s += S[t, j, m] * u[t, m]
                if hasD and r == 0:
                    for c in range(ny):
                        s -= WD[t, j, c] * e[t, c]
                gv[j] = s
            for a in range(nx):
                s = 0.0
                for j in range(nu):
                    s += K[t, j, a] * gv[j]
                p[t, a] += s
            # k = -L^{-T} L^{-1} gv
            for j in range(nu):
                s = -gv[j]
                for c in range(j):
                    s -= L[t, j, c] * v[t, c]
                v[t, j] = s / L[t, j, j]
            for j in range(nu - 1, -1, -1):
                s = v[t, j]
                for c in range(j + 1, nu):
                    s -= L[t, c, j] * v[t, c]
                v[t, j] = s / L[t, j, j]
    # forward: v_t = K_t x_t + k_t, x_{t+1} = A x_t + B v_t, nu_t = -2 (P_{t+1} x_{t+1} + p_{t+1})
    for a in range(nx):
        xt[a] = 0.0
    for t in range(T + 1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        if t < N:
            for j in range(nu):
                s = v[t, j]
                for a in range(nx):
                    s += K[t, j, a] * xt[a]
                v[t, j] = s
        if t < T:
            for a in range(nx):
                s = 0.0
                for b in range(nx):
                    s += A[ia, a, b] * xt[b]
                if t < N:
                    for j in range(nu):
                        s += B[ib, a, j] * v[t, j]
                xn[a] = s
            for a in range(nx):
                x[t, a] = xn[a]
                s = p[t + 1, a]
                for b in range(nx):
                    s += P[t + 1, a, b] * xn[b]
                nu_eq[t, a] = -2.0 * s
                xt[a] = xn[a]


# ---------------------------------------------------------------------------- the solver
class RiccatiSweep:
    r"""The unconstrained norm-optimal programme solved by a Riccati sweep; the interface of
    :class:`~workbench.convex.BandedKKT`.

    Parameters
    ----------
    qp : QuadraticProgramme
        The sparse-formulation programme of :func:`~workbench.convex.lifted_programme` (no constraint
        families) built from the same ``lifted``, ``Q``, ``R``, ``S`` (and ``time_varying``): the
        solution is returned in its variable layout, ``z = (du, dx(1..T))``, with the multipliers of
        its ``A_eq`` rows, so that ``Solution.certificate`` checks it.
    lifted : LiftedSystem
        Gives ``A, B, C, D``, ``N`` and the output shift ``r``.
    Q, R, S : ndarray
        The block weights ``(N, ny, ny)``, ``(N, nu, nu)`` and ``(N, nu, nu)`` or None
        (:func:`~workbench.convex.block_weights`); ``R`` must be positive definite.
    time_varying : (A_t, B_t), optional
        As in :func:`~workbench.convex.lifted_programme`: ``(T, nx, nx)`` and ``(>= min(N, T), nx, nu)``.

    Attributes
    ----------
    factor_time : float
        Seconds spent in the Riccati recursion (and the stage matrices).
    compiled : bool
        Whether the sweeps run compiled by numba.
    """

    def __init__(self, qp: QuadraticProgramme, lifted, Q: np.ndarray, R: np.ndarray, S: np.ndarray | None = None,
                 time_varying: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        owner = "RiccatiSweep"
        t0 = time.perf_counter()
        plant = lifted.plant
        N, r, nu, ny, nx = lifted.N, lifted.r, plant.nu, plant.ny, plant.nx
        T = max(N + r - 1, 0)
        if qp.formulation != "sparse":
            raise ArgumentError(f"{owner}: qp must be the 'sparse' formulation of lifted_programme (z = (du, dx));"
                                f" got {qp.formulation!r}")
        if qp.families:
            raise ArgumentError(f"{owner}: qp must have no inequality constraints; it has {len(qp.families)} families")
        if qp.n != N * nu + T * nx or qp.n_input != N * nu:
            raise DimensionError(f"{owner}: qp has {qp.n} variables ({qp.n_input} inputs); the lifted system"
                                 f" (N = {N}, r = {r}, nu = {nu}, nx = {nx}) needs {N * nu + T * nx} ({N * nu})")
        Q, R = (np.ascontiguousarray(W, dtype=float) for W in (Q, R))
        for name, W, w in (("Q", Q, ny), ("R", R, nu)) + ((("S", S, nu),) if S is not None else ()):
            if np.shape(W) != (N, w, w):
                raise DimensionError(f"{owner}: {name} must be ({N}, {w}, {w}) blocks; got shape {np.shape(W)}")
        self._check_definite(owner, R)
        D = np.asarray(plant.D, dtype=float)
        has_D = bool(np.any(D))
        if has_D and r > 0:
            raise ArgumentError(
                f"{owner}: the plant has D != 0 with relative degree r = {r} (D below the relative-degree tolerance);"
                " the lifted programme then pairs D du(i) with dx(i + r), not a stage cost: use BandedKKT"
            )
        if time_varying is None:
            A, B = np.asarray(plant.A, dtype=float)[None], np.asarray(plant.B, dtype=float)[None]
        else:
            A, B = (np.asarray(m, dtype=float) for m in time_varying)
            nB = min(N, T)
            if A.shape != (T, nx, nx) or B.ndim != 3 or B.shape[1:] != (nx, nu) or B.shape[0] < nB:
                raise DimensionError(f"{owner}: time_varying needs A_t ({T}, {nx}, {nx}) and B_t (>= {nB}, {nx}, {nu});"
                                     f" got {A.shape} and {B.shape}")
        self.A, self.B = np.ascontiguousarray(A), np.ascontiguousarray(B)
        self.qp, self.N, self.r, self.T, self.nx, self.nu, self.ny = qp, N, r, T, nx, nu, ny
        C = np.asarray(plant.C, dtype=float)
        # stage matrices: WC_i = C^T Q_i, Qxx_t = WC_{t-r} C (t >= r), Nxv_t = WC_t D, Rvv_t = D^T Q_t D + R_t + S_t
        self._WC = np.ascontiguousarray(np.einsum("ca,icd->iad", C, Q))
        Qxx = np.zeros((T + 1, nx, nx))
        Qxx[r:r + N] = np.einsum("iac,cb->iab", self._WC, C)
        Rvv = R + (0.0 if S is None else S)
        if has_D:
            self._WD = np.ascontiguousarray(np.einsum("cj,icd->ijd", D, Q))
            Nxv = np.ascontiguousarray(np.einsum("iac,cj->iaj", self._WC, D))
            Rvv = Rvv + np.einsum("ijc,cm->ijm", self._WD, D)
        else:
            self._WD = np.zeros((0, nu, ny))
            Nxv = np.zeros((N, nx, nu))
        self._S = np.zeros((0, nu, nu)) if S is None else np.ascontiguousarray(S, dtype=float)
        self.P = np.zeros((T + 2, nx, nx))
        self.K = np.zeros((N, nu, nx))
        self.L = np.zeros((N, nu, nu))
        self.compiled = compiled()
        if not self.compiled:
            _jit.notice("the Riccati sweep", "its Python loops (slow; the banded LAPACK solve is faster)")
        factor = _factor if self.compiled else _factor.py_func
        self._sweep = _sweep if self.compiled else _sweep.py_func
        bad = factor(self.A, self.B, Qxx, Nxv, np.ascontiguousarray(Rvv), N, self.P, self.K, self.L)
        if bad >= 0:
            raise SolverFailure(f"{owner}: the Riccati recursion lost definiteness at time {bad} (H_vv = D^T Q D + R + S"
                                " + B^T P B not positive definite to round-off); are the weights badly scaled?")
        self._p = np.zeros((T + 2, nx))
        self.factor_time = time.perf_counter() - t0

    @staticmethod
    def _check_definite(owner: str, R: np.ndarray) -> None:
        """``R`` positive definite, block by block (the sweep divides by its Cholesky factors)."""
        if not np.all(np.isfinite(R)):
            raise ArgumentError(f"{owner}: R holds NaN or infinity")
        eig = np.linalg.eigvalsh(0.5 * (R + R.transpose(0, 2, 1)))
        low = eig.min(axis=1)
        scale = max(float(np.abs(eig).max()), np.finfo(float).tiny)
        bad = low <= 1e-14 * scale
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ArgumentError(f"{owner}: R must be positive definite; the block of sample {i} has eigenvalue"
                                f" {low[i]:.3g} (use BandedKKT or the dense Cholesky path for a semidefinite R)")

    def solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        """The unconstrained optimum for the lifted ``(u_k, e_k)`` and its multipliers (a :class:`Solution`)."""
        t0 = time.perf_counter()
        N, T, nx, nu, ny = self.N, self.T, self.nx, self.nu, self.ny
        u = np.asarray(u, dtype=float)
        e = np.asarray(e, dtype=float)
        if u.shape != (N * nu,) or e.shape != (N * ny,):
            raise DimensionError(f"RiccatiSweep.solve: u and e must be lifted vectors ({N * nu},) and ({N * ny},);"
                                 f" got {u.shape} and {e.shape}")
        z = np.empty(N * nu + T * nx)
        nu_eq = np.empty(T * nx)
        self._sweep(self.A, self.B, self._WC, self._WD, self._S, self.P, self.K, self.L,
               np.ascontiguousarray(e).reshape(N, ny), np.ascontiguousarray(u).reshape(N, nu), self.r, self._p,
               z[: N * nu].reshape(N, nu), z[N * nu:].reshape(T, nx), nu_eq.reshape(T, nx))
        wall = time.perf_counter() - t0
        return Solution(self.qp, u, e, z, nu_eq if T * nx else None, {}, "optimal", wall, wall)
