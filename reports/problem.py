"""The generic design report of any problem with ``[[design]]`` entries (``workbench report NAME``).

A thin script over :mod:`workbench.studies.generic`. Writes ``reports/out/<problem>/``.
``python -m reports.problem [NAME_OR_PATH]``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import generic


def main(out_root: Path = OUT_DIR, problem: str | Path = "example_servo") -> Path:
    """Build the report of ``problem`` into ``out_root / <name>``."""
    return generic.build_report(out_root, problem)


if __name__ == "__main__":
    import sys

    print(main(problem=sys.argv[1] if len(sys.argv) > 1 else "example_servo"))
