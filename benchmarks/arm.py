"""Timing of the two-link arm's sampled servo (casadi RK4, one mapaccum call per trial).

Run by hand: ``.venv/bin/python benchmarks/arm.py``. The task is Suzuki's circle (centre (0.2, 0.2) m,
radius 0.1 m), one revolution in 3 s (assumed duration; the paper gives none) with smooth start and stop,
elbow down, servo command ``U = Kp q_d + Kv w_d`` (gains by the rule of problems/suzuki_joint.toml).
Build time is the casadi Function creation (servo step + mapaccum, on a fresh arm); integration is the
30 trials. Accuracy is against the same RK4 with 8 times the sub-steps and against cvodes (rtol 1e-10).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from workbench.simulation.arm import TwoLinkArm

DURATION = 3.0
TRIALS = 30


def circle_command(arm: TwoLinkArm, T: float, Kp, Kv):
    N = int(round(DURATION / T))
    tau = np.arange(N + 1) / N
    s = 2 * np.pi * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)  # rest to rest
    p = np.column_stack([0.2 + 0.1 * np.cos(s), 0.2 + 0.1 * np.sin(s)])
    q_d = np.unwrap(arm.inverse_kinematics(p, elbow="down"), axis=0)
    w_d = np.gradient(q_d, T, axis=0)
    U = Kp * q_d[:-1] + Kv * w_d[:-1]
    return q_d, np.r_[q_d[0], 0.0, 0.0, 0.0, 0.0], U


def cvodes_trial(arm: TwoLinkArm, T: float, Kp, Kv, U, x0) -> np.ndarray:
    x, u = ca.SX.sym("x", 6), ca.SX.sym("U", 2)
    v = ca.SX.sym("v", 2)
    F = ca.integrator("F", "cvodes", {"x": x, "p": v, "ode": arm.ode(x, v)}, 0.0, T,
                      {"abstol": 1e-12, "reltol": 1e-10, "max_num_steps": 100000})
    step = ca.Function("s", [x, u], [F(x0=x, p=u - Kp * x[0:2] - Kv * x[2:4])["xf"]])
    X = np.asarray(step.mapaccum(U.shape[0])(x0, U.T)).T
    return np.vstack([x0, X])


def main():
    print(f"{TRIALS} trials of {DURATION} s each; RK4 sub-step <= 0.25 ms")
    head = (f"{'T (ms)':>6} {'substeps':>8} {'steps':>7} {'build (s)':>9} {'integrate (s)':>13} {'steps/s':>9} "
            f"{'q err 8x (rad)':>14} {'q err cvodes':>12} {'cvodes (s/trial)':>16} {'max tip err (mm)':>16}")
    print(head)
    for T in (0.002, 0.012, 0.030):
        arm = TwoLinkArm.suzuki()
        Kp, Kv = arm.design_gains(T)
        q_d, x0, U = circle_command(arm, T, Kp, Kv)
        t0 = time.perf_counter()
        arm.trial_function(T, Kp, Kv, U.shape[0])
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(TRIALS):
            trial = arm.simulate_trial(T, Kp, Kv, U, x0)
        integrate = time.perf_counter() - t0
        steps = TRIALS * U.shape[0]
        fine = arm.simulate_trial(T, Kp, Kv, U, x0, substeps=8 * arm.default_substeps(T))
        t0 = time.perf_counter()
        ref = cvodes_trial(arm, T, Kp, Kv, U, x0)
        t_cv = time.perf_counter() - t0
        err8 = np.abs(trial.q - fine.q).max()
        err_cv = np.abs(trial.q - ref[:, 0:2]).max()
        tip = 1e3 * np.linalg.norm(trial.end_effector - arm.forward_kinematics(q_d), axis=1).max()
        print(f"{1e3 * T:6.0f} {arm.default_substeps(T):8d} {steps:7d} {build:9.3f} {integrate:13.3f} {steps / integrate:9.0f} "
              f"{err8:14.2e} {err_cv:12.2e} {t_cv:16.3f} {tip:16.2f}")


if __name__ == "__main__":
    main()
