"""Timing of the two-link arm's sampled servo: the whole trial, ours against the same RK4 written in plain C.

Run by hand: ``.venv/bin/python benchmarks/arm.py [--quick]``. The task is Suzuki's circle (centre (0.2, 0.2) m,
radius 0.1 m), one revolution in 3 s (assumed duration; the paper gives none) with smooth start and stop,
elbow down, servo command ``U = Kp q_d + Kv w_d`` (gains by the rule of problems/suzuki_joint.toml).

Three ways to run one trial, timed in the same run (CPU time of this process, the best of several rounds):

- ours: ``TwoLinkArm.simulate_trial``, the whole call (checks, the compiled C trial of
  :class:`workbench.nonlinear.CompiledRK4Trial`, the voltages, the tip positions, the ``ArmTrial``);
- casadi: the same call with ``compiled=False`` (the unrolled RK4 step, ``mapaccum``, casadi's virtual machine);
- the yardstick: the same RK4 scheme and servo written by hand in plain C (the C file is generated here with
  the arm's constants folded in, compiled with ``gcc -O2`` into a shared library), called through ctypes on
  preallocated arrays: no Python work but the call.

Accuracy: ours against the yardstick (round-off: a different but equivalent order of operations), against the
same RK4 with 8 times the sub-steps and against cvodes (rtol 1e-10); the tip error is the servo's, against the
circle. Build: the first ``compiled_trial`` of the process (compiling, or loading the library from disk).
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from workbench.simulation.arm import TwoLinkArm

DURATION = 3.0
PERIODS = (0.002, 0.012, 0.030)

_C_TRIAL = r"""
#include <math.h>
/* Suzuki's two-link arm with DC-motor joints: xdot = f(x, v), constants of this arm folded in. */
static void f(const double* x, const double* v, double* d) {
  const double c2 = cos(x[1]), s2 = sin(x[1]);
  const double a11 = %(a11)r + %(b2)r * c2, a12 = %(delta)r + %(beta)r * c2, a22 = %(a22)r;
  const double hh = %(beta)r * s2;
  double tau1 = %(nkt1)r * x[4] - %(ndm1)r * x[2] + hh * (2.0 * x[2] * x[3] + x[3] * x[3]);
  double tau2 = %(nkt2)r * x[5] - %(ndm2)r * x[3] - hh * x[2] * x[2];
  if (%(g0)r != 0.0) {
    const double c12 = cos(x[0] + x[1]);
    tau1 -= %(g0)r * (%(gm1)r * cos(x[0]) + %(gm2)r * c12);
    tau2 -= %(g0)r * %(gm2)r * c12;
  }
  const double det = a11 * a22 - a12 * a12;
  d[0] = x[2];
  d[1] = x[3];
  d[2] = (a22 * tau1 - a12 * tau2) / det;
  d[3] = (a11 * tau2 - a12 * tau1) / det;
  d[4] = (v[0] - %(ra1)r * x[4] - %(ken1)r * x[2]) / %(la1)r;
  d[5] = (v[1] - %(ra2)r * x[5] - %(ken2)r * x[3]) / %(la2)r;
}

/* N periods of the sampled servo v = U - Kp q - Kv w, held over n classical RK4 sub-steps of h. */
void trial(const double* x0, const double* U, const double* Kp, const double* Kv, double h, int n, int N,
           double* X) {
  double x[6], v[2], k1[6], k2[6], k3[6], k4[6], y[6];
  int i, j, s;
  for (j = 0; j < 6; ++j) x[j] = x0[j];
  for (i = 0; i < N; ++i) {
    v[0] = U[2 * i] - Kp[0] * x[0] - Kv[0] * x[2];
    v[1] = U[2 * i + 1] - Kp[1] * x[1] - Kv[1] * x[3];
    for (s = 0; s < n; ++s) {
      f(x, v, k1);
      for (j = 0; j < 6; ++j) y[j] = x[j] + 0.5 * h * k1[j];
      f(y, v, k2);
      for (j = 0; j < 6; ++j) y[j] = x[j] + 0.5 * h * k2[j];
      f(y, v, k3);
      for (j = 0; j < 6; ++j) y[j] = x[j] + h * k3[j];
      f(y, v, k4);
      for (j = 0; j < 6; ++j) x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
    for (j = 0; j < 6; ++j) X[6 * i + j] = x[j];
  }
}
"""


class CYardstick:
    """The arm's trial in plain C (``_C_TRIAL``), compiled with ``gcc -O2``, called through ctypes."""

    def __init__(self, arm: TwoLinkArm, workdir: Path) -> None:
        alpha, beta, delta = arm.params.coefficients()
        k = arm._k
        (m1, _, l1, k1), (m2, _, _, k2) = ((lk.mass, lk.inertia, lk.length, lk.cog) for lk in arm.params.links)
        consts = {"a11": alpha + k.N[0] ** 2 * k.Jm[0], "b2": 2 * beta, "delta": delta, "beta": beta,
                  "a22": delta + k.N[1] ** 2 * k.Jm[1], "nkt1": k.N[0] * k.KT[0], "nkt2": k.N[1] * k.KT[1],
                  "ndm1": k.N[0] ** 2 * k.Dm[0], "ndm2": k.N[1] ** 2 * k.Dm[1], "g0": arm.params.gravity,
                  "gm1": m1 * k1 + m2 * l1, "gm2": m2 * k2, "ra1": k.Ra[0], "ra2": k.Ra[1],
                  "ken1": k.KE[0] * k.N[0], "ken2": k.KE[1] * k.N[1], "la1": k.La[0], "la2": k.La[1]}
        src = workdir / "arm_rk4.c"
        src.write_text(_C_TRIAL % {key: float(v) for key, v in consts.items()})
        lib = workdir / "arm_rk4.so"
        subprocess.run([shutil.which("gcc") or "cc", "-O2", "-fPIC", "-shared", str(src), "-o", str(lib), "-lm"],
                       check=True, capture_output=True)
        self._lib = ctypes.CDLL(str(lib))
        p = ctypes.POINTER(ctypes.c_double)
        self._fn = self._lib.trial
        self._fn.argtypes = [p, p, p, p, ctypes.c_double, ctypes.c_int, ctypes.c_int, p]
        self._fn.restype = None

    def bind(self, T: float, n: int, Kp, Kv, U, x0):
        """A no-argument callable running the trial into a preallocated ``X`` ``(N + 1, 6)``; and ``X``."""
        p = ctypes.POINTER(ctypes.c_double)
        U = np.ascontiguousarray(U, dtype=float)
        Kp, Kv, x0 = (np.ascontiguousarray(a, dtype=float) for a in (Kp, Kv, x0))
        X = np.empty((U.shape[0] + 1, 6))
        X[0] = x0
        args = (x0.ctypes.data_as(p), U.ctypes.data_as(p), Kp.ctypes.data_as(p), Kv.ctypes.data_as(p), T / n, n,
                U.shape[0], X[1:].ctypes.data_as(p))
        keep = (U, Kp, Kv, x0)

        def run() -> None:
            keep  # noqa: B018 - the arrays the pointers point into stay alive
            self._fn(*args)

        return run, X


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


def cpu_time(fn, rounds: int, target: float = 0.05) -> float:
    """CPU seconds per call: the best of ``rounds`` rounds of enough calls to last about ``target`` s."""
    fn()
    t0 = time.process_time()
    fn()
    reps = max(1, int(target / max(time.process_time() - t0, 1e-6)))
    best = float("inf")
    for _ in range(rounds):
        t0 = time.process_time()
        for _ in range(reps):
            fn()
        best = min(best, (time.process_time() - t0) / reps)
    return best


def measure(T: float, quick: bool, workdir: Path, accuracy: bool = True) -> dict:
    """Ours, casadi and the C yardstick on one trial of the circle at period ``T``."""
    arm = TwoLinkArm.suzuki()
    Kp, Kv = arm.design_gains(T)
    q_d, x0, U = circle_command(arm, T, Kp, Kv)
    n = arm.default_substeps(T)
    t0 = time.perf_counter()
    compiled = arm.compiled_trial(T, Kp, Kv)
    build = time.perf_counter() - t0
    c = CYardstick(arm, workdir)
    run_c, Xc = c.bind(T, n, Kp, Kv, U, x0)
    rounds = 3 if quick else 7
    ours = cpu_time(lambda: arm.simulate_trial(T, Kp, Kv, U, x0), rounds)
    yard = cpu_time(run_c, rounds)
    casadi = cpu_time(lambda: arm.simulate_trial(T, Kp, Kv, U, x0, compiled=False), 1 if quick else 3)
    trial = arm.simulate_trial(T, Kp, Kv, U, x0)
    row = {"T": T, "N": U.shape[0], "n": n, "compiled": compiled is not None, "build": build, "ours": ours,
           "casadi": casadi, "c": yard, "err_c": float(np.abs(trial.x - Xc).max() / np.abs(Xc).max())}
    if accuracy:
        fine = arm.simulate_trial(T, Kp, Kv, U, x0, substeps=8 * n)
        row["err8"] = float(np.abs(trial.q - fine.q).max())
        row["err_cv"] = float(np.abs(trial.q - cvodes_trial(arm, T, Kp, Kv, U, x0)[:, 0:2]).max())
        row["tip"] = float(1e3 * np.linalg.norm(trial.end_effector - arm.forward_kinematics(q_d), axis=1).max())
    return row


def jacobian_row(quick: bool) -> dict:
    """The Jacobians along one trial (what Gauss-Newton ILC linearises every trial), T = 12 ms: ours
    (``NonlinearTrial.arm``, compiled C when a compiler is present) over casadi's mapped Jacobian of the step."""
    from workbench.nonlinear import NonlinearTrial

    T = 0.012
    arm = TwoLinkArm.suzuki()
    Kp, Kv = arm.design_gains(T)
    _, x0, U = circle_command(arm, T, Kp, Kv)
    N = U.shape[0]
    ours = NonlinearTrial.arm(arm, T, Kp, Kv, N, x0)
    ref = NonlinearTrial(arm.servo_step(T, Kp, Kv), ours.C, N, T, x0)
    X = ref.simulate(U)
    t_ours = cpu_time(lambda: ours.jacobians(X, U), 3 if quick else 5)
    t_ref = cpu_time(lambda: ref.jacobians(X, U), 1 if quick else 3, target=0.0)
    err = max(float(np.abs(a - b).max() / np.abs(b).max()) for a, b in zip(ours.jacobians(X, U), ref.jacobians(X, U),
                                                                           strict=True))
    path = "compiled C" if ours._compiled is not None else "casadi fallback (no compiler)"
    return {"target": f"arm Jacobians along a trial (Gauss-Newton), ours / casadi, T = 12 ms (N = {N})",
            "measured": t_ours / t_ref, "limit": float("nan"), "unit": "x",
            "detail": f"ours {1e3 * t_ours:.3g} ms ({path}), casadi's mapped Jacobian {1e3 * t_ref:.3g} ms; agree to"
                      f" {err:.1e} of the largest entry"}


def _rows(quick: bool, accuracy: bool) -> list[dict]:
    with tempfile.TemporaryDirectory(prefix="bench-arm-") as tmp:
        return [measure(T, quick, Path(tmp), accuracy) for T in ((0.012,) if quick else PERIODS)]


def ratios(quick: bool) -> list[dict]:
    """Issue 14's row per period: the arm's whole trial, ours / the plain C RK4, limit 2."""
    out = []
    for r in _rows(quick, accuracy=False):
        path = "compiled C trial" if r["compiled"] else "casadi fallback (no compiler)"
        out.append({
            "target": f"arm whole trial, ours / plain C RK4, T = {1e3 * r['T']:.0f} ms (N = {r['N']}, {r['n']} sub-steps)",
            "measured": r["ours"] / r["c"], "limit": 2.0, "unit": "x",
            "detail": (f"ours {1e3 * r['ours']:.3g} ms ({path}), C {1e3 * r['c']:.3g} ms (hand-written RK4, gcc -O2,"
                       f" ctypes), casadi VM {1e3 * r['casadi']:.3g} ms; states agree to {r['err_c']:.1e} rel."),
        })
    return [*out, jacobian_row(quick)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="T = 12 ms only, fewer rounds")
    args = ap.parse_args()
    print(f"one trial of {DURATION} s; RK4 sub-step <= 0.25 ms; CPU ms per trial (best of several rounds)")
    print(f"{'T (ms)':>6} {'N':>5} {'substeps':>8} {'build (s)':>9} {'ours':>8} {'casadi':>8} {'plain C':>8}"
          f" {'ours/C':>7} {'casadi/C':>8} {'vs C (rel)':>10} {'q err 8x':>9} {'q err cvodes':>12} {'tip err (mm)':>12}")
    for r in _rows(args.quick, accuracy=True):
        print(f"{1e3 * r['T']:6.0f} {r['N']:5d} {r['n']:8d} {r['build']:9.3f} {1e3 * r['ours']:8.3f}"
              f" {1e3 * r['casadi']:8.3f} {1e3 * r['c']:8.3f} {r['ours'] / r['c']:6.2f}x {r['casadi'] / r['c']:7.2f}x"
              f" {r['err_c']:10.1e} {r['err8']:9.2e} {r['err_cv']:12.2e} {r['tip']:12.2f}")
    print("ours: TwoLinkArm.simulate_trial (compiled C trial when a compiler is present); casadi: compiled=False;"
          " plain C: the same RK4 by hand, gcc -O2, through ctypes")
    j = jacobian_row(args.quick)
    print(f"{j['target']}: {j['measured']:.3g}x; {j['detail']}")


if __name__ == "__main__":
    main()
