"""Design report: Suzuki et al., section 5 (Fig. 6): the learning designs verified on the nonlinear arm.

A thin script over :mod:`workbench.studies.suzuki_arm` (the computations, figures and ``check``
live there). Writes ``reports/out/suzuki_arm/``. ``python -m reports.suzuki_arm``. A fast variant
(``main(fast=True)``: fewer trials, the 12 and 30 ms periods) serves the tests.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import suzuki_arm as study
from workbench.studies.suzuki_arm import PROBLEM, build_arm, joint_designs  # noqa: F401 - exported before the move


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM, fast: bool = False) -> Path:
    """Build the report into ``out_root`` (:func:`workbench.studies.suzuki_arm.build_report`)."""
    return study.build_report(out_root, problem, fast=fast)


def check(problem=None) -> list[dict]:
    """``workbench check suzuki_arm`` (:func:`workbench.studies.suzuki_arm.check`)."""
    return study.check(problem)


if __name__ == "__main__":
    print(main())
