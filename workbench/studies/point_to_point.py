r"""Point-to-point ILC on the two-mass servo: a via point and two dwell windows, least input energy.

Problem ``problems/point_to_point.toml`` (its numbers assumed, stated in its ``[sources]``); report
``point_to_point``. The plant, the true machine, the PID loop, the period and the trial length come from
``problems/two_mass_servo.toml``; the learned signal is a feed-forward torque at the motor
(``ClosedLoop(..., learn_at="input")``). Three laws, each designed on the model and run on the true
machine (the 50 % heavier load), with the same torque bounds:

* :class:`~workbench.operators.point_to_point.PointToPoint`, least energy (Owens, Freeman and Chu, 2014):
  :math:`\min \|u\|^2` s.t. the model's predicted error at the targets vanishes;
* the same law, norm-optimal on the targets (Freeman, Cai, Rogers and Lewin, 2011);
* :class:`~workbench.operators.norm_optimal.NormOptimal` (Amann, Owens and Rogers, 1996) on a full
  trajectory through the same points: quintic rest-to-rest moves between them (:func:`reference`).

Conventions: trials are numbered from 1 (``u_1 = 0``); the target error of a trial is
:math:`\max_i |y^*_i - y_k(i)|` over the selected output samples; the input energy is
:math:`T \sum_i u_k(i)^2` (N^2 m^2 s) of the learned feed-forward alone (the PID's torque is not in it).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..exceptions import ProblemError
from ..problems import Problem, as_problem, load_problem
from .noilc import quintic

__all__ = ["PROBLEM", "REPORT", "build_report", "check", "laws", "reference", "setup", "study", "target_maps"]

PROBLEM = "point_to_point"
REPORT = "point_to_point"


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="point_to_point")


def setup(problem: Problem | str | Path | None = None) -> dict[str, Any]:
    """The model and true loops lifted over the trial, the reference through the targets and the settings."""
    from ..loops import ClosedLoop

    prob = _problem(problem)
    base = load_problem(prob.get("p2p.problem"))
    T = base.periods[0]
    N = base.trial_length(T)
    K = base.controller()
    learn_at = str(prob.get("p2p.learn_at"))
    model = ClosedLoop(base.plant(), K, learn_at=learn_at, dt=T, name="model loop")
    true = ClosedLoop(base.plant("true_plant"), K, learn_at=learn_at, dt=T, name="true loop")
    Lm, Lt = wb.lift(model, N), wb.lift(true, N)
    points = [float(p) for p in prob.get("p2p.points")]
    windows = [(float(a), float(b)) for a, b in prob.get("p2p.windows")]
    targets = [float(v) for v in prob.get("p2p.targets")]
    lo, hi = (float(v) for v in prob.get("p2p.bounds"))
    ref = reference(Lm.t_output, windows, targets[len(points):])[:, None]
    return {"prob": prob, "base": base, "T": T, "N": N, "model": Lm, "true": Lt, "points": points,
            "windows": windows, "targets": targets, "bounds": (lo, hi), "reference": ref,
            "n_trials": int(prob.get("p2p.n_trials")), "gain": float(prob.get("p2p.gain")),
            "Q": float(prob.get("p2p.Q")), "R": float(prob.get("p2p.R"))}


def reference(t: np.ndarray, windows: list[tuple[float, float]], levels: list[float]) -> np.ndarray:
    """The full trajectory NOILC tracks: from 0 at rest, a quintic rest-to-rest move to each window's level
    ending at the window's start, held to its end (:func:`workbench.studies.noilc.quintic`)."""
    y = np.zeros_like(t, dtype=float)
    start, level = 0.0, 0.0
    for (a, b), v in zip(windows, levels, strict=True):
        if not a > start:
            raise ProblemError(f"point_to_point: the windows must follow each other in time; a window starts at {a:g} s,"
                               f" before the last ends ({start:g} s)")
        step, _ = quintic(t - start, a - start, v - level)
        y = y + np.where(t >= start, step, 0.0)
        start, level = b, v
    return y


def laws(st: dict[str, Any], bounded: bool = True) -> list[tuple[str, Any]]:
    """The three laws of the study (labels and undesigned operators), with or without the torque bounds."""
    b = st["bounds"] if bounded else None
    p2p = {"points": st["points"], "windows": st["windows"], "targets": st["targets"], "bounds": b}
    return [("point-to-point, least energy", wb.PointToPoint(**p2p, gain=st["gain"])),
            ("point-to-point, norm-optimal", wb.PointToPoint(**p2p, criterion="norm_optimal", Q=st["Q"], R=st["R"])),
            ("NOILC, full reference", wb.NormOptimal(Q=st["Q"], R=st["R"], bounds=b))]


def study(st: dict[str, Any]) -> dict[str, Any]:
    """Run every law (bounded and unbounded) on the true loop; per run the target error, the input energy and
    ``max |u|`` per trial, the KKT residual of the last solve and the backend. The histories are kept for the figures."""
    ref, Lm, Lt, T = st["reference"], st["model"], st["true"], st["T"]
    sel = wb.PointToPoint(points=st["points"], windows=st["windows"], targets=st["targets"]).design(Lm, ref)
    gap = float(np.abs(ref[sel.samples_] - sel.targets_).max())
    if gap > 1e-9:
        raise ProblemError(f"point_to_point: the NOILC reference misses the targets by {gap:.3g} rad: each point must"
                           " lie on the quintic moves between the windows")
    runs = []
    for bounded in (True, False):
        for label, op in laws(st, bounded):
            h = wb.run_trials(Lt, op.design(Lm, ref), ref, n_trials=st["n_trials"])
            runs.append({
                "name": label, "bounded": bounded, "backend": op.backend_,
                "target_error": np.max(np.abs(sel.targets_[None] - h.y[:, sel.samples_]), axis=(1, 2)).tolist(),
                "energy": (T * np.sum(h.u ** 2, axis=(1, 2))).tolist(),
                "max_input": np.max(np.abs(h.u), axis=(1, 2)).tolist(),
                "last_kkt_residual": op.certificate_.max_residual if hasattr(op, "solution_") else None,
                "history": h,
            })
    return {"samples": sel.samples_, "targets": sel.targets_, "runs": runs}


def target_maps(st: dict[str, Any]) -> list[tuple[str, np.ndarray]]:
    r"""The trial-to-trial maps of the target error on the true loop of the unbounded point-to-point laws:
    least energy :math:`I - \beta G'_P G_P^+` (from :math:`u_1 = 0`), norm-optimal
    :math:`I - G'_P L_0[:, P]`."""
    Lm, Lt, ref = st["model"], st["true"], st["reference"]
    sel = wb.PointToPoint(points=st["points"], windows=st["windows"]).design(Lm, ref)
    rows = sel.rows_
    GP, GPt = Lm.G[rows], Lt.G[rows]
    energy = np.eye(rows.size) - st["gain"] * GPt @ np.linalg.pinv(GP)
    no = wb.PointToPoint(points=st["points"], windows=st["windows"], criterion="norm_optimal", Q=st["Q"],
                         R=st["R"]).design(Lm)
    L0, _ = no.lifted_matrices()
    return [("point-to-point, least energy", energy), ("point-to-point, norm-optimal",
                                                      np.eye(rows.size) - GPt @ L0[:, rows])]


def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check point_to_point``: the unbounded laws on the true loop. Rows: ``design, spectral_radius,
    induced_norm, state, reason, tolerance`` (:func:`workbench.verdict.asymptotic_verdict` of the spectral
    radius); for the point-to-point laws the map of the target error, for NOILC the lifted trial-to-trial map."""
    from ..verdict import asymptotic_verdict

    st = setup(problem)
    maps = [(name + " (target error)", M.shape[0], float(np.max(np.abs(np.linalg.eigvals(M)))),
             float(np.linalg.norm(M, 2))) for name, M in target_maps(st)]
    L0, _ = wb.NormOptimal(Q=st["Q"], R=st["R"]).design(st["model"]).lifted_matrices()
    lc = wb.lifted_criteria(st["true"].G, L0)
    maps.append(("NOILC, full reference (whole error)", st["N"], lc.spectral_radius, lc.induced_norm))
    rows = []
    for name, size, rho, norm in maps:  # size: the dimension of the map (m target rows, or N)
        v = asymptotic_verdict(spectral_radius=rho, N=size)
        rows.append({"design": name, "spectral_radius": rho, "induced_norm": norm, "state": v.state,
                     "reason": v.reason, "tolerance": v.tolerance})
    return rows


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``point_to_point`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``setup``, ``runs``, ``check``. Our own warnings are errors here."""
    from ..reporting import OUT_DIR, Report, markdown_table

    st = setup(problem)
    with warnings.catch_warnings():
        warnings.simplefilter("error", wb.WorkbenchWarning)
        res = study(st)
        rows_check = check(st["prob"])
    lo, hi = st["bounds"]
    n = st["n_trials"]
    rep = Report(REPORT, title="Point-to-point ILC: least input energy through a via point and two dwell windows",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    win = ", ".join(f"{a:g}-{b:g} s" for a, b in st["windows"])
    pts = ", ".join(f"{p:g} s" for p in st["points"])
    tg = ", ".join(f"{v:g}" for v in st["targets"])
    n_sel = len(res["samples"])
    rep.section("What this report shows", f"""
Only chosen output samples must reach their targets: the via point at {pts} and every output sample of the
windows {win} ({n_sel} samples in all), targets {tg} rad in that order; the rest of the 1 s trial is free.
Three laws, each designed on the model of `problems/{st['prob'].get('p2p.problem')}.toml` (its PID loop, T =
{st['T'] * 1e3:g} ms, N = {st['N']}) and run on its true machine (the heavier load):

- **point-to-point, least energy** (Owens, Freeman and Chu, 2014): `u_(k+1) = argmin ||u||^2` subject to the
  model's predicted target error `(1 - beta) eps_k` (beta = {st['gain']:g}) and the torque bounds;
- **point-to-point, norm-optimal** (Freeman, Cai, Rogers and Lewin, 2011): NOILC with the error weighted at the
  targets only, `Q = {st['Q']:g}`, `R = {st['R']:g}`;
- **NOILC, full reference** (Amann, Owens and Rogers, 1996): the same weights on a full trajectory through the
  same points (quintic rest-to-rest moves ending at each window's start, held to its end).

Assumptions (`problems/point_to_point.toml`): the learned signal is a feed-forward torque added at the motor (the
PID holding its own reference at rest), bounded by `{lo:g} <= u <= {hi:g}` N m; `u_1 = 0`. The input energy is
`T sum u_k(i)^2` of the learned torque alone.
""")
    rep.figure("target_errors", wb.plots.target_errors({r["name"] + (", bounded" if r["bounded"] else ", unbounded"):
                                                        r["history"] for r in res["runs"]}, res["samples"],
                                                       res["targets"]),
               "Largest error at the targets per trial, on the true machine")
    rows = []
    for r in res["runs"]:
        rows.append([r["name"], "yes" if r["bounded"] else "no", r["target_error"][0], r["target_error"][1],
                     r["target_error"][-1], r["energy"][-1], r["max_input"][-1],
                     float("nan") if r["last_kkt_residual"] is None else r["last_kkt_residual"], r["backend"]])
    by = {(r["name"], r["bounded"]): r for r in res["runs"]}
    e_b, no_b = by[("point-to-point, least energy", True)], by[("NOILC, full reference", True)]
    e_u, no_u = by[("point-to-point, least energy", False)], by[("NOILC, full reference", False)]
    tol_t = 1e-3 * max(abs(v) for v in st["targets"])  # "meets the targets": within 0.1 % of the largest target
    meets = e_b["target_error"][-1] <= tol_t
    stalls = no_b["target_error"][-1] > tol_t and abs(no_b["target_error"][-1] - no_b["target_error"][-2]) \
        <= 0.01 * no_b["target_error"][-1]
    p2p_says = ("still meets the targets" if meets else "does not meet the targets") + \
        f" ({e_b['target_error'][-1]:.2g} rad after {n} trials; met means within {tol_t:.2g} rad)"
    no_says = ("stalls at" if stalls else ("ends at" if no_b["target_error"][-1] > tol_t else "also meets them, at")) + \
        f" {no_b['target_error'][-1]:.2g} rad (trial {n - 1}: {no_b['target_error'][-2]:.2g} rad)"
    trade = ": within the bounds it trades the target samples against the rest of the trajectory" \
        if no_b["target_error"][-1] > e_b["target_error"][-1] else ""
    rep.section("Results on the true machine", markdown_table(
        ["law", "bounds", "target error, trial 1", "trial 2", f"trial {n}", f"energy, trial {n}",
         f"max |u|, trial {n}", "KKT residual, last solve", "backend"], rows) + f"""

Without bounds the least-energy law reaches the targets with {e_u['energy'][-1] / no_u['energy'][-1]:.3g} times the
feed-forward energy of NOILC on the full trajectory (its target error after {n} trials {e_u['target_error'][-1]:.2g}
rad, NOILC's {no_u['target_error'][-1]:.2g} rad). Within the bounds (largest unbounded input:
{max(r['max_input'][-1] for r in res['runs'] if not r['bounded']):.3g} N m) the least-energy law {p2p_says},
while NOILC, which must also follow the trajectory between the points, {no_says}{trade}. The last solve of
each law is certified by our own KKT residuals (in the table).

The bounded least-energy run ends with {e_b['energy'][-1]:.4g} of energy, the unbounded one with
{e_u['energy'][-1]:.4g}: each update is the least energy on the model, corrected by the measured error, so on the
true machine neither limit is the least-energy input that meets the targets there, and the two limits differ.
""")
    best = e_b["history"]
    fig = wb.plots.tracking(best, trial=[1, 2, -1], output=0, title="Point-to-point, least energy, bounded")
    fig.axes[0].plot(best.t[res["samples"]], res["targets"][:, 0], "kx", ms=6, label="targets")
    fig.axes[0].legend(fontsize=7)
    t = best.t
    first = t < st["windows"][0][0]
    swing = float(best.y[-1, first, 0].min())
    step_p2p = float(np.abs(np.diff(best.u[-1], axis=0)).max())
    step_no = float(np.abs(np.diff(no_b["history"].u[-1], axis=0)).max())
    rep.section("The least-energy motion", f"""
The least-energy input does not follow the quintic trajectory: in the last trial the load first swings back to
{swing:.3g} rad before the first window. With the PID holding its reference at rest, the cheapest feed-forward is a
combination of the loop's own (time-reversed) responses from the target samples (`u = G_P^T lambda` unbounded),
and nothing but the targets constrains the motion between them. A task that cares about the path between the
points needs more points or windows. The largest step of the input between samples is {step_p2p:.3g} N m
(NOILC's: {step_no:.3g} N m; both bounded, last trial); `rate_bounds` limit it for either law.
""")
    rep.figure("tracking", fig, "Load angle on the true machine (trials 1, 2 and the last) with the targets marked (x);"
               " the NOILC reference (grey) is shown for comparison only: this law does not track it")
    for key, run in (("inputs_p2p", e_b), ("inputs_noilc", no_b)):
        fig = wb.plots.inputs(run["history"], title=run["name"] + ", bounded")
        for v in (lo, hi):
            fig.axes[0].axhline(v, color="k", ls="--", lw=0.8)
        rep.figure(key, fig, f"Feed-forward torque of {run['name']} per trial; dashed: the bounds {lo:g} and {hi:g} N m")
    monotone = bool(np.all(np.diff(e_u["target_error"]) < 0))
    growth = ("an induced norm above 1 lets some target errors grow in a trial before they decay"
              if rows_check[0]["induced_norm"] > 1 else "an induced norm below 1: the 2-norm of the target error"
              " falls in every trial")
    rep.section("Convergence on the true machine (unbounded laws)", markdown_table(
        ["design", "induced 2-norm", "verdict"],
        [[r["design"], r["induced_norm"], r["reason"]] for r in rows_check]) + f"""

For the point-to-point laws the map is that of the target error alone, `eps_(k+1) = M eps_k`: least energy
`M = I - beta G'_P G_P^+` (exact from `u_1 = 0`: the input stays in the row space of `G_P`), norm-optimal
`M = I - G'_P L_0[:, P]`, with `G'` the true machine's lifted loop. Verdicts are `marginal` within
{rows_check[0]['tolerance']:g} of 1 (`workbench.verdict`). A radius this close to 1 is a mode that the law
barely corrects per trial (the slow tail of the norm-optimal laws in the first figure), not a divergence.
The least-energy map has induced norm {rows_check[0]['induced_norm']:.3g} and spectral radius
{rows_check[0]['spectral_radius']:.3g}: {growth}; this run's largest target error
{"fell in every trial" if monotone else "grew in some trial"} (the first figure).
""")
    rep.numbers["setup"] = {"T": st["T"], "N": st["N"], "points": st["points"], "windows": st["windows"],
                            "targets": st["targets"], "bounds": [lo, hi], "samples": res["samples"],
                            "gain": st["gain"], "Q": st["Q"], "R": st["R"], "n_trials": n}
    rep.numbers["runs"] = [{k: v for k, v in r.items() if k != "history"} for r in res["runs"]]
    rep.numbers["check"] = rows_check
    return rep.write()
