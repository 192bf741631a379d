"""Import time of the workbench against numpy + scipy.linalg + scipy.sparse, and the first-use cost of
the libraries it loads lazily (issue 11, section 4: the aim is ``import workbench`` within 1.5 times
the baseline).

Run by hand: ``.venv/bin/python benchmarks/import_time.py [--runs 10]``. Every sample is a fresh
interpreter that times one statement with ``time.perf_counter`` around it (the interpreter's own
start-up is not counted, the same for every row); the statements take turns, run after run, so that
other load on the machine hits all of them alike. The table gives the median and the spread
(min..max) of each, and the ratio of the median to the baseline's.

The second table is what the lazy parts cost when first used: in an interpreter that has already
imported the baseline and the workbench, the time of the import that the first use triggers
(cvxpy for the convex programmes, casadi for the arm and the backstepping feedback, python-control
for ``Plant.to_control`` and the exact criterion, scipy.signal for filtering, matplotlib for figures).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys

BASELINE = "import numpy, scipy.linalg, scipy.sparse"
#: What a user's first lines import.
IMPORTS = [
    BASELINE,
    "import workbench",
    "import workbench.operators",
    "from workbench import Plant, lift, LearningFilter",
    "from workbench import *",
]
#: The lazily loaded libraries, each imported after the baseline and the workbench.
LAZY = {
    "cvxpy": "import cvxpy",
    "casadi": "import casadi",
    "python-control": "import control",
    "scipy.signal": "import scipy.signal",
    "matplotlib": "import matplotlib.pyplot",
}
_SETUP = f"{BASELINE}; import workbench"


def sample(statement: str, setup: str = "") -> float:
    """Seconds that ``statement`` takes in a fresh interpreter, after ``setup`` (not timed)."""
    code = f"{setup}\nimport time\nt = time.perf_counter()\n{statement}\nprint(time.perf_counter() - t)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(res.stdout.strip().splitlines()[-1])


def measure(statements: list[str], runs: int, setup: str = "") -> dict[str, list[float]]:
    """``runs`` samples of each statement, interleaved; one untimed warm-up run first (disk cache)."""
    for s in statements:
        sample(s, setup)
    times: dict[str, list[float]] = {s: [] for s in statements}
    for _ in range(runs):
        for s in statements:
            times[s].append(sample(s, setup))
    return times


def _ms(x: float) -> str:
    return f"{1e3 * x:8.1f}"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=10, help="fresh interpreters per statement (default 10)")
    args = ap.parse_args(argv)

    times = measure(IMPORTS, args.runs)
    base = statistics.median(times[BASELINE])
    print(f"Import time, median of {args.runs} fresh interpreters each ({sys.executable}):\n")
    width = max(map(len, IMPORTS))
    print(f"{'statement':<{width}}  {'median ms':>9}  {'min..max ms':>19}  {'/ baseline':>10}")
    for s in IMPORTS:
        t = times[s]
        med = statistics.median(t)
        spread = f"{1e3 * min(t):.1f}..{1e3 * max(t):.1f}"
        print(f"{s:<{width}}  {_ms(med):>9}  {spread:>19}  {med / base:10.2f}")
    ratio = statistics.median(times["import workbench"]) / base
    print(f"\n`import workbench` / baseline = {ratio:.2f} (aim: <= 1.5): {'met' if ratio <= 1.5 else 'NOT met'}")

    lazy = measure(list(LAZY.values()), args.runs, setup=_SETUP)
    print(f"\nFirst use of the lazy parts, after `{_SETUP}` (median of {args.runs}):\n")
    print(f"{'library':<15}  {'median ms':>9}  {'/ baseline':>10}")
    for name, s in LAZY.items():
        med = statistics.median(lazy[s])
        print(f"{name:<15}  {_ms(med):>9}  {med / base:10.2f}")


if __name__ == "__main__":
    main()
