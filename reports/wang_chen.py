"""Design report: Wang and Chen, adaptive learning for unstable nonminimum-phase plants (section 4).

A thin script over :mod:`workbench.studies.wang_chen` (the computations, figures and ``check`` live
there): examples 1 and 2 against Tables 1 and 2, and NOILC / the lifted inverse beside them. Writes
``reports/out/wang_chen/``. ``python -m reports.wang_chen``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.reporting import OUT_DIR
from workbench.studies import wang_chen as study
from workbench.studies.wang_chen import EXAMPLES, desired, lifted_comparison, run_example  # noqa: F401 - exported


def main(out_root: Path = OUT_DIR, problem: str | Path | None = None) -> Path:
    """Build the report into ``out_root`` (both examples unless ``problem`` names one)."""
    return study.build_report(out_root, problem)


def check(problem) -> list[dict]:
    """``workbench check wang_chen_nmp2`` (:func:`workbench.studies.wang_chen.check`)."""
    return study.check(problem)


if __name__ == "__main__":
    print(main())
