r"""The constrained norm-optimal trial by a primal-dual interior point whose Newton steps are Riccati sweeps.

The sparse programme of :func:`~workbench.convex.lifted_programme` is a linear-quadratic optimal-control
problem: with the stage vector :math:`Z_t = (X_t, v_t)`, :math:`X_t` the state :math:`\Delta x(t)` (and,
with rate bounds, the previous input :math:`w_t = \Delta u(t-1)` as an extra state), :math:`v_t = \Delta u(t)`,

.. math::

    \min \sum_{t=0}^{T} \tfrac12 Z_t^T H_t Z_t + q_t^T Z_t \quad \text{s.t.} \quad
    X_{t+1} = A_t X_t + B_t v_t,\ X_0 = 0, \qquad a_k^T Z_{t_k} \le b_k \ (k = 1..m),

with :math:`H_t, q_t` the stage blocks of :math:`P, q` and one inequality row per finite side of every
constraint family (``l - o <= A z`` as :math:`-A z \le -(l - o)`). An input bound is a row on :math:`v_t`, a
rate bound on :math:`u(t) - u(t-1)` a row on :math:`(w_t, v_t)` with :math:`w_{t+1} = v_t` (so no row couples
two stages; the offset :math:`D u_k` of the rate family carries the trial's :math:`u_k`), an output bound a row
on :math:`C x_t` (``r >= 1``, ``D = 0``) or :math:`C x_t + D v_t` (``r = 0``).

**The interior point** is Mehrotra's predictor-corrector (Nocedal and Wright, *Numerical Optimization*,
2nd ed., section 16.6; Wright, *Primal-Dual Interior-Point Methods*, 1997) on
:math:`G z + s = b`, :math:`s, \lambda \ge 0`, with the iterates kept on the dynamics (they start at
:math:`z = 0` and every direction is a trajectory of the homogeneous dynamics). Eliminating
:math:`ds = -r_p - G\,dz` and :math:`d\lambda = \Sigma (G\,dz + r_p) - r_c / s`, :math:`\Sigma = \Lambda S^{-1}`,
each Newton system is the equality-constrained QP

.. math::

    \min_{dz} \tfrac12 dz^T (H + G^T \Sigma G)\, dz + \big(H z + q + G^T (\lambda + \Sigma r_p - r_c / s)\big)^T dz
    \quad \text{s.t. the dynamics},

whose stage Hessians are :math:`H_t + \sum_{t_k = t} \Sigma_k a_k a_k^T` (a two-sided row's sides add their
weights): one backward Riccati factorisation (:func:`_factor`, the recursion of :mod:`workbench.riccati` with the
cross term :math:`H^{Xv}_t`; each :math:`H^{vv}_t` by Cholesky, ``O(N n^3)``) and, for the predictor and the
corrector, two backward/forward sweeps on the same factors (:func:`_direction`, ``O(N n^2)``; Rao, Wright and
Rawlings, "Application of interior-point methods to model predictive control", JOTA 99, 1998). The weights
:math:`\Sigma` are capped at :data:`SIGMA_MAX` (beyond it the Schur complements lose the weights' digits and
the factorisation its definiteness, measured at tight tolerances). The multipliers of the dynamics come from the
stationarity in the states, backwards (:func:`_residuals`), so :func:`~workbench.convex.kkt_certificate` checks
the solution as it checks PIQP's.

The data are scaled by :math:`\sigma` as :class:`~workbench.structured_qp.PIQPProgramme` scales them, and the
iteration stops on PIQP's default tolerances (``eps_abs`` 1e-8, ``eps_rel`` 1e-9 on the primal and dual
residuals, the same for the duality gap). A solve that does not converge within ``max_iter``, loses the
definiteness of a stage, or looks infeasible (the multipliers grow without bound) is handed to
:class:`~workbench.structured_qp.PIQPProgramme` for that trial (it diagnoses an infeasibility and names the
families); ``delegations_`` counts them and ``last_delegation_`` gives the reason. The kernels are compiled by
numba (:mod:`workbench._jit`); without numba the solver refuses to run (their Python loops take 7 s per trial at
N = 1e3, where PIQP takes 25 ms) unless ``allow_python=True`` (the tests' cross-check of the kernels).

Measured (``benchmarks/noilc.py``, the trial of its rows: 3 states, input and rate bounds, CPU time): 13 to 16
iterations per trial; 0.34, 0.45 and 0.41 times the CPU time of PIQP called directly at N = 1e3, 1e4 and 1e5
(7.6 ms, 63 ms, 0.63 s; objectives equal to 1e-11). The first solve of a process loads the compiled kernels
from numba's disk cache (0.5 s; a cold compilation takes about 8 s per size of the stage vector).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from . import _jit
from .convex import ProgrammeChecks, QuadraticProgramme, Solution
from .exceptions import ArgumentError, ArgumentTypeError, CapabilityError, OutOfRangeError
from .riccati import _compact
from .structured_qp import bounded_scale

__all__ = ["DEFAULTS", "RiccatiIPM", "compiled"]

#: the stopping tolerances (PIQP's defaults) and the iteration limit
DEFAULTS: dict[str, float] = {"eps_abs": 1e-8, "eps_rel": 1e-9, "eps_duality_gap_abs": 1e-8,
                              "eps_duality_gap_rel": 1e-9, "max_iter": 60}
#: the fraction of the step to the boundary of the positive orthant (PIQP's tau)
TAU = 0.99
#: the largest barrier weight lambda / s in a factorisation (on the scaled data, whose Hessian is of order 1)
SIGMA_MAX = 1e10
#: multipliers beyond this (on the scaled data) mark a programme that looks infeasible: PIQP decides
DIVERGENCE = 1e12


def compiled() -> bool:
    """True if the interior point's kernels run compiled (numba available and not switched off)."""
    return _jit.available()


# ---------------------------------------------------------------------------- kernels
@_jit.njit
def _factor(A: np.ndarray, B: np.ndarray, H: np.ndarray, rptr: np.ndarray, gptr: np.ndarray, cidx: np.ndarray,
            cval: np.ndarray, sig: np.ndarray, N: int, K: np.ndarray, L: np.ndarray, sx: tuple, su: tuple,
            sa: tuple) -> int:
    r"""The barrier-augmented Riccati factorisation: backwards from :math:`V_{T+1} = 0`,

    .. math:: Q_t = H_t + \sum_{t_k = t} \Sigma_k a_k a_k^T + (A_t\ B_t)^T V_{t+1} (A_t\ B_t), \quad
              K_t = -(Q^{vv}_t)^{-1} Q^{vX}_t, \quad V_t = Q^{XX}_t + Q^{Xv}_t K_t,

    the gains ``K`` ``(N, nu, nX)`` and the lower Cholesky factors ``L`` ``(N, nu, nu)`` of :math:`Q^{vv}_t`. The
    constraint rows :math:`a_r^T Z_t` are sorted by stage, those of stage ``t`` at ``rptr[t]:rptr[t+1]``, ``cidx``,
    ``cval`` ``(m_r, p)`` the places and values of each one's nonzero coefficients (zero-padded); the slacks of row
    ``r`` (its finite sides, lower first) are ``gptr[r]:gptr[r+1]``, with the weights ``sig`` :math:`\Sigma` (a row's
    two sides add: :math:`(\pm a)(\pm a)^T = a a^T`). ``H`` ``(T+1, nZ, nZ)``, ``A``
    ``(1 or T, nX, nX)``, ``B`` ``(1 or min(N, T), nX, nu)``; ``sx``, ``su`` tuples of ``nX``, ``nu`` zeros
    (compile-time sizes, as in :mod:`workbench.riccati`), ``sa`` of ``nA``: only ``A[:, :nA, :nA]`` is nonzero (the
    previous input, a state, has no dynamics of its own). Returns -1, or the first stage whose :math:`Q^{vv}_t` is
    not positive definite.
    """
    T = H.shape[0] - 1
    nX, nu, nA = len(sx), len(su), len(sa)
    nZ = nX + nu
    p = cidx.shape[1]
    V = np.zeros((nX, nX))
    PA = np.zeros((nA, nA))
    PB = np.zeros((nX, nu))
    Qs = np.zeros((nZ, nZ))
    Qxx = np.zeros((nX, nX))
    Qxv = np.zeros((nX, nu))
    Qvv = np.zeros((nu, nu))
    for t in range(T, -1, -1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        nxt = t < T
        hasv = t < N
        for i in range(nZ):
            for j in range(nZ):
                Qs[i, j] = H[t, i, j]
        for r in range(rptr[t], rptr[t + 1]):
            w = 0.0
            for k in range(gptr[r], gptr[r + 1]):
                w += sig[k]
            for i in range(p):
                wi = w * cval[r, i]
                ii = cidx[r, i]
                for j in range(p):
                    Qs[ii, cidx[r, j]] += wi * cval[r, j]
        for a in range(nX):
            for b in range(nX):
                Qxx[a, b] = Qs[a, b]
            for j in range(nu):
                Qxv[a, j] = Qs[a, nX + j]
        for i in range(nu):
            for j in range(nu):
                Qvv[i, j] = Qs[nX + i, nX + j]
        if nxt:
            for a in range(nA):
                for b in range(nA):
                    s = 0.0
                    for c in range(nA):
                        s += V[a, c] * A[ia, c, b]
                    PA[a, b] = s
            for a in range(nA):
                for b in range(nA):
                    s = 0.0
                    for c in range(nA):
                        s += A[ia, c, a] * PA[c, b]
                    Qxx[a, b] += s
            if hasv:
                for a in range(nX):
                    for j in range(nu):
                        s = 0.0
                        for c in range(nX):
                            s += V[a, c] * B[ib, c, j]
                        PB[a, j] = s
                for a in range(nA):
                    for j in range(nu):
                        s = 0.0
                        for c in range(nA):
                            s += A[ia, c, a] * PB[c, j]
                        Qxv[a, j] += s
                for i in range(nu):
                    for j in range(nu):
                        s = 0.0
                        for c in range(nX):
                            s += B[ib, c, i] * PB[c, j]
                        Qvv[i, j] += s
        if hasv:
            # Cholesky Q^vv = L L^T of the symmetric part
            for j in range(nu):
                for m in range(j + 1):
                    s = 0.5 * (Qvv[j, m] + Qvv[m, j])
                    for c in range(m):
                        s -= L[t, j, c] * L[t, m, c]
                    if j == m:
                        if not s > 1e-14 * abs(Qvv[j, j]):
                            return t
                        L[t, j, j] = np.sqrt(s)
                    else:
                        L[t, j, m] = s / L[t, m, m]
                for m in range(j + 1, nu):
                    L[t, j, m] = 0.0
            # K = -(Q^vv)^{-1} Q^vX, column by column through L and L^T
            for b in range(nX):
                for j in range(nu):
                    s = -Qxv[b, j]
                    for c in range(j):
                        s -= L[t, j, c] * K[t, c, b]
                    K[t, j, b] = s / L[t, j, j]
                for j in range(nu - 1, -1, -1):
                    s = K[t, j, b]
                    for c in range(j + 1, nu):
                        s -= L[t, c, j] * K[t, c, b]
                    K[t, j, b] = s / L[t, j, j]
            for a in range(nX):
                for b in range(nX):
                    s = 0.0
                    for j in range(nu):
                        s += Qxv[a, j] * K[t, j, b]
                    Qxx[a, b] += s
        for a in range(nX):
            for b in range(a + 1):
                s = 0.5 * (Qxx[a, b] + Qxx[b, a])
                V[a, b] = s
                V[b, a] = s
    return -1


@_jit.njit
def _direction(A: np.ndarray, B: np.ndarray, K: np.ndarray, L: np.ndarray, rptr: np.ndarray, gptr: np.ndarray,
               sgn: np.ndarray, cidx: np.ndarray, cval: np.ndarray, grad: np.ndarray, rp: np.ndarray, sig: np.ndarray,
               s: np.ndarray, lam: np.ndarray, inv: np.ndarray, ds_a: np.ndarray, dl_a: np.ndarray, centre_mu: float,
               corrector: bool, N: int, dz: np.ndarray, ds: np.ndarray, dl: np.ndarray, sx: tuple, su: tuple,
               sa: tuple) -> tuple:
    r"""One direction on the factors of :func:`_factor`, with :math:`\tilde s = \lambda / \Sigma` (``s`` where the
    weight is not capped) and :math:`r_c / \tilde s` of the predictor (:math:`r_c = s \lambda`) or, if
    ``corrector``, of the corrector (:math:`r_c = s \lambda + ds_a\, d\lambda_a - \sigma\mu`, ``centre_mu``
    :math:`= \sigma\mu`):

    the gradient :math:`g = \nabla + G^T (\Sigma r_p - r_c / \tilde s)`; backwards from :math:`s_{T+1} = 0`,

    .. math:: q^v_t = g^v_t + B_t^T s_{t+1}, \quad k_t = -(Q^{vv}_t)^{-1} q^v_t, \quad
              s_t = g^X_t + A_t^T s_{t+1} + K_t^T q^v_t,

    forwards :math:`X_0 = 0`, :math:`v_t = K_t X_t + k_t`, :math:`X_{t+1} = A_t X_t + B_t v_t`; then
    :math:`ds = -r_p - G\,dz`, :math:`d\lambda = \Sigma (G\,dz + r_p) - r_c / \tilde s`, stage by stage in the two
    sweeps. ``dz`` is a ``(T+1, nZ)`` stage array (``dz[t, nX:] = 0`` for ``t >= N``); ``inv`` ``(3, m)`` holds
    :math:`1 / \tilde s, 1 / s, 1 / \lambda` (:func:`_residuals`: no division here), ``sgn`` the sign of each slack's
    row (:math:`G z` of slack ``k`` is ``sgn[k]`` :math:`a_r^T z`); the other arguments as in :func:`_factor`.
    Returns the largest steps keeping :math:`s` and :math:`\lambda` nonnegative (inf if none binds) and, for the
    predictor, :math:`\sum (s + \alpha ds)(\lambda + \alpha d\lambda)` at :math:`\alpha = \min(1, \text{steps})`."""
    T = dz.shape[0] - 1
    nX, nu, nA = len(sx), len(su), len(sa)
    nZ = nX + nu
    p = cidx.shape[1]
    gt = np.zeros(nZ)
    sv = np.zeros(nX)
    sn = np.zeros(nX)
    qv = np.zeros(nu)
    xt = np.zeros(nX)
    xn = np.zeros(nX)
    for t in range(T, -1, -1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        nxt = t < T
        for i in range(nZ):
            gt[i] = grad[t, i]
        for r in range(rptr[t], rptr[t + 1]):
            w = 0.0
            for k in range(gptr[r], gptr[r + 1]):
                rc = s[k] * lam[k]
                if corrector:
                    rc += ds_a[k] * dl_a[k] - centre_mu
                dl[k] = rc * inv[0, k]  # r_c / s~, kept in dl until the forward sweep
                w += sgn[k] * (sig[k] * rp[k] - dl[k])
            for i in range(p):
                gt[cidx[r, i]] += cval[r, i] * w
        for a in range(nX):
            acc = gt[a]
            if nxt and a < nA:
                for c in range(nA):
                    acc += A[ia, c, a] * sv[c]
            sn[a] = acc
        if t < N:
            for j in range(nu):
                acc = gt[nX + j]
                if nxt:
                    for c in range(nX):
                        acc += B[ib, c, j] * sv[c]
                qv[j] = acc
            for j in range(nu):
                acc = -qv[j]
                for c in range(j):
                    acc -= L[t, j, c] * dz[t, nX + c]
                dz[t, nX + j] = acc / L[t, j, j]
            for j in range(nu - 1, -1, -1):
                acc = dz[t, nX + j]
                for c in range(j + 1, nu):
                    acc -= L[t, c, j] * dz[t, nX + c]
                dz[t, nX + j] = acc / L[t, j, j]
            for a in range(nX):
                acc = 0.0
                for j in range(nu):
                    acc += K[t, j, a] * qv[j]
                sn[a] += acc
        else:
            for j in range(nu):
                dz[t, nX + j] = 0.0
        for a in range(nX):
            sv[a] = sn[a]
    worst_s = 0.0  # the largest -ds / s and -d lambda / lambda: the steps are their inverses
    worst_l = 0.0
    for a in range(nX):
        xt[a] = 0.0
    for t in range(T + 1):
        ia = t if A.shape[0] > 1 else 0
        ib = t if B.shape[0] > 1 else 0
        for a in range(nX):
            dz[t, a] = xt[a]
        if t < N:
            for j in range(nu):
                acc = dz[t, nX + j]
                for a in range(nX):
                    acc += K[t, j, a] * xt[a]
                dz[t, nX + j] = acc
        for r in range(rptr[t], rptr[t + 1]):
            az = 0.0
            for i in range(p):
                az += cval[r, i] * dz[t, cidx[r, i]]
            for k in range(gptr[r], gptr[r + 1]):
                acc = sgn[k] * az
                ds[k] = -rp[k] - acc
                dl[k] = sig[k] * (acc + rp[k]) - dl[k]
                worst_s = max(worst_s, -ds[k] * inv[1, k])
                worst_l = max(worst_l, -dl[k] * inv[2, k])
        if t < T:
            for a in range(nX):
                acc = 0.0
                if a < nA:
                    for b in range(nA):
                        acc += A[ia, a, b] * xt[b]
                if t < N:
                    for j in range(nu):
                        acc += B[ib, a, j] * dz[t, nX + j]
                xn[a] = acc
            for a in range(nX):
                xt[a] = xn[a]
    step_s = 1.0 / worst_s if worst_s > 0.0 else np.inf
    step_l = 1.0 / worst_l if worst_l > 0.0 else np.inf
    m = ds.shape[0]
    mu_aff = 0.0
    if not corrector:
        alpha = min(1.0, step_s, step_l)
        for k in range(m):
            mu_aff += (s[k] + alpha * ds[k]) * (lam[k] + alpha * dl[k])
    return step_s, step_l, mu_aff


@_jit.njit
def _residuals(A: np.ndarray, B: np.ndarray, H: np.ndarray, kst: np.ndarray, gptr: np.ndarray, sgn: np.ndarray,
               cidx: np.ndarray, cval: np.ndarray, q: np.ndarray, b: np.ndarray, z: np.ndarray, s: np.ndarray,
               lam: np.ndarray, sigma_max: float, N: int, grad: np.ndarray, nu_eq: np.ndarray, rp: np.ndarray,
               sig: np.ndarray, inv: np.ndarray, out: np.ndarray, sx: tuple, su: tuple, sa: tuple) -> None:
    r"""The residuals of the iterate ``(z, s, lambda)`` and the norms of the stopping test, in one pass.

    ``grad`` :math:`= H z + q + G^T \lambda` (stage arrays); the multipliers :math:`\nu_t` of the dynamics rows
    :math:`X_{t+1} - A_t X_t - B_t v_t = 0` that make the stationarity in the states exact, backwards,
    :math:`\nu_{t-1} = A_t^T \nu_t - \nabla^X_t` (:math:`\nu_T = 0`; ``nu_eq`` ``(T, nX)``), and the remaining
    stationarity residual in the inputs :math:`r^v_t = \nabla^v_t - B_t^T \nu_t`; :math:`r_p = G z + s - b`;
    :math:`\Sigma = \min(\lambda / s, \Sigma_{max})` and ``inv`` :math:`= (\Sigma / \lambda, 1 / s, 1 / \lambda)`
    (:math:`\Sigma / \lambda = 1 / \tilde s`, see :func:`_direction`); the rows as in :func:`_factor` and
    :func:`_direction`, ``kst`` the stage of each. ``out``: the largest :math:`|r_p|, |G z|, |s|, |b|, |r^v|,
    |H z|, |q|, |G^T \lambda|, |\lambda|`, then :math:`z^T H z, q^T z, b^T \lambda, s^T \lambda`.
    """
    T = grad.shape[0] - 1
    nX, nu, nA = len(sx), len(su), len(sa)
    nZ = nX + nu
    mr, p = cidx.shape
    for t in range(T + 1):
        for i in range(nZ):
            grad[t, i] = 0.0
    n_rp = n_gz = n_s = n_b = n_l = bl = sl = 0.0
    for r in range(mr):
        t = kst[r]
        az = 0.0
        for i in range(p):
            az += cval[r, i] * z[t, cidx[r, i]]
        lr = 0.0
        for k in range(gptr[r], gptr[r + 1]):
            lr += sgn[k] * lam[k]
        for i in range(p):
            grad[t, cidx[r, i]] += cval[r, i] * lr
        n_gz = max(n_gz, abs(az))
        for k in range(gptr[r], gptr[r + 1]):
            lk = lam[k]
            rp[k] = sgn[k] * az + s[k] - b[k]
            i_s = 1.0 / s[k]
            i_l = 1.0 / lk
            sig[k] = min(lk * i_s, sigma_max)
            inv[0, k] = sig[k] * i_l
            inv[1, k] = i_s
            inv[2, k] = i_l
            n_rp = max(n_rp, abs(rp[k]))
            n_s = max(n_s, abs(s[k]))
            n_b = max(n_b, abs(b[k]))
            n_l = max(n_l, abs(lk))
            bl += b[k] * lk
            sl += s[k] * lk
    n_gt = n_hz = n_q = zhz = qz = 0.0
    for t in range(T + 1):
        for i in range(nZ):
            n_gt = max(n_gt, abs(grad[t, i]))
            acc = 0.0
            for j in range(nZ):
                acc += H[t, i, j] * z[t, j]
            n_hz = max(n_hz, abs(acc))
            n_q = max(n_q, abs(q[t, i]))
            zhz += z[t, i] * acc
            qz += q[t, i] * z[t, i]
            grad[t, i] += acc + q[t, i]
    for t in range(T, 0, -1):
        ia = t if A.shape[0] > 1 else 0
        for a in range(nX):
            acc = -grad[t, a]
            if t < T and a < nA:
                for c in range(nA):
                    acc += A[ia, c, a] * nu_eq[t, c]
            nu_eq[t - 1, a] = acc
    n_rv = 0.0
    for t in range(N):
        ib = t if B.shape[0] > 1 else 0
        for j in range(nu):
            acc = grad[t, nX + j]
            if t < T:
                for c in range(nX):
                    acc -= B[ib, c, j] * nu_eq[t, c]
            n_rv = max(n_rv, abs(acc))
    out[0], out[1], out[2], out[3], out[4] = n_rp, n_gz, n_s, n_b, n_rv
    out[5], out[6], out[7], out[8] = n_hz, n_q, n_gt, n_l
    out[9], out[10], out[11], out[12] = zhz, qz, bl, sl


@_jit.njit
def _advance(z: np.ndarray, dz: np.ndarray, s: np.ndarray, ds: np.ndarray, lam: np.ndarray, dl: np.ndarray,
             alpha: float) -> None:
    """``(z, s, lambda) += alpha (dz, ds, d lambda)``, in place."""
    T1, nZ = z.shape
    for t in range(T1):
        for i in range(nZ):
            z[t, i] += alpha * dz[t, i]
    for k in range(s.shape[0]):
        s[k] += alpha * ds[k]
        lam[k] += alpha * dl[k]


def _inf(v: np.ndarray) -> float:
    return float(np.abs(v).max()) if v.size else 0.0


# ---------------------------------------------------------------------------- the solver
class RiccatiIPM(ProgrammeChecks):
    r"""A stage-wise :class:`~workbench.convex.QuadraticProgramme` solved by a Riccati-factored interior point;
    the interface of :class:`~workbench.structured_qp.PIQPProgramme`.

    Parameters
    ----------
    qp : QuadraticProgramme
        The ``"sparse"`` programme of :func:`~workbench.convex.lifted_programme` (time-varying dynamics
        included), whose objective does not couple stages (refused: ``D != 0`` with relative degree ``r > 0``)
        and whose constraint rows each involve one stage: the variables of one time, plus the input of the
        time before (input, rate and output bounds; stage-wise general inequalities). Another family raises
        ``ArgumentError`` naming it.
    solver_options : dict, optional
        ``eps_abs``, ``eps_rel``, ``eps_duality_gap_abs``, ``eps_duality_gap_rel`` (PIQP's defaults,
        :data:`DEFAULTS`) and ``max_iter`` (60); another name is refused.
    allow_python : bool
        Run the kernels' Python functions without numba (slow: for tests); otherwise ``CapabilityError``.

    Attributes
    ----------
    build_time, compile_time : float
        The stage data's extraction (s); the first solve's wall time (compilation or the disk cache's load).
    iterations_ : int
        Interior-point iterations of the last solve.
    delegations_ : int
        Solves handed to PIQP (:class:`~workbench.structured_qp.PIQPProgramme`); ``last_delegation_`` says why.
    """

    solver = "RICCATI_IPM"

    def __init__(self, qp: QuadraticProgramme, solver_options: dict | None = None, allow_python: bool = False) -> None:
        owner = "RiccatiIPM"
        t0 = time.perf_counter()
        self.compiled = compiled()
        if not self.compiled and not allow_python:
            raise CapabilityError(f"{owner}: the interior point's kernels need numba (not installed, or WORKBENCH_NO_JIT"
                                  " is set); use PIQPProgramme")
        self.options = self._checked_options(owner, solver_options or {})
        k = (lambda f: f) if self.compiled else (lambda f: f.py_func)
        self._factor, self._direction = k(_factor), k(_direction)
        self._residuals, self._advance = k(_residuals), k(_advance)
        self.qp = qp
        if qp.formulation != "sparse":
            raise ArgumentError(f"{owner}: qp must be the 'sparse' formulation of lifted_programme (z = (du, dx));"
                                f" got {qp.formulation!r}")
        if qp.A_eq is None or qp.A_eq.shape[0] == 0:
            raise ArgumentError(f"{owner}: the programme has no dynamics rows (a plant without states): use PIQP")
        n, n_in = qp.n, qp.n_input
        N = int(qp.z_time[n_in - 1]) + 1 if n_in else 0
        if N == 0 or n_in % N:
            raise ArgumentError(f"{owner}: cannot read the trial's inputs from the programme ({n_in} input variables)")
        nu = n_in // N
        T = int(qp.z_time[-1])
        nx = (n - n_in) // T if T > 0 else 0
        if T <= 0 or nx * T != n - n_in or qp.A_eq.shape[0] != T * nx:
            raise ArgumentError(f"{owner}: the programme's states ({n - n_in} variables, {qp.A_eq.shape[0]} dynamics rows)"
                                f" are not T x nx of lifted_programme")
        self.N, self.T, self.nx, self.nu = N, T, nx, nu
        j = np.arange(n)
        is_in = j < n_in
        st = np.where(is_in, j // nu, (j - n_in) // max(nx, 1) + 1)  # the stage of every variable
        # the constraint rows first: do any of them need the previous input as a state?
        fams = []
        aug = False
        for fam in qp.families:
            A = sp.csr_matrix(fam.A)
            if A.shape[1] != n:
                raise ArgumentError(f"{owner}: the {fam.name} family has {A.shape[1]} columns; the programme {n}")
            rows = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
            cols = A.indices
            t_row = np.zeros(A.shape[0], dtype=np.int64)
            np.maximum.at(t_row, rows, st[cols])
            same = st[cols] == t_row[rows]
            prev = is_in[cols] & (st[cols] == t_row[rows] - 1)
            if not np.all(same | prev):
                bad = int(rows[np.argmax(~(same | prev))])
                raise ArgumentError(f"{owner}: the {fam.name} family is not stage-wise (its row {bad} couples variables"
                                    " of times more than one apart, or a state with an earlier time): use PIQP or cvxpy")
            aug = aug or bool(np.any(prev & ~same))
            fams.append((fam, A, rows, cols, t_row, same))
        nX = nx + (nu if aug else 0)
        nZ = nX + nu
        self.nX, self.nZ, self.augmented = nX, nZ, aug
        self._st = st
        self._loc = np.where(is_in, nX + j % nu, (j - n_in) % max(nx, 1))  # the place in its stage vector
        self._stage_dynamics(owner, qp, aug)
        self._stage_objective(owner, qp)
        # the constraint rows a_r^T Z_t with a finite side, and one slack per finite side: -a^T Z + s = -(l - o)
        # (sign -1) and a^T Z + s = h - o (sign +1), the lower first
        kst, coef, fin = [], [], []
        for fam, A, rows, cols, t_row, same in fams:
            loc = np.where(same, self._loc[cols], nx + cols % nu)
            dense = np.zeros((A.shape[0], nZ))
            np.add.at(dense, (rows, loc), A.data)
            fin_l, fin_h = np.isfinite(fam.lower), np.isfinite(fam.upper)
            g_rows = np.flatnonzero(fin_l | fin_h)
            kst.append(t_row[g_rows])
            coef.append(dense[g_rows])
            fin.append((fam, g_rows, fin_l[g_rows], fin_h[g_rows]))
        kst = np.concatenate(kst) if kst else np.zeros(0, dtype=np.int64)
        has_lo = np.concatenate([f[2] for f in fin]) if fin else np.zeros(0, dtype=bool)
        has_hi = np.concatenate([f[3] for f in fin]) if fin else np.zeros(0, dtype=bool)
        # sorted by stage (the rows of stage t at rptr[t]:rptr[t+1], their slacks at gptr[r]:gptr[r+1])
        perm = np.argsort(kst, kind="stable")
        new_pos = np.empty(perm.size, dtype=np.int64)
        new_pos[perm] = np.arange(perm.size)
        lo_s, hi_s = has_lo[perm], has_hi[perm]
        self._gptr = np.concatenate([[0], np.cumsum(lo_s.astype(np.int64) + hi_s)]).astype(np.int64)
        m = int(self._gptr[-1])
        sgn = np.ones(m)
        sgn[self._gptr[:-1][lo_s]] = -1.0
        self._sgn = sgn
        self._sides, off = [], 0
        for fam, g_rows, fl, fh in fin:
            gi = new_pos[off + np.arange(g_rows.size)]
            off += g_rows.size
            self._sides.append((fam, g_rows[fl], self._gptr[gi[fl]], g_rows[fh], self._gptr[gi[fh]] + fl[fh]))
        self.m = m
        self._kst = np.ascontiguousarray(kst[perm], dtype=np.int64)
        self._rptr = np.searchsorted(self._kst, np.arange(T + 2)).astype(np.int64)
        dense = (np.concatenate(coef) if coef else np.zeros((0, nZ)))[perm]
        # each row's nonzero coefficients first (places and values, zero-padded to the longest row)
        nz = dense != 0.0
        p = max(int(nz.sum(axis=1).max(initial=0)), 1)
        order = np.argsort(~nz, axis=1, kind="stable")[:, :p]
        self._cidx = np.ascontiguousarray(order, dtype=np.int64)
        self._cval = np.ascontiguousarray(np.take_along_axis(dense, order, axis=1), dtype=float)
        # the leading block of the transitions that is nonzero (the previous input has no dynamics of its own)
        used = np.flatnonzero(np.any(self._A != 0.0, axis=(0, 1)) | np.any(self._A != 0.0, axis=(0, 2)))
        nA = int(used.max()) + 1 if used.size else 0
        self._sizes = ((0,) * nX, (0,) * nu, (0,) * nA)
        self._K = np.zeros((N, nu, nX))
        self._L = np.zeros((N, nu, nu))
        self._fallback = None
        self.delegations_ = 0
        self.last_delegation_: str | None = None
        self.iterations_ = 0
        self.build_time = time.perf_counter() - t0
        self.compile_time: float | None = None

    @staticmethod
    def _checked_options(owner: str, options: dict) -> dict:
        out = dict(DEFAULTS)
        for key, value in dict(options).items():
            if key not in DEFAULTS:
                raise ArgumentError(f"{owner}: unknown setting {key!r}; known: {', '.join(sorted(DEFAULTS))}")
            if key == "max_iter":
                if isinstance(value, bool) or not isinstance(value, int | np.integer):
                    raise ArgumentTypeError(f"{owner}: max_iter must be an int; got {type(value).__name__}")
                if value < 1:
                    raise OutOfRangeError(f"{owner}: max_iter must be >= 1; got {value}")
            elif not (isinstance(value, int | float | np.floating) and value > 0 and np.isfinite(value)):
                raise OutOfRangeError(f"{owner}: {key} must be a positive number; got {value!r}")
            out[key] = value
        return out

    def _stage_dynamics(self, owner: str, qp: QuadraticProgramme, aug: bool) -> None:
        r"""``A_t``, ``B_t`` from the rows :math:`\Delta x(t+1) - A_t \Delta x(t) - B_t \Delta u(t) = 0` of ``A_eq``,
        with the previous input :math:`w_{t+1} = v_t` appended to the state when ``aug``."""
        N, T, nx, nu, nX, n_in = self.N, self.T, self.nx, self.nu, self.nX, qp.n_input
        E = sp.coo_matrix(qp.A_eq)
        t, a = E.row // nx, E.row % nx
        col_st, col_loc = self._st[E.col], self._loc[E.col]
        is_in = E.col < n_in
        ident = ~is_in & (col_st == t + 1)
        on_a = ~is_in & (col_st == t)
        on_b = is_in & (col_st == t)
        if not np.all(ident | on_a | on_b):
            raise ArgumentError(f"{owner}: A_eq is not the dynamics of lifted_programme (a row couples other times)")
        eye = np.zeros((T, nx, nx))
        np.add.at(eye, (t[ident], a[ident], col_loc[ident]), E.data[ident])
        if not np.array_equal(eye, np.broadcast_to(np.eye(nx), eye.shape)):
            raise ArgumentError(f"{owner}: A_eq is not the dynamics of lifted_programme (dx(t+1) without coefficient 1)")
        Aa = np.zeros((T, nX, nX))
        np.add.at(Aa, (t[on_a], a[on_a], col_loc[on_a]), -E.data[on_a])
        nB = min(N, T)
        Ba = np.zeros((nB, nX, nu))
        sel = on_b & (t < nB)
        np.add.at(Ba, (t[sel], a[sel], col_loc[sel] - nX), -E.data[sel])
        if aug:
            Ba[:, nx:, :] = np.eye(nu)
        if T > 1 and self._time_invariant(Aa):
            Aa[0] = Aa[1]  # A_0 acts on X_0 = 0 only: one block when the others agree
        self._A, self._B = _compact(Aa), _compact(Ba)

    def _stage_objective(self, owner: str, qp: QuadraticProgramme) -> None:
        """The stage blocks ``H_t`` of ``P``; refuses an objective that couples two stages."""
        P = sp.coo_matrix(qp.P)
        sr, sc = self._st[P.row], self._st[P.col]
        if np.any(sr != sc):
            raise ArgumentError(f"{owner}: the objective couples the input of one time with the state of another (a plant"
                                " with D != 0 and relative degree r > 0): not a stage cost; use PIQP")
        H = np.zeros((self.T + 1, self.nZ, self.nZ))
        np.add.at(H, (sr, self._loc[P.row], self._loc[P.col]), P.data)
        self._H = H

    # ------------------------------------------------------------------ solving
    def _data(self, u: np.ndarray, e: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        r"""The scale :math:`\sigma` (as :meth:`PIQPProgramme._data`), the linear term as a stage array and the
        rows' sides ``b``, both divided by :math:`\sigma`."""
        qp = self.qp
        m = qp.target(u, e)
        b = np.empty(self.m)
        sides = []
        for fam, lo_rows, lo_idx, hi_rows, hi_idx in self._sides:
            o = fam.offset(u, e)
            lo, hi = fam.lower - o, fam.upper - o
            b[lo_idx], b[hi_idx] = -lo[lo_rows], hi[hi_rows]
            sides.append((None, lo, None, hi))
        sigma = self.scale_of(m, sides)
        sigma = bounded_scale(sigma, _inf(b))
        q = np.zeros((self.T + 1, self.nZ))
        q[self._st, self._loc] = qp.linear(u, e) / sigma
        b /= sigma
        return sigma, q, b

    def solve(self, u: np.ndarray, e: np.ndarray) -> Solution:
        r"""The optimum for ``(u_k, e_k)`` (:math:`z = \sigma \hat z`, the multipliers :math:`\sigma \hat\lambda`, as
        :meth:`PIQPProgramme.solve`); handed to PIQP when the interior point does not converge."""
        t0 = time.perf_counter()
        first = self.compile_time is None
        sigma, q, b = self._data(u, e)
        self.scale_ = sigma
        out = self._ipm(q, b)
        if isinstance(out, str):
            return self._delegate(u, e, out)
        Z, lam, nu_eq = out
        qp = self.qp
        z = sigma * Z[self._st, self._loc]
        nu = sigma * nu_eq[:, : self.nx].reshape(-1)
        mult = {}
        for fam, lo_rows, lo_idx, hi_rows, hi_idx in self._sides:
            lam_l, lam_h = np.zeros(fam.lower.size), np.zeros(fam.upper.size)
            lam_l[lo_rows], lam_h[hi_rows] = sigma * lam[lo_idx], sigma * lam[hi_idx]
            mult[fam.name] = (lam_l, lam_h)
        wall = time.perf_counter() - t0
        if first:
            self.compile_time = wall
        return Solution(qp, u, e, z, nu, mult, "optimal", wall, wall)

    def _delegate(self, u: np.ndarray, e: np.ndarray, reason: str) -> Solution:
        """This trial on PIQP (set up on the first delegation), which diagnoses an infeasibility."""
        from .structured_qp import PIQPProgramme

        self.delegations_ += 1
        self.last_delegation_ = reason
        if self._fallback is None:
            self._fallback = PIQPProgramme(self.qp)
        return self._fallback.solve(u, e)

    @staticmethod
    def _time_invariant(Aa: np.ndarray) -> bool:
        """Whether the transitions from ``t = 1`` on share one matrix (``A_0`` acts on ``X_0 = 0`` only)."""
        return bool(np.array_equal(Aa[1:], np.broadcast_to(Aa[1], Aa[1:].shape)))

    def _ipm(self, q: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
        """Mehrotra's predictor-corrector on the scaled data (see the module docstring): ``(Z, lambda, nu)`` as stage
        arrays, or the reason it stopped without an optimum."""
        opt = self.options
        A, B, H, kst, cidx, cval, N = self._A, self._B, self._H, self._kst, self._cidx, self._cval, self.N
        gptr, sgn = self._gptr, self._sgn
        K, L, rptr, sizes = self._K, self._L, self._rptr, self._sizes
        m = self.m
        shape = q.shape
        Z, dZ, grad = np.zeros(shape), np.zeros(shape), np.empty(shape)
        rp, sig, ds_a, dl_a, ds, dl = (np.zeros(m) for _ in range(6))
        inv = np.zeros((3, m))
        nu_eq = np.zeros((self.T, self.nX))
        st = np.zeros(13)
        s, lam = np.ones(m), np.ones(m)

        def residuals() -> None:
            self._residuals(A, B, H, kst, gptr, sgn, cidx, cval, q, b, Z, s, lam, SIGMA_MAX, N, grad, nu_eq, rp, sig,
                            inv, st, *sizes)

        def direction(corrector: bool, centre_mu: float, ds_: np.ndarray, dl_: np.ndarray) -> tuple:
            return self._direction(A, B, K, L, rptr, gptr, sgn, cidx, cval, grad, rp, sig, s, lam, inv, ds_a, dl_a,
                                   centre_mu, corrector, N, dZ, ds_, dl_, *sizes)

        # the starting point (Nocedal and Wright, section 16.6): the affine step from z = 0, s = lambda = 1, with
        # s + ds and lambda + d lambda moved to at least 1
        residuals()
        if self._factor(A, B, H, rptr, gptr, cidx, cval, sig, N, K, L, *sizes) >= 0:
            return "a stage's Hessian is not positive definite at the starting point"
        direction(False, 0.0, ds_a, dl_a)
        Z[:] = dZ
        s[:] = np.maximum(1.0, np.abs(s + ds_a))
        lam[:] = np.maximum(1.0, np.abs(lam + dl_a))
        for it in range(int(opt["max_iter"])):
            self.iterations_ = it
            residuals()
            n_rp, n_gz, n_s, n_b, n_rv, n_hz, n_q, n_gt, n_l, zhz, qz, bl, sl = st
            p_ok = n_rp <= opt["eps_abs"] + opt["eps_rel"] * max(n_gz, n_s, n_b)
            d_ok = n_rv <= opt["eps_abs"] + opt["eps_rel"] * max(n_hz, n_q, n_gt)
            gap_ok = abs(zhz + qz + bl) <= opt["eps_duality_gap_abs"] + opt["eps_duality_gap_rel"] * max(
                abs(zhz), abs(qz), abs(bl))
            if p_ok and d_ok and gap_ok:
                return Z, lam, nu_eq
            if n_l > DIVERGENCE:
                return f"the multipliers diverge (iteration {it}): the programme looks infeasible"
            mu = sl / m if m else 0.0
            # the barrier weights are capped at SIGMA_MAX (beyond it the Schur complements of the factorisation lose
            # the weights' digits, eps Sigma > R); a capped row takes s~ = lambda / Sigma for s in the Newton system
            if self._factor(A, B, H, rptr, gptr, cidx, cval, sig, N, K, L, *sizes) >= 0:
                return f"a stage's Hessian lost positive definiteness at iteration {it}"
            _, _, mu_aff = direction(False, 0.0, ds_a, dl_a)  # predictor (affine scaling)
            centre = (mu_aff / m / mu) ** 3 if mu > 0 else 0.0
            step_s, step_l, _ = direction(True, centre * mu, ds, dl)  # corrector
            alpha = min(1.0, TAU * min(step_s, step_l))
            if alpha < 1e-10:
                return f"the step vanished at iteration {it}"
            self._advance(Z, dZ, s, ds, lam, dl, alpha)
        return f"no convergence within max_iter = {opt['max_iter']} iterations"
