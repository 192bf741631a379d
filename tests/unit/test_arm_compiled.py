"""The arm's trial compiled to C (casadi's code generator + a C loop) against casadi's evaluation of the same RK4.

The reference is today's path, :meth:`TwoLinkArm.trial_function` (the unrolled RK4 step under the sampled
servo, ``mapaccum`` over the trial, evaluated by casadi's virtual machine). The compiled trial runs the same
operations in the same order with no fused multiply-adds, so the joint trajectories agree to round-off
(rtol 1e-12 asked; they are equal bit for bit with gcc). Also: a generic model (the damped pendulum), the
fallback when there is no compiler, ``WORKBENCH_NO_JIT`` is set or compilation fails, and the disk cache.
Last, issue 14's other piece of this work: ``sweep(..., workers=1)`` runs with one BLAS thread like a pool worker.
"""

from __future__ import annotations

import os
import stat
import subprocess

import casadi as ca
import numpy as np
import pytest

from workbench import nonlinear as nl
from workbench.exceptions import ArmDivergenceError, DimensionError, OutOfRangeError
from workbench.nonlinear import CompiledRK4Trial, NonlinearPlant
from workbench.servo import DCMotorJoint
from workbench.simulation.arm import ArmParameters, Link, TwoLinkArm

needs_cc = pytest.mark.skipif(nl.c_compiler() is None, reason="no C compiler here: only the fallback is tested")

RTOL = 1e-12


@pytest.fixture(scope="session")
def cache_home(tmp_path_factory):
    return tmp_path_factory.mktemp("xdg-cache")


@pytest.fixture(autouse=True)
def private_cache(cache_home, monkeypatch):
    """Compiled libraries under a temporary cache home, never the user's; the JIT switch off; notices afresh."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache_home))
    monkeypatch.delenv("WORKBENCH_NO_JIT", raising=False)
    monkeypatch.setattr("workbench._jit._NOTICED", set())


def perturbed_arm(seed: int, gravity: float) -> TwoLinkArm:
    """The paper's arm with every link and motor constant moved by up to 30%, seeded."""
    rng = np.random.default_rng(seed)
    ref = TwoLinkArm.suzuki()

    def scaled(v: float) -> float:
        return float(v * rng.uniform(0.7, 1.3))

    links = tuple(Link(scaled(lk.mass), scaled(lk.inertia), scaled(lk.length), scaled(lk.cog)) for lk in ref.params.links)
    motors = tuple(DCMotorJoint(Jm=scaled(m.Jm), Dm=scaled(m.Dm), KE=scaled(m.KE), KT=scaled(m.KT), Ra=scaled(m.Ra),
                                La=scaled(m.La), N=scaled(m.N)) for m in ref.motors)
    return TwoLinkArm(ArmParameters(links, gravity), motors)


def command(arm: TwoLinkArm, T: float, N: int, seed: int):
    """A servo command: the rest angles held plus a seeded random excursion (both joints move, velocities of rad/s)."""
    rng = np.random.default_rng(seed)
    Kp, Kv = arm.design_gains(T)
    q0 = np.array([0.3, 1.2])
    q = q0 + np.cumsum(rng.normal(0.0, 0.02, (N, 2)), axis=0)
    return Kp, Kv, Kp * q, np.r_[q0, 0.0, 0.0, 0.0, 0.0]


def assert_same_trial(arm: TwoLinkArm, T: float, N: int, seed: int, substeps=None, free: bool = False) -> None:
    """Compiled and casadi trials of a random command (``free``: no servo, a random start, zero voltage)."""
    Kp, Kv, U, x0 = command(arm, T, N, seed)
    if free:
        Kp = Kv = np.zeros(2)
        U = np.zeros((N, 2))
        x0 = np.r_[0.3, 1.2, np.random.default_rng(seed).uniform(-3, 3, 4)]
    assert arm.compiled_trial(T, Kp, Kv, substeps) is not None
    fast = arm.simulate_trial(T, Kp, Kv, U, x0, substeps=substeps)
    ref = arm.simulate_trial(T, Kp, Kv, U, x0, substeps=substeps, compiled=False)
    assert np.ptp(ref.q, axis=0).min() > 0.01  # the joints move: a real comparison
    for name in ("x", "v", "end_effector"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=RTOL, atol=1e-14 * np.abs(
            getattr(ref, name)).max(), err_msg=name)


@needs_cc
# ---------------------------------------------------------------------- the arm against casadi's path
@pytest.mark.parametrize("T", [0.002, 0.012, 0.030])
def test_paper_arm_compiled_equals_casadi(T):
    assert_same_trial(TwoLinkArm.suzuki(), T, int(round(0.6 / T)), seed=1)


@needs_cc
@pytest.mark.parametrize("seed, gravity", [(2, 0.0), (3, 9.81), (4, 9.81)])
def test_perturbed_arm_compiled_equals_casadi(seed, gravity):
    assert_same_trial(perturbed_arm(seed, gravity), 0.012, 60, seed=seed, substeps=60)


@needs_cc
def test_lossless_arm_and_explicit_substeps():
    arm = TwoLinkArm.suzuki(gravity=9.81).without_losses()  # free motion: every gain a structural zero
    assert_same_trial(arm, 0.004, 100, seed=5, substeps=17, free=True)
    with pytest.raises(OutOfRangeError, match="too coarse"):
        arm.compiled_trial(0.012, *arm.design_gains(0.012), substeps=2)


@needs_cc
def test_one_library_per_arm_and_other_gains_reuse_it(cache_home):
    arm = TwoLinkArm.suzuki()
    a = arm.compiled_trial(0.012, *arm.design_gains(0.012))
    b = arm.compiled_trial(0.002, *arm.design_gains(0.002))
    assert a is not None and b is not None and a._fn is b._fn  # gains, T and n are arguments of the C loop
    assert arm.compiled_trial(0.012, *arm.design_gains(0.012)) is a
    other = perturbed_arm(7, 0.0).compiled_trial(0.012, *arm.design_gains(0.012))
    assert other is not None and other._fn is not a._fn
    assert len(list((cache_home / "ilc-workbench" / "compiled").glob("wb_trial-*.so"))) >= 2


@needs_cc
def test_divergence_is_detected_on_the_compiled_path():
    arm = TwoLinkArm.suzuki()
    T = 0.012
    Kp, Kv = arm.design_gains(T)
    U = np.zeros((50, 2))
    U[10:] = 1e200  # the currents overflow: the first non-finite sample is reported as on casadi's path
    with pytest.raises(ArmDivergenceError) as fast:
        arm.simulate_trial(T, Kp, Kv, U)
    with pytest.raises(ArmDivergenceError) as ref:
        arm.simulate_trial(T, Kp, Kv, U, compiled=False)
    assert fast.value.sample == ref.value.sample


@needs_cc
def test_nonlinear_trial_of_the_arm_simulates_in_c_like_casadi():
    from workbench.nonlinear import NonlinearTrial

    arm = perturbed_arm(3, 9.81)  # compiled above: one build fewer
    T, N = 0.012, 40
    Kp, Kv, U, x0 = command(arm, T, N, seed=12)
    fast = NonlinearTrial.arm(arm, T, Kp, Kv, N, x0)
    assert fast._compiled is not None
    ref = NonlinearTrial(arm.servo_step(T, Kp, Kv), fast.C, N, T, x0)  # the same step, casadi's mapaccum
    np.testing.assert_allclose(fast.simulate(U), ref.simulate(U), rtol=RTOL, atol=1e-14)
    np.testing.assert_allclose(fast.response(U), ref.response(U), rtol=RTOL, atol=1e-14)
    w = np.random.default_rng(12).normal(0.0, 1e-3, (N, 6))
    np.testing.assert_array_equal(fast.simulate(U, w), ref.simulate(U, w))  # a disturbance: casadi's path


def assert_same_jacobians(got, want) -> None:
    """Jacobians summed in another order (chain rule over the sub-steps against casadi's AD of the unrolled step):
    equal to round-off of the largest entry."""
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape
        np.testing.assert_allclose(g, w, rtol=1e-10, atol=1e-13 * np.abs(w).max())


@needs_cc
@pytest.mark.parametrize("seed, T, substeps", [(3, 0.012, None), (4, 0.002, 3)])
def test_nonlinear_trial_of_the_arm_linearises_in_c_like_casadi(seed, T, substeps):
    from workbench.nonlinear import NonlinearTrial

    arm = perturbed_arm(seed, 9.81)
    N = 30
    Kp, Kv, U, x0 = command(arm, T, N, seed=seed)
    fast = NonlinearTrial.arm(arm, T, Kp, Kv, N, x0)
    ref = NonlinearTrial(arm.servo_step(T, Kp, Kv), fast.C, N, T, x0)
    X = ref.simulate(U) + np.random.default_rng(seed).normal(0.0, 0.1, (N + 1, 6))  # off the trajectory too
    assert_same_jacobians(fast.jacobians(X, U), ref.jacobians(X, U))
    assert_same_jacobians(fast.state_jacobians(X, U), ref.state_jacobians(X, U))
    compiled = arm.compiled_trial(T, Kp, Kv, substeps)
    step = arm.servo_step(T, Kp, Kv, substeps)
    assert_same_jacobians(compiled.jacobians(X, U), NonlinearTrial(step, fast.C, N, T, x0).state_jacobians(X, U))


# ---------------------------------------------------------------------- a model that is not the arm
def pendulum(x, u):
    return ca.vertcat(x[1], -9.81 * ca.sin(x[0]) - 0.3 * x[1] + u[0])


@needs_cc
def test_generic_model_against_discretize_with_state_feedback():
    rng = np.random.default_rng(8)
    plant = NonlinearPlant(pendulum, [[1.0, 0.0]], nx=2, nu=1)
    T, n = 0.02, 5
    K = np.array([[4.0, 0.0]])  # a structural zero, left out as in with_state_feedback
    ref = plant.discretize(T, substeps=n).with_state_feedback(K).trial(200, x0=[0.5, 0.0])
    V = rng.normal(0.0, 2.0, (200, 1))
    fast = CompiledRK4Trial.build(plant.f, K, T, n)
    assert fast is not None
    X = fast([0.5, 0.0], V)
    np.testing.assert_allclose(X, ref.simulate(V), rtol=RTOL, atol=1e-15)
    assert_same_jacobians(fast.jacobians(X, V), ref.state_jacobians(X, V))
    with pytest.raises(DimensionError, match="K"):
        CompiledRK4Trial.build(plant.f, np.zeros((2, 2)), T, n)
    with pytest.raises(DimensionError, match="v must have shape"):
        fast([0.5, 0.0], V.T)


# ---------------------------------------------------------------------- fallback and cache
def reference_and_fallback(capsys):
    arm = TwoLinkArm.suzuki()
    T = 0.012
    Kp, Kv, U, x0 = command(arm, T, 40, seed=9)
    assert arm.compiled_trial(T, Kp, Kv) is None
    got = arm.simulate_trial(T, Kp, Kv, U, x0)
    again = arm.simulate_trial(T, Kp, Kv, U, x0)
    ref = arm.simulate_trial(T, Kp, Kv, U, x0, compiled=False)
    np.testing.assert_array_equal(got.x, ref.x)
    np.testing.assert_array_equal(again.x, ref.x)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "two-link arm trial in C" in ln]
    assert len(lines) == 1 and "casadi's mapaccum" in lines[0]  # one line, once
    return lines[0]


def test_fallback_without_compiler(monkeypatch, capsys):
    monkeypatch.setattr(nl, "c_compiler", lambda: None)
    assert "no C compiler" in reference_and_fallback(capsys)


def test_fallback_with_workbench_no_jit(monkeypatch, capsys):
    monkeypatch.setenv("WORKBENCH_NO_JIT", "1")
    assert "WORKBENCH_NO_JIT" in reference_and_fallback(capsys)


@needs_cc
def test_fallback_when_compilation_fails(monkeypatch, capsys):
    monkeypatch.setattr(nl, "COMPILE_FLAGS", (*nl.COMPILE_FLAGS, "--no-such-option-for-the-compiler"))
    monkeypatch.setattr(nl, "_LIBRARIES", {})
    assert "failed" in reference_and_fallback(capsys)


def test_fallback_for_a_model_that_is_not_sx(capsys):
    x, u = ca.MX.sym("x", 2), ca.MX.sym("u", 1)
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], -x[0] + u)])
    assert CompiledRK4Trial.build(f, np.zeros((1, 2)), 0.1, 2, what="pendulum in C") is None
    assert "not a casadi SX Function" in capsys.readouterr().err


@needs_cc
def test_library_is_loaded_from_the_disk_cache_without_compiling(monkeypatch):
    arm = perturbed_arm(10, 0.0)
    T = 0.012
    Kp, Kv, U, x0 = command(arm, T, 30, seed=10)
    first = arm.simulate_trial(T, Kp, Kv, U, x0)
    monkeypatch.setattr(nl, "_LIBRARIES", {})  # a new process: nothing loaded yet

    def no_compiler(*args, **kwargs):
        raise AssertionError(f"compiled again: {args}")

    monkeypatch.setattr(subprocess, "run", no_compiler)
    fresh = TwoLinkArm(arm.params, arm.motors)
    assert fresh.compiled_trial(T, Kp, Kv) is not None
    np.testing.assert_array_equal(fresh.simulate_trial(T, Kp, Kv, U, x0).x, first.x)


@needs_cc
def test_a_cache_others_can_write_is_not_used(tmp_path, monkeypatch):
    home = tmp_path / "shared"
    (home / "ilc-workbench" / "compiled").mkdir(parents=True)
    os.chmod(home / "ilc-workbench" / "compiled", 0o777)
    monkeypatch.setenv("XDG_CACHE_HOME", str(home))
    assert nl.cache_dir() is None
    monkeypatch.setattr(nl, "_LIBRARIES", {})
    arm = perturbed_arm(11, 0.0)
    assert_same_trial(arm, 0.012, 30, seed=11)  # compiled in a private temporary directory instead
    assert not list((home / "ilc-workbench" / "compiled").iterdir())
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "mine"))
    mine = nl.cache_dir()
    assert mine is not None and stat.S_IMODE(mine.stat().st_mode) == 0o700
    os.chmod(mine.parent, 0o777)  # whoever can write the parent can swap the directory
    assert nl.cache_dir() is None


# ---------------------------------------------------------------------- sweep with one worker (issue 14)
def blas_threads(_point) -> list[int]:
    """The thread counts of the BLAS / OpenMP pools loaded in this process, as the sweep's function sees them."""
    from threadpoolctl import threadpool_info

    return [info["num_threads"] for info in threadpool_info()]


def test_one_worker_sweep_runs_with_one_blas_thread_and_restores_the_limit():
    from threadpoolctl import threadpool_limits

    from workbench.sweeps import sweep

    with threadpool_limits(2):  # as on a machine of 2 cores or more, whatever this one has
        before = blas_threads(None)
        assert before and max(before) == 2  # numpy's BLAS is loaded: a real check
        assert sweep(blas_threads, [0, 1, 2], workers=1) == [[1] * len(before)] * 3
        assert blas_threads(None) == before  # this process gets its threads back
        assert sweep(blas_threads, [0], workers=2) == [before]  # one point alone keeps its BLAS threads


def test_coupled_linearisations_share_one_jacobian_function():
    arm = TwoLinkArm.suzuki()
    T = 0.012
    Kp, Kv = arm.design_gains(T)
    qs = ([0.3, 1.2], [-0.4, 2.0])
    first = [arm.linearise_coupled(q, T, Kp, Kv) for q in qs]  # the second reuses the first's Jacobian Function
    assert len(arm._linearisations) == 1
    for q, got in zip(qs, first, strict=True):
        fresh = TwoLinkArm.suzuki().linearise_coupled(q, T, Kp, Kv)
        for g, f in zip(got, fresh, strict=True):
            np.testing.assert_array_equal(g.A, f.A)
            np.testing.assert_array_equal(g.B, f.B)
    assert not np.allclose(first[0][0].A, first[1][0].A)  # the configurations differ: a real check
