r"""Designs declared in a problem file: build, check and run them (what ``workbench check`` / ``run``
and the generic report do).

A problem with ``[[design]]`` entries (``problems/README.md``) names a plant, sampling periods, a
trial and a reference; what they give (periods, sampled plants, trial lengths, references, the laws)
is derived once, by :class:`workbench.problems.Problem`; the functions here of the same names are thin
wrappers kept for their callers. Every design is built from the operator registry
(``registry.create(kind, **params)``) at every period, designed on the lifted trial with the reference
(``design(lifted, reference)``), and checked by the criteria its declared tags (``op.tags()``) say apply:

* ``learning_filter`` (one-trial laws): Suzuki et al.'s :math:`\sup_\omega |1 - H G| < 1` (exact
  H-infinity norm) of the law's filter :math:`H(z)`, ``filter_``;
* ``linear``: the spectral radius and the induced norm of the lifted error map :math:`I - G L_0` (with
  the two-trial companion for Kim and Bien) from the law's ``lifted_matrices()``;
* neither (e.g. a constrained norm-optimal law, not linear): its monotone decrease on the model is its
  theory, and ``run`` shows it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import WorkbenchError
from .lifted import LiftedSystem, lift
from .operators.base import LearningOperator
from .operators.filter import FilterOperator  # moved to workbench.operators.filter; the old import path
from .plants import Plant
from .problems import DesignSpec, Problem, ProblemError, build_design
from .simulation import History, run_trials
from .stability import learning_criterion, lifted_criteria

__all__ = [
    "DesignCase", "FilterOperator", "build_operator", "check_case", "design_cases", "reference_signal", "run_case",
    "sampled_plant", "sampling_periods", "trial_length",
]


def sampling_periods(problem: Problem) -> list[float]:
    """The periods of a problem (:attr:`Problem.periods <workbench.problems.Problem.periods>`)."""
    return problem.periods


def sampled_plant(problem: Problem, T: float) -> Plant:
    """The plant sampled at ``T`` (:meth:`Problem.sampled_plant <workbench.problems.Problem.sampled_plant>`)."""
    return problem.sampled_plant(T)


def trial_length(problem: Problem, T: float) -> int:
    """``N`` at period ``T`` (:meth:`Problem.trial_length <workbench.problems.Problem.trial_length>`)."""
    return problem.trial_length(T)


def reference_signal(problem: Problem, t: np.ndarray, ny: int) -> np.ndarray:
    """The reference ``(N, ny)`` at the times ``t`` (:meth:`Problem.reference_signal
    <workbench.problems.Problem.reference_signal>`)."""
    return problem.reference_signal(t, ny)


def build_operator(spec: DesignSpec | Mapping[str, Any], T: float) -> LearningOperator:
    """The law of one ``[[design]]`` entry (typed, or a raw table, validated first) at sampling period ``T``:
    ``registry.create(kind, **params)`` (:func:`workbench.problems.build_design`)."""
    return build_design(spec, T)


@dataclass
class DesignCase:
    """One design at one sampling period, designed on the lifted trial."""

    name: str
    kind: str
    T: float
    plant: Plant
    lifted: LiftedSystem
    operator: LearningOperator
    reference: np.ndarray


def design_cases(problem: Problem, T: float | None = None, design: str | None = None) -> list[DesignCase]:
    """Every ``[[design]]`` at every period (or the given ones), designed: ``op.design(lifted, reference)``."""
    specs = problem.designs
    if not specs:
        raise ProblemError(f"{problem.path}: declares no [[design]] entries (a study problem: see its report)")
    if design is not None:
        specs = (problem.design(design),)  # ProblemError lists the names
    cases = []
    for Ts in problem.periods if T is None else [T]:
        plant = problem.sampled_plant(Ts)
        if not plant.is_stable():
            raise ProblemError(
                f"{problem.path}: the sampled plant at T = {Ts} s is unstable (poles of modulus"
                f" {np.max(np.abs(plant.poles())):.4g}); the learning criteria need a stable plant (close a loop first)"
            )
        lifted = lift(plant, problem.trial_length(Ts))
        ref = problem.reference_signal(lifted.t_output, plant.ny)
        for spec in specs:
            op = problem.build_operator(spec, Ts)
            op.design(lifted, ref)
            cases.append(DesignCase(spec.name, spec.kind, Ts, plant, lifted, op, ref))
    return cases


def check_case(case: DesignCase) -> dict[str, Any]:
    r"""The criteria that apply to one designed case, as its declared tags say (see the module docstring).

    * ``learning_filter`` (and not ``two_trial``: a two-trial law's ``filter_`` leaves out its
      :math:`e_{k-1}` term): Suzuki et al.'s :math:`\sup_\omega |1 - H G|` of ``filter_``, ``criterion``;
    * ``linear``: the spectral radius and induced norm of the lifted error map from ``lifted_matrices()``.

    ``converges`` is every applicable bound below 1 (the spectral radius alone when it is the only one),
    None when no criterion applies (a constrained law: its theory is the monotone decrease on the model).
    """
    row: dict[str, Any] = {"design": case.name, "kind": case.kind, "T": case.T, "N": case.lifted.N,
                           "criterion": None, "spectral_radius": None, "induced_norm": None}
    op = case.operator
    tags = op.tags()
    if tags.learning_filter and not tags.two_trial:
        try:
            row["criterion"] = learning_criterion(case.plant, op.filter_).value
        except WorkbenchError as exc:  # e.g. a filter the criterion's forms do not cover
            row["criterion_error"] = str(exc)
    if tags.linear:
        L0, L1 = op.lifted_matrices()
        lc = lifted_criteria(case.lifted.G, L0, L1)
        row["spectral_radius"], row["induced_norm"] = lc.spectral_radius, lc.induced_norm
    verdicts = [v < 1 for v in (row["criterion"], row["induced_norm"]) if v is not None]
    row["converges"] = None if row["spectral_radius"] is None and row["criterion"] is None else (
        all(verdicts) if verdicts else row["spectral_radius"] < 1)
    return row


def run_case(case: DesignCase, n_trials: int, progress: bool = False) -> History:
    """Run the learning on the sampled plant (the model is the plant: a design check, not a robustness study)."""
    return run_trials(case.lifted, case.operator, case.reference, n_trials, progress=progress)
