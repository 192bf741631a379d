r"""Basis-function ILC on the two-mass servo: feedforward learned on one move, extrapolated to a new one.

Problem ``problems/basis_functions.toml``; report ``basis_functions``. The PID loop tracks the reference
:math:`r`; the learned torque :math:`v` is added at the motor input, so a trial's output is
:math:`y = T r + S P v` and its error :math:`e = r - y`. Basis-function ILC
(:class:`~workbench.operators.basis.BasisFunctionILC`; Bolder and Oomen, 2015; van de Wijdeven and
Bosgra, 2010) learns :math:`v = \Psi(r)\theta` with the velocity, acceleration, jerk and snap of
:math:`r`; NOILC (:class:`~workbench.NormOptimal`; Amann, Owens and Rogers, 1996) learns every sample of
:math:`v`. Both are designed on the nominal model and run on the true machine (the load 50 % heavier).
After the trials on the first move the task changes: the basis law starts the new move from
:math:`\Psi(r_{\mathrm{new}})\theta`, NOILC from its last input, learned for the old move.

The exact inverse of the two-mass mechanics (the header of ``problems/two_mass_servo.toml``), with
:math:`\delta = \theta_m - \theta_l` from the load equation, :math:`(k + cD)\delta = (J_l D^2 + b_l D)\theta_l`,
is :math:`\tau = [(J_m + J_l) D^2 + (b_m + b_l) D]\theta_l + (J_m D^2 + b_m D)(J_l D^2 + b_l D)(k + cD)^{-1}
\theta_l`; its series in :math:`D` (:func:`feedforward_gains`) gives the physical feedforward gains.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..exceptions import ProblemError
from ..problems import Problem, as_problem

__all__ = ["PROBLEM", "REPORT", "LoopTrial", "build_report", "check", "feedforward_gains", "septic", "study"]

PROBLEM = "basis_functions"
REPORT = "basis_functions"


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="basis_functions")


def septic(t: np.ndarray, amplitude: float, t_start: float, t_move: float) -> np.ndarray:
    r"""The rest-to-rest move :math:`a(35 s^4 - 84 s^5 + 70 s^6 - 20 s^7)`, :math:`s = (t - t_0)/t_m` clipped to
    ``[0, 1]``: zero velocity, acceleration and jerk at both ends."""
    s = np.clip((np.asarray(t, dtype=float) - t_start) / t_move, 0.0, 1.0)
    return amplitude * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7)


def feedforward_gains(Jm: float, Jl: float, k: float, c: float, bm: float, bl: float) -> dict[str, float]:
    r"""The physical feedforward gains of the two-mass servo (torque per derivative of the load angle):
    the series of its exact inverse (module docstring) to :math:`D^4`,

    .. math::
        \tau \approx (b_m + b_l) D + \big(J_m + J_l + \tfrac{b_m b_l}{k}\big) D^2
        + \big(\tfrac{J_m b_l + b_m J_l}{k} - \tfrac{c\, b_m b_l}{k^2}\big) D^3
        + \big(\tfrac{J_m J_l}{k} - \tfrac{c (J_m b_l + b_m J_l)}{k^2} + \tfrac{c^2 b_m b_l}{k^3}\big) D^4,

    exact to that order: :math:`(J_m J_l D^4 + (J_m b_l + b_m J_l) D^3 + b_m b_l D^2)\,k^{-1}(1 - \tfrac{c}{k} D +
    \tfrac{c^2}{k^2} D^2 - \dots)` plus the rigid-body terms.
    """
    return {"velocity": bm + bl, "acceleration": Jm + Jl + bm * bl / k,
            "jerk": (Jm * bl + bm * Jl) / k - c * bm * bl / k**2,
            "snap": Jm * Jl / k - c * (Jm * bl + bm * Jl) / k**2 + c**2 * bm * bl / k**3}


@dataclass(frozen=True, eq=False)
class LoopTrial:
    r"""A trial of the loop that tracks ``reference`` while the learned input ``v`` is added at the plant input:
    :math:`y = y_{\mathrm{fb}} + G v` with :math:`y_{\mathrm{fb}} = T r` the loop's own response (the trial protocol of
    :func:`workbench.run_trials`; ``lifted`` is the loop learning at the input, ``feedback`` the loop learning at
    the reference, run once with ``reference``)."""

    lifted: wb.LiftedSystem
    feedback: np.ndarray
    name: str = ""

    @classmethod
    def loops(cls, plant: wb.Plant, controller: wb.Plant, T: float, N: int, references: dict[Any, np.ndarray],
              name: str) -> dict[Any, LoopTrial]:
        """One trial per reference of the loop of ``plant`` and ``controller`` sampled at ``T`` (one lifted loop
        learning at the input, shared)."""
        at_input = wb.lift(wb.ClosedLoop(plant, controller, learn_at="input", dt=T, name=name), N)
        at_ref = wb.lift(wb.ClosedLoop(plant, controller, learn_at="reference", dt=T, name=name), N)
        return {key: cls(at_input, np.asarray(at_ref.response(ref), dtype=float), f"{name}, reference {key}")
                for key, ref in references.items()}

    N = property(lambda self: self.lifted.N)
    nu = property(lambda self: self.lifted.nu)
    ny = property(lambda self: self.lifted.ny)
    r = property(lambda self: self.lifted.r)
    dt = property(lambda self: self.lifted.dt)
    t_output = property(lambda self: self.lifted.t_output)
    x0 = property(lambda self: self.lifted.x0)
    plant = property(lambda self: self.lifted.plant)

    def response(self, u: Any, w: Any = None) -> np.ndarray:
        """:math:`y_{fb} + G u` (+ the state disturbance's response)."""
        return self.feedback + self.lifted.response(u, w)


def _setup(prob: Problem) -> dict[str, Any]:
    T = float(prob.periods[0])
    N = prob.trial_length(T)
    K = prob.controller()
    model, true = prob.plant(name="model"), prob.plant("true_plant", "true machine")
    t = (np.arange(N) + 1) * T  # output grid; the relative degree is checked below
    r1 = prob.reference_signal(t, 1)
    nr = {k: float(prob.get(f"new_reference.{k}")) for k in ("amplitude", "t_start", "t_move")}
    r2 = septic(t, **nr)[:, None]
    trials = {(w, i): tr for w, p in (("model", model), ("true", true))
              for i, tr in LoopTrial.loops(p, K, T, N, {1: r1, 2: r2}, w).items()}
    bad = sorted({tr.r for tr in trials.values()} - {1})
    if bad:
        raise ProblemError(f"basis_functions: the loop must have relative degree 1 (its output grid is (i + 1) T);"
                           f" the problem's loops have {bad}")
    two = {k: float(prob.get(f"two_mass.{k}")) for k in ("Jm", "Jl", "Jl_true", "k", "c", "bm", "bl")}
    args = {k: two[k] for k in ("Jm", "k", "c", "bm", "bl")}
    return {"T": T, "N": N, "r1": r1, "r2": r2, "trials": trials, "new_reference": nr,
            "gains_model": feedforward_gains(Jl=two["Jl"], **args), "gains_true": feedforward_gains(Jl=two["Jl_true"], **args),
            "kp": float(prob.get("controller.kp")), "kd": float(prob.get("controller.kd"))}


def _laws(prob: Problem, setup: dict[str, Any]) -> dict[str, wb.LearningOperator]:
    names = list(prob.get("basis.names"))
    model1 = setup["trials"][("model", 1)].lifted
    probe = wb.BasisFunctionILC(bases=names, rule="inverse").design(model1, setup["r1"])
    GPsi = probe.lifted_basis_
    R = float(prob.get("basis.R_relative")) * np.sum(GPsi**2, axis=0)  # scale-free damping of each coefficient
    return {"basis ILC (inverse)": probe,
            "basis ILC (norm-optimal)": wb.BasisFunctionILC(bases=names, rule="norm_optimal", R=R),
            "NOILC": wb.NormOptimal(Q=float(prob.get("noilc.Q")), R=float(prob.get("noilc.R")))}


def study(problem: Problem | str | Path | None = None) -> dict[str, Any]:
    """Learn on the first move, switch to the new one. Returns ``setup`` and per law ``h1``, ``h2`` (the
    :class:`~workbench.History` on the true machine on each reference), ``theta1``, ``theta2`` (basis laws),
    ``parameter_radius`` (basis laws: :math:`\\rho(I - \\gamma M G_{true} \\Psi)` of the parameter iteration)."""
    prob = _problem(problem)
    s = _setup(prob)
    n1, n2 = int(prob.get("trial.n_trials")), int(prob.get("new_reference.n_trials"))
    m1, t1, t2 = s["trials"][("model", 1)], s["trials"][("true", 1)], s["trials"][("true", 2)]
    runs: dict[str, dict[str, Any]] = {}
    for name, op in _laws(prob, s).items():
        basis = isinstance(op, wb.BasisFunctionILC)
        op.design(m1.lifted, s["r1"] if basis else None)
        h1 = wb.run_trials(t1, op, s["r1"], n_trials=n1)
        run: dict[str, Any] = {"h1": h1}
        if basis:
            run["theta1"] = op.theta_.copy()
            run["parameter_radius"] = parameter_radius(op, t1.lifted)
            op.retarget(s["r2"])
            u0 = op.feedforward()
        else:
            u0 = op.update(h1.u[-1], h1.e_measured[-1])  # the next input NOILC learned, for the old move
        run["h2"] = wb.run_trials(t2, op, s["r2"], n_trials=n2, u0=u0)
        if basis:
            run["theta2"] = op.theta_.copy()
        runs[name] = run
    # no learning at all: the loop's own error on each move (the feedforward-free baseline)
    s["feedback_l2"] = [float(np.linalg.norm(s[f"r{i}"] - s["trials"][("true", i)].feedback)) for i in (1, 2)]
    return {"setup": s, "runs": runs}


def parameter_radius(op: wb.BasisFunctionILC, plant: wb.LiftedSystem) -> float:
    r"""Spectral radius of the parameter iteration :math:`\theta_{k+1} = (I - \gamma M G \Psi)\theta_k + \gamma M e_{fb}`
    on the lifted ``plant`` (van de Wijdeven and Bosgra, 2010: the coefficients converge iff it is below 1)."""
    GPsi = np.column_stack([plant.apply(op.basis_[:, j])[:, 0] for j in range(op.basis_.shape[1])])
    A = np.eye(GPsi.shape[1]) - float(op.gain) * op.parameter_map_ @ GPsi
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check basis_functions``: per basis law, the spectral radius of its parameter iteration on the true
    machine (designed on the model), with the verdict (``workbench.verdict``). Rows: ``design, T, spectral_radius,
    converges, verdict``."""
    prob = _problem(problem)
    s = _setup(prob)
    rows = []
    for name, op in _laws(prob, s).items():
        if not isinstance(op, wb.BasisFunctionILC):
            continue
        op.design(s["trials"][("model", 1)].lifted, s["r1"])
        rho = parameter_radius(op, s["trials"][("true", 1)].lifted)
        v = wb.verdict.asymptotic_verdict(spectral_radius=rho)
        rows.append({"design": f"{name}: parameter iteration on the true machine", "T": s["T"], "spectral_radius": rho,
                     "converges": v.converges, "verdict": v.state})
    return rows


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``basis_functions`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``setup`` and ``runs``. Our own warnings are errors here."""
    from .. import plots
    from ..reporting import OUT_DIR, Report, markdown_table

    prob = _problem(problem)
    with warnings.catch_warnings():
        warnings.simplefilter("error", wb.WorkbenchWarning)
        res = study(prob)
    s, runs = res["setup"], res["runs"]
    rep = Report(REPORT, title="Basis-function ILC: a feedforward that extrapolates to a new move",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    n1, n2 = runs["NOILC"]["h1"].n_trials, runs["NOILC"]["h2"].n_trials
    fb1, fb2 = s["feedback_l2"]
    names = list(prob.get("basis.names"))
    nr = s["new_reference"]
    rep.section("What this report shows", f"""
The two-mass servo of `problems/two_mass_servo.toml` in its PID loop, at T = {s['T'] * 1e3:g} ms, N = {s['N']}
samples per trial. The loop tracks the reference; the learned torque `v` is added at the motor input
(assumption: learning in parallel with the feedback, as in Bolder and Oomen's experiments), so the
error is `r - y` with `y = T r + S P v`. Every law is designed on the nominal model (load
{prob.get('two_mass.Jl'):g} kg m^2) and runs on the true machine (load {prob.get('two_mass.Jl_true'):g} kg m^2).

* Basis-function ILC: `v = Psi(r) theta`, the columns of `Psi` the {', '.join(names)} of `r` (second-order
  central differences of the sampled reference, one-sided at the ends), `theta` learned by the inverse
  step `(G Psi)^+ e` or the norm-optimal step with `R = {prob.get('basis.R_relative'):g} diag((G Psi)^T G Psi)`.
* NOILC: every sample of `v` free, `Q = {prob.get('noilc.Q'):g}`, `R = {prob.get('noilc.R'):g}`.

After {n1} trials on the first move (out by 1 rad and back in 1 s) the task changes to a septic move of
{nr['amplitude']:g} rad in {nr['t_move']:g} s from t = {nr['t_start']:g} s. The basis laws start it from
`Psi(r_new) theta` (`retarget`); NOILC from its last input, learned for the old move. Without any
feedforward the loop's error is ||e||_2 = {fb1:.4g} on the first move and {fb2:.4g} on the new one.
""")
    rows = []
    for name, run in runs.items():
        h1, h2 = run["h1"], run["h2"]
        rows.append([name, h1.l2_error[0], h1.l2_error[-1], h1.sup_error[-1], h2.l2_error[0], h2.sup_error[0],
                     h2.l2_error[0] / fb2, h2.l2_error[-1]])
    b_new = runs["basis ILC (inverse)"]["h2"].l2_error[0] / fb2
    n_new = runs["NOILC"]["h2"].l2_error[0] / fb2
    no_end, b_end = runs["NOILC"]["h1"].l2_error[-1], runs["basis ILC (inverse)"]["h1"].l2_error[-1]
    carry = ("the coefficients carry over" if b_new < min(n_new, 1.0) else
             "the coefficients do not carry over better than " + ("NOILC's input" if b_new >= n_new else "no feedforward"))
    span = (f"{len(names)} coefficients cannot represent every sample" if no_end < b_end else
            f"{len(names)} coefficients do as well as one free input per sample here")
    rep.section("Errors on both moves (true machine)", markdown_table(
        ["law", "||e_1|| move 1", f"||e_{n1}|| move 1", f"sup|e_{n1}| move 1", "||e_1|| new move",
         "sup|e_1| new move", "||e_1|| new / no feedforward", f"||e_{n2}|| new move"], rows) + f"""

On the new move the first trial of the basis law (inverse step) has
{b_new * 100:.3g} % of the feedforward-free error: {carry}. NOILC's first trial has
{n_new * 100:.3g} % of it: the input it learned belongs to the old move{' and is worse than none' if n_new > 1 else ''};
it needs its trials again. On the move it was trained on, NOILC ends at ||e|| = {no_end:.3g}
against {b_end:.3g}: {span}.
""")
    gm, gt = s["gains_model"], s["gains_true"]
    th = runs["basis ILC (inverse)"]["theta1"]
    th_no = runs["basis ILC (norm-optimal)"]["theta1"]
    rows = [[b, gm[b], gt[b], th[j], th_no[j], th[j] / gt[b]] for j, b in enumerate(names) if b in gt]
    shift = s["kp"] * s["T"] / 2
    ia = names.index("acceleration")
    rho = {n: r["parameter_radius"] for n, r in runs.items() if "parameter_radius" in r}
    verdicts = {n: wb.verdict.asymptotic_verdict(spectral_radius=v).state for n, v in rho.items()}
    loose = ", ".join(b for j, b in enumerate(names) if b in gt and abs(th[j] / gt[b] - 1) > 0.1) or "none"
    rep.section("Learned coefficients against the physical gains", markdown_table(
        ["basis", "model's gain", "true machine's gain", "learned (inverse)", "learned (norm-optimal)",
         "learned / true"], rows, fmt=".4g") + f"""

The physical gains are the series of the mechanics' exact inverse (`feedforward_gains`, in the problem
file's header). The acceleration coefficient is learned at {th[ia] / gt['acceleration'] * 100:.4g} % of the true
machine's inertia term (the model's is {gm['acceleration'] / gt['acceleration'] * 100:.4g} %): the trials measure the heavier
load. The velocity coefficient is {th[names.index('velocity')]:.4g} against the friction {gt['velocity']:.4g}: the loop
sees the sampled reference half a sample early (the lifted pairing), which the feedback's `kp` turns into
`-kp T/2 = {-shift:.3g}` N m s/rad of velocity feedforward (expected {gt['velocity'] - shift:.4g}). A coefficient
that changes the error little is fitted rather than measured: here {loose} (more than 10 % from the physical
gain). The parameter iteration `I - M G Psi` on the true machine has spectral radius
{'; '.join(f'{rho[n]:.3g} for {n}: {verdicts[n]}' for n in rho)} (`workbench check basis_functions`).
""")
    rep.figure("errors_move1", plots.error_norms({n: r["h1"] for n, r in runs.items()}, title="First move (trained)"),
               "Error 2-norm per trial on the first move, true machine.")
    rep.figure("errors_new_move", plots.error_norms({n: r["h2"] for n, r in runs.items()}, title="New move"),
               "Error 2-norm per trial after the switch to the new move: trial 1 is the extrapolation.")
    rep.figure("tracking_basis_new", plots.tracking(runs["basis ILC (inverse)"]["h2"], trial=[1],
                                                    title="Basis ILC, first trial on the new move"),
               "Output and error of the first trial on the new move, basis ILC (inverse step).")
    rep.figure("tracking_noilc_new", plots.tracking(runs["NOILC"]["h2"], trial=[1, n2],
                                                    title="NOILC, first and last trial on the new move"),
               "NOILC on the new move: its first trial uses the input learned for the old move.")
    rep.numbers["setup"] = {"T": s["T"], "N": s["N"], "feedback_l2": s["feedback_l2"], "gains_model": gm, "gains_true": gt,
                            "new_reference": nr, "bases": names}
    rep.numbers["runs"] = {n: {"l2_move1": r["h1"].l2_error, "sup_move1": r["h1"].sup_error, "l2_new": r["h2"].l2_error,
                               "sup_new": r["h2"].sup_error, **({"theta1": r["theta1"], "theta2": r["theta2"],
                                                                 "parameter_radius": r["parameter_radius"]}
                                                                if "theta1" in r else {})} for n, r in runs.items()}
    return rep.write()
