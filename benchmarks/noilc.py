"""Timing of the norm-optimal updates: the convex programmes (cvxpy + clarabel, dense lifted and
sparse state space) with input bounds active on part of the trial, clarabel called directly on
cvxpy's matrices, and the unconstrained fast paths (Cholesky, banded KKT).

Run by hand: ``.venv/bin/python benchmarks/noilc.py [--quick] [--long]``. Prints a table of
medians over re-solves (trials 2..k); "first" is the first update (cvxpy compiles the programme
then). "outside" is the share of a re-solve's wall time spent outside the solver (parameter
stuffing, solution recovery, the status check). The plant is 1/(s+1)^3 sampled at 10 ms
(3 states, relative degree 1 after ZOH); the reference a sinusoid of amplitude 2 with bounds
|u| <= 1.5, so the bounds bind on roughly half the trial.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import workbench as wb

PLANT = wb.Plant.from_tf([1.0], [1.0, 3.0, 3.0, 1.0]).discretize(0.01)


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

    op = wb.NormOptimal(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), formulation="sparse").design(wb.lift(PLANT, N))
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--long", action="store_true", help="also N = 100,000 through cvxpy")
    args = ap.parse_args()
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
        op = wb.NormOptimal(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), formulation=form)
        setup, first, med, outside, cert, active = run(op, N, 3 if form == "dense" and N >= 1000 else trials)
        print(f"{form:>11} {N:>7} {setup:8.3f} {first:8.3f} {med:10.4f} {outside:8.1%} {cert:9.1e}"
              f" {active.get('input bounds', 0):>7}")

    N = 5000
    t_direct = direct_clarabel(N)
    op = wb.NormOptimal(Q=1.0, R=1e-3, bounds=(-1.5, 1.5), formulation="sparse")
    _, _, med, _, _, _ = run(op, N, trials)
    print(f"\nclarabel directly on cvxpy's matrices, N = {N}: {t_direct:.4f} s per solve"
          f" (through cvxpy {med:.4f} s; ratio {med / t_direct:.2f})")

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
