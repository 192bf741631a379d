r"""The generic design report of any problem with ``[[design]]`` entries (``workbench report NAME``).

What a user gets for their own plant (copy ``problems/two_mass_servo.toml`` or ``example_servo.toml``):
every design is made on the model (``[plant]``, inside its ``[controller]`` loop when there is one) and
verified on every true plant (``[true_plant]``, ``[[plant_set]]``), at every sampling period:

* the verdicts of :mod:`workbench.verdict` on the model and on each true plant: asymptotic convergence
  (the spectral radius of the finite trial's map; Suzuki et al.'s :math:`\sup_\omega |1 - H G|` as the
  long-trial view) and monotone convergence (the induced 2-norm), each ``converges`` / ``marginal`` /
  ``fails`` with its tolerance and its reason;
* the trials on the model and on each true plant: the error per trial, :math:`\max|u|` per trial, and the
  input-growth finding;
* with a Q-filter (:math:`u_{k+1} = Q(u_k + L e_k)`), the nonzero floor the error converges to,
  :math:`e_\infty = r - d - G u_\infty` (:func:`workbench.stability.q_floor`);
* every figure of :mod:`workbench.plots`: error norms, tracking, inputs, and for the learning-filter
  laws :math:`|Q(1 - H G)|` against frequency and the Nyquist curve, model and true plants together.

Writes ``<out_root>/<problem>/``. Conventions: trials are numbered from 1 (``u_1 = 0``); "the error" is
:math:`y_d - y_k` at the lifted trial's output samples; norms of errors are 2-norms over the trial
unless marked ``sup``.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InputGrowthWarning, LearningDivergenceWarning, WorkbenchError
from ..problems import Problem, as_problem

__all__ = ["build_report", "figure_errors", "other_site", "q_floors", "run_designs", "true_cases"]

#: The columns of a check row shown in the verdict table, with their headings.
_VERDICT_COLUMNS = (("design", "design"), ("plant", "plant"), ("T", "T (s)"), ("criterion", "sup |Q(1 - H G)|"),
                    ("spectral_radius", "spectral radius"), ("induced_norm", "induced norm"),
                    ("asymptotic", "asymptotic"), ("monotone", "monotone"))


_NO_TRUE_PLANT = "none (the trials run on the model: a design check, not a robustness study)"


def true_cases(prob: Problem, case: Any) -> list[Any]:
    """The design ``case`` (designed on the model's trial) once per true plant of ``prob`` (``[true_plant]``,
    ``[[plant_set]]``): the same law and reference on each plant's trial (:func:`workbench.designs.verification_cases`)."""
    from ..designs import verification_cases

    return verification_cases(prob, case)


def _plant_name(case: Any, model: bool) -> str:
    name = getattr(case, "plant_name", None)
    if isinstance(name, str) and name:
        return name
    return "model" if model else (getattr(case.plant, "name", "") or "true plant")


def other_site(prob: Problem) -> Problem | None:
    """The same problem with learning at the other site of its ``[controller]`` loop (``"input"`` <->
    ``"reference"``), or None without a controller: the same designs, parameters and plants."""
    import copy

    from ..problems import parse_problem

    if prob.spec.controller is None:
        return None
    data = copy.deepcopy(dict(prob.data))
    here = prob.spec.controller.learn_at
    data["controller"] = {**data["controller"], "learn_at": "input" if here == "reference" else "reference"}
    return parse_problem(prob.path, data)


def q_floors(case: Any, trials: list[Any]) -> dict[str, float] | None:
    r"""The 2-norm of the error floor :math:`\|e_\infty\|_2` of a Q-filtered linear law on each trial
    (:func:`workbench.stability.q_floor`), by plant name; None without a Q-filter or for a nonlinear law."""
    op = case.operator
    if getattr(op, "q_filter_", None) is None or not op.tags().linear:
        return None
    from ..stability import q_floor

    return {_plant_name(c, i == 0): float(np.linalg.norm(q_floor(c.lifted, op, c.reference)))
            for i, c in enumerate(trials)}


def run_designs(prob: Problem) -> list[dict[str, Any]]:
    """Check and run every design of ``prob`` at every period, on the model and on every true plant: one
    dict per (design, period, plant) with the :func:`workbench.designs.check_case` fields (``design, kind,
    T, N, plant, criterion, spectral_radius, induced_norm, converges, asymptotic, monotone, tolerance,
    reason, max_input`` over the trials), ``on_model``, ``sup_error``, ``l2_error``, ``max_input_per_trial``,
    ``plant_runs`` (the plant runs of all trials), ``input_growth``, ``diverged_at`` (index from 0, or
    ``None``), ``floor`` (the Q-filter's error floor, or ``None``) and ``history`` (left out of
    ``numbers.json``)."""
    from ..designs import check_case, design_cases, run_case

    n_trials = prob.n_trials
    runs = []
    for T in prob.periods:
        for case in design_cases(prob, T=T):
            cases = [case, *true_cases(prob, case)]
            floors = q_floors(case, cases)
            for i, c in enumerate(cases):
                with warnings.catch_warnings():  # a divergence or input growth is a result here: it is in the table
                    warnings.simplefilter("ignore", LearningDivergenceWarning)
                    warnings.simplefilter("ignore", InputGrowthWarning)
                    h = run_case(c, n_trials)
                row = check_case(c, h)
                name = _plant_name(c, i == 0)
                runs.append({**row, "plant": name, "on_model": i == 0, "sup_error": h.sup_error,
                             "l2_error": h.l2_error, "max_input_per_trial": _max_input(h),
                             "plant_runs": int(np.sum(getattr(h, "plant_runs", np.ones(h.n_trials)))),
                             "input_growth": getattr(h, "input_growth", None), "diverged_at": h.diverged_at,
                             "floor": None if floors is None else floors[name], "history": h, "case": c})
    return runs


def _max_input(h: Any) -> np.ndarray:
    mx = np.asarray(getattr(h, "max_input", np.zeros(0)), dtype=float).reshape(-1)
    return mx if mx.size == h.n_trials else np.max(np.abs(h.u), axis=(1, 2))


def figure_errors(runs: list[dict[str, Any]], periods: list[float]):
    """The largest error per trial of every design (on the model), one panel per sampling period."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5 * len(periods), 3.8), layout="constrained")
    axes = fig.subplots(1, len(periods), squeeze=False)[0]
    for ax, T in zip(axes, periods, strict=True):
        for r in (r for r in runs if r["T"] == T and r.get("on_model", True)):
            ax.semilogy(np.arange(1, len(r["sup_error"]) + 1), r["sup_error"], "o-", ms=3, label=r["design"])
        ax.set(title=f"T = {T:g} s", xlabel="trial", ylabel="sup |e_k|")
        ax.legend(fontsize=7)
    return fig


def _cell(v: Any) -> Any:
    if v is None:
        return "-"
    state = getattr(v, "state", None)  # a Verdict
    if isinstance(state, str):
        return state
    return v


def _slug(text: str) -> str:
    """A file stem from a design's name: letters and digits, runs of anything else as one ``_``."""
    import re

    return re.sub(r"[^0-9a-z]+", "_", text.lower()).strip("_") or "design"


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path = "example_servo") -> Path:
    """Build the report of ``problem`` (a loaded problem, a name in ``problems/`` or a path) into
    ``out_root / <name>`` (default ``reports/out``); returns the folder."""
    from .. import plots
    from ..reporting import OUT_DIR, Report, escape_md, markdown_table, md_code

    prob = as_problem(problem, owner="generic.build_report")
    rep = Report(prob.name, title=prob.spec.problem.title or prob.name,
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    n_trials = prob.n_trials
    Ts = prob.periods
    runs = run_designs(prob)
    model0 = next(r["case"] for r in runs)
    plant = model0.plant
    true_names = list(dict.fromkeys(r["plant"] for r in runs if not r["on_model"]))
    loop = getattr(plant, "learn_at", None)
    rep.section(
        "Problem",
        f"""
File {md_code(prob.path.name)}. Model {md_code(_plant_name(model0, True))}: {plant.nx} state(s), {plant.nu} input(s),
{plant.ny} output(s){f', a feedback loop learning at the {loop}' if loop else ''}; poles of modulus up to
{np.max(np.abs(plant.poles())):.6g} at T = {model0.T:g} s. True plant(s) the designs are verified on:
{', '.join(md_code(n) for n in true_names) if true_names else _NO_TRUE_PLANT}.
Sampling periods {Ts} s; {n_trials} trials, numbered from 1 (`u_1 = 0`); the error is `y_d - y_k` at the
lifted trial's output samples. Every number's source is in the file's `[sources]` table.
""",
    )
    from ..verdict import MARGIN

    tol = next((r["tolerance"] for r in runs if r.get("tolerance") is not None), MARGIN)
    rows = []
    for r in runs:
        rows.append([_cell(r.get(k)) for k, _ in _VERDICT_COLUMNS]
                    + [float(r["l2_error"][-1]) if len(r["l2_error"]) else "-",
                       "-" if r["floor"] is None else r["floor"],
                       r.get("max_input", "-"),
                       r["plant_runs"],
                       "-" if r["diverged_at"] is None else f"trial {r['diverged_at'] + 1}"])
    reasons = [f"- **{escape_md(r['design'])}** on {md_code(r['plant'])} (T = {r['T']:g} s): {escape_md(r['reason'])}"
               for r in runs if r.get("reason")]
    growth = [f"- **{escape_md(r['design'])}** on {md_code(r['plant'])}: {escape_md(r['input_growth'])}"
              for r in runs if r["input_growth"]]
    floors = [r for r in runs if r["floor"] is not None]
    rep.section(
        "Verdicts, on the model and on the true plants",
        markdown_table([h for _, h in _VERDICT_COLUMNS]
                       + [f"||e_{n_trials}||", "Q floor ||e_inf||", "max |u| (all trials)", "plant runs", "diverged"],
                       rows)
        + f"""

A verdict is `marginal` when its value is within {tol:g} of 1 (relative), `converges` below, `fails`
above. Asymptotic convergence is decided by the spectral radius of the finite trial's map (`sup |Q(1 - H G)|`
is Suzuki et al.'s frequency criterion, the long-trial view, for laws that are learning filters);
monotone convergence by its induced 2-norm. A design that converges but not monotonically has a
transient, which can be large, before it converges. The rows on a true plant use the law designed on the
model: that is the robustness the design has.
"""
        + ("\n\nWhy each verdict:\n\n" + "\n".join(reasons) if reasons else "")
        + ("\n\nThe learned input grows at the end of the trial:\n\n" + "\n".join(growth) if growth else ""),
    )
    if floors:
        rep.section(
            "The error floor of a Q-filter",
            "With a robustness filter `Q != 1` (`u_(k+1) = Q(u_k + L e_k)`) the error does not converge to zero"
            " but to the floor `e_inf = r - d - G u_inf`, `u_inf = (I - Q(I - L G))^(-1) Q L (r - d)`"
            " (`workbench.stability.q_floor`): what `Q` removes from the input the inverse would learn.\n\n"
            + markdown_table(["design", "plant", "T (s)", "||e_inf||", f"||e_{n_trials}||"],
                             [[r["design"], r["plant"], r["T"], r["floor"], float(r["l2_error"][-1])] for r in floors]),
        )
    other = other_site(prob)
    if other is not None:
        from ..designs import check_problem

        site = other.spec.controller.learn_at
        other_rows = check_problem(other, run=False)
        rep.numbers["other_site"] = {"learn_at": site, "rows": other_rows}
        rep.section(
            f"The same designs learning at the {site}",
            f"The file learns at the {prob.spec.controller.learn_at}; here the same laws, with the same parameters,"
            f" are designed on the model loop learning at the {site} (the learned signal is"
            f" {'added to the control signal' if site == 'input' else 'the loop reference'}) and checked on every"
            " plant (no trials). A gain tuned for one site does not carry over: at the input it multiplies an error"
            " in output units into the plant's input units.\n\n"
            + markdown_table([h for _, h in _VERDICT_COLUMNS],
                             [[_cell(r.get(k)) for k, _ in _VERDICT_COLUMNS] for r in other_rows]),
        )
    rep.numbers["runs"] = [{k: v for k, v in r.items() if k not in ("history", "case")} for r in runs]
    rep.numbers["margin"] = tol
    for T in Ts:  # the error per trial of every design on every plant, one figure per period
        group = [r for r in runs if r["T"] == T and r["history"].n_trials]
        if group:
            hist = {f"{r['design']} on {r['plant']}": r["history"] for r in group}
            rep.figure(f"errors_T{T:g}".replace(".", "p"),
                       plots.error_norms(hist, floors=[r["floor"] for r in group], title=f"Error per trial, T = {T:g} s"),
                       f"The error per trial of every design on the model and the true plant(s), T = {T:g} s"
                       + (" (dotted: the Q-filters' floors)" if any(r["floor"] is not None for r in group) else ""))
    T = Ts[0]  # the figures of each design at the first period (the tables above have every period)
    for d in dict.fromkeys(r["design"] for r in runs if r["T"] == T):
        group = [r for r in runs if r["T"] == T and r["design"] == d]
        stem = _slug(d)
        verified = group[-1]  # the last true plant (the model when there is none)
        h = verified["history"]
        if h.n_trials:
            rep.figure(f"{stem}_tracking", plots.tracking(h, trial=[1, -1], title=f"{d} on {verified['plant']}"),
                       f"{d}: output against reference on `{verified['plant']}`, trials 1 and {h.n_trials}")
            rep.figure(f"{stem}_inputs", plots.inputs(h, title=f"{d} on {verified['plant']}"),
                       f"{d}: the learned input on `{verified['plant']}` and its peak per trial")
        op = group[0]["case"].operator
        if not (op.tags().learning_filter and not op.tags().two_trial):
            continue
        plants = {r["plant"]: r["case"].plant for r in group}
        q = getattr(op, "q_filter_", None)
        try:
            crit = plots.criterion_response(plants, op, q_filter=q, title=f"{d}, T = {T:g} s")
            nyq = plots.nyquist(plants, op, q_filter=q, title=f"{d}, T = {T:g} s")
        except WorkbenchError as exc:  # e.g. an unstable loop: the frequency criterion does not apply
            rep.section(f"{d}: frequency criterion", f"Not drawn: {escape_md(exc)}")
            continue
        what = "Q (1 - H G)" if q is not None else "1 - H G"
        rep.figure(f"{stem}_criterion", crit, f"{d}: |{what}| against frequency on every plant, with the unit line")
        rep.figure(f"{stem}_nyquist", nyq, f"{d}: {what} on every plant against the unit circle")
    return rep.write()
