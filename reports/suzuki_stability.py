"""Design report: Suzuki et al., sections 3-4 (sampled zeros, position vs position + velocity learning).

A thin script over :mod:`workbench.studies.suzuki_joint` (where the computations, figures and
``check`` live). Writes ``reports/out/suzuki_stability/``. ``python -m reports.suzuki_stability``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import suzuki_joint as study
from workbench.studies.suzuki_joint import (  # noqa: F401 - the names this script exported before the move
    PROBLEM,
    joint_models,
    max_zero,
    position_operator,
    table3_model,
)


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report into ``out_root`` (:func:`workbench.studies.suzuki_joint.build_report`)."""
    return study.build_report(out_root, problem)


def check(problem=None) -> list[dict]:
    """``workbench check suzuki_joint`` (:func:`workbench.studies.suzuki_joint.check`)."""
    return study.check(problem)


if __name__ == "__main__":
    print(main())
