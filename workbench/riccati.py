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
checks the sweep and :class:`~workbench.convex.BandedKKT`; they are computed when first asked for
(:class:`SweepSolution`), as the certificate is.

The sweeps are loops over time with small dense operations, compiled by numba
(:mod:`workbench._jit`), one version per ``(nx, nu, ny)``; without numba the same functions run as
Python, 40 ms per trial at N = 1e3 on the 3-state plant of ``benchmarks/riccati.py`` where the banded
LAPACK solve takes 1 ms: without numba, choose :class:`~workbench.convex.BandedKKT` (:func:`compiled`).
Measured there at N = 1e5: the sweep 3.5 ms per trial, BandedKKT 40 ms, a bare SISO sweep 3 ms.
"""

from __future__ import annotations

import time

import numpy as np

from . import _jit
from .convex import QuadraticProgramme, Solution
from .exceptions import ArgumentError, DimensionError, SolverFailure

__all__ = ["RiccatiSweep", "SweepSolution", "compiled"]


def compiled() -> bool:
    """True if the sweeps run compiled (numba available and not switched off)."""
    return _jit.available()


# ---------------------------------------------------------------------------- kernels
@_jit.njit
def _factor(A: np.ndarray, B: np.ndarray, Qxx: np.ndarray, Nxv: np.ndarray, Rvv: np.ndarray, N: int,
            P: np.ndarray, K: np.ndarray, L: np.ndarray, sx: tuple, su: tuple) -> int:
    r"""The backward Riccati recursion of the module docstring, in place.

    ``A`` ``(1 or T, nx, nx)``, ``B`` ``(1 or T, nx, nu)`` (constant or per transition ``t -> t+1``),
    ``Qxx`` ``(T+1, nx, nx)``, ``Nxv`` ``(N, nx, nu)``, ``Rvv`` ``(N, nu, nu)``. Fills ``P`` ``(T+2, nx, nx)``
    (``P[T+1] = 0``), the gains ``K`` ``(N, nu, nx)`` and the lower Cholesky factors ``L`` ``(N, nu, nu)``
    of :math:`H^{vv}_t`. Returns -1, or the first time ``t`` whose :math:`H^{vv}_t` is not positive definite.
    ``sx``, ``su``: the sizes as tuples (see :func:`_sweep`).
    """
    T = P.shape[0] - 2
    nx, nu = len(sx), len(su)
    PA = np.zeros((nx, nx))
    PB = np.zeros((nx, nu))
    Hvx = np.zeros((nu, nx))
    Hvv = np.zeros((nu, nu))
    P[T + 1] = 0.0
    for t in range(T, -1, -1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        nxt = t < T  # a transition t -> t+1 exists
        # PA = P_{t+1} A_t, PB = P_{t+1} B_t, then P_t <- Qxx + A^T PA
        for a in range(nx):
            for b in range(nx):
                s = 0.0
                if nxt:
                    for c in range(nx):
                        s += P[t + 1, a, c] * A[ia, c, b]
                PA[a, b] = s
            for j in range(nu):
                s = 0.0
                if nxt and t < N:
                    for c in range(nx):
                        s += P[t + 1, a, c] * B[ib, c, j]
                PB[a, j] = s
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
                            s += B[ib, c, j] * PB[c, m]
                    Hvv[j, m] = s
            # Cholesky Hvv = L L^T (of the symmetric part: round-off in B^T P B)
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
def _sweep(A: np.ndarray, B: np.ndarray, K: np.ndarray, L: np.ndarray, WC: np.ndarray, WD: np.ndarray,
           S: np.ndarray, e: np.ndarray, u: np.ndarray, r: int, p: np.ndarray, v: np.ndarray, x: np.ndarray,
           forward: bool, sx: tuple, su: tuple, sy: tuple) -> None:
    r"""One trial: the backward feed-forward sweep and (if ``forward``) the forward sweep, in place.

    ``A``, ``B``, ``K``, ``L`` as in :func:`_factor`; ``WC`` :math:`C^T Q_i` ``(1 or N, nx, ny)``, ``WD``
    :math:`D^T Q_t` ``(0, 1 or N, nu, ny)``, ``S`` ``(0, 1 or N, nu, nu)`` (one block: constant; none: no
    such term); ``e`` ``(N, ny)``, ``u`` ``(N, nu)``. Writes the feed-forward terms ``p`` (all of them,
    ``(T+2, nx)``, or only the last two, ``(2, nx)``), the increment ``v`` ``(N, nu)`` and the states ``x``
    ``(T, nx)`` (:math:`x_1 .. x_T`). Both sweeps keep the open-loop form: the closed-loop matrices
    :math:`A_t + B_t K_t` and :math:`(H^{vv}_t)^{-1} B_t^T`, precomputed, are faster, but with a large gain
    they round away digits that the multipliers, a difference :math:`P x + p`, need (1e-9 instead of 1e-11
    relative, measured).

    ``sx``, ``su``, ``sy`` are tuples of ``nx``, ``nu``, ``ny`` zeros: numba compiles one version per tuple
    type, so the small loops have trip counts known at compile time and unroll (half the time of the same
    loops over run-time sizes, measured on the 3-state plant).
    """
    N = v.shape[0]
    T = x.shape[0]
    nx, nu, ny = len(sx), len(su), len(sy)
    hasD = WD.shape[0] > 0
    hasS = S.shape[0] > 0
    roll = p.shape[0] < T + 2  # keep p_{t+1} and p_t only
    gv = np.zeros(nu)
    xt = np.zeros(nx)
    xn = np.zeros(nx)
    last = (T + 1) & 1 if roll else T + 1
    for a in range(nx):
        p[last, a] = 0.0
    # backward: k_t (kept in v) and p_t from p_{t+1}
    for t in range(T, -1, -1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        n1 = (t + 1) & 1 if roll else t + 1
        n0 = t & 1 if roll else t
        nxt = t < T
        i = t - r
        if t < N:
            # g^v = q^v + B^T p_{t+1}, k = -Hvv^{-1} g^v = -L^{-T} L^{-1} g^v
            iD = t if WD.shape[0] > 1 else 0
            iS = t if S.shape[0] > 1 else 0
            for j in range(nu):
                w = 0.0
                if nxt:
                    for b in range(nx):
                        w += B[ib, b, j] * p[n1, b]
                if hasD:
                    for c in range(ny):
                        w -= WD[iD, j, c] * e[t, c]
                if hasS:
                    for m in range(nu):
                        w += S[iS, j, m] * u[t, m]
                gv[j] = w
            for j in range(nu):
                w = -gv[j]
                for c in range(j):
                    w -= L[t, j, c] * v[t, c]
                v[t, j] = w / L[t, j, j]
            for j in range(nu - 1, -1, -1):
                w = v[t, j]
                for c in range(j + 1, nu):
                    w -= L[t, c, j] * v[t, c]
                v[t, j] = w / L[t, j, j]
        iC = i if WC.shape[0] > 1 else 0
        for a in range(nx):
            s = 0.0
            if nxt:
                for b in range(nx):
                    s += A[ia, b, a] * p[n1, b]
            if i >= 0:
                for c in range(ny):
                    s -= WC[iC, a, c] * e[i, c]
            if t < N:
                for j in range(nu):
                    s += K[t, j, a] * gv[j]
            p[n0, a] = s
    if not forward:
        return
    # forward: v_t = K_t x_t + k_t, x_{t+1} = A_t x_t + B_t v_t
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
                xt[a] = xn[a]


@_jit.njit
def _costates(P: np.ndarray, p: np.ndarray, x: np.ndarray, nu_eq: np.ndarray, sx: tuple) -> None:
    r"""The multipliers of the dynamics rows, :math:`\nu_t = -2 (P_{t+1} x_{t+1} + p_{t+1})` (``t = 0..T-1``;
    ``sx`` as in :func:`_sweep`)."""
    T = x.shape[0]
    nx = len(sx)
    for t in range(T):
        for a in range(nx):
            s = p[t + 1, a]
            for b in range(nx):
                s += P[t + 1, a, b] * x[t, b]
            nu_eq[t, a] = -2.0 * s


# ---------------------------------------------------------------------------- the solver
def _compact(W: np.ndarray) -> np.ndarray:
    """``(n, p, q)`` blocks as one ``(1, p, q)`` block when all are equal (contiguous either way)."""
    if W.shape[0] > 1 and np.array_equal(W, np.broadcast_to(W[:1], W.shape)):
        W = W[:1]
    return np.ascontiguousarray(W)


class SweepSolution(Solution):
    r"""A :class:`~workbench.convex.Solution` whose multipliers ``nu`` are computed on first access.

    The update needs only ``z``; the multipliers, :math:`\nu_t = -2 (P_{t+1} x_{t+1} + p_{t+1})`, serve the
    certificate (itself computed on first access), so the trial does not pay for them unless asked: they
    cost one more backward sweep (for the :math:`p_t`, which the trial's sweep does not keep) and a pass
    over the states.
    """

    @property
    def nu(self) -> np.ndarray | None:  # type: ignore[override]
        """The multipliers of the dynamics rows of ``qp.A_eq`` (None without states)."""
        d = self.__dict__
        lazy = d.pop("_costates", None)
        if lazy is not None:
            sweep, e, u, x = lazy
            d["_nu"] = sweep.multipliers(e, u, x)
        return d.get("_nu")

    @nu.setter
    def nu(self, value: np.ndarray | None) -> None:  # the dataclass __init__ sets it (object.__setattr__)
        self.__dict__["_nu"] = value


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
        WC = np.einsum("ca,icd->iad", C, Q)
        Qxx = np.zeros((T + 1, nx, nx))
        Qxx[r:r + N] = np.einsum("iac,cb->iab", WC, C)
        Rvv = R + (0.0 if S is None else S)
        if has_D:
            WD = np.ascontiguousarray(np.einsum("cj,icd->ijd", D, Q))
            Nxv = np.ascontiguousarray(np.einsum("iac,cj->iaj", WC, D))
            Rvv = Rvv + np.einsum("ijc,cm->ijm", WD, D)
        else:
            WD = np.zeros((0, nu, ny))
            Nxv = np.zeros((N, nx, nu))
        S_ = np.zeros((0, nu, nu)) if S is None else np.ascontiguousarray(S, dtype=float)
        self.P = np.zeros((T + 2, nx, nx))
        self.K = np.zeros((N, nu, nx))
        self.L = np.zeros((N, nu, nu))
        self.compiled = compiled()
        if not self.compiled:
            _jit.notice("the Riccati sweep", "its Python loops (slow; the banded LAPACK solve is faster)")
        factor = _factor if self.compiled else _factor.py_func
        self._sweep = _sweep if self.compiled else _sweep.py_func
        self._costates = _costates if self.compiled else _costates.py_func
        self._sizes = ((0,) * nx, (0,) * nu, (0,) * ny)  # compile-time sizes of the kernels (see _sweep)
        bad = factor(self.A, self.B, Qxx, Nxv, np.ascontiguousarray(Rvv), N, self.P, self.K, self.L, *self._sizes[:2])
        if bad >= 0:
            raise SolverFailure(f"{owner}: the Riccati recursion lost definiteness at time {bad} (H_vv = D^T Q D + R + S"
                                " + B^T P B not positive definite to round-off); are the weights badly scaled?")
        # the per-trial data terms, one block when constant in time (less memory to stream through)
        self._WC, self._WD, self._S = (_compact(W) for W in (WC, WD, S_))
        self._p2 = np.zeros((2, nx))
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
        x = z[N * nu:].reshape(T, nx)
        e2, u2 = np.ascontiguousarray(e).reshape(N, ny), np.ascontiguousarray(u).reshape(N, nu)
        self._sweep(self.A, self.B, self.K, self.L, self._WC, self._WD, self._S, e2, u2, self.r, self._p2,
                    z[: N * nu].reshape(N, nu), x, True, *self._sizes)
        wall = time.perf_counter() - t0
        sol = SweepSolution(self.qp, u, e, z, None, {}, "optimal", wall, wall)
        if T * nx:
            sol.__dict__["_costates"] = (self, e2, u2, x)
        return sol

    def multipliers(self, e: np.ndarray, u: np.ndarray, x: np.ndarray) -> np.ndarray:
        r"""The multipliers :math:`\nu` of the dynamics rows for the trial data ``e`` ``(N, ny)``, ``u``
        ``(N, nu)`` and its optimal states ``x`` ``(T, nx)``: the backward sweep again, keeping every
        :math:`p_t`, then :math:`\nu_t = -2 (P_{t+1} x_{t+1} + p_{t+1})`."""
        p = np.empty((self.T + 2, self.nx))
        self._sweep(self.A, self.B, self.K, self.L, self._WC, self._WD, self._S, e, u, self.r, p,
                    np.empty((self.N, self.nu)), x, False, *self._sizes)
        nu_eq = np.empty(x.size)
        self._costates(self.P, p, x, nu_eq.reshape(x.shape), self._sizes[0])
        return nu_eq
