"""Design report: the learning criterion from measured FRF data, and plants identified from recorded trials.

A thin script over :mod:`workbench.studies.measured_frf` (the computations, figures and ``check`` live there).
Writes ``reports/out/measured_frf/``. ``python -m reports.measured_frf``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import measured_frf as study
from workbench.studies.measured_frf import PROBLEM


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report into ``out_root`` (:func:`workbench.studies.measured_frf.build_report`)."""
    return study.build_report(out_root, problem)


def check(problem=None) -> list[dict]:
    """``workbench check measured_servo`` (:func:`workbench.studies.measured_frf.check`)."""
    return study.check(problem)


if __name__ == "__main__":
    print(main())
