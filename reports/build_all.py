"""Build every design report into reports/out/ (``make report``), then the index page linking them.

A thin script over :func:`workbench.studies.build_reports`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import build_reports, generic_problems, report_names  # noqa: F401 - generic_problems re-exported

#: The report modules, in the order they are built.
REPORTS = report_names()


def main(names: list[str] | None = None, out_root: Path | str = OUT_DIR) -> int:
    """Build the reports ``names`` (default: every study and the generic report of every problem with
    ``[[design]]`` entries) into ``out_root``, then ``out_root/index.html``. Returns the exit status (0)."""
    build_reports(names, out_root)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or None))
