"""The unconstrained norm-optimal trial against a bare compiled Riccati sweep (issue 14's yardstick).

Run by hand: ``.venv/bin/python benchmarks/riccati.py [--quick] [--ipm]``. The plant is the one of
``benchmarks/noilc.py`` (1/(s+1)^3 sampled at 10 ms: 3 states, one input, relative degree 1), Q = 1,
R = 1e-3. Timed per trial (the factorisation is design work, never timed here), the smallest of several
repeats (CPU time, single-threaded work):

* the yardstick: a minimal numba sweep written below for this SISO plant (constant weights, gains
  precomputed by the backward Riccati recursion, only the backward feed-forward and forward sweeps timed;
  it returns du and the states, no multipliers);
* ``NormOptimal(...).update`` as the workbench runs it (today's solver for the unconstrained trial; when
  it is the banded KKT solve, also the same update with :class:`workbench.riccati.RiccatiSweep` swapped in);
* ``BandedKKT.solve`` and ``RiccatiSweep.solve`` on the same sparse programme.

``--ipm`` adds the measurement of issue 14's question: would a Riccati-based interior point for
box-bounded inputs beat PIQP? One Newton step factored by the backward recursion (the barrier's diagonal
added to R), times 15 iterations, against ``piqp.SparseSolver`` on the same QP.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import workbench as wb
from workbench.convex import BandedKKT, block_weights, lifted_programme
from workbench.riccati import RiccatiSweep

PLANT = wb.Plant.from_tf([1.0], [1.0, 3.0, 3.0, 1.0]).discretize(0.01)
Q_WEIGHT, R_WEIGHT = 1.0, 1e-3
LIMIT = 2.0  # issue 14: the unconstrained trial at N = 1e5 at most 2x the numba Riccati sweep


# ---------------------------------------------------------------------------- the yardstick
def _yardstick_kernels():
    """The minimal sweep: a SISO plant ``(A, b, c)``, ``x(t+1) = A x(t) + b v(t)``, ``dy(i) = c x(i+1)``
    (relative degree 1), cost ``sum q (e_i - dy_i)^2 + rho v_i^2``; ``K``, ``P``, ``h`` precomputed."""
    import numba

    @numba.njit(cache=False, nogil=True)
    def gains(A, b, c, q, rho, N):
        nx = A.shape[0]
        P = np.zeros((N + 1, nx, nx))  # P[t] for t = 1..N (P[N] the last state's), P_{N+1} = 0
        K = np.zeros((N, nx))
        h = np.zeros(N)  # H_vv
        Pn = np.outer(c, c) * q
        P[N] = Pn
        for t in range(N - 1, -1, -1):
            Pb = Pn @ b
            hvv = rho + b @ Pb
            PA = Pn @ A
            hvx = b @ PA
            K[t] = -hvx / hvv
            h[t] = hvv
            Pt = A.T @ PA + np.outer(hvx, K[t])
            if t >= 1:
                Pt += q * np.outer(c, c)
            Pn = 0.5 * (Pt + Pt.T)
            P[t] = Pn
        return P, K, h

    @numba.njit(cache=False, nogil=True)
    def sweep(A, b, c, q, K, h, e, v, x):
        N = e.size
        nx = A.shape[0]
        p = np.zeros(nx)
        pn = np.zeros(nx)
        for a in range(nx):  # p_N = -c q e_{N-1}
            p[a] = -c[a] * q * e[N - 1]
        for t in range(N - 1, -1, -1):
            gv = 0.0
            for a in range(nx):
                gv += b[a] * p[a]
            v[t] = -gv / h[t]
            for a in range(nx):
                s = K[t, a] * gv
                for m in range(nx):
                    s += A[m, a] * p[m]
                if t >= 1:
                    s -= c[a] * q * e[t - 1]
                pn[a] = s
            for a in range(nx):
                p[a] = pn[a]
        xt = np.zeros(nx)
        for t in range(N):
            s = v[t]
            for a in range(nx):
                s += K[t, a] * xt[a]
            v[t] = s
            for a in range(nx):
                w = b[a] * s
                for m in range(nx):
                    w += A[a, m] * xt[m]
                x[t, a] = w
            for a in range(nx):
                xt[a] = x[t, a]

    return gains, sweep


def _best(fn, repeats: int) -> float:
    """The smallest of ``repeats`` CPU-time measurements of ``fn()`` (after one untimed call): CPU time, so
    that the other processes of a loaded machine do not count."""
    fn()
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def measure(N: int, repeats: int) -> dict:
    """All timings of one trial length: per-trial seconds of each path and the agreement of their du."""
    gains, sweep = _yardstick_kernels()
    A, B, C = (np.ascontiguousarray(PLANT.A), np.ascontiguousarray(PLANT.B[:, 0]), np.ascontiguousarray(PLANT.C[0]))
    lifted = wb.lift(PLANT, N)
    assert lifted.r == 1
    rng = np.random.default_rng(N)
    u = rng.standard_normal((N, 1))
    e = np.sin(2 * np.pi * np.arange(N) / N)[:, None] + 0.01 * rng.standard_normal((N, 1))
    uv, ev = u[:, 0].copy(), e[:, 0].copy()

    _, K, h = gains(A, B, C, Q_WEIGHT, R_WEIGHT, N)
    v, x = np.empty(N), np.empty((N, A.shape[0]))
    t_yard = _best(lambda: sweep(A, B, C, Q_WEIGHT, K, h, ev, v, x), repeats)
    du_yard = v.copy()

    op = wb.NormOptimal(Q=Q_WEIGHT, R=R_WEIGHT).design(lifted)
    solver_name = type(op._solver).__name__ if op._solver is not None else op.method_
    t_update = _best(lambda: op.update(u, e), repeats)
    du_update = op.update(u, e)[:, 0] - uv

    Qb = block_weights("bench", "Q", Q_WEIGHT, N, 1, definite=False)
    Rb = block_weights("bench", "R", R_WEIGHT, N, 1, definite=True)
    qp = lifted_programme(lifted, Qb, Rb, None, "sparse", lambda Y, Eu: [])
    banded = BandedKKT(qp)
    t_banded = _best(lambda: banded.solve(uv, ev), repeats)
    sol_b = banded.solve(uv, ev)
    ricc = RiccatiSweep(qp, lifted, Qb, Rb)
    t_ricc = _best(lambda: ricc.solve(uv, ev), repeats)
    sol_r = ricc.solve(uv, ev)

    out = {"N": N, "yardstick": t_yard, "update": t_update, "update_solver": solver_name, "banded": t_banded,
           "riccati": t_ricc, "banded_factor": banded.factor_time, "riccati_factor": ricc.factor_time,
           "compiled": ricc.compiled}
    scale = np.abs(du_yard).max()
    out["err_update"] = float(np.abs(du_update - du_yard).max() / scale)
    out["err_banded"] = float(np.abs(qp.input_of(sol_b.z) - du_yard).max() / scale)
    out["err_riccati"] = float(np.abs(qp.input_of(sol_r.z) - du_yard).max() / scale)
    if N <= 20000:  # the certificate costs more than a solve: only where it is cheap
        out["cert_riccati"] = sol_r.certificate.max_residual
        out["cert_banded"] = sol_b.certificate.max_residual
    if solver_name == "BandedKKT":  # not wired yet: the same update with the sweep swapped in
        op._solver = ricc
        out["update_swapped"] = _best(lambda: op.update(u, e), repeats)
        out["err_swapped"] = float(np.abs(op.update(u, e)[:, 0] - uv - du_yard).max() / scale)
    return out


def _ms(t: float) -> str:
    return f"{1e3 * t:.3g} ms"


def ratios(quick: bool) -> list[dict]:
    """Issue 14's rows: the update, BandedKKT and RiccatiSweep each over the yardstick, N = 1e3, 1e4, 1e5
    (quick: 1e3, 1e4; the limit then applies at the largest N measured)."""
    sizes = (1000, 10000) if quick else (1000, 10000, 100000)
    rows = []
    for N in sizes:
        m = measure(N, repeats=15 if N <= 10000 else 7)
        head = N == sizes[-1]
        limit = LIMIT if head else float("nan")
        yard = f"yardstick {_ms(m['yardstick'])}"
        cert = f", certificate {m['cert_riccati']:.1e}" if "cert_riccati" in m else ""
        rows.append({"target": f"unconstrained update ({m['update_solver']}) / numba Riccati sweep, N = {N:.0e}",
                     "measured": m["update"] / m["yardstick"], "limit": limit, "unit": "x",
                     "detail": f"update {_ms(m['update'])}, {yard}; du agrees to {m['err_update']:.1e}"})
        if "update_swapped" in m:
            rows.append({"target": f"unconstrained update (RiccatiSweep swapped in) / numba Riccati sweep, N = {N:.0e}",
                         "measured": m["update_swapped"] / m["yardstick"], "limit": limit, "unit": "x",
                         "detail": f"update {_ms(m['update_swapped'])}, {yard}; du agrees to {m['err_swapped']:.1e}"})
        rows.append({"target": f"RiccatiSweep.solve / numba Riccati sweep, N = {N:.0e}",
                     "measured": m["riccati"] / m["yardstick"], "limit": float("nan"), "unit": "x",
                     "detail": f"solve {_ms(m['riccati'])} ({'compiled' if m['compiled'] else 'Python'}; factor"
                               f" {_ms(m['riccati_factor'])}), {yard}; du agrees to {m['err_riccati']:.1e}{cert}"})
        rows.append({"target": f"BandedKKT.solve / numba Riccati sweep, N = {N:.0e}",
                     "measured": m["banded"] / m["yardstick"], "limit": float("nan"), "unit": "x",
                     "detail": f"solve {_ms(m['banded'])} (factor {_ms(m['banded_factor'])}), {yard}; du agrees to"
                               f" {m['err_banded']:.1e}"})
    return rows


def _print_table(rows: list[dict]) -> None:
    print(f"{'target':<78} {'measured':>9} {'limit':>6}  detail")
    for r in rows:
        lim = "-" if r["limit"] != r["limit"] else f"{r['limit']:.3g}x"
        print(f"{r['target']:<78} {r['measured']:8.3g}x {lim:>6}  {r['detail']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 1e3 and 1e4 only")
    ap.add_argument("--ipm", action="store_true", help="also the Riccati interior-point estimate against PIQP")
    args = ap.parse_args()
    _print_table(ratios(args.quick))
    if args.ipm:
        ipm_estimate(10000)


def ipm_estimate(N: int) -> None:
    """Placeholder replaced below when the prototype is present."""
    raise SystemExit("the interior-point prototype is not in this version")


if __name__ == "__main__":
    main()
