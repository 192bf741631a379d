r"""Kim and Bien, section 4: the robust learning law over two past trials, on the paper's example.

Problem ``problems/kim_bien.toml``; report ``kim_bien``. The law (eq. (5), continuous) is

.. math::

    u_{k+1}(t) = u_k(t) + \Gamma\,\big[\dot e_k(t) + \Lambda e_k(t)
                 + \Phi\,\big(e_k(t) - \Theta\, e_{k-1}(t)\big)\big],

run on a fine grid of the exactly (ZOH) sampled plant (:class:`workbench.KimBien` with
``time="continuous"``). The conventions the paper leaves open, fixed here and stated in the report
(:func:`conventions`):

* trials are counted from :data:`FIRST_TRIAL` = 1 (:func:`trial_number`), with :math:`u_1 = 0` and
  :math:`e_0 = 0` for the two-trial term at the first trial;
* "the error" is the true tracking error :math:`e_k = y_d - y_k` at the output samples
  :math:`t_i = i h,\ i = 1..N` (without measurement noise, which only the law sees);
* :math:`\int |e_k|\,dt` is the rectangle rule :math:`h \sum_{i=1}^{N} |e_k(t_i)|`
  (:func:`integral_abs_error`); with :math:`e_k(0) = 0` it equals the trapezoid rule;
* the error derivative is the forward difference :math:`(e(t_{i+1}) - e(t_i)) / h`;
* the law's gains come from the problem's ``[operator]`` table (:func:`law`).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..exceptions import OutOfRangeError
from ..problems import Problem, as_problem, load_problem
from ..signals import HeldNoise, WhiteNoise, polynomial

__all__ = [
    "FIRST_TRIAL", "PROBLEM", "REPORT", "Setup", "VelocityStateDisturbance", "build_report", "check", "conditions",
    "conventions", "discrete_law", "figure_fig1", "figure_robustness", "figure_sweep", "fig1", "grid",
    "integral_abs_error", "law", "robustness", "setup", "sweep_point", "sweep_study", "trial_number",
]

PROBLEM = "kim_bien"
REPORT = "kim_bien"

#: The number of the first trial (the paper's ``k = 1``, with ``u_1 = 0``).
FIRST_TRIAL = 1


def trial_number(index: int) -> int:
    """The paper's trial number of the ``index``-th recorded trial (from 0): ``index + FIRST_TRIAL``."""
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise OutOfRangeError(f"kim_bien.trial_number: index must be an integer >= 0; got {index!r}")
    return int(index) + FIRST_TRIAL


def integral_abs_error(e, h: float) -> np.ndarray:
    r"""The report's :math:`\int_0^{t_f} |e_k(t)|\,dt`: the rectangle rule :math:`h \sum_{i=1}^{N} |e_k(t_i)|`.

    ``e`` holds the true errors :math:`y_d - y_k` at the output samples :math:`t_1..t_N`, shape ``(N,)``,
    ``(N, ny)`` or ``(K, N, ny)`` (trials first); the sum runs over the samples (axis ``-2`` for 2-d and
    3-d input). Equals :attr:`workbench.History.iae` of a run.
    """
    from .._validation import as_real_array, positive_float

    h = positive_float("kim_bien.integral_abs_error", "h", h)
    arr = as_real_array("kim_bien.integral_abs_error", "e", e)
    axis = 0 if arr.ndim == 1 else -2
    return h * np.sum(np.abs(arr), axis=axis)


def _reference_text(coefficients) -> str:
    c = np.trim_zeros(np.asarray(coefficients, dtype=float), "f")
    out = ""
    for p, a in zip(range(len(c) - 1, -1, -1), c, strict=True):
        if a:
            term = f"{abs(a):g}" + ("" if p == 0 else " t" if p == 1 else f" t^{p}")
            out += (("-" if a < 0 else "") if not out else (" - " if a < 0 else " + ")) + term
    return out or "0"


def conventions(prob: Problem) -> dict[str, str]:
    """The conventions of the study in words (keys ``trials``, ``error``, ``integral``, ``derivative``,
    ``law``), formatted from the problem; the report prints them."""
    h = float(prob.get("trial.grid"))
    g = prob.get("operator")
    return {
        "trials": f"Trials are numbered from {FIRST_TRIAL} with `u_{FIRST_TRIAL} = 0`; `e_{FIRST_TRIAL - 1} = 0` "
                  "for the two-trial term at the first trial.",
        "error": "The error is the true tracking error `e_k = y_d - y_k` at the output samples `t_i = i h`, "
                 "`i = 1..N` (without the measurement noise, which only the law sees).",
        "integral": f"`int |e_k| dt` is the rectangle rule `h sum_(i=1..N) |e_k(t_i)|` with `h = {h * 1e3:g} ms` "
                    "(equal to the trapezoid rule, as `e_k(0) = 0`).",
        "derivative": "The error derivative is the forward difference `(e(t_(i+1)) - e(t_i)) / h` (the sample "
                      "the held input first reaches).",
        "law": f"The law's gains are the problem's `[operator]`: `Gamma = {g['gamma']:g}`, `Lambda = {g['lam']:g}`, "
               f"`Phi = {g['phi']:g}`, `Theta = {g['theta']:g}`.",
    }


@dataclass(frozen=True, eq=False)
class Setup:
    """The study's pieces: the problem, the continuous plant, its sampling on the grid, the lifted trial
    and the reference function. Unpacks as ``prob, plant_c, plant, lifted, ref`` (the former tuple)."""

    prob: Problem
    plant_c: wb.Plant
    plant: wb.Plant
    lifted: wb.LiftedSystem
    ref: Any

    def __iter__(self):
        return iter((self.prob, self.plant_c, self.plant, self.lifted, self.ref))


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="kim_bien")


def setup(problem: Problem | str | Path | None = None) -> Setup:
    """The continuous plant, its sampling on the grid ``[trial] grid`` (ZOH), the lifted trial of
    ``duration / grid`` samples and the polynomial reference ``[reference] coefficients``."""
    prob = _problem(problem)
    plant_c = prob.plant()
    h = float(prob.get("trial.grid"))
    N = int(round(float(prob.get("trial.duration")) / h))
    plant = plant_c.discretize(h)
    return Setup(prob, plant_c, plant, wb.lift(plant, N), polynomial(prob.get("reference.coefficients")))


def law(prob: Problem, phi: float | None = None, theta: float | None = None, lam: float | None = None,
        time: str = "continuous") -> wb.KimBien:
    """Kim and Bien's law with the problem's ``[operator]`` gains (``gamma, lam, phi, theta``), some overridden."""
    g = prob.get("operator")
    return wb.KimBien(gamma=g["gamma"], lam=g["lam"] if lam is None else lam, phi=g["phi"] if phi is None else phi,
                      theta=g["theta"] if theta is None else theta, time=time)


def grid(spec) -> np.ndarray:
    """A sweep axis ``[start, stop, points]`` as a linearly spaced array."""
    start, stop, num = spec
    return np.linspace(float(start), float(stop), int(num))


@functools.lru_cache(maxsize=4)
def _setup_for(path: str) -> Setup:
    """One problem load and one lifted ``G`` per problem and worker process, not one per sweep point."""
    return setup(load_problem(path))


def sweep_point(args: tuple[str, float, float]) -> tuple[float, float]:
    """Figs. 2 and 3 at one ``(problem_path, phi, theta)``: ``(sum_k int|e_k|, int|e_last|)`` over the
    problem's ``n_trials`` (module level: picklable for the sweep's worker processes)."""
    path, phi, theta = args
    prob, _, _, lifted, ref = _setup_for(path)
    hist = wb.run_trials(lifted, law(prob, phi, theta), ref, int(prob.get("trial.n_trials")))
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


def robustness(prob, plant_c, lifted, ref, kind: str) -> dict[str, dict]:
    """Error floor under a state disturbance (``kind="disturbance"``) or measurement noise (``"noise"``):
    ``phi = 0`` against Kim-Bien, over the seeds of ``[robustness]`` (``numbers.json["robustness"][kind]``)."""
    rb = prob.get("robustness")
    h = lifted.dt
    if kind == "disturbance":
        spec = {"disturbance": VelocityStateDisturbance(plant_c, h, rb["disturbance_std"],
                                                        int(round(rb["disturbance_hold"] / h)))}
    elif kind == "noise":
        spec = {"noise": WhiteNoise(rb["noise_std"])}
    else:
        from ..exceptions import ChoiceError

        raise ChoiceError(f"kim_bien.robustness: kind must be 'disturbance' or 'noise'; got {kind!r}")
    out = {}
    for label, op_args in (("phi_0", {"phi": 0.0, "theta": 0.0}), ("kim_bien", {})):
        floors, curves, last_y = [], [], None
        for seed in rb["seeds"]:
            hist = wb.run_trials(lifted, law(prob, **op_args), ref, rb["n_trials"], seed=seed, **spec)
            floors.append(float(hist.iae[-rb["last_trials"]:, 0].mean()))
            curves.append(hist.iae[:, 0])
            if last_y is None:
                last_y = hist.y[-1, :, 0]
        out[label] = {"floor_mean": float(np.mean(floors)), "floor_std": float(np.std(floors)), "floors": floors,
                      "iae_mean": np.mean(curves, axis=0), "last_output_seed0": last_y}
    return out


def conditions(s: Setup) -> dict[str, Any]:
    """Theorem 1's conditions (eqs. (9), (15), (17)-(19)) and the lifted criteria of the grid law, with and
    without the two-trial term (``numbers.json["conditions"]``)."""
    prob, plant_c, _, lifted, _ = s
    g = prob.get("operator")
    tf = float(prob.get("trial.duration"))
    cond = wb.kim_bien_conditions(plant_c, g["gamma"], g["lam"], g["phi"], g["theta"], tf)
    cond0 = wb.kim_bien_conditions(plant_c, g["gamma"], g["lam"], 0.0, 0.0, tf)
    lc = wb.lifted_criteria(lifted.G, *law(prob).design(lifted).lifted_matrices())
    lc0 = wb.lifted_criteria(lifted.G, *law(prob, phi=0.0, theta=0.0).design(lifted).lifted_matrices())
    lam_big = 2 * cond.lambda_bound if cond.lambda_bound > 0 else cond.lambda_bound + 1
    r, s_, sr = cond.recursion(lam_big)
    return {
        "continuous": {"rho": cond.rho, "h0": cond.h0, "h1": cond.h1, "a": cond.a, "lambda_bound": cond.lambda_bound,
                       "satisfied": cond.satisfied,
                       "recursion_at_2_lambda_bound": {"lambda": lam_big, "r": r, "s": s_, "spectral_radius": sr}},
        "continuous_phi_0": {"rho": cond0.rho, "h0": cond0.h0, "h1": cond0.h1, "a": cond0.a,
                             "lambda_bound": cond0.lambda_bound},
        "lifted_kim_bien": {"spectral_radius": lc.spectral_radius, "induced_norm_bound": lc.induced_norm,
                            "monotone": lc.monotone},
        "lifted_phi_0": {"spectral_radius": lc0.spectral_radius, "induced_norm": lc0.induced_norm,
                         "monotone": lc0.monotone},
    }


def fig1(s: Setup) -> tuple[wb.History, wb.History]:
    """Fig. 1: the histories of the law with the problem's gains and of the same law with ``Phi = 0``."""
    prob, _, _, lifted, ref = s
    n = int(prob.get("trial.n_trials"))
    return wb.run_trials(lifted, law(prob), ref, n), wb.run_trials(lifted, law(prob, phi=0.0, theta=0.0), ref, n)


def sweep_study(s: Setup, base: wb.History) -> dict[str, Any]:
    """Figs. 2 and 3 over the ``[sweep]`` grid of ``(Phi, Theta)`` (``numbers.json["sweep"]``; the keys
    ``sum_iae_10``, ``iae_10`` name the sum over the problem's ``n_trials`` and the last trial's integral).
    ``base`` is the ``Phi = 0`` history of :func:`fig1`."""
    from ..sweeps import sweep

    prob = s.prob
    g = prob.get("operator")
    phis, thetas = grid(prob.get("sweep.phi")), grid(prob.get("sweep.theta"))
    points = [(str(prob.path), p, q) for p in phis for q in thetas]
    res = np.array(sweep(sweep_point, points, workers=int(prob.get("sweep.workers"))))
    S = res[:, 0].reshape(len(phis), len(thetas))
    E = res[:, 1].reshape(len(phis), len(thetas))
    base_sum, base_last = float(base.iae[:, 0].sum()), float(base.iae[-1, 0])
    i_best, j_best = np.unravel_index(np.argmin(S), S.shape), np.unravel_index(np.argmin(E), E.shape)
    i1, j1 = int(np.argmin(abs(phis - g["phi"]))), int(np.argmin(abs(thetas - g["theta"])))
    return {"phi": phis, "theta": thetas, "sum_iae_10": S, "iae_10": E,
            "phi_0": {"sum_iae_10": base_sum, "iae_10": base_last},
            "fraction_better_sum": float(np.mean(S < base_sum)), "fraction_better_iae_10": float(np.mean(E < base_last)),
            "best_sum": {"phi": phis[i_best[0]], "theta": thetas[i_best[1]], "value": S[i_best]},
            "best_iae_10": {"phi": phis[j_best[0]], "theta": thetas[j_best[1]], "value": E[j_best]},
            "fig1_point": {"sum_iae_10": float(S[i1, j1]), "iae_10": float(E[i1, j1])}}


def discrete_law(s: Setup) -> dict[str, Any]:
    """The discrete law (21) at ``[discrete] T`` (``numbers.json["discrete"]``): the continuous law on a
    grid of period ``T`` is eq. (21) with ``Gamma / T, T Lambda - 1, T Phi, Theta`` (the equivalence,
    checked on the inputs), and eq. (21) with the literal gains and ``Gamma = gamma / (C B_d)``."""
    prob, plant_c, _, _, ref = s
    g = prob.get("operator")
    n_trials = int(prob.get("trial.n_trials"))
    T = float(prob.get("discrete.T"))
    plant_d = plant_c.discretize(T)
    Nd = int(round(float(prob.get("trial.duration")) / T))
    lifted_d = wb.lift(plant_d, Nd)
    cb_d = float(plant_d.markov(2)[1, 0, 0])
    eq = {"gamma": g["gamma"] / T, "lam": T * g["lam"] - 1.0, "phi": T * g["phi"], "theta": g["theta"]}
    h_eq = wb.run_trials(lifted_d, wb.KimBien(**eq), ref, n_trials)
    h_grid = wb.run_trials(lifted_d, law(prob), ref, n_trials)
    lit = {"gamma": g["gamma"] / cb_d, "lam": g["lam"], "phi": g["phi"], "theta": g["theta"]}
    cond_eq = wb.kim_bien_conditions(plant_d, eq["gamma"], eq["lam"], eq["phi"], eq["theta"], Nd)
    cond_lit = wb.kim_bien_conditions(plant_d, lit["gamma"], lit["lam"], lit["phi"], lit["theta"], Nd)
    lc_lit = wb.lifted_criteria(lifted_d.G, *wb.KimBien(**lit).design(lifted_d).lifted_matrices())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        h_lit = wb.run_trials(lifted_d, wb.KimBien(**lit), ref, 30)
    div = h_lit.diverged_at
    return {
        "T": T, "N": Nd, "CB_d": cb_d, "equivalent_gains": eq, "equivalent_iae": h_eq.iae[:, 0],
        "max_input_difference_to_grid_law": float(np.max(np.abs(h_eq.u - h_grid.u))),
        "equivalent_conditions": {"rho": cond_eq.rho, "beta_bound": cond_eq.beta_bound},
        "literal_gains": lit, "literal_conditions": {"rho": cond_lit.rho, "beta_bound": cond_lit.beta_bound,
                                                     "lambda_bound": cond_lit.lambda_bound},
        "literal_lifted": {"spectral_radius": lc_lit.spectral_radius, "induced_norm": lc_lit.induced_norm},
        "literal_iae": h_lit.iae[:, 0], "literal_diverged_at_trial": None if div is None else trial_number(div),
        "literal_max_sup_error": float(np.max(h_lit.sup_error)), "literal_n_trials": 30,
        "literal_warnings": len(caught),
    }


# ---------------------------------------------------------------------------- figures
def figure_fig1(s: Setup, hist: wb.History, hist0: wb.History):
    """Fig. 1: outputs over trials and the error integral per trial, Kim-Bien against ``Phi = 0``."""
    from matplotlib.figure import Figure

    g = s.prob.get("operator")
    n = hist.n_trials
    fig = Figure(figsize=(11, 4), layout="constrained")
    ax = fig.subplots(1, 2)
    t = np.concatenate([[0.0], hist.t])
    ax[0].plot(t, s.ref(t), "k--", lw=2, label="y_d")
    for k in sorted({0, 1, 2, 4, n - 1} & set(range(n))):
        ax[0].plot(t, np.concatenate([[0.0], hist.y[k, :, 0]]), label=f"trial {trial_number(k)}")
    gains = f"Gamma={g['gamma']:g}, Lambda={g['lam']:g}, Phi={g['phi']:g}, Theta={g['theta']:g}"
    ax[0].set(xlabel="t (s)", ylabel="y", title=f"Outputs ({gains})")
    ax[0].legend(fontsize=8)
    ks = np.arange(FIRST_TRIAL, n + FIRST_TRIAL)
    ax[1].semilogy(ks, hist.iae[:, 0], "o-", label=f"Kim-Bien (Phi={g['phi']:g}, Theta={g['theta']:g})")
    ax[1].semilogy(ks, hist0.iae[:, 0], "s-", label="PD-type (Phi=0)")
    ax[1].set(xlabel="trial k", ylabel="int |e_k| dt", title="Error per trial")
    ax[1].legend()
    ax[1].grid(True, which="both", alpha=0.3)
    return fig


def figure_sweep(sw: dict[str, Any], prob: Problem):
    """Figs. 2 and 3: the sum of the error integrals and the last one over ``(Phi, Theta)``, log10."""
    from matplotlib.figure import Figure

    g = prob.get("operator")
    n = int(prob.get("trial.n_trials"))
    fig = Figure(figsize=(12, 4.6), layout="constrained")
    axs = fig.subplots(1, 2)
    for a, Z, title, base in ((axs[0], sw["sum_iae_10"], f"sum_(k=1..{n}) int|e_k| (Fig. 2)", sw["phi_0"]["sum_iae_10"]),
                              (axs[1], sw["iae_10"], f"int|e_{n}| (Fig. 3)", sw["phi_0"]["iae_10"])):
        im = a.pcolormesh(sw["theta"], sw["phi"], np.log10(Z), shading="nearest", cmap="viridis")
        a.contour(sw["theta"], sw["phi"], Z, levels=[base], colors="w", linewidths=1.5)
        a.plot(g["theta"], g["phi"], "r*", ms=12)
        a.set(xlabel="Theta", ylabel="Phi", title=title + "\nwhite: equal to Phi = 0; red: Fig. 1")
        fig.colorbar(im, ax=a, label="log10")
    return fig


def figure_robustness(rob: dict[str, dict], prob: Problem, t: np.ndarray, ref):
    """Figs. 4 and 5: the last trial's output (seed 0) and the mean error integral per trial."""
    from matplotlib.figure import Figure

    rb = prob.get("robustness")
    fig = Figure(figsize=(11, 7), layout="constrained")
    axs = fig.subplots(2, 2)
    for row, kind in enumerate(("disturbance", "noise")):
        for label, style in (("phi_0", "--"), ("kim_bien", "-")):
            axs[row, 0].plot(t, rob[kind][label]["last_output_seed0"], style, label=label)
            axs[row, 1].semilogy(np.arange(FIRST_TRIAL, rb["n_trials"] + FIRST_TRIAL), rob[kind][label]["iae_mean"],
                                 style, label=label)
        axs[row, 0].plot(t, ref(t), "k:", label="y_d")
        axs[row, 0].set(xlabel="t (s)", ylabel="y", title=f"trial {rb['n_trials']} output under {kind} (seed 0)")
        axs[row, 1].set(xlabel="trial", ylabel="mean int|e_k| over seeds", title=f"error per trial, {kind}")
        axs[row, 0].legend(fontsize=8)
        axs[row, 1].legend(fontsize=8)
    return fig


# ---------------------------------------------------------------------------- check and report
def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check kim_bien``: Theorem 1's conditions and the lifted criteria of the Fig. 1 law
    (and of the same law without the two-trial term). Rows: ``design, rho, h0, h1, conditions_hold,
    spectral_radius, induced_norm, converges``."""
    prob, plant_c, _, lifted, _ = setup(problem)
    g = prob.get("operator")
    rows = []
    for name, phi, theta in (("Kim-Bien, Fig. 1 gains", g["phi"], g["theta"]), ("PD-type only (Phi = 0)", 0.0, 0.0)):
        cond = wb.kim_bien_conditions(plant_c, g["gamma"], g["lam"], phi, theta, float(prob.get("trial.duration")))
        lc = wb.lifted_criteria(lifted.G, *law(prob, phi=phi, theta=theta).design(lifted).lifted_matrices())
        rows.append({"design": name, "rho": cond.rho, "h0": cond.h0, "h1": cond.h1, "conditions_hold": cond.satisfied,
                     "spectral_radius": lc.spectral_radius, "induced_norm": lc.induced_norm,
                     "converges": bool(lc.spectral_radius < 1)})
    return rows


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``kim_bien`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``problem``, ``conditions``, ``fig1``, ``sweep``, ``robustness``, ``discrete``."""
    from ..reporting import OUT_DIR, Report, markdown_table

    st = setup(problem)
    prob, plant_c, _, lifted, ref = st
    g = prob.get("operator")
    h, N = lifted.dt, lifted.N
    n_trials = int(prob.get("trial.n_trials"))
    rep = Report(REPORT, title="Kim and Bien: robust iterative learning control (section 4)",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    rep.numbers["problem"] = str(prob.path.name)
    conv = conventions(prob)
    CB = float((plant_c.C @ plant_c.B)[0, 0])
    phis, thetas = grid(prob.get("sweep.phi")), grid(prob.get("sweep.theta"))
    rep.section(
        "Problem and assumptions",
        f"""
Plant (section 4): `A = {plant_c.A.tolist()}`, `B = {plant_c.B.T.tolist()}^T`, `C = {plant_c.C.tolist()}`;
true `CB = {CB:g}`; the paper guesses `CB = {g['guessed_CB']}` and takes `Gamma = {g['gamma']}`.
Reference `y_d = {_reference_text(prob.get('reference.coefficients'))}` on `[0, {float(prob.get('trial.duration')):g}]`;
`y_k(0) = 0` (identical reset, eq. (10)).

Assumptions (the paper does not state them; see `problems/kim_bien.toml`):
- The continuous law (5) runs on a grid of `h = {h * 1e3:g} ms` ({N} samples); the plant is sampled
  exactly with a zero-order hold. {conv['derivative']}
- {conv['trials']}
- {conv['error']}
- {conv['integral']}
- {conv['law']}
- Sweep ranges of Figs. 2, 3: `Phi` in `[{phis[0]:g}, {phis[-1]:g}]` ({len(phis)} points), `Theta` in
  `[{thetas[0]:g}, {thetas[-1]:g}]` ({len(thetas)} points).
- Figs. 4, 5: disturbance and noise models assumed (below).
""",
    )

    # -------------------------------------------------------------- convergence conditions
    c = conditions(st)
    rep.numbers["conditions"] = c
    cc, c0, lk, l0 = c["continuous"], c["continuous_phi_0"], c["lifted_kim_bien"], c["lifted_phi_0"]
    rec = cc["recursion_at_2_lambda_bound"]
    exp = prob.expected["rho"]
    rep.section(
        "Convergence conditions",
        markdown_table(
            ["quantity", "Kim-Bien (Fig. 1 gains)", "Phi = 0 (PD-type)", "source"],
            [
                ["rho = ||I - Gamma C B||", cc["rho"], c0["rho"], "eq. (9)"],
                ["h0 = ||Gamma(CA + Lambda C + Phi C)|| ||B||", cc["h0"], c0["h0"], "eq. (15)"],
                ["h1 = ||Gamma Phi Theta C|| ||B||", cc["h1"], c0["h1"], "eq. (15)"],
                ["a = ||A||", cc["a"], c0["a"], "eq. (15)"],
                ["lambda above which r + s < 1", cc["lambda_bound"], c0["lambda_bound"], "eqs. (17)-(19)"],
                ["lifted spectral radius (grid trial)", lk["spectral_radius"], l0["spectral_radius"], "lifted"],
                ["lifted induced-norm bound", lk["induced_norm_bound"], l0["induced_norm"], "lifted"],
            ],
        )
        + f"""

`rho = {cc['rho']:.6g}` (expected {exp.value} from {exp.source}): Theorem 1 holds, and the
lambda-norm recursion (18) contracts for `lambda > {cc['lambda_bound']:.4g}`: at `lambda = {rec['lambda']:.4g}`,
`r = {rec['r']:.4g}`, `s = {rec['s']:.4g}`, spectral radius `{rec['spectral_radius']:.4g}`. The lifted
trial-to-trial map of the grid law has spectral radius `{lk['spectral_radius']:.4g}` (it is lower triangular:
`1 - Gamma C B_d / h` on the diagonal), but its induced 2-norm bound is `{lk['induced_norm_bound']:.4g}`
({'below' if lk['monotone'] else 'not below'} 1): convergence is guaranteed, monotone decrease of the
2-norm is {'guaranteed' if lk['monotone'] else 'not'}.
""",
    )

    # -------------------------------------------------------------- Fig. 1
    hist, hist0 = fig1(st)
    rep.figure("fig1_outputs", figure_fig1(st, hist, hist0),
               "Fig. 1 equivalent: outputs over trials, and the error per trial")
    rep.numbers["fig1"] = {"iae_kim_bien": hist.iae[:, 0], "iae_phi_0": hist0.iae[:, 0], "sup_kim_bien": hist.sup_error}
    decreasing = bool(np.all(np.diff(hist.iae[:, 0]) < 0))
    ks = [trial_number(k) for k in range(n_trials)]
    rep.section(
        "Fig. 1: learning with the gains of Fig. 1",
        markdown_table(["trial", "int|e_k| Kim-Bien", "int|e_k| Phi=0"],
                       [[k, a, b] for k, a, b in zip(ks, hist.iae[:, 0], hist0.iae[:, 0], strict=True)])
        + f"\n\nThe error decreases at every trial: {decreasing}.",
    )

    # -------------------------------------------------------------- Figs. 2, 3: the sweep
    sw = sweep_study(st, hist0)
    rep.figure("fig2_fig3_sweep", figure_sweep(sw, prob),
               f"Figs. 2 and 3 equivalents over (Phi, Theta), Lambda = {g['lam']:g}")
    rep.numbers["sweep"] = sw
    bs, bl, f1p = sw["best_sum"], sw["best_iae_10"], sw["fig1_point"]
    rep.section(
        "Figs. 2 and 3: the iteration-domain gains",
        f"""
Plain PD-type (`Phi = 0`): `sum_k int|e_k| = {sw['phi_0']['sum_iae_10']:.4g}`, `int|e_{n_trials}| =
{sw['phi_0']['iae_10']:.4g}`. At Fig. 1's `(Phi, Theta) = ({g['phi']}, {g['theta']})`: `{f1p['sum_iae_10']:.4g}` and
`{f1p['iae_10']:.4g}`.

- Fraction of the grid that beats `Phi = 0` on the sum over {n_trials} trials (Fig. 2):
  **{sw['fraction_better_sum']:.0%}**; best `{bs['value']:.4g}` at `Phi = {bs['phi']:.2g}, Theta = {bs['theta']:.2g}`.
- Fraction that beats it on trial {n_trials} (Fig. 3): **{sw['fraction_better_iae_10']:.0%}**; best
  `{bl['value']:.3g}` at `Phi = {bl['phi']:.2g}, Theta = {bl['theta']:.2g}`.

The paper's claim that suitable `Phi, Theta` improve speed and accuracy holds in the sense that some
choices beat `Phi = 0` on both measures{'' if sw['fraction_better_sum'] > 0 and sw['fraction_better_iae_10'] > 0
else ' (here NOT: no grid point does on both)'}; it does not hold for every choice, nor at Fig. 1's own
gains on the trial-{n_trials} error ({f1p['iae_10']:.3g} against {sw['phi_0']['iae_10']:.3g}). The best points sit at
small `Theta`, where `Phi (dy_k - Theta dy_(k-1))` is mostly a larger proportional gain: near the
fixed point of the iteration (`e_k ~ e_(k-1)`) the law acts like a PD-type law with
`Lambda + Phi (1 - Theta)`, so part of the gain is available without the second trial.
""",
    )

    # -------------------------------------------------------------- Figs. 4, 5: robustness
    rob = {kind: robustness(prob, plant_c, lifted, ref, kind) for kind in ("disturbance", "noise")}
    rb = prob.get("robustness")
    rep.figure("fig4_fig5_robustness", figure_robustness(rob, prob, hist.t, ref),
               "Figs. 4 and 5 equivalents: state disturbance and measurement noise")
    rep.numbers["robustness"] = rob
    rows = []
    for kind in ("disturbance", "noise"):
        a, b = rob[kind]["phi_0"], rob[kind]["kim_bien"]
        rows.append([kind, f"{a['floor_mean']:.4g} +- {a['floor_std']:.2g}",
                     f"{b['floor_mean']:.4g} +- {b['floor_std']:.2g}", (b["floor_mean"] - a["floor_mean"]) / a["floor_mean"]])
    within = all(abs(rob[k]["kim_bien"]["floor_mean"] - rob[k]["phi_0"]["floor_mean"])
                 <= rob[k]["kim_bien"]["floor_std"] + rob[k]["phi_0"]["floor_std"] for k in rob)
    rep.section(
        "Figs. 4 and 5: robustness (assumed disturbance and noise)",
        f"""
State disturbance: `w(t)` on the velocity state, a new Gaussian value of standard deviation
{rb['disturbance_std'][1]} every {rb['disturbance_hold'] * 1e3:g} ms, drawn anew each trial. Measurement noise:
white, standard deviation {rb['noise_std']} per grid sample. {rb['n_trials']} trials, seeds {rb['seeds']};
the error floor is the mean of `int|e_k|` over the last {rb['last_trials']} trials (true error, without the noise).

"""
        + markdown_table(["case", "floor, Phi = 0", "floor, Kim-Bien", "relative change"], rows)
        + ("""

With these models the two laws reach the same error floor within the seed-to-seed scatter (the difference of
the means is below the sum of the standard deviations in both cases): the paper's robustness claim (Figs. 4, 5)
is not reproduced as an advantage of the iteration-domain term. Both laws are robust in the sense that the
error stays bounded at a floor set by the disturbance, which is what the figures' captions show.
""" if within else """

The floors differ by more than the seed-to-seed scatter (the sum of the standard deviations) in at least one
case: see the relative change column for which law is better there.
"""),
    )

    # -------------------------------------------------------------- the discrete law (21)
    d = discrete_law(st)
    rep.numbers["discrete"] = d
    growth = (f"the run overflowed the divergence threshold at trial {d['literal_diverged_at_trial']}"
              if d["literal_diverged_at_trial"] is not None else f"largest error {d['literal_max_sup_error']:.3g}")
    rep.section(
        "The discrete law (21)",
        f"""
Sampled at `T = {d['T'] * 1e3:g} ms` ({d['N']} samples), `C B_d = {d['CB_d']:.5g}`.

*Equivalence.* The continuous law on a grid of period `T` is eq. (21) with `Gamma_d = Gamma / T`,
`Lambda_d = T Lambda - 1`, `Phi_d = T Phi`, `Theta_d = Theta`: the two give the same inputs to
{d['max_input_difference_to_grid_law']:.1e} over {n_trials} trials. Then `rho = {d['equivalent_conditions']['rho']:.4g}`,
and the errors per trial are {np.array2string(d['equivalent_iae'], precision=3, separator=', ')}.

*Literal gains.* Eq. (21) with Fig. 1's `Lambda, Phi, Theta` and `Gamma = {g['gamma']:g} / (C B_d) =
{d['literal_gains']['gamma']:.4g}` has `rho = {d['literal_conditions']['rho']:.3g}`
({'< 1, so Theorem 2 guarantees convergence' if d['literal_conditions']['rho'] < 1 else '>= 1'}), and the lifted
spectral radius is `{d['literal_lifted']['spectral_radius']:.3g}`; but the lifted induced-norm bound is
`{d['literal_lifted']['induced_norm']:.3g}`. Over {d['literal_n_trials']} trials: {growth}
({d['literal_warnings']} divergence warning(s)). The lambda-norm proof hides this transient: the weight
`a^(-lambda i)` with `lambda` far below zero ({d['literal_conditions']['lambda_bound']:.3g}) shrinks late samples by
a factor that no engineer would accept as a bound on the real error.
""",
    )
    return rep.write()
