"""Resource limits: the memory budget of dense lifted work, trial lengths and counts, graph sizes.

References are independent of the code under test: ``/proc/meminfo`` for the machine's memory, the
byte count ``8 rows cols`` by hand, ``scipy.signal.dlsim`` and a Toeplitz matrix of ``scipy.linalg``
for the lifted plant, numpy for the trial-to-trial map's spectral radius.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import workbench
from workbench import Plant, PType, _limits, lift, lifted_criteria, run_trials
from workbench.exceptions import ArgumentError, LimitError, MemoryBudgetError, OutOfRangeError, WorkbenchError


@pytest.fixture(autouse=True)
def _clean_limits(monkeypatch):
    """Every test starts from the default budget and limits, and leaves them so."""
    monkeypatch.delenv("WORKBENCH_MEMORY_BUDGET", raising=False)
    monkeypatch.delenv("WORKBENCH_LIMITS", raising=False)
    previous = workbench.set_memory_budget(None)
    yield
    workbench.set_memory_budget(previous)


def first_order(a: float = 0.8) -> Plant:
    """``y(k+1) = a y(k) + u(k)``: Markov parameters ``h_k = a^(k-1)``, relative degree 1."""
    return Plant.from_ss([[a]], [[1.0]], [[1.0]], dt=0.01)


# ----------------------------------------------------------------------------- the budget
def test_physical_memory_matches_proc_meminfo():
    with open("/proc/meminfo") as fh:
        total_kib = next(int(line.split()[1]) for line in fh if line.startswith("MemTotal:"))
    assert _limits.physical_memory() == pytest.approx(total_kib * 1024, rel=0.01)
    assert workbench.get_memory_budget() == int(0.25 * _limits.physical_memory())


@pytest.mark.parametrize(("text", "nbytes"), [
    ("123456", 123456), ("2G", 2 * 1024**3), ("1.5M", 3 * 512 * 1024), ("64KiB", 65536), ("1e9", 10**9),
])
def test_budget_from_the_environment(monkeypatch, text, nbytes):
    monkeypatch.setenv("WORKBENCH_MEMORY_BUDGET", text)
    assert workbench.get_memory_budget() == nbytes
    assert workbench.set_memory_budget(777) is None  # the explicit budget wins over the environment
    assert workbench.get_memory_budget() == 777
    assert workbench.set_memory_budget(None) == 777


@pytest.mark.parametrize("text", ["lots", "-5", "0", "2X", "1G 2G"])
def test_bad_budget_in_the_environment(monkeypatch, text):
    monkeypatch.setenv("WORKBENCH_MEMORY_BUDGET", text)
    with pytest.raises(OutOfRangeError, match="WORKBENCH_MEMORY_BUDGET: expected a positive number of bytes"):
        workbench.get_memory_budget()


@pytest.mark.parametrize(("value", "cls"), [(0, OutOfRangeError), (-1, OutOfRangeError), (float("nan"), OutOfRangeError),
                                            ("1G", TypeError), (True, TypeError)])
def test_bad_explicit_budget(value, cls):
    with pytest.raises(cls, match="set_memory_budget: nbytes"):
        workbench.set_memory_budget(value)


def test_G_beyond_the_budget_raises_before_allocating():
    N = 3000
    lifted = lift(first_order(), N)
    need = 2 * 8 * N * N  # G and the gather's block array of the same size, float64
    workbench.set_memory_budget(need - 1)
    with pytest.raises(MemoryBudgetError) as info:
        _ = lifted.G
    msg = str(info.value)
    assert f"({need} bytes)" in msg and f"({need - 1} bytes)" in msg
    for hint in ("LiftedSystem.G", "apply / apply_adjoint", "shorter trial", "set_memory_budget",
                 "WORKBENCH_MEMORY_BUDGET"):
        assert hint in msg
    assert isinstance(info.value, WorkbenchError) and isinstance(info.value, MemoryError)
    assert not isinstance(info.value, ArgumentError)
    assert "G" not in lifted._cache
    # with exactly the bytes it needs, G is built and is the Toeplitz matrix of h_k = 0.8^(k-1)
    workbench.set_memory_budget(need)
    h = 0.8 ** np.arange(N)
    np.testing.assert_allclose(lifted.G, scipy.linalg.toeplitz(h, np.zeros(N)), rtol=1e-12, atol=1e-15)


def test_a_long_trial_is_refused_instantly_by_default():
    lifted = lift(first_order(), 10**6)  # G would need 16 TB
    t0 = time.perf_counter()
    with pytest.raises(MemoryBudgetError, match="LiftedSystem.G: the dense \\(1000000, 1000000\\) lifted plant"):
        _ = lifted.G
    with pytest.raises(MemoryBudgetError, match="LiftedSystem.G_disturbance"):
        _ = lifted.G_disturbance
    assert time.perf_counter() - t0 < 1.0


def test_within_the_dense_limit_but_beyond_the_budget_apply_takes_the_structured_path():
    N = 1500
    plant = first_order(0.9)
    lifted = lift(plant, N)
    workbench.set_memory_budget(10**6)  # < 2 * 8 * N^2 = 36 MB
    u = np.sin(0.01 * np.arange(N))[:, None]
    y = lifted.apply(u)
    assert "G" not in lifted._cache
    # scipy: y(k) = sum_{l<k} 0.9^(k-1-l) u(l); lifted pairs u(i) with y(i + 1)
    _, y_ref, _ = scipy.signal.dlsim((np.array([[0.9]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]]), 0.01),
                                  np.vstack([u, [[0.0]]]))
    np.testing.assert_allclose(y, y_ref[1:], rtol=1e-10, atol=1e-12)
    e = np.cos(0.02 * np.arange(N))[:, None]
    h = 0.9 ** np.arange(N)
    np.testing.assert_allclose(lifted.apply_adjoint(e)[:, 0], scipy.linalg.toeplitz(h, np.zeros(N)).T @ e[:, 0],
                               rtol=1e-10, atol=1e-10)
    assert "G" not in lifted._cache


def test_lifted_criteria_checks_the_budget():
    N = 400
    G = scipy.linalg.toeplitz(0.5 ** np.arange(N), np.zeros(N))
    L0 = np.eye(N)
    # with the budget, the spectral radius of the triangular map is |1 - h_1| = 0 ... by numpy
    assert lifted_criteria(G, L0).spectral_radius == pytest.approx(np.max(np.abs(np.diag(np.eye(N) - G))), abs=1e-15)
    workbench.set_memory_budget(3 * 8 * N * N - 1)
    with pytest.raises(MemoryBudgetError, match="lifted_criteria: the dense trial-to-trial map of a 400-sample"):
        lifted_criteria(G, L0)
    with pytest.raises(MemoryBudgetError, match="learning_criterion"):
        lifted_criteria(G, L0, L1=0.1 * L0)


# ----------------------------------------------------------------------------- lengths and counts
def test_trial_length_limit_and_its_overrides(monkeypatch):
    with pytest.raises(LimitError, match=r"lift: N = 10000001 exceeds the limit of 10000000") as info:
        lift(first_order(), 10**7 + 1)
    assert "WORKBENCH_LIMITS='N=10000001'" in str(info.value)
    assert isinstance(info.value, OutOfRangeError)
    assert lift(first_order(), 10**7 + 1, max_samples=2 * 10**7).N == 10**7 + 1  # lazy: nothing dense is built
    monkeypatch.setenv("WORKBENCH_LIMITS", "N=100")
    with pytest.raises(LimitError, match="N = 101 exceeds the limit of 100"):
        lift(first_order(), 101)
    assert lift(first_order(), 100).N == 100


def test_trial_count_limit_and_its_override(monkeypatch):
    lifted = lift(first_order(), 20)
    ref = np.ones((20, 1))
    with pytest.raises(LimitError, match=r"run_trials: n_trials = 100001 exceeds the limit of 100000"):
        run_trials(lifted, PType(0.5), ref, 10**5 + 1)
    monkeypatch.setenv("WORKBENCH_LIMITS", "n_trials=3, N=50")
    with pytest.raises(LimitError, match="n_trials = 4 exceeds the limit of 3"):
        run_trials(lifted, PType(0.5), ref, 4)
    hist = run_trials(lifted, PType(0.5), ref, 3)
    # P-type on h_1 = 1: the first sample's error contracts by |1 - p h_1| = 0.5 per trial
    assert hist.e[-1][0, 0] == pytest.approx(0.5**2 * hist.e[0][0, 0], rel=1e-12)


@pytest.mark.parametrize("text", ["N", "M=5", "N=0", "N=many", "n_trials=-3"])
def test_bad_limits_in_the_environment(monkeypatch, text):
    monkeypatch.setenv("WORKBENCH_LIMITS", text)
    with pytest.raises(OutOfRangeError, match="WORKBENCH_LIMITS"):
        lift(first_order(), 10)


# ----------------------------------------------------------------------------- graphs that do not grow
def test_arm_trial_graph_does_not_grow_with_the_trial():
    from workbench.simulation.arm import TwoLinkArm

    arm = TwoLinkArm.suzuki()
    T = 0.001
    Kp, Kv = arm.design_gains(T)
    step = arm.servo_step(T, Kp, Kv).n_instructions()
    sizes = {N: arm.trial_function(T, Kp, Kv, N).n_instructions() for N in (100, 1000, 5000, 20000)}
    # one integrator step, called by mapaccum (nested maps for large N): measured 40, 40, 20, 8 instructions
    # around a step of several hundred; unrolled, the trial would be about N times the step
    assert max(sizes.values()) <= 64, sizes
    assert step > 64


def test_response_with_a_disturbance_simulates_when_only_G_fits():
    N = 800
    A, B, C = np.array([[0.5, 0.1], [0.0, 0.7]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    lifted = lift(Plant.from_ss(A, B, C, dt=0.01), N)
    r = lifted.r
    workbench.set_memory_budget(2 * 8 * N * N + 8 * N * N)  # G (N x N) fits, G_w (N x 2N) does not
    rng = np.random.default_rng(1)
    u, w = rng.standard_normal((N, 1)), rng.standard_normal((N, 2))
    y = lifted.response(u, w)
    assert "Gw" not in lifted._cache
    # scipy on x(k+1) = A x + B u + w, y = C x: u(i) pairs with y(i + r)
    _, y_ref, _ = scipy.signal.dlsim((A, np.hstack([B, np.eye(2)]), C, np.zeros((1, 3)), 0.01),
                                     np.vstack([np.hstack([u, w]), np.zeros((r, 3))]))
    np.testing.assert_allclose(y, y_ref[r:], rtol=1e-10, atol=1e-12)
    with pytest.raises(MemoryBudgetError, match="response\\(u, w\\) simulates the state disturbance"):
        _ = lifted.G_disturbance
