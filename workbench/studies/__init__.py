"""The paper studies as package API, and the registry that finds them.

Each study module (:mod:`.kim_bien`, :mod:`.suzuki_joint`, :mod:`.noilc`, :mod:`.suzuki_arm`,
:mod:`.wang_chen`) holds what its report computes as public functions, its figures as functions
returning matplotlib Figures, ``check(problem) -> list[dict]`` (``workbench check NAME``) and
``build_report(out_root, problem=None) -> Path`` (``workbench report NAME``). :mod:`.generic` is the
report of any problem with ``[[design]]`` entries. The scripts in ``reports/`` are thin wrappers.

:data:`STUDIES` maps a report name to its :class:`Study`; a study's module is imported on first use,
so importing this package loads nothing heavy. ``study_for_problem("suzuki_joint")`` is the
``suzuki_stability`` study: the ``problems`` field says which study covers which problem file.
"""

from __future__ import annotations

import importlib
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from ..exceptions import ArgumentTypeError, ChoiceError

__all__ = ["STUDIES", "Study", "build_reports", "generic_problems", "report_names", "study_for_problem"]


@dataclass(frozen=True)
class Study:
    """One paper study: its report ``name`` (the output folder), ``title``, the ``problems`` it covers
    (names in ``problems/``, the first is its default) and its ``module`` (dotted, imported lazily)."""

    name: str
    title: str
    problems: tuple[str, ...]
    module: str

    def load(self) -> ModuleType:
        """The study's module (imported on first use)."""
        return importlib.import_module(self.module)

    def check(self, problem: Any = None) -> list[dict]:
        """The study's criteria rows for ``workbench check`` (``problem``: a loaded
        :class:`~workbench.problems.Problem`; default: the study's first problem)."""
        if problem is None:
            from ..problems import load_problem

            problem = load_problem(self.problems[0])
        return self.load().check(problem)

    def build_report(self, out_root: Path | str | None = None, problem: str | Path | None = None) -> Path:
        """Write the study's report under ``out_root`` (default ``reports/out``); returns its folder."""
        return self.load().build_report(out_root, problem)


#: Every study, in the order ``make report`` builds them (report name -> :class:`Study`).
STUDIES: dict[str, Study] = {s.name: s for s in (
    Study("kim_bien", "Kim and Bien: robust iterative learning control (section 4)", ("kim_bien",),
          "workbench.studies.kim_bien"),
    Study("suzuki_stability", "Suzuki et al.: sampled zeros and position + velocity learning", ("suzuki_joint",),
          "workbench.studies.suzuki_joint"),
    Study("noilc", "Norm-optimal and inverse-based learning as convex programmes", ("noilc",),
          "workbench.studies.noilc"),
    Study("suzuki_arm", "Suzuki et al.: learning on the nonlinear two-link arm", ("suzuki_arm",),
          "workbench.studies.suzuki_arm"),
    Study("wang_chen", "Wang and Chen: adaptive learning for unstable nonminimum-phase plants",
          ("wang_chen_nmp2", "wang_chen_nmp3"), "workbench.studies.wang_chen"),
    Study("basis_functions", "Basis-function ILC: a feedforward that extrapolates to a new reference",
          ("basis_functions",), "workbench.studies.basis"),
    Study("point_to_point", "Point-to-point ILC: least input energy through via points and dwell windows",
          ("point_to_point",), "workbench.studies.point_to_point"),
    Study("measured_frf", "Learning from measured data: the criterion on FRF data, and plants from trials",
          ("measured_servo",), "workbench.studies.measured_frf"),
    Study("robust", "Robust certificates: the two-mass servo over a box of load inertia and belt stiffness",
          ("robust_servo",), "workbench.studies.robust"),
    Study("frf_design", "The learning filter from measured FRF data alone, L and Q together", ("frf_design",),
          "workbench.studies.frf_design"),
)}


def report_names() -> list[str]:
    """The study report names in build order (kim_bien, suzuki_stability, noilc, suzuki_arm, wang_chen)."""
    return list(STUDIES)


def study_for_problem(name: str) -> Study | None:
    """The study covering the problem ``name`` (a name in ``problems/``, or a study's report name), or ``None``."""
    if not isinstance(name, str):
        raise ArgumentTypeError(f"study_for_problem: name must be a problem name (str); got {type(name).__name__}")
    if name in STUDIES:
        return STUDIES[name]
    return next((s for s in STUDIES.values() if name in s.problems), None)


def generic_problems() -> list[str]:
    """The shipped problems with ``[[design]]`` entries: each gets the generic report (:mod:`.generic`)."""
    from ..problems import known_problems, load_problem

    return [n for n in known_problems() if load_problem(n).designs]


def build_reports(names: list[str] | None = None, out_root: Path | str | None = None) -> list[Path]:
    """Build the study reports ``names`` (default: every study, then the generic report of every shipped
    problem with ``[[design]]`` entries) into ``out_root`` (default ``reports/out``), then the index page
    (:func:`workbench.reporting.write_index`). Prints one line per report; returns the report folders."""
    from ..reporting import OUT_DIR, write_index

    root = Path(out_root) if out_root is not None else OUT_DIR
    unknown = [n for n in names or [] if n not in STUDIES]
    if unknown:
        raise ChoiceError(f"build_reports: unknown report(s) {unknown}; the studies are {report_names()}")
    out = []
    for name in names or report_names():
        t0 = time.perf_counter()
        out.append(STUDIES[name].build_report(root))
        print(f"report {name}: {out[-1]} ({time.perf_counter() - t0:.1f} s)")
    if names is None:
        from . import generic

        for name in generic_problems():
            t0 = time.perf_counter()
            out.append(generic.build_report(root, name))
            print(f"report {name}: {out[-1]} ({time.perf_counter() - t0:.1f} s)")
    print(f"index: {write_index(root)}")
    sys.stdout.flush()
    return out
