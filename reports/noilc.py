"""Design report: norm-optimal and inverse-based learning posed as convex programmes.

A thin script over :mod:`workbench.studies.noilc` (the computations, figures and ``check`` live
there). Writes ``reports/out/noilc/``. ``python -m reports.noilc``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import noilc as study
from workbench.studies.noilc import PROBLEM, hinf, learn, quintic  # noqa: F401 - the names this script exported


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report into ``out_root`` (:func:`workbench.studies.noilc.build_report`)."""
    return study.build_report(out_root, problem)


def check(problem=None) -> list[dict]:
    """``workbench check noilc`` (:func:`workbench.studies.noilc.check`)."""
    return study.check(problem)


if __name__ == "__main__":
    print(main())
