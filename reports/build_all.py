"""Build every design report into reports/out/ (``make report``), then the index page linking them."""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

from workbench.problems import known_problems, load_problem
from workbench.reporting import OUT_DIR, write_index

#: The report modules, in the order they are built.
REPORTS = ["kim_bien", "suzuki_stability", "noilc", "suzuki_arm", "wang_chen"]


def generic_problems() -> list[str]:
    """The shipped problems with ``[[design]]`` entries: each gets the generic report (``reports.problem``)."""
    return [n for n in known_problems() if load_problem(n).get("design", [])]


def main(names: list[str] | None = None, out_root: Path | str = OUT_DIR) -> int:
    """Build the reports ``names`` (default: all of :data:`REPORTS` and the generic report of every
    problem with ``[[design]]`` entries) into ``out_root``.

    Each report module's ``main(out_root=...)`` is called in turn; then ``out_root/index.html``
    is written by :func:`workbench.reporting.write_index`. Returns the exit status (0).
    """
    out_root = Path(out_root)
    for name in names or REPORTS:
        t0 = time.perf_counter()
        module = importlib.import_module(f"reports.{name}")
        out = module.main(out_root=out_root)
        print(f"report {name}: {out} ({time.perf_counter() - t0:.1f} s)")
    if names is None:
        from reports import problem as generic

        for name in generic_problems():
            t0 = time.perf_counter()
            print(f"report {name}: {generic.main(out_root=out_root, problem=name)} ({time.perf_counter() - t0:.1f} s)")
    print(f"index: {write_index(out_root)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or None))
