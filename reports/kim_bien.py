"""Design report: Kim and Bien's robust learning law (section 4 of the paper).

Writes ``reports/out/kim_bien/``: ``report.md``, PNG figures and ``numbers.json``. Uses only the
public API of the workbench. Run ``python -m reports.kim_bien``.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import workbench as wb  # noqa: E402
from workbench.problems import load_problem  # noqa: E402
from workbench.reporting import OUT_DIR, Report, markdown_table  # noqa: E402
from workbench.signals import HeldNoise, WhiteNoise, polynomial  # noqa: E402
from workbench.sweeps import sweep  # noqa: E402

PROBLEM = "kim_bien"


# ----------------------------------------------------------------------------- the study's pieces
def setup(problem=None):
    """The continuous plant, its fine-grid sampling, the lifted trial and the reference."""
    prob = problem or load_problem(PROBLEM)
    plant_c = prob.plant()
    h = float(prob.get("trial.grid"))
    N = int(round(float(prob.get("trial.duration")) / h))
    plant = plant_c.discretize(h)
    lifted = wb.lift(plant, N)
    ref = polynomial(prob.get("reference.coefficients"))
    return prob, plant_c, plant, lifted, ref


def law(prob, phi=None, theta=None, lam=None, time="continuous"):
    """Kim and Bien's law with the problem's gains, some overridden."""
    g = prob.get("operator")
    return wb.KimBien(
        gamma=g["gamma"],
        lam=g["lam"] if lam is None else lam,
        phi=g["phi"] if phi is None else phi,
        theta=g["theta"] if theta is None else theta,
        time=time,
    )


@functools.lru_cache(maxsize=4)
def _setup_for(path: str):
    """One problem load and one lifted ``G`` per problem and worker process, not one per sweep point."""
    return setup(load_problem(path))


def sweep_point(args):
    """Figs. 2 and 3 at one ``(problem_path, phi, theta)``: ``(sum_k int|e_k|, int|e_last|)``."""
    path, phi, theta = args
    prob, _, _, lifted, ref = _setup_for(path)
    n = int(prob.get("trial.n_trials"))
    hist = wb.run_trials(lifted, law(prob, phi, theta), ref, n)
    iae = hist.iae[:, 0]
    return float(iae.sum()), float(iae[-1])


class VelocityStateDisturbance:
    """A continuous state disturbance ``w(t)`` held on the grid, mapped to ``x(i+1)``.

    ``w_d(i) = (int_0^h e^{A s} ds) w(t_i)``: the exact sampled effect of a held ``w``.
    """

    def __init__(self, plant_c, h, std, hold_samples):
        self.Bw = wb.Plant.from_ss(plant_c.A, np.eye(plant_c.nx), plant_c.C).discretize(h).B
        self.gen = HeldNoise(tuple(std), hold_samples)

    def __call__(self, k, rng, shape):
        return self.gen(k, rng, (shape[0], self.Bw.shape[1])) @ self.Bw.T


def robustness(prob, plant_c, lifted, ref, kind):
    """Error floor under a state disturbance or measurement noise: ``phi = 0`` vs Kim-Bien."""
    rb = prob.get("robustness")
    h = lifted.dt
    if kind == "disturbance":
        spec = {"disturbance": VelocityStateDisturbance(
            plant_c, h, rb["disturbance_std"], int(round(rb["disturbance_hold"] / h)))}
    else:
        spec = {"noise": WhiteNoise(rb["noise_std"])}
    out = {}
    for label, op_args in (("phi_0", {"phi": 0.0, "theta": 0.0}), ("kim_bien", {})):
        floors, curves, last_y = [], [], None
        for seed in rb["seeds"]:
            hist = wb.run_trials(lifted, law(prob, **op_args), ref, rb["n_trials"], seed=seed, **spec)
            floors.append(float(hist.iae[-rb["last_trials"]:, 0].mean()))
            curves.append(hist.iae[:, 0])
            if last_y is None:
                last_y = hist.y[-1, :, 0]
        out[label] = {
            "floor_mean": float(np.mean(floors)),
            "floor_std": float(np.std(floors)),
            "floors": floors,
            "iae_mean": np.mean(curves, axis=0),
            "last_output_seed0": last_y,
        }
    return out


def _grid(spec):
    start, stop, num = spec
    return np.linspace(float(start), float(stop), int(num))


# ----------------------------------------------------------------------------- the report
def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report from ``problem`` (a name in ``problems/`` or a TOML path) into ``out_root``."""
    prob, plant_c, plant, lifted, ref = setup(load_problem(problem))
    g = prob.get("operator")
    h, N = lifted.dt, lifted.N
    n_trials = int(prob.get("trial.n_trials"))
    rep = Report(PROBLEM, title="Kim and Bien: robust iterative learning control (section 4)", out_root=out_root)
    rep.numbers["problem"] = str(prob.path.name)

    CB = float((plant_c.C @ plant_c.B)[0, 0])
    rep.section(
        "Problem and assumptions",
        f"""
Plant (section 4): `A = {plant_c.A.tolist()}`, `B = {plant_c.B.T.tolist()}^T`, `C = {plant_c.C.tolist()}`;
true `CB = {CB:g}`; the paper guesses `CB = {g['guessed_CB']}` and takes `Gamma = {g['gamma']}`.
Reference `y_d = 12 t (1 - t)` on `[0, 1]`; `y_k(0) = 0` (identical reset, eq. (10)).

Assumptions (the paper does not state them; see `problems/kim_bien.toml`):
- The continuous law (5) runs on a grid of `h = {h*1e3:g} ms` ({N} samples); the plant is sampled
  exactly with a zero-order hold, and the error derivative is the forward difference
  `(dy(t_(i+1)) - dy(t_i)) / h` (the sample the held input first reaches).
- Trials are counted from 1 with `u_1 = 0`; `e_0 = 0` for the two-trial term at the first trial.
- `int |e_k| dt` is the rectangle rule `h sum_i |e_k(t_i)|`.
- Sweep ranges of Figs. 2, 3: `Phi, Theta` in `{prob.get('sweep.phi')[:2]}` with 21 points each.
- Figs. 4, 5: disturbance and noise models assumed (below).
""",
    )

    # -------------------------------------------------------------- convergence conditions
    cond = wb.kim_bien_conditions(plant_c, g["gamma"], g["lam"], g["phi"], g["theta"],
                                  float(prob.get("trial.duration")))
    cond0 = wb.kim_bien_conditions(plant_c, g["gamma"], g["lam"], 0.0, 0.0, float(prob.get("trial.duration")))
    op = law(prob).design(lifted)
    op0 = law(prob, phi=0.0, theta=0.0).design(lifted)
    lc = wb.lifted_criteria(lifted.G, *op.lifted_matrices())
    lc0 = wb.lifted_criteria(lifted.G, *op0.lifted_matrices())
    lam_big = 2 * cond.lambda_bound if cond.lambda_bound > 0 else cond.lambda_bound + 1
    r, s, sr = cond.recursion(lam_big)
    rep.numbers["conditions"] = {
        "continuous": {"rho": cond.rho, "h0": cond.h0, "h1": cond.h1, "a": cond.a,
                       "lambda_bound": cond.lambda_bound, "satisfied": cond.satisfied,
                       "recursion_at_2_lambda_bound": {"lambda": lam_big, "r": r, "s": s,
                                                       "spectral_radius": sr}},
        "continuous_phi_0": {"rho": cond0.rho, "h0": cond0.h0, "lambda_bound": cond0.lambda_bound},
        "lifted_kim_bien": {"spectral_radius": lc.spectral_radius, "induced_norm_bound": lc.induced_norm,
                            "monotone": lc.monotone},
        "lifted_phi_0": {"spectral_radius": lc0.spectral_radius, "induced_norm": lc0.induced_norm,
                         "monotone": lc0.monotone},
    }
    exp = prob.expected["rho"]
    rep.section(
        "Convergence conditions",
        markdown_table(
            ["quantity", "Kim-Bien (Fig. 1 gains)", "Phi = 0 (PD-type)", "source"],
            [
                ["rho = ||I - Gamma C B||", cond.rho, cond0.rho, "eq. (9)"],
                ["h0 = ||Gamma(CA + Lambda C + Phi C)|| ||B||", cond.h0, cond0.h0, "eq. (15)"],
                ["h1 = ||Gamma Phi Theta C|| ||B||", cond.h1, cond0.h1, "eq. (15)"],
                ["a = ||A||", cond.a, cond0.a, "eq. (15)"],
                ["lambda above which r + s < 1", cond.lambda_bound, cond0.lambda_bound, "eqs. (17)-(19)"],
                ["lifted spectral radius (grid trial)", lc.spectral_radius, lc0.spectral_radius, "lifted"],
                ["lifted induced-norm bound", lc.induced_norm, lc0.induced_norm, "lifted"],
            ],
        )
        + f"""

`rho = {cond.rho:.6g}` (expected {exp.value} from {exp.source}): Theorem 1 holds, and the
lambda-norm recursion (18) contracts for `lambda > {cond.lambda_bound:.4g}`: at `lambda = {lam_big:.4g}`,
`r = {r:.4g}`, `s = {s:.4g}`, spectral radius `{sr:.4g}`. The lifted trial-to-trial map of the
grid law has spectral radius `{lc.spectral_radius:.4g}` (it is lower triangular: `1 - Gamma C B_d / h`
on the diagonal), but its induced 2-norm bound is `{lc.induced_norm:.4g}`
({'below' if lc.monotone else 'not below'} 1): convergence is guaranteed, monotone decrease of the
2-norm is {'guaranteed' if lc.monotone else 'not'}.
""",
    )

    # -------------------------------------------------------------- Fig. 1
    hist = wb.run_trials(lifted, law(prob), ref, n_trials)
    hist0 = wb.run_trials(lifted, law(prob, phi=0.0, theta=0.0), ref, n_trials)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    t = np.concatenate([[0.0], hist.t])
    ax[0].plot(t, ref(t), "k--", lw=2, label="y_d")
    for k in (0, 1, 2, 4, n_trials - 1):
        ax[0].plot(t, np.concatenate([[0.0], hist.y[k, :, 0]]), label=f"trial {k + 1}")
    ax[0].set(xlabel="t (s)", ylabel="y", title="Outputs (Gamma=0.7, Lambda=0.7, Phi=1.0, Theta=0.7)")
    ax[0].legend(fontsize=8)
    ks = np.arange(1, n_trials + 1)
    ax[1].semilogy(ks, hist.iae[:, 0], "o-", label="Kim-Bien (Phi=1.0, Theta=0.7)")
    ax[1].semilogy(ks, hist0.iae[:, 0], "s-", label="PD-type (Phi=0)")
    ax[1].set(xlabel="trial k", ylabel="int |e_k| dt", title="Error per trial")
    ax[1].legend()
    ax[1].grid(True, which="both", alpha=0.3)
    rep.figure("fig1_outputs", fig, "Fig. 1 equivalent: outputs over trials, and the error per trial")
    rep.numbers["fig1"] = {"iae_kim_bien": hist.iae[:, 0], "iae_phi_0": hist0.iae[:, 0],
                           "sup_kim_bien": hist.sup_error}
    decreasing = bool(np.all(np.diff(hist.iae[:, 0]) < 0))
    rep.section(
        "Fig. 1: learning with the gains of Fig. 1",
        markdown_table(["trial", "int|e_k| Kim-Bien", "int|e_k| Phi=0"],
                       [[k, a, b] for k, a, b in zip(ks, hist.iae[:, 0], hist0.iae[:, 0], strict=True)])
        + f"\n\nThe error decreases at every trial: {decreasing}.",
    )

    # -------------------------------------------------------------- Figs. 2, 3: the sweep
    phis, thetas = _grid(prob.get("sweep.phi")), _grid(prob.get("sweep.theta"))
    points = [(str(prob.path), p, q) for p in phis for q in thetas]
    res = np.array(sweep(sweep_point, points, workers=int(prob.get("sweep.workers"))))
    S = res[:, 0].reshape(len(phis), len(thetas))
    E10 = res[:, 1].reshape(len(phis), len(thetas))
    base_sum, base_10 = float(hist0.iae[:, 0].sum()), float(hist0.iae[-1, 0])
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.6), layout="constrained")
    for a, Z, title, base in ((axs[0], S, "sum_{k=1..10} int|e_k| (Fig. 2)", base_sum),
                              (axs[1], E10, "int|e_10| (Fig. 3)", base_10)):
        im = a.pcolormesh(thetas, phis, np.log10(Z), shading="nearest", cmap="viridis")
        a.contour(thetas, phis, Z, levels=[base], colors="w", linewidths=1.5)
        a.plot(g["theta"], g["phi"], "r*", ms=12)
        a.set(xlabel="Theta", ylabel="Phi", title=title + "\nwhite: equal to Phi = 0; red: Fig. 1")
        fig.colorbar(im, ax=a, label="log10")
    rep.figure("fig2_fig3_sweep", fig, "Figs. 2 and 3 equivalents over (Phi, Theta), Lambda = 0.7")
    better_sum = float(np.mean(S < base_sum))
    better_10 = float(np.mean(E10 < base_10))
    i_best = np.unravel_index(np.argmin(S), S.shape)
    j_best = np.unravel_index(np.argmin(E10), E10.shape)
    fig1_point = (float(S[np.argmin(abs(phis - g["phi"])), np.argmin(abs(thetas - g["theta"]))]),
                  float(E10[np.argmin(abs(phis - g["phi"])), np.argmin(abs(thetas - g["theta"]))]))
    # the law at the iteration's fixed point acts like PD with Lambda + Phi (1 - Theta)
    rep.numbers["sweep"] = {"phi": phis, "theta": thetas, "sum_iae_10": S, "iae_10": E10,
                            "phi_0": {"sum_iae_10": base_sum, "iae_10": base_10},
                            "fraction_better_sum": better_sum, "fraction_better_iae_10": better_10,
                            "best_sum": {"phi": phis[i_best[0]], "theta": thetas[i_best[1]], "value": S[i_best]},
                            "best_iae_10": {"phi": phis[j_best[0]], "theta": thetas[j_best[1]],
                                            "value": E10[j_best]},
                            "fig1_point": {"sum_iae_10": fig1_point[0], "iae_10": fig1_point[1]}}
    rep.section(
        "Figs. 2 and 3: the iteration-domain gains",
        f"""
Plain PD-type (`Phi = 0`): `sum_k int|e_k| = {base_sum:.4g}`, `int|e_10| = {base_10:.4g}`.
At Fig. 1's `(Phi, Theta) = ({g['phi']}, {g['theta']})`: `{fig1_point[0]:.4g}` and `{fig1_point[1]:.4g}`.

- Fraction of the grid that beats `Phi = 0` on the sum over 10 trials (Fig. 2): **{better_sum:.0%}**;
  best `{S[i_best]:.4g}` at `Phi = {phis[i_best[0]]:.2g}, Theta = {thetas[i_best[1]]:.2g}`.
- Fraction that beats it on the 10th trial (Fig. 3): **{better_10:.0%}**; best `{E10[j_best]:.3g}` at
  `Phi = {phis[j_best[0]]:.2g}, Theta = {thetas[j_best[1]]:.2g}`.

The paper's claim that suitable `Phi, Theta` improve speed and accuracy holds in the sense that some
choices beat `Phi = 0` on both measures; it does not hold for every choice, nor at Fig. 1's own
gains on the 10th-trial error ({fig1_point[1]:.3g} against {base_10:.3g}). The best points sit at
small `Theta`, where `Phi (dy_k - Theta dy_(k-1))` is mostly a larger proportional gain: near the
fixed point of the iteration (`e_k ~ e_(k-1)`) the law acts like a PD-type law with
`Lambda + Phi (1 - Theta)`, so part of the gain is available without the second trial.
""",
    )

    # -------------------------------------------------------------- Figs. 4, 5: robustness
    rob = {kind: robustness(prob, plant_c, lifted, ref, kind) for kind in ("disturbance", "noise")}
    rb = prob.get("robustness")
    fig, axs = plt.subplots(2, 2, figsize=(11, 7), layout="constrained")
    for row, kind in enumerate(("disturbance", "noise")):
        for label, style in (("phi_0", "--"), ("kim_bien", "-")):
            axs[row, 0].plot(hist.t, rob[kind][label]["last_output_seed0"], style, label=label)
            axs[row, 1].semilogy(np.arange(1, rb["n_trials"] + 1), rob[kind][label]["iae_mean"], style, label=label)
        axs[row, 0].plot(hist.t, ref(hist.t), "k:", label="y_d")
        axs[row, 0].set(xlabel="t (s)", ylabel="y", title=f"trial {rb['n_trials']} output under {kind} (seed 0)")
        axs[row, 1].set(xlabel="trial", ylabel="mean int|e_k| over seeds", title=f"error per trial, {kind}")
        axs[row, 0].legend(fontsize=8)
        axs[row, 1].legend(fontsize=8)
    rep.figure("fig4_fig5_robustness", fig, "Figs. 4 and 5 equivalents: state disturbance and measurement noise")
    rep.numbers["robustness"] = rob
    rows = []
    for kind in ("disturbance", "noise"):
        a, b = rob[kind]["phi_0"], rob[kind]["kim_bien"]
        rows.append([kind, f"{a['floor_mean']:.4g} +- {a['floor_std']:.2g}",
                     f"{b['floor_mean']:.4g} +- {b['floor_std']:.2g}", (b["floor_mean"] - a["floor_mean"]) / a["floor_mean"]])
    rep.section(
        "Figs. 4 and 5: robustness (assumed disturbance and noise)",
        f"""
State disturbance: `w(t)` on the velocity state, a new Gaussian value of standard deviation
{rb['disturbance_std'][1]} every {rb['disturbance_hold'] * 1e3:g} ms, drawn anew each trial. Measurement noise:
white, standard deviation {rb['noise_std']} per grid sample. {rb['n_trials']} trials, seeds {rb['seeds']};
the error floor is the mean of `int|e_k|` over the last {rb['last_trials']} trials (true error, without the noise).

"""
        + markdown_table(["case", "floor, Phi = 0", "floor, Kim-Bien", "relative change"], rows)
        + """

With these models the two laws reach the same error floor within the seed-to-seed scatter: the
paper's robustness claim (Figs. 4, 5) is not reproduced as an advantage of the iteration-domain
term. Both laws are robust in the sense that the error stays bounded at a floor set by the
disturbance, which is what the figures' captions show.
""",
    )

    # -------------------------------------------------------------- the discrete law (21)
    T = float(prob.get("discrete.T"))
    plant_d = plant_c.discretize(T)
    Nd = int(round(float(prob.get("trial.duration")) / T))
    lifted_d = wb.lift(plant_d, Nd)
    cb_d = float(plant_d.markov(2)[1, 0, 0])
    # the continuous law on a grid of period T is the discrete law with these gains
    eq = {"gamma": g["gamma"] / T, "lam": T * g["lam"] - 1.0, "phi": T * g["phi"], "theta": g["theta"]}
    h_eq = wb.run_trials(lifted_d, wb.KimBien(**eq), ref, n_trials)
    h_grid = wb.run_trials(lifted_d, law(prob), ref, n_trials)
    same = float(np.max(np.abs(h_eq.u - h_grid.u)))
    lit = {"gamma": g["gamma"] / cb_d, "lam": g["lam"], "phi": g["phi"], "theta": g["theta"]}
    cond_eq = wb.kim_bien_conditions(plant_d, eq["gamma"], eq["lam"], eq["phi"], eq["theta"], Nd)
    cond_lit = wb.kim_bien_conditions(plant_d, lit["gamma"], lit["lam"], lit["phi"], lit["theta"], Nd)
    op_lit = wb.KimBien(**lit).design(lifted_d)
    lc_lit = wb.lifted_criteria(lifted_d.G, *op_lit.lifted_matrices())
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        h_lit = wb.run_trials(lifted_d, wb.KimBien(**lit), ref, 30)
    div = h_lit.diverged_at
    if div is not None:
        growth_text = f"the run overflowed the divergence threshold at trial {div + 1}"
    else:
        growth_text = f"largest error {float(np.max(h_lit.sup_error)):.3g}"
    rep.numbers["discrete"] = {
        "T": T, "N": Nd, "CB_d": cb_d,
        "equivalent_gains": eq, "equivalent_iae": h_eq.iae[:, 0], "max_input_difference_to_grid_law": same,
        "equivalent_conditions": {"rho": cond_eq.rho, "beta_bound": cond_eq.beta_bound},
        "literal_gains": lit, "literal_conditions": {"rho": cond_lit.rho, "beta_bound": cond_lit.beta_bound},
        "literal_lifted": {"spectral_radius": lc_lit.spectral_radius, "induced_norm": lc_lit.induced_norm},
        "literal_iae": h_lit.iae[:, 0], "literal_diverged_at_trial": None if div is None else div + 1,
    }
    rep.section(
        "The discrete law (21)",
        f"""
Sampled at `T = {T * 1e3:g} ms` ({Nd} samples), `C B_d = {cb_d:.5g}`.

*Equivalence.* The continuous law on a grid of period `T` is eq. (21) with `Gamma_d = Gamma / T`,
`Lambda_d = T Lambda - 1`, `Phi_d = T Phi`, `Theta_d = Theta`: the two give the same inputs to
{same:.1e} over {n_trials} trials. Then `rho = {cond_eq.rho:.4g}`, and the errors per trial are
{np.array2string(h_eq.iae[:, 0], precision=3, separator=', ')}.

*Literal gains.* Eq. (21) with Fig. 1's `Lambda, Phi, Theta` and `Gamma = 0.7 / (C B_d) = {lit['gamma']:.4g}`
has `rho = {cond_lit.rho:.3g} < 1`, so Theorem 2 guarantees convergence, and the lifted spectral radius
is `{lc_lit.spectral_radius:.3g}`; but the lifted induced-norm bound is `{lc_lit.induced_norm:.3g}`.
The error grows by many orders of magnitude before any decrease:
{growth_text}
({len(caught)} divergence warning(s)). The lambda-norm proof hides this transient: the weight
`a^(-lambda i)` with `lambda` far below zero ({cond_lit.lambda_bound:.3g}) shrinks late samples by a factor
that no engineer would accept as a bound on the real error.
""",
    )
    return rep.write()


if __name__ == "__main__":
    print(main())


def check(problem=None) -> list[dict]:
    """``workbench check kim_bien``: Theorem 1's conditions and the lifted criteria of the Fig. 1 law
    (and of the same law without the two-trial term)."""
    prob, plant_c, _, lifted, _ = setup(problem if problem is not None else load_problem(PROBLEM))
    g = prob.get("operator")
    rows = []
    for name, phi, theta in (("Kim-Bien, Fig. 1 gains", g["phi"], g["theta"]), ("PD-type only (Phi = 0)", 0.0, 0.0)):
        cond = wb.kim_bien_conditions(plant_c, g["gamma"], g["lam"], phi, theta, float(prob.get("trial.duration")))
        lc = wb.lifted_criteria(lifted.G, *law(prob, phi=phi, theta=theta).design(lifted).lifted_matrices())
        rows.append({"design": name, "rho": cond.rho, "h0": cond.h0, "h1": cond.h1, "conditions_hold": cond.satisfied,
                     "spectral_radius": lc.spectral_radius, "induced_norm": lc.induced_norm,
                     "converges": bool(lc.spectral_radius < 1)})
    return rows
