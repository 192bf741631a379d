"""Build every design report into reports/out/ (``make report``)."""

from __future__ import annotations

import importlib
import sys
import time

#: The report modules, in the order they are built.
REPORTS = ["kim_bien", "suzuki_stability", "noilc", "suzuki_arm"]


def main(names: list[str] | None = None) -> int:
    for name in names or REPORTS:
        t0 = time.perf_counter()
        module = importlib.import_module(f"reports.{name}")
        out = module.main()
        print(f"report {name}: {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or None))
