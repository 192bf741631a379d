r"""Designs declared in a problem file: build, check and run them (what ``workbench check`` / ``run``
and the generic report do).

A problem with ``[[design]]`` entries (``problems/README.md``) names a plant, sampling periods, a
trial and a reference; every design is built at every period, designed on the lifted trial, and
checked by the criteria that apply to it:

* Suzuki et al.'s :math:`\sup_\omega |1 - H G| < 1` (exact H-infinity norm) for a law that is a
  learning filter :math:`H(z)`;
* the spectral radius and the induced norm of the lifted error map :math:`I - G L_0` (with the
  two-trial companion for Kim and Bien) for every law with lifted matrices;
* for a constrained norm-optimal law neither applies (it is not linear): its monotone decrease on
  the model is its theory, and ``run`` shows it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .exceptions import WorkbenchError
from .filters import LearningFilter
from .lifted import LiftedSystem, lift
from .operators import DType, KimBien, ModelInverse, NormOptimal, OptimalFilter, PDType, PType
from .operators.base import LearningOperator
from .plants import Plant
from .problems import Problem, ProblemError
from .simulation import History, run_trials
from .stability import learning_criterion, lifted_criteria


class FilterOperator(LearningOperator):
    r"""A learning filter :math:`H(z)` used as a law: :math:`u_{k+1} = u_k + H e_k` (one input)."""

    def __init__(self, H: LearningFilter) -> None:
        self.H = H

    def design(self, lifted: LiftedSystem) -> FilterOperator:
        if self.H.channels != lifted.ny or lifted.nu != 1:
            raise WorkbenchError(
                f"FilterOperator: the filter has {self.H.channels} channel(s); the plant has {lifted.nu} input(s),"
                f" {lifted.ny} output(s) (one input, one channel per output)"
            )
        self.filter_ = self.H
        self.lifted_ = lifted
        return self

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        lifted = self._check_designed("lifted_matrices")
        return self.H.lifted(lifted.N, shift=lifted.r), None


def sampling_periods(problem: Problem) -> list[float]:
    """The periods of a problem: ``[sampling] T`` (a number or a list), else the plant's ``dt``."""
    T = problem.get("sampling.T", None)
    if T is None:
        return [float(problem.get("plant.dt"))]
    return [float(t) for t in (T if isinstance(T, list) else [T])]


def sampled_plant(problem: Problem, T: float) -> Plant:
    """The plant sampled at ``T`` (ZOH), or as given when it is already discrete with ``dt = T``."""
    p = problem.plant()
    if p.dt is None:
        return p.discretize(T)
    if abs(p.dt - T) > 1e-12 * T:
        raise ProblemError(f"{problem.path}: the plant is sampled at {p.dt} s; [sampling] asks for {T} s")
    return p


def trial_length(problem: Problem, T: float) -> int:
    """``N``: ``[trial] N``, or the duration divided by ``T``."""
    N = problem.get("trial.N", None)
    if N is not None:
        return int(N)
    return int(round(float(problem.get("trial.duration")) / T))


def reference_signal(problem: Problem, t: np.ndarray, ny: int) -> np.ndarray:
    """The reference at the output times ``t`` as ``(N, ny)`` (the same on every output)."""
    ref = problem.get("reference")
    kind = ref["kind"]
    if kind == "polynomial":
        y = np.polyval(np.asarray(ref["coefficients"], dtype=float), t)
    elif kind == "sinusoid":
        y = ref.get("amplitude", 1.0) * np.sin(2 * np.pi * ref["frequency"] * t + ref.get("phase", 0.0))
    else:
        y = np.full_like(t, float(ref.get("value", 1.0)))
    return np.repeat(y[:, None], ny, axis=1)


def build_operator(spec: dict[str, Any], T: float) -> LearningOperator:
    """The operator of one ``[[design]]`` entry (validated by the loader) at sampling period ``T``."""
    kind = spec["kind"]
    if kind == "PType":
        return PType(spec["p"])
    if kind == "DType":
        return DType(spec["d"])
    if kind == "PDType":
        return PDType(p=spec["p"], d=spec["d"])
    if kind == "KimBien":
        return KimBien(spec["gamma"], spec["lam"], spec["phi"], spec["theta"], time=spec.get("time", "discrete"))
    if kind == "NormOptimal":
        return NormOptimal(Q=spec.get("Q", 1.0), R=spec.get("R", 1e-4), bounds=_pair(spec.get("bounds")),
                           rate_bounds=_pair(spec.get("rate_bounds")))
    if kind == "ModelInverse":
        return ModelInverse(rho=spec.get("rho", 0.0), gain=spec.get("gain", 1.0))
    if kind == "OptimalFilter":
        return OptimalFilter(spec["n_causal"], spec["n_noncausal"], n_grid=spec.get("n_grid", 1024))
    if kind == "Filter":
        return FilterOperator(LearningFilter.from_tf(spec["num"], spec["den"], dt=T, name=spec["name"]))
    raise ProblemError(f"unknown design kind {kind!r}")  # the loader has already refused it


def _pair(v):
    return None if v is None else (float(v[0]), float(v[1]))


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
    """Every ``[[design]]`` at every period (or the given ones), designed."""
    specs = problem.get("design", [])
    if not specs:
        raise ProblemError(f"{problem.path}: declares no [[design]] entries (a study problem: see its report)")
    if design is not None and design not in {d["name"] for d in specs}:
        raise ProblemError(f"{problem.path}: no design {design!r}; designs: {', '.join(d['name'] for d in specs)}")
    cases = []
    for Ts in sampling_periods(problem) if T is None else [T]:
        plant = sampled_plant(problem, Ts)
        if not plant.is_stable():
            raise ProblemError(
                f"{problem.path}: the sampled plant at T = {Ts} s is unstable (poles of modulus"
                f" {np.max(np.abs(plant.poles())):.4g}); the learning criteria need a stable plant (close a loop first)"
            )
        lifted = lift(plant, trial_length(problem, Ts))
        ref = reference_signal(problem, lifted.t_output, plant.ny)
        for spec in specs:
            if design is not None and spec["name"] != design:
                continue
            op = build_operator(spec, Ts)
            op.design(lifted)
            cases.append(DesignCase(spec["name"], spec["kind"], Ts, plant, lifted, op, ref))
    return cases


def check_case(case: DesignCase) -> dict[str, Any]:
    """The criteria that apply to one designed case (see the module docstring)."""
    row: dict[str, Any] = {"design": case.name, "kind": case.kind, "T": case.T, "N": case.lifted.N,
                           "criterion": None, "spectral_radius": None, "induced_norm": None}
    H = getattr(case.operator, "filter_", None)
    # Suzuki's criterion is for one-trial laws: a two-trial law's filter_ leaves out its e_(k-1) term
    if H is not None and not isinstance(H, list) and case.operator.n_past == 1:
        try:
            row["criterion"] = learning_criterion(case.plant, H).value
        except WorkbenchError as exc:
            row["criterion_error"] = str(exc)
    try:
        L0, L1 = case.operator.lifted_matrices()
    except WorkbenchError:
        L0 = None
    if L0 is not None:
        lc = lifted_criteria(case.lifted.G, L0, L1)
        row["spectral_radius"], row["induced_norm"] = lc.spectral_radius, lc.induced_norm
    verdicts = [v < 1 for v in (row["criterion"], row["induced_norm"]) if v is not None]
    row["converges"] = None if row["spectral_radius"] is None and row["criterion"] is None else (
        all(verdicts) if verdicts else row["spectral_radius"] < 1)
    return row


def run_case(case: DesignCase, n_trials: int, progress: bool = False) -> History:
    """Run the learning on the sampled plant (the model is the plant: a design check, not a robustness study)."""
    return run_trials(case.lifted, case.operator, case.reference, n_trials, progress=progress)
