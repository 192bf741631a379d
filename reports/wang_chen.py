"""Design report: Wang and Chen, adaptive learning for unstable nonminimum-phase plants (section 4).

Examples 1 and 2 (``problems/wang_chen_nmp2.toml``, ``wang_chen_nmp3.toml``): the loop of section
3.4 (stable inversion, adaptive backstepping, least squares between trials) against Tables 1 and 2;
and, beyond the paper, norm-optimal ILC and the lifted model inverse from the identified lifted
model of the same plants in a stabilising state-feedback loop. Writes ``reports/out/wang_chen/``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import workbench as wb  # noqa: E402
from workbench.identification import estimate_markov  # noqa: E402
from workbench.operators import StableInverseLaw  # noqa: E402
from workbench.problems import load_problem  # noqa: E402
from workbench.reporting import OUT_DIR, Report, markdown_table  # noqa: E402
from workbench.simulation.adaptive import AdaptiveSettings, adaptive_learning, chain_plant  # noqa: E402

EXAMPLES = ["wang_chen_nmp2", "wang_chen_nmp3"]


def desired(prob):
    """``y_d(t, j)``: the j-th derivative of the sum of cosines, zero outside [0, T]."""
    d = prob.get("desired")
    c0, amp, w, T = float(d["c0"]), np.asarray(d["amp"], float), np.asarray(d["w"], float), float(d["T"])

    def f(t, j=0):
        t = np.asarray(t, dtype=float)
        val = np.zeros_like(t) + (c0 if j == 0 else 0.0)
        for a, om in zip(amp, w, strict=True):
            # d^j/dt^j cos(om t) = om^j cos(om t + j pi / 2)
            val = val + a * om**j * np.cos(om * t + j * np.pi / 2)
        return np.where((t >= 0) & (t <= T), val, 0.0)

    return f, T


def run_example(prob) -> dict:
    ch, ini, ad = prob.get("chain"), prob.get("initial"), prob.get("adaptive")
    f, T = desired(prob)
    settings = AdaptiveSettings(c=tuple(ad["c"]), Gamma=float(ad["Gamma"]), lam=float(ad["lam"]),
                                alpha=float(ad["alpha"]), dt=float(ad["dt"]))
    with warnings.catch_warnings(record=True) as caught:  # an error not zero at the grid's ends: recorded
        warnings.simplefilter("always", wb.InaccurateSolutionWarning)
        recs = adaptive_learning(ch["a"], ch["C"], ini["a"], ini["C"], f, T, int(ad["n_trials"]), settings)
    notes = [str(w.message) for w in caught if issubclass(w.category, wb.InaccurateSolutionWarning)]
    return {"records": recs, "T": T, "y_d": f, "pre": float(-recs[0].t[0]), "notes": notes}


def lifted_comparison(prob, pre: float, T_s: float = 0.05, n_trials: int = 10) -> dict:
    """Beyond the paper: NOILC and the lifted inverse on the plant in a stabilising loop, from the
    identified lifted model (Markov parameters estimated from one trial)."""
    ch = prob.get("chain")
    f, T = desired(prob)
    plant = chain_plant(ch["a"], ch["C"])
    n = plant.nx
    # state feedback placing the closed-loop poles at -1, -1.5, ... (assumed), sampled with ZOH
    poles = -1.0 - 0.5 * np.arange(n)
    import scipy.signal as sig

    K = sig.place_poles(plant.A, plant.B, poles).gain_matrix
    cl = wb.Plant.from_ss(plant.A - plant.B @ K, plant.B, plant.C).discretize(T_s)
    N = int(round(T / T_s))
    lifted = wb.lift(cl, N)
    ref = f(lifted.t_output)[:, None]
    rng = np.random.default_rng(0)
    u_id = rng.standard_normal((N, 1))
    m = N // 2  # the loop's response has decayed below 1e-8 by then (poles -1 .. -2, T / 2 >= 10 s)
    h = estimate_markov(u_id[:, 0], cl.simulate(u_id).y[:, 0], m, fir=True)  # h[0] = D = 0
    model = wb.Plant.from_ss(np.eye(m - 1, k=-1), np.eye(m - 1)[:, :1], h[1:].reshape(1, -1), dt=T_s,
                             name="identified FIR model")
    out_markov_error = float(np.max(np.abs(h[1:] - cl.markov(m)[1:, 0, 0])) / np.max(np.abs(h)))
    out = {"N": N, "T_s": T_s, "largest_zero": float(np.abs(cl.zeros().per_output[0]).max()),
           "markov_relative_error": out_markov_error}
    # the same with the trial started `pre` seconds early (the stable inverse's pre-actuation), the
    # reference zero there: a lifted law may then pre-actuate too
    n_pre = int(round(pre / T_s))
    lifted_ext = wb.lift(cl, N + n_pre)
    ref_ext = np.vstack([np.zeros((n_pre, 1)), ref])
    hist = wb.run_trials(lifted_ext, wb.NormOptimal(Q=1.0, R=1e-6), ref_ext, n_trials)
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


def main(out_root: Path = OUT_DIR) -> Path:
    rep = Report("wang_chen", title="Wang and Chen: adaptive learning for unstable nonminimum-phase plants",
                 out_root=out_root)
    for name in EXAMPLES:
        prob = load_problem(name)
        res = run_example(prob)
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
        rep.numbers[name] = {"trials": [{"k": r.k, "e_inf": r.e_inf, "a_hat": r.a_hat, "c_hat": r.c_hat} for r in recs],
                             "T": res["T"], "lifted_comparison": lifted_comparison(prob, res["pre"]),
                             "inversion_notes": res["notes"]}
        fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
        t = recs[0].t
        ax.plot(t, res["y_d"](t), "k-", label="y_d")
        for r in recs[:2]:
            ax.plot(r.t, r.y, "--" if r.k == 1 else ":", label=f"y_{r.k}")
        ax.set(xlabel="t (s)", ylabel="y", title=prob.get("problem.title"))
        ax.legend()
        rep.figure(f"{name}_tracking", fig, f"{prob.get('problem.title')}: y_d and the first two trials")
        hdr = ["k"] + [f"a{i}" for i in range(n)] + [f"C{i}" for i in range(n)] + ["||e_k||_inf"]
        lc = rep.numbers[name]["lifted_comparison"]
        lrows = [[key, v["e_inf"][0], v["e_inf"][1] if len(v["e_inf"]) > 1 else float("nan"), v["e_inf"][-1],
                  "-" if v.get("diverged_at") is None else f"trial {v['diverged_at'] + 1}"]
                 for key, v in lc.items() if isinstance(v, dict) and "e_inf" in v]
        ad = prob.get("adaptive")
        rep.section(
            prob.get("problem.title"),
            f"""
Trial length T = {res['T']:g} s (derived: `y_d` and its derivative vanish at 0 and T). Assumed (not printed):
backstepping gains `c = {ad['c']}`, `Gamma = {ad['Gamma']:g} I`, filter `lambda = {ad['lam']:g}`, forgetting
factor `alpha = {ad['alpha']:g}`, grid {ad['dt']:g} s. Memory factor `d_k = k / (k + 1)` (derived from the
table: the printed `a0` column is the running average of the initial guess and exact trial estimates).
Every trial runs on the stable inverse's extended grid, from rest {res['pre']:.2f} s before `t = 0`
(pre-actuation).

Ours (printed in parentheses):

"""
            + markdown_table(hdr, rows)
            + f"""

Beyond the paper, the same plant in a stabilising state-feedback loop (poles at -1, -1.5, ... assumed),
sampled at {lc['T_s']:g} s (largest sampled zero {lc['largest_zero']:.3f}: nonminimum phase), 10
trials; NOILC and the lifted inverse use the Markov parameters identified from one random trial
(relative error {lc['markov_relative_error']:.1e}), the sampled stable inverse the loop's model:

"""
            + markdown_table(["law", "||e_1||_inf", "||e_2||_inf", "last", "diverged"], lrows)
            + """

NOILC over `[0, T]` stops at a floor: with the nonminimum-phase zero the error directions that need
input before `t = 0` are out of reach of a trial that starts at 0. Started `pre` seconds early (the
stable inverse's pre-actuation interval, the reference zero there), the same law converges to
rounding. The exact lifted inverse of the identified model is numerically meaningless (condition
number in `numbers.json`, e.g. 1e180) and diverges: the reason for stable inversion. The sampled
stable inverse stays bounded, but within a trial that starts at 0 it loses its pre-actuation and
stops at a floor like NOILC's.
""",
        )
    rep.section("Differences from the paper", DIFFERENCES)
    return rep.write()


DIFFERENCES = """
- `a_hat`: the printed `a0` columns of both tables are reproduced to 3-4 digits by exact per-trial least
  squares averaged with the initial guess (`d_k = k / (k + 1)`); the printed `a1` (example 1) and `a1, a2`
  (example 2) columns move differently (6.9235, 6.9636, 6.9837, 6.9980 against our 6.9, 6.9333, 6.95,
  6.96): the paper's least squares was biased or its memory factor differed per entry; not reproducible
  from the text.
- `C_hat`: exact after the first trial (no filter is needed, eq. (35)), as printed.
- `||e_1||_inf`, example 1: ours is about 1.04 where the paper prints 0.1021. With `C_hat_0 = [9, -0.8]`
  the first inverse scales the output by about 10/9, so `||e_1|| ~ 0.11 max |y_d| = 1.0`; the printed value
  would need `C_hat_0` nearly exact. Example 2's first trial (0.076 against 0.1678) is of the printed size.
- Later trials: ours fall faster than the printed ones after the second (example 1: 5.4e-3, 5.5e-5,
  2.8e-5 against 3e-4, 2e-4, 1e-4; example 2: 6.1e-5, 2.2e-7, 9.5e-8 against 7e-4, 4e-4, 2e-4). That needs
  the error of the whole trial, pre- and post-actuation included (`y_d = 0` there), to be inverted: learning
  only the error on `[0, T]` (a literal reading of Step 1) left a floor of about 1e-3 and 4e-4, the error
  at `t = 0` that the pre-actuation interval produces and never sees corrected.
- The printed eqs. (29)-(30) are not the stable backstepping design: `+ c_i z_i` must be `- c_i z_i`, and
  the `- psi^T theta` of eq. (30) repeats the cancellation already in eq. (25); used literally the
  Lyapunov function grows (`workbench/simulation/feedback.py`, tested).
- Eq. (33) omits the filter's initial-condition term `x_n(t0) e^(-lambda (t - t0))`; it matters for
  windows that start in motion (`workbench/identification.py`).
"""


if __name__ == "__main__":
    print(main())


def check(problem) -> list[dict]:
    """``workbench check wang_chen_nmp2``: the plant's poles and zeros and what stable inversion of the
    initial model needs (the unstable zeros make it non-causal: pre-actuation)."""
    from workbench.inversion import stable_inverse

    ch, ini = problem.get("chain"), problem.get("initial")
    f, T = desired(problem)
    t = np.arange(0.0, T + 0.005, 0.01)
    rows = []
    for name, a, C in (("true plant", ch["a"], ch["C"]), ("initial model", ini["a"], ini["C"])):
        p = chain_plant(a, C)
        inv = stable_inverse(p, np.column_stack([f(t, j) for j in range(p.relative_degree + 1)]), t)
        def fmt(z):
            return ", ".join(f"{c.real:.4g}" if abs(c.imag) < 1e-12 else f"{c.real:.4g}{c.imag:+.4g}j" for c in z)

        rows.append({"design": name, "poles": fmt(p.poles()), "zeros": fmt(p.zeros().per_output[0]),
                     "relative_degree": p.relative_degree,
                     "unstable_zeros": inv.n_unstable, "pre_actuation_s": inv.pre, "post_actuation_s": inv.post,
                     "peak_u": float(np.abs(inv.u).max())})
    return rows
