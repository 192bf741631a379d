"""Suzuki et al., sections 3-4: the joint model, sampled zeros and the learning criterion per design.

References are independent of the workbench's servo and criterion code where possible: python-control
for the closed loop and zeros, a dense numpy grid for the criterion, Table 3 as printed.
"""

from __future__ import annotations

import numpy as np
import pytest

import workbench as wb
from reports import suzuki_stability as rep
from workbench.problems import load_problem
from workbench.servo import DCMotorJoint

pytestmark = pytest.mark.paper


@pytest.fixture(scope="module")
def prob():
    return load_problem("suzuki_joint")


def test_eq19_from_table2(prob):
    """b_c = 2.70e3, a_c1 = -54.2 as printed; a_c2 = -1560.8 (printed -156: a lost factor 10)."""
    m = DCMotorJoint(**prob.get("motor")).eq19()
    np.testing.assert_allclose(m["b_c"], 2.70e3, rtol=5e-3)
    np.testing.assert_allclose(m["a_c1"], -54.2, rtol=5e-3)
    np.testing.assert_allclose(m["a_c2"], -1560.8, rtol=1e-3)
    # independent: roots of the continuous denominator built by python-control
    import control as ct

    joint = DCMotorJoint(**prob.get("motor")).plant().output(0)
    p = ct.ss(joint.A, joint.B, joint.C, joint.D)
    np.testing.assert_allclose(np.sort(p.poles().real), np.sort([m["a_c2"], m["a_c1"], 0.0]), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("k", [0, 1, 2])
def test_servo_rule_regenerates_table3_poles_and_gains(prob, k):
    """c1..c3 and b1 (and b0 where it is not misprinted) to the printed digits."""
    T = prob.get("table3.T")[k]
    m = rep.table3_model(prob, T)
    t3 = prob.get("table3")
    for key in ("c1_re", "c1_im", "c3", "b1", "d2", "e0", "e1", "f1"):
        np.testing.assert_allclose(m[key], t3[key][k], rtol=6e-3, err_msg=key)
    # the closed loop by python-control: feedback of the sampled joint through [Kp, Kv]
    import control as ct

    G, _, Kp, Kv = rep.joint_models(prob, T)
    motor = DCMotorJoint(**prob.get("motor")).plant().discretize(T)
    sys = ct.ss(motor.A, motor.B, motor.C, motor.D, T)
    cl = ct.feedback(sys, ct.ss([], [], [], [[Kp, Kv]], T))
    np.testing.assert_allclose(np.sort_complex(cl.poles()), np.sort_complex(G.poles()), rtol=1e-9)


def test_sampled_zero_threshold(prob):
    """Below T* the position zero is outside the unit circle; the report's T* is that crossing."""
    motor = DCMotorJoint(**prob.get("motor"))
    import control as ct

    def zmax(T):
        p = motor.plant().output(0).discretize(T)
        return np.max(np.abs(ct.ss(p.A, p.B, p.C, p.D, T).zeros()))

    import scipy.optimize as opt

    T_star = opt.brentq(lambda T: zmax(T) - 1, 1e-3, 2e-2, xtol=1e-12)
    assert zmax(0.002) > 1 and zmax(0.030) < 1
    assert zmax(0.999 * T_star) > 1 > zmax(1.001 * T_star)
    np.testing.assert_allclose(rep.max_zero(motor, T_star, True), 1.0, atol=1e-8)


def dense_criterion(G, H, n=100001):
    w = np.linspace(0, np.pi / G.dt, n)
    return float(np.max(np.abs(1 - (H.frequency_response(w) @ G.frequency_response(w))[:, 0, 0])))


def test_position_learning_criterion(prob):
    """Fig. 4(a): > 1 at 2 ms (an unstable zero), < 1 at 30 ms."""
    vals = {}
    for T in (0.002, 0.030):
        G, Gm, _, _ = rep.joint_models(prob, T)
        H = rep.position_operator(Gm)
        c = wb.learning_criterion(G.output(0), H)
        np.testing.assert_allclose(c.value, dense_criterion(G.output(0), H), rtol=1e-5)
        vals[T] = c.value
    assert vals[0.002] > 1 and vals[0.030] < 1


@pytest.mark.parametrize("T", [0.0005, 0.002, 0.012, 0.05])
def test_position_velocity_criterion_below_one(prob, T):
    """Fig. 4(b): with the velocity, the criterion is met at every T (Bezout and eq. (28))."""
    G, Gm, _, _ = rep.joint_models(prob, T)
    for design in (wb.operators.optimal_bezout_operator(Gm, [G]), wb.operators.pseudo_inverse_operator(Gm)):
        c = wb.learning_criterion(G, design.filter)
        np.testing.assert_allclose(c.value, dense_criterion(G, design.filter), rtol=1e-5, atol=1e-9)
        assert c.value < 1


def test_designs_invert_the_model(prob):
    """On the model G', both the default Bezout operator (a = d_g) and eq. (28) give H G' = 1."""
    _, Gm, _, _ = rep.joint_models(prob, 0.012)
    w = np.linspace(0, np.pi / 0.012, 50)
    for design in (wb.operators.bezout_operator(Gm), wb.operators.pseudo_inverse_operator(Gm)):
        HG = (design.filter.frequency_response(w) @ Gm.frequency_response(w))[:, 0, 0]
        np.testing.assert_allclose(HG, 1.0, atol=1e-8)


def test_placed_zeros_are_the_zeros_of_HG(prob):
    """eq. (26): the zeros of a(z) placed by the user are the zeros of h1 g1 + h2 g2."""
    _, Gm, _, _ = rep.joint_models(prob, 0.002)
    d = wb.operators.bezout_operator(Gm, a_zeros=[0.3, 0.5])
    np.testing.assert_allclose(np.sort(np.roots(d.a).real), [0.3, 0.5], atol=1e-10)
    g1, g2, _ = wb.operators.bezout.model_polynomials(Gm)
    lhs = np.polyadd(np.polymul(d.h1, g1), np.polymul(d.h2, g2))
    np.testing.assert_allclose(np.trim_zeros(lhs, "f") / d.a[0], d.a / d.a[0], rtol=1e-8, atol=1e-12)


def test_report_numbers(tmp_path):
    """The report's designs and sweep: position+velocity below 1 at every T of the sweep."""
    import json

    out = rep.main(out_root=tmp_path)
    numbers = json.loads((out / "numbers.json").read_text())
    d = {(x["T"], x["operator"]): x["criterion"] for x in numbers["designs"]}
    assert d[(0.002, "position")] > 1 and d[(0.002, "position_velocity")] < 1
    assert d[(0.03, "position")] < 1
    assert all(v < 1 for v in numbers["criterion_sweep"]["position_velocity_pinv"])
    assert all(d[(T, "position_velocity")] < 1 for T in (0.002, 0.012, 0.03))
    # the stated threshold is where the zero crosses the unit circle (independently, python-control)
    import control as ct

    motor = DCMotorJoint(**load_problem("suzuki_joint").get("motor")).plant().output(0)
    T_star = numbers["zeros_sweep"]["T_threshold"]
    for T, outside in ((0.99 * T_star, True), (1.01 * T_star, False)):
        p = motor.discretize(T)
        assert (np.max(np.abs(ct.ss(p.A, p.B, p.C, p.D, T).zeros())) > 1) == outside
    for name in ("report.md", "zeros_vs_T.png", "fig4a_position.png", "fig4b_position_velocity.png"):
        assert (out / "suzuki_stability" / name).exists() or (out / name).exists()
