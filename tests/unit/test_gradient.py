"""Gradient and ModelFree (workbench.operators.gradient) against closed forms on explicit matrices.

References are built independently of ``workbench.lifted``: the lifted plant from the impulse response of
``scipy.signal.dlsim`` (a Toeplitz matrix), its adjoint as a correlation with numpy, its induced norm from numpy's
SVD and, for long trials, from the peak of ``|G(e^{jwT})|`` on a dense grid (the finite-trial norm tends to it).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

from workbench import Gradient, ModelFree, Plant, lift, vec
from workbench.exceptions import ArgumentError, ArgumentTypeError, CapabilityError, DimensionError, OutOfRangeError
from workbench.lifted import DENSE_LIMIT
from workbench.operators.gradient import induced_norm
from workbench.stability import lifted_criteria

DT = 0.01
NUM, DEN = [0.5, -0.15], np.polymul([1.0, -0.8], [1.0, -0.5])
#: G(z) = 0.5 (z - 0.3) / ((z - 0.8)(z - 0.5)): relative degree 1
MODEL = Plant.from_tf(NUM, DEN, DT, name="model")
#: the true plant: 30 % more gain and a slower pole
TRUE = Plant.from_tf([0.65, -0.195], np.polymul([1.0, -0.85], [1.0, -0.5]), DT, name="true")
N = 80


def markov(num, den, n: int, r: int = 1) -> np.ndarray:
    """h_r, ..., h_{r+n-1} of num/den from scipy's impulse response."""
    _, (h,) = sig.dimpulse((num, den, DT), n=n + r)
    return h[r:, 0]


def toeplitz_G(num, den, n: int) -> np.ndarray:
    h = markov(num, den, n)
    return sla.toeplitz(h, np.zeros(n))


G_MODEL = toeplitz_G(NUM, DEN, N)
G_TRUE = toeplitz_G([0.65, -0.195], np.polymul([1.0, -0.85], [1.0, -0.5]), N)
RNG = np.random.default_rng(12)
E = RNG.standard_normal((N, 1))
U = RNG.standard_normal((N, 1))


def test_the_reference_matrix_is_the_lifted_plant():
    np.testing.assert_allclose(lift(MODEL, N).G, G_MODEL, rtol=0, atol=1e-13)


# ---------------------------------------------------------------------------- Gradient
def test_fixed_step_update_is_u_plus_step_GT_e():
    op = Gradient(step=0.3).design(lift(MODEL, N))
    want = vec(U) + 0.3 * G_MODEL.T @ vec(E)
    np.testing.assert_allclose(vec(op.update(U, E)), want, rtol=0, atol=1e-12)
    L0, L1 = op.lifted_matrices()
    assert L1 is None
    np.testing.assert_allclose(L0, 0.3 * G_MODEL.T, rtol=0, atol=1e-13)
    assert op.tags().linear and not op.tags().causal and op.step_ == 0.3


def test_steepest_step_is_the_closed_form_and_minimises_the_next_model_error():
    op = Gradient().design(lift(MODEL, N))
    u1 = op.update(U, E)
    g = G_MODEL.T @ vec(E)
    beta = (g @ g) / np.sum((G_MODEL @ g) ** 2)
    assert op.step_ == pytest.approx(beta, rel=1e-12)
    np.testing.assert_allclose(vec(u1), vec(U) + beta * g, rtol=0, atol=1e-12)
    # the next model error e1 = e - beta G g is the minimum over a 1-D scan of steps
    steps = np.linspace(0.0, 3.0 * beta, 3001)
    norms = np.linalg.norm(vec(E)[None, :] - steps[:, None] * (G_MODEL @ g)[None, :], axis=1)
    best = np.linalg.norm(vec(E) - beta * G_MODEL @ g)
    assert best <= norms.min() + 1e-12
    assert steps[np.argmin(norms)] == pytest.approx(beta, abs=steps[1])
    # and ||e1||^2 = ||e||^2 - ||g||^4 / ||G g||^2
    assert best**2 == pytest.approx(np.sum(E**2) - (g @ g) ** 2 / np.sum((G_MODEL @ g) ** 2), rel=1e-12)
    assert not op.tags().linear
    with pytest.raises(CapabilityError, match="steepest"):
        op.lifted_matrices()


def test_steepest_descent_decreases_the_model_error_every_trial():
    tr = lift(MODEL, N)
    r = np.sin(2 * np.pi * np.arange(N) / N)[:, None]
    op = Gradient().design(tr)
    u = np.zeros((N, 1))
    norms = []
    for _ in range(30):
        e = r - tr.response(u)
        norms.append(np.linalg.norm(e))
        u = op.update(u, e)
    assert np.all(np.diff(norms) < 0)
    assert norms[-1] < 0.05 * norms[0]


def test_fixed_step_convergence_condition_is_two_over_norm_squared():
    tr = lift(MODEL, N)
    sigma = np.linalg.svd(G_MODEL, compute_uv=False)
    limit = 2.0 / sigma[0] ** 2
    op = Gradient(step=1.0).design(tr)
    assert op.step_limit() == pytest.approx(limit, rel=1e-10)
    for factor, converges in ((0.95, True), (1.05, False)):
        beta = factor * limit
        crit = lifted_criteria(G_MODEL, beta * G_MODEL.T)
        # I - beta G G^T is symmetric with eigenvalues 1 - beta sigma_i^2
        assert crit.induced_norm == pytest.approx(np.max(np.abs(1 - beta * sigma**2)), rel=1e-9)
        assert bool(crit.monotone) is converges and bool(crit.asymptotic) is converges
        law = Gradient(step=beta).design(tr)
        e0 = G_MODEL @ np.linalg.svd(G_MODEL)[2][0]  # the worst direction (top right singular vector)
        u, r = np.zeros((N, 1)), e0[:, None]
        first = np.linalg.norm(r - tr.response(u))
        for _ in range(40):
            u = law.update(u, r - tr.response(u))
        last = np.linalg.norm(r - tr.response(u))
        assert bool(last < first) is converges


def test_long_trial_uses_the_adjoint_system_and_arpack():
    n = DENSE_LIMIT + 100
    tr = lift(MODEL, n)
    e = np.random.default_rng(3).standard_normal((n, 1))
    op = Gradient(step=0.2).design(tr)
    got = op.update(np.zeros((n, 1)), e)
    h = markov(NUM, DEN, n)
    want = 0.2 * np.correlate(e[:, 0], h, mode="full")[n - 1:]  # (G^T e)(l) = sum_{i >= l} h_{i - l + r} e(i)
    np.testing.assert_allclose(got[:, 0], want, rtol=0, atol=1e-10 * np.abs(want).max())
    assert "G" not in tr._cache  # no dense G was built  # noqa: SLF001
    # a long trial of a stable model: the bound 2 / ||G||_inf^2, with ||G||_inf the peak of |G(e^{jwT})| (w = 0)
    w = np.linspace(0, np.pi / DT, 20001)
    peak = np.abs(MODEL.frequency_response(w)[:, 0, 0]).max()
    assert op.step_limit() == pytest.approx(2.0 / peak**2, rel=1e-9)


def test_induced_norm_of_a_long_unstable_trial_by_arpack(monkeypatch):
    # an unstable plant has no H-infinity norm: above the dense limit (lowered here to keep the dense SVD of the
    # reference cheap) the norm comes from ARPACK on apply / apply_adjoint
    import workbench.operators.gradient as gradient

    monkeypatch.setattr(gradient, "_DENSE_NORM_LIMIT", 50)
    n = 300
    unstable = Plant.from_tf([1.0], [1.0, -1.01], DT)
    h = markov([1.0], [1.0, -1.01], n)
    want = np.linalg.norm(sla.toeplitz(h, np.zeros(n)), 2)
    assert induced_norm(lift(unstable, n)) == pytest.approx(want, rel=1e-8)


def test_gradient_refuses_bad_steps():
    for bad, err in ((0.0, OutOfRangeError), (-1.0, OutOfRangeError), ("big", ArgumentTypeError),
                     (True, ArgumentTypeError)):
        with pytest.raises(err, match="Gradient: step"):
            Gradient(step=bad)


# ---------------------------------------------------------------------------- ModelFree
class Plant_runs:
    """An experiment on a lifted trial that counts its runs."""

    def __init__(self, lifted):
        self.lifted, self.runs = lifted, 0

    def __call__(self, u):
        self.runs += 1
        return self.lifted.response(u)


def test_measured_gradient_equals_the_model_adjoint_when_plant_is_model():
    tr = lift(MODEL, N)
    op = ModelFree(step=0.4).design(tr)
    exp = Plant_runs(tr)
    u1 = op.update(U, E, experiment=exp)
    np.testing.assert_allclose(op.gradient_, tr.apply_adjoint(E), rtol=0, atol=1e-12)
    np.testing.assert_allclose(vec(u1), vec(U) + 0.4 * G_MODEL.T @ vec(E), rtol=0, atol=1e-12)
    assert exp.runs == 1 == op.tags().experiments


def test_measured_gradient_is_the_true_plants_adjoint():
    op = ModelFree(step=0.4).design(lift(MODEL, N))  # designed on the model: sizes only
    op.update(U, E, experiment=Plant_runs(lift(TRUE, N)))
    np.testing.assert_allclose(op.gradient_[:, 0], G_TRUE.T @ E[:, 0], rtol=0, atol=1e-12)
    assert np.abs(G_TRUE.T @ E[:, 0] - G_MODEL.T @ E[:, 0]).max() > 0.1  # the plants differ


def test_nonzero_initial_state_costs_one_more_run_and_is_removed():
    x0 = [0.4, -0.2]
    tr = lift(TRUE, N, x0=x0)
    op = ModelFree(step=0.4).design(lift(MODEL, N, x0=x0))
    assert op.tags().experiments == 2
    exp = Plant_runs(tr)
    op.update(U, E, experiment=exp)
    assert exp.runs == 2
    np.testing.assert_allclose(op.gradient_[:, 0], G_TRUE.T @ E[:, 0], rtol=0, atol=1e-12)


def test_model_free_learns_on_the_true_plant():
    tr = lift(TRUE, N)
    r = np.sin(2 * np.pi * np.arange(N) / N)[:, None]
    beta = 1.0 / np.linalg.norm(G_TRUE, 2) ** 2
    op = ModelFree(step=beta).design(lift(MODEL, N))
    u = np.zeros((N, 1))
    norms = []
    for _ in range(40):
        e = r - tr.response(u)
        norms.append(np.linalg.norm(e))
        u = op.update(u, e, experiment=tr.response)
    assert np.all(np.diff(norms) < 0)  # beta < 2 / ||G_true||^2: monotone
    # the closed form of 39 updates with the true adjoint: e_k = (I - beta G G^T)^k e_0
    M = np.eye(N) - beta * G_TRUE @ G_TRUE.T
    assert norms[-1] == pytest.approx(np.linalg.norm(np.linalg.matrix_power(M, 39) @ r[:, 0]), rel=1e-9)


def test_model_free_needs_an_experiment_and_one_channel():
    op = ModelFree(step=0.4).design(lift(MODEL, N))
    with pytest.raises(ArgumentError, match="experiment"):
        op.update(U, E)
    with pytest.raises(ArgumentTypeError, match="experiment"):
        op.update(U, E, experiment="the plant")
    mimo = Plant.from_ss(np.diag([0.7, 0.4]), np.eye(2), np.eye(2), dt=DT)
    with pytest.raises(DimensionError, match="one experiment per input-output pair"):
        ModelFree(step=0.1).design(lift(mimo, 10))
    with pytest.raises(ArgumentTypeError, match="ModelFree: step"):
        ModelFree(step=None)  # type: ignore[arg-type]
