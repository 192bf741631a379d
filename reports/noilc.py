"""Design report: norm-optimal and inverse-based learning posed as convex programmes.

NOILC (Amann, Owens and Rogers) on the Kim-Bien plant and on Suzuki's sampled joint, with and
without bounds, with the certificates of every solve; the lifted model inverse and its
conditioning; and the SOCP learning filter that minimises Suzuki's criterion beside the
position-only inverse of eq. (21). Writes ``reports/out/noilc/``. ``python -m reports.noilc``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import workbench as wb  # noqa: E402
from reports.suzuki_stability import joint_models, position_operator  # noqa: E402
from workbench.operators.bezout import pseudo_inverse_operator  # noqa: E402
from workbench.operators.inverse import condition_number  # noqa: E402
from workbench.operators.optimal_filter import optimal_fir  # noqa: E402
from workbench.problems import load_problem  # noqa: E402
from workbench.reporting import OUT_DIR, Report, markdown_table  # noqa: E402

PROBLEM = "noilc"


def hinf(plant: wb.Plant) -> float:
    """H-infinity norm of a stable sampled plant (python-control, slycot)."""
    return float(control.linfnorm(plant.to_control())[0])


def learn(op, model: wb.LiftedSystem, plant: wb.LiftedSystem, reference: np.ndarray, u0: np.ndarray,
          n_trials: int, channel: int = 0, design_kwargs: dict | None = None) -> dict:
    """Run ``n_trials`` on ``plant`` with ``op`` designed on ``model``; per-trial error norms and certificates."""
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


def kim_bien_section(prob, rep: Report) -> None:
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
    u0 = np.zeros((N, 1))
    cases = [
        ("NOILC, exact model", wb.NormOptimal(Q=Q, R=R), L),
        ("NOILC, bounds + rate, exact model", wb.NormOptimal(Q=Q, R=R, bounds=(lo, hi), rate_bounds=(-rate, rate)), L),
        (f"NOILC, bounds + rate, model B x {gain:g}",
         wb.NormOptimal(Q=Q, R=R, bounds=(lo, hi), rate_bounds=(-rate, rate)), Lm),
        (f"lifted inverse, model B x {gain:g}", wb.ModelInverse(model=model), L),
        (f"regularised inverse (rho = R), bounds, model B x {gain:g}", wb.ModelInverse(model=model, rho=R,
                                                                                   bounds=(lo, hi)), L),
    ]
    runs, rows = [], []
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    fig_u, ax_u = plt.subplots(figsize=(7, 4), layout="constrained")
    for name, op, design_on in cases:
        res = learn(op, design_on, L, ref, u0, n_trials)
        certs = res["certificate"]
        runs.append({"name": name, "l2_error": res["l2"], "sup_error": res["sup"], "certificates": certs,
                     "solve_time": res["solve_time"], "method": getattr(op, "method_", None) or type(op).__name__})
        worst = max((c["max_residual"] for c in certs), default=float("nan"))
        rows.append([name, res["l2"][0], res["l2"][1], res["l2"][-1], res["sup"][-1],
                     worst, np.median(res["solve_time"]) if res["solve_time"] else float("nan")])
        ax.semilogy(np.arange(1, n_trials + 1), res["l2"], "o-", label=name)
        ax_u.plot(L.t_input, res["u"][-1][:, 0], label=name)
    ax.set(xlabel="trial k", ylabel="||e_k||_2", title="Kim-Bien plant: NOILC and the lifted inverse")
    ax.legend(fontsize=7)
    rep.figure("kim_bien_error", fig, "Error norm per trial on the Kim-Bien plant (T = 10 ms)")
    for v in (lo, hi):
        ax_u.axhline(v, color="k", ls="--", lw=0.8)
    ax_u.set(xlabel="t (s)", ylabel=f"u_{n_trials}", title="Inputs of the last trial against the bounds")
    ax_u.legend(fontsize=7)
    rep.figure("kim_bien_inputs", fig_u, "Input of the last trial; dashed: the input bounds")
    rep.numbers["kim_bien"] = {"T": T, "N": N, "R": R, "Q": Q, "bounds": [lo, hi], "rate": rate, "runs": runs}
    rep.section(
        "Kim-Bien plant",
        f"""
Plant of `problems/kim_bien.toml` (`A = [[0, 1], [-1, -2]]`, `B = [0, 1]^T`, `C = [0, 1]`), sampled
(ZOH) at T = {T * 1e3:g} ms, N = {N} samples, `y_d = 12 t (1 - t)`. NOILC weights (assumed, see
`problems/noilc.toml`): `Q = {Q:g}`, `R = {R:.3g}` ({prob.get('kim_bien.R_relative'):g} `||G||_inf^2`).
Bounds (assumed, chosen to bind): `{lo:g} <= u <= {hi:g}`, `|u(i+1) - u(i)| <= {rate:g}`. The model with
`B x {gain:g}` is Kim and Bien's guessed `CB = 1.3`.

"""
        + markdown_table(["design", "||e_1||", "||e_2||", f"||e_{n_trials}||", f"sup|e_{n_trials}|",
                          "worst KKT residual", "median solve (s)"], rows)
        + """

On the exact model the unconstrained NOILC error falls monotonically, as its theory says for any
plant; with the bounds it settles at the best error the bounds allow (the active constraints of the
last trial are in `numbers.json`). With the 30% gain error the model-based updates over-correct by
1/1.3 per trial and still converge (the lifted inverse: `e_(k+1) = (1 - 1/1.3) e_k`). Every solve's
certificate (our own KKT residuals from clarabel's primal and dual values) is below 1e-6.
""",
    )


def quintic(t: np.ndarray, t_move: float, amp: float) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest quintic ``theta(t)`` and ``omega(t)`` from 0 to ``amp`` in ``t_move``, then held."""
    s = np.clip(t / t_move, 0.0, 1.0)
    return amp * (10 * s**3 - 15 * s**4 + 6 * s**5), amp * (30 * s**2 - 60 * s**3 + 30 * s**4) / t_move


def suzuki_section(prob, rep: Report) -> list[dict]:
    sj = load_problem(prob.get("suzuki.problem"))
    Ts = [float(t) for t in prob.get("suzuki.T")]
    n_trials = int(prob.get("suzuki.n_trials"))
    dur, amp, t_move = (float(prob.get(k)) for k in ("suzuki.duration", "suzuki.move", "suzuki.move_time"))
    qp, qv = float(prob.get("suzuki.Q_position")), float(prob.get("suzuki.Q_velocity"))
    v_max = float(prob.get("suzuki.v_max"))
    runs, rows, conds, longs = [], [], [], []
    n_long = int(prob.get("suzuki.n_long"))
    fig, axes = plt.subplots(1, len(Ts), figsize=(11, 3.6), layout="constrained", sharey=True)
    for ax, T in zip(axes, Ts, strict=True):
        G, Gm, Kp, Kv = joint_models(sj, T)
        N = int(round(dur / T))
        L, Lm = wb.lift(G, N), wb.lift(Gm, N)
        L1, Lm1 = wb.lift(G.output(0), N), wb.lift(Gm.output(0), N)
        th, om = quintic(L.t_output, t_move, amp)
        thi, omi = quintic(L.t_input, t_move, amp)
        u0 = (Kp * thi + Kv * omi)[:, None]  # the servo's command without learning (v = 0)
        R = float(prob.get("suzuki.R_relative")) * hinf(Gm.output(0)) ** 2
        bounds = wb.Bounds(u0 - v_max, u0 + v_max)
        cases = [
            ("position", "NOILC position", wb.NormOptimal(Q=qp, R=R), Lm1, L1, th[:, None]),
            ("position_velocity", "NOILC position + velocity", wb.NormOptimal(Q=[qp, qv], R=R), Lm, L,
             np.column_stack([th, om])),
            ("position_velocity_bounded", f"NOILC position + velocity, |v| <= {v_max:g} V",
             wb.NormOptimal(Q=[qp, qv], R=R, bounds=bounds), Lm, L, np.column_stack([th, om])),
        ]
        for key, label, op, model, plant, ref in cases:
            # the position design runs the long study once; its first trials are the table's
            res = learn(op, model, plant, ref, u0, n_long if key == "position" else n_trials)
            long = res["sup"] if key == "position" else None
            res = {k: v[:n_trials] if isinstance(v, list) else v for k, v in res.items()}
            v_last = res["u"][-1] - u0
            # the trial-to-trial error map on the TRUE joint, I - G L0 (linear laws only)
            sr = nrm = None
            if op.bounds is None:
                lc = wb.lifted_criteria(plant.G, op.lifted_matrices()[0])
                sr, nrm = lc.spectral_radius, lc.induced_norm
            runs.append({"T": T, "operator": key, "label": label, "N": N, "R": R, "spectral_radius": sr,
                         "induced_norm": nrm, "long_run_sup_error": long,
                         "integral_abs_position_error": res["iae"],
                         "sup_position_error": res["sup"], "l2_position_error": res["l2"],
                         "certificates": res["certificate"], "v_peak": float(np.abs(v_last).max())})
            rows.append([f"{T * 1e3:g} ms", label, res["sup"][0], res["sup"][1], res["sup"][-1],
                         float(np.abs(v_last).max()), "-" if sr is None else f"{sr:.4g} / {nrm:.4g}",
                         max((c["max_residual"] for c in res["certificate"]), default=float("nan"))])
            if long is not None:
                k_min = int(np.argmin(long))
                longs.append([f"{T * 1e3:g} ms", long[0], k_min + 1, long[k_min], long[-1]])
            ax.semilogy(np.arange(1, n_trials + 1), res["sup"], "o-", ms=3, label=label)
        ax.set(title=f"T = {T * 1e3:g} ms", xlabel="trial k")
        # the lifted inverse of the true joint's position channel: the sampling zero at small T
        with np.errstate(over="ignore"):
            conds.append([f"{T * 1e3:g} ms", N, condition_number(L1.G, lower_triangular=True),
                          condition_number(Lm1.G, lower_triangular=True),
                          float(np.max(np.abs(G.output(0).zeros().per_output[0])))])
    axes[0].set_ylabel("sup |angle error| (rad)")
    axes[0].legend(fontsize=7)
    rep.figure("suzuki_error", fig, "Suzuki's joint: NOILC designed on the model G', run on the true joint")
    rep.numbers["suzuki"] = {"runs": runs, "lifted_condition": [
        {"T": float(r[0].split()[0]) * 1e-3, "N": r[1], "true_position": r[2], "model_position": r[3],
         "largest_zero": r[4]} for r in conds]}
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
radius above 1 at 2 ms (the true joint's unstable sampling zero): the first trials fall fast, then the
error grows. (With two outputs per input the map always has eigenvalue 1: `N` of the `2N` error
directions cannot be changed; there the trials are the evidence.) Over {n_long} trials (position NOILC):

"""
        + markdown_table(["T", "sup|e_1|", "best trial", "best sup|e|", f"sup|e_{n_long}|"], longs)
        + f"""

So {n_trials} trials hide a slow divergence at 2 ms, as the lifted criterion predicts; at 12 and 30 ms
the spectral radius is below 1 and the error settles. The bound on `v` stops the error where the model
needs more than {v_max:g} V of correction. The lifted inverse tells the story of the sampling zero
through conditioning:

"""
        + markdown_table(["T", "N", "cond_1(G1) true joint", "cond_1(G1') model", "largest |zero| of G1"],
                         conds, fmt=".3g")
        + """

At 2 ms the true position channel's zero outside the unit circle makes its lifted matrix numerically
singular (the inverse grows like |z0|^N), so an exact lifted inverse of the *true* joint is useless
there; the model G' has no such zero and is well conditioned at every period.
""",
    )
    return runs


def _fir(notes: list[str], label: str, *args, **kwargs):
    """``optimal_fir``, with clarabel's 'optimal_inaccurate' recorded (our certificate is the judge)."""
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


def filter_section(prob, rep: Report) -> None:
    sj = load_problem(prob.get("suzuki.problem"))
    Ts = [float(t) for t in prob.get("suzuki.T")]
    nc, nn, extra, ng = (int(prob.get(k)) for k in ("filter.n_causal", "filter.n_noncausal", "filter.extra_lead",
                                                     "filter.n_grid"))
    nan = float("nan")
    rows, out, notes = [], [], []
    for T in Ts:
        G, Gm, _, _ = joint_models(sj, T)
        z0 = float(np.max(np.abs(G.output(0).zeros().per_output[0])))
        pos = wb.learning_criterion(G.output(0), position_operator(Gm)).value
        pinv = wb.learning_criterion(G, pseudo_inverse_operator(Gm).filter).value
        entry = {"T": T, "largest_zero": z0, "eq21_position_true": pos, "eq28_pinv_true": pinv}
        designs = [("position", Gm.output(0), G.output(0), nn), (f"position, lead {nn + extra}", Gm.output(0),
                                                                  G.output(0), nn + extra),
                   ("position_velocity", Gm, G, nn)]
        for key, model, true, lead in designs:
            tag = f"{T * 1e3:g} ms {key}"
            res = _fir(notes, f"{tag} (model)", model, nc, lead, n_grid=ng)
            best = _fir(notes, f"{tag} (best on true joint)", true, nc, lead, n_grid=ng)
            robust = _fir(notes, f"{tag} (robust)", model, nc, lead, plants=[true], n_grid=ng)
            on_true = wb.learning_criterion(true, res.filter).value
            entry[key] = {"lead": lead, "model_criterion": res.criterion.value, "grid_criterion": res.grid_criterion,
                          "gap": res.gap, "true_criterion": on_true, "best_on_true": best.criterion.value,
                          "robust_criterion": robust.robust_criterion,
                          "certificate_max_residual": max(r.certificate.max_residual for r in (res, best, robust)),
                          "solve_time": res.solve_time, "taps": res.taps}
            rows.append([f"{T * 1e3:g} ms", f"SOCP {key}", lead, res.grid_criterion, res.criterion.value, on_true,
                         best.criterion.value, robust.robust_criterion, entry[key]["certificate_max_residual"],
                         res.solve_time])
        out.append(entry)
        rows.append([f"{T * 1e3:g} ms", "eq. (21) position inverse of G'", 1, nan, nan, pos, nan, nan, nan, nan])
        rows.append([f"{T * 1e3:g} ms", "eq. (28) pseudo-inverse (h1, h2)", 1, nan, nan, pinv, nan, nan, nan, nan])
    rep.numbers["optimal_filter"] = {"n_causal": nc, "n_noncausal": nn, "extra_lead": extra, "n_grid": ng,
                                     "designs": out, "solver_notes": notes}
    z2 = out[0]["largest_zero"]
    rep.section(
        "The SOCP learning filter against eq. (21)",
        f"""
`OptimalFilter`: FIR taps ({nc} causal, leading by `lead` samples) minimising `max_w |1 - H G|` over
{ng} grid frequencies, a second-order cone programme (clarabel, exchange method over the grid).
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
  criterion at every period, like eq. (28).
- Position only, lead = r = 1: at 2 ms the true joint has a zero at |z0| = {z2:.3f}, and no stable
  filter leading by at most the relative degree can bring `sup |1 - H G|` below 1 there (eqs. (16)-(17),
  maximum modulus): the best filter on the true joint reaches exactly 1. With {extra} extra samples of
  lead, `1 - H G` has a pole at infinity and the bound drops to `|z0|^-{extra}` = {z2 ** -extra:.4f}
  (reached by `H G = 1 - (z / z0)^{extra}`): Suzuki's argument holds for the filters with one lead
  that he uses, not for every non-causal filter. But that filter is tuned to the zero of the true
  joint: designed to serve G' as well ("robust"), it is back at 1.

Solver flags: """ + ("; ".join(notes) if notes else "none (every SOCP ended 'optimal')") + """. Where clarabel
reports 'optimal_inaccurate', our own KKT check is in the message; the KKT column is the worst of
the three designs of the row.
""",
    )


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report into ``out_root``."""
    prob = load_problem(problem)
    rep = Report("noilc", title="Norm-optimal and inverse-based learning as convex programmes", out_root=out_root)
    rep.section(
        "What this report shows",
        """
Norm-optimal ILC `u_(k+1) = argmin ||e_(k+1)||_Q^2 + ||u_(k+1) - u_k||_R^2` (Amann, Owens and Rogers,
1996) posed over the lifted trial: without constraints the banded KKT solve (no solver); with input,
slew-rate or output bounds a quadratic programme built once in cvxpy (DPP) and re-solved by clarabel
each trial, on the sparse state-space formulation. Every solve is certified by our own KKT residuals
and duality gap. None of the three papers uses NOILC: all weights, bounds and trajectories are
assumptions (`problems/noilc.toml`).
""",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", wb.WorkbenchWarning)
        kim_bien_section(prob, rep)
        suzuki_section(prob, rep)
        filter_section(prob, rep)
    return rep.write()


if __name__ == "__main__":
    print(main())


def check(problem=None) -> list[dict]:
    """``workbench check noilc``: the lifted criteria of the unconstrained NOILC designs of the report
    (designed on the model, evaluated on the plant): the Kim-Bien plant (exact model and B x 1.3) and
    Suzuki's joint (designed on G', evaluated on the true joint) per period."""
    prob = problem if problem is not None else load_problem(PROBLEM)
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
        L0, _ = wb.NormOptimal(Q=float(prob.get("suzuki.Q_position")), R=Rj).design(wb.lift(Gm.output(0), Nj)).lifted_matrices()
        lc = wb.lifted_criteria(wb.lift(Gt.output(0), Nj).G, L0)
        rows.append({"design": "Suzuki joint NOILC (position), on G', true joint", "T": Ts,
                     "spectral_radius": lc.spectral_radius, "induced_norm": lc.induced_norm,
                     "converges": bool(lc.spectral_radius < 1)})
    return rows
