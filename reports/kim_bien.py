"""Design report: Kim and Bien's robust learning law (section 4 of the paper).

A thin script over :mod:`workbench.studies.kim_bien` (the computations, the conventions, the figures
and ``check`` live there). Writes ``reports/out/kim_bien/``: ``report.md``, PNG figures and
``numbers.json``. Run ``python -m reports.kim_bien``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import kim_bien as study
from workbench.studies.kim_bien import (  # noqa: F401 - the names this script exported before the move
    PROBLEM,
    VelocityStateDisturbance,
    _setup_for,
    law,
    robustness,
    setup,
    sweep_point,
)
from workbench.studies.kim_bien import grid as _grid  # noqa: F401 - benchmarks/sweeps.py imports it


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report from ``problem`` (a name in ``problems/`` or a TOML path) into ``out_root``."""
    return study.build_report(out_root, problem)


def check(problem=None) -> list[dict]:
    """``workbench check kim_bien`` (:func:`workbench.studies.kim_bien.check`)."""
    return study.check(problem)


if __name__ == "__main__":
    print(main())
