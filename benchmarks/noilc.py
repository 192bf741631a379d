"""Timing of the norm-optimal updates: the convex programmes (cvxpy + clarabel, dense lifted and
sparse state space) with input bounds active on part of the trial, clarabel called directly on
cvxpy's matrices, and the unconstrained fast paths (Cholesky, banded KKT).

Issue 14's rows (:func:`ratios`, collected by ``benchmarks/limits.py``): the constrained trial (input and rate
bounds) through ``NormOptimal.update`` (PIQP, :class:`~workbench.structured_qp.PIQPProgramme`) against PIQP called
directly on the same matrices, first trial against later ones, peak memory against PIQP's, and against clarabel
called directly with ``update`` (for information).

Run by hand: ``.venv/bin/python benchmarks/noilc.py [--quick] [--long] [--ratios]``. Prints a table of
medians over re-solves (trials 2..k); "first" is the first update (cvxpy compiles the programme
then). "outside" is the share of a re-solve's wall time spent outside the solver (parameter
stuffing, solution recovery, the status check). The plant is 1/(s+1)^3 sampled at 10 ms
(3 states, relative degree 1 after ZOH); the reference a sinusoid of amplitude 2 with bounds
|u| <= 1.5, so the bounds bind on roughly half the trial.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np
import scipy.sparse as sp

import workbench as wb

PLANT = wb.Plant.from_tf([1.0], [1.0, 3.0, 3.0, 1.0]).discretize(0.01)
#: the constrained trial of issue 14's rows: input and rate bounds, both active on part of the trial
CONSTRAINED = dict(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), rate_bounds=(-0.05, 0.05))
#: trials per size in the rows (the first, then the later ones whose median is taken)
TRIALS = 6
#: the rows' clock: CPU time of the calling thread, less sensitive to other processes than wall time. Not the
#: process's: an OpenBLAS worker left spinning by the error's simulation burned 30 ms of CPU during the first trial at
#: N = 1e3 (seen per thread in /proc/self/task), which is nobody's work. PIQP, clarabel and the Riccati IPM run in
#: the calling thread (checked the same way), so this counts all of each side's work.
CLOCK = time.thread_time


def reference(N: int) -> np.ndarray:
    return 2.0 * np.sin(2 * np.pi * np.arange(N) / N)[:, None]


def run(op: wb.NormOptimal, N: int, trials: int, reference_fn=reference):
    lifted = wb.lift(PLANT, N)
    t0 = time.perf_counter()
    op.design(lifted)
    setup = time.perf_counter() - t0
    ref = reference_fn(N)
    u = np.zeros((N, 1))
    walls, solver, cert = [], [], []
    for _ in range(trials):
        e = ref - lifted.response(u)
        t0 = time.perf_counter()
        u = op.update(u, e)
        walls.append(time.perf_counter() - t0)
        solver.append(op.solver_time_ or float("nan"))
        cert.append(op.certificate_.max_residual)
    rest = walls[1:] or walls
    med = statistics.median(rest)
    outside = statistics.median([max(w - s, 0.0) / w for w, s in zip(walls[1:], solver[1:], strict=True)]) \
        if len(walls) > 1 else float("nan")
    return setup, walls[0], med, outside, max(cert), op.certificate_.active


def direct_clarabel(N: int, repeats: int = 3) -> float:
    """Clarabel on the matrices cvxpy hands it (same programme), median solve time."""
    import clarabel

    op = wb.NormOptimal(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), formulation="sparse", solver="CLARABEL").design(
        wb.lift(PLANT, N))
    lifted = op.lifted_
    u = np.zeros((N, 1))
    e = reference(N) - lifted.response(u)
    u = op.update(u, e)  # sets the parameters and compiles
    e = reference(N) - lifted.response(u)
    op.update(u, e)
    data, _, _ = op._solver.problem.get_problem_data("CLARABEL")
    dims = data["dims"]
    cones = [clarabel.ZeroConeT(dims.zero), clarabel.NonnegativeConeT(dims.nonneg)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        solver = clarabel.DefaultSolver(data["P"], data["c"], data["A"], data["b"], cones, settings)
        sol = solver.solve()
        times.append(time.perf_counter() - t0)
        assert str(sol.status) == "Solved", sol.status
    return statistics.median(times)


# ---------------------------------------------------------------------------- issue 14's rows
def trial_data(N: int, trials: int = TRIALS):
    """Our constrained trials from u = 0: the operator, the wall time of each update and the (u, e) of each."""
    lifted = wb.lift(PLANT, N)
    op = wb.NormOptimal(**CONSTRAINED).design(lifted)
    ref = reference(N)
    u = np.zeros((N, 1))
    walls, data = [], []
    for _ in range(trials):
        e = ref - lifted.response(u)
        data.append((wb.vec(u), wb.vec(e)))
        t0 = CLOCK()
        u = op.update(u, e)
        walls.append(CLOCK() - t0)
    return op, walls, data


def piqp_matrices(op: wb.NormOptimal, data):
    """PIQP's data for the same programme, built outside any timing: P (upper triangle), the dynamics, the rate
    rows as G, the input bounds as x_l, x_u, and each trial's vectors (unscaled)."""
    qp = op.programme_
    rate = next(f for f in qp.families if f.name == "rate bounds")
    box = next(f for f in qp.families if f.name == "input bounds")
    mats = dict(P=sp.csc_matrix(sp.triu(qp.P)), A=sp.csc_matrix(qp.A_eq), b=np.zeros(qp.A_eq.shape[0]),
                G=sp.csc_matrix(rate.A))
    vecs = []
    for u, e in data:
        x_l, x_u = np.full(qp.n, -np.inf), np.full(qp.n, np.inf)
        x_l[: qp.n_input], x_u[: qp.n_input] = box.lower - u, box.upper - u
        o = rate.offset(u, e)
        vecs.append(dict(c=qp.linear(u, e), h_l=rate.lower - o, h_u=rate.upper - o, x_l=x_l, x_u=x_u))
    return mats, vecs


def direct_piqp(mats, vecs):
    """PIQP's sparse interface by hand: setup and solve on the first trial, update and solve on the later ones
    (default settings, as ours: eps_abs 1e-8, eps_rel 1e-9, duality gap 1e-8 abs / 1e-9 rel)."""
    import piqp

    times, objs = [], []
    solver = piqp.SparseSolver()
    for k, v in enumerate(vecs):
        t0 = CLOCK()
        if k == 0:
            solver.setup(mats["P"], v["c"], mats["A"], mats["b"], mats["G"], v["h_l"], v["h_u"], v["x_l"], v["x_u"])
        else:
            solver.update(c=v["c"], h_l=v["h_l"], h_u=v["h_u"], x_l=v["x_l"], x_u=v["x_u"])
        status = solver.solve()
        times.append(CLOCK() - t0)
        assert status.name == "PIQP_SOLVED", status
        objs.append(solver.result.info.primal_obj)
    return times, objs


def direct_clarabel_update(mats, vecs):
    """Clarabel by hand on the same programme: the constraints as one zero cone (dynamics) and one nonnegative
    cone (finite sides of the rate rows and the input bounds), set up once, ``update(q=, b=)`` per trial."""
    import clarabel

    P = sp.csc_matrix(mats["P"])
    n = P.shape[0]
    G = mats["G"]
    v0 = vecs[0]
    box = np.flatnonzero(np.isfinite(v0["x_u"]))
    E = sp.identity(n, format="csr")[box]
    A = sp.csc_matrix(sp.vstack([mats["A"], G, -G, E, -E]))

    def b_of(v):
        return np.concatenate([mats["b"], v["h_u"], -v["h_l"], v["x_u"][box], -v["x_l"][box]])

    cones = [clarabel.ZeroConeT(mats["A"].shape[0]), clarabel.NonnegativeConeT(A.shape[0] - mats["A"].shape[0])]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False  # an update keeps the problem's shape
    times = []
    solver = None
    for k, v in enumerate(vecs):
        t0 = CLOCK()
        if k == 0:
            solver = clarabel.DefaultSolver(P, v["c"], A, b_of(v), cones, settings)
        else:
            solver.update(q=v["c"], b=b_of(v))
        sol = solver.solve()
        times.append(CLOCK() - t0)
        assert str(sol.status) == "Solved", sol.status
    return times


def interleaved(op: wb.NormOptimal, data, mats, vecs, rounds: int) -> tuple[list[float], list[float]]:
    """CPU times of ours (``NormOptimal.update``) and of PIQP direct (update + solve) on the later trials' data,
    taken in turn trial by trial (``rounds`` times), so that a change of the machine's load hits both sides."""
    import piqp

    solver = piqp.SparseSolver()
    v = vecs[0]
    solver.setup(mats["P"], v["c"], mats["A"], mats["b"], mats["G"], v["h_l"], v["h_u"], v["x_l"], v["x_u"])
    solver.solve()
    nu, ny = op.lifted_.nu, op.lifted_.ny
    ours, direct = [], []
    for _ in range(rounds):
        for (u, e), v in zip(data[1:], vecs[1:], strict=True):
            t0 = CLOCK()
            op.update(u.reshape(-1, nu), e.reshape(-1, ny))
            ours.append(CLOCK() - t0)
            t0 = CLOCK()
            solver.update(c=v["c"], h_l=v["h_l"], h_u=v["h_u"], x_l=v["x_l"], x_u=v["x_u"])
            assert solver.solve().name == "PIQP_SOLVED"
            direct.append(CLOCK() - t0)
    return ours, direct


def _touch_piqp() -> None:
    """Import PIQP and solve a one-variable QP: the shared library's pages (tens of MiB of code, resident once
    touched) then belong to the baseline of either side (without this, whichever side first touches PIQP inside
    the measured window pays for loading it, which is not memory of the trial)."""
    import piqp

    s = piqp.SparseSolver()
    one = sp.csc_matrix(np.ones((1, 1)))
    s.setup(one, np.ones(1), None, None, one, -np.ones(1), np.ones(1), -np.ones(1), np.ones(1))
    s.solve()


def _trim_heap() -> None:
    """Return the C heap's free pages to the system (glibc ``malloc_trim(0)``): freed but resident memory left
    over from building the data would otherwise absorb one side's allocations without raising its peak."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def _rss_child(side: str, N: int) -> None:
    """In a fresh process (``noilc.py --rss SIDE N``): the lifted data and the programme built (the baseline),
    then one side's setup and three trials (ours: ``PIQPProgramme`` built, i.e. PIQP set up, and three
    ``NormOptimal.update``; PIQP: setup and three solves); the peak resident set above the baseline (Linux:
    VmHWM reset by /proc/self/clear_refs, read from /proc/self/status)."""
    op, _, data = trial_data(N, 1)  # builds everything the baseline holds, and one (u, e)
    lifted = op.lifted_
    mats, vecs = piqp_matrices(op, data) if side == "piqp" else (None, None)
    op = None
    if side == "ours":  # the programme without PIQP's setup: that comes inside the measurement, as the direct side's
        from workbench.structured_qp import PIQPProgramme

        setup, PIQPProgramme._setup = PIQPProgramme._setup, lambda self, d: None
        op = wb.NormOptimal(**CONSTRAINED).design(lifted)
        PIQPProgramme._setup = setup
        op._solver = None
    u, e = data[0]
    _touch_piqp()  # the library's code and its first allocations are in both baselines, not in either trial
    gc.collect()
    _trim_heap()

    def status(key):
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith(key)) * 1024

    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    base = status("VmRSS:")
    if side == "ours":
        op._solver = PIQPProgramme(op.programme_)
        for _ in range(3):
            op.update(u.reshape(-1, 1), e.reshape(-1, 1))
    else:
        direct_piqp(mats, vecs * 3)
    print(json.dumps([status("VmHWM:") - base, base]))


def peak_memory(side: str, N: int) -> tuple[float, float]:
    """``(peak above baseline, baseline)`` in bytes of three trials of ``side`` ("ours" or "piqp"), each in a
    child process of its own."""
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--rss", side, str(N)], capture_output=True,
                         text=True, timeout=600, check=True)
    peak, base = json.loads(out.stdout.strip().splitlines()[-1])
    return float(peak), float(base)


def riccati_ipm_vs_piqp(op: wb.NormOptimal, data, mats, vecs, rounds: int) -> dict | None:
    """For information: :class:`workbench.riccati_ipm.RiccatiIPM` (the Riccati-factored interior point, opt-in as
    ``solver="RICCATI_IPM"``) on the same programme and trials against PIQP direct (update + solve), CPU time taken
    in turn trial by trial; None without numba. The first solve (compilation or the cache's load) is not timed."""
    from workbench.riccati_ipm import RiccatiIPM, compiled

    if not compiled():
        return None
    import piqp

    ipm = RiccatiIPM(op.programme_)
    ipm.solve(*data[0])
    solver = piqp.SparseSolver()
    v = vecs[0]
    solver.setup(mats["P"], v["c"], mats["A"], mats["b"], mats["G"], v["h_l"], v["h_u"], v["x_l"], v["x_u"])
    solver.solve()
    ours, direct, iters, pairs, cert = [], [], [], [], 0.0
    for _ in range(rounds):
        for (u, e), v in zip(data[1:], vecs[1:], strict=True):
            t0 = CLOCK()
            sol = ipm.solve(u, e)
            ours.append(CLOCK() - t0)
            iters.append(ipm.iterations_)
            t0 = CLOCK()
            solver.update(c=v["c"], h_l=v["h_l"], h_u=v["h_u"], x_l=v["x_l"], x_u=v["x_u"])
            assert solver.solve().name == "PIQP_SOLVED"
            direct.append(CLOCK() - t0)
            pairs.append((sol, solver.result.info.primal_obj))
    # the objectives after the timing: their dot products wake BLAS's threads, whose spinning counts as CPU time
    gaps = []
    for (sol, p_obj), (u, e) in zip(pairs, data[1:] * rounds, strict=True):
        obj = p_obj + op.programme_.constant(u, e)
        gaps.append(abs(sol.objective - obj) / abs(obj))
    if op.lifted_.N <= 10000:  # the certificate costs more than a solve: only where it is cheap
        cert = sol.certificate.max_residual
    return dict(ours=statistics.median(ours), direct=statistics.median(direct), iters=max(iters), gap=max(gaps),
                cert=cert, delegations=ipm.delegations_, n=len(ours))


def ratios(quick: bool = False) -> list[dict]:
    """Issue 14's rows for the constrained trial, N = 1e3, 1e4 (and 1e5 unless ``quick``), with one BLAS thread:
    the times are CPU time of the process, and OpenBLAS's idle threads spin for a while after each call (the error's
    simulation before the first trial), which charged ~20 ms of nobody's work to the first trial at N = 1e3. PIQP
    runs single-threaded either way."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        return _ratios(quick)


def _ratios(quick: bool) -> list[dict]:
    rows = []
    for N in (1000, 10000) + (() if quick else (100000,)):
        op, walls, data = trial_data(N)
        mats, vecs = piqp_matrices(op, data)
        t_piqp, objs = direct_piqp(mats, vecs)
        t_clar = direct_clarabel_update(mats, vecs)
        t_ours, t_direct = interleaved(op, data, mats, vecs, rounds=1 if N >= 100000 else 3)
        ours, first = statistics.median(t_ours), walls[0]
        p_later, c_later = statistics.median(t_direct), statistics.median(t_clar[1:])
        obj = op.solution_.certificate.objective
        piqp_obj = objs[-1] + op.programme_.constant(*data[-1])
        acc = (f"PIQP defaults both sides (eps_abs 1e-8, eps_rel 1e-9); objective ours {obj:.10g}, direct"
               f" {piqp_obj:.10g}; our certificate {op.certificate_.max_residual:.1e}")
        n = f"N={N:.0e}".replace("+0", "")
        rows.append(dict(target=f"constrained trial ours/PIQP direct {n}", measured=ours / p_later, limit=1.3,
                         unit="x", detail=f"ours {ours:.4g} s ({op.backend_}), PIQP direct update+solve"
                                          f" {p_later:.4g} s; CPU time, medians of trials 2..{TRIALS} taken in turn"
                                          f" ({len(t_ours)} each); {acc}"))
        # the first trial against later solves of the same trial's data (u = 0, the whole reference as error): the
        # first trial's programme takes more iterations than a later one's, which is not a one-time cost
        again = []
        for _ in range(3):
            t0 = CLOCK()
            op.update(data[0][0].reshape(-1, op.lifted_.nu), data[0][1].reshape(-1, op.lifted_.ny))
            again.append(CLOCK() - t0)
        same = statistics.median(again)
        rows.append(dict(target=f"constrained first/later trial {n}", measured=first / same, limit=1.5, unit="x",
                         detail=f"first {first:.4g} s, the same trial's data solved again {same:.4g} s (median; CPU"
                                f" time); later trials {ours:.4g} s; PIQP is set up at design ({op.setup_time_:.3g} s,"
                                " not in either)"))
        rows.append(dict(target=f"constrained trial ours/clarabel direct {n}", measured=ours / c_later,
                         limit=float("nan"), unit="x",
                         detail=f"ours {ours:.4g} s, clarabel direct update+solve {c_later:.4g} s (defaults; CPU"
                                f" time, medians of trials 2..{TRIALS})"))
        r = riccati_ipm_vs_piqp(op, data, mats, vecs, rounds=1 if N >= 100000 else 3)
        if r is not None:
            cert = f", certificate {r['cert']:.1e}" if r["cert"] else ""
            rows.append(dict(target=f"constrained trial, Riccati IPM / PIQP direct {n}", measured=r["ours"] / r["direct"],
                             limit=float("nan"), unit="x",
                             detail=f"RiccatiIPM {r['ours']:.4g} s (<= {r['iters']} iterations, {r['delegations']}"
                                    f" handed to PIQP), PIQP direct update+solve {r['direct']:.4g} s; CPU time, medians"
                                    f" of trials 2..{TRIALS} taken in turn ({r['n']} each); PIQP's default tolerances"
                                    f" both sides, objectives agree to {r['gap']:.1e}{cert}"))
        if N >= 10000:
            (m_ours, b_ours), (m_piqp, b_piqp) = peak_memory("ours", N), peak_memory("piqp", N)
            rows.append(dict(target=f"constrained trial peak memory ours/PIQP {n}", measured=m_ours / m_piqp,
                             limit=1.3, unit="x",
                             detail=f"peak RSS above baseline, PIQP setup + 3 trials in a child process per side: ours"
                                    f" {m_ours / 2**20:.1f} MiB, PIQP direct {m_piqp / 2**20:.1f} MiB (baselines"
                                    f" {b_ours / 2**20:.0f} / {b_piqp / 2**20:.0f} MiB after imports, lift and"
                                    " the programme's matrices; VmHWM reset by /proc/self/clear_refs)"))
    return rows


def hpipm_probe(N: int) -> None:
    """HPIPM through casadi's ``conic`` interface on the same constrained trial (input and rate bounds), against
    ours (PIQP); prints the build and solve times and the objectives. HPIPM needs the optimal-control form
    (variables ``x0 u0 x1 u1 ... xN``, a stage's constraints on its own variables): the rate bounds become
    stage constraints on an augmented state (the state and the previous input). Its residual tolerance on
    complementarity is 1e-6 ("balance" mode): at 1e-8 it stopped at its iteration limit (casadi replaces the
    free bounds by 1e8)."""
    import casadi as ca

    A, B, C = PLANT.A, PLANT.B, PLANT.C
    nx, nu = A.shape[0], B.shape[1]
    assert wb.lift(PLANT, N).r == 1
    Qw, Rw = CONSTRAINED["Q"], CONSTRAINED["R"]
    (ulo, uhi), (rlo, rhi) = CONSTRAINED["bounds"], CONSTRAINED["rate_bounds"]
    u, e = np.zeros(N), reference(N)[:, 0]
    na = nx + nu  # augmented state (x, previous input)
    Aa = np.block([[A, np.zeros((nx, nu))], [np.zeros((nu, nx + nu))]])
    Ba = np.vstack([B, np.eye(nu)])
    nv = (N + 1) * na + N * nu

    def xi(k):
        return k * (na + nu)

    H = sp.lil_matrix((nv, nv))
    g = np.zeros(nv)
    lbx, ubx = np.full(nv, -np.inf), np.full(nv, np.inf)
    lbx[:na] = ubx[:na] = 0.0
    for k in range(N + 1):
        if k >= 1:
            H[xi(k):xi(k) + nx, xi(k):xi(k) + nx] = 2 * Qw * C.T @ C
            g[xi(k):xi(k) + nx] = -2 * Qw * C[0] * e[k - 1]
        if k < N:
            H[xi(k) + na, xi(k) + na] = 2 * Rw
            lbx[xi(k) + na], ubx[xi(k) + na] = ulo - u[k], uhi - u[k]
    Am = sp.lil_matrix((N * na + (N - 1) * nu, nv))
    lba, uba, r = [], [], 0
    for k in range(N):  # [gap_k, lincon_k]: Aa x_k + Ba u_k - x_(k+1) = 0, then u_k - p_k within the rate bounds
        Am[r:r + na, xi(k):xi(k) + na] = Aa
        Am[r:r + na, xi(k) + na:xi(k) + na + nu] = Ba
        Am[r:r + na, xi(k + 1):xi(k + 1) + na] = -np.eye(na)
        lba += [0.0] * na
        uba += [0.0] * na
        r += na
        if k >= 1:
            Am[r, xi(k) + na] = 1.0
            Am[r, xi(k) + nx] = -1.0
            lba.append(rlo - (u[k] - u[k - 1]))
            uba.append(rhi - (u[k] - u[k - 1]))
            r += 1
    Hc, Ac = ca.DM(sp.csc_matrix(H)), ca.DM(sp.csc_matrix(Am))
    opts = {"error_on_fail": False, "N": N, "nx": [na] * (N + 1), "nu": [nu] * N + [0], "ng": [0] + [nu] * (N - 1) + [0],
            "hpipm": {"iter_max": 100, "mode": "balance", "res_g_max": 1e-8, "res_b_max": 1e-8, "res_d_max": 1e-8,
                      "res_m_max": 1e-6}}
    t0 = time.perf_counter()
    solver = ca.conic("hpipm", "hpipm", {"h": Hc.sparsity(), "a": Ac.sparsity()}, opts)
    build = time.perf_counter() - t0
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        sol = solver(h=Hc, g=g, a=Ac, lba=np.array(lba), uba=np.array(uba), lbx=lbx, ubx=ubx)
        times.append(time.perf_counter() - t0)
    stats = solver.stats()
    op = wb.NormOptimal(**CONSTRAINED).design(wb.lift(PLANT, N))
    ours = []
    for _ in range(3):
        t0 = time.perf_counter()
        op.update(u[:, None], e[:, None])
        ours.append(time.perf_counter() - t0)
    print(f"N = {N}: HPIPM (casadi conic) build {build:.3g} s, solve {statistics.median(times):.4g} s"
          f" ({stats['iter_count']} iterations, success {stats['success']}), objective"
          f" {float(sol['cost']) + Qw * e @ e:.10g}; ours ({op.backend_}) {statistics.median(ours):.4g} s,"
          f" objective {op.objective_:.10g}")


def print_ratios(quick: bool) -> None:
    rows = ratios(quick)
    print(f"{'target':<50} {'measured':>9} {'limit':>6}  detail")
    for r in rows:
        print(f"{r['target']:<50} {r['measured']:9.3g} {r['limit']:6.3g}  {r['detail']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--long", action="store_true", help="also N = 100,000 through cvxpy")
    ap.add_argument("--ratios", action="store_true", help="only issue 14's rows (ratios to PIQP and clarabel)")
    ap.add_argument("--hpipm", type=int, metavar="N", help="only HPIPM (casadi conic) against ours at N")
    ap.add_argument("--rss", nargs=2, metavar=("SIDE", "N"), help=argparse.SUPPRESS)  # peak_memory's child
    args = ap.parse_args()
    if args.rss:
        _rss_child(args.rss[0], int(args.rss[1]))
        return
    if args.ratios:
        print_ratios(args.quick)
        return
    if args.hpipm:
        hpipm_probe(args.hpipm)
        return
    trials = 4 if args.quick else 6

    print("Constrained NOILC (input bounds |u| <= 1.5 active), cvxpy + clarabel")
    print(f"{'formulation':>11} {'N':>7} {'setup s':>8} {'first s':>8} {'re-solve s':>10} {'outside':>8}"
          f" {'max cert':>9} {'active':>7}")
    sizes = [("dense", 50), ("sparse", 50), ("dense", 100), ("sparse", 100), ("dense", 200), ("sparse", 200),
             ("dense", 1000), ("sparse", 1000), ("sparse", 5000)]
    if not args.quick:
        sizes += [("dense", 2000), ("sparse", 20000)]
    if args.long:
        sizes += [("sparse", 100000)]
    for form, N in sizes:
        op = wb.NormOptimal(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), formulation=form, solver="CLARABEL")
        setup, first, med, outside, cert, active = run(op, N, 3 if form == "dense" and N >= 1000 else trials)
        print(f"{form:>11} {N:>7} {setup:8.3f} {first:8.3f} {med:10.4f} {outside:8.1%} {cert:9.1e}"
              f" {active.get('input bounds', 0):>7}")

    N = 5000
    t_direct = direct_clarabel(N)
    op = wb.NormOptimal(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), formulation="sparse", solver="CLARABEL")
    _, _, med, _, _, _ = run(op, N, trials)
    print(f"\nclarabel directly on cvxpy's matrices, N = {N}: {t_direct:.4f} s per solve"
          f" (through cvxpy {med:.4f} s; ratio {med / t_direct:.2f})")

    print("\nIssue 14: the constrained trial (input + rate bounds) against PIQP and clarabel called directly")
    print_ratios(args.quick)

    print("\nUnconstrained NOILC (no solver): cached Cholesky factor vs banded KKT (LAPACK gbtrf/gbtrs)")
    print(f"{'method':>9} {'N':>7} {'setup s':>8} {'per trial s':>11} {'max cert':>9}")
    for form, N in [("dense", 1000), ("dense", 4000), ("sparse", 4000), ("sparse", 20000), ("sparse", 100000)]:
        if args.quick and N > 20000:
            continue
        op = wb.NormOptimal(Q=1.0, R=1e-3, formulation=form)
        setup, first, med, _, cert, _ = run(op, N, trials)
        print(f"{op.method_:>9} {N:>7} {setup:8.3f} {med:11.4f} {cert:9.1e}")


if __name__ == "__main__":
    main()
