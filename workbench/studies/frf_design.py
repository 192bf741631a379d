r"""The learning filter designed from measured FRF data alone, ``L`` and ``Q`` together, on the two-mass servo.

Problem ``problems/frf_design.toml`` (its numbers assumed, stated in its ``[sources]``); report ``frf_design``.
The model, the true machine (the 50 % heavier load), the PID loop learning at the reference, the period, the
trial and the reference come from ``problems/two_mass_servo.toml``. The data are a SYNTHETIC measurement of the
true loop (:func:`measure`): its response at the bins :math:`k f_{step}` with seeded complex noise and a stated
disc radius per point, written to CSV and read back through :func:`workbench.load_frf` (:func:`round_trip`).

Three learning filters, all with ``n_causal + n_noncausal`` taps, all run on the true machine:

* **FRF data, L and Q together** (:func:`~workbench.operators.frf_design.optimal_frf_filter`, ``q_taps > 0``):
  :math:`\min t` s.t. :math:`|Q_i|(|1 - H_i G_i| + r_i |H_i|) \le t` at the measured points, alternating the
  SOCP in ``H`` and the LP in the zero-phase ``Q``; ``Q`` passes the band :math:`[0, \omega_b]`;
* **FRF data, Q = 1**: the same robust SOCP without ``Q``;
* **OptimalFilter on the nominal model** (:func:`~workbench.operators.optimal_filter.optimal_fir`): Suzuki's
  criterion on the model's own grid, no data.

Per alternation step: the value on the data (robust at the points), :func:`workbench.learning_criterion` on the
data (``method="frf"``: the bound between the points under its stated Lipschitz assumption) and the EXACT
criterion (H-infinity norm, slycot) on the true loop and on the model.

Conventions: trials are numbered from 1 (``u_1 = 0``); "the error" is :math:`y_d - y_k` on the lifted trial's
output samples, :math:`\|e_k\|_2` its Euclidean norm over the samples.
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..exceptions import ProblemError
from ..problems import Problem, as_problem, load_problem

__all__ = ["PROBLEM", "REPORT", "band_trade", "build_report", "check", "designs", "measure", "round_trip", "setup",
           "steps", "trials"]

PROBLEM = "frf_design"
REPORT = "frf_design"


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="frf_design")


def setup(problem: Problem | str | Path | None = None) -> dict[str, Any]:
    """The model and true loops (sampled, lifted), the reference and the settings of ``[frf]``."""
    prob = _problem(problem)
    base = load_problem(prob.get("frf.problem"))
    T = base.periods[0]
    N = base.trial_length(T)
    model = base.sampled_plant(T)
    true = [v.plant for v in base.verification_plants(T) if v.role == "true"]
    if not true:
        raise ProblemError(f"{prob.path}: frf.problem {prob.get('frf.problem')!r} declares no [true_plant] to measure")
    Lm, Lt = wb.lift(model, N), wb.lift(true[0], N)
    ref = base.reference_signal(Lm.t_output, model.ny)
    keys = ("f_step", "noise_rel", "noise_abs", "radius_rel", "radius_abs", "band_hz", "band_tol", "h_bound")
    st: dict[str, Any] = {"prob": prob, "base": base, "T": T, "N": N, "model": model, "true": true[0], "Lm": Lm,
                          "Lt": Lt, "reference": ref}
    st.update({k: float(prob.get(f"frf.{k}")) for k in keys})
    st.update({k: int(prob.get(f"frf.{k}")) for k in ("n_points", "seed", "n_causal", "n_noncausal", "q_taps",
                                                       "n_trials")})
    st["band_sweep_hz"] = [float(v) for v in prob.get("frf.band_sweep_hz")]
    if st["f_step"] * st["n_points"] > 0.5 / T * (1 + 1e-12):
        raise ProblemError(f"{prob.path}: frf.f_step * frf.n_points = {st['f_step'] * st['n_points']:g} Hz lies beyond"
                           f" the Nyquist frequency {0.5 / T:g} Hz")
    return st


def measure(st: dict[str, Any]) -> tuple[wb.MeasuredFRF, dict[str, float]]:
    r"""The synthetic measurement of the true loop: :math:`G_k = G_{true}(e^{j\omega_k T}) + n_k` at
    :math:`\omega_k = 2\pi k f_{step}`, :math:`n_k` uniform in the disc of radius
    ``noise_rel |G_true| + noise_abs`` (seeded), and the stated radius ``radius_rel |G_k| + radius_abs``.
    Returns the data and the facts: the largest noise over its radius (must be ``<= 1``: every true response
    inside its disc, else :class:`ProblemError`) and the lowest frequency whose disc holds 0."""
    w = 2 * np.pi * st["f_step"] * np.arange(1, st["n_points"] + 1)
    g = st["true"].frequency_response(w)[:, 0, 0]
    rng = np.random.default_rng(st["seed"])
    size = st["noise_rel"] * np.abs(g) + st["noise_abs"]
    noise = size * np.sqrt(rng.uniform(0, 1, w.size)) * np.exp(2j * np.pi * rng.uniform(0, 1, w.size))
    gm = g + noise
    radius = st["radius_rel"] * np.abs(gm) + st["radius_abs"]
    cover = float(np.max(np.abs(noise) / radius))
    if cover > 1.0:
        raise ProblemError(f"{st['prob'].path}: the stated radius does not cover the synthetic noise (largest"
                           f" |noise| / radius = {cover:.4g}); raise frf.radius_rel or frf.radius_abs")
    holds0 = np.flatnonzero(radius >= np.abs(gm))
    data = wb.MeasuredFRF(w, gm[:, None, None], st["T"], radius, name="machine (synthetic measurement)")
    return data, {"noise_over_radius": cover,
                  "disc_holds_zero_from_hz": float(w[holds0[0]] / (2 * np.pi)) if holds0.size else float("nan")}


def round_trip(data: wb.MeasuredFRF) -> tuple[wb.MeasuredFRF, float]:
    """``data`` written as CSV (:meth:`MeasuredFRF.save`) in a temporary folder and read back by
    :func:`workbench.load_frf` (the path a user's file takes); returns what was read and the largest difference
    of response and radius."""
    with tempfile.TemporaryDirectory() as tmp:
        path = data.save(Path(tmp) / "machine_frf.csv")
        back = wb.load_frf(path.name, name=data.name, root=tmp)
    diff = max(float(np.max(np.abs(back.response - data.response))), float(np.max(np.abs(back.radius - data.radius))),
               float(np.max(np.abs(back.omega - data.omega))))
    return back, diff


def designs(st: dict[str, Any], data: wb.MeasuredFRF) -> dict[str, Any]:
    """The three designs (module docstring): ``together`` and ``plain`` (FRFDesignResult), ``nominal``
    (OptimalFirResult)."""
    from ..operators.frf_design import optimal_frf_filter
    from ..operators.optimal_filter import optimal_fir

    n_c, n_nc, hb = st["n_causal"], st["n_noncausal"], (0.0, st["h_bound"])
    together = optimal_frf_filter(data, n_c, n_nc, q_taps=st["q_taps"], band=2 * np.pi * st["band_hz"],
                                  band_tol=st["band_tol"], hf_bound=hb)
    plain = optimal_frf_filter(data, n_c, n_nc, hf_bound=hb)
    nominal = optimal_fir(st["model"], n_c, n_nc)
    return {"together": together, "plain": plain, "nominal": nominal}


def _criteria(st: dict[str, Any], data: wb.MeasuredFRF, H: wb.LearningFilter, Q: wb.LearningFilter | None) -> dict:
    on_data = wb.learning_criterion(data, H, q_filter=Q)
    return {"data_points": float(on_data.sampled_max), "data_bound": float(on_data.value),
            "true_exact": float(wb.learning_criterion(st["true"], H, q_filter=Q, method="exact").value),
            "model_exact": float(wb.learning_criterion(st["model"], H, q_filter=Q, method="exact").value),
            "assumption": on_data.assumption}


def steps(st: dict[str, Any], data: wb.MeasuredFRF, together: Any) -> list[dict[str, Any]]:
    """One row per alternation step: kind, the programme's ``t``, the iterate's value, accepted, and the
    criteria on the data and on the true loop and the model (:func:`workbench.learning_criterion`)."""
    rows = []
    for k, s in enumerate(together.history):
        rows.append({"step": k + 1, "kind": s.kind, "objective": s.objective, "value": s.value,
                     "accepted": s.accepted, **_criteria(st, data, s.H, s.Q)})
    return rows


def trials(st: dict[str, Any], data: wb.MeasuredFRF) -> dict[str, Any]:
    """The laws designed (FRFFilter from the data, OptimalFilter on the model) and run on the true machine's
    trial: histories and, for the Q-filtered law, the error floor :func:`workbench.stability.q_floor`."""
    from ..operators.frf_design import FRFFilter
    from ..stability import q_floor

    Lm, Lt, ref, n = st["Lm"], st["Lt"], st["reference"], st["n_trials"]
    hb = (0.0, st["h_bound"])
    laws = {
        "FRF data, L and Q together": FRFFilter(st["n_causal"], st["n_noncausal"], q_taps=st["q_taps"],
                                                band=2 * np.pi * st["band_hz"], band_tol=st["band_tol"],
                                                hf_bound=hb, frf=data),
        "FRF data, Q = 1": FRFFilter(st["n_causal"], st["n_noncausal"], hf_bound=hb, frf=data),
        "OptimalFilter, nominal model": wb.OptimalFilter(st["n_causal"], st["n_noncausal"]),
    }
    out = {}
    for label, op in laws.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", wb.WorkbenchWarning)
            op.design(Lm, ref)
            h = wb.run_trials(Lt, op, ref, n_trials=n)
        floor = float(np.linalg.norm(q_floor(Lt, op, ref))) if op.q_filter_ is not None else 0.0
        out[label] = {"op": op, "history": h, "floor": floor, "l2": [float(v) for v in h.l2_error],
                      "max_input": float(np.max(np.abs(h.u[-1]))),
                      "warnings": sorted({str(w.message) for w in caught if issubclass(w.category, wb.WorkbenchWarning)})}
    return out


def _trade_row(st: dict[str, Any], data: wb.MeasuredFRF, op: Any) -> dict[str, Any]:
    from ..stability import q_floor

    res = op.result_
    q_band = res.Q.frequency_response(data.omega[data.omega <= res.band])[:, 0, 0].real
    return {"band_hz": res.band / (2 * np.pi), "value": res.point_criterion,
            "true_exact": float(wb.learning_criterion(st["true"], res.L, q_filter=res.Q).value),
            "q_band_min": float(q_band.min()), "q_band_max": float(q_band.max()),
            "floor": float(np.linalg.norm(q_floor(st["Lt"], op, st["reference"])))}


def band_trade(st: dict[str, Any], data: wb.MeasuredFRF, designed: Any = None) -> list[dict[str, Any]]:
    r"""The trade of the band edge :math:`\omega_b`: per ``frf.band_sweep_hz``, L and Q designed together from the
    data (an FRFFilter; ``designed``, the law at ``frf.band_hz``, is reused), the value on the data, the exact
    criterion on the true loop, the range of ``Q`` in the band and the error floor on the true machine's trial
    (:func:`workbench.stability.q_floor`)."""
    from ..operators.frf_design import FRFFilter

    rows = []
    for f_b in st["band_sweep_hz"]:
        if designed is not None and np.isclose(f_b, st["band_hz"], rtol=1e-12, atol=0.0):
            op = designed
        else:
            op = FRFFilter(st["n_causal"], st["n_noncausal"], q_taps=st["q_taps"], band=2 * np.pi * f_b,
                           band_tol=st["band_tol"], hf_bound=(0.0, st["h_bound"]), frf=data).design(st["Lm"])
        rows.append(_trade_row(st, data, op))
    return rows


def _moves(a: float, b: float) -> str:
    """"rises", "falls" or "stays" from ``a`` to ``b`` (relative 1e-3)."""
    if abs(b - a) <= 1e-3 * max(abs(a), abs(b)):
        return "stays"
    return "rises" if b > a else "falls"


def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check frf_design``: per design, the criterion on the data (points and the bound between
    them), the exact criterion on the true loop, and its state (:func:`workbench.verdict.classify`, tolerance
    :data:`~workbench.verdict.MARGIN`)."""
    from ..verdict import MARGIN, classify

    st = setup(problem)
    data, _ = measure(st)
    # A solver's "inaccurate" status (with our KKT check's residual) is a finding of the check, not an error.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", wb.WorkbenchWarning)
        ds = designs(st, data)
    notes = "; ".join(sorted({str(w.message) for w in caught if issubclass(w.category, wb.WorkbenchWarning)}))
    rows = []
    for name, H, Q in (("FRF data, L and Q together", ds["together"].L, ds["together"].Q),
                       ("FRF data, Q = 1", ds["plain"].L, None),
                       ("OptimalFilter, nominal model", ds["nominal"].filter, None)):
        c = _criteria(st, data, H, Q)
        rows.append({"design": name, "criterion_data_points": c["data_points"], "criterion_data_bound": c["data_bound"],
                     "criterion_true": c["true_exact"], "state": classify(c["true_exact"]), "tolerance": MARGIN,
                     "warnings": notes})
    return rows


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``frf_design`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``setup``, ``measurement``, ``steps``, ``designs``, ``trials``, ``band_trade``."""
    from ..operators.frf_design import ALT_TOL
    from ..reporting import OUT_DIR, Report, escape_md, markdown_table, md_code
    from ..verdict import MARGIN, classify

    st = setup(problem)
    data, facts = measure(st)
    back, diff = round_trip(data)
    runs = trials(st, back)  # the designs are the laws' (FRFFilter from the data, OptimalFilter on the model)
    t_name, p_name, n_name = "FRF data, L and Q together", "FRF data, Q = 1", "OptimalFilter, nominal model"
    tog, plain, nom = (runs[k]["op"].result_ for k in (t_name, p_name, n_name))
    rows = steps(st, back, tog)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", wb.WorkbenchWarning)
        trade = band_trade(st, back, runs[t_name]["op"])
    notes = [(k, m) for k, v in runs.items() for m in v["warnings"]]
    notes += [("band trade", m) for m in sorted({str(w.message) for w in caught
                                                 if issubclass(w.category, wb.WorkbenchWarning)})]
    crit = {t_name: _criteria(st, back, tog.L, tog.Q), p_name: _criteria(st, back, plain.L, None),
            n_name: _criteria(st, back, nom.filter, None)}
    rep = Report(REPORT, title="The learning filter from measured FRF data alone, L and Q together",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    base_name = st["prob"].get("frf.problem")
    nyq = 0.5 / st["T"]
    rep.section("What this report shows", f"""
A learning filter `H` and a robustness filter `Q` designed from frequency-response data alone, robust over the
uncertainty disc of every measured point, and run on the machine the data came from. The machine is the true
plant of `problems/{base_name}.toml` (the 50 % heavier load) in its PID loop, learning at the reference, T =
{st['T'] * 1e3:g} ms, N = {st['N']}. The law is `u_(k+1) = Q (u_k + H e_k)`; it converges (long-trial view) where
`sup |Q (1 - H G)| < 1` (Suzuki et al., eq. (15); Norrlöf and Gunnarsson, 2002).

**The data are a synthetic measurement** (assumed, `problems/frf_design.toml`): the true loop's response at
{st['n_points']} bins k x {st['f_step']:g} Hz (up to {st['f_step'] * st['n_points']:g} Hz; Nyquist {nyq:g} Hz), with
seeded complex noise uniform in a disc of radius {st['noise_rel']:g} |G| + {st['noise_abs']:g}, and the stated
uncertainty radius {st['radius_rel']:g} |G_measured| + {st['radius_abs']:g}. The true response lies inside every
disc (largest |noise| / radius = {facts['noise_over_radius']:.3g}); from {facts['disc_holds_zero_from_hz']:g} Hz up
the disc holds 0 (the noise floor exceeds the loop's response), where no `H` can give `|1 - H G| < 1` for every
plant in the disc and only `Q` can. The data were written to CSV and read back through `workbench.load_frf`
(largest difference {diff:.3g}).

The design (`workbench.optimal_frf_filter`): `H` an FIR with {st['n_noncausal']} taps of lead and
{st['n_causal']} causal taps, `Q` a zero-phase FIR `q0 + 2 sum_k q_k cos(k w T)`, k = 1..{st['q_taps']};
`min t` s.t. `|Q_i| (|1 - H_i G_i| + r_i |H_i|) <= t` at every measured point (the worst case over the disc),
`|Q - 1| <= {st['band_tol']:g}` up to {st['band_hz']:g} Hz (the band where tracking is wanted), `|Q| <= 1`, and
`|H| <= {st['h_bound']:g}` at every point (else `H` is free where `Q` is small). The product `Q (1 - H G)` is
bilinear, not jointly convex: the design alternates an SOCP in `H` (`Q` fixed) and an LP in `Q` (`H` fixed),
starting from `H` designed on the data without their discs. Guarantees hold at the measured points; between them
`learning_criterion` on the data states its bound and its assumption: "{crit['FRF data, L and Q together']['assumption']}"
""")
    holds0 = facts["disc_holds_zero_from_hz"]
    disc_note = (f"the discs from {holds0:g} Hz up hold 0, and there |1 - H (G + delta)| >= 1 for some plant of the"
                 " disc whatever H: without Q no learning filter is certified for every plant consistent with the data"
                 if np.isfinite(holds0) else "no disc holds 0")
    rep.section("The alternation", markdown_table(
        ["step", "kind", "t (programme)", "value on the data", "kept", "data: bound between points",
         "true loop: exact", "model: exact"],
        [[r["step"], r["kind"], r["objective"], r["value"], "yes" if r["accepted"] else "no", r["data_bound"],
          r["true_exact"], r["model_exact"]] for r in rows]) + f"""

`H0` is the start (its `t` the optimum for the data without discs; its value counts the discs). The value on the
data never rises (each step is feasible at the previous value; a solver answer worse by its tolerance keeps the
previous iterate): from {rows[0]['value']:.4g} to {tog.point_criterion:.4g} in {len(rows)} steps
({'converged' if tog.converged else 'not converged'}: a change below {ALT_TOL:g} of the value over one
alternation). On the true loop the exact criterion (between the points too) of the final design is
{crit['FRF data, L and Q together']['true_exact']:.4g}; the data's bound between the points is
{crit['FRF data, L and Q together']['data_bound']:.4g}. With `Q = 1` the robust optimum is {plain.objective:.4g}
({disc_note}).
""")
    fig = wb.plots.frf_criterion(back, tog.L, q_filter=tog.Q, plants={"true loop": st["true"], "model": st["model"]},
                                 title="|Q (1 - H G)|: FRF data, L and Q together")
    rep.figure("criterion_together", fig, "|Q(1 - HG)| of the final design on the data (points, the disc's band) and"
               " on the true loop and the model")
    first = tog.history[0]
    fig = wb.plots.frf_criterion(back, first.H, q_filter=first.Q, plants={"true loop": st["true"]},
                                 title="|1 - H G|: the start H0 (data without discs, Q = 1)")
    rep.figure("criterion_start", fig, "The start of the alternation, H0 with Q = 1, on the data and the true loop")
    table = []
    for name, c in crit.items():
        table.append([name, c["data_points"], c["data_bound"], c["true_exact"], classify(c["true_exact"]),
                      c["model_exact"], runs[name]["l2"][0], runs[name]["l2"][-1], runs[name]["floor"]])
    n = st["n_trials"]
    nominal_note = (("The model-based filter converges on this machine because the true loop happens to satisfy its"
                     " criterion, which the data do not certify; the data-based design's certificate costs the floor.")
                    if crit[n_name]["true_exact"] < 1 <= crit[n_name]["data_points"] else "")
    rep.section("The designs on the true machine", markdown_table(
        ["design", "data: points", "data: bound", "true loop: exact", f"state (tolerance {MARGIN:g})",
         "model: exact", "||e_1||_2", f"||e_{n}||_2", "||e_inf||_2 (Q floor)"], table) + f"""

The OptimalFilter designed on the nominal model reaches {nom.objective:.4g} on the model's grid and
{crit[n_name]['true_exact']:.4g} on the true loop ({classify(crit[n_name]['true_exact'])}); on the data it shows
{crit[n_name]['data_points']:.4g} at the points ({'no certificate from the data' if crit[n_name]['data_points'] >= 1
else 'certified at the points too'}). The design from the data alone is certified at the points for every plant in the discs
({tog.point_criterion:.4g}) and gives {crit[t_name]['true_exact']:.4g} on the true loop. After {n} trials on the
true machine the error norm is {runs[t_name]['l2'][-1]:.3g} (FRF data, L and Q; its floor
{runs[t_name]['floor']:.3g}) against {runs[n_name]['l2'][-1]:.3g} (nominal OptimalFilter, no Q: no floor).
The floor is what `Q` removes, `e_inf = (1 - Q) / (1 - Q (1 - H G)) r` in the long-trial view, so at most
`band_tol / (1 - t)` = {st['band_tol'] / (1 - tog.point_criterion):.3g} of the reference's content inside the band;
measured: {runs[t_name]['floor'] / runs[t_name]['l2'][0]:.3g} of the first trial's error norm. {nominal_note}
The largest input of the last trial: {runs[t_name]['max_input']:.4g} (FRF data, L and Q), {runs[n_name]['max_input']:.4g}
(nominal OptimalFilter).

**The trade of the band** (the user's choice of `w_b`, with everything else as above):

""" + markdown_table(["band edge (Hz)", "value on the data", "true loop: exact", "min Q in the band", "max Q in the band",
                      "||e_inf||_2 on the true machine"],
                     [[r["band_hz"], r["value"], r["true_exact"], r["q_band_min"], r["q_band_max"], r["floor"]]
                      for r in trade]) + f"""

From {trade[0]['band_hz']:g} to {trade[-1]['band_hz']:g} Hz the value on the data {_moves(trade[0]['value'],
trade[-1]['value'])} ({trade[0]['value']:.4g} to {trade[-1]['value']:.4g}) and the floor {_moves(trade[0]['floor'],
trade[-1]['floor'])} ({trade[0]['floor']:.3g} to {trade[-1]['floor']:.3g}). A wider band keeps `Q` near 1 over more
frequencies, where `t` then rests on `H` inverting the data. In the band the Q step puts `Q` between
{min(r['q_band_min'] for r in trade):.4g} and {max(r['q_band_max'] for r in trade):.4g}: the least `|Q|` the
requirement `|Q - 1| <= {st['band_tol']:g}` allows lowers `t`, so the floor is set by `band_tol` as much as by the
band edge.
""")
    if notes:
        rep.section("Warnings", "\n".join(f"- {escape_md(k)}: {md_code(m)}" for k, m in notes))
    rep.figure("error_norms", wb.plots.error_norms({k: v["history"] for k, v in runs.items()},
                                                   floors=[v["floor"] or None for v in runs.values()],
                                                   title="Error norm per trial on the true machine"),
               "The error norm per trial on the true machine (dotted: the Q-filtered law's floor)")
    rep.numbers["setup"] = {k: st[k] for k in ("T", "N", "n_points", "f_step", "noise_rel", "noise_abs", "radius_rel",
                                               "radius_abs", "seed", "n_causal", "n_noncausal", "q_taps", "band_hz",
                                               "band_tol", "h_bound", "n_trials")}
    rep.numbers["measurement"] = {**facts, "csv_round_trip_difference": diff}
    rep.numbers["steps"] = [{k: v for k, v in r.items() if k != "assumption"} for r in rows]
    rep.numbers["designs"] = {k: {kk: vv for kk, vv in c.items() if kk != "assumption"} for k, c in crit.items()}
    rep.numbers["designs"]["nominal_grid_objective"] = nom.objective
    rep.numbers["warnings"] = [f"{k}: {m}" for k, m in notes]
    rep.numbers["trials"] = {k: {"l2": v["l2"], "floor": v["floor"], "max_input": v["max_input"]}
                             for k, v in runs.items()}
    rep.numbers["band_trade"] = trade
    rep.timings["design_solve_time"] = tog.solve_time  # the L and Q design's solver calls (s)
    return rep.write()
