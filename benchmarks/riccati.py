"""The unconstrained norm-optimal trial against a bare compiled Riccati sweep (issue 14's yardstick).

Run by hand: ``.venv/bin/python benchmarks/riccati.py [--quick] [--ipm]`` (``--ipm``: only the
interior-point estimate, in more detail). The plant is the one of
``benchmarks/noilc.py`` (1/(s+1)^3 sampled at 10 ms: 3 states, one input, relative degree 1), Q = 1,
R = 1e-3. Timed per trial (the factorisation is design work, never timed here), the smallest of several
repeats (CPU time, single-threaded work; the paths timed in turn, round after round):

* the yardstick: a minimal numba sweep written below for this SISO plant (constant weights, gains
  precomputed by the backward Riccati recursion, only the backward feed-forward and forward sweeps timed;
  it returns du and the states, no multipliers);
* ``NormOptimal(...).update`` as the workbench runs it (today's solver for the unconstrained trial; when
  it is the banded KKT solve, also the same update with :class:`workbench.riccati.RiccatiSweep` swapped in);
* ``BandedKKT.solve`` and ``RiccatiSweep.solve`` on the same sparse programme.

The last row is the measurement of issue 14's question: would a Riccati-based interior point for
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


def _interleaved(fns: dict, repeats: int) -> dict:
    """The smallest CPU time of each ``fns[name]()`` over ``repeats`` rounds that call every one in turn: a
    change of load during the run then weighs on every side alike. In each round a path runs once untimed
    just before its timed call, so that it is timed with warm caches, as by consecutive repeats."""
    best = dict.fromkeys(fns, np.inf)
    for _ in range(repeats):
        for name, fn in fns.items():
            fn()
            t0 = time.process_time()
            fn()
            best[name] = min(best[name], time.process_time() - t0)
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
    sweep(A, B, C, Q_WEIGHT, K, h, ev, v, x)
    du_yard = v.copy()

    op = wb.NormOptimal(Q=Q_WEIGHT, R=R_WEIGHT).design(lifted)
    solver_name = type(op._solver).__name__ if op._solver is not None else op.method_
    du_update = op.update(u, e)[:, 0] - uv
    Qb = block_weights("bench", "Q", Q_WEIGHT, N, 1, definite=False)
    Rb = block_weights("bench", "R", R_WEIGHT, N, 1, definite=True)
    qp = lifted_programme(lifted, Qb, Rb, None, "sparse", lambda Y, Eu: [])
    banded = BandedKKT(qp)
    sol_b = banded.solve(uv, ev)
    ricc = RiccatiSweep(qp, lifted, Qb, Rb)
    sol_r = ricc.solve(uv, ev)
    fns = {"yardstick": lambda: sweep(A, B, C, Q_WEIGHT, K, h, ev, v, x), "update": lambda: op.update(u, e),
           "banded": lambda: banded.solve(uv, ev), "riccati": lambda: ricc.solve(uv, ev)}
    swapped = None
    if solver_name == "BandedKKT":  # not wired yet: the same update with the sweep swapped in
        swapped = wb.NormOptimal(Q=Q_WEIGHT, R=R_WEIGHT).design(lifted)
        swapped._solver = RiccatiSweep(swapped.programme_, lifted, Qb, Rb)
        fns["update_swapped"] = lambda: swapped.update(u, e)
    out = _interleaved(fns, repeats)
    out.update({"N": N, "update_solver": solver_name, "banded_factor": banded.factor_time,
                "riccati_factor": ricc.factor_time, "compiled": ricc.compiled})
    scale = np.abs(du_yard).max()
    out["err_update"] = float(np.abs(du_update - du_yard).max() / scale)
    out["err_banded"] = float(np.abs(qp.input_of(sol_b.z) - du_yard).max() / scale)
    out["err_riccati"] = float(np.abs(qp.input_of(sol_r.z) - du_yard).max() / scale)
    if N <= 20000:  # the certificate costs more than a solve: only where it is cheap
        out["cert_riccati"] = sol_r.certificate.max_residual
        out["cert_banded"] = sol_b.certificate.max_residual
    if swapped is not None:
        out["err_swapped"] = float(np.abs(swapped.update(u, e)[:, 0] - uv - du_yard).max() / scale)
    return out


def _ms(t: float) -> str:
    return f"{1e3 * t:.3g} ms"


def ratios(quick: bool) -> list[dict]:
    """Issue 14's rows: the update, BandedKKT and RiccatiSweep each over the yardstick, N = 1e3, 1e4, 1e5
    (quick: 1e3, 1e4; the limit then applies at the largest N measured), and the interior-point estimate
    against PIQP at N = 1e4 (:func:`ipm_estimate`, for information)."""
    sizes = (1000, 10000) if quick else (1000, 10000, 100000)
    tiny = wb.lift(PLANT, 5)  # compile (or load) the kernels first: the factor times below are then the work
    W = block_weights("bench", "W", 1.0, 5, 1, definite=True)
    RiccatiSweep(lifted_programme(tiny, W, W, None, "sparse", lambda Y, Eu: []), tiny, W, W).solve(np.ones(5), np.ones(5))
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
    m = ipm_estimate(10000)
    rows.append({"target": "Riccati interior point (estimate: 15 Newton steps) / PIQP, box-bounded inputs, N = 1e+04",
                 "measured": m["ipm_estimate"] / m["piqp"], "limit": float("nan"), "unit": "x",
                 "detail": f"one Newton step (Riccati factor + sweep) {_ms(m['newton_step'])}, x 15 ="
                           f" {_ms(m['ipm_estimate'])}; PIQP {_ms(m['piqp'])} per trial ({m['piqp_iter']} iterations,"
                           f" {m['piqp_active']} bounds active); a prototype, not in the package"})
    return rows


def _print_table(rows: list[dict]) -> None:
    print(f"{'target':<78} {'measured':>9} {'limit':>6}  detail")
    for r in rows:
        lim = "-" if r["limit"] != r["limit"] else f"{r['limit']:.3g}x"
        print(f"{r['target']:<78} {r['measured']:8.3g}x {lim:>6}  {r['detail']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 1e3 and 1e4 only")
    ap.add_argument("--ipm", action="store_true", help="the Riccati interior-point estimate against PIQP in full")
    args = ap.parse_args()
    if args.ipm:
        _print_ipm(ipm_estimate(10000))
        return
    _print_table(ratios(args.quick))


def ipm_estimate(N: int, iterations: int = 15, bound: float = 1.5) -> dict:
    """Issue 14's question, measured: would a Riccati-based interior point beat PIQP on the box-bounded trial?

    A prototype, not in the package. The trial: the unconstrained programme of this benchmark plus
    ``|u + du| <= bound`` (the bounds of ``benchmarks/noilc.py``, active on part of the trial). A
    primal-dual interior point for it solves, each iteration, the Newton system of the equality-constrained
    QP with the barrier's diagonal :math:`\\Sigma_t = \\lambda_t / s_t` added to the input weight: one
    backward Riccati recursion with :math:`R_t + \\Sigma_t / 2` (``_factor``, O(N n^3)) and one pair of
    sweeps for the direction (``_sweep``, O(N n^2)); the rest of an iteration is O(N) vector work, not
    counted. The estimate is ``iterations`` times that, against PIQP's sparse solver on the same QP (set up
    once, then ``update`` of the linear term and bounds and ``solve`` per trial, the way a trial would call
    it), with its default KKT solver (``sparse_multistage`` took 94 s at N = 2000 on this ordering and
    crashed at N = 1e4: not measured).
    """
    import piqp
    import scipy.sparse as sp

    from workbench import riccati

    lifted = wb.lift(PLANT, N)
    Qb = block_weights("bench", "Q", Q_WEIGHT, N, 1, definite=False)
    Rb = block_weights("bench", "R", R_WEIGHT, N, 1, definite=True)
    qp = lifted_programme(lifted, Qb, Rb, None, "sparse", lambda Y, Eu: [])
    ricc = RiccatiSweep(qp, lifted, Qb, Rb)
    rng = np.random.default_rng(1)
    ref = 2.0 * np.sin(2 * np.pi * np.arange(N) / N)
    u = np.zeros(N)
    e = ref - lifted.response(u[:, None])[:, 0]

    # one Newton step of the interior point: the Riccati factorisation with a barrier diagonal, then a solve
    T, nx = ricc.T, ricc.nx
    C = np.asarray(PLANT.C, dtype=float)
    Qxx = np.zeros((T + 1, nx, nx))
    Qxx[lifted.r:] = Q_WEIGHT * (C.T @ C)
    Nxv = np.zeros((N, nx, 1))
    sigma = 10.0 ** rng.uniform(-6, 3, N)  # barrier diagonals from inactive (tiny) to active (large)
    Rvv = np.ascontiguousarray((R_WEIGHT + 0.5 * sigma).reshape(N, 1, 1))
    P, K, L = np.zeros((T + 2, nx, nx)), np.zeros((N, 1, nx)), np.zeros((N, 1, 1))
    factor, sweep = riccati._factor.compile(), riccati._sweep.compile()
    z = np.empty(N + T * nx)
    p2 = np.zeros((2, nx))
    e2, u2 = e.reshape(N, 1), u.reshape(N, 1)

    def step():
        factor(ricc.A, ricc.B, Qxx, Nxv, Rvv, N, P, K, L, *ricc._sizes[:2])
        sweep(ricc.A, ricc.B, K, L, ricc._WC, ricc._WD, ricc._S, e2, u2, lifted.r, p2, z[:N].reshape(N, 1),
              z[N:].reshape(T, nx), True, *ricc._sizes)

    t_step = _best(step, 7)

    # PIQP on the same programme: min 1/2 z'Pz + q'z, A_eq z = 0, bounds on du only
    Pm = sp.csc_matrix(sp.triu(qp.P))
    A_eq = sp.csc_matrix(qp.A_eq)
    free = np.full(T * nx, np.inf)
    out = {"N": N, "iterations": iterations, "newton_step": t_step, "ipm_estimate": iterations * t_step}
    for name, kkt in (("piqp", piqp.KKTSolver.sparse_ldlt),):
        solver = piqp.SparseSolver()
        solver.settings.verbose = False
        solver.settings.kkt_solver = kkt
        x_l = np.concatenate([-bound - u, -free])
        x_u = np.concatenate([bound - u, free])
        solver.setup(Pm, qp.linear(u, e), A_eq, np.zeros(A_eq.shape[0]), None, None, None, x_l, x_u)
        status = solver.solve()
        if str(status) != "Status.PIQP_SOLVED":
            raise RuntimeError(f"{name}: {status}")
        # a later trial: u moved, e changed; update the linear term and the bounds, solve again
        du = solver.result.x[:N]
        u1 = u + du
        e1 = ref - lifted.response(u1[:, None])[:, 0]
        x_l1 = np.concatenate([-bound - u1, -free])
        x_u1 = np.concatenate([bound - u1, free])

        def again(solver=solver, e1=e1, u1=u1, x_l1=x_l1, x_u1=x_u1):
            solver.update(c=qp.linear(u1, e1), x_l=x_l1, x_u=x_u1)
            return solver.solve()

        t = _best(again, 3)
        info = solver.result.info
        out[name] = t
        out[name + "_iter"] = int(info.iter)
        out[name + "_active"] = int(np.sum(np.abs(u1 + solver.result.x[:N]) > bound - 1e-6))
    return out


def _print_ipm(m: dict) -> None:
    print(f"\nRiccati interior point (prototype estimate) vs PIQP, box-bounded inputs, N = {m['N']}:")
    print(f"  one Newton step (factor + sweep): {_ms(m['newton_step'])}; x {m['iterations']} iterations ="
          f" {_ms(m['ipm_estimate'])}")
    for name in ("piqp",):
        per_iter = m[name] / max(m[name + '_iter'], 1)
        print(f"  {name:<16} {_ms(m[name])} per trial ({m[name + '_iter']} iterations, {_ms(per_iter)} each;"
              f" {m[name + '_active']} bounds active); estimate / {name} = {m['ipm_estimate'] / m[name]:.3g}")


if __name__ == "__main__":
    main()
