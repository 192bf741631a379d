"""The gallery's scripts (docs/examples/plot_*.py) run, and the numbers they print are right.

Each script runs in-process (``runpy``, matplotlib's Agg backend; the workbench's warnings are errors as
everywhere in the suite), and its namespace is checked against references computed here by other means:
frequency responses evaluated from the state-space matrices with numpy on dense grids, zeros from
``scipy.signal``, the Bezout identity by polynomial products, the stable inverse's ODE residual by finite
differences, the constrained NOILC step by cvxpy on the dense lifted matrix, the Q floor by running the
trials on until they settle.
"""

from __future__ import annotations

import os
import runpy
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sig

os.environ.setdefault("MPLBACKEND", "Agg")

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("plot_*.py"))
_RUNS: dict[str, dict] = {}


def run(name: str) -> dict:
    """The script's namespace after running it (once per session)."""
    if name not in _RUNS:
        _RUNS[name] = runpy.run_path(str(EXAMPLES / name), run_name="__main__")
    return _RUNS[name]


def freq(plant, w: np.ndarray) -> np.ndarray:
    """``C (zI - A)^-1 B + D`` at ``z = exp(j w dt)`` by numpy, ``(nw, ny, nu)``."""
    A, B, C, D = (np.asarray(m, float) for m in (plant.A, plant.B, plant.C, plant.D))
    n = A.shape[0]
    z = np.exp(1j * w * plant.dt)
    return np.stack([C @ np.linalg.solve(zk * np.eye(n) - A, B) + D for zk in z])


def zeros(A, B, C, D) -> np.ndarray:
    """Transmission zeros by ``scipy.signal.ss2zpk`` (its warning on the numerator's vanishing leading
    coefficients, which it strips, is expected here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sig.BadCoefficients)
        return sig.ss2zpk(A, B, C, D)[0]


def butter_zero_phase(w: np.ndarray, dt: float, cutoff: float = 20.0, order: int = 2) -> np.ndarray:
    """|Q| of the zero-phase (forward-backward) Butterworth: ``|B/A|^2`` of ``scipy.signal.butter``."""
    b, a = sig.butter(order, cutoff, fs=1.0 / dt)
    _, h = sig.freqz(b, a, worN=w * dt)
    return np.abs(h) ** 2


def test_every_script_has_a_test():
    assert set(SCRIPTS) == {"plot_two_mass_servo.py", "plot_constrained_noilc.py", "plot_bezout_2ms.py",
                            "plot_nonminimum_phase.py", "plot_measured_frf.py", "plot_basis_functions.py",
                            "plot_point_to_point.py"}


def test_two_mass_servo():
    ns = run("plot_two_mass_servo.py")
    model, true, dt = ns["model"], ns["true"], ns["T"]
    w = np.linspace(0.0, np.pi / dt, 20001)
    q = butter_zero_phase(w, dt)
    for plant, crit in ((model, ns["crit_model"]), (true, ns["crit_true"])):
        g = freq(plant, w)[:, 0, 0]
        grid = np.max(q * np.abs(1 - 0.5 * np.exp(1j * w * dt) * g))   # H = 0.5 z
        assert grid <= crit.value * (1 + 1e-6)                          # the exact sup is an upper bound
        assert grid == pytest.approx(crit.value, rel=2e-3)
        assert crit.value < 1
    # the Q floor is where the trials settle: run on from the script's last input
    law, trial, ref, hist = ns["law"], ns["true_trial"], ns["ref"], ns["history"]
    more = ns["wb"].run_trials(trial, law, ref, n_trials=150, u0=hist.u[-1])
    floor = np.linalg.norm(ns["floor"])
    assert more.l2_error[-1] == pytest.approx(floor, rel=1e-4)
    assert hist.l2_error[-1] < 0.01 * hist.l2_error[0]


def test_constrained_noilc():
    import cvxpy as cp

    ns = run("plot_constrained_noilc.py")
    h, u_max, rate = ns["history"], ns["u_max"], ns["rate"]
    assert np.all(np.abs(h.u) <= u_max * (1 + 1e-9))
    assert np.all(np.abs(np.diff(h.u[:, :, 0], axis=1)) <= rate * (1 + 1e-6))
    assert ns["c"].max_residual < 1e-6
    # the last update, solved again by cvxpy on the dense lifted matrix
    trial, op, ref = ns["trial"], ns["op"], ns["ref"]
    G = np.asarray(trial.G)
    u_k, e_k = h.u[-2][:, 0], h.e[-2][:, 0]
    np.testing.assert_allclose(e_k, ref - trial.response(h.u[-2])[:, 0], atol=1e-10)
    x = cp.Variable(G.shape[1])
    cost = op.Q * cp.sum_squares(e_k - G @ (x - u_k)) + op.R * cp.sum_squares(x - u_k)
    cp.Problem(cp.Minimize(cost), [cp.abs(x) <= u_max, cp.abs(cp.diff(x)) <= rate]).solve(solver=cp.CLARABEL)
    np.testing.assert_allclose(h.u[-1][:, 0], x.value, atol=1e-4)
    assert h.l2_error[-1] < 0.1 * h.l2_error[0]


def test_bezout_2ms():
    from workbench.operators.bezout import model_polynomials

    ns = run("plot_bezout_2ms.py")
    G, Gm, T = ns["G"], ns["Gm"], ns["T"]
    P = G.output(0)
    z = zeros(P.A, P.B, P.C, P.D)
    z0 = z[np.argmax(np.abs(z))]
    assert abs(z0) > 1 and abs(ns["z0"] - z0) < 1e-6 * abs(z0)
    t3 = ns["prob"].get("table3")
    assert z0.real == pytest.approx(t3["b1"][list(t3["T"]).index(T)], rel=0.01)   # Table 3: b1 = -2.05
    assert abs(ns["lam_z0"] - 1) < 1e-9                                             # eqs. (16)-(17)
    w = np.linspace(0.0, np.pi / T, 40001)
    zz = np.exp(1j * w * T)
    g = freq(G, w)                                                                  # (nw, 2, 1)
    g1, _, d_g = model_polynomials(Gm)
    pos = np.max(np.abs(1 - np.polyval(d_g, zz) / np.polyval(g1, zz) * g[:, 0, 0]))
    assert pos == pytest.approx(ns["crit_p"].value, rel=1e-3) and pos > 1
    bz = ns["bz"]
    hg = np.polyval(bz.h1, zz) * g[:, 0, 0] + np.polyval(bz.h2, zz) * g[:, 1, 0]
    pv = np.max(np.abs(1 - hg / np.polyval(bz.d_h, zz)))
    assert pv <= ns["crit_b"].value * (1 + 1e-6) and pv == pytest.approx(ns["crit_b"].value, rel=1e-2)
    assert pv < 1
    gm = freq(Gm, w)                                                                # the same H on the model G'
    pm = np.max(np.abs(1 - (np.polyval(bz.h1, zz) * gm[:, 0, 0] + np.polyval(bz.h2, zz) * gm[:, 1, 0])
                       / np.polyval(bz.d_h, zz)))
    assert pm == pytest.approx(ns["crit_bm"].value, rel=1e-3) and pm > 1
    _, g2, _ = model_polynomials(Gm)
    a = np.polyadd(np.polymul(bz.h1, g1), np.polymul(bz.h2, g2))                   # eq. (25)
    np.testing.assert_allclose(np.trim_zeros(a, "f") / bz.a[0], bz.a / bz.a[0], atol=1e-8)
    assert np.all(np.abs(np.roots(bz.a)) < 1)


def test_nonminimum_phase():
    ns = run("plot_nonminimum_phase.py")
    plant, inv = ns["plant"], ns["inv"]
    assert zeros(plant.A, plant.B, plant.C, plant.D) == pytest.approx([10.0])
    assert inv.pre >= np.log(1e10) / 10 - 0.01
    # the inverse solves x' = A x + B u: central differences on the grid, away from the kinks of y_d's
    # derivatives at t = 0 and t = T (a wrong sign or gain anywhere gives a residual of order 1)
    h = inv.t[1] - inv.t[0]
    dx = (inv.x[2:] - inv.x[:-2]) / (2 * h)
    rhs = inv.x[1:-1] @ plant.A.T + inv.u[1:-1, None] * plant.B[:, 0]
    tt = inv.t[1:-1]
    away = (np.abs(tt) > 5 * h) & (np.abs(tt - ns["T_end"]) > 5 * h)
    assert np.max(np.abs(dx - rhs)[away]) < 2e-3 * np.max(np.abs(rhs))
    on = ns["on_trial"]
    np.testing.assert_allclose(inv.x[on] @ plant.C[0], ns["y_d"](inv.t[on]), atol=1e-9)
    # the sampled loop's zero outside the unit circle, by scipy's own ZOH
    K = ns["K"]
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete((plant.A - plant.B @ K, plant.B, plant.C, plant.D), 0.05, "zoh")
    zd = zeros(Ad, Bd, Cd, Dd)
    assert np.abs(zd).max() == pytest.approx(np.abs(ns["loop"].zeros().per_output[0]).max(), rel=1e-6)
    assert np.abs(zd).max() > 1
    assert ns["from_zero"].sup_error[-1] > 1e-3          # the pre-actuation lost: a floor
    assert ns["e_early"][-1] < 1e-8                       # started early: exact


def test_measured_frf():
    ns = run("plot_measured_frf.py")
    data, T = ns["data"], ns["T"]
    w, g, r = data.omega, data.response[:, 0, 0], data.radius
    hz = 0.5 * np.exp(1j * w * T)
    worst = butter_zero_phase(w, T) * (np.abs(1 - hz * g) + np.abs(hz) * r)
    assert ns["on_data"].sampled_max == pytest.approx(worst.max(), rel=1e-9)
    assert ns["on_data"].value >= ns["on_data"].sampled_max
    # the designed L and Q, evaluated from their taps, on the true machine on a dense grid
    both, meas, st = ns["both"], ns["meas"], ns["st"]
    wd = np.linspace(0.0, np.pi / T, 20001)
    nc = both.h_taps.shape[1]
    lead = both.lead
    Hd = sum(both.h_taps[0, i] * np.exp(1j * wd * T * (lead - i)) for i in range(nc))
    qc = both.q_coefficients
    Qd = qc[0] + 2 * sum(qc[k] * np.cos(k * wd * T) for k in range(1, qc.size))
    truth = np.max(np.abs(Qd * (1 - Hd * freq(st["true"], wd)[:, 0, 0])))
    assert truth == pytest.approx(ns["truth"].value, rel=1e-3)
    assert truth <= ns["crit"].value                      # the data's bound holds for the machine
    assert ns["crit"].value < 1 and ns["plain"].objective >= 1 - 1e-6
    band = meas.omega <= 2 * np.pi * 5.0
    Qb = qc[0] + 2 * sum(qc[k] * np.cos(k * meas.omega[band] * T) for k in range(1, qc.size))
    assert np.max(np.abs(1 - Qb)) <= 0.02 + 1e-6


def test_basis_functions():
    ns = run("plot_basis_functions.py")
    m, c, T = ns["m"], ns["c"], ns["T"]
    # u = c r' + m r'' exactly, shifted by the hold's half sample: (c, m - c T/2, -m T/2)
    np.testing.assert_allclose(ns["law"].theta_, [c, m - c * T / 2, -m * T / 2], rtol=2e-3, atol=1e-5)
    assert ns["new"].l2_error[0] < 1e-5 * np.linalg.norm(ns["new_move"])


def test_point_to_point():
    import cvxpy as cp

    ns = run("plot_point_to_point.py")
    law, h, err = ns["law"], ns["h"], ns["err"]
    t = ns["wb"].lift(ns["G"], 60).t_output
    np.testing.assert_allclose(t[law.samples_], [0.2, 0.4, 0.5, 0.51, 0.52, 0.53, 0.54, 0.55], atol=1e-12)
    np.testing.assert_allclose(err[1:] / err[:-1], 0.3, rtol=1e-3)       # |1 - gain * 1.3| per trial
    assert np.all(np.abs(h.u) <= 0.35 * (1 + 1e-9))
    # the last update is the least-energy input meeting the targets on the model (cvxpy on the dense G)
    Gt = np.asarray(ns["wb"].lift(ns["G"], 60).G)[law.samples_]
    u_k, e_k = h.u[-2][:, 0], law.targets_[:, 0] - h.y[-2][law.samples_, 0]
    x = cp.Variable(60)
    cp.Problem(cp.Minimize(cp.sum_squares(x)), [Gt @ (x - u_k) == e_k, cp.abs(x) <= 0.35]).solve(solver=cp.CLARABEL)
    np.testing.assert_allclose(h.u[-1][:, 0], x.value, atol=1e-5)
