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

The numbers become two verdicts (:mod:`workbench.verdict`), each ``converges`` / ``marginal`` / ``fails``
with the tolerance :data:`~workbench.verdict.MARGIN` and a reason in words: ``asymptotic`` (the finite
trial's spectral radius decides; the frequency criterion is the long-trial view) and ``monotone`` (the
induced norm decides).

**Model and true plants.** The laws are designed on the model (``[plant]``, in the ``[controller]``'s loop
when there is one) and verified on the plants of ``[true_plant]`` and ``[[plant_set]]``:
:func:`verification_cases` gives the same designed law on each of their trials, :func:`check_problem`
the rows of every criterion on the model, on each true plant and the worst case over the set, and
:func:`run_case` runs a case on its trial (the true plant's, for a verification case).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import InputGrowthWarning, LearningDivergenceWarning, WorkbenchError
from .lifted import LiftedSystem, lift
from .operators.base import LearningOperator
from .operators.filter import FilterOperator  # moved to workbench.operators.filter; the old import path
from .plants import Plant
from .problems import DesignSpec, Problem, ProblemError, build_design
from .simulation import History, run_trials
from .stability import learning_criterion, lifted_criteria
from .verdict import MARGIN, asymptotic_verdict, combined_reason, monotone_verdict

__all__ = [
    "CHECK_KEYS", "DesignCase", "FilterOperator", "build_operator", "check_case", "check_problem", "design_cases",
    "reference_signal", "run_case", "sampled_plant", "sampling_periods", "trial_length", "verification_cases",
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
    """One design at one sampling period: the law designed on the model's lifted trial, and the plant and trial
    it is checked and run on (the model's for :func:`design_cases`, a true plant's for
    :func:`verification_cases`)."""

    name: str
    kind: str
    T: float
    plant: Plant
    lifted: LiftedSystem
    operator: LearningOperator
    reference: np.ndarray
    role: str = "model"  # "model", "true" ([true_plant]) or "set" (a [[plant_set]] member)

    @property
    def on_model(self) -> bool:
        """True when the case's trial is the one its law was designed on."""
        return self.operator.lifted_ is self.lifted

    @property
    def plant_name(self) -> str:
        """``"model"`` on the model, else the verification plant's name."""
        return "model" if self.on_model else (self.plant.name or "true plant")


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


def verification_cases(problem: Problem, case: DesignCase) -> list[DesignCase]:
    """The design ``case`` (designed on the model) on every plant it is verified on
    (:meth:`Problem.verification_plants <workbench.problems.Problem.verification_plants>`): the same law and
    reference on each plant's trial of the same length; empty when the problem declares none."""
    out = []
    for v in problem.verification_plants(case.T):
        out.append(DesignCase(case.name, case.kind, case.T, v.plant, lift(v.plant, case.lifted.N), case.operator,
                              case.reference, role=v.role))
    return out


#: The keys of a :func:`check_case` row, in order (``criterion_error`` and ``max_input`` when they apply).
CHECK_KEYS = ("design", "kind", "T", "N", "criterion", "spectral_radius", "induced_norm", "converges", "plant",
              "asymptotic", "monotone", "tolerance", "reason")


def check_case(case: DesignCase, history: History | None = None, tolerance: float = MARGIN) -> dict[str, Any]:
    r"""The criteria that apply to one designed case, as its declared tags say (see the module docstring),
    on the case's plant (the model, or a true plant for a :func:`verification_cases` case).

    * ``learning_filter`` (and not ``two_trial``: a two-trial law's ``filter_`` leaves out its
      :math:`e_{k-1}` term): Suzuki et al.'s :math:`\sup_\omega |Q(1 - H G)|` of ``filter_`` (``Q = 1``
      without a ``q_filter``), ``criterion``;
    * ``linear``: the spectral radius and induced norm of the lifted trial-to-trial map from
      ``lifted_matrices()`` (with a Q-filter, of the input map :math:`Q(I - L_0 G)`, ``lifted_q()``).

    The row (:data:`CHECK_KEYS`): ``asymptotic`` and ``monotone`` are the verdicts' states
    (:func:`workbench.verdict.asymptotic_verdict`, :func:`~workbench.verdict.monotone_verdict`), ``reason``
    both in words, ``tolerance`` their margin; ``converges`` is the asymptotic verdict as True / False, None
    when marginal or when no criterion applies (a law that is neither linear nor a filter: a constrained
    NOILC, whose theory is the monotone decrease on the model; Gradient with the steepest-descent step;
    ModelFree, whose update is measured on the plant). ``plant`` is ``"model"`` or the true plant's name.
    With ``history`` (a run of this case), ``max_input`` is the largest :math:`|u|` over its trials and
    ``input_growth`` whether it grew at the end.
    """
    row: dict[str, Any] = {"design": case.name, "kind": case.kind, "T": case.T, "N": case.lifted.N,
                           "criterion": None, "spectral_radius": None, "induced_norm": None, "converges": None,
                           "plant": case.plant_name}
    op = case.operator
    tags = op.tags()
    q = getattr(op, "q_filter_", None)
    if tags.learning_filter and not tags.two_trial:
        try:
            kwargs = {} if q is None else {"q_filter": q}
            row["criterion"] = learning_criterion(case.plant, op.filter_, **kwargs).value
        except WorkbenchError as exc:  # e.g. a filter the criterion's forms do not cover, an unstable true plant
            row["criterion_error"] = str(exc)
    if tags.linear:
        L0, L1 = op.lifted_matrices()
        Q = op.lifted_q() if q is not None and hasattr(op, "lifted_q") else None
        lc = lifted_criteria(case.lifted.G, L0, L1, **({} if Q is None else {"Q": Q}), N=case.lifted.N)
        row["spectral_radius"], row["induced_norm"] = lc.spectral_radius, lc.induced_norm
        # how the radius was found ("bound": the induced norm's upper bound on it) and each value's stated error
        row["spectral_radius_method"] = lc.method
        row["spectral_radius_error"], row["induced_norm_error"] = lc.spectral_radius_error, lc.induced_norm_error
    row.update(_verdicts(row, bool(tags.causal), case.lifted.N, tolerance))
    if history is not None:
        row["max_input"] = float(np.max(history.max_input)) if history.n_trials else None
        row["input_growth"] = history.input_growth is not None
        row["diverged_at"] = history.diverged_at
    return row


def _verdicts(row: Mapping[str, Any], causal: bool, N: int | None, tolerance: float) -> dict[str, Any]:
    """``asymptotic``, ``monotone``, ``tolerance``, ``reason`` and ``converges`` from a row's numbers; each verdict's
    margin widened by the stated error of its value (the row's ``spectral_radius_error`` / ``induced_norm_error``: an
    iterative induced norm's, ``LiftedCriteria.induced_norm_error``), so that a value the iteration cannot place on
    one side of 1 is ``marginal``."""
    crit, rho, norm = row.get("criterion"), row.get("spectral_radius"), row.get("induced_norm")
    rho_error, norm_error = row.get("spectral_radius_error") or 0.0, row.get("induced_norm_error") or 0.0
    asym = None if rho is None and crit is None else asymptotic_verdict(
        spectral_radius=rho, criterion=crit, causal=causal, N=N, tolerance=_widened(tolerance, rho_error),
        bound=row.get("spectral_radius_method") == "bound")
    mono = None if norm is None and crit is None else monotone_verdict(
        induced_norm=norm, criterion=crit, causal=causal, N=N, tolerance=_widened(tolerance, norm_error))
    return {"converges": None if asym is None else asym.converges,
            "asymptotic": None if asym is None else asym.state, "monotone": None if mono is None else mono.state,
            "tolerance": tolerance, "reason": combined_reason(asym, mono)}


def _widened(tolerance: float, error: float) -> float:
    """The verdict margin plus a value's stated error (kept below 1, where a verdict's tolerance must stay)."""
    return tolerance if not error else min(float(tolerance) + float(error), 0.999)


def _worst(rows: list[dict[str, Any]], causal: bool, tolerance: float) -> dict[str, Any]:
    """The worst case over a plant set's rows: the largest of each criterion, and its verdicts."""
    first = rows[0]
    out: dict[str, Any] = {k: first[k] for k in ("design", "kind", "T", "N")}
    for key in ("criterion", "spectral_radius", "induced_norm"):
        vals = [r[key] for r in rows if r.get(key) is not None]
        out[key] = max(vals) if len(vals) == len(rows) else None  # not a worst case unless every member has it
    for key in ("spectral_radius_error", "induced_norm_error"):  # the widest stated error widens the worst case
        if any(key in r for r in rows):
            out[key] = max(r.get(key) or 0.0 for r in rows)
    if out["spectral_radius"] is not None:  # the worst radius is a bound if the member that gave it reported one
        worst = max(rows, key=lambda r: r["spectral_radius"])
        if "spectral_radius_method" in worst:
            out["spectral_radius_method"] = worst["spectral_radius_method"]
    out["converges"] = None
    out["plant"] = f"worst of the set ({len(rows)})"
    out.update(_verdicts(out, causal, first["N"], tolerance))
    if all("max_input" in r for r in rows):
        vals = [r["max_input"] for r in rows if r["max_input"] is not None]
        out["max_input"] = max(vals) if vals else None
        out["input_growth"] = any(r["input_growth"] for r in rows)
    return out


def check_problem(problem: Problem, run: bool = True, tolerance: float = MARGIN, T: float | None = None,
                  design: str | None = None) -> list[dict[str, Any]]:
    """Every design at every period (or the given ones), checked on the model, on the ``[true_plant]``, on each
    ``[[plant_set]]`` member and as the worst case over the set (a row ``plant = "worst of the set (n)"``).

    With ``run`` (default), each case also runs ``problem.n_trials`` trials on its plant, and its row gets
    ``max_input``, ``input_growth`` and ``diverged_at`` (a divergence or an input growth is a result here, not
    a warning).
    """
    rows = []
    for case in design_cases(problem, T=T, design=design):
        cases = [case, *verification_cases(problem, case)]
        case_rows = []
        for c in cases:
            h = None
            if run:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", LearningDivergenceWarning)
                    warnings.simplefilter("ignore", InputGrowthWarning)
                    h = run_case(c, problem.n_trials)
            case_rows.append(check_case(c, h, tolerance))
        rows += case_rows
        members = [r for r, c in zip(case_rows, cases, strict=True) if c.role == "set"]
        if len(members) > 1:
            rows.append(_worst(members, bool(case.operator.tags().causal), tolerance))
    return rows


def run_case(case: DesignCase, n_trials: int, progress: bool = False) -> History:
    """Run the learning on the case's trial: the model's for :func:`design_cases` (a design check), a true
    plant's for :func:`verification_cases` (the law designed on the model, run on the true plant)."""
    return run_trials(case.lifted, case.operator, case.reference, n_trials, progress=progress)
