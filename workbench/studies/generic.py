r"""The generic design report of any problem with ``[[design]]`` entries (``workbench report NAME``).

For every design at every sampling period: the learning criteria that apply (Suzuki's
:math:`\sup |1 - H G|` for filters, the lifted spectral radius and induced norm of :math:`I - G L_0`),
and the trials on the sampled plant. Writes ``<out_root>/<problem>/``. This is what a user gets for
their own plant by copying ``problems/example_servo.toml``.

Conventions: trials are numbered from 1 (``u_1 = 0``); "the error" is :math:`y_d - y_k` at the lifted
trial's output samples; ``sup |e_k|`` is its largest modulus.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import LearningDivergenceWarning
from ..problems import Problem, load_problem

__all__ = ["build_report", "figure_errors", "run_designs"]


def run_designs(prob: Problem) -> list[dict[str, Any]]:
    """Check and run every design of ``prob`` at every period: one dict per (design, period) with the
    :func:`workbench.designs.check_case` fields (``design, kind, T, N, criterion, ...``), ``sup_error``,
    ``l2_error`` (per trial) and ``diverged_at`` (index from 0, or ``None``); ``numbers.json["runs"]``."""
    from ..designs import check_case, design_cases, run_case

    n_trials = prob.n_trials
    runs = []
    for T in prob.periods:
        for case in design_cases(prob, T=T):
            c = check_case(case)
            with warnings.catch_warnings():  # a divergence is a result here: it is in the table
                warnings.simplefilter("ignore", LearningDivergenceWarning)
                h = run_case(case, n_trials)
            runs.append({**c, "sup_error": h.sup_error, "l2_error": h.l2_error,
                         "diverged_at": h.diverged_at})
    return runs


def figure_errors(runs: list[dict[str, Any]], periods: list[float]):
    """The largest error per trial of every design, one panel per sampling period."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5 * len(periods), 3.8), layout="constrained")
    axes = fig.subplots(1, len(periods), squeeze=False)[0]
    for ax, T in zip(axes, periods, strict=True):
        for r in (r for r in runs if r["T"] == T):
            ax.semilogy(np.arange(1, len(r["sup_error"]) + 1), r["sup_error"], "o-", ms=3, label=r["design"])
        ax.set(title=f"T = {T:g} s", xlabel="trial", ylabel="sup |e_k|")
        ax.legend(fontsize=7)
    return fig


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path = "example_servo") -> Path:
    """Build the report of ``problem`` (a loaded problem, a name in ``problems/`` or a path) into
    ``out_root / <name>`` (default ``reports/out``); returns the folder."""
    from ..reporting import OUT_DIR, Report, markdown_table

    prob = problem if isinstance(problem, Problem) else load_problem(problem)
    rep = Report(prob.name, title=prob.spec.problem.title or prob.name,
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    plant = prob.plant()
    n_trials = prob.n_trials
    Ts = prob.periods
    rep.section(
        "Problem",
        f"""
File `{prob.path.name}`. Plant: {plant.nx} state(s), {plant.nu} input(s), {plant.ny} output(s),
{'continuous' if plant.dt is None else f'sampled at {plant.dt:g} s'}; poles {np.round(plant.poles(), 4).tolist()}.
Sampling periods {Ts} s; {n_trials} trials, numbered from 1 (`u_1 = 0`); the error is `y_d - y_k` at the
lifted trial's output samples. Every number's source is in the file's `[sources]` table.
""",
    )
    runs = run_designs(prob)
    rep.figure("errors", figure_errors(runs, Ts), "Largest error per trial, every design, on the sampled plant")
    rep.numbers["runs"] = runs
    rows = [[r["design"], r["kind"], r["T"], r["N"], r["criterion"], r["spectral_radius"], r["induced_norm"],
             r["converges"], float(r["sup_error"][-1]),
             "-" if r["diverged_at"] is None else f"trial {r['diverged_at'] + 1}"] for r in runs]
    rep.section(
        "Designs and their criteria",
        markdown_table(["design", "kind", "T (s)", "N", "sup |1 - H G|", "spectral radius", "induced norm",
                        "meets its criteria", f"sup |e_{n_trials}|", "diverged"], rows)
        + """

`sup |1 - H G|` is Suzuki et al.'s criterion (exact H-infinity norm) for laws that are learning filters;
the spectral radius and induced norm are those of the lifted error map `I - G L0` over the finite trial
(below 1: convergence, and monotone convergence in the 2-norm). A design with a spectral radius
below 1 but an induced norm above 1 converges in the end after a transient that can be enormous.
A constrained norm-optimal design is not linear: its theory (the error never increases on the model)
is what the trials show. The trials run on the sampled plant itself (a design check, not robustness).
""",
    )
    return rep.write()
