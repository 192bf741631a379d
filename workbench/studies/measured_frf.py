r"""Study ``measured_frf``: the learning criterion from measured data (problem ``measured_servo``).

The machine is the flexible two-mass servo of ``two_mass_servo.toml`` in its PID loop at 1 kHz (learning at the
reference), with the true, 50 % heavier load. What the designer has is not the machine but

* a measured frequency response (``[measured] frf``: synthetic, made by ``problems/data/make_measured_servo.py``
  from the machine with seeded noise; an uncertainty radius per point),
* a recorded periodic experiment (``[measured] trials``), from which an FRF is estimated (the averaged
  empirical transfer function estimate, :func:`workbench.frf.frf_from_trials`) and a FIR model identified
  (:func:`workbench.frf.identify_plant`),
* and the nominal model (``[plant]``, the lighter load).

For the law :math:`u_{k+1} = Q(u_k + H e_k)`, :math:`H = p z` (P-type, one sample of lead) and a zero-phase
Butterworth ``Q``, the report compares :func:`workbench.learning_criterion` on the data (worst case over the
discs at the points, a stated Lipschitz bound between them) with the exact :math:`\sup_\omega |Q(1 - HG)|` of
the model and of the machine (the truth, known here because the data are synthetic), and shows how the
between-points bound depends on the grid density.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..problems import Problem, as_problem

__all__ = ["REPORT", "build_report", "check", "criteria", "density_table", "setup"]

REPORT = "measured_frf"
PROBLEM = "measured_servo"


def setup(problem: Problem | str | Path | None = None) -> dict[str, Any]:
    """The problem, its period, the law ``(H, Q spec)``, the model and machine loops and the measured FRF."""
    from ..filters import LearningFilter

    prob = as_problem(problem, PROBLEM, owner="measured_frf.setup")
    s = prob.spec.extensions["measured_servo"]
    T = prob.periods[0]
    H = LearningFilter.from_fir([float(s["p"])], 1, T, name=f"P-type p = {float(s['p']):g}")
    q = {"cutoff": float(s["q_cutoff"]), "order": int(s["q_order"]), "zero_phase": True}
    return {"problem": prob, "s": s, "T": T, "H": H, "q": q, "model": prob.sampled_plant(T),
            "machine": prob.true_plants(T)[0], "frf": prob.measured_frf()}


def _etfe(st: dict[str, Any]):
    """The averaged ETFE of the recorded periods after the transient (:func:`workbench.frf.frf_from_trials`)."""
    from ..frf import frf_from_trials

    s = st["s"]
    u, y, dt = st["problem"].measured_trials()
    P, skip = int(s["period"]), int(s["transient"]) * int(s["period"])
    return frf_from_trials(u[0, skip:], y[0, skip:], dt, P, name="ETFE of the recorded trials")


def criteria(st: dict[str, Any]) -> dict[str, Any]:
    """The criterion on the measured FRF, on the ETFE of the trials, and exactly on the model and the machine."""
    from ..stability import learning_criterion

    safety = float(st["s"]["safety"])
    on_data = learning_criterion(st["frf"], st["H"], q_filter=st["q"], safety=safety)
    on_etfe = learning_criterion(_etfe(st), st["H"], q_filter=st["q"], safety=safety)
    model = learning_criterion(st["model"], st["H"], q_filter=st["q"])
    machine = learning_criterion(st["machine"], st["H"], q_filter=st["q"])
    return {"data": on_data, "etfe": on_etfe, "model": model, "machine": machine}


def density_table(st: dict[str, Any]) -> list[dict[str, float]]:
    """The between-points bound against the grid density: the machine's FRF sampled without noise or radius on
    linear grids of ``grid_points`` points from 0 to pi/T (the data's own grid rule), against the exact value."""
    from ..frf import MeasuredFRF
    from ..stability import learning_criterion

    exact = learning_criterion(st["machine"], st["H"], q_filter=st["q"]).value
    rows = []
    for nw in st["s"]["grid_points"]:
        w = np.linspace(0.0, np.pi / st["T"], int(nw))
        r = learning_criterion(MeasuredFRF.from_plant(st["machine"], w), st["H"], q_filter=st["q"],
                               safety=float(st["s"]["safety"]))
        rows.append({"nw": int(nw), "sampled_max": r.sampled_max, "bound": r.value, "exact": exact,
                     "lipschitz": r.lipschitz, "state": r.state})
    return rows


def _coverage(st: dict[str, Any]) -> tuple[int, int, float]:
    """How many measured points have the machine's response inside their disc; the largest error / radius."""
    frf = st["frf"]
    err = np.abs(frf.response - st["machine"].frequency_response(frf.omega))[:, 0, 0]
    return int(np.sum(err <= frf.radius)), frf.nw, float(np.max(err / frf.radius))


def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check measured_servo``: one row per source of the plant (``source, criterion, sampled_max,
    lipschitz, state``): the measured FRF, the ETFE of the trials (values with a between-points bound) and the
    exact criterion of the model and of the machine."""
    st = setup(problem)
    c = criteria(st)
    rows = []
    for key, label in (("data", "measured FRF"), ("etfe", "ETFE of the trials"), ("model", "model (exact)"),
                       ("machine", "machine (exact, the truth)")):
        r = c[key]
        rows.append({"source": label, "criterion": r.value, "sampled_max": r.sampled_max, "lipschitz": r.lipschitz,
                     "frequency": r.frequency, "state": r.state})
    return rows


def _fir_response(plant, w: np.ndarray) -> np.ndarray:
    r"""The response of an identified FIR plant, :math:`\sum_k h_k e^{-j\omega k T}`, from its taps ``(D, C)`` (the
    controllable canonical form of :meth:`Plant.from_tf` over :math:`z^{n-1}`): a 1000-state companion matrix
    solved per frequency would take minutes."""
    taps = np.concatenate([plant.D[0], plant.C[0]])
    return np.exp(-1j * np.outer(w * plant.dt, np.arange(taps.size))) @ taps


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``measured_frf`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``problem``, ``criteria``, ``density``, ``coverage``, ``etfe``, ``identified``."""
    import time

    from .. import plots
    from ..reporting import OUT_DIR, Report, markdown_table, md_code

    st = setup(problem)
    prob, s, frf, T = st["problem"], st["s"], st["frf"], st["T"]
    rep = Report(REPORT, title="Learning from measured data: the criterion on FRF data, and plants from trials",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    rep.numbers["problem"] = prob.path.name
    c = criteria(st)
    d = c["data"]
    inside, nw, worst_ratio = _coverage(st)
    rep.section("Problem and assumptions", f"""
The machine: the two-mass servo of `two_mass_servo.toml` with the heavier load, in its PID loop at
T = {T * 1e3:g} ms, learning at the reference ({md_code(prob.path.name)}). The law is
u_(k+1) = Q (u_k + H e_k) with H = {float(s['p']):g} z (P-type, one sample of lead) and a zero-phase Butterworth Q,
order {int(s['q_order'])}, {float(s['q_cutoff']):g} Hz.

The data are **synthetic** (`problems/data/make_measured_servo.py`, seed {int(s['seed'])}): the machine's frequency
response on a linear grid of {frf.nw} points from 0 to pi/T, each plus complex Gaussian noise of standard
deviation {float(s['noise_rel']):g} |G| + {float(s['noise_abs']):g} per part; the radius is {float(s['coverage']):g}
times that deviation plus {float(s['model_error']):g} (an assumed allowance for unmodelled dynamics). The machine's
response lies inside {inside} of the {nw} discs (largest error / radius {worst_ratio:.3g}).

Assumption of the value on data: {d.assumption}.
""")
    table = [[label, r.value, r.sampled_max if r.sampled_max is not None else "-", r.frequency / (2 * np.pi), r.state]
             for label, r in (("measured FRF (criterion on data)", c["data"]), ("ETFE of the trials", c["etfe"]),
                              ("model, exact (AB13DD)", c["model"]), ("machine, exact (the truth)", c["machine"]))]
    rep.section("The criterion on data against the models", markdown_table(
        ["source", "sup |Q(1 - HG)| (bound on data)", "max at the points", "at f (Hz)", "state"], table) + f"""

On the data the value is the bound between the points ({d.value:.4g}); the largest value at the points, disc
included, is {d.sampled_max:.4g}. The exact value of the machine, {c['machine'].value:.4g}, lies between them, as it
must when the machine is inside every disc and the Lipschitz assumption holds. The nominal model (lighter load)
gives {c['model'].value:.4g}: a certificate from the model alone would understate the machine's value by
{c['machine'].value - c['model'].value:.3g}.
""")
    rep.numbers["criteria"] = {k: {"value": r.value, "sampled_max": r.sampled_max, "lipschitz": r.lipschitz,
                                   "frequency": r.frequency, "state": r.state} for k, r in c.items()}
    dens = density_table(st)
    rep.numbers["density"] = dens
    rep.section("The between-points bound against the grid density", markdown_table(
        ["points", "max at the points", "bound", "exact (machine)", "Lipschitz L (s/rad)", "state"],
        [[r["nw"], r["sampled_max"], r["bound"], r["exact"], r["lipschitz"], r["state"]] for r in dens]) + f"""

The machine's response sampled without noise on linear grids from 0 to pi/T. The bound exceeds the exact value by
at most L dw / 2 (dw = pi / (T (n - 1))): from {dens[0]['bound'] - dens[0]['exact']:.3g} at {dens[0]['nw']} points
to {dens[-1]['bound'] - dens[-1]['exact']:.3g} at {dens[-1]['nw']}. One global Lipschitz constant is set by the
steepest part of the curve (the resonance); a sparse grid gives an honest, large bound.
""")
    rep.figure("criterion_on_data", plots.frf_criterion(frf, st["H"], st["q"], plants={
        "model (exact curve)": st["model"], "machine (the truth)": st["machine"]}),
        "|Q(1 - HG)| at the measured points with the band of the uncertainty discs, and the curves of the model and"
        " the machine")
    et = _etfe(st)
    Get = st["machine"].frequency_response(et.omega)[:, 0, 0]
    et_err = np.abs(et.response[:, 0, 0] - Get)
    rep.numbers["etfe"] = {"points": et.nw, "max_error": float(et_err.max()), "max_radius": float(et.radius.max()),
                           "covered": int(np.sum(et_err <= et.radius))}
    t0 = time.perf_counter()
    ident = prob.identified_plant()
    rep.timings["identify_plant_s"] = time.perf_counter() - t0
    w = np.linspace(0.0, np.pi / T, 1024)
    Gm = st["machine"].frequency_response(w)[:, 0, 0]
    id_err = np.abs(_fir_response(ident, w) - Gm)
    m = prob.spec.measured
    peak = float(np.max(np.abs(Gm)))
    rep.numbers["identified"] = {"structure": m.structure, "n": m.n, "max_error": float(id_err.max()),
                                 "max_error_over_peak": float(id_err.max()) / peak}
    rep.section("Plants from the recorded trials", f"""
The recorded experiment: {int(s['periods'])} periods of {int(s['period'])} samples of a random-phase multisine
(RMS {float(s['input_std']):g} rad) into the loop from rest, the load angle with white noise of {float(s['output_noise']):g} rad.

- **ETFE** (after {int(s['transient'])} transient periods, averaged over the rest, radius 3 standard errors of the
  mean): {et.nw} frequencies, largest error against the machine {et_err.max():.3g}, largest radius
  {et.radius.max():.3g}; the machine lies inside {int(np.sum(et_err <= et.radius))} of the {et.nw} discs (a
  statistical radius, not a hard bound). The criterion on it is in the table above.
- **Identified FIR** (`structure = "{m.structure}"`, {m.n} taps, least squares on the whole record from rest):
  largest error of its response against the machine on 1024 frequencies {id_err.max():.3g}
  ({id_err.max() / peak:.3g} of the peak |G| = {peak:.4g}); the tail of the loop's impulse response beyond the taps and the noise
  make it. An ARX model of the loop is not used: its slowest poles lie at 0.994, and the equation error of ARX
  turns encoder noise into a large bias there.
""")
    return rep.write()
