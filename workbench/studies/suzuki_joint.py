r"""Suzuki et al., sections 3-4: one joint's sampled zeros, position versus position + velocity learning.

Problem ``problems/suzuki_joint.toml``; report ``suzuki_stability`` (``workbench report suzuki_stability``).
The joint is link 1 of Table 2 in the sampled servo of Fig. 3 (:mod:`workbench.servo`); the designs use
the model G' (no inductance, :math:`J = J_m`) and are judged on the true joint (inductance,
:math:`J = 3 J_m`) by Suzuki's criterion :math:`\sup_\omega |1 - H G| < 1` (eqs. (9), (15)), computed
exactly (H-infinity norm) over :math:`[0, \pi/T]`:

* position learning, eq. (21): :math:`H = d_g / g_1`, the inverse of G''s position channel;
* position + velocity learning: the Bezout operator of eq. (25) (zeros of ``a(z)`` chosen on the
  true joint), the same with ``a = d_g``, and the pseudo-inverse of eq. (28).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import servo as _servo
from ..filters import LearningFilter
from ..plants import Plant
from ..problems import Problem, as_problem
from ..servo import DCMotorJoint, JointModels

__all__ = [
    "PROBLEM", "REPORT", "CriterionSweep", "ZerosSweep", "build_report", "check", "criterion_sweep", "designs",
    "figure_criterion_sweep", "figure_fig4", "figure_zeros", "joint_models", "max_zero", "motor_of",
    "position_operator", "table3_model", "zeros_sweep",
]

PROBLEM = "suzuki_joint"
REPORT = "suzuki_stability"


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="suzuki_joint")


def motor_of(prob: Problem, table: str = "motor") -> DCMotorJoint:
    """The joint's motor from the problem's ``[motor]`` table (Table 2, ``Jm`` corrected)."""
    return DCMotorJoint(**prob.get(table))


def joint_models(prob: Problem, T: float) -> JointModels:
    """``G, G', Kp, Kv`` at period ``T``: :func:`workbench.servo.joint_models` with the problem's motor and
    the gain rule's ``[servo] wn, zeta`` (an assumption backed out of Table 3)."""
    return _servo.joint_models(motor_of(prob), T, float(prob.get("servo.wn")), float(prob.get("servo.zeta")))


def _position_inverse(model: Plant) -> LearningFilter:
    from ..operators.bezout import model_polynomials

    g1, _, d_g = model_polynomials(model)
    return LearningFilter.from_tf(d_g, g1, model.dt, name="position (inverse of G')")


def position_operator(model: Plant) -> LearningFilter:
    r"""Eq. (21): :math:`H(z) = d_g(z) / g_1(z)`, the inverse of the position channel of the design model G'.

    ``model`` is the sampled servo around G' (outputs angle, velocity); ``H`` leads by the relative
    degree (one sample). The learning filter ``filter_`` of the public operator
    :class:`workbench.operators.PositionInverse` designed on ``model`` (a short lifted trial: the filter
    does not depend on its length).
    """
    try:
        from ..operators.position import PositionInverse
    except ImportError:  # pragma: no cover - an older operators package
        return _position_inverse(model)
    from ..lifted import lift

    return PositionInverse(model=model).design(lift(model, 2)).filter_


def max_zero(motor: DCMotorJoint, T: float, inductance: bool) -> float:
    """Largest zero modulus of the sampled joint's position channel (open loop, ZOH at ``T``); 0 without zeros."""
    z = motor.plant(inductance=inductance).discretize(T).output(0).zeros().per_output[0]
    return float(np.max(np.abs(z))) if z.size else 0.0


def table3_model(prob: Problem, T: float) -> dict[str, float]:
    """Table 3's quantities regenerated at ``T`` (:func:`workbench.servo.table3` with the problem's constants)."""
    return _servo.table3(motor_of(prob), T, float(prob.get("servo.wn")), float(prob.get("servo.zeta")))


@dataclass(frozen=True, eq=False)
class ZerosSweep:
    """Largest zero modulus of the position channel against ``T`` (``numbers.json["zeros_sweep"]``).

    ``max_abs_zero_excess3`` with the inductance (pole excess 3), ``max_abs_zero_excess2`` without
    (pole excess 2); ``T_threshold`` is where the first crosses 1 (NaN if it does not in the sweep).
    """

    T: np.ndarray
    max_abs_zero_excess3: np.ndarray
    max_abs_zero_excess2: np.ndarray
    T_threshold: float

    def as_dict(self) -> dict[str, Any]:
        return {"T": self.T, "max_abs_zero_excess3": self.max_abs_zero_excess3,
                "max_abs_zero_excess2": self.max_abs_zero_excess2, "T_threshold": self.T_threshold}


def zeros_sweep(prob: Problem) -> ZerosSweep:
    """The zeros against ``T`` over the problem's ``[sampling] sweep`` (log-spaced), and the threshold ``T*``
    below which the zero with the inductance leaves the unit circle (Brent's method on the crossing)."""
    import scipy.optimize as opt

    motor = motor_of(prob)
    lo, hi, n = prob.get("sampling.sweep")
    Tsw = np.geomspace(float(lo), float(hi), int(n))
    z3 = np.array([max_zero(motor, T, True) for T in Tsw])
    z2 = np.array([max_zero(motor, T, False) for T in Tsw])
    k = np.flatnonzero(np.diff(np.sign(z3 - 1.0)))
    T_star = float(opt.brentq(lambda T: max_zero(motor, T, True) - 1.0, Tsw[k[0]], Tsw[k[0] + 1], xtol=1e-12)) \
        if k.size else float("nan")
    return ZerosSweep(Tsw, z3, z2, T_star)


@dataclass(frozen=True, eq=False)
class CriterionSweep:
    """Suzuki's criterion on the true joint against ``T``: ``position`` (eq. (21)) and
    ``position_velocity_pinv`` (eq. (28)), both designed on G' (``numbers.json["criterion_sweep"]``)."""

    T: np.ndarray
    position: np.ndarray
    position_velocity_pinv: np.ndarray

    def as_dict(self) -> dict[str, Any]:
        return {"T": self.T, "position": self.position, "position_velocity_pinv": self.position_velocity_pinv}


def criterion_sweep(prob: Problem, n: int = 60) -> CriterionSweep:
    """The criterion of both G' designs on the true joint at ``n`` log-spaced periods of the sweep range."""
    from ..operators.bezout import pseudo_inverse_operator
    from ..stability import learning_criterion

    lo, hi, _ = prob.get("sampling.sweep")
    Tc = np.geomspace(float(lo), float(hi), int(n))
    pos, pinv = [], []
    for T in Tc:
        G, Gm, _, _ = joint_models(prob, T)
        pos.append(learning_criterion(G.output(0), position_operator(Gm)).value)
        pinv.append(learning_criterion(G, pseudo_inverse_operator(Gm).filter).value)
    return CriterionSweep(Tc, np.array(pos), np.array(pinv))


def designs(prob: Problem) -> tuple[list[dict], list[dict]]:
    """Every design at every ``[sampling] T``: ``(designs, eq16_17)`` (``numbers.json`` keys of those names).

    ``designs``: dicts with ``T, operator, criterion`` (and ``frequency``, coefficients ``h1, h2``, ``a``,
    ``a_zeros`` where they apply) for ``operator`` in ``position`` (eq. (21)), ``position_velocity`` (Bezout,
    ``a(z)`` chosen on the true joint), ``position_velocity_model_inverse`` (``a = d_g``) and
    ``position_velocity_pinv`` (eq. (28)). ``eq16_17``: at each period with a zero ``z0`` outside the unit
    circle, ``lambda1_at_z0 = 1 - H(z0) G(z0)`` (eqs. (16)-(17): 1, so the criterion cannot hold).
    """
    from ..operators.bezout import bezout_operator, optimal_bezout_operator, pseudo_inverse_operator
    from ..stability import learning_criterion

    out, eq1617 = [], []
    for T in (float(t) for t in prob.get("sampling.T")):
        G, Gm, _, _ = joint_models(prob, T)
        Hp = position_operator(Gm)
        cp = learning_criterion(G.output(0), Hp)
        pinv = pseudo_inverse_operator(Gm)
        cpi = learning_criterion(G, pinv.filter)
        bz = optimal_bezout_operator(Gm, [G])
        cb = learning_criterion(G, bz.filter)
        bz0 = bezout_operator(Gm)
        cb0 = learning_criterion(G, bz0.filter)
        out += [
            {"T": T, "operator": "position", "criterion": cp.value, "frequency": cp.frequency},
            {"T": T, "operator": "position_velocity", "criterion": cb.value, "frequency": cb.frequency,
             "h1": bz.h1, "h2": bz.h2, "a": bz.a, "a_zeros": bz.a_zeros},
            {"T": T, "operator": "position_velocity_model_inverse", "criterion": cb0.value,
             "h1": bz0.h1, "h2": bz0.h2, "a": bz0.a},
            {"T": T, "operator": "position_velocity_pinv", "criterion": cpi.value, "frequency": cpi.frequency,
             "h1": pinv.h1, "h2": pinv.h2},
        ]
        z = G.output(0).zeros().per_output[0]
        z0 = z[np.argmax(np.abs(z))]
        if abs(z0) >= 1:
            lam = 1 - Hp.evaluate([z0])[0, 0, 0] * G.output(0).evaluate([z0])[0, 0, 0]
            eq1617.append({"T": T, "z0": z0, "lambda1_at_z0": lam, "sup_on_circle": cp.value})
    return out, eq1617


# ---------------------------------------------------------------------------- figures
def figure_zeros(sweep: ZerosSweep):
    """The largest zero modulus of G1(z) against ``T``, with and without the inductance."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.semilogx(sweep.T * 1e3, sweep.max_abs_zero_excess3, label="pole excess 3 (inductance kept)")
    ax.semilogx(sweep.T * 1e3, sweep.max_abs_zero_excess2, label="pole excess 2 (inductance neglected)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(sweep.T_threshold * 1e3, color="r", ls="--", label=f"T* = {sweep.T_threshold * 1e3:.3f} ms")
    ax.set(xlabel="T (ms)", ylabel="largest |zero| of G1(z)", title="Sampled zeros of the position channel")
    ax.legend()
    return fig


def figure_criterion_sweep(cs: CriterionSweep):
    """The criterion of both designs against ``T``."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.loglog(cs.T * 1e3, cs.position, label="position, eq. (21)")
    ax.loglog(cs.T * 1e3, cs.position_velocity_pinv, label="position + velocity, eq. (28)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="T (ms)", ylabel="sup |1 - H G|", title="Learning criterion against the sampling period")
    ax.legend()
    return fig


def figure_fig4(prob: Problem):
    """Fig. 4 (a) and (b): ``|1 - H G(e^{j w T})|`` at every period; returns the two Figures."""
    from matplotlib.figure import Figure

    from ..operators.bezout import optimal_bezout_operator, pseudo_inverse_operator
    from ..stability import criterion_response

    figs = [Figure(figsize=(7, 4), layout="constrained") for _ in range(2)]
    ax_a, ax_b = (f.subplots() for f in figs)
    for T in (float(t) for t in prob.get("sampling.T")):
        G, Gm, _, _ = joint_models(prob, T)
        w = np.linspace(0, np.pi / T, 2000)
        ax_a.plot(w, criterion_response(G.output(0), position_operator(Gm), w), label=f"T = {T * 1e3:g} ms")
        ax_b.plot(w, criterion_response(G, optimal_bezout_operator(Gm, [G]).filter, w), label=f"Bezout, T = {T * 1e3:g} ms")
        ax_b.plot(w, criterion_response(G, pseudo_inverse_operator(Gm).filter, w), "--",
                  label=f"eq. (28), T = {T * 1e3:g} ms")
    for ax, ttl in ((ax_a, "Fig. 4(a): position learning, H of eq. (21)"),
                    (ax_b, "Fig. 4(b): position + velocity learning")):
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set(xlabel="omega (rad/s)", ylabel="|1 - H G|", title=ttl, xscale="log")
        ax.legend(fontsize=7)
    return figs[0], figs[1]


# ---------------------------------------------------------------------------- check and report
def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check suzuki_joint``: the criterion of eq. (21) (position) and eq. (28) (position +
    velocity pseudo-inverse), designed on G' and evaluated on the true joint, at every period.

    Rows: ``design, T, criterion, frequency, converges``.
    """
    from ..operators.bezout import pseudo_inverse_operator
    from ..stability import learning_criterion

    prob = _problem(problem)
    rows = []
    for T in (float(t) for t in prob.get("sampling.T")):
        G, Gm, _, _ = joint_models(prob, T)
        for name, plant, H in (("position, eq. (21)", G.output(0), position_operator(Gm)),
                               ("position + velocity, eq. (28)", G, pseudo_inverse_operator(Gm).filter)):
            c = learning_criterion(plant, H)
            rows.append({"design": name, "T": T, "criterion": c.value, "frequency": c.frequency,
                         "converges": bool(c.satisfied)})
    return rows


def _misprint_lines(cmp: list[dict]) -> str:
    lines = []
    for c in cmp:
        if c["misprint"] is None:
            continue
        what = {"sign": "the wrong sign", "exponent": "a wrong power of ten", "value": "other digits"}[c["misprint"]]
        lines.append(f"- `{c['key']}` at {c['T'] * 1e3:g} ms: printed {c['printed']:.4g}, the model gives "
                     f"{c['model']:.4g} ({what}; {c['note']}).")
    return "\n".join(lines)


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``suzuki_stability`` report (``report.md``, ``index.html``, figures, ``numbers.json``) under
    ``out_root`` (default ``reports/out``); returns its folder. ``numbers.json`` keys: ``eq19``, ``table3``,
    ``zeros_sweep``, ``criterion_sweep``, ``designs``, ``eq16_17``."""
    from ..reporting import OUT_DIR, Report, markdown_table

    prob = _problem(problem)
    motor = motor_of(prob)
    rep = Report(REPORT, title="Suzuki et al.: sampled zeros and position + velocity learning",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    eq19 = motor.eq19()
    printed = prob.get("printed")
    rep.numbers["eq19"] = eq19
    wn, zeta = float(prob.get("servo.wn")), float(prob.get("servo.zeta"))
    s = _servo.suzuki_poles(wn, zeta)
    rep.section(
        "Joint model and assumptions",
        f"""
Link 1 of Table 2, `J = {motor.inertia_factor:g} Jm`, states (joint angle, joint velocity, armature current),
joint angle = motor angle / N. Eq. (19) from the model: `b_c = {eq19['b_c']:.4g}`, `a_c1 = {eq19['a_c1']:.4g}`,
`a_c2 = {eq19['a_c2']:.5g}` (printed: {printed['b_c']:.3g}, {printed['a_c1']:.3g}, {printed['a_c2']:.3g}: the
printed `a_c2` is {eq19['a_c2'] / printed['a_c2']:.3g} times too small). This needs `Jm = {motor.Jm:.3g}`
(Table 2 prints {printed['Jm']:.3g}; see `problems/suzuki_joint.toml`).

Servo gains (not printed): backed out of Table 3, they follow one rule at all three periods
(`workbench.servo.suzuki_gains`). `Kp, Kv` place the closed loop of the *design model* G' (no inductance,
`J = Jm`) at `z = exp(s T)`, the roots of `s^2 + 2 zeta wn s + wn^2` with `wn = {wn:g} rad/s`, `zeta = {zeta:g}`
(`s = {s[0].real:.4g}, {s[1].real:.4g}`). Velocity is a measured state, so `G2` has the factor `(z - 1)` (eq. (27)).

Conventions: no trials are run here; every criterion is `sup |1 - H G(e^(j w T))|` over `0 <= w <= pi / T`,
computed exactly (the H-infinity norm of `1 - H G`), designs on G' and evaluated on the true joint.
""",
    )

    # ------------------------------------------------------------------ Table 3
    cmp = _servo.table3_comparison(prob.get("table3"), motor, wn, zeta)
    Ts = [float(t) for t in prob.get("table3.T")]
    rep.numbers["table3"] = {"regenerated": {str(T): table3_model(prob, T) for T in Ts}, "comparison": cmp}
    n_agree = sum(c["agree"] for c in cmp)
    n_mis = sum(c["misprint"] is not None for c in cmp)
    rows = [[f"{c['T'] * 1e3:g} ms", c["key"], c["printed"], c["model"], c["relative_difference"],
             "yes" if c["agree"] else "NO", c["misprint"] or "-"] for c in cmp]
    rep.section(
        "Table 3 regenerated from Table 2",
        f"{n_agree} of {len(cmp)} printed entries agree to their printed digits (relative difference < "
        f"{_servo.TABLE3_RTOL:.1%}); {n_mis} are known misprints.\n\n"
        + markdown_table(["T", "entry", "printed", "model", "rel. diff.", "agree", "misprint"], rows)
        + "\n\nWhere they disagree (see `shared/papers/README.md`):\n\n" + _misprint_lines(cmp)
        + "\n\nOur `g0..g3` are the pseudo-inverse operator (28) written as `H = (g0 (z - g1), g2 (z - g3))`.\n",
    )

    # ------------------------------------------------------------------ zeros and criteria against T
    zs = zeros_sweep(prob)
    rep.numbers["zeros_sweep"] = zs.as_dict()
    rep.figure("zeros_vs_T", figure_zeros(zs), "Largest zero modulus of G1(z) against the sampling period")
    cs = criterion_sweep(prob)
    rep.numbers["criterion_sweep"] = cs.as_dict()
    rep.figure("criterion_vs_T", figure_criterion_sweep(cs), "The learning criterion of both designs against T")
    ok = cs.T[cs.position < 1]
    rep.section(
        "Sampled zeros",
        f"""
With the inductance (pole excess 3) the position channel has a zero outside the unit circle for
`T < T* = {zs.T_threshold * 1e3:.4f} ms`; it tends to `-2 - sqrt(3) = {-2 - np.sqrt(3):.3f}` as `T -> 0` (Astrom,
Hagander and Sternby); at the shortest period of the sweep it is {zs.max_abs_zero_excess3[0]:.4f} in modulus.
Without the inductance (pole excess 2) the zero stays inside (it tends to -1 from inside: largest modulus
{zs.max_abs_zero_excess2.max():.6f} over the sweep).

Over {len(cs.T)} periods from {cs.T[0] * 1e3:g} to {cs.T[-1] * 1e3:g} ms, position-only learning meets the criterion
for T above {ok.min() * 1e3 if ok.size else float('nan'):.3g} ms only (largest value {cs.position.max():.3g});
position + velocity learning (eq. (28)) meets it at {int(np.sum(cs.position_velocity_pinv < 1))} of {len(cs.T)}
periods (largest value {cs.position_velocity_pinv.max():.4f}).
""",
    )

    # ------------------------------------------------------------------ designs per T
    ds, eq1617 = designs(prob)
    fig_a, fig_b = figure_fig4(prob)
    rep.figure("fig4a_position", fig_a, "Fig. 4(a): position learning, H of eq. (21)")
    rep.figure("fig4b_position_velocity", fig_b, "Fig. 4(b): position + velocity learning")
    rep.numbers["designs"] = ds
    rep.numbers["eq16_17"] = eq1617
    coef_rows = [[f"{d['T'] * 1e3:g} ms", d["operator"], np.array2string(np.asarray(d["h1"]), precision=5),
                  np.array2string(np.asarray(d["h2"]), precision=5),
                  np.array2string(np.asarray(d["a_zeros"]), precision=4) if "a_zeros" in d else "-"]
                 for d in ds if "h1" in d]
    rows = [[f"{d['T'] * 1e3:g} ms", d["operator"], d["criterion"], "yes" if d["criterion"] < 1 else "NO"] for d in ds]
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
        + "\n"
        + "\n".join(f"- Eqs. (16)-(17) at T = {e['T'] * 1e3:g} ms: zero `z0 = {e['z0'].real:.4f}`, "
                    f"`1 - H(z0) G(z0) = {abs(e['lambda1_at_z0']):.12f}`, so `sup |1 - H G| = "
                    f"{e['sup_on_circle']:.4f} >= 1`." for e in eq1617),
    )
    return rep.write()
