"""Timing of the foundation: building G, applying it, and the learning criterion.

Run by hand: ``.venv/bin/python benchmarks/foundation.py``. Prints medians of repeats.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import workbench as wb
import workbench.lifted as lifted_mod


def median_time(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    plant = wb.Plant.from_ss([[0, 1], [-1, -2]], [[0], [1]], [[0, 1]]).discretize(1e-3)
    print(f"{'N':>7} {'build G (s)':>12} {'G u dense (s)':>14} {'G u sim (s)':>12} {'G^T e sim (s)':>14}")
    for N in (1000, 2000, 4000, 8000, 20000, 100000):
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


if __name__ == "__main__":
    main()
