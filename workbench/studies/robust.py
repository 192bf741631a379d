r"""Robust convergence certificates on the flexible two-mass servo over a box of load inertia and belt stiffness.

Problem ``problems/robust_servo.toml`` (every number assumed, stated in its ``[sources]``); report ``robust``.
The servo of ``problems/two_mass_servo.toml``,

.. math:: J_m \ddot\theta_m = \tau - k(\theta_m - \theta_l) - c(\omega_m - \omega_l) - b_m \omega_m, \qquad
          J_l \ddot\theta_l = k(\theta_m - \theta_l) + c(\omega_m - \omega_l) - b_l \omega_l,

in its PID loop (learning at the reference) sampled at 1 kHz, with :math:`(J_l, k)` anywhere in the box of
``[uncertainty]``. Three laws designed on the nominal loop (a P-type with a zero-phase Q-filter, the SOCP FIR
filter of :class:`~workbench.operators.optimal_filter.OptimalFilter` robust over the box's vertices, norm-optimal
ILC) and, for each, :func:`workbench.robust_criterion` over the box (:class:`~workbench.robust.ParametricPlantSet`:
a grid, a bounded local search and a Lipschitz branch and bound): the worst frequency criterion
:math:`\sup |Q(1 - HG)|` and the worst induced norm of the lifted trial-to-trial map, each with its bound, its
worst parameters and its verdict; then a brute-force sampling of the box, whose maximum must not exceed the
certificate.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import workbench as wb

from ..problems import Problem, as_problem
from ..robust import ParametricPlantSet, RobustCertificate, robust_criterion

__all__ = [
    "PROBLEM", "REPORT", "brute_force", "build_report", "certificates", "check", "designs", "figure_criterion_map",
    "figure_worst_curves", "plant_set", "servo_plant",
]

PROBLEM = "robust_servo"
REPORT = "robust"


def _problem(problem: Problem | str | Path | None) -> Problem:
    return as_problem(problem, PROBLEM, owner="robust")


def _f(prob: Problem, key: str) -> float:
    return float(prob.get(key))


def servo_plant(prob: Problem, Jl: float, k: float) -> wb.Plant:
    """The servo of load inertia ``Jl`` and belt stiffness ``k`` (the other constants of ``[servo]``) in the PID
    loop of ``[pid]``, learning at the reference, sampled at ``[servo] T`` (ZOH plant, Tustin PID:
    :class:`workbench.ClosedLoop`)."""
    Jm, c, bm, bl = (_f(prob, f"servo.{n}") for n in ("Jm", "c", "bm", "bl"))
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1] = [-k / Jm, -(c + bm) / Jm, k / Jm, c / Jm]
    A[3] = [k / Jl, c / Jl, -k / Jl, -(c + bl) / Jl]
    P = wb.Plant.from_ss(A, [[0.0], [1.0 / Jm], [0.0], [0.0]], [[0.0, 0.0, 1.0, 0.0]])
    K = wb.PID(_f(prob, "pid.kp"), _f(prob, "pid.ki"), _f(prob, "pid.kd"), tf=_f(prob, "pid.tf"))
    return wb.ClosedLoop(P, K, learn_at="reference", dt=_f(prob, "servo.T"))


def plant_set(prob: Problem) -> ParametricPlantSet:
    """The box of ``[uncertainty]`` (factors of the nominal ``Jl``, ``k``) with the grid, safety factor, gap and
    budget of ``[certificate]``."""
    ranges = {n: tuple(float(f) * _f(prob, f"servo.{n}") for f in prob.get(f"uncertainty.{n}")) for n in ("Jl", "k")}
    return ParametricPlantSet(lambda Jl, k: servo_plant(prob, Jl, k), ranges,
                              n_samples=int(prob.get("certificate.n_samples")), safety=_f(prob, "certificate.safety"),
                              gap=_f(prob, "certificate.gap"), max_evaluations=int(prob.get("certificate.max_evaluations")),
                              name="two-mass servo box")


def _q(prob: Problem, table: str) -> dict[str, Any]:
    return {"cutoff": _f(prob, f"{table}.q_cutoff"), "order": int(prob.get(f"{table}.q_order")), "zero_phase": True}


def designs(prob: Problem, pset: ParametricPlantSet | None = None) -> dict[str, Any]:
    """The three laws designed on the nominal loop's lifted trial of ``[certificate] N`` samples (name -> operator);
    the SOCP filter robust over the nominal and the four vertices of the box."""
    pset = plant_set(prob) if pset is None else pset
    nominal = servo_plant(prob, _f(prob, "servo.Jl"), _f(prob, "servo.k")).with_name("nominal")
    lifted = wb.lift(nominal, int(prob.get("certificate.N")))
    (jl0, jl1), (k0, k1) = pset.ranges["Jl"], pset.ranges["k"]
    vertices = [pset.plant(Jl=a, k=b) for a in (jl0, jl1) for b in (k0, k1)]
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)  # cvxpy's; our certificate judges
        laws = {
            "P-type, Q-filter": wb.PType(gain=_f(prob, "ptype.gain"), q_filter=_q(prob, "ptype")),
            "optimal FIR, robust over the vertices": wb.OptimalFilter(
                n_causal=int(prob.get("optimal_filter.n_causal")), n_noncausal=int(prob.get("optimal_filter.n_noncausal")),
                plants=[nominal, *vertices], q_filter=_q(prob, "optimal_filter")),
            "NOILC": wb.NormOptimal(Q=_f(prob, "noilc.Q"), R=_f(prob, "noilc.R")),
        }
        for op in laws.values():
            op.design(lifted)
    return laws


def certificates(prob: Problem, laws: dict[str, Any], pset: ParametricPlantSet, lifted: bool = True
                 ) -> dict[str, RobustCertificate]:
    """:func:`workbench.robust_criterion` of each law over the box: with ``lifted``, the operator (frequency
    criterion and induced norm); without, the frequency criterion of each filter law only, and for a law
    without a filter (NOILC) the induced norm over the nominal and the vertices (``"members"``: cheap)."""
    out = {}
    for name, op in laws.items():
        if lifted:
            out[name] = robust_criterion(pset, op)
        elif op.tags().learning_filter:
            out[name] = robust_criterion(pset, op.filter_, q_filter=op.q_filter_)
        else:
            (jl0, jl1), (k0, k1) = pset.ranges["Jl"], pset.ranges["k"]
            members = [pset.plant(Jl=_f(prob, "servo.Jl"), k=_f(prob, "servo.k"))]
            members += [pset.plant(Jl=a, k=b) for a in (jl0, jl1) for b in (k0, k1)]
            out[name] = robust_criterion(members, op)
    return out


def brute_force(pset: ParametricPlantSet, op: Any, n: int, what: str = "criterion") -> dict[str, Any]:
    r"""``what`` (``"criterion"``: :math:`\sup|Q(1 - HG)|` by the exact H-infinity norm; ``"induced_norm"``: of the
    lifted map on the design's trial, :func:`workbench.stability.lifted_criteria` through the pipeline's
    ``check_case``) on an ``n x n`` grid of the box: ``Jl, k`` (axes) and ``values`` ``(n, n)`` (rows: ``k``)."""
    from ..robust import _evaluate

    (jl0, jl1), (k0, k1) = pset.ranges["Jl"], pset.ranges["k"]
    Jl, k = np.linspace(jl0, jl1, n), np.linspace(k0, k1, n)
    filt = op.filter_ if what == "criterion" else None
    q = getattr(op, "q_filter_", None)
    vals = np.empty((n, n))
    for i, kk in enumerate(k):
        for j, jj in enumerate(Jl):
            p = pset.plant(Jl=float(jj), k=float(kk))
            if what == "criterion":
                vals[i, j] = wb.learning_criterion(p, filt, **({} if q is None else {"q_filter": q})).value
            else:
                r = _evaluate(p, p.name, None, None, op)
                vals[i, j] = r["induced_norm"] + (r.get("induced_norm_error") or 0.0)
    return {"Jl": Jl, "k": k, "values": vals, "max": float(vals.max()),
            "argmax": {"Jl": float(Jl[np.unravel_index(vals.argmax(), vals.shape)[1]]),
                       "k": float(k[np.unravel_index(vals.argmax(), vals.shape)[0]])}}


def figure_criterion_map(maps: dict[str, dict[str, Any]], certs: dict[str, RobustCertificate], what: str):
    """Heat maps of ``what`` over the box, one panel per design (the brute-force grids), the certificate's worst
    point marked (x) and the level 1 drawn where it crosses the box."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.2 * len(maps), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(maps)))
    for ax, (name, m) in zip(axes, maps.items(), strict=True):
        J, K = np.meshgrid(m["Jl"] * 1e3, m["k"])
        cs = ax.contourf(J, K, m["values"], levels=20, cmap="viridis")
        if m["values"].min() < 1 < m["values"].max():
            ax.contour(J, K, m["values"], levels=[1.0], colors="w", linewidths=1.5)
        c = certs[name]
        w = c.worst if what == "criterion" or c.induced_norm_worst is None else c.induced_norm_worst
        if isinstance(w, dict):
            ax.plot(w["Jl"] * 1e3, w["k"], "rx", ms=10, mew=2)
        fig.colorbar(cs, ax=ax)
        ax.set(xlabel="J_l (1e-3 kg m^2)", ylabel="k (N m / rad)", title=name)
    return fig


def figure_worst_curves(prob: Problem, laws: dict[str, Any], certs: dict[str, RobustCertificate],
                        pset: ParametricPlantSet) -> list[tuple[str, Any]]:
    """``|Q(1 - HG)|`` against frequency on the nominal loop and at the certificate's worst parameters, one figure
    per filter law (:func:`workbench.plots.criterion_response`)."""
    from ..plots import criterion_response

    nominal = pset.plant(Jl=_f(prob, "servo.Jl"), k=_f(prob, "servo.k"))
    out = []
    for name, op in laws.items():
        c = certs[name]
        if not op.tags().learning_filter or not isinstance(c.worst, dict):
            continue
        worst = pset.plant(**c.worst)
        out.append((name, criterion_response({"nominal": nominal, f"worst: {worst.name}": worst}, op.filter_,
                                             q_filter=op.q_filter_, title=f"{name}: |Q(1 - HG)|")))
    return out


def _row(name: str, c: RobustCertificate) -> dict[str, Any]:
    return {"design": name, **{k: v for k, v in c.as_row().items() if k != "design"}}


def check(problem: Problem | None = None) -> list[dict]:
    """``workbench check robust_servo``: per design the certificate of its frequency criterion over the box
    (``sampling+lipschitz``), for NOILC (no filter) its induced norm over the nominal and the vertices
    (``members``). Rows: :meth:`RobustCertificate.as_row` (``value, margin, method, worst, state`` ...)."""
    prob = _problem(problem)
    pset = plant_set(prob)
    laws = designs(prob, pset)
    return [_row(n, c) for n, c in certificates(prob, laws, pset, lifted=False).items()]


def build_report(out_root: Path | str | None = None, problem: Problem | str | Path | None = None) -> Path:
    """Write the ``robust`` report under ``out_root`` (default ``reports/out``); returns its folder.
    ``numbers.json`` keys: ``box``, ``certificates`` (per design), ``brute_force`` (per design and quantity)."""
    from ..reporting import OUT_DIR, Report, markdown_table

    prob = _problem(problem)
    rep = Report(REPORT, title="Robust certificates: the two-mass servo over a box of load inertia and belt stiffness",
                 out_root=OUT_DIR if out_root is None else Path(out_root))
    t0 = time.perf_counter()
    pset = plant_set(prob)
    laws = designs(prob, pset)
    rep.timings["design"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    certs = certificates(prob, laws, pset, lifted=True)
    rep.timings["certificates"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    n, nn = int(prob.get("certificate.brute_n")), int(prob.get("certificate.brute_norm_n"))
    crit_maps = {name: brute_force(pset, op, n) for name, op in laws.items() if op.tags().learning_filter}
    norm_maps = {name: brute_force(pset, op, nn, "induced_norm") for name, op in laws.items()}
    rep.timings["brute_force"] = time.perf_counter() - t0

    (jl0, jl1), (k0, k1) = pset.ranges["Jl"], pset.ranges["k"]
    Jl, k = _f(prob, "servo.Jl"), _f(prob, "servo.k")
    N = int(prob.get("certificate.N"))
    rep.section("What this report shows", f"""
The flexible two-mass servo of `problems/two_mass_servo.toml` in its PID loop at {1 / _f(prob, 'servo.T'):g} Hz,
learning at the reference, with the load inertia `J_l` in [{jl0:.4g}, {jl1:.4g}] kg m^2 (nominal {Jl:.4g}) and the
belt stiffness `k` in [{k0:.4g}, {k1:.4g}] N m/rad (nominal {k:.4g}): these ranges are **assumptions**
(`problems/robust_servo.toml`, `[uncertainty]`). Each law is designed on the nominal loop; `workbench.robust_criterion`
then gives, over the whole box, the worst frequency criterion `sup |Q(1 - HG)|` (long-trial monotone convergence of
the input's distance to its limit) and the worst induced norm of the lifted trial-to-trial map over the trial of
N = {N} samples (monotone convergence on that trial), each with its bound, where it is reached and its verdict
(`converges` / `marginal` / `fails`, tolerance {next(iter(certs.values())).tolerance:g} around 1).

**How the bound is computed** (`sampling+lipschitz`): the criterion on a {pset.n_samples} x {pset.n_samples} grid of the
box (the four vertices included), a bounded Powell search at the best sample, then branch and bound: a cell is split
while its Lipschitz bound (the mean of its corners plus half the slope times its width) exceeds the best value found by
more than {pset.gap:g}. **Assumption** (not proven): along each parameter, the criterion's slope is at most
{pset.safety:g} x the largest slope seen between neighbouring samples. The criterion is not claimed convex in the
parameters, so the vertices alone are not claimed to decide.
""")
    rows = []
    for name, c in certs.items():
        rows.append([name, c.criterion, c.value, c.margin, c.bound_error, c.method, _worst(c.worst), c.state,
                     c.induced_norm, _worst(c.induced_norm_worst), c.induced_norm_state, len(c.per_member)])
    rep.section("Certificates", markdown_table(
        ["design", "criterion", "worst (bound)", "margin", "bound - best found", "method", "worst at", "state",
         "worst induced norm (bound)", "its worst at", "monotone on the trial", "plants evaluated"], rows))
    brows, ok = [], True
    for name, c in certs.items():
        for what, maps, bound, grid in (("sup |Q(1 - HG)|", crit_maps, c.value if c.criterion != "induced norm" else None, n),
                                        ("induced norm", norm_maps, c.induced_norm, nn)):
            if name not in maps or bound is None:
                continue
            m = maps[name]
            ok &= m["max"] <= bound + 1e-12
            brows.append([name, what, f"{grid} x {grid}", m["max"], _worst(m["argmax"]), bound,
                          "yes" if m["max"] <= bound + 1e-12 else "NO"])
    rep.section("Brute-force check", "Each quantity on a dense grid of the box (exact H-infinity norms; the lifted maps"
                " through the pipeline's own check): its maximum must not exceed the certificate's bound"
                f" ({'it does not, for every design' if ok else 'VIOLATED: see the table'}).\n\n"
                + markdown_table(["design", "quantity", "grid", "brute-force max", "at", "certificate", "max <= bound"], brows))
    rep.section("Findings", _findings(prob, certs, pset))
    rep.figure("criterion_map", figure_criterion_map(crit_maps, certs, "criterion"),
               "sup |Q(1 - HG)| over the box (brute-force grid); x: the certificate's worst point; white: level 1")
    rep.figure("induced_norm_map", figure_criterion_map(norm_maps, certs, "induced_norm"),
               f"Induced norm of the lifted map (N = {N}) over the box; x: the certificate's worst point; white: level 1")
    for name, fig in figure_worst_curves(prob, laws, certs, pset):
        rep.figure(f"worst_{name}", fig, f"{name}: |Q(1 - HG)| on the nominal loop and at the worst parameters")
    rep.numbers["box"] = {"Jl": [jl0, jl1], "k": [k0, k1], "nominal": {"Jl": Jl, "k": k}, "N": N}
    rep.numbers["certificates"] = {name: _row(name, c) for name, c in certs.items()}
    rep.numbers["brute_force"] = {name: {"criterion": crit_maps[name]["max"] if name in crit_maps else None,
                                         "induced_norm": norm_maps[name]["max"]} for name in laws}
    return rep.write()


def _findings(prob: Problem, certs: dict[str, RobustCertificate], pset: ParametricPlantSet) -> str:
    """The report's findings in words, every number from the certificates."""
    lines = []
    corner = [n for n, c in certs.items() if isinstance(c.worst, dict)
              and all(any(abs(c.worst[p] - e) <= 1e-12 * abs(e) for e in pset.ranges[p]) for p in pset.ranges)]
    if corner:
        lines.append(f"- The worst case found lies at a vertex of the box for {', '.join(corner)}: an observation from"
                     " the samples, not a proof that the vertices decide (the bound covers the whole box).")
    for n, c in certs.items():
        if c.state == "converges":
            lines.append(f"- {n}: certified over the box under the assumption stated (the Lipschitz slope bound, not"
                         f" proven), {c.criterion} <= {c.value:.4g} (margin {c.margin:.3g}; the"
                         f" worst member found reaches {c.sampled_max:.4g}, so the bound's slack is {c.bound_error:.3g}).")
        elif c.state == "fails":
            lines.append(f"- {n}: a member of the box ({_worst(c.worst)}) reaches {c.criterion} = {c.sampled_max:.4g}"
                         f" > 1: `fails` is attained by a plant, not an artefact of the bound.")
        else:
            lines.append(f"- {n}: marginal, the bound {c.value:.4g} and the worst member found {c.sampled_max:.4g}"
                         " leave the verdict open within the tolerance.")
        if c.induced_norm is not None and c.criterion != "induced norm":
            lines.append(f"  Its worst induced norm over the {c.N}-sample trial: {c.induced_norm:.4g}"
                         f" ({c.induced_norm_state}).")
    return "\n".join(lines)


def _worst(w: Any) -> str:
    if w is None:
        return "-"
    return w if isinstance(w, str) else ", ".join(f"{k} = {v:.4g}" for k, v in w.items())
