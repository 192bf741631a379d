"""Kim and Bien, section 4: conditions, decreasing error, and the claims about Phi and Theta.

The reference implementation here is independent of the workbench's operators and lifting: the
plant is sampled by scipy's ``cont2discrete``, simulated by ``dlsim``, and the law (5) is a plain
loop over the samples.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal as sig

import workbench as wb
from workbench.problems import load_problem

pytestmark = pytest.mark.paper

A = np.array([[0.0, 1.0], [-1.0, -2.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[0.0, 1.0]])
H = 1e-3
N = 1000


def reference_kim_bien(gamma, lam, phi, theta, n_trials, h=H, n=N):
    """Eq. (5) on a grid, by hand: returns int|e_k| per trial (rectangle rule)."""
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete((A, B, C, np.zeros((1, 1))), h, method="zoh")
    t = np.arange(n + 1) * h
    yd = 12 * t * (1 - t)
    u = np.zeros(n + 1)
    dy_prev = np.zeros(n + 1)
    out = []
    for _ in range(n_trials):
        _, y, _ = sig.dlsim((Ad, Bd, Cd, Dd, h), u, x0=np.zeros(2))
        dy = yd - y[:, 0]  # dy[0] = 0: the reset
        out.append(h * np.sum(np.abs(dy[1:])))
        u_new = u.copy()
        for i in range(n):
            ddot = (dy[i + 1] - dy[i]) / h
            u_new[i] = u[i] + gamma * (ddot + lam * dy[i] + phi * (dy[i] - theta * dy_prev[i]))
        u, dy_prev = u_new, dy
    return np.array(out)


@pytest.fixture(scope="module")
def setup():
    prob = load_problem("kim_bien")
    plant = prob.plant().discretize(H)
    return prob, wb.lift(plant, N)


def ref_fn(t):
    return 12 * t * (1 - t)


def test_problem_file_matches_the_paper(setup):
    prob, _ = setup
    np.testing.assert_array_equal(prob.plant().A, A)
    g = prob.get("operator")
    assert (g["gamma"], g["lam"], g["phi"], g["theta"]) == (0.7, 0.7, 1.0, 0.7)


def test_conditions_by_hand(setup):
    """Eqs. (9), (15): rho = |1 - 0.7 * 1|, h0 = 0.7 |(-1, -2) + 1.7 (0, 1)|, h1 = 0.7 * 1 * 0.7."""
    prob, _ = setup
    c = wb.kim_bien_conditions(prob.plant(), 0.7, 0.7, 1.0, 0.7, 1.0)
    assert prob.expected["rho"].check(c.rho)
    np.testing.assert_allclose(c.rho, 0.3, rtol=1e-14)
    np.testing.assert_allclose(c.h0, 0.7 * np.hypot(1.0, 0.3), rtol=1e-14)
    np.testing.assert_allclose(c.h1, 0.49, rtol=1e-14)
    np.testing.assert_allclose(c.a, 1 + np.sqrt(2), rtol=1e-14)  # ||A||_2 of this A
    # at the bound, r + s = 1 in eq. (17); beyond it, the recursion (18) contracts
    r, s, _ = c.recursion(c.lambda_bound)
    np.testing.assert_allclose(r + s, 1.0, rtol=1e-9)
    r2, s2, sr2 = c.recursion(c.lambda_bound + 1.0)
    assert r2 + s2 < 1 and sr2 < 1


def test_fig1_error_decreases_and_matches_reference(setup):
    prob, lifted = setup
    hist = wb.run_trials(lifted, wb.KimBien(0.7, 0.7, 1.0, 0.7, time="continuous"), ref_fn, 10)
    ref = reference_kim_bien(0.7, 0.7, 1.0, 0.7, 10)
    np.testing.assert_allclose(hist.iae[:, 0], ref, rtol=1e-9)
    assert np.all(np.diff(ref) < 0), "the error of Fig. 1's law decreases at every trial"
    assert ref[-1] < 0.01 * ref[0]


def test_claim_phi_theta_versus_phi_zero(setup):
    """The paper: suitable Phi, Theta improve on Phi = 0. What we find (the report says so):

    - at Fig. 1's gains the sum over 10 trials improves, but the 10th-trial error does not;
    - at small Theta (Phi = 2, Theta = 0) both improve.
    """
    fig1 = reference_kim_bien(0.7, 0.7, 1.0, 0.7, 10)
    pd = reference_kim_bien(0.7, 0.7, 0.0, 0.0, 10)
    best = reference_kim_bien(0.7, 0.7, 2.0, 0.0, 10)
    assert fig1.sum() < pd.sum()
    assert fig1[-1] > pd[-1]
    assert best.sum() < pd.sum() and best[-1] < pd[-1]


def test_discrete_law_equals_grid_law_with_mapped_gains():
    """Gamma_d = Gamma / T, Lambda_d = T Lambda - 1, Phi_d = T Phi: the same inputs (eq. (21) vs (5))."""
    T = 0.01
    plant = wb.Plant.from_ss(A, B, C).discretize(T)
    lifted = wb.lift(plant, 100)
    cont = wb.run_trials(lifted, wb.KimBien(0.7, 0.7, 1.0, 0.7, time="continuous"), ref_fn, 8)
    disc = wb.run_trials(lifted, wb.KimBien(0.7 / T, 0.7 * T - 1, 1.0 * T, 0.7), ref_fn, 8)
    np.testing.assert_allclose(disc.u, cont.u, rtol=1e-10, atol=1e-10)


def test_discrete_literal_gains_converge_asymptotically_but_not_monotonically():
    """rho = 0.3 < 1 (Theorem 2), lifted spectral radius 0.3, but the induced norm is far above 1."""
    T = 0.01
    plant = wb.Plant.from_ss(A, B, C).discretize(T)
    cb = plant.markov(2)[1, 0, 0]
    lifted = wb.lift(plant, 100)
    op = wb.KimBien(0.7 / cb, 0.7, 1.0, 0.7).design(lifted)
    lc = wb.lifted_criteria(lifted.G, *op.lifted_matrices())
    np.testing.assert_allclose(lc.spectral_radius, 0.3, rtol=1e-12)
    assert lc.induced_norm > 10
    with pytest.warns(wb.exceptions.InputGrowthWarning):  # the transient grows the input at the trial's end
        hist = wb.run_trials(lifted, op, ref_fn, 4)
    assert hist.iae[3, 0] > 100 * hist.iae[0, 0]  # transient growth


def test_report_fast_variant(tmp_path):
    """The report on a reduced problem (3 x 3 sweep, 2 seeds): files and numbers that match references."""
    from reports import kim_bien as report

    text = load_problem("kim_bien").path.read_text()
    text = text.replace("phi = [0.0, 2.0, 21]", "phi = [0.0, 2.0, 3]")
    text = text.replace("theta = [0.0, 2.0, 21]", "theta = [0.0, 2.0, 3]")
    text = text.replace("n_trials = 30", "n_trials = 6").replace("seeds = [0, 1, 2, 3, 4]", "seeds = [0, 1]")
    text = text.replace("last_trials = 10", "last_trials = 2").replace("workers = 2", "workers = 1")
    path = tmp_path / "kim_bien_small.toml"
    path.write_text(text)
    out = report.main(out_root=tmp_path / "out", problem=path)
    numbers = json.loads((out / "numbers.json").read_text())
    for name in ("report.md", "fig1_outputs.png", "fig2_fig3_sweep.png", "fig4_fig5_robustness.png"):
        assert (out / name).stat().st_size > 1000
    np.testing.assert_allclose(numbers["conditions"]["continuous"]["rho"], 0.3, rtol=1e-12)
    np.testing.assert_allclose(numbers["fig1"]["iae_kim_bien"], reference_kim_bien(0.7, 0.7, 1.0, 0.7, 10),
                               rtol=1e-9)
    # sweep corner (Phi, Theta) = (2, 0) against the reference loop
    S = np.array(numbers["sweep"]["sum_iae_10"])
    np.testing.assert_allclose(S[2, 0], reference_kim_bien(0.7, 0.7, 2.0, 0.0, 10).sum(), rtol=1e-9)
    assert numbers["versions"]["clarabel"] != "not installed"
