"""workbench.robust: robust certificates against independent references.

* the parametric certificate against brute-force sampling of the box with a CLOSED FORM of the criterion: for
  G(z) = b / (z - a) and H(z) = g z, |1 - H G| = |(1 - g b) z - a| / |z - a| is a ratio of two affine functions of
  cos w on the unit circle, so its supremum is at w = 0 or w = pi: max(|1 - g b - a| / (1 - a), |1 - g b + a| / (1 + a));
* several models: the max of learning_criterion per member, computed separately;
* the induced norm: numpy.linalg.norm(I - G_m L0, 2) of each member's dense lifted map;
* verdicts near 1 from the same closed form; bad input.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import workbench as wb
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    NotDesignedError,
    OutOfRangeError,
    TimeDomainError,
    UnstableSystemError,
)
from workbench.robust import ParametricPlantSet, certificates_from_rows, robust_criterion
from workbench.verdict import MARGIN

DT = 0.01


def first_order(a: float, b: float, name: str = "") -> wb.Plant:
    return wb.Plant.from_tf([b], [1.0, -a], dt=DT, name=name)


def closed_form(a, b, g):
    """sup_w |1 - g z b / (z - a)| on |z| = 1 (the module docstring): reached at w = 0 or w = pi."""
    gb = g * b
    return np.maximum(np.abs(1 - gb - a) / (1 - a), np.abs(1 - gb + a) / (1 + a))


def p_filter(g: float) -> wb.LearningFilter:
    return wb.LearningFilter.from_fir([g], lead=1, dt=DT)  # H(z) = g z


def test_closed_form_is_the_criterion():
    """The reference itself, against SLICOT's H-infinity norm at a few points (so the brute force below is sound)."""
    for a, b in ((0.2, 0.8), (0.6, 1.2), (0.4, 1.0)):
        got = wb.learning_criterion(first_order(a, b), p_filter(0.5)).value
        assert got == pytest.approx(float(closed_form(a, b, 0.5)), rel=1e-9)


def test_parametric_certificate_bounds_a_40x40_brute_force():
    """The box a in [0.2, 0.6], b in [0.8, 1.2]: the brute-force max over a 40 x 40 grid (closed form, vertices
    included, which is where this criterion peaks) is <= the certificate, and the certificate exceeds it by at
    most the branch and bound's gap (its stated bound_error <= gap, and the sampled max is a member's value)."""
    pset = ParametricPlantSet(first_order, {"a": (0.2, 0.6), "b": (0.8, 1.2)}, n_samples=5, gap=0.02)
    cert = robust_criterion(pset, p_filter(0.5))
    A, B = np.meshgrid(np.linspace(0.2, 0.6, 40), np.linspace(0.8, 1.2, 40))
    brute = float(closed_form(A, B, 0.5).max())
    assert cert.method == "sampling+lipschitz" and cert.criterion == "sup |Q(1 - HG)|"
    assert brute <= cert.value + 1e-12
    assert cert.value - brute <= pset.gap + 1e-9
    assert 0 <= cert.bound_error <= pset.gap
    assert cert.sampled_max == pytest.approx(brute, rel=1e-9)  # the worst vertex was sampled
    assert cert.worst == pytest.approx({"a": 0.6, "b": 0.8})
    assert cert.state == "converges" and cert.margin == pytest.approx(1 - cert.value)
    assert "Lipschitz, not proven" in cert.assumption and len(cert.per_member) <= pset.max_evaluations
    # every member evaluated agrees with the closed form (the per-member rows are real evaluations)
    for r in cert.per_member[:10]:
        assert r["criterion"] == pytest.approx(float(closed_form(r["a"], r["b"], 0.5)), rel=1e-9)


def test_parametric_interior_peak_is_found_and_bounded():
    """b(s) = 1 + 0.5 sin(3 s) peaks inside s in [0, 2] (at g b smallest, s = pi/2): a dense closed-form sweep
    (20001 points) is <= the certificate, within its gap 1e-3; a fixed parameter (lo == hi) is not an axis."""
    def build(a, s):
        return first_order(a, 1.0 + 0.5 * np.sin(3 * s))

    pset = ParametricPlantSet(build, {"a": (0.5, 0.5), "s": (0.0, 2.0)}, n_samples=5, gap=1e-3)
    assert pset.free == ["s"]
    cert = robust_criterion(pset, p_filter(0.5))
    s = np.linspace(0.0, 2.0, 20001)
    brute = float(closed_form(0.5, 1.0 + 0.5 * np.sin(3 * s), 0.5).max())
    assert brute <= cert.value + 1e-12 and cert.value - brute <= 1e-3 + 1e-9
    assert cert.worst["s"] == pytest.approx(np.pi / 2, abs=2e-3)


def test_members_equal_the_max_of_the_separate_criteria_and_name_the_worst():
    plants = [first_order(0.3, 1.0, "light"), first_order(0.6, 0.8, "heavy"), first_order(0.45, 1.1, "mid")]
    H = p_filter(0.5)
    separate = [wb.learning_criterion(p, H).value for p in plants]
    cert = robust_criterion(plants, H)
    assert cert.method == "members" and cert.value == max(separate) and cert.bound_error == 0.0
    assert cert.worst == plants[int(np.argmax(separate))].name == "heavy"
    assert [r["criterion"] for r in cert.per_member] == separate
    assert cert.value == pytest.approx(float(closed_form(0.6, 0.8, 0.5)), rel=1e-9)


def test_induced_norm_worst_case_against_dense_norms():
    """A designed P-type law (N = 40): the worst induced norm is the max over the members of
    numpy.linalg.norm(I - G_m L0, 2), G_m each member's own lifted matrix; L0 = p I checked independently."""
    model = first_order(0.5, 1.0, "model")
    N, p = 40, 0.6
    op = wb.PType(gain=p).design(wb.lift(model, N))
    L0 = op.lifted_matrices()[0]
    np.testing.assert_allclose(L0, p * np.eye(N))  # the lifted P-type law, from its definition
    plants = [model, first_order(0.3, 1.3, "stiff"), first_order(0.7, 0.7, "soft")]
    dense = [np.linalg.norm(np.eye(N) - wb.lift(m, N).G @ (p * np.eye(N)), 2) for m in plants]
    cert = robust_criterion(plants, op)
    assert cert.induced_norm == pytest.approx(max(dense), rel=1e-10)
    assert cert.induced_norm_worst == plants[int(np.argmax(dense))].name
    assert cert.N == N and cert.induced_norm_state == ("converges" if max(dense) < 1 - MARGIN else "fails")
    # the frequency criterion of its filter (g z with g = p) on each member, by the closed form
    assert cert.value == pytest.approx(max(float(closed_form(m_a, m_b, p)) for m_a, m_b in
                                           ((0.5, 1.0), (0.3, 1.3), (0.7, 0.7))), rel=1e-9)


def test_verdict_near_one_is_marginal():
    """a = 0.5, b = 1: the closed form is |1 - g - 0.5| / 0.5 at w = 0, = 1 at g = 1; g = 1 + 1e-7 gives
    1 + 2e-7 (within MARGIN = 1e-6: marginal), g = 1.01 gives 1.02 (fails), g = 0.9 gives 0.8 (converges)."""
    plants = [first_order(0.5, 1.0, "edge"), first_order(0.3, 0.9, "inner")]
    for g, state in ((1 + 1e-7, "marginal"), (1.01, "fails"), (0.9, "converges")):
        cert = robust_criterion(plants, p_filter(g))
        assert cert.value == pytest.approx(max(float(closed_form(0.5, 1.0, g)), float(closed_form(0.3, 0.9, g))),
                                           rel=1e-9, abs=1e-12)
        assert cert.state == state, (g, cert.value)
    # a wider tolerance makes 1.02 marginal too
    assert robust_criterion(plants, p_filter(1.01), tolerance=0.05).state == "marginal"


def test_bad_input_is_refused_with_a_clear_error():
    H = p_filter(0.5)
    with pytest.raises(ArgumentError, match="empty"):
        robust_criterion([], H)
    with pytest.raises(TimeDomainError, match=r"'slow' has dt = 0.02 s.*'fast'"):
        robust_criterion([first_order(0.5, 1.0, "fast"), wb.Plant.from_tf([1.0], [1.0, -0.5], dt=0.02, name="slow")], H)
    with pytest.raises(UnstableSystemError, match=r"member 'runaway' is unstable"):
        robust_criterion([first_order(0.5, 1.0, "ok"), first_order(1.2, 1.0, "runaway")], H)
    with pytest.raises(OutOfRangeError, match=r"ranges\['k'\] = \(2, 1\) has lo > hi"):
        ParametricPlantSet(first_order, {"a": (0.2, 0.6), "k": (2.0, 1.0)})
    with pytest.raises(UnstableSystemError, match=r"member 'a = 1\.1, b = 1' is unstable"):
        robust_criterion(ParametricPlantSet(first_order, {"a": (0.5, 1.1), "b": (1.0, 1.0)}, n_samples=2), H)
    with pytest.raises(ArgumentTypeError, match="H must be"):
        robust_criterion([first_order(0.5, 1.0)], "P-type")
    with pytest.raises(ArgumentTypeError, match="plants must be a sequence"):
        robust_criterion(first_order(0.5, 1.0), H)
    with pytest.raises(NotDesignedError, match="not designed"):
        robust_criterion([first_order(0.5, 1.0)], wb.PType(gain=0.5))
    with pytest.raises(OutOfRangeError, match="n_samples"):
        ParametricPlantSet(first_order, {"a": (0.2, 0.6)}, n_samples=1)
    with pytest.raises(ArgumentTypeError, match="build must be a callable"):
        ParametricPlantSet(3, {"a": (0.2, 0.6)})


PROBLEM = """
[problem]
name = "robust_small"
title = "a small plant set"
paper = "none"

[plant]
num = [0.5]
den = [1.0, -0.5]
dt = 0.01

[[plant_set]]
name = "heavy"
num = [0.4]
den = [1.0, -0.6]
dt = 0.01

[[plant_set]]
name = "light"
num = [0.6]
den = [1.0, -0.3]
dt = 0.01

[trial]
N = 30
n_trials = 3

[reference]
kind = "step"
value = 1.0

[[design]]
name = "P"
kind = "PType"
p = 0.8

[sources]
"plant" = "assumed"
"plant_set" = "assumed"
"trial" = "assumed"
"reference" = "assumed"
"design" = "assumed"
"""


def test_problem_set_and_workbench_check(tmp_path, capsys):
    """A problem with a [[plant_set]]: robust_criterion(problem, op) covers the model and the members (the exact
    criteria of G = b / (z - a) with H = p z, by the closed form), and `workbench check --json` carries the same
    certificate under the new key "robust" (the rows' keys unchanged)."""
    from workbench.cli import main
    from workbench.designs import design_cases
    from workbench.problems import load_problem

    path = tmp_path / "robust_small.toml"
    path.write_text(PROBLEM)
    problem = load_problem(path)
    case = design_cases(problem)[0]
    cert = robust_criterion(problem, case.operator)
    expect = {"model": closed_form(0.5, 0.5, 0.8), "heavy": closed_form(0.6, 0.4, 0.8), "light": closed_form(0.3, 0.6, 0.8)}
    assert [r["plant"] for r in cert.per_member] == ["model", "heavy", "light"]
    assert cert.value == pytest.approx(float(max(expect.values())), rel=1e-9)
    assert cert.worst == max(expect, key=expect.get)
    assert main(["check", str(path), "--json", "--no-run"]) == 0
    out = json.loads(capsys.readouterr().out)
    (row,) = out["robust"]
    assert row["value"] == pytest.approx(cert.value, rel=1e-12) and row["worst"] == cert.worst
    assert row["induced_norm"] == pytest.approx(cert.induced_norm, rel=1e-9) and row["members"] == 3
    assert certificates_from_rows(out["rows"])[0].value == pytest.approx(cert.value, rel=1e-12)
    assert main(["check", str(path), "--no-run"]) == 0
    text = capsys.readouterr().out
    assert "robust certificates" in text and "members" in text


def test_frf_discs_against_random_plants_inside_the_discs():
    """Two measured data sets of known plants, each with a disc of radius r(w) = 0.05 |G(w)|: at every measured
    point, 720 plants G + r e^{j phi} on the disc's edge (the farthest points; the interior is nearer 1 - HG's
    maximum) give a brute-force max <= the certificate's attained value and within 1e-4 of it (720 angles: a
    phase error <= pi/720, a cosine deficit <= r |H| (1 - cos(pi/720)) < 1e-5 r |H|); the between-points value is
    >= the exact criterion of each plant (inside its discs); the worst names the right data set."""
    from workbench.frf import MeasuredFRF

    H = p_filter(0.5)
    w = np.linspace(0.0, np.pi / DT, 200)
    plants = [first_order(0.6, 0.8, "heavy"), first_order(0.3, 1.0, "light")]
    data = [MeasuredFRF.from_plant(p, w, radius=0.05 * np.abs(p.frequency_response(w)[:, 0, 0]), name=p.name)
            for p in plants]
    cert = robust_criterion(data, H)
    assert cert.method == "frf-discs"
    phi = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    hz = 0.5 * np.exp(1j * w * DT)  # H(e^{jwT}) = g z
    brute = []
    for d in data:
        G = d.response[:, 0, 0][:, None] + d.radius[:, None] * np.exp(1j * phi)[None, :]
        brute.append(float(np.max(np.abs(1.0 - hz[:, None] * G))))
    assert cert.sampled_max == pytest.approx(max(brute), abs=1e-4) and max(brute) <= cert.sampled_max + 1e-12
    assert cert.worst == data[int(np.argmax(brute))].name
    for p in plants:
        assert wb.learning_criterion(p, H).value <= cert.value
    # the upper value from the brute-force disc maxima by the Lipschitz rule written out (L = 2 x the largest slope
    # between neighbouring points; the peak between two points (f_k + f_k+1)/2 + L dw/2; the band edges f + L gap)
    bounds = []
    for d in data:
        G = d.response[:, 0, 0][:, None] + d.radius[:, None] * np.exp(1j * phi)[None, :]
        fb = np.max(np.abs(1.0 - hz[:, None] * G), axis=1)
        dw = np.diff(w)
        L = 2.0 * np.max(np.abs(np.diff(fb)) / dw)
        bounds.append(max(fb.max(), np.max(0.5 * (fb[:-1] + fb[1:]) + 0.5 * L * dw), fb[0] + L * w[0],
                          fb[-1] + L * (np.pi / DT - w[-1])))
    assert cert.value == pytest.approx(max(bounds), abs=1e-4) and "disc" in cert.assumption


# ---------------------------------------------------------------------------- the study (problems/robust_servo.toml)
@pytest.fixture(scope="module")
def servo():
    from workbench.problems import load_problem

    return load_problem("robust_servo")


def test_study_servo_is_the_two_mass_servo_loop(servo):
    """servo_plant(Jl, k) at the heavier load of problems/two_mass_servo.toml is that file's true plant in its PID
    loop (the matrices written out there, through the problem's own ClosedLoop): the same response at 50 points."""
    from workbench.problems import load_problem
    from workbench.studies.robust import servo_plant

    tm = load_problem("two_mass_servo")
    true = tm.verification_plants(1e-3)[0].plant
    mine = servo_plant(servo, tm.get("two_mass.Jl_true"), tm.get("two_mass.k"))
    w = np.linspace(1.0, np.pi / 1e-3 * 0.99, 50)
    np.testing.assert_allclose(mine.frequency_response(w), true.frequency_response(w), rtol=1e-9, atol=1e-12)


def test_study_p_type_certificate_bounds_a_brute_force_of_the_box(servo):
    """The P-type filter's certificate over the problem's (Jl, k) box against an 8 x 8 brute force of exact
    H-infinity norms: max <= value, value - max <= gap + the grid's resolution (the B&B's best sample exceeds
    no grid point by more than what an 8 x 8 grid misses; stated: 0.01)."""
    from workbench.studies.robust import brute_force, plant_set

    pset = plant_set(servo)
    G0 = pset.plant(Jl=servo.get("servo.Jl"), k=servo.get("servo.k"))
    op = wb.PType(gain=servo.get("ptype.gain"),
                  q_filter={"cutoff": servo.get("ptype.q_cutoff"), "order": servo.get("ptype.q_order"),
                            "zero_phase": True}).design(wb.lift(G0, 50))
    cert = robust_criterion(pset, op.filter_, q_filter=op.q_filter_)
    bf = brute_force(pset, op, 8)
    assert bf["max"] <= cert.value + 1e-12
    assert cert.value - bf["max"] <= pset.gap + 0.01
    assert cert.state == ("converges" if cert.value < 1 - MARGIN else "marginal")


@pytest.mark.slow
def test_study_report_certificates_bound_their_brute_force(tmp_path):
    """The whole report (minutes: every design's certificate with the lifted maps, 30 x 30 and 8 x 8 brute forces):
    every brute-force maximum is <= its certificate, within the certificate's gap plus the grid's resolution."""
    from workbench.studies.robust import build_report

    out = build_report(tmp_path)
    numbers = json.loads((out / "numbers.json").read_text())
    for name, cert in numbers["certificates"].items():
        bf = numbers["brute_force"][name]
        if bf["criterion"] is not None and cert["criterion"] != "induced norm":
            assert bf["criterion"] <= cert["value"] + 1e-12 and cert["value"] - bf["criterion"] <= 0.05, name
        assert bf["induced_norm"] <= cert["induced_norm"] + 1e-12, name
    assert "Brute-force check" in (out / "report.md").read_text().replace("\\-", "-")


def test_parametric_induced_norm_bounds_a_brute_force_of_dense_norms():
    """A designed P-type law (N = 30) over the box a in [0.2, 0.6], b in [0.8, 1.2]: the worst induced norm bound is
    >= numpy.linalg.norm(I - p G(a, b), 2) on a 15 x 15 grid (each member's own dense lifted matrix), and within
    the gap plus what a 15 x 15 grid can miss (0.01, the norm's slope times half a grid step is below it here)."""
    N, p = 30, 0.5
    op = wb.PType(gain=p).design(wb.lift(first_order(0.4, 1.0), N))
    pset = ParametricPlantSet(first_order, {"a": (0.2, 0.6), "b": (0.8, 1.2)}, n_samples=4, gap=0.01)
    cert = robust_criterion(pset, op)
    brute = max(np.linalg.norm(np.eye(N) - wb.lift(first_order(a, b), N).G * p, 2)
                for a in np.linspace(0.2, 0.6, 15) for b in np.linspace(0.8, 1.2, 15))
    assert brute <= cert.induced_norm + 1e-12
    assert cert.induced_norm - brute <= 0.01 + 0.01
    assert cert.induced_norm_state == "converges" and cert.N == N


# ---------------------------------------------------------------------------- review of issue 15 (items 1-3, 5, 8, 9)
def _sine_build(a, s):
    return first_order(a, 1.0 + 0.5 * np.sin(3 * s))


def _sine_brute(a=0.3, g=0.5):
    s = np.linspace(0.0, 2.0, 20001)
    return float(closed_form(a, 1.0 + 0.5 * np.sin(3 * s), g).max())


def test_budget_cut_mid_split_keeps_the_cell_bound():
    """One axis, the two end points only and a budget of 2: the split's midpoint cannot be evaluated, so the bound
    is that of the one cell [0, 2], written out from the closed form: (f0 + f1)/2 + safety/2 |f1 - f0| (the cell
    must not be dropped: the best sample alone would be reported as exact)."""
    pset = ParametricPlantSet(_sine_build, {"a": (0.3, 0.3), "s": (0.0, 2.0)}, n_samples=2, gap=1e-4,
                              max_evaluations=2, local_evaluations=0)
    cert = robust_criterion(pset, p_filter(0.5))
    f0, f1 = (float(closed_form(0.3, 1.0 + 0.5 * np.sin(3 * s), 0.5)) for s in (0.0, 2.0))
    assert cert.value == pytest.approx(0.5 * (f0 + f1) + 0.5 * pset.safety * abs(f1 - f0), rel=1e-9)
    assert cert.sampled_max == pytest.approx(max(f0, f1), rel=1e-9) and cert.bound_error > 0.02
    assert "budget ran out" in cert.assumption


@pytest.mark.parametrize("budget", [9, 10, 11, 14])
def test_budget_cuts_still_bound_the_brute_force(budget):
    """Budgets that run out during the splits (3-point grid, a short local search): the bound reached is still
    >= the dense closed-form sweep."""
    pset = ParametricPlantSet(_sine_build, {"a": (0.3, 0.3), "s": (0.0, 2.0)}, n_samples=3, gap=1e-4,
                              max_evaluations=budget, local_evaluations=1)
    cert = robust_criterion(pset, p_filter(0.5))
    assert len(cert.per_member) == budget and cert.value >= _sine_brute() - 1e-12


@pytest.mark.parametrize(("n", "local"), [(2, 3), (3, 3)])
def test_local_search_samples_steeper_than_the_grid_raise_the_slopes(n, local):
    """Few grid points and a short Powell search: the search finds values above the grid cells' Lipschitz bounds
    (the grid's slopes are too small). Those samples must raise the slopes (and the branch and bound go on), so
    the certificate is >= the dense closed-form sweep and within its gap of it."""
    pset = ParametricPlantSet(_sine_build, {"a": (0.3, 0.3), "s": (0.0, 2.0)}, n_samples=n, gap=1e-4,
                              local_evaluations=local)
    cert = robust_criterion(pset, p_filter(0.5))
    brute = _sine_brute()
    assert brute <= cert.value + 1e-12 and cert.value - brute <= 1e-4 + 1e-9
    assert "slopes were raised" in cert.assumption


def test_no_local_search_is_allowed():
    """local_evaluations = 0: no Powell search (scipy cannot run one with maxfev = 0); grid and branch and bound
    alone, against the 40 x 40 closed-form brute force of the first test."""
    pset = ParametricPlantSet(first_order, {"a": (0.2, 0.6), "b": (0.8, 1.2)}, n_samples=5, gap=0.02,
                              local_evaluations=0)
    cert = robust_criterion(pset, p_filter(0.5))
    A, B = np.meshgrid(np.linspace(0.2, 0.6, 40), np.linspace(0.8, 1.2, 40))
    brute = float(closed_form(A, B, 0.5).max())
    assert brute <= cert.value + 1e-12 and cert.value - brute <= pset.gap + 1e-9


def test_tiny_parameters_are_distinct_plants():
    """Parameters below 1e-15 are distinct points of the box (a cache keyed on rounded values merged them: one
    plant, zero slopes, a false exact bound). b = 0.5 + s 1e15 for s in [0, 4e-16]: b in [0.5, 0.9]; the
    certificate is >= the closed form at both ends."""
    def build(s):
        return first_order(0.5, 0.5 + s * 1e15)

    pset = ParametricPlantSet(build, {"s": (0.0, 4e-16)}, n_samples=3)
    assert pset.plant(s=0.0) is not pset.plant(s=4e-16)
    cert = robust_criterion(pset, p_filter(0.5))
    ends = [float(closed_form(0.5, b, 0.5)) for b in (0.5, 0.9)]
    assert cert.value >= max(ends) - 1e-12 and cert.sampled_max == pytest.approx(max(ends), rel=1e-9)


def test_mimo_data_with_a_radius_is_not_failed_by_its_upper_bound():
    """Square MIMO data G_k = g_k I (g = 1 + 0.05 cos wT), H = diag(0.1, 0.9), disc radius 0.2: the exact worst
    case over the ball sigma(Delta) <= r at each point is max_x ||M x|| + r ||H x|| (M = I - G H; a rank-one Delta
    of norm r attains it; M, H real diagonal, so a sweep of the real unit vectors is exact), about 0.93 < 1. The
    disc bound sigma(M) + sigma(H) r (1.075) is an upper bound only: the certificate's attained end must not
    exceed the true worst case nor fall below the nominal value, and the state is marginal (bound above 1, no
    member reaching 1), not fails."""
    from workbench.frf import MeasuredFRF

    w = np.linspace(0.0, np.pi / DT, 50)
    g = 1.0 + 0.05 * np.cos(w * DT)
    rows = [wb.LearningFilter.from_fir([[0.1], [0.0]], 0, DT), wb.LearningFilter.from_fir([[0.0], [0.9]], 0, DT)]
    data = MeasuredFRF(w, np.eye(2)[None] * g[:, None, None] + 0j, DT, radius=np.full(50, 0.2), name="d")
    cert = robust_criterion([data], rows)
    th = np.linspace(0.0, np.pi / 2, 20001)
    truth = max(float(np.max(np.hypot((1 - 0.1 * gk) * np.cos(th), (1 - 0.9 * gk) * np.sin(th))
                             + 0.2 * np.hypot(0.1 * np.cos(th), 0.9 * np.sin(th)))) for gk in g)
    assert truth < 1 - MARGIN < 1 + MARGIN < cert.value
    assert cert.sampled_max <= truth + 1e-12
    # at least the nominal sigma(M) = max(1 - 0.1 g, |1 - 0.9 g|) (the measured response itself is a member)
    assert cert.sampled_max >= float(np.max(np.maximum(1 - 0.1 * g, np.abs(1 - 0.9 * g)))) - 1e-12
    assert cert.state == "marginal"


def test_mixed_set_with_an_operator_says_the_induced_norm_is_not_certified():
    """A plant and FRF data with a designed P-type law: the data have no lifted trial, so no induced norm over the
    set; the certificate says so (the frequency criterion still equals the per-member maximum)."""
    from workbench.frf import MeasuredFRF

    model = first_order(0.5, 1.0, "model")
    op = wb.PType(gain=0.5).design(wb.lift(model, 30))
    w = np.linspace(0.0, np.pi / DT, 100)
    data = MeasuredFRF.from_plant(first_order(0.3, 1.0), w, name="data")
    cert = robust_criterion([model, data], op)
    assert cert.induced_norm is None and "no induced norm is certified" in cert.assumption
    assert cert.value == pytest.approx(max(wb.learning_criterion(model, op.filter_).value,
                                           wb.learning_criterion(data, op.filter_).value), rel=1e-12)
