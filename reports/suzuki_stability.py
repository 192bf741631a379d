"""Design report: Suzuki et al., sections 3-4 (sampled zeros, position vs position + velocity learning).

Writes ``reports/out/suzuki_stability/``. Uses only the public API. ``python -m reports.suzuki_stability``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.optimize as opt  # noqa: E402

import workbench as wb  # noqa: E402
from workbench.operators.bezout import (  # noqa: E402
    bezout_operator,
    model_polynomials,
    optimal_bezout_operator,
    pseudo_inverse_operator,
)
from workbench.problems import load_problem  # noqa: E402
from workbench.reporting import OUT_DIR, Report, markdown_table  # noqa: E402
from workbench.servo import DCMotorJoint, gains_from_continuous_poles, servo  # noqa: E402
from workbench.stability import criterion_response  # noqa: E402

PROBLEM = "suzuki_joint"


def joint_models(prob, T):
    """``(G, G_model, Kp, Kv)`` at period ``T``: the true sampled servo and the design model G'."""
    motor = DCMotorJoint(**prob.get("motor"))
    wn, zeta = prob.get("servo.wn"), prob.get("servo.zeta")
    s = np.roots([1.0, 2 * zeta * wn, wn**2])
    model_c = motor.with_(inertia_factor=1.0).plant(inductance=False)
    Kp, Kv = gains_from_continuous_poles(model_c, T, s)
    G = servo(motor.plant(inductance=True).discretize(T), Kp, Kv).with_name(f"joint T={T}")
    Gm = servo(model_c.discretize(T), Kp, Kv).with_name(f"model T={T}")
    return G, Gm, Kp, Kv


def position_operator(Gm):
    """Eq. (21): the inverse of the position channel of the design model G'."""
    g1, _, d_g = model_polynomials(Gm)
    return wb.LearningFilter.from_tf(d_g, g1, Gm.dt, name="position (inverse of G')")


def max_zero(motor, T, inductance):
    z = motor.plant(inductance=inductance).discretize(T).output(0).zeros().per_output[0]
    return float(np.max(np.abs(z))) if z.size else 0.0


def table3_model(prob, T):
    """Table 3's quantities regenerated from Table 2 and the servo rule."""
    G, Gm, Kp, Kv = joint_models(prob, T)
    g1, g2, dg = model_polynomials(G)
    m1, _, mdg = model_polynomials(Gm)
    c = np.roots(dg)
    c = c[np.argsort(-np.abs(c.imag) - 1e-9 * np.abs(c))]
    z1 = np.sort(np.roots(g1).real)
    zf = np.roots(g2)
    f1 = float(zf[np.argmax(np.abs(zf - 1.0))].real)
    d = np.sort(np.roots(mdg).real)
    pinv = pseudo_inverse_operator(Gm)
    return {
        "Kp": Kp, "Kv": Kv,
        "b0": float(g1[0]), "b1": float(z1[0]), "b2": float(z1[1]),
        "c1_re": float(c[0].real), "c1_im": float(abs(c[0].imag)), "c3": float(c[2].real),
        "d1": float(d[0]), "d2": float(d[1]), "e0": float(m1[0]), "e1": float(np.roots(m1)[0].real),
        "f0": float(g2[0]), "f1": f1,
        "g0": float(pinv.h1[0]), "g1": float(-pinv.h1[1] / pinv.h1[0]),
        "g2": float(pinv.h2[0]), "g3": float(-pinv.h2[1] / pinv.h2[0]),
    }


def main(out_root: Path = OUT_DIR, problem: str | Path = PROBLEM) -> Path:
    """Build the report into ``out_root``."""
    prob = load_problem(problem)
    motor = DCMotorJoint(**prob.get("motor"))
    rep = Report("suzuki_stability", title="Suzuki et al.: sampled zeros and position + velocity learning", out_root=out_root)
    eq19 = motor.eq19()
    rep.numbers["eq19"] = eq19
    Ts = [float(t) for t in prob.get("sampling.T")]
    wn, zeta = prob.get("servo.wn"), prob.get("servo.zeta")
    rep.section(
        "Joint model and assumptions",
        f"""
Link 1 of Table 2, `J = 3 Jm`, states (joint angle, joint velocity, armature current), joint angle =
motor angle / N. Eq. (19) from the model: `b_c = {eq19['b_c']:.4g}`, `a_c1 = {eq19['a_c1']:.4g}`,
`a_c2 = {eq19['a_c2']:.5g}` (printed: 2.70e3, -54.2, -156: the printed `a_c2` dropped a factor 10).
This needs `Jm = 4.61e-5` (Table 2 prints 4.61e-6; see `problems/suzuki_joint.toml`).

Servo gains (not printed): backed out of Table 3, they follow one rule at all three periods. `Kp, Kv`
place the closed loop of the *design model* G' (no inductance, `J = Jm`) at `z = exp(s T)`, the roots
of `s^2 + 2 zeta wn s + wn^2` with `wn = {wn:g} rad/s`, `zeta = {zeta:g}` (`s = -107.3, -372.7`).
Velocity is a measured state, so `G2` has the factor `(z - 1)` (eq. (27)).
""",
    )

    # ------------------------------------------------------------------ Table 3
    t3 = prob.get("table3")
    rows, cmp = [], []
    keys = ["b0", "b1", "b2", "c1_re", "c1_im", "c3", "d1", "d2", "e0", "e1", "f0", "f1", "g0", "g1", "g2", "g3"]
    regenerated = {}
    for k_t, T in enumerate(Ts):
        m = table3_model(prob, T)
        regenerated[str(T)] = m
        for key in keys:
            printed = float(t3[key][k_t])
            got = m[key]
            rel = abs(got - printed) / max(abs(printed), 1e-300)
            agree = rel < 6e-3
            cmp.append({"T": T, "key": key, "printed": printed, "model": got, "relative_difference": rel,
                        "agree": agree})
            rows.append([f"{T * 1e3:g} ms", key, printed, got, rel, "yes" if agree else "NO"])
    rep.numbers["table3"] = {"regenerated": regenerated, "comparison": cmp}
    n_agree = sum(c["agree"] for c in cmp)
    rep.section(
        "Table 3 regenerated from Table 2",
        f"{n_agree} of {len(cmp)} printed entries agree to their printed digits (relative difference < 0.6%).\n\n"
        + markdown_table(["T", "entry", "printed", "model", "rel. diff.", "agree"], rows)
        + """

Where they disagree (see `shared/papers/README.md`): `b0` at 12 ms is printed 9.19e-6 (the model gives
9.19e-5; 9.19e-6 is `e0` at 2 ms); `b2` at 30 ms prints `-4.81e4` for `-4.81e-4`; `f0` at 2 ms prints
0.90230 for 0.0023; `d1` at 30 ms prints 1.61e-6 where `exp(-372.7 * 0.03) = 1.4e-5`; the `g1` row has
the wrong sign (the model gives `g1 = -Kp / g0`-sized negative zeros), and `g3` at 2 ms has the wrong
sign. Our `g0..g3` are the pseudo-inverse operator (28) written as `H = (g0 (z - g1), g2 (z - g3))`.
""",
    )

    # ------------------------------------------------------------------ zeros against T
    lo, hi, n = prob.get("sampling.sweep")
    Tsw = np.geomspace(float(lo), float(hi), int(n))
    z3 = np.array([max_zero(motor, T, True) for T in Tsw])
    z2 = np.array([max_zero(motor, T, False) for T in Tsw])
    k = np.flatnonzero(np.diff(np.sign(z3 - 1.0)))
    T_star = float(opt.brentq(lambda T: max_zero(motor, T, True) - 1.0, Tsw[k[0]], Tsw[k[0] + 1], xtol=1e-12)) \
        if k.size else float("nan")
    rep.numbers["zeros_sweep"] = {"T": Tsw, "max_abs_zero_excess3": z3, "max_abs_zero_excess2": z2,
                                  "T_threshold": T_star}
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.semilogx(Tsw * 1e3, z3, label="pole excess 3 (inductance kept)")
    ax.semilogx(Tsw * 1e3, z2, label="pole excess 2 (inductance neglected)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(T_star * 1e3, color="r", ls="--", label=f"T* = {T_star * 1e3:.3f} ms")
    ax.set(xlabel="T (ms)", ylabel="largest |zero| of G1(z)", title="Sampled zeros of the position channel")
    ax.legend()
    rep.figure("zeros_vs_T", fig, "Largest zero modulus of G1(z) against the sampling period")
    # criteria against T: position (eq. (21)) and position + velocity (eq. (28)) over the sweep
    Tc = np.geomspace(float(lo), float(hi), 60)
    crit_pos, crit_pinv = [], []
    for T in Tc:
        G, Gm, _, _ = joint_models(prob, T)
        crit_pos.append(wb.learning_criterion(G.output(0), position_operator(Gm)).value)
        crit_pinv.append(wb.learning_criterion(G, pseudo_inverse_operator(Gm).filter).value)
    rep.numbers["criterion_sweep"] = {"T": Tc, "position": crit_pos, "position_velocity_pinv": crit_pinv}
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.loglog(Tc * 1e3, crit_pos, label="position, eq. (21)")
    ax.loglog(Tc * 1e3, crit_pinv, label="position + velocity, eq. (28)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="T (ms)", ylabel="sup |1 - H G|", title="Learning criterion against the sampling period")
    ax.legend()
    rep.figure("criterion_vs_T", fig, "The learning criterion of both designs against T")
    rep.section(
        "Sampled zeros",
        f"""
With the inductance (pole excess 3) the position channel has a zero outside the unit circle for
`T < T* = {T_star * 1e3:.4f} ms`; it tends to `-2 - sqrt(3) = -3.73` as `T -> 0` (Astrom, Hagander and
Sternby). Without the inductance (pole excess 2) the zero stays inside (it tends to -1 from inside:
largest modulus {z2.max():.6f} over the sweep).

Over {len(Tc)} periods from {lo * 1e3:g} to {hi * 1e3:g} ms, position-only learning meets the criterion
for T above {min(t for t, c in zip(Tc, crit_pos, strict=True) if c < 1) * 1e3:.3g} ms only (largest value
{max(crit_pos):.3g}); position + velocity learning (eq. (28)) meets it at every period (largest value
{max(crit_pinv):.4f}).
""",
    )

    # ------------------------------------------------------------------ designs per T
    designs, fig_a, fig_b = [], plt.subplots(figsize=(7, 4), layout="constrained"), \
        plt.subplots(figsize=(7, 4), layout="constrained")
    eq1617 = []
    for T in Ts:
        G, Gm, Kp, Kv = joint_models(prob, T)
        w = np.linspace(0, np.pi / T, 2000)
        Hp = position_operator(Gm)
        cp = wb.learning_criterion(G.output(0), Hp)
        pinv = pseudo_inverse_operator(Gm)
        cpi = wb.learning_criterion(G, pinv.filter)
        bz = optimal_bezout_operator(Gm, [G])
        cb = wb.learning_criterion(G, bz.filter)
        bz0 = bezout_operator(Gm)
        cb0 = wb.learning_criterion(G, bz0.filter)
        designs += [
            {"T": T, "operator": "position", "criterion": cp.value, "frequency": cp.frequency},
            {"T": T, "operator": "position_velocity", "criterion": cb.value, "frequency": cb.frequency,
             "h1": bz.h1, "h2": bz.h2, "a": bz.a, "a_zeros": bz.a_zeros},
            {"T": T, "operator": "position_velocity_model_inverse", "criterion": cb0.value,
             "h1": bz0.h1, "h2": bz0.h2, "a": bz0.a},
            {"T": T, "operator": "position_velocity_pinv", "criterion": cpi.value, "frequency": cpi.frequency,
             "h1": pinv.h1, "h2": pinv.h2},
        ]
        fig_a[1].plot(w, criterion_response(G.output(0), Hp, w), label=f"T = {T * 1e3:g} ms")
        fig_b[1].plot(w, criterion_response(G, bz.filter, w), label=f"Bezout, T = {T * 1e3:g} ms")
        fig_b[1].plot(w, criterion_response(G, pinv.filter, w), "--", label=f"eq. (28), T = {T * 1e3:g} ms")
        # eqs. (16)-(17) at an unstable zero
        z = G.output(0).zeros().per_output[0]
        z0 = z[np.argmax(np.abs(z))]
        if abs(z0) >= 1:
            lam = 1 - Hp.evaluate([z0])[0, 0, 0] * G.output(0).evaluate([z0])[0, 0, 0]
            eq1617.append({"T": T, "z0": z0, "lambda1_at_z0": lam, "sup_on_circle": cp.value})
    for f, ttl, stem in ((fig_a, "Fig. 4(a): position learning, H of eq. (21)", "fig4a_position"),
                         (fig_b, "Fig. 4(b): position + velocity learning", "fig4b_position_velocity")):
        f[1].axhline(1.0, color="k", lw=0.8)
        f[1].set(xlabel="omega (rad/s)", ylabel="|1 - H G|", title=ttl, xscale="log")
        f[1].legend(fontsize=7)
        rep.figure(stem, f[0], ttl)
    rep.numbers["designs"] = designs
    coef_rows = [[f"{d['T'] * 1e3:g} ms", d["operator"], np.array2string(np.asarray(d["h1"]), precision=5),
                  np.array2string(np.asarray(d["h2"]), precision=5),
                  np.array2string(np.asarray(d.get("a_zeros", [])), precision=4) if "a_zeros" in d else "-"]
                 for d in designs if "h1" in d]
    rep.numbers["eq16_17"] = eq1617
    rows = [[f"{d['T'] * 1e3:g} ms", d["operator"], d["criterion"], "yes" if d["criterion"] < 1 else "NO"]
            for d in designs]
    rep.section(
        "Learning criterion per period and operator (exact H-infinity norm)",
        markdown_table(["T", "operator", "sup |1 - H G|", "< 1"], rows)
        + """

`position`: H of eq. (21), the inverse of G' (no inductance, `J = Jm`) applied to the true joint.
`position_velocity`: the Bezout operator `H = (h1, h2)` (eq. (25), `d_h = 1`) on G' whose `a(z)` is chosen
to minimise the criterion on the true joint (so this design *uses the true joint*, as an upper bound of
what the Bezout family can do; the other designs use only G'); `position_velocity_model_inverse`: the same with `a = d_g`
(exact inverse of G' through both outputs); `position_velocity_pinv`: eq. (28).

Coefficients (highest power of z first) and the zeros of `a(z)`:

"""
        + markdown_table(["T", "operator", "h1", "h2", "zeros of a"], coef_rows)
        + """
"""
        + "\n".join(f"- Eqs. (16)-(17) at T = {e['T'] * 1e3:g} ms: zero `z0 = {e['z0'].real:.4f}`, "
                    f"`1 - H(z0) G(z0) = {abs(e['lambda1_at_z0']):.12f}`, so `sup |1 - H G| = "
                    f"{e['sup_on_circle']:.4f} >= 1`." for e in eq1617),
    )
    return rep.write()


if __name__ == "__main__":
    print(main())


def check(problem=None) -> list[dict]:
    """``workbench check suzuki_joint``: the criterion of eq. (21) (position) and eq. (28) (position +
    velocity pseudo-inverse), designed on G' and evaluated on the true joint, at every period."""
    prob = problem if problem is not None else load_problem(PROBLEM)
    rows = []
    for T in (float(t) for t in prob.get("sampling.T")):
        G, Gm, _, _ = joint_models(prob, T)
        for name, plant, H in (("position, eq. (21)", G.output(0), position_operator(Gm)),
                               ("position + velocity, eq. (28)", G, pseudo_inverse_operator(Gm).filter)):
            c = wb.learning_criterion(plant, H)
            rows.append({"design": name, "T": T, "criterion": c.value, "frequency": c.frequency,
                         "converges": bool(c.satisfied)})
    return rows
