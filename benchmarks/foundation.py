"""Timing of the foundation: building G, applying it, simulating, and the learning criterion.

Run by hand: ``.venv/bin/python benchmarks/foundation.py [--quick]``. Prints issue 14's rows (ratios to
yardsticks measured in the same run, CPU time, best of several rounds taken in turn), then medians of
the older table (build G, G u dense and simulated, G^T e, the criterion).

Rows (``ratios``):

- building G at N = 8000 (quick 4000) for the SISO 3-state plant of ``benchmarks/noilc.py``:
  ``block_toeplitz`` on precomputed Markov parameters over ``scipy.linalg.toeplitz`` on the same
  column (the same lower-triangular matrix); the full ``lift(plant, N).G`` (Markov parameters
  included) in the detail;
- ``lifted.response(u)`` at N = 1e5 (quick 1e4), same plant, over a minimal numba state-space loop
  that computes the same outputs;
- ``Plant.simulate`` of a 2 x 2 six-state plant at N = 1e5 (quick 1e4) over a minimal numba loop that
  computes the same states and outputs.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import scipy.linalg as sla

import workbench as wb
import workbench.lifted as lifted_mod

#: The plant of benchmarks/noilc.py: 1/(s+1)^3 sampled at 10 ms (3 states, relative degree 1).
PLANT = wb.Plant.from_tf([1.0], [1.0, 3.0, 3.0, 1.0]).discretize(0.01)


def mimo_plant() -> wb.Plant:
    """Two third-order chains, 1/(s+1)^3 and 1/(s+2)^3, coupled at the inputs and outputs; ZOH at 10 ms."""
    a1, a2 = np.poly([-1.0] * 3), np.poly([-2.0] * 3)
    A = np.zeros((6, 6))
    for k, a in ((0, a1), (3, a2)):
        A[k, k : k + 3] = -a[1:]
        A[k + 1, k], A[k + 2, k + 1] = 1.0, 1.0
    B = np.zeros((6, 2))
    B[0] = [1.0, 0.3]
    B[3] = [0.2, 1.0]
    C = np.zeros((2, 6))
    C[0, 2], C[0, 5] = 1.0, 0.4
    C[1, 2], C[1, 5] = 0.1, 8.0
    D = np.array([[0.0, 0.0], [0.05, 0.0]])
    return wb.Plant.from_ss(A, B, C, D).discretize(0.01)


# ---------------------------------------------------------------------------- compiled yardsticks
def _yardsticks():
    """Minimal numba loops (compiled here, not by the workbench): the recursion and nothing else."""
    import numba

    @numba.njit(cache=False)
    def trial(A, B, C, D, u, r):
        N, nx, nu, ny = u.shape[0], A.shape[0], B.shape[1], C.shape[0]
        y = np.empty((N, ny))
        x = np.zeros(nx)
        xn = np.empty(nx)
        for i in range(N + r):  # u(i) = 0 past the trial
            if i >= r:
                for k in range(ny):
                    s = 0.0
                    for j in range(nx):
                        s += C[k, j] * x[j]
                    if i < N:
                        for j in range(nu):
                            s += D[k, j] * u[i, j]
                    y[i - r, k] = s
            for k in range(nx):
                s = 0.0
                for j in range(nx):
                    s += A[k, j] * x[j]
                if i < N:
                    for j in range(nu):
                        s += B[k, j] * u[i, j]
                xn[k] = s
            x[:] = xn
        return y

    @numba.njit(cache=False)
    def simulate(A, B, C, D, u, x0):
        n, nx, nu, ny = u.shape[0], A.shape[0], B.shape[1], C.shape[0]
        X = np.empty((n + 1, nx))
        y = np.empty((n, ny))
        X[0] = x0
        for i in range(n):
            for k in range(ny):
                s = 0.0
                for j in range(nx):
                    s += C[k, j] * X[i, j]
                for j in range(nu):
                    s += D[k, j] * u[i, j]
                y[i, k] = s
            for k in range(nx):
                s = 0.0
                for j in range(nx):
                    s += A[k, j] * X[i, j]
                for j in range(nu):
                    s += B[k, j] * u[i, j]
                X[i + 1, k] = s
        return X, y

    return trial, simulate


def cpu_times(fns, rounds: int, target: float = 0.05) -> list[float]:
    """CPU seconds per call of each function: the best of ``rounds`` rounds, the functions taken in turn
    within a round (so that a change of load hits both sides), each round enough calls for ``target`` s."""
    reps = []
    for fn in fns:
        fn()
        t0 = time.process_time()
        fn()
        reps.append(max(1, int(target / max(time.process_time() - t0, 1e-6))))
    best = [float("inf")] * len(fns)
    for _ in range(rounds):
        for k, fn in enumerate(fns):
            t0 = time.process_time()
            for _ in range(reps[k]):
                fn()
            best[k] = min(best[k], (time.process_time() - t0) / reps[k])
    return best


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


def ratios(quick: bool) -> list[dict]:
    """Issue 14's rows: building G, lifted.response, Plant.simulate (see the module docstring)."""
    rows = []
    rounds = 3 if quick else 9
    # --- building G: block_toeplitz on precomputed Markov parameters / scipy.linalg.toeplitz, same column
    N = 4000 if quick else 8000
    r = PLANT.relative_degree
    h = PLANT.markov(N + r)
    col, zero = np.ascontiguousarray(h[r:, 0, 0]), np.zeros(N)
    t_bt, t_tp = cpu_times([lambda: lifted_mod.block_toeplitz(h, N, r), lambda: sla.toeplitz(col, zero)],
                           rounds, target=0.0)
    (t_G,) = cpu_times([lambda: wb.lift(PLANT, N).G], max(2, rounds // 2), target=0.0)
    (t_h,) = cpu_times([lambda: PLANT.markov(N + r)], rounds)
    same = np.array_equal(lifted_mod.block_toeplitz(h, N, r), sla.toeplitz(col, zero))
    rows.append({
        "target": f"building G, block_toeplitz / scipy.linalg.toeplitz, N = {N}",
        "measured": t_bt / t_tp, "limit": 1.2, "unit": "x",
        "detail": (f"block_toeplitz {1e3 * t_bt:.3g} ms, toeplitz {1e3 * t_tp:.3g} ms on the same Markov column"
                   f" ({'identical matrices' if same else 'MATRICES DIFFER'}); the whole lift(plant, N).G"
                   f" {1e3 * t_G:.3g} ms = {t_G / t_tp:.2f}x toeplitz (Markov parameters {1e3 * t_h:.3g} ms)"),
    })
    yard_trial, yard_sim = _yardsticks()
    # --- lifted.response on a long trial / a minimal compiled loop
    N = 10_000 if quick else 100_000
    u = np.random.default_rng(0).standard_normal((N, 1))
    lifted = wb.lift(PLANT, N)
    A, B, C, D = (np.ascontiguousarray(m) for m in (PLANT.A, PLANT.B, PLANT.C, PLANT.D))
    t_ours, t_yard = cpu_times([lambda: lifted.response(u), lambda: yard_trial(A, B, C, D, u, r)], rounds, 0.1)
    acc = _rel(lifted.response(u), yard_trial(A, B, C, D, u, r))
    rows.append({
        "target": f"lifted.response(u) / compiled simulation, N = {N:.0e}",
        "measured": t_ours / t_yard, "limit": 2.0, "unit": "x",
        "detail": (f"ours {1e3 * t_ours:.3g} ms, minimal numba loop {1e3 * t_yard:.3g} ms (SISO, 3 states);"
                   f" outputs agree to {acc:.1e} rel."),
    })
    # --- Plant.simulate, 2 x 2, states and outputs / a minimal compiled loop
    P2 = mimo_plant()
    u2 = np.random.default_rng(1).standard_normal((N, 2))
    A, B, C, D = (np.ascontiguousarray(m) for m in (P2.A, P2.B, P2.C, P2.D))
    x0 = np.zeros(P2.nx)
    t_ours, t_yard = cpu_times([lambda: P2.simulate(u2), lambda: yard_sim(A, B, C, D, u2, x0)], rounds, 0.1)
    res, (Xy, yy) = P2.simulate(u2), yard_sim(A, B, C, D, u2, x0)
    rows.append({
        "target": f"Plant.simulate MIMO 2x2 / compiled simulation, N = {N:.0e}",
        "measured": t_ours / t_yard, "limit": 2.0, "unit": "x",
        "detail": (f"ours {1e3 * t_ours:.3g} ms, minimal numba loop {1e3 * t_yard:.3g} ms (6 states, states and"
                   f" outputs); agree to {max(_rel(res.y, yy), _rel(res.x, Xy)):.1e} rel."),
    })
    return rows


# ---------------------------------------------------------------------------- the older table
def median_time(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def table(quick: bool) -> None:
    plant = wb.Plant.from_ss([[0, 1], [-1, -2]], [[0], [1]], [[0, 1]]).discretize(1e-3)
    print(f"{'N':>7} {'build G (s)':>12} {'G u dense (s)':>14} {'G u sim (s)':>12} {'G^T e sim (s)':>14}")
    for N in (1000, 4000) if quick else (1000, 2000, 4000, 8000, 20000, 100000):
        u = np.random.default_rng(0).standard_normal((N, 1))
        dense = build = "-"
        if N <= 8000:
            build = f"{median_time(lambda n=N: wb.lift(plant, n).G, 3):12.4f}"
            tr = wb.lift(plant, N)
            _ = tr.G
            dense = f"{median_time(lambda t=tr, v=u: t.apply(v)):14.5f}"
        saved = lifted_mod.DENSE_LIMIT
        lifted_mod.DENSE_LIMIT = 0
        try:
            tr2 = wb.lift(plant, N)
            tr2.apply(u), tr2.apply_adjoint(u)  # compiled (or loaded from the cache) on the first call
            sim = median_time(lambda t=tr2, v=u: t.apply(v), 3)
            adj = median_time(lambda t=tr2, v=u: t.apply_adjoint(v), 3)
        finally:
            lifted_mod.DENSE_LIMIT = saved
        print(f"{N:>7} {build:>12} {dense:>14} {sim:12.4f} {adj:14.4f}")

    T = 0.002
    G = wb.Plant.from_tf(1.86e-6 * np.poly([-2.05, -0.103]),
                         np.real(np.poly([0.865 + 0.149j, 0.865 - 0.149j, 0.0968])), dt=T)
    H = wb.LearningFilter.from_tf(np.poly([0.475, 0.807]), 9.19e-6 * np.poly([-0.899]), dt=T)
    print()
    print(f"{'criterion':>10} {'time (ms)':>10} {'value':>12}")
    for method in ("exact", "grid"):
        t = median_time(lambda m=method: wb.learning_criterion(G, H, method=m))
        print(f"{method:>10} {1e3 * t:10.2f} {wb.learning_criterion(G, H, method=method).value:12.8f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, fewer rounds")
    args = ap.parse_args()
    print(f"{'target':<62} {'measured':>9} {'limit':>6}  detail")
    for row in ratios(args.quick):
        print(f"{row['target']:<62} {row['measured']:8.2f}x {row['limit']:5.1f}x  {row['detail']}")
    print()
    table(args.quick)


if __name__ == "__main__":
    main()
