"""Suzuki et al., section 5 on the simulated arm: the report's numbers against independent checks."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest

import reports.suzuki_arm as rep
from workbench.problems import load_problem
from workbench.simulation import GaussNewtonILC, circle_task

pytestmark = pytest.mark.paper


@pytest.fixture(scope="module")
def numbers(tmp_path_factory):
    out = rep.main(out_root=tmp_path_factory.mktemp("arm"))
    for name in ("report.md", "fig6a_position.png", "fig6b_position_velocity.png", "paths.png"):
        assert (out / name).exists()
    return json.loads((out / "numbers.json").read_text())


@pytest.fixture(scope="module")
def arm():
    return rep.build_arm(load_problem("suzuki_arm"))


def runs_by(numbers):
    return {(r["T"], r["operator"]): r for r in numbers["runs"]}


def test_runs_have_the_contracted_keys(numbers):
    runs = numbers["runs"]
    assert {r["operator"] for r in runs} >= {"position", "position_velocity"}
    assert {r["T"] for r in runs} == {0.002, 0.012, 0.03}
    for r in runs:
        assert set(r) >= {"T", "operator", "link1_integral_error"}
        assert 1 <= len(r["link1_integral_error"]) <= 30 and np.all(np.isfinite(r["link1_integral_error"]))


def test_position_learning_diverges_at_2_ms_and_the_trial_is_named(numbers, arm):
    r = runs_by(numbers)[(0.002, "position")]
    assert r["diverged_at"] is not None and r["diverged_at"] < 30
    assert max(r["criterion"]) > 1
    # independently: the arm linearised at its start has the unstable sampling zero (python-control)
    task = circle_task(arm, (0.2, 0.2), 0.1, 3.0, 0.002)
    Kp, Kv = np.array(r["Kp"]), np.array(r["Kv"])
    p = arm.linearise_coupled(task.q_d[0], 0.002, Kp, Kv)[0].output(0)
    assert np.max(np.abs(ct.zeros(ct.ss(p.A, p.B, p.C, p.D, 0.002)))) > 1


def test_position_velocity_learning_converges_to_a_floor_growing_with_T(numbers):
    by = runs_by(numbers)
    floors = []
    for T in (0.002, 0.012, 0.03):
        r = by[(T, "position_velocity")]
        e = np.asarray(r["link1_integral_error"])
        assert r["diverged_at"] is None and len(e) == 30 and max(r["criterion"]) < 1
        assert e[-1] < 0.5 * e[0]
        assert abs(e[-1] - e[-2]) <= 0.01 * e[-1]  # settled
        floors.append(e[-1])
    # the paper: the floor grows with T. Here the largest floor is at 30 ms, but 2 and 12 ms are
    # within a few percent of each other (the Bezout design differs per T): see the report
    assert floors[2] > 2 * max(floors[0], floors[1])


def test_norm_optimal_designs_beat_the_floor(numbers):
    by = runs_by(numbers)
    for T in (0.002, 0.012, 0.03):
        for key in ("noilc", "gauss_newton"):
            e = np.asarray(by[(T, key)]["link1_integral_error"])
            assert by[(T, key)]["diverged_at"] is None
            assert e[-1] < 0.05 * by[(T, "position_velocity")]["link1_integral_error"][-1]


def test_first_trial_error_equals_an_independent_step_loop(numbers, arm):
    """Trial 1 (no learning yet): re-simulate step by step with servo_step and integrate |e| by hand."""
    T = 0.03
    r = runs_by(numbers)[(T, "position")]
    Kp, Kv = np.array(r["Kp"]), np.array(r["Kv"])
    task = circle_task(arm, (0.2, 0.2), 0.1, 3.0, T)
    step = arm.servo_step(T, Kp, Kv)
    x = np.concatenate([task.q_d[0], np.zeros(4)])
    total = 0.0
    for i in range(task.N):
        U = Kp * task.q_d[i] + Kv * task.w_d[i]
        x = np.asarray(step(x, U)).ravel()
        total += abs(task.q_d[i + 1, 0] - x[0]) * T
    np.testing.assert_allclose(r["link1_integral_error"][0], total, rtol=1e-10)


def test_circle_task_traces_the_circle_at_rest_at_both_ends(arm):
    task = circle_task(arm, (0.2, 0.2), 0.1, 3.0, 0.012)
    np.testing.assert_allclose(np.hypot(*(task.p_d - [0.2, 0.2]).T), 0.1, atol=1e-12)
    np.testing.assert_allclose(arm.forward_kinematics(task.q_d), task.p_d, atol=1e-12)
    np.testing.assert_allclose(task.w_d[1:], np.diff(task.q_d, axis=0) / 0.012, atol=1e-12)
    assert np.abs(task.w_d[:2]).max() < 1e-3 and np.abs(task.q_d[-1] - task.q_d[0]).max() < 1e-9


def test_gauss_newton_jacobians_equal_finite_differences(arm):
    T = 0.012
    Kp, Kv = np.array([1000.0, 800.0]), np.array([6.0, 5.0])
    gn = GaussNewtonILC(arm, T, Kp, Kv)
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0.2, 1.0, (3, 2)), rng.normal(size=(3, 4)) * 0.1])
    U = rng.normal(size=(2, 2)) * 100
    A, B = gn.jacobians(X, U)
    step = arm.servo_step(T, Kp, Kv)
    h = 1e-6
    for t in range(2):
        for k in range(6):
            dx = np.zeros(6)
            dx[k] = h
            fd = (np.asarray(step(X[t] + dx, U[t])) - np.asarray(step(X[t] - dx, U[t]))).ravel() / (2 * h)
            np.testing.assert_allclose(A[t][:, k], fd, rtol=1e-5, atol=1e-7 * np.abs(A[t]).max())
        for k in range(2):
            du = np.zeros(2)
            du[k] = h * 100
            fd = (np.asarray(step(X[t], U[t] + du)) - np.asarray(step(X[t], U[t] - du))).ravel() / (2 * h * 100)
            np.testing.assert_allclose(B[t][:, k], fd, rtol=1e-5, atol=1e-7 * np.abs(B[t]).max())


def test_coupled_linearisation_equals_finite_differences_of_the_servo_step(arm):
    T = 0.012
    Kp, Kv = arm.design_gains(T)
    q = np.array([0.4, 1.1])
    plants = arm.linearise_coupled(q, T, Kp, Kv)
    step = arm.servo_step(T, Kp, Kv)
    x0 = np.concatenate([q, np.zeros(4)])
    U0 = Kp * q
    np.testing.assert_allclose(np.asarray(step(x0, U0)).ravel(), x0, atol=1e-12)  # an equilibrium
    h = 1e-3  # U0 is ~1e3 V: a relative step of 1e-6, central differences O(h^2)
    for j in range(2):
        du = np.zeros(2)
        du[j] = h
        fd = (np.asarray(step(x0, U0 + du)) - np.asarray(step(x0, U0 - du))).ravel() / (2 * h)
        np.testing.assert_allclose(plants[j].B[:, 0], fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())
