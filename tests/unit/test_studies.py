"""The paper studies as package API: the registry, Suzuki's gain rule and Table 3, the Kim-Bien conventions,
and the ``check`` rows of the studies, against independent references (python-control pole placement and
frequency responses, closed forms, the printed Table 3, numpy linear algebra)."""

from __future__ import annotations

import json
import subprocess
import sys

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla

import workbench as wb
from tests.reference import dense_sup
from workbench import servo
from workbench.exceptions import ArgumentError, ArgumentTypeError, ChoiceError, DimensionError, OutOfRangeError
from workbench.problems import known_problems, load_problem
from workbench.servo import DCMotorJoint
from workbench.studies import STUDIES, build_reports, report_names, study_for_problem

PERIODS = (0.002, 0.012, 0.030)


# ---------------------------------------------------------------------------- the registry
def test_registry_names_order_and_problems():
    assert report_names() == ["kim_bien", "suzuki_stability", "noilc", "suzuki_arm", "wang_chen", "basis_functions",
                              "point_to_point", "measured_frf", "robust", "frf_design"]
    assert all(name == s.name for name, s in STUDIES.items())
    covered = [p for s in STUDIES.values() for p in s.problems]
    assert len(covered) == len(set(covered))  # a problem belongs to one study
    shipped = known_problems()
    for s in STUDIES.values():
        assert s.problems and all(p in shipped for p in s.problems), s
        assert s.module.startswith("workbench.studies.")
    # every shipped study problem (no [[design]] entries) is covered by a study, and only those
    for name in shipped:
        has_designs = bool(load_problem(name).get("design", []))
        assert (study_for_problem(name) is None) == has_designs, name
    assert study_for_problem("suzuki_joint").name == "suzuki_stability"
    assert study_for_problem("wang_chen_nmp3").name == "wang_chen"
    assert study_for_problem("suzuki_stability") is STUDIES["suzuki_stability"]
    with pytest.raises(ArgumentTypeError, match="study_for_problem: name"):
        study_for_problem(3)
    with pytest.raises(ChoiceError, match="unknown report"):
        build_reports(["nonsense"])


def test_importing_the_registry_loads_nothing_heavy():
    code = ("import sys, workbench.studies as s; heavy = ['matplotlib', 'casadi', 'cvxpy', 'markdown',"
            " 'workbench.studies.kim_bien', 'workbench.reporting']; print([m for m in heavy if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_study_modules_load_lazily_with_check_and_report():
    for s in STUDIES.values():
        mod = s.load()
        assert callable(mod.check) and callable(mod.build_report) and mod.__name__ == s.module


def test_cli_never_imports_reports(tmp_path):
    """``workbench check`` from a directory outside the repository, with ``reports`` unimportable."""
    code = ("import sys, builtins; real = builtins.__import__\n"
            "def guard(name, *a, **k):\n"
            "    if name == 'reports' or name.startswith('reports.'): raise ImportError('reports/ imported')\n"
            "    return real(name, *a, **k)\n"
            "builtins.__import__ = guard\n"
            "from workbench.cli import main; sys.exit(main(['check', 'suzuki_joint', '--json']))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)["rows"]
    assert {r["design"] for r in rows} == {"position, eq. (21)", "position + velocity, eq. (28)"}


# ---------------------------------------------------------------------------- the gain rule
@pytest.fixture(scope="module")
def motor():
    return DCMotorJoint(**load_problem("suzuki_joint").get("motor"))


@pytest.mark.parametrize("T", PERIODS)
def test_gain_rule_against_python_control_pole_placement(motor, T):
    """The design model G' has states = outputs (angle, velocity), so its output gains are the state
    feedback that control.place computes for the poles exp(s T) of s^2 + 480 s + 40000."""
    Kp, Kv = servo.suzuki_gains(motor, T)
    s = np.roots([1.0, 2 * servo.SUZUKI_ZETA * servo.SUZUKI_WN, servo.SUZUKI_WN**2])
    np.testing.assert_allclose(np.sort(s), [-372.665, -107.335], atol=1e-3)  # the documented constants
    Gc = motor.with_(inertia_factor=1.0).plant(inductance=False)
    sysd = ct.c2d(ct.ss(Gc.A, Gc.B, np.eye(2), np.zeros((2, 1))), T, "zoh")
    K = ct.place(sysd.A, sysd.B, np.exp(s * T))
    np.testing.assert_allclose([Kp, Kv], K.ravel(), rtol=1e-9)
    # the closed loop of the sampled model through [Kp, Kv] has exactly those poles
    cl = ct.feedback(sysd, ct.ss([], [], [], [[Kp, Kv]], T))
    np.testing.assert_allclose(np.sort(cl.poles().real), np.sort(np.exp(s * T)), rtol=1e-9)
    # the one rule is what the arm and the studies use
    arm = wb.simulation.TwoLinkArm.suzuki()
    Kp_arm, Kv_arm = arm.design_gains(T)
    np.testing.assert_allclose([Kp_arm[0], Kv_arm[0]], [Kp, Kv], rtol=1e-12)
    from workbench.studies import suzuki_joint

    jm = suzuki_joint.joint_models(load_problem("suzuki_joint"), T)
    assert (jm.Kp, jm.Kv) == (Kp, Kv) and jm.T == T
    np.testing.assert_allclose(np.sort_complex(jm.model.poles()), np.sort_complex(np.exp(s * T)), rtol=1e-9)


def test_gain_rule_input_checks(motor):
    with pytest.raises(ArgumentTypeError, match="suzuki_gains: motor must be a DCMotorJoint"):
        servo.suzuki_gains({"Jm": 1.0}, 0.01)
    with pytest.raises(ValueError, match="T"):
        servo.suzuki_gains(motor, -0.01)
    with pytest.raises(ValueError, match="wn"):
        servo.suzuki_poles(wn=0.0)


# ---------------------------------------------------------------------------- Table 3
@pytest.fixture(scope="module")
def comparison(motor):
    return servo.table3_comparison(load_problem("suzuki_joint").get("table3"), motor)


def test_table3_agrees_with_the_printed_digits_except_the_known_misprints(comparison):
    assert len(comparison) == 3 * len(servo.TABLE3_KEYS)
    known = {(m.key, m.T) for m in servo.TABLE3_MISPRINTS}
    for c in comparison:
        is_misprint = (c["key"], c["T"]) in known
        assert c["agree"] is (not is_misprint), c
        assert (c["misprint"] is not None) is is_misprint
        if not is_misprint:
            assert c["relative_difference"] < servo.TABLE3_RTOL
        elif c["misprint"] == "sign":  # minus the printed value agrees
            assert abs(c["model"] + c["printed"]) < servo.TABLE3_RTOL * abs(c["printed"]), c
        elif c["misprint"] == "exponent":  # the printed mantissa, a wrong power of ten
            ratio = np.log10(abs(c["printed"] / c["model"]))
            assert abs(ratio - round(ratio)) < np.log10(1 + servo.TABLE3_RTOL) and round(ratio) != 0, c
            assert np.sign(c["printed"]) == np.sign(c["model"])
    assert len(known) == 8


@pytest.mark.parametrize("T", PERIODS)
def test_table3_poles_and_zeros_in_closed_form(motor, T):
    """d1, d2 are exp(s T) of the design poles (closed form); c1..c3 are the poles of the true sampled loop and
    b1, b2 the zeros of its position channel (python-control, independently)."""
    m = servo.table3(motor, T)
    s = np.sort(np.roots([1.0, 480.0, 40000.0]).real)
    np.testing.assert_allclose([m["d1"], m["d2"]], np.exp(s * T), rtol=1e-9)
    G, _, Kp, Kv = servo.joint_models(motor, T)
    sysd = ct.c2d(ct.ss(*(lambda p: (p.A, p.B, p.C, p.D))(motor.plant())), T, "zoh")
    cl = ct.feedback(sysd, ct.ss([], [], [], [[Kp, Kv]], T))
    poles = cl.poles()
    cpx = poles[np.argmax(np.abs(poles.imag))]
    np.testing.assert_allclose([m["c1_re"], m["c1_im"]], [cpx.real, abs(cpx.imag)], rtol=1e-8)
    np.testing.assert_allclose(m["c3"], poles[np.argmin(np.abs(poles.imag))].real, rtol=1e-8)
    z = np.sort(ct.zeros(cl[0, 0]).real)
    np.testing.assert_allclose([m["b1"], m["b2"]], z, rtol=1e-7)


def test_table3_comparison_input_checks(motor):
    printed = dict(load_problem("suzuki_joint").get("table3"))
    with pytest.raises(ArgumentError, match="missing \\['g3'\\]"):
        servo.table3_comparison({k: v for k, v in printed.items() if k != "g3"}, motor)
    with pytest.raises(DimensionError, match="printed\\['b0'\\] must have 3 values"):
        servo.table3_comparison({**printed, "b0": [1.0]}, motor)


def test_position_operator_inverts_the_design_model(motor):
    from workbench.studies.suzuki_joint import position_operator

    _, Gm, _, _ = servo.joint_models(motor, 0.012)
    H = position_operator(Gm)
    w = np.linspace(0.01, np.pi / 0.012, 40)
    HG = (H.frequency_response(w) @ Gm.output(0).frequency_response(w))[:, 0, 0]
    np.testing.assert_allclose(HG, 1.0, atol=1e-9)


# ---------------------------------------------------------------------------- check rows
def test_suzuki_joint_check_against_an_independent_dense_grid(motor):
    """Position row at 2 ms: |1 - H G| with G from python-control and H = d_g / g1 from the model's transfer
    function (python-control's ss2tf), maximised on a dense grid."""
    from workbench.studies import suzuki_joint

    rows = {(r["design"], r["T"]): r for r in suzuki_joint.check(load_problem("suzuki_joint"))}
    T = 0.002
    G, Gm, _, _ = servo.joint_models(motor, T)
    tf_g = ct.ss2tf(ct.ss(G.A, G.B, G.C[:1], G.D[:1], T))
    tf_m = ct.ss2tf(ct.ss(Gm.A, Gm.B, Gm.C[:1], Gm.D[:1], T))
    (ng, dg), (nm, dm) = ((np.ravel(t.num[0][0]), np.ravel(t.den[0][0])) for t in (tf_g, tf_m))

    def f(w):
        z = np.exp(1j * w * T)
        return np.abs(1 - (np.polyval(dm, z) / np.polyval(nm, z)) * (np.polyval(ng, z) / np.polyval(dg, z)))

    ref, _ = dense_sup(f, 0.0, np.pi / T)
    r = rows[("position, eq. (21)", T)]
    np.testing.assert_allclose(r["criterion"], ref, rtol=1e-6)
    assert r["converges"] is False and ref > 1
    assert all(rows[("position + velocity, eq. (28)", t)]["converges"] for t in PERIODS)


def _cb_d(A, B, C, h):
    """C int_0^h e^(A s) ds B (Van Loan, scipy)."""
    n = A.shape[0]
    M = sla.expm(np.block([[A, np.eye(n)], [np.zeros((n, 2 * n))]]) * h)
    return float((C @ M[:n, n:] @ B)[0, 0])


def test_kim_bien_check_against_closed_forms():
    from workbench.studies import kim_bien

    prob = load_problem("kim_bien")
    rows = {r["design"]: r for r in kim_bien.check(prob)}
    A, B, C = (np.array(prob.get(f"plant.{k}"), float) for k in "ABC")
    g = prob.get("operator")
    h = float(prob.get("trial.grid"))
    kb, pd = rows["Kim-Bien, Fig. 1 gains"], rows["PD-type only (Phi = 0)"]
    cb = float((C @ B)[0, 0])
    np.testing.assert_allclose(kb["rho"], abs(1 - g["gamma"] * cb), rtol=1e-12)
    np.testing.assert_allclose(kb["h1"], abs(g["gamma"] * g["phi"] * g["theta"]) * np.linalg.norm(C, 2)
                               * np.linalg.norm(B, 2), rtol=1e-12)
    assert pd["h1"] == 0.0
    # the lifted map is lower triangular with 1 - Gamma C B_d / h on the diagonal
    diag = abs(1 - g["gamma"] * _cb_d(A, B, C, h) / h)
    np.testing.assert_allclose([kb["spectral_radius"], pd["spectral_radius"]], diag, rtol=1e-9)


def test_kim_bien_conventions():
    from workbench.studies import kim_bien

    assert kim_bien.FIRST_TRIAL == 1 and kim_bien.trial_number(0) == 1 and kim_bien.trial_number(9) == 10
    with pytest.raises(OutOfRangeError, match="trial_number: index"):
        kim_bien.trial_number(-1)
    st = kim_bien.setup()
    prob, _, _, lifted, ref = st
    law = kim_bien.law(prob)
    g = prob.get("operator")
    assert (law.gamma, law.lam, law.phi, law.theta) == (g["gamma"], g["lam"], g["phi"], g["theta"])
    hist = wb.run_trials(lifted, law, ref, 3)
    # trial 1 has u_1 = 0: its error is y_d itself, and int_0^1 12 t (1 - t) dt = 2 (the rectangle rule on a
    # function zero at both ends is exact to O(h^2))
    h = lifted.dt
    iae = kim_bien.integral_abs_error(hist.e, h)
    np.testing.assert_allclose(iae, hist.iae, rtol=1e-14)
    np.testing.assert_allclose(iae[0, 0], 2.0, atol=2 * h**2 * 24)
    np.testing.assert_allclose(kim_bien.integral_abs_error(hist.e[0, :, 0], h), iae[0, 0], rtol=1e-15)
    text = kim_bien.conventions(prob)
    assert set(text) == {"trials", "error", "integral", "derivative", "law"}
    assert "numbered from 1" in text["trials"] and f"{h * 1e3:g} ms" in text["integral"]


def test_noilc_check_against_the_closed_form_optimum(tmp_path):
    """Unconstrained NOILC: L0 = (G^T Q G + R I)^-1 G^T Q (numpy), the spectral radius and norm of I - G L0.
    (The problem reduced to Suzuki's 30 ms period: the 2 ms joint trial is long.)"""
    from workbench.studies import noilc

    text = load_problem("noilc").path.read_text()
    assert "T = [0.002, 0.012, 0.030]   # s" in text
    path = tmp_path / "noilc_small.toml"
    path.write_text(text.replace("T = [0.002, 0.012, 0.030]   # s", "T = [0.030]   # s"))
    prob = load_problem(path)
    row = next(r for r in noilc.check(prob) if r["design"] == "Kim-Bien NOILC, exact model")
    kb = load_problem(prob.get("kim_bien.problem"))
    T = float(prob.get("kim_bien.T"))
    plant = kb.plant().discretize(T)
    N = int(round(float(kb.get("trial.duration")) / T))
    G = wb.lift(plant, N).G
    R = float(prob.get("kim_bien.R_relative")) * float(ct.linfnorm(plant.to_control())[0]) ** 2
    Q = float(prob.get("kim_bien.Q"))
    L0 = np.linalg.solve(Q * G.T @ G + R * np.eye(N), Q * G.T)
    E = np.eye(N) - G @ L0
    np.testing.assert_allclose(row["spectral_radius"], np.max(np.abs(np.linalg.eigvals(E))), rtol=1e-8)
    np.testing.assert_allclose(row["induced_norm"], np.linalg.norm(E, 2), rtol=1e-8)
    assert row["converges"] is True


@pytest.mark.parametrize("name", ["wang_chen_nmp2", "wang_chen_nmp3"])
def test_wang_chen_check_counts_the_unstable_zeros(name):
    """The chain plant's zeros are the roots of C (lowest power first): unstable zeros and relative degree."""
    from workbench.studies import wang_chen

    prob = load_problem(name)
    rows = {r["design"]: r for r in wang_chen.check(prob)}
    for design, table in (("true plant", "chain"), ("initial model", "initial")):
        C = np.array(prob.get(f"{table}.C"), float)
        zeros = np.roots(C[::-1])
        assert rows[design]["unstable_zeros"] == int(np.sum(zeros.real > 0))
        assert rows[design]["relative_degree"] == len(C) - (len(np.trim_zeros(C, "b")) - 1)
        assert rows[design]["pre_actuation_s"] > 0  # unstable zeros: the inverse is non-causal
