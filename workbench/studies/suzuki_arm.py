r"""Suzuki et al., section 5 (Fig. 6): the per-joint learning designs verified on the nonlinear arm.

Problem ``problems/suzuki_arm.toml``; report ``suzuki_arm``. The arm of Tables 1 and 2
(:class:`workbench.simulation.TwoLinkArm`) runs each joint in Fig. 3's servo with Suzuki's gain rule
(:func:`workbench.servo.suzuki_gains`) and traces a circle; per joint, position learning (eq. (21)),
position + velocity learning (the Bezout operator whose ``a(z)`` minimises the criterion over the arm
linearised along the circle, coupling included), NOILC on the linearised joints and Gauss-Newton NOILC
on the arm linearised along each trial.

Conventions: trials are numbered from 1 (trial 1 is the servo alone, ``U = Kp q_d + Kv w_d``); "the
error" of link ``j`` is :math:`q_{d,j}(t_i) - q_j(t_i)` at the samples :math:`t_i = iT,\ i = 1..N`;
its integral is the rectangle rule :math:`T \sum_{i=1}^{N} |q_{d,j}(t_i) - q_j(t_i)|` (rad s); the
desired velocity is the backward difference of the desired angles (section 5.2).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import workbench as wb

from ..problems import Problem, as_problem, load_problem
from ..servo import DCMotorJoint, design_model, servo, suzuki_gains
from .suzuki_joint import position_operator

__all__ = [
    "PROBLEM", "REPORT", "ArmStudy", "JointDesigns", "build_arm", "build_report", "check", "figure_fig6",
    "figure_joint_errors", "figure_paths", "joint_designs", "learning_runs", "task_of",
]

PROBLEM = "suzuki_arm"
REPORT = "suzuki_arm"
_OPERATORS = ("position", "position_velocity", "noilc", "gauss_newton")


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="suzuki_arm")


def build_arm(prob: Problem):
    """The arm of Tables 1 and 2 from the problem's ``[links]``, ``[motor1]``, ``[motor2]``."""
    from ..simulation.arm import ArmParameters, Link, TwoLinkArm

    links = tuple(Link(mass=prob.get("links.mass")[j], inertia=prob.get("links.inertia")[j],
                       length=prob.get("links.length")[j], cog=prob.get("links.cog")[j]) for j in range(2))
    params = ArmParameters(links=links, gravity=float(prob.get("links.gravity")))
    return TwoLinkArm(params, tuple(DCMotorJoint(**prob.get(f"motor{j + 1}")) for j in range(2)))


def task_of(prob: Problem, arm, T: float):
    """The circle task of ``[trajectory]`` at period ``T`` (:func:`workbench.simulation.circle_task`)."""
    from ..simulation.arm_learning import circle_task

    tr = prob.get("trajectory")
    return circle_task(arm, tr["center"], tr["radius"], tr["duration"], T, elbow=tr["elbow"], velocity=tr["velocity"])


@dataclass(frozen=True, eq=False)
class JointDesigns:
    """Per joint at one period: the gains ``Kp, Kv`` ``(2,)``, the design models ``models`` (G' of each joint)
    and ``linearised[j][c]``, joint ``j``'s servo linearised (coupled) at configuration ``c``. Unpacks as
    ``Kp, Kv, models, linearised`` (the former tuple)."""

    Kp: np.ndarray
    Kv: np.ndarray
    models: list[wb.Plant]
    linearised: list[list[wb.Plant]]

    def __iter__(self):
        return iter((self.Kp, self.Kv, self.models, self.linearised))


def joint_designs(prob: Problem, arm, T: float, configs: np.ndarray) -> JointDesigns:
    """Per joint: the gain rule's ``Kp, Kv`` (:func:`workbench.servo.suzuki_gains` with ``[servo] wn, zeta``),
    the design model G' (no inductance, ``J = Jm``) and the arm linearised at ``configs`` (coupling included:
    the locked-joint ``linearise`` misjudges the criteria)."""
    wn, zeta = float(prob.get("servo.wn")), float(prob.get("servo.zeta"))
    Kp, Kv, Gm = [], [], []
    for j in range(2):
        motor = DCMotorJoint(**prob.get(f"motor{j + 1}"))
        kp, kv = suzuki_gains(motor, T, wn, zeta)
        Kp.append(kp)
        Kv.append(kv)
        Gm.append(servo(design_model(motor).discretize(T), kp, kv).with_name(f"G' joint {j + 1}"))
    lin = [arm.linearise_coupled(q, T, np.array(Kp), np.array(Kv)) for q in configs]  # lin[c][j]
    return JointDesigns(np.array(Kp), np.array(Kv), Gm, [[lin[c][j] for c in range(len(configs))] for j in range(2)])


def _configs(prob: Problem, task) -> np.ndarray:
    return task.q_d[np.linspace(0, task.N, int(prob.get("learning.config_samples"))).astype(int)]


@dataclass(frozen=True, eq=False)
class ArmStudy:
    """The learning runs on the arm: ``runs`` (``numbers.json["runs"]``: per period and operator ``T, operator,
    link1_integral_error, link2_integral_error, sup_error, criterion, diverged_at, Kp, Kv``), ``timing``
    (rows ``T, operator, trials, wall time``), and for the figures ``paths[T] = (desired, first, last)``
    end-effector paths and ``errors[T] = (t, joint errors of the last trial)`` of position + velocity learning."""

    runs: list[dict]
    timing: list[list]
    paths: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]]
    errors: dict[float, tuple[np.ndarray, np.ndarray]]
    n_trials: int


def learning_runs(prob: Problem, fast: bool = False) -> ArmStudy:
    """Every design at every ``[learning] T`` on the arm (``fast``: the periods from 12 ms, 6 trials)."""
    from ..simulation.arm_learning import GaussNewtonILC, learn_on_arm

    arm = build_arm(prob)
    Ts = [float(t) for t in prob.get("learning.T")]
    n_trials = int(prob.get("learning.n_trials"))
    if fast:
        Ts, n_trials = [t for t in Ts if t >= 0.012], 6
    qv, r_rel = float(prob.get("learning.noilc_Q_velocity")), float(prob.get("learning.noilc_R_relative"))
    runs, timing, paths, errors = [], [], {}, {}
    for T in Ts:
        task = task_of(prob, arm, T)
        configs = _configs(prob, task)
        Kp, Kv, Gm, lin = joint_designs(prob, arm, T, configs)
        pos = [position_operator(Gm[j]) for j in range(2)]
        pv = [wb.operators.optimal_bezout_operator(Gm[j], evaluate_on=lin[j]).filter for j in range(2)]
        mid = len(configs) // 2
        noilc, Rs = [], []
        for j in range(2):
            P = lin[j][mid]
            Rs.append(r_rel * _hinf(P.output(0)) ** 2)
            noilc.append(wb.NormOptimal(Q=[1.0, qv], R=Rs[j]).design(wb.lift(P, task.N)))
        gauss_newton = GaussNewtonILC(arm, T, Kp, Kv, Q=(1.0, 1.0, qv, qv), R=np.array(Rs))
        crit = {
            "position": [max(wb.learning_criterion(p.output(0), pos[j]).value for p in lin[j]) for j in range(2)],
            "position_velocity": [max(wb.learning_criterion(p, pv[j]).value for p in lin[j]) for j in range(2)],
            "noilc": [None, None], "gauss_newton": [None, None],
        }
        laws = {"position": (pos, "position"), "position_velocity": (pv, "position_velocity"),
                "noilc": (noilc, "position_velocity"), "gauss_newton": (gauss_newton, "position_velocity")}
        for key in _OPERATORS:
            law, outputs = laws[key]
            t0 = time.perf_counter()
            hist = learn_on_arm(arm, task, Kp, Kv, law, outputs, n_trials,
                                divergence=float(prob.get("learning.divergence")), keep_paths=(0,))
            timing.append([f"{T * 1e3:g} ms", key, len(hist.link1_integral_error), time.perf_counter() - t0])
            runs.append({"T": T, "operator": key, "link1_integral_error": hist.link1_integral_error,
                         "link2_integral_error": hist.integral_error[:, 1], "sup_error": hist.sup_error,
                         "criterion": crit[key], "diverged_at": hist.diverged_at, "Kp": Kp, "Kv": Kv})
            if key == "position_velocity":
                paths[T] = (task.p_d, hist.paths[0], hist.paths[-1])
                errors[T] = (task.t[1:], hist.q_error_last)
    return ArmStudy(runs, timing, paths, errors, n_trials)


def _hinf(plant: wb.Plant) -> float:
    import control

    return float(control.linfnorm(plant.to_control())[0])


# ---------------------------------------------------------------------------- figures
_TITLES = {"position": "Fig. 6(a): learning with position",
           "position_velocity": "Fig. 6(b): learning with position and velocity",
           "noilc": "NOILC on the linearised joints, applied to the arm",
           "gauss_newton": "Nonlinear NOILC (Gauss-Newton on the arm linearised along each trial)"}


def figure_fig6(runs: list[dict], operator: str):
    """The link-1 error integral per trial of one ``operator`` at every period (Fig. 6 (a), (b), ...)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    for r in (r for r in runs if r["operator"] == operator):
        e = r["link1_integral_error"]
        label = f"T = {r['T'] * 1e3:g} ms" + (f" (criterion {max(r['criterion']):.3g})" if r["criterion"][0] is not None
                                              else "")
        ax.semilogy(np.arange(1, len(e) + 1), e, "o-", ms=3, label=label)
    ax.set(xlabel="trial", ylabel="integral of |position error| of link 1 (rad s)", title=_TITLES.get(operator, operator))
    ax.legend(fontsize=7)
    return fig


def figure_paths(paths: dict):
    """End-effector paths of the first and the last trial against the circle, one panel per period."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4 * len(paths), 4), layout="constrained")
    axs = np.atleast_1d(fig.subplots(1, len(paths), squeeze=False)[0])
    for ax, (T, (pd, first, last)) in zip(axs, paths.items(), strict=True):
        ax.plot(pd[:, 0], pd[:, 1], "k--", label="desired")
        ax.plot(first[:, 0], first[:, 1], label="trial 1")
        ax.plot(last[:, 0], last[:, 1], label="last trial")
        ax.set(title=f"T = {T * 1e3:g} ms", xlabel="x (m)", ylabel="y (m)", aspect="equal")
        ax.legend(fontsize=7)
    return fig


def figure_joint_errors(errors: dict):
    """Joint angle errors of the last trial (position + velocity learning), every period."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 5), layout="constrained")
    axs = fig.subplots(2, 1, sharex=True)
    for T, (t, e) in errors.items():
        for j in range(2):
            axs[j].plot(t, e[:, j] * 1e3, label=f"T = {T * 1e3:g} ms")
    for j in range(2):
        axs[j].set(ylabel=f"joint {j + 1} error (mrad)")
        axs[j].legend(fontsize=7)
    axs[1].set(xlabel="t (s)")
    axs[0].set(title="Joint angle errors of the last trial, position + velocity learning")
    return fig


# ---------------------------------------------------------------------------- check and report
def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check suzuki_arm``: the criteria of the per-joint designs on the arm linearised at the
    configurations along the circle (coupling included), worst over the configurations.
    Rows: ``design, T, criterion, converges``."""
    prob = _problem(problem)
    arm = build_arm(prob)
    rows = []
    for T in (float(t) for t in prob.get("learning.T")):
        task = task_of(prob, arm, T)
        _, _, Gm, lin = joint_designs(prob, arm, T, _configs(prob, task))
        for j in range(2):
            pos = max(wb.learning_criterion(p.output(0), position_operator(Gm[j])).value for p in lin[j])
            H = wb.operators.optimal_bezout_operator(Gm[j], evaluate_on=lin[j]).filter
            pv = max(wb.learning_criterion(p, H).value for p in lin[j])
            rows += [{"design": f"joint {j + 1}, position (eq. 21)", "T": T, "criterion": pos, "converges": pos < 1},
                     {"design": f"joint {j + 1}, position + velocity (Bezout)", "T": T, "criterion": pv,
                      "converges": pv < 1}]
    return rows


def _findings(study: ArmStudy, arm, prob: Problem) -> str:
    """The claims of section 5 against the runs, in words computed from the numbers."""
    from . import suzuki_joint

    runs = study.runs
    by = {(r["T"], r["operator"]): r for r in runs}
    Ts = sorted({r["T"] for r in runs})
    lines = []
    for T in Ts:
        r = by[(T, "position")]
        e = np.asarray(r["link1_integral_error"])
        k = int(np.argmin(e))
        state = (f"diverged: stopped at trial {r['diverged_at'] + 1} (an error above "
                 f"{float(prob.get('learning.divergence')):g}x its first trial, or a simulation that left the finite"
                 " numbers)" if r["diverged_at"] is not None else f"last trial {e[-1]:.3g} = {e[-1] / e[k]:.3g} x its minimum")
        trend = "then grows" if e[-1] > e[k] else "and stays there"
        lines.append(f"- Position learning, T = {T * 1e3:g} ms (criterion {max(r['criterion']):.3g}): link-1 error "
                     f"{e[0]:.3g} -> minimum {e[k]:.3g} at trial {k + 1}, {trend}; {state}.")
    floors = {T: float(np.asarray(by[(T, "position_velocity")]["link1_integral_error"])[-1]) for T in Ts}
    conv = [T for T in Ts if by[(T, "position_velocity")]["diverged_at"] is None]
    lines.append(f"- Position + velocity learning converges at {len(conv)} of {len(Ts)} periods, to a floor: "
                 + ", ".join(f"{v:.3g} at {T * 1e3:g} ms" for T, v in floors.items())
                 + (" (growing with T, as the paper says: the desired velocity is a difference of the desired"
                    " angles, so no input reproduces both exactly)" if all(np.diff(list(floors.values())) > 0)
                    else " (not monotone in T as the paper says: the floor depends on the Bezout design at each T"
                         " as much as on T; the largest is at "
                         f"{max(floors, key=floors.get) * 1e3:g} ms)") + ".")
    qv = float(prob.get("learning.noilc_Q_velocity"))
    for key, name in (("noilc", "NOILC on the linearised joints"), ("gauss_newton", "Gauss-Newton NOILC")):
        lines.append(f"- {name}: last-trial link-1 error "
                     + ", ".join(f"{np.asarray(by[(T, key)]['link1_integral_error'])[-1]:.3g} at {T * 1e3:g} ms"
                                 for T in Ts if (T, key) in by)
                     + f"; it weighs the velocity error by {qv:g}, so the inconsistent velocity reference costs little.")
    J1 = [arm.reflected_inertia(np.array([0.0, q2]))[0] / arm.motors[0].Jm for q2 in np.linspace(0, np.pi, 181)]
    single = {r["T"]: r["criterion"] for r in suzuki_joint.check() if r["design"].startswith("position,")}
    both = [T for T in Ts if T in single and single[T] < 1 and max(by[(T, "position")]["criterion"]) > 1]
    if both:
        sj = load_problem(suzuki_joint.PROBLEM)
        lines.append(
            f"- Why position learning fails here also at {', '.join(f'{T * 1e3:g}' for T in both)} ms, unlike the"
            f" single-joint study (criterion {', '.join(f'{single[T]:.2g}' for T in both)} with J ="
            f" {float(sj.get('motor.inertia_factor')):g} Jm): on the arm the reflected inertia of joint 1 ranges over"
            f" {min(J1):.2f}-{max(J1):.2f} Jm with the elbow angle and the joints are coupled (the off-diagonal"
            " inertia is of the size of M22); on the arm linearised at the configurations along the circle,"
            " coupling included, the worst criterion is above 1 ("
            + ", ".join(f"{max(by[(T, 'position')]['criterion']):.3g} at {T * 1e3:g} ms" for T in both)
            + f"). The divergence is slow (a growth factor just above 1 at high frequency), visible within"
              f" {study.n_trials} trials.")
    return "\n".join(lines)


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None,
                 fast: bool = False) -> Path:
    """Write the ``suzuki_arm`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``fast``: the periods from 12 ms and 6 trials (the tests). ``numbers.json`` keys: ``runs``; ``timings.json``: ``timing``."""
    from ..reporting import OUT_DIR, Report, markdown_table

    prob = _problem(problem)
    arm = build_arm(prob)
    rep = Report(REPORT, title="Suzuki et al.: learning on the nonlinear two-link arm",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    study = learning_runs(prob, fast=fast)
    for key, stem, caption in (
            ("position", "fig6a_position", "Fig. 6(a): integral of the link-1 position error, position learning"),
            ("position_velocity", "fig6b_position_velocity",
             "Fig. 6(b): the same with position + velocity learning (Bezout)"),
            ("noilc", "noilc", "NOILC designed on the linearised joints, run on the nonlinear arm"),
            ("gauss_newton", "gauss_newton",
             "Nonlinear NOILC: the arm linearised along each trial (casadi Jacobians)")):
        rep.figure(stem, figure_fig6(study.runs, key), caption)
    rep.figure("paths", figure_paths(study.paths), "End-effector paths, position + velocity learning: first and last trial")
    rep.figure("joint_errors", figure_joint_errors(study.errors),
               "Joint angle errors of the last trial (position + velocity learning)")
    rep.numbers["runs"] = study.runs
    rep.timings["timing"] = study.timing  # wall times differ between builds: timings.json, not numbers.json
    tr = prob.get("trajectory")
    wn, zeta = float(prob.get("servo.wn")), float(prob.get("servo.zeta"))
    qv, r_rel = float(prob.get("learning.noilc_Q_velocity")), float(prob.get("learning.noilc_R_relative"))
    n_cfg = int(prob.get("learning.config_samples"))
    m1, m2 = (DCMotorJoint(**prob.get(f"motor{j}")) for j in (1, 2))
    rep.section(
        "Arm, servo and assumptions",
        f"""
Planar two-link arm of Table 1 (gravity {prob.get('links.gravity'):g}: a horizontal plane, assumed), each
joint driven through its gear by the DC motor of Table 2 with armature inductance (link 1's `Jm =
{m1.Jm:.3g}`; link 2's `{m2.Jm:.3g}` assumed, the printed exponent being lost as for link 1). Full rigid-body
dynamics (inertia matrix, Coriolis and centrifugal terms) in casadi, one integrator per period, a
whole trial as one mapped call. Per joint the sampled servo of Fig. 3 with `Kp, Kv` from the rule of
`problems/suzuki_joint.toml` (`workbench.servo.suzuki_gains`: design model without inductance, `J = Jm`,
poles of `s^2 + {2 * zeta * wn:g} s + {wn ** 2:g}`).
Task (assumed): the circle of centre {tr['center']} m, radius {tr['radius']} m, once in {tr['duration']:g} s,
rest to rest (a quintic in the angle along the circle), elbow {tr['elbow']}; desired velocities by the
backward difference of the desired angles (the paper's section 5.2). {study.n_trials} trials.

Conventions: trials are numbered from 1 (trial 1 is the servo alone, `U = Kp q_d + Kv w_d`); the error of
link j is `q_d,j(t_i) - q_j(t_i)` at the samples `t_i = i T`, `i = 1..N`; its integral ("IAE") is the rectangle
rule `T sum_i |q_d,j(t_i) - q_j(t_i)|` (rad s). A run stops when the IAE exceeds
{float(prob.get('learning.divergence')):g} times the first trial's.

Designs per joint: `position` is eq. (21), the inverse of the design model's position channel;
`position_velocity` is the Bezout operator `(h1, h2)` whose `a(z)` minimises the criterion over the
arm linearised (coupling included, casadi Jacobians of the servo step) at {n_cfg} configurations along
the circle; `noilc` is `NormOptimal(Q = (1, {qv:g}), R = {r_rel:g} ||G1||_inf^2)` on the joint linearised at the
middle configuration. The criterion column is `sup |1 - H G|` (exact), the worst over the configurations,
joint 1 / joint 2.
""",
    )
    crit_rows = []
    for r in study.runs:
        e = np.asarray(r["link1_integral_error"])
        c = r["criterion"]
        crit_rows.append([f"{r['T'] * 1e3:g} ms", r["operator"], "-" if c[0] is None else f"{c[0]:.4g} / {c[1]:.4g}",
                          e[0], e[-1], np.min(e), "-" if r["diverged_at"] is None else f"trial {r['diverged_at'] + 1}"])
    rep.section(
        "Fig. 6 on the simulated arm",
        markdown_table(["T", "operator", "criterion (j1 / j2)", "IAE link 1, trial 1", "last trial", "best",
                        "diverged"], crit_rows)
        + """

The paper: position learning diverges at small T, position + velocity learning converges at every T
to a floor that grows with T. The next section compares, from these numbers.
""",
    )
    rep.section("What the simulation shows", _findings(study, arm, prob))
    rep.section("Timing", "The wall time of every run (period, operator, trials, seconds) is in `timings.json`, beside"
                " `numbers.json`, so that two builds give the same report.\n\n`benchmarks/arm.py` times the"
                " integrator alone (steps per second, build vs integrate).")
    return rep.write()
