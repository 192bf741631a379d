r"""Norm-optimal and inverse-based learning posed as convex programmes, on the papers' plants.

Problem ``problems/noilc.toml`` (every weight, bound and trajectory is an assumption: none of the
three papers uses NOILC); report ``noilc``. Norm-optimal ILC (Amann, Owens and Rogers, 1996),

.. math:: u_{k+1} = \arg\min_u \|e_{k+1}\|_Q^2 + \|u - u_k\|_R^2,

on the Kim-Bien plant and on Suzuki's sampled joint, with and without bounds, with the certificates of
every solve; the lifted model inverse and its conditioning; and the SOCP learning filter that
minimises Suzuki's criterion beside the position inverse of eq. (21).

Conventions: trials are numbered from 1 (``u_1`` is the starting input: zero on the Kim-Bien plant,
the servo's own command on the joint); "the error" is the true error :math:`y_d - y_k` on the lifted
trial's output samples; :math:`\|e_k\|_2` is the plain Euclidean norm over the samples (no ``T``
weight) and the integral of :math:`|e_k|` the rectangle rule :math:`T \sum_i |e_k(i)|`.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..problems import Problem, as_problem, load_problem
from .suzuki_joint import joint_models, position_operator

__all__ = [
    "PROBLEM", "REPORT", "build_report", "check", "figure_kim_bien_error", "figure_kim_bien_inputs",
    "figure_suzuki_error", "hinf", "kim_bien_study", "learn", "optimal_filters", "quintic", "suzuki_study",
]

PROBLEM = "noilc"
REPORT = "noilc"


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="noilc")


def hinf(plant: wb.Plant) -> float:
    """H-infinity norm of a stable sampled plant (python-control, slycot)."""
    import control

    return float(control.linfnorm(plant.to_control())[0])


def learn(op, model: wb.LiftedSystem, plant: wb.LiftedSystem, reference: np.ndarray, u0: np.ndarray,
          n_trials: int, channel: int = 0, design_kwargs: dict | None = None) -> dict[str, list]:
    """Run ``n_trials`` on ``plant`` with ``op`` designed on ``model``.

    Returns per trial (trial 1 first, input ``u0``): ``l2`` (:math:`\\|e_k\\|_2` of output ``channel``),
    ``sup``, ``iae`` (rectangle rule), ``u`` (the input applied) and, for the programmes, ``certificate``
    (``max_residual, duality_gap, active``) and ``solve_time``.
    """
    op.design(model, **(design_kwargs or {}))
    u = u0.copy()
    out: dict = {"l2": [], "sup": [], "iae": [], "certificate": [], "solve_time": [], "u": []}
    for _ in range(n_trials):
        e = reference - plant.response(u)
        out["l2"].append(float(np.linalg.norm(e[:, channel])))
        out["sup"].append(float(np.abs(e[:, channel]).max()))
        out["iae"].append(float(np.sum(np.abs(e[:, channel])) * plant.dt))
        u_next = op.update(u, e)
        if hasattr(op, "solution_") or getattr(op, "inner_", None) is not None:
            c = op.certificate_
            out["certificate"].append({"max_residual": c.max_residual, "duality_gap": c.duality_gap,
                                       "active": dict(c.active)})
            out["solve_time"].append(op.solve_time_ if hasattr(op, "solve_time_") else op.inner_.solve_time_)
        out["u"].append(u)
        u = u_next
    return out


def quintic(t: np.ndarray, t_move: float, amp: float) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest quintic ``theta(t)`` and ``omega(t)`` from 0 to ``amp`` in ``t_move``, then held."""
    s = np.clip(t / t_move, 0.0, 1.0)
    return amp * (10 * s**3 - 15 * s**4 + 6 * s**5), amp * (30 * s**2 - 60 * s**3 + 30 * s**4) / t_move


# ---------------------------------------------------------------------------- the Kim-Bien plant
def kim_bien_study(prob: Problem) -> dict[str, Any]:
    """NOILC (free, bounded, bounded on the model with the gain error) and the lifted inverses on the
    Kim-Bien plant (``numbers.json["kim_bien"]``: ``T, N, R, Q, bounds, rate, runs``; each run ``name,
    l2_error, sup_error, certificates, solve_time, method``, and ``t_input, u_last`` for the figure)."""
    kb = load_problem(prob.get("kim_bien.problem"))
    T = float(prob.get("kim_bien.T"))
    n_trials = int(prob.get("kim_bien.n_trials"))
    cont = kb.plant()
    plant = cont.discretize(T).with_name("Kim-Bien")
    gain = float(prob.get("kim_bien.model_gain"))
    model = wb.Plant.from_ss(cont.A, gain * cont.B, cont.C).discretize(T).with_name(f"model (B x {gain:g})")
    N = int(round(float(kb.get("trial.duration")) / T))
    L, Lm = wb.lift(plant, N), wb.lift(model, N)
    ref = wb.signals.polynomial(kb.get("reference.coefficients"))(L.t_output)[:, None]
    R = float(prob.get("kim_bien.R_relative")) * hinf(model) ** 2
    Q = float(prob.get("kim_bien.Q"))
    lo, hi = (float(v) for v in prob.get("kim_bien.bounds"))
    rate = float(prob.get("kim_bien.rate"))
    cases = [
        ("NOILC, exact model", wb.NormOptimal(Q=Q, R=R), L),
        ("NOILC, bounds + rate, exact model", wb.NormOptimal(Q=Q, R=R, bounds=(lo, hi), rate_bounds=(-rate, rate)), L),
        (f"NOILC, bounds + rate, model B x {gain:g}",
         wb.NormOptimal(Q=Q, R=R, bounds=(lo, hi), rate_bounds=(-rate, rate)), Lm),
        (f"lifted inverse, model B x {gain:g}", wb.ModelInverse(model=model), L),
        (f"regularised inverse (rho = R), bounds, model B x {gain:g}",
         wb.ModelInverse(model=model, rho=R, bounds=(lo, hi)), L),
    ]
    runs = []
    for name, op, design_on in cases:
        res = learn(op, design_on, L, ref, np.zeros((N, 1)), n_trials)
        runs.append({"name": name, "l2_error": res["l2"], "sup_error": res["sup"], "certificates": res["certificate"],
                     "solve_time": res["solve_time"], "method": getattr(op, "method_", None) or type(op).__name__,
                     "t_input": L.t_input, "u_last": res["u"][-1][:, 0]})
    return {"T": T, "N": N, "R": R, "Q": Q, "bounds": [lo, hi], "rate": rate, "model_gain": gain,
            "guessed_CB": kb.get("operator.guessed_CB", None), "plant": {"A": cont.A, "B": cont.B, "C": cont.C},
            "runs": runs}


def figure_kim_bien_error(kb: dict[str, Any]):
    """The error norm per trial of every Kim-Bien design."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    for r in kb["runs"]:
        ax.semilogy(np.arange(1, len(r["l2_error"]) + 1), r["l2_error"], "o-", label=r["name"])
    ax.set(xlabel="trial k", ylabel="||e_k||_2", title="Kim-Bien plant: NOILC and the lifted inverse")
    ax.legend(fontsize=7)
    return fig


def figure_kim_bien_inputs(kb: dict[str, Any]):
    """The last trial's input of every Kim-Bien design against the input bounds."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    for r in kb["runs"]:
        ax.plot(r["t_input"], r["u_last"], label=r["name"])
    for v in kb["bounds"]:
        ax.axhline(v, color="k", ls="--", lw=0.8)
    ax.set(xlabel="t (s)", ylabel=f"u_{len(kb['runs'][0]['l2_error'])}", title="Inputs of the last trial against the bounds")
    ax.legend(fontsize=7)
    return fig


# ---------------------------------------------------------------------------- Suzuki's joint
def suzuki_study(prob: Problem) -> dict[str, Any]:
    """NOILC designed on G' and run on the true joint at every period (``numbers.json["suzuki"]``:
    ``runs`` and ``lifted_condition``). Each run: ``T, operator, label, N, R, spectral_radius,
    induced_norm`` (of ``I - G L0`` on the true joint, linear laws only), ``long_run_sup_error`` (the
    position design over ``n_long`` trials), ``integral_abs_position_error, sup_position_error,
    l2_position_error, certificates, v_peak``."""
    from ..operators.inverse import condition_number

    sj = load_problem(prob.get("suzuki.problem"))
    n_trials, n_long = int(prob.get("suzuki.n_trials")), int(prob.get("suzuki.n_long"))
    dur, amp, t_move = (float(prob.get(k)) for k in ("suzuki.duration", "suzuki.move", "suzuki.move_time"))
    qp, qv = float(prob.get("suzuki.Q_position")), float(prob.get("suzuki.Q_velocity"))
    v_max = float(prob.get("suzuki.v_max"))
    runs, conds = [], []
    for T in (float(t) for t in prob.get("suzuki.T")):
        G, Gm, Kp, Kv = joint_models(sj, T)
        N = int(round(dur / T))
        L, Lm = wb.lift(G, N), wb.lift(Gm, N)
        L1, Lm1 = wb.lift(G.output(0), N), wb.lift(Gm.output(0), N)
        th, om = quintic(L.t_output, t_move, amp)
        thi, omi = quintic(L.t_input, t_move, amp)
        u0 = (Kp * thi + Kv * omi)[:, None]  # the servo's command without learning (v = 0)
        R = float(prob.get("suzuki.R_relative")) * hinf(Gm.output(0)) ** 2
        cases = [
            ("position", "NOILC position", wb.NormOptimal(Q=qp, R=R), Lm1, L1, th[:, None]),
            ("position_velocity", "NOILC position + velocity", wb.NormOptimal(Q=[qp, qv], R=R), Lm, L,
             np.column_stack([th, om])),
            ("position_velocity_bounded", f"NOILC position + velocity, |v| <= {v_max:g} V",
             wb.NormOptimal(Q=[qp, qv], R=R, bounds=wb.Bounds(u0 - v_max, u0 + v_max)), Lm, L,
             np.column_stack([th, om])),
        ]
        for key, label, op, model, plant, ref in cases:
            # the position design runs the long study once; its first trials are the table's
            res = learn(op, model, plant, ref, u0, n_long if key == "position" else n_trials)
            long = res["sup"] if key == "position" else None
            res = {k: v[:n_trials] if isinstance(v, list) else v for k, v in res.items()}
            v_last = res["u"][-1] - u0
            sr = nrm = None
            if op.bounds is None:  # the trial-to-trial error map on the TRUE joint, I - G L0
                lc = wb.lifted_criteria(plant.G, op.lifted_matrices()[0])
                sr, nrm = lc.spectral_radius, lc.induced_norm
            runs.append({"T": T, "operator": key, "label": label, "N": N, "R": R, "spectral_radius": sr,
                         "induced_norm": nrm, "long_run_sup_error": long,
                         "integral_abs_position_error": res["iae"], "sup_position_error": res["sup"],
                         "l2_position_error": res["l2"], "certificates": res["certificate"],
                         "v_peak": float(np.abs(v_last).max())})
        with np.errstate(over="ignore"):  # the lifted inverse of the true position channel: the sampling zero
            conds.append({"T": T, "N": N, "true_position": condition_number(L1.G, lower_triangular=True),
                          "model_position": condition_number(Lm1.G, lower_triangular=True),
                          "largest_zero": float(np.max(np.abs(G.output(0).zeros().per_output[0])))})
    return {"runs": runs, "lifted_condition": conds}


def figure_suzuki_error(sz: dict[str, Any]):
    """``sup |angle error|`` per trial of every NOILC design, one panel per period."""
    from matplotlib.figure import Figure

    Ts = sorted({r["T"] for r in sz["runs"]})
    fig = Figure(figsize=(11, 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(Ts), sharey=True))
    for ax, T in zip(axes, Ts, strict=True):
        for r in (r for r in sz["runs"] if r["T"] == T):
            ax.semilogy(np.arange(1, len(r["sup_position_error"]) + 1), r["sup_position_error"], "o-", ms=3,
                        label=r["label"])
        ax.set(title=f"T = {T * 1e3:g} ms", xlabel="trial k")
    axes[0].set_ylabel("sup |angle error| (rad)")
    axes[0].legend(fontsize=7)
    return fig


# ---------------------------------------------------------------------------- the SOCP filter
def _fir(notes: list[str], label: str, *args, **kwargs):
    """``optimal_fir``, with clarabel's 'optimal_inaccurate' recorded (our certificate is the judge)."""
    from ..operators.optimal_filter import optimal_fir

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", wb.InaccurateSolutionWarning)
        warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)  # cvxpy's twin of ours
        res = optimal_fir(*args, **kwargs)
    for w in caught:
        if issubclass(w.category, wb.InaccurateSolutionWarning):
            notes.append(f"{label}: {w.message}")
        else:  # pragma: no cover - anything else is re-issued
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return res


def optimal_filters(prob: Problem) -> dict[str, Any]:
    """The SOCP FIR learning filters at every period (``numbers.json["optimal_filter"]``: ``n_causal,
    n_noncausal, extra_lead, n_grid, designs, solver_notes``). Per period: the criterion of eq. (21) and
    eq. (28) on the true joint, and per SOCP design (``position``, ``position, lead r+m``,
    ``position_velocity``) its model, grid, true-joint, best-on-true and robust criteria."""
    from ..operators.bezout import pseudo_inverse_operator

    sj = load_problem(prob.get("suzuki.problem"))
    nc, nn, extra, ng = (int(prob.get(k)) for k in ("filter.n_causal", "filter.n_noncausal", "filter.extra_lead",
                                                     "filter.n_grid"))
    out, notes = [], []
    for T in (float(t) for t in prob.get("suzuki.T")):
        G, Gm, _, _ = joint_models(sj, T)
        entry: dict[str, Any] = {
            "T": T, "largest_zero": float(np.max(np.abs(G.output(0).zeros().per_output[0]))),
            "eq21_position_true": wb.learning_criterion(G.output(0), position_operator(Gm)).value,
            "eq28_pinv_true": wb.learning_criterion(G, pseudo_inverse_operator(Gm).filter).value}
        for key, model, true, lead in (("position", Gm.output(0), G.output(0), nn),
                                       (f"position, lead {nn + extra}", Gm.output(0), G.output(0), nn + extra),
                                       ("position_velocity", Gm, G, nn)):
            tag = f"{T * 1e3:g} ms {key}"
            res = _fir(notes, f"{tag} (model)", model, nc, lead, n_grid=ng)
            best = _fir(notes, f"{tag} (best on true joint)", true, nc, lead, n_grid=ng)
            robust = _fir(notes, f"{tag} (robust)", model, nc, lead, plants=[true], n_grid=ng)
            entry[key] = {"lead": lead, "model_criterion": res.criterion.value, "grid_criterion": res.grid_criterion,
                          "gap": res.gap, "true_criterion": wb.learning_criterion(true, res.filter).value,
                          "best_on_true": best.criterion.value, "robust_criterion": robust.robust_criterion,
                          "certificate_max_residual": max(r.certificate.max_residual for r in (res, best, robust)),
                          "solve_time": res.solve_time, "taps": res.taps}
        out.append(entry)
    return {"n_causal": nc, "n_noncausal": nn, "extra_lead": extra, "n_grid": ng, "designs": out,
            "solver_notes": notes}


# ---------------------------------------------------------------------------- check and report
def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check noilc``: the lifted criteria of the unconstrained NOILC designs of the report
    (designed on the model, evaluated on the plant): the Kim-Bien plant (exact model and the model with
    the gain error) and Suzuki's joint (designed on G', evaluated on the true joint) per period.
    Rows: ``design, T, spectral_radius, induced_norm, converges``."""
    prob = _problem(problem)
    rows = []
    kb = load_problem(prob.get("kim_bien.problem"))
    T = float(prob.get("kim_bien.T"))
    cont = kb.plant()
    N = int(round(float(kb.get("trial.duration")) / T))
    plant = cont.discretize(T)
    gain = float(prob.get("kim_bien.model_gain"))
    R = float(prob.get("kim_bien.R_relative")) * hinf(plant) ** 2
    G = wb.lift(plant, N).G
    for name, model in (("Kim-Bien NOILC, exact model", plant),
                        (f"Kim-Bien NOILC, model B x {gain:g}", wb.Plant.from_ss(cont.A, gain * cont.B, cont.C).discretize(T))):
        L0, _ = wb.NormOptimal(Q=float(prob.get("kim_bien.Q")), R=R).design(wb.lift(model, N)).lifted_matrices()
        lc = wb.lifted_criteria(G, L0)
        rows.append({"design": name, "T": T, "spectral_radius": lc.spectral_radius, "induced_norm": lc.induced_norm,
                     "converges": bool(lc.spectral_radius < 1)})
    sj = load_problem(prob.get("suzuki.problem"))
    for Ts in (float(t) for t in prob.get("suzuki.T")):
        Gt, Gm, _, _ = joint_models(sj, Ts)
        Nj = int(round(float(prob.get("suzuki.duration")) / Ts))
        Rj = float(prob.get("suzuki.R_relative")) * hinf(Gm.output(0)) ** 2
        L0, _ = wb.NormOptimal(Q=float(prob.get("suzuki.Q_position")), R=Rj).design(
            wb.lift(Gm.output(0), Nj)).lifted_matrices()
        lc = wb.lifted_criteria(wb.lift(Gt.output(0), Nj).G, L0)
        rows.append({"design": "Suzuki joint NOILC (position), on G', true joint", "T": Ts,
                     "spectral_radius": lc.spectral_radius, "induced_norm": lc.induced_norm,
                     "converges": bool(lc.spectral_radius < 1)})
    return rows


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``noilc`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``kim_bien``, ``suzuki``, ``optimal_filter``. Our own warnings are errors here."""
    prob = _problem(problem)
    with warnings.catch_warnings():
        warnings.simplefilter("error", wb.WorkbenchWarning)
        kb, sz, of = kim_bien_study(prob), suzuki_study(prob), optimal_filters(prob)
    return _write(prob, kb, sz, of, out_root)


def _write(prob: Problem, kb: dict, sz: dict, of: dict, out_root: Path | str | None) -> Path:
    """The report's prose, tables and figures from the three studies' numbers."""
    from ..reporting import OUT_DIR, Report, markdown_table

    rep = Report(REPORT, title="Norm-optimal and inverse-based learning as convex programmes",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    rep.section(
        "What this report shows",
        """
Norm-optimal ILC `u_(k+1) = argmin ||e_(k+1)||_Q^2 + ||u_(k+1) - u_k||_R^2` (Amann, Owens and Rogers,
1996) posed over the lifted trial: without constraints the banded KKT solve (no solver); with input,
slew-rate or output bounds a quadratic programme built once in cvxpy (DPP) and re-solved by clarabel
each trial, on the sparse state-space formulation. Every solve is certified by our own KKT residuals
and duality gap. None of the three papers uses NOILC: all weights, bounds and trajectories are
assumptions (`problems/noilc.toml`).

Conventions: trials are numbered from 1 (`u_1` is the starting input: zero on the Kim-Bien plant, the
servo's own command on the joint); the error is the true error `y_d - y_k` at the lifted trial's output
samples; `||e_k||` is the Euclidean norm over the samples, `sup|e_k|` the largest sample.
""",
    )

    # ------------------------------------------------------------------ the Kim-Bien plant
    n_kb = len(kb["runs"][0]["l2_error"])
    rep.figure("kim_bien_error", figure_kim_bien_error(kb),
               f"Error norm per trial on the Kim-Bien plant (T = {kb['T'] * 1e3:g} ms)")
    rep.figure("kim_bien_inputs", figure_kim_bien_inputs(kb), "Input of the last trial; dashed: the input bounds")
    rep.numbers["kim_bien"] = {k: v for k, v in kb.items() if k != "plant"}
    rows = []
    for r in kb["runs"]:
        worst = max((c["max_residual"] for c in r["certificates"]), default=float("nan"))
        rows.append([r["name"], r["l2_error"][0], r["l2_error"][1], r["l2_error"][-1], r["sup_error"][-1], worst,
                     np.median(r["solve_time"]) if r["solve_time"] else float("nan")])
    worst_kb = max((c["max_residual"] for r in kb["runs"] for c in r["certificates"]), default=float("nan"))
    inv = next(r for r in kb["runs"] if r["name"].startswith("lifted inverse"))
    ratio = float(np.median(np.asarray(inv["l2_error"][1:6]) / np.asarray(inv["l2_error"][:5])))
    lo, hi = kb["bounds"]
    gain = kb["model_gain"]
    P = kb["plant"]
    rep.section(
        "Kim-Bien plant",
        f"""
Plant of `problems/kim_bien.toml` (`A = {np.asarray(P['A']).tolist()}`, `B = {np.asarray(P['B']).T.tolist()}^T`,
`C = {np.asarray(P['C']).tolist()}`), sampled (ZOH) at T = {kb['T'] * 1e3:g} ms, N = {kb['N']} samples. NOILC weights
(assumed, see `problems/noilc.toml`): `Q = {kb['Q']:g}`, `R = {kb['R']:.3g}` ({prob.get('kim_bien.R_relative'):g}
`||G||_inf^2`). Bounds (assumed, chosen to bind): `{lo:g} <= u <= {hi:g}`, `|u(i+1) - u(i)| <= {kb['rate']:g}`.
The model with `B x {gain:g}` is Kim and Bien's guessed `CB = {kb['guessed_CB']}`.

"""
        + markdown_table(["design", "||e_1||", "||e_2||", f"||e_{n_kb}||", f"sup|e_{n_kb}|",
                          "worst KKT residual", "median solve (s)"], rows)
        + f"""

On the exact model the unconstrained NOILC error falls monotonically, as its theory says for any
plant; with the bounds it settles at the best error the bounds allow (the active constraints of the
last trial are in `numbers.json`). With the gain error the model-based updates over-correct by
1/{gain:g} per trial and still converge: the lifted inverse's error ratio per trial is {ratio:.6f}
(`e_(k+1) = (1 - 1/{gain:g}) e_k` predicts {1 - 1 / gain:.6f}). The worst certificate of every solve (our own
KKT residuals from clarabel's primal and dual values) is {worst_kb:.2g}.
""",
    )

    # ------------------------------------------------------------------ Suzuki's joint
    n_trials, n_long = int(prob.get("suzuki.n_trials")), int(prob.get("suzuki.n_long"))
    amp, t_move, dur = (float(prob.get(k)) for k in ("suzuki.move", "suzuki.move_time", "suzuki.duration"))
    qp, qv, v_max = (float(prob.get(k)) for k in ("suzuki.Q_position", "suzuki.Q_velocity", "suzuki.v_max"))
    rep.figure("suzuki_error", figure_suzuki_error(sz), "Suzuki's joint: NOILC designed on the model G', run on the true joint")
    rep.numbers["suzuki"] = sz
    rows, longs = [], []
    for r in sz["runs"]:
        sr, nrm = r["spectral_radius"], r["induced_norm"]
        rows.append([f"{r['T'] * 1e3:g} ms", r["label"], r["sup_position_error"][0], r["sup_position_error"][1],
                     r["sup_position_error"][-1], r["v_peak"], "-" if sr is None else f"{sr:.4g} / {nrm:.4g}",
                     max((c["max_residual"] for c in r["certificates"]), default=float("nan"))])
        if r["long_run_sup_error"] is not None:
            long = r["long_run_sup_error"]
            k_min = int(np.argmin(long))
            longs.append([f"{r['T'] * 1e3:g} ms", long[0], k_min + 1, long[k_min], long[-1], sr])
    pos = [r for r in sz["runs"] if r["operator"] == "position"]
    diverging = [r["T"] for r in pos if r["spectral_radius"] > 1]
    settling = [r["T"] for r in pos if r["spectral_radius"] < 1]
    ms = lambda Ts: ", ".join(f"{T * 1e3:g}" for T in Ts) + " ms" if Ts else "no period"  # noqa: E731
    conds = [[f"{c['T'] * 1e3:g} ms", c["N"], c["true_position"], c["model_position"], c["largest_zero"]]
             for c in sz["lifted_condition"]]
    rep.section(
        "Suzuki's joint",
        f"""
Link 1 of `problems/suzuki_joint.toml` in its sampled position/velocity servo (Fig. 3): designs use
the model G' (no inductance, `J = Jm`), trials run on the true joint (inductance, `J = 3 Jm`). Trial
(assumed): a rest-to-rest quintic of {amp:g} rad in {t_move:g} s, held to {dur:g} s; the learned input is
the servo command `U = Kp theta_d + Kv omega_d + v`, starting from `v = 0`. Weights (assumed):
`Q = {qp:g}` on the angle, `{qv:g}` on the velocity, `R = {prob.get('suzuki.R_relative'):g} ||G1'||_inf^2`.

"""
        + markdown_table(["T", "design", "sup|e_1|", "sup|e_2|", f"sup|e_{n_trials}|", "peak |v| (V)",
                          "rho / ||.|| of I - G L0 (true joint)", "worst KKT residual"], rows)
        + f"""

NOILC is a lifted (time-varying) operator designed for the finite trial, so its convergence is
decided by the lifted error map `I - G L0` on the true joint, not by Suzuki's frequency criterion.
With the model error (G' has no inductance and `J = Jm`) the position design's map has a spectral
radius above 1 at {ms(diverging)} (the true joint's unstable sampling zero): the first trials fall fast, then
the error grows. (With two outputs per input the map always has eigenvalue 1: `N` of the `2N` error
directions cannot be changed; there the trials are the evidence.) Over {n_long} trials (position NOILC):

"""
        + markdown_table(["T", "sup|e_1|", "best trial", "best sup|e|", f"sup|e_{n_long}|", "spectral radius"], longs)
        + f"""

So {n_trials} trials hide a slow divergence at {ms(diverging)}, as the lifted criterion predicts; at {ms(settling)}
the spectral radius is below 1 and the error settles. The bound on `v` stops the error where the model
needs more than {v_max:g} V of correction. The lifted inverse tells the story of the sampling zero
through conditioning:

"""
        + markdown_table(["T", "N", "cond_1(G1) true joint", "cond_1(G1') model", "largest |zero| of G1"],
                         conds, fmt=".3g")
        + """

Where the true position channel has a zero outside the unit circle its lifted matrix is numerically
singular (the inverse grows like |z0|^N), so an exact lifted inverse of the *true* joint is useless
there; the model G' has no such zero and is well conditioned at every period.
""",
    )

    # ------------------------------------------------------------------ the SOCP filter
    rep.numbers["optimal_filter"] = of
    nan = float("nan")
    rows = []
    for e in of["designs"]:
        T = e["T"]
        for key in ("position", f"position, lead {of['n_noncausal'] + of['extra_lead']}", "position_velocity"):
            d = e[key]
            rows.append([f"{T * 1e3:g} ms", f"SOCP {key}", d["lead"], d["grid_criterion"], d["model_criterion"],
                         d["true_criterion"], d["best_on_true"], d["robust_criterion"], d["certificate_max_residual"],
                         d["solve_time"]])
        rows.append([f"{T * 1e3:g} ms", "eq. (21) position inverse of G'", 1, nan, nan, e["eq21_position_true"],
                     nan, nan, nan, nan])
        rows.append([f"{T * 1e3:g} ms", "eq. (28) pseudo-inverse (h1, h2)", 1, nan, nan, e["eq28_pinv_true"],
                     nan, nan, nan, nan])
    first = of["designs"][0]
    z2, extra = first["largest_zero"], of["extra_lead"]
    lead_key = f"position, lead {of['n_noncausal'] + extra}"
    notes = of["solver_notes"]
    rep.section(
        "The SOCP learning filter against eq. (21)",
        f"""
`OptimalFilter`: FIR taps ({of['n_causal']} causal, leading by `lead` samples) minimising `max_w |1 - H G|` over
{of['n_grid']} grid frequencies, a second-order cone programme (clarabel, exchange method over the grid).
"model" columns: designed on and evaluated on the design plant G'; "true joint": the same filter
re-checked on the true joint by the exact H-infinity computation; "best on true joint": designed on
the true joint itself (the best any filter of this length can do there); "robust": designed on G' and
the true joint together (min-max over both). The last two need the truth, which a designer has only
as a plant set that contains it.

"""
        + markdown_table(["T", "design", "lead", "grid (model)", "exact (model)", "exact (true joint)",
                          "best on true joint", "robust", "KKT residual", "solve (s)"], rows)
        + f"""

- Position + velocity: an FIR row `(h1, h2)` solves `h1 g1 + h2 g2 = d_g` exactly (the Bezout identity
  of eq. (25) with `a = d_g`), so the model criterion is at rounding level; on the true joint it meets the
  criterion at {sum(e['position_velocity']['true_criterion'] < 1 for e in of['designs'])} of {len(of['designs'])}
  periods (eq. (28): {sum(e['eq28_pinv_true'] < 1 for e in of['designs'])}).
- Position only, lead = r = {of['n_noncausal']}: at {first['T'] * 1e3:g} ms the true joint has a zero at |z0| =
  {z2:.3f}, and no stable filter leading by at most the relative degree can bring `sup |1 - H G|` below 1 there
  (eqs. (16)-(17), maximum modulus): the best filter on the true joint reaches {first['position']['best_on_true']:.6f}.
  With {extra} extra samples of lead, `1 - H G` has a pole at infinity and the bound drops to `|z0|^-{extra}` =
  {z2 ** -extra:.4f} (reached by `H G = 1 - (z / z0)^{extra}`; the best filter reaches
  {first[lead_key]['best_on_true']:.4f}): Suzuki's argument holds for the filters with one lead that he uses, not
  for every non-causal filter. But that filter is tuned to the zero of the true joint: designed to serve G' as
  well ("robust"), it is back at {first[lead_key]['robust_criterion']:.4f}.

Solver flags: """ + ("; ".join(notes) if notes else "none (every SOCP ended 'optimal')") + """. Where clarabel
reports 'optimal_inaccurate', our own KKT check is in the message; the KKT column is the worst of
the three designs of the row.
""",
    )
    return rep.write()
