"""The Riccati-factored interior point (workbench/riccati_ipm.py) against PIQP (workbench/structured_qp.py).

* on seeded random stable plants (SISO with 4 states and 2x2 with 3: the cases of test_structured_qp.py) with input and
  rate bounds (and output bounds on half of them), some of each family active: the same optimum as PIQP (objective
  to 1e-6 at both solvers' defaults; the decision vector to 1e-5 of its scale at tight tolerances, where it is
  determined), the interior point's certificate below 1e-6, its own iterations (no delegation to PIQP);
* the kernels' Python functions (no numba) give the compiled result to round-off;
* an infeasible set raises PIQP's InfeasibleError (the trial is handed to PIQP, which names the families);
  non-convergence within max_iter is handed to PIQP and recorded;
* refusals: a family that couples distant samples, the dense formulation, unknown settings, no numba;
* NormOptimal(solver="RICCATI_IPM"): the same update as PIQP's; without numba PIQP with a one-line notice.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from tests.optimality.test_structured_qp import TIGHT_PIQP, case, random_plant
from workbench import InfeasibleError, NormOptimal, Plant, _jit, lift, vec
from workbench.convex import ConstraintFamily, lifted_programme
from workbench.exceptions import ArgumentError, CapabilityError, OutOfRangeError
from workbench.riccati_ipm import RiccatiIPM
from workbench.structured_qp import PIQPProgramme

needs_numba = pytest.mark.skipif(not _jit.available(), reason="numba is not installed")

TIGHT = {"eps_abs": 1e-10, "eps_rel": 1e-10, "eps_duality_gap_abs": 1e-10, "eps_duality_gap_rel": 1e-10}


def programme(seed: int, output: bool, N: int = 60):
    """The case's programme with input and rate bounds (and output bounds if ``output``)."""
    op, lifted, ref, u, e = case(seed, N)
    names = {"input bounds", "rate bounds"} | ({"output bounds"} if output else set())
    qp = dataclasses.replace(op.programme_, families=tuple(f for f in op.programme_.families if f.name in names),
                             _cache={})
    return qp, lifted, ref, u, e


@needs_numba
@pytest.mark.parametrize("seed", [0, 1, 4, 8, 9])  # SISO with 4 states, 2x2 with 3: two compiled sizes (8 s each cold)
@pytest.mark.parametrize("output", [False, True], ids=["box+rate", "box+rate+output"])
def test_same_optimum_as_piqp(seed, output):
    qp, lifted, ref, u, e = programme(seed, output)
    for _trial in range(2):
        ipm = RiccatiIPM(qp)
        a, b = ipm.solve(u, e), PIQPProgramme(qp).solve(u, e)
        assert ipm.delegations_ == 0, ipm.last_delegation_
        assert a.status == b.status == "optimal"
        assert abs(a.objective - b.objective) <= 1e-6 * abs(b.objective)
        assert a.certificate.max_residual < 1e-6, a.certificate
        assert set(a.multipliers) == {f.name for f in qp.families}
        # the decision vector where it is determined: both at tight tolerances
        tight = RiccatiIPM(qp, TIGHT)
        a_t, b_t = tight.solve(u, e), PIQPProgramme(qp, TIGHT_PIQP).solve(u, e)
        assert tight.delegations_ == 0, tight.last_delegation_
        np.testing.assert_allclose(a_t.z, b_t.z, rtol=0, atol=1e-5 * np.abs(b_t.z).max())
        np.testing.assert_allclose(a_t.nu, b_t.nu, rtol=0, atol=1e-4 * np.abs(b_t.nu).max())
        active = a.certificate.active
        assert active["input bounds"] > 0 and active["rate bounds"] > 0, active
        big = max(np.abs(v).max() for pair in b_t.multipliers.values() for v in pair)
        for name, (lo, hi) in b_t.multipliers.items():  # the same forces (a marginal row may sit at its bound)
            np.testing.assert_allclose(a_t.multipliers[name][0], lo, rtol=0, atol=1e-4 * big)
            np.testing.assert_allclose(a_t.multipliers[name][1], hi, rtol=0, atol=1e-4 * big)
        u = u + qp.input_of(a.z)
        e = vec(ref) - vec(lifted.response(u.reshape(-1, lifted.nu)))


@needs_numba
@pytest.mark.parametrize("seed", [0, 1])
def test_python_kernels_equal_the_compiled_ones(seed, monkeypatch):
    qp, lifted, ref, u, e = programme(seed, output=True, N=15)
    a = RiccatiIPM(qp).solve(u, e)
    monkeypatch.setattr(_jit, "available", lambda: False)
    slow = RiccatiIPM(qp, allow_python=True)
    assert not slow.compiled
    b = slow.solve(u, e)
    np.testing.assert_allclose(b.z, a.z, rtol=0, atol=1e-10 * np.abs(a.z).max())


def test_without_numba_it_refuses(monkeypatch):
    qp, *_ = programme(0, output=False, N=10)
    monkeypatch.setattr(_jit, "available", lambda: False)
    with pytest.raises(CapabilityError, match="numba"):
        RiccatiIPM(qp)


@needs_numba
@pytest.mark.parametrize("seed", [0, 1])
def test_an_infeasible_set_raises_piqps_error(seed):
    rng = np.random.default_rng(seed)
    n_io = 1 + seed
    plant = random_plant(rng, 4 if n_io == 1 else 3, n_io)  # the compiled sizes of the other tests
    N = 30
    lifted = lift(plant, N)
    op = NormOptimal(bounds=(-1e-3, 1e-3), output_bounds=(0.5, 2.0), rate_bounds=(-1.0, 1.0),
                     solver="PIQP").design(lifted, np.zeros((N, n_io)))
    u, e = np.zeros(N * n_io), np.ones(N * n_io)
    with pytest.raises(InfeasibleError) as theirs:
        PIQPProgramme(op.programme_).solve(u, e)
    ipm = RiccatiIPM(op.programme_)
    with pytest.raises(InfeasibleError) as ours:
        ipm.solve(u, e)
    assert str(ours.value) == str(theirs.value)
    assert "bounds cannot be met" in str(ours.value)
    assert ipm.delegations_ == 1 and ipm.last_delegation_


@needs_numba
def test_non_convergence_is_handed_to_piqp():
    qp, lifted, ref, u, e = programme(4, output=False)
    ipm = RiccatiIPM(qp, {"max_iter": 2})
    sol = ipm.solve(u, e)
    assert ipm.delegations_ == 1 and "max_iter = 2" in ipm.last_delegation_
    ref_sol = PIQPProgramme(qp).solve(u, e)
    assert abs(sol.objective - ref_sol.objective) <= 1e-9 * abs(ref_sol.objective)


@needs_numba
def test_refusals():
    qp, lifted, ref, u, e = programme(0, output=False, N=20)
    n = qp.n
    far = sp.csr_matrix(([1.0, 1.0], ([0, 0], [0, 5])), shape=(1, n))  # u(0) + u(5) <= 1
    bad = dataclasses.replace(qp, families=qp.families + (ConstraintFamily(
        "linear inequalities", far, np.array([-np.inf]), np.array([1.0]), lambda u_, e_: np.zeros(1)),), _cache={})
    with pytest.raises(ArgumentError, match="linear inequalities family is not stage-wise"):
        RiccatiIPM(bad)
    # a stage-wise general row (u(4) - u(3) <= 1) is accepted
    near = sp.csr_matrix(([-1.0, 1.0], ([0, 0], [3, 4])), shape=(1, n))
    ok = dataclasses.replace(qp, families=qp.families + (ConstraintFamily(
        "linear inequalities", near, np.array([-np.inf]), np.array([1.0]), lambda u_, e_: np.zeros(1)),), _cache={})
    sol = RiccatiIPM(ok).solve(u, e)
    assert abs(sol.objective - PIQPProgramme(ok).solve(u, e).objective) <= 1e-6 * abs(sol.objective)
    op = NormOptimal(bounds=(-1, 1), formulation="dense", solver="CLARABEL").design(lifted)
    with pytest.raises(ArgumentError, match="'sparse' formulation"):
        RiccatiIPM(op.programme_)
    with pytest.raises(ArgumentError, match="unknown setting 'eps'"):
        RiccatiIPM(qp, {"eps": 1e-3})
    with pytest.raises(OutOfRangeError, match="max_iter"):
        RiccatiIPM(qp, {"max_iter": 0})


@needs_numba
@pytest.mark.parametrize("seed", [0, 1])
def test_norm_optimal_takes_it_when_asked(seed):
    op, lifted, ref, u, e = case(seed, N=40)
    kw = {k: getattr(op, k) for k in ("Q", "R", "S", "bounds", "rate_bounds", "output_bounds")}
    ours = NormOptimal(solver="RICCATI_IPM", **kw).design(lifted, ref)
    theirs = NormOptimal(solver="PIQP", **kw).design(lifted, ref)
    assert ours.backend_ == "RICCATI_IPM" and ours.method_ == "riccati_ipm"
    assert NormOptimal(**kw).design(lifted, ref).backend_ == "PIQP"  # "auto" is unchanged
    U, E = u.reshape(-1, lifted.nu), e.reshape(-1, lifted.ny)
    a, b = ours.update(U, E), theirs.update(U, E)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-4 * np.abs(b).max())
    assert abs(ours.objective_ - theirs.objective_) <= 1e-6 * abs(theirs.objective_)
    assert ours.certificate_.max_residual < 1e-6


def test_norm_optimal_without_numba_uses_piqp(monkeypatch, capsys):
    op, lifted, ref, u, e = case(0, N=20)
    monkeypatch.setattr(_jit, "available", lambda: False)
    kw = {k: getattr(op, k) for k in ("Q", "R", "S", "bounds", "rate_bounds", "output_bounds")}
    ours = NormOptimal(solver="RICCATI_IPM", **kw).design(lifted, ref)
    assert ours.backend_ == "PIQP" and ours.method_ == "piqp"
    assert "RICCATI_IPM" in capsys.readouterr().err


def chain(r: int) -> Plant:
    """A stable SISO chain of 4 states (the compiled size of the other tests) with relative degree ``r``: the input
    enters state 1, the output reads state ``r`` (r >= 1) or state 1 with a direct feed-through (r = 0)."""
    A = np.diag([0.9, 0.8, 0.7, 0.6]) + np.diag([0.5, 0.4, 0.3], -1)
    C = np.zeros((1, 4))
    C[0, max(r, 1) - 1] = 1.0
    return Plant.from_ss(A, np.eye(4)[:, :1], C, [[0.3 if r == 0 else 0.0]], dt=0.01)


@needs_numba
@pytest.mark.parametrize("r", [0, 1, 2])
def test_every_relative_degree_and_time_varying_weights(r):
    """Output sample i at time i + r: r = 0 (D != 0: the output row and the cost pair du(i) with dx(i), one stage),
    r = 1, r = 2 (T = N + 1 stages, the last inputs without a transition); per-sample weights."""
    N = 40
    lifted = lift(chain(r), N)
    assert lifted.r == r
    rng = np.random.default_rng(7)
    ref = np.sin(2 * np.pi * np.arange(N) / N)[:, None]
    op = NormOptimal(Q=rng.uniform(0.5, 2.0, N), R=1e-2, bounds=(-0.3, 0.3), rate_bounds=(-0.05, 0.05),
                     output_bounds=(-0.9, 0.9), solver="PIQP").design(lifted, ref)
    u = np.zeros(N)
    e = vec(ref) - vec(lifted.response(u[:, None]))
    ipm = RiccatiIPM(op.programme_)
    a, b = ipm.solve(u, e), PIQPProgramme(op.programme_).solve(u, e)
    assert ipm.delegations_ == 0, ipm.last_delegation_
    assert abs(a.objective - b.objective) <= 1e-6 * abs(b.objective)
    assert a.certificate.max_residual < 1e-6, a.certificate
    assert sum(n > 0 for n in a.certificate.active.values()) >= 2, a.certificate.active  # two families at a bound


@needs_numba
def test_without_rate_bounds_no_extra_state():
    """Input and output bounds only: the stage vector is the plant's state and input (no previous input)."""
    op, lifted, ref, u, e = case(0)
    qp = dataclasses.replace(op.programme_, families=tuple(f for f in op.programme_.families if f.name != "rate bounds"),
                             _cache={})
    ipm = RiccatiIPM(qp)
    assert not ipm.augmented and ipm.nX == lifted.plant.nx
    a, b = ipm.solve(u, e), PIQPProgramme(qp).solve(u, e)
    assert ipm.delegations_ == 0, ipm.last_delegation_
    assert abs(a.objective - b.objective) <= 1e-6 * abs(b.objective)
    assert a.certificate.max_residual < 1e-6 and a.certificate.active["input bounds"] > 0


@needs_numba
def test_time_varying_dynamics():
    """A linear time-varying model (lifted_programme's time_varying): the transitions read row by row from A_eq."""
    N = 40
    plant = chain(1)
    lifted = lift(plant, N)
    op = NormOptimal(R=1e-2, bounds=(-0.3, 0.3), rate_bounds=(-0.05, 0.05), solver="PIQP").design(lifted)
    T = N + lifted.r - 1
    wobble = 1.0 + 0.2 * np.sin(np.arange(T) / 3.0)
    A_t = plant.A[None] * wobble[:, None, None]
    B_t = plant.B[None] * wobble[:, None, None]
    qp = lifted_programme(lifted, *op._weights, None, "sparse", lambda Y, Eu: list(op.programme_.families),
                          time_varying=(A_t, B_t))
    ref = np.sin(2 * np.pi * np.arange(N) / N)
    u, e = np.zeros(N), ref.copy()
    ipm = RiccatiIPM(qp)
    assert ipm._A.shape[0] == T  # one transition per time
    a, b = ipm.solve(u, e), PIQPProgramme(qp).solve(u, e)
    assert ipm.delegations_ == 0, ipm.last_delegation_
    assert abs(a.objective - b.objective) <= 1e-6 * abs(b.objective)
    assert a.certificate.max_residual < 1e-6 and sum(a.certificate.active.values()) > 0
