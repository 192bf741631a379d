"""Design report: Suzuki et al., section 5 (Fig. 6): the learning designs verified on the nonlinear arm.

Writes ``reports/out/suzuki_arm/``. ``python -m reports.suzuki_arm``. A fast variant
(``main(fast=True)``: fewer trials, the 12 and 30 ms periods) serves the tests.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import workbench as wb  # noqa: E402
from reports.suzuki_stability import position_operator  # noqa: E402
from workbench.operators.bezout import optimal_bezout_operator  # noqa: E402
from workbench.problems import load_problem  # noqa: E402
from workbench.reporting import OUT_DIR, Report, markdown_table  # noqa: E402
from workbench.servo import DCMotorJoint, gains_from_continuous_poles, servo  # noqa: E402
from workbench.simulation.arm import ArmParameters, Link, TwoLinkArm  # noqa: E402
from workbench.simulation.arm_learning import GaussNewtonILC, circle_task, learn_on_arm  # noqa: E402

PROBLEM = "suzuki_arm"


def build_arm(prob) -> TwoLinkArm:
    """The arm of Tables 1 and 2 from the problem file."""
    links = tuple(Link(mass=prob.get("links.mass")[j], inertia=prob.get("links.inertia")[j],
                       length=prob.get("links.length")[j], cog=prob.get("links.cog")[j]) for j in range(2))
    params = ArmParameters(links=links, gravity=float(prob.get("links.gravity")))
    motors = tuple(DCMotorJoint(**prob.get(f"motor{j + 1}")) for j in range(2))
    return TwoLinkArm(params, motors)


def joint_designs(prob, arm: TwoLinkArm, T: float, configs: np.ndarray):
    """Per joint: gains, design model G' (no inductance, J = Jm) and the arm linearised at ``configs``."""
    wn, zeta = prob.get("servo.wn"), prob.get("servo.zeta")
    s = np.roots([1.0, 2 * zeta * wn, wn**2])
    Kp, Kv, Gm = [], [], []
    for j in range(2):
        model_c = DCMotorJoint(**prob.get(f"motor{j + 1}")).with_(inertia_factor=1.0).plant(inductance=False)
        kp, kv = gains_from_continuous_poles(model_c, T, s)
        Kp.append(kp)
        Kv.append(kv)
        Gm.append(servo(model_c.discretize(T), kp, kv).with_name(f"G' joint {j + 1}"))
    # the arm linearised at rest at each configuration, coupling included (the locked-joint
    # `linearise` misjudges the criteria: 0.71 against 1.34 for joint 2 at 12 ms)
    lin = [arm.linearise_coupled(q, T, np.array(Kp), np.array(Kv)) for q in configs]  # lin[c][j]
    return np.array(Kp), np.array(Kv), Gm, [[lin[c][j] for c in range(len(configs))] for j in range(2)]


def _findings(runs: list[dict], arm: TwoLinkArm) -> str:
    """The claims of section 5 against the runs, in words computed from the numbers."""
    by = {(r["T"], r["operator"]): r for r in runs}
    Ts = sorted({r["T"] for r in runs})
    lines = []
    for T in Ts:
        r = by[(T, "position")]
        e = np.asarray(r["link1_integral_error"])
        k = int(np.argmin(e))
        state = (f"diverged: stopped at trial {r['diverged_at'] + 1} (an error above 1000x its first trial, or a"
                 " simulation that left the finite numbers)"
                 if r["diverged_at"] is not None else f"last trial {e[-1]:.3g} = {e[-1] / e[k]:.3g} x its minimum")
        lines.append(f"- Position learning, T = {T * 1e3:g} ms (criterion {max(r['criterion']):.3g}): link-1 error "
                     f"{e[0]:.3g} -> minimum {e[k]:.3g} at trial {k + 1}, then grows; {state}.")
    floors = {T: float(np.asarray(by[(T, "position_velocity")]["link1_integral_error"])[-1]) for T in Ts}
    lines.append("- Position + velocity learning converges at every T, to a floor: "
                 + ", ".join(f"{v:.3g} at {T * 1e3:g} ms" for T, v in floors.items())
                 + (" (growing with T, as the paper says: the desired velocity is a difference of the desired"
                    " angles, so no input reproduces both exactly)" if all(np.diff(list(floors.values())) > 0)
                    else " (not monotone in T as the paper says: the floor depends on the Bezout design at each T"
                         " as much as on T; the largest is at the largest T)") + ".")
    for key, name in (("noilc", "NOILC on the linearised joints"), ("gauss_newton", "Gauss-Newton NOILC")):
        lines.append(f"- {name}: last-trial link-1 error "
                     + ", ".join(f"{np.asarray(by[(T, key)]['link1_integral_error'])[-1]:.3g} at {T * 1e3:g} ms"
                                 for T in Ts if (T, key) in by)
                     + "; it weighs the velocity error by 1e-4, so the inconsistent velocity reference costs little.")
    J1 = [arm.reflected_inertia(np.array([0.0, q2]))[0] / arm.motors[0].Jm for q2 in np.linspace(0, np.pi, 181)]
    lines.append(
        f"- Why position learning fails here also at 12 and 30 ms, unlike the single-joint study (criterion 0.99 and"
        f" 0.88 with J = 3 Jm): on the arm the reflected inertia of joint 1 ranges over {min(J1):.2f}-{max(J1):.2f} Jm"
        " with the elbow angle and the joints are coupled (the off-diagonal inertia is of the size of M22); on the"
        " arm linearised at the configurations along the circle, coupling included, the worst criterion is above 1."
        " The divergence is slow (a growth factor just above 1 at high frequency), visible within 30 trials."
    )
    return "\n".join(lines)


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM, fast: bool = False) -> Path:
    """Build the report into ``out_root``."""
    prob = load_problem(problem)
    arm = build_arm(prob)
    rep = Report("suzuki_arm", title="Suzuki et al.: learning on the nonlinear two-link arm", out_root=out_root)
    Ts = [float(t) for t in prob.get("learning.T")]
    n_trials = int(prob.get("learning.n_trials"))
    if fast:
        Ts, n_trials = [t for t in Ts if t >= 0.012], 6
    tr = prob.get("trajectory")
    n_cfg = int(prob.get("learning.config_samples"))
    runs, crit_rows, paths, errors = [], [], {}, {}
    fig_a, ax_a = plt.subplots(figsize=(7, 4), layout="constrained")
    fig_b, ax_b = plt.subplots(figsize=(7, 4), layout="constrained")
    fig_c, ax_c = plt.subplots(figsize=(7, 4), layout="constrained")
    fig_d, ax_d = plt.subplots(figsize=(7, 4), layout="constrained")
    axes = {"position": ax_a, "position_velocity": ax_b, "noilc": ax_c, "gauss_newton": ax_d}
    timing = []
    for T in Ts:
        task = circle_task(arm, tr["center"], tr["radius"], tr["duration"], T, elbow=tr["elbow"],
                           velocity=tr["velocity"])
        configs = task.q_d[np.linspace(0, task.N, n_cfg).astype(int)]
        Kp, Kv, Gm, lin = joint_designs(prob, arm, T, configs)
        pos = [position_operator(Gm[j]) for j in range(2)]
        pv = [optimal_bezout_operator(Gm[j], evaluate_on=lin[j]).filter for j in range(2)]
        mid = n_cfg // 2
        noilc, Rs = [], []
        for j in range(2):
            P = lin[j][mid]
            Rs.append(1e-4 * float(control.linfnorm(P.output(0).to_control())[0]) ** 2)
            noilc.append(wb.NormOptimal(Q=[1.0, 1e-4], R=Rs[j]).design(wb.lift(P, task.N)))
        gauss_newton = GaussNewtonILC(arm, T, Kp, Kv, Q=(1.0, 1.0, 1e-4, 1e-4), R=np.array(Rs))
        crit = {
            "position": [max(wb.learning_criterion(p.output(0), pos[j]).value for p in lin[j]) for j in range(2)],
            "position_velocity": [max(wb.learning_criterion(p, pv[j]).value for p in lin[j]) for j in range(2)],
            "noilc": [None, None],
            "gauss_newton": [None, None],
        }
        for key, laws, outputs in (("position", pos, "position"), ("position_velocity", pv, "position_velocity"),
                                   ("noilc", noilc, "position_velocity"),
                                   ("gauss_newton", gauss_newton, "position_velocity")):
            t0 = time.perf_counter()
            hist = learn_on_arm(arm, task, Kp, Kv, laws, outputs, n_trials,
                                divergence=float(prob.get("learning.divergence")), keep_paths=(0,))
            timing.append([f"{T * 1e3:g} ms", key, len(hist.link1_integral_error), time.perf_counter() - t0])
            runs.append({"T": T, "operator": key, "link1_integral_error": hist.link1_integral_error,
                         "link2_integral_error": hist.integral_error[:, 1], "sup_error": hist.sup_error,
                         "criterion": crit[key], "diverged_at": hist.diverged_at, "Kp": Kp, "Kv": Kv})
            label = f"T = {T * 1e3:g} ms" + (f" (criterion {max(crit[key]):.3g})" if crit[key][0] is not None else "")
            axes[key].semilogy(np.arange(1, len(hist.link1_integral_error) + 1), hist.link1_integral_error, "o-",
                               ms=3, label=label)
            if key == "position_velocity":
                paths[T] = (task.p_d, hist.paths[0], hist.paths[-1])
                errors[T] = (task.t[1:], hist.q_error_last)
            crit_rows.append([f"{T * 1e3:g} ms", key,
                              "-" if crit[key][0] is None else f"{crit[key][0]:.4g} / {crit[key][1]:.4g}",
                              hist.link1_integral_error[0], hist.link1_integral_error[-1],
                              np.min(hist.link1_integral_error),
                              "-" if hist.diverged_at is None else f"trial {hist.diverged_at + 1}"])
    for _key, ax, ttl in (("position", ax_a, "Fig. 6(a): learning with position"),
                          ("position_velocity", ax_b, "Fig. 6(b): learning with position and velocity"),
                          ("noilc", ax_c, "NOILC on the linearised joints, applied to the arm"),
                          ("gauss_newton", ax_d, "Nonlinear NOILC (Gauss-Newton on the arm linearised along each trial)")):
        ax.set(xlabel="trial", ylabel="integral of |position error| of link 1 (rad s)", title=ttl)
        ax.legend(fontsize=7)
    rep.figure("fig6a_position", fig_a, "Fig. 6(a): integral of the link-1 position error, position learning")
    rep.figure("fig6b_position_velocity", fig_b, "Fig. 6(b): the same with position + velocity learning (Bezout)")
    rep.figure("noilc", fig_c, "NOILC designed on the linearised joints, run on the nonlinear arm")
    rep.figure("gauss_newton", fig_d, "Nonlinear NOILC: the arm linearised along each trial (casadi Jacobians)")
    fig, axs = plt.subplots(1, len(paths), figsize=(4 * len(paths), 4), layout="constrained", squeeze=False)
    for ax, (T, (pd, first, last)) in zip(axs[0], paths.items(), strict=True):
        ax.plot(pd[:, 0], pd[:, 1], "k--", label="desired")
        ax.plot(first[:, 0], first[:, 1], label="trial 1")
        ax.plot(last[:, 0], last[:, 1], label="last trial")
        ax.set(title=f"T = {T * 1e3:g} ms", xlabel="x (m)", ylabel="y (m)", aspect="equal")
        ax.legend(fontsize=7)
    rep.figure("paths", fig, "End-effector paths, position + velocity learning: first and last trial")
    fig, axs = plt.subplots(2, 1, figsize=(7, 5), layout="constrained", sharex=True)
    for T, (t, e) in errors.items():
        for j in range(2):
            axs[j].plot(t, e[:, j] * 1e3, label=f"T = {T * 1e3:g} ms")
    for j in range(2):
        axs[j].set(ylabel=f"joint {j + 1} error (mrad)")
        axs[j].legend(fontsize=7)
    axs[1].set(xlabel="t (s)")
    axs[0].set(title="Joint angle errors of the last trial, position + velocity learning")
    rep.figure("joint_errors", fig, "Joint angle errors of the last trial (position + velocity learning)")
    rep.numbers["runs"] = runs
    rep.numbers["timing"] = timing
    rep.section(
        "Arm, servo and assumptions",
        f"""
Planar two-link arm of Table 1 (gravity {prob.get('links.gravity'):g}: a horizontal plane, assumed), each
joint driven through its gear by the DC motor of Table 2 with armature inductance (link 1's `Jm =
4.61e-5`; link 2's `2.65e-5` assumed, the printed exponent being lost as for link 1). Full rigid-body
dynamics (inertia matrix, Coriolis and centrifugal terms) in casadi, one integrator per period, a
whole trial as one mapped call. Per joint the sampled servo of Fig. 3 with `Kp, Kv` from the rule of
`problems/suzuki_joint.toml` (design model without inductance, `J = Jm`, poles of `s^2 + 480 s + 40000`).
Task (assumed): the circle of centre {tr['center']} m, radius {tr['radius']} m, once in {tr['duration']:g} s,
rest to rest (a quintic in the angle along the circle), elbow {tr['elbow']}; desired velocities by the
backward difference of the desired angles (the paper's section 5.2). {n_trials} trials.

Designs per joint: `position` is eq. (21), the inverse of the design model's position channel;
`position_velocity` is the Bezout operator `(h1, h2)` whose `a(z)` minimises the criterion over the
arm linearised (coupling included, casadi Jacobians of the servo step) at {n_cfg} configurations along
the circle; `noilc` is `NormOptimal(Q = (1, 1e-4),
R = 1e-4 ||G1||_inf^2)` on the joint linearised at the middle configuration. The criterion column is
`sup |1 - H G|` (exact), the worst over the configurations, joint 1 / joint 2.
""",
    )
    rep.section(
        "Fig. 6 on the simulated arm",
        markdown_table(["T", "operator", "criterion (j1 / j2)", "IAE link 1, trial 1", "last trial", "best",
                        "diverged"], crit_rows)
        + """

The paper: position learning diverges at small T, position + velocity learning converges at every T
to a floor that grows with T. The next section compares, from these numbers.
""",
    )
    rep.section("What the simulation shows", _findings(runs, arm))
    rep.section("Timing", markdown_table(["T", "operator", "trials", "wall time (s)"], timing)
                + "\n\n`benchmarks/arm.py` times the integrator alone (steps per second, build vs integrate).")
    return rep.write()


if __name__ == "__main__":
    print(main())


def check(problem=None) -> list[dict]:
    """``workbench check suzuki_arm``: the criteria of the per-joint designs on the arm linearised at
    the configurations along the circle (coupling included), worst over the configurations."""
    prob = problem if problem is not None else load_problem(PROBLEM)
    arm = build_arm(prob)
    tr = prob.get("trajectory")
    n_cfg = int(prob.get("learning.config_samples"))
    rows = []
    for T in (float(t) for t in prob.get("learning.T")):
        task = circle_task(arm, tr["center"], tr["radius"], tr["duration"], T, elbow=tr["elbow"], velocity=tr["velocity"])
        configs = task.q_d[np.linspace(0, task.N, n_cfg).astype(int)]
        _, _, Gm, lin = joint_designs(prob, arm, T, configs)
        for j in range(2):
            pos = max(wb.learning_criterion(p.output(0), position_operator(Gm[j])).value for p in lin[j])
            H = optimal_bezout_operator(Gm[j], evaluate_on=lin[j]).filter
            pv = max(wb.learning_criterion(p, H).value for p in lin[j])
            rows += [{"design": f"joint {j + 1}, position (eq. 21)", "T": T, "criterion": pos, "converges": pos < 1},
                     {"design": f"joint {j + 1}, position + velocity (Bezout)", "T": T, "criterion": pv,
                      "converges": pv < 1}]
    return rows
