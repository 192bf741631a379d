"""Timing of the Kim-Bien sweep of Figs. 2, 3 (21 x 21 points of (Phi, Theta), 10 trials each on the
1 ms grid): in this process, on a local pool of 2 processes, and on a 2-worker Dask ``LocalCluster``.

Run by hand: ``.venv/bin/python benchmarks/sweeps.py [--repeats 3] [--quick]``. Prints a table of
wall times per sweep: "first" is the first run (for the cluster, the workers import the workbench
and build the lifted trial then; a local pool forks fresh processes on every run), "median" the
median over all runs, and the speed-up of the median over one worker. The cluster's start-up is
timed separately; the modes take turns, run after run, so that other load on the machine hits all
of them alike. Every mode must return the same numbers as the single-process sweep.

BLAS threads matter: numpy's OpenBLAS uses every core in each process unless told otherwise, so a
local pool of 2 processes on 2 cores would run 4 BLAS threads; ``sweep`` limits each pool worker, and
since issue 14 the one in-process worker too, to one thread (``threadpoolctl``), as Dask's workers do
themselves (``OPENBLAS_NUM_THREADS=1``). ``ratios(quick)`` (for ``benchmarks/limits.py``) gives the time
per point on one worker over that on the 2-process pool, with one worker without the limit alongside.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # ``reports`` is not installed; the cluster's workers inherit sys.path
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from reports.kim_bien import _grid, _setup_for, sweep_point  # noqa: E402
from workbench.problems import load_problem  # noqa: E402
from workbench.sweeps import sweep  # noqa: E402


def points(quick: bool) -> list[tuple[str, float, float]]:
    """The points of the report's sweep: ``(problem_path, phi, theta)``, Phi-major."""
    prob = load_problem("kim_bien")
    phis, thetas = _grid(prob.get("sweep.phi")), _grid(prob.get("sweep.theta"))
    if quick:
        phis, thetas = phis[::5], thetas[::5]
    return [(str(prob.path), float(p), float(q)) for p in phis for q in thetas]


def timed(pts, **kwargs) -> tuple[float, list]:
    """Wall time of one sweep (the parent's problem cache cleared first) and its result."""
    _setup_for.cache_clear()  # forked pool workers would inherit it
    t0 = time.perf_counter()
    res = sweep(sweep_point, pts, **kwargs)
    return time.perf_counter() - t0, res


def ratios(quick: bool) -> list[dict]:
    """Issue 14's row: the sweep's wall time per point on one worker (in this process, one BLAS thread since
    issue 14) over that on a local pool of 2 processes; the limit is 2, the pool's processes (more means
    the one worker is handicapped, as it was by its BLAS threads: 5.7x). The quick grid is 5 x 5."""
    pts = points(quick)
    timed(pts, workers=1)  # warm-up: imports, numba's and casadi's first builds
    walls: dict[str, list[float]] = {"one": [], "pool": [], "unlimited": []}
    same = True
    for _ in range(1 if quick else 3):  # round robin, so that other load hits the modes alike
        w1, r1 = timed(pts, workers=1)
        w2, r2 = timed(pts, workers=2)
        _setup_for.cache_clear()
        t0 = time.perf_counter()
        r0 = [sweep_point(p) for p in pts]  # one worker before issue 14: BLAS threads not limited
        walls["unlimited"].append(time.perf_counter() - t0)
        walls["one"].append(w1)
        walls["pool"].append(w2)
        same = same and r1 == r2 == r0
    # the best run of each mode: on a machine shared with other work, the least disturbed one
    one, pool, free = (1e3 * min(walls[k]) / len(pts) for k in ("one", "pool", "unlimited"))
    blas = os.environ.get("OPENBLAS_NUM_THREADS", "unset")
    return [{
        "target": f"sweep, one worker / 2-process pool, wall per point ({len(pts)} Kim-Bien points)",
        "measured": one / pool, "limit": 2.0, "unit": "x",
        "detail": (f"one worker {one:.3g} ms/point (one BLAS thread), pool {pool:.3g} ms/point, one worker without"
                   f" the BLAS limit {free:.3g} ms/point; best of {len(walls['one'])} run(s), 1-min load"
                   f" {os.getloadavg()[0]:.1f}; {os.cpu_count()} cores, OPENBLAS_NUM_THREADS {blas}; results identical:"
                   f" {same}"),
    }]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="sweeps per mode (default 3)")
    ap.add_argument("--quick", action="store_true", help="a 5 x 5 grid instead of 21 x 21")
    args = ap.parse_args()

    import distributed

    pts = points(args.quick)
    # read before the cluster starts: its nannies set OPENBLAS_NUM_THREADS=1 etc. in this process's environment
    blas = {v: os.environ.get(v, "unset") for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        startup = time.perf_counter() - t0
        modes = {
            "local, in this process": (1, {"workers": 1}),
            "local process pool": (2, {"workers": 2}),
            "Dask LocalCluster (loopback)": (2, {"scheduler": cluster.scheduler_address}),
        }
        walls: dict[str, list[float]] = {m: [] for m in modes}
        results: dict[str, list] = {}
        for _ in range(args.repeats):  # round robin, so that a burst of other load hits every mode alike
            for m, (_, kw) in modes.items():
                w, results[m] = timed(pts, **kw)
                walls[m].append(w)
    load1 = os.getloadavg()[0]

    n_side = int(round(np.sqrt(len(pts))))
    print(f"Kim-Bien sweep of Figs. 2, 3: {n_side} x {n_side} = {len(pts)} points, 10 trials each, N = 1000; "
          f"{args.repeats} run(s) per mode; distributed {distributed.__version__}, {os.cpu_count()} cores")
    print(f"{'mode':<30} {'workers':>7} {'first s':>8} {'median s':>9} {'min s':>7} {'speed-up':>9} {'same':>5}")
    ref = results["local, in this process"]
    base = statistics.median(walls["local, in this process"])
    for m, (n, _) in modes.items():
        med = statistics.median(walls[m])
        print(f"{m:<30} {n:>7} {walls[m][0]:8.2f} {med:9.2f} {min(walls[m]):7.2f} {base / med:8.2f}x "
              f"{str(results[m] == ref):>5}")
    print("\nspeed-up: median of one worker / median of the mode; 'same': results identical to one worker's")
    print(f"LocalCluster start-up (scheduler + 2 worker processes): {startup:.2f} s, not in the sweep times")
    print(f"BLAS threads in this process and the local pool: {blas}; Dask workers: 1 (their default)")
    print(f"per point, one worker: {1e3 * base / len(pts):.1f} ms; 1-min load average {load0:.2f} before, "
          f"{load1:.2f} after (other processes on the machine distort the times)")


if __name__ == "__main__":
    main()
