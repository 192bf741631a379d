r"""Wang and Chen, section 4: adaptive learning for unstable nonminimum-phase plants (Tables 1 and 2).

Problems ``problems/wang_chen_nmp2.toml`` (example 1) and ``wang_chen_nmp3.toml`` (example 2); report
``wang_chen``. The loop of section 3.4 (:func:`workbench.simulation.adaptive.adaptive_learning`: stable
inversion of the whole trial's error, adaptive backstepping, least squares between trials) against the
printed tables; and, beyond the paper, NOILC, the lifted inverse and the sampled stable inverse on the
same plants in a stabilising state-feedback loop, from the identified lifted model.

Conventions: trials are numbered from 1 (the table's ``k``); "the error" is :math:`e_k = y_d - y_k` over
the trial, and :math:`\|e_k\|_\infty` its largest modulus on the simulation grid of ``[adaptive] dt``
(the trial runs on the stable inverse's extended grid, from rest before :math:`t = 0`).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..problems import Problem, as_problem, load_problem

__all__ = [
    "EXAMPLES", "PROBLEM", "REPORT", "build_report", "check", "desired", "differences",
    "figure_tracking", "lifted_comparison", "loop_poles", "run_example",
]

PROBLEM = "wang_chen_nmp2"
REPORT = "wang_chen"
EXAMPLES = ["wang_chen_nmp2", "wang_chen_nmp3"]


def loop_poles(n: int) -> np.ndarray:
    """The assumed closed-loop poles of the stabilising state feedback (beyond the paper): ``-1, -1.5, ...``."""
    return -1.0 - 0.5 * np.arange(n)


def _problem(problem: Problem | str | Path) -> Problem:
    return as_problem(problem, None, owner="wang_chen")


def desired(prob: Problem):
    """``(y_d, T)``: ``y_d(t, j)`` is the j-th derivative of the sum of cosines of ``[desired]``, zero outside
    ``[0, T]``."""
    d = prob.get("desired")
    c0, amp, w, T = float(d["c0"]), np.asarray(d["amp"], float), np.asarray(d["w"], float), float(d["T"])

    def f(t, j=0):
        t = np.asarray(t, dtype=float)
        val = np.zeros_like(t) + (c0 if j == 0 else 0.0)
        for a, om in zip(amp, w, strict=True):
            val = val + a * om**j * np.cos(om * t + j * np.pi / 2)  # d^j/dt^j cos(om t) = om^j cos(om t + j pi/2)
        return np.where((t >= 0) & (t <= T), val, 0.0)

    return f, T


def run_example(prob: Problem) -> dict[str, Any]:
    """The adaptive learning loop of one example: ``records`` (one per trial, ``k`` from 1), ``T``, ``y_d``,
    ``pre`` (the pre-actuation interval, s) and ``notes`` (the inversion's accuracy warnings)."""
    from ..simulation.adaptive import AdaptiveSettings, adaptive_learning

    ch, ini, ad = prob.get("chain"), prob.get("initial"), prob.get("adaptive")
    f, T = desired(prob)
    settings = AdaptiveSettings(c=tuple(ad["c"]), Gamma=float(ad["Gamma"]), lam=float(ad["lam"]),
                                alpha=float(ad["alpha"]), dt=float(ad["dt"]))
    with warnings.catch_warnings(record=True) as caught:  # an error not zero at the grid's ends: recorded
        warnings.simplefilter("always", wb.InaccurateSolutionWarning)
        recs = adaptive_learning(ch["a"], ch["C"], ini["a"], ini["C"], f, T, int(ad["n_trials"]), settings)
    notes = [str(w.message) for w in caught if issubclass(w.category, wb.InaccurateSolutionWarning)]
    return {"records": recs, "T": T, "y_d": f, "pre": float(-recs[0].t[0]), "notes": notes}


def lifted_comparison(prob: Problem, pre: float, T_s: float = 0.05, n_trials: int = 10) -> dict[str, Any]:
    """Beyond the paper: NOILC, the lifted inverse and the sampled stable inverse on the plant in a
    stabilising loop (poles :func:`loop_poles`, ZOH at ``T_s``), from the Markov parameters identified
    from one random trial; and NOILC on a trial started ``pre`` seconds early. Keys: ``N, T_s, n_trials,
    loop_poles, largest_zero, markov_relative_error`` and one dict per law (``e_inf`` per trial, ...)."""
    import scipy.signal as sig

    from ..identification import estimate_markov
    from ..operators import StableInverseLaw
    from ..simulation.adaptive import chain_plant

    ch = prob.get("chain")
    f, T = desired(prob)
    plant = chain_plant(ch["a"], ch["C"])
    poles = loop_poles(plant.nx)
    K = sig.place_poles(plant.A, plant.B, poles).gain_matrix
    cl = wb.Plant.from_ss(plant.A - plant.B @ K, plant.B, plant.C).discretize(T_s)
    N = int(round(T / T_s))
    lifted = wb.lift(cl, N)
    ref = f(lifted.t_output)[:, None]
    u_id = np.random.default_rng(0).standard_normal((N, 1))
    m = N // 2  # the loop's response has decayed below 1e-8 by then (poles -1 .. -2, T / 2 >= 10 s)
    h = estimate_markov(u_id[:, 0], cl.simulate(u_id).y[:, 0], m, fir=True)  # h[0] = D = 0
    model = wb.Plant.from_ss(np.eye(m - 1, k=-1), np.eye(m - 1)[:, :1], h[1:].reshape(1, -1), dt=T_s,
                             name="identified FIR model")
    out: dict[str, Any] = {
        "N": N, "T_s": T_s, "n_trials": n_trials, "loop_poles": poles,
        "largest_zero": float(np.abs(cl.zeros().per_output[0]).max()),
        "markov_relative_error": float(np.max(np.abs(h[1:] - cl.markov(m)[1:, 0, 0])) / np.max(np.abs(h)))}
    # the trial started `pre` seconds early (the stable inverse's pre-actuation), the reference zero there
    n_pre = int(round(pre / T_s))
    hist = wb.run_trials(wb.lift(cl, N + n_pre), wb.NormOptimal(Q=1.0, R=1e-6),
                         np.vstack([np.zeros((n_pre, 1)), ref]), n_trials)
    out["NOILC, trial started early"] = {"e_inf": np.abs(hist.e[:, n_pre:, 0]).max(axis=1).tolist(), "pre": pre}
    laws = (("NOILC", wb.NormOptimal(Q=1.0, R=1e-6)), ("lifted inverse", wb.ModelInverse(model=model)),
            ("sampled stable inverse, pre-actuation dropped", StableInverseLaw(model=cl)))
    for name, op in laws:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", wb.WorkbenchWarning)
            try:
                op.design(lifted)
            except wb.WorkbenchError as exc:
                out[name] = {"error": str(exc)}
                continue
            hist = wb.run_trials(lifted, op, ref, n_trials)  # a divergence is a result here
        out[name] = {"e_inf": hist.sup_error.tolist(), "warnings": [str(w.message)[:200] for w in caught],
                     "condition": getattr(op, "condition_", None), "diverged_at": hist.diverged_at}
    return out


def figure_tracking(prob: Problem, res: dict[str, Any]):
    """``y_d`` and the outputs of the first two trials."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    recs = res["records"]
    t = recs[0].t
    ax.plot(t, res["y_d"](t), "k-", label="y_d")
    for r in recs[:2]:
        ax.plot(r.t, r.y, "--" if r.k == 1 else ":", label=f"y_{r.k}")
    ax.set(xlabel="t (s)", ylabel="y", title=prob.get("problem.title"))
    ax.legend()
    return fig


def _fmt(values, spec: str = ".4g") -> str:
    return ", ".join(format(float(v), spec) for v in values)


def differences(results: dict[str, dict], problems: dict[str, Problem]) -> str:
    """The differences from the paper, in words formatted from the runs (``results[name]`` of
    :func:`run_example`) and the printed tables (``[paper_table]``)."""
    lines = []
    first = EXAMPLES[0]
    if first in results:
        p, res = problems[first], results[first]
        recs, table = res["records"], p.get("paper_table")
        a0_err = max(abs(r.a_hat[0] - table["a0"][r.k - 1]) for r in recs)
        a1_ours, a1_printed = [r.a_hat[1] for r in recs], table["a1"][:len(recs)]
        lines.append(
            f"- `a_hat`: the printed `a0` column of Table 1 is reproduced to {a0_err:.1e} by exact per-trial least "
            f"squares averaged with the initial guess (`d_k = k / (k + 1)`); the printed `a1` column (and `a1, a2` of "
            f"example 2) moves differently ({_fmt(a1_printed, '.5g')} against our {_fmt(a1_ours, '.5g')}): the paper's "
            "least squares was biased or its memory factor differed per entry; not reproducible from the text.")
        c_true = np.asarray(p.get("chain.C"), float)
        c_err = max(float(np.max(np.abs(np.asarray(r.c_hat) - c_true))) for r in recs[1:]) if len(recs) > 1 else float("nan")
        lines.append(f"- `C_hat`: exact after the first trial (largest error {c_err:.1e}; no filter is needed, eq. (35)),"
                     " as printed.")
        c0 = np.asarray(p.get("initial.C"), float)
        f, T = desired(p)
        yd_max = float(np.max(np.abs(f(np.linspace(0.0, T, 4001)))))
        scale = c_true[0] / c0[0]
        e1 = recs[0].e_inf
        text = (f"- `||e_1||_inf`, example 1: ours is {e1:.3g} where the paper prints {table['e_inf'][0]:.4g}. With "
                f"`C_hat_0 = {c0.tolist()}` the first inverse scales the output by about {c_true[0]:g}/{c0[0]:g}, so "
                f"`||e_1|| ~ {abs(scale - 1):.3g} max |y_d| = {abs(scale - 1) * yd_max:.3g}`; the printed value would "
                "need `C_hat_0` nearly exact.")
        second = EXAMPLES[1]
        if second in results:
            t2 = problems[second].get("paper_table")
            text += (f" Example 2's first trial ({results[second]['records'][0].e_inf:.3g} against {t2['e_inf'][0]:.4g})"
                     " is of the printed size.")
        lines.append(text)
    later = []
    for name in EXAMPLES:
        if name in results:
            recs, table = results[name]["records"], problems[name].get("paper_table")
            later.append(f"example {EXAMPLES.index(name) + 1}: {_fmt([r.e_inf for r in recs[1:]], '.2g')} against "
                         f"{_fmt(table['e_inf'][1:len(recs)], '.1g')}")
    if later:
        lines.append(
            "- Later trials: ours fall faster than the printed ones after the second (" + "; ".join(later) + "). That "
            "needs the error of the whole trial, pre- and post-actuation included (`y_d = 0` there), to be inverted: "
            "learning only the error on `[0, T]` (a literal reading of Step 1) leaves a floor, the error at `t = 0` that "
            "the pre-actuation interval produces and never sees corrected.")
    lines.append(
        "- The printed eqs. (29)-(30) are not the stable backstepping design: `+ c_i z_i` must be `- c_i z_i`, and "
        "the `- psi^T theta` of eq. (30) repeats the cancellation already in eq. (25); used literally the Lyapunov "
        "function grows (`workbench/simulation/feedback.py`, tested).")
    lines.append(
        "- Eq. (33) omits the filter's initial-condition term `x_n(t0) e^(-lambda (t - t0))`; it matters for windows "
        "that start in motion (`workbench/identification.py`).")
    return "\n".join(lines)


def check(problem: Problem | str | Path) -> list[dict]:
    """``workbench check wang_chen_nmp2``: the plant's poles and zeros and what stable inversion of the
    initial model needs (the unstable zeros make it non-causal: pre-actuation). Rows: ``design, poles,
    zeros, relative_degree, unstable_zeros, pre_actuation_s, post_actuation_s, peak_u``."""
    from ..inversion import stable_inverse
    from ..simulation.adaptive import chain_plant

    problem = _problem(problem)
    ch, ini = problem.get("chain"), problem.get("initial")
    f, T = desired(problem)
    t = np.arange(0.0, T + 0.005, 0.01)

    def fmt(z):
        return ", ".join(f"{c.real:.4g}" if abs(c.imag) < 1e-12 else f"{c.real:.4g}{c.imag:+.4g}j" for c in z)

    rows = []
    for name, a, C in (("true plant", ch["a"], ch["C"]), ("initial model", ini["a"], ini["C"])):
        p = chain_plant(a, C)
        inv = stable_inverse(p, np.column_stack([f(t, j) for j in range(p.relative_degree + 1)]), t)
        rows.append({"design": name, "poles": fmt(p.poles()), "zeros": fmt(p.zeros().per_output[0]),
                     "relative_degree": p.relative_degree, "unstable_zeros": inv.n_unstable,
                     "pre_actuation_s": inv.pre, "post_actuation_s": inv.post, "peak_u": float(np.abs(inv.u).max())})
    return rows


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``wang_chen`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``problem``: one example only (default both). ``numbers.json`` has one entry per example (``trials``:
    ``k, e_inf, a_hat, c_hat``; ``T``, ``lifted_comparison``, ``inversion_notes``)."""
    from ..reporting import OUT_DIR, Report, markdown_table

    rep = Report(REPORT, title="Wang and Chen: adaptive learning for unstable nonminimum-phase plants",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    probs = [load_problem(n) for n in EXAMPLES] if problem is None else [_problem(problem)]
    results, by_name = {}, {}
    for prob in probs:
        name = prob.name
        res = run_example(prob)
        results[name], by_name[name] = res, prob
        recs = res["records"]
        table = prob.get("paper_table")
        n = len(prob.get("chain.a"))
        rows = []
        for r in recs:
            k = r.k - 1
            printed = [table[f"a{i}"][k] for i in range(n)] + [table[f"C{i}"][k] for i in range(n)] + [table["e_inf"][k]]
            got = list(r.a_hat) + list(r.c_hat) + [r.e_inf]
            rows.append([r.k] + [f"{g:.4f} ({p:.4f})" for g, p in zip(got[:-1], printed[:-1], strict=True)]
                        + [f"{got[-1]:.3g} ({printed[-1]:.4f})"])
        lc = lifted_comparison(prob, res["pre"])
        rep.numbers[name] = {"trials": [{"k": r.k, "e_inf": r.e_inf, "a_hat": r.a_hat, "c_hat": r.c_hat} for r in recs],
                             "T": res["T"], "lifted_comparison": lc, "inversion_notes": res["notes"]}
        rep.figure(f"{name}_tracking", figure_tracking(prob, res), f"{prob.get('problem.title')}: y_d and the first two trials")
        hdr = ["k"] + [f"a{i}" for i in range(n)] + [f"C{i}" for i in range(n)] + ["||e_k||_inf"]
        lrows = [[key, v["e_inf"][0], v["e_inf"][1] if len(v["e_inf"]) > 1 else float("nan"), v["e_inf"][-1],
                  "-" if v.get("diverged_at") is None else f"trial {v['diverged_at'] + 1}"]
                 for key, v in lc.items() if isinstance(v, dict) and "e_inf" in v]
        ad = prob.get("adaptive")
        cond = lc["lifted inverse"].get("condition")
        rep.section(
            prob.get("problem.title"),
            f"""
Trial length T = {res['T']:g} s (derived: `y_d` and its derivative vanish at 0 and T). Assumed (not printed):
backstepping gains `c = {ad['c']}`, `Gamma = {ad['Gamma']:g} I`, filter `lambda = {ad['lam']:g}`, forgetting
factor `alpha = {ad['alpha']:g}`, grid {ad['dt']:g} s. Memory factor `d_k = k / (k + 1)` (derived from the
table: the printed `a0` column is the running average of the initial guess and exact trial estimates).
Every trial runs on the stable inverse's extended grid, from rest {res['pre']:.2f} s before `t = 0`
(pre-actuation). Trials are numbered from 1; `||e_k||_inf` is the largest `|y_d - y_k|` on that grid.

Ours (printed in parentheses):

"""
            + markdown_table(hdr, rows)
            + f"""

Beyond the paper, the same plant in a stabilising state-feedback loop (poles at {_fmt(lc['loop_poles'], 'g')}
assumed), sampled at {lc['T_s']:g} s (largest sampled zero {lc['largest_zero']:.3f}: nonminimum phase),
{lc['n_trials']} trials; NOILC and the lifted inverse use the Markov parameters identified from one random trial
(relative error {lc['markov_relative_error']:.1e}), the sampled stable inverse the loop's model:

"""
            + markdown_table(["law", "||e_1||_inf", "||e_2||_inf", "last", "diverged"], lrows)
            + f"""

NOILC over `[0, T]` stops at a floor: with the nonminimum-phase zero the error directions that need
input before `t = 0` are out of reach of a trial that starts at 0. Started `pre` seconds early (the
stable inverse's pre-actuation interval, the reference zero there), the same law converges to
{lc['NOILC, trial started early']['e_inf'][-1]:.1e}. The exact lifted inverse of the identified model is numerically
meaningless (condition number {'-' if cond is None else f'{cond:.1e}'}) and
{'diverges' if lc['lifted inverse'].get('diverged_at') is not None else 'does not diverge within these trials'}:
the reason for stable inversion. The sampled stable inverse stays bounded, but within a trial that starts at 0
it loses its pre-actuation and stops at a floor like NOILC's.
""",
        )
    rep.section("Differences from the paper", differences(results, by_name))
    return rep.write()
