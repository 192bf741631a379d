"""The README's API tour runs, and its numbers agree with independent checks."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_tour_runs_and_is_right(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a python example"
    ns: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), ns)
    hist, crit, trial = ns["history"], ns["crit"], ns["trial"]
    assert np.all(np.diff(hist.iae[:, 0]) < 0)
    assert trial.G.shape == (1000, 1000)
    # Suzuki's 12 ms design meets the criterion (his Fig. 4(a)); check the value on a dense grid
    w = np.linspace(0, np.pi / 0.012, 200001)
    z = np.exp(1j * w * 0.012)
    G = 9.19e-5 * np.polyval(np.poly([-0.981, -0.00425]), z) / np.polyval(
        np.real(np.poly([0.546 + 0.449j, 0.546 - 0.449j, 0.0156])), z)
    H = np.polyval(np.poly([0.0114, 0.276]), z) / (2.12e-4 * np.polyval(np.poly([-0.536]), z))
    np.testing.assert_allclose(crit.value, np.max(np.abs(1 - H * G)), rtol=1e-6)
    assert crit.satisfied


def test_readme_noilc_example_is_right():
    """The second example: the bounds hold, the certificate is tight, and the error is the best the
    bounds allow (it does not change between the last trials)."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    ns: dict = {}
    exec(compile(blocks[1], "README.md", "exec"), ns)
    op, u = ns["op"], ns["u"]
    # input and rate bounds are stage-wise: the default solver ("auto") takes PIQP
    assert op.method_ == "piqp" and op.backend_ == "PIQP" and op.status_ == "optimal"
    assert op.certificate_.max_residual < 1e-6
    assert u.min() >= -10 - 1e-7 and u.max() <= 10 + 1e-7
    assert np.abs(np.diff(u[:, 0])).max() <= 0.3 + 1e-7
    assert sum(op.certificate_.active.values()) > 0
    fir = ns["fir"]
    # the exact criterion of the returned filter, independently: a dense numpy grid
    plant = ns["position"]
    w = np.linspace(0, np.pi / 0.01, 100001)
    z = np.exp(1j * w * 0.01)
    Gz = np.array([(plant.C @ np.linalg.solve(zz * np.eye(2) - plant.A, plant.B))[0, 0] for zz in z[::50]])
    c = fir.result_.taps[0]
    k = np.arange(c.size) - 1  # taps at delays -1..18
    Hz = (c[None, :] * z[::50, None] ** (-k[None, :])).sum(axis=1)
    dense = np.max(np.abs(1 - Hz * Gz))
    assert dense <= fir.criterion_.value * (1 + 1e-9) + 1e-12
    assert fir.criterion_.value <= dense * 1.01 + 1e-9 and fir.criterion_.value < 0.9


def _block(marker: str) -> str:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    found = [b for b in blocks if marker in b]
    assert len(found) == 1, f"one README python block holds {marker!r}"
    return found[0]


def test_readme_your_own_plant_is_right():
    """"Your own plant": the P-type law with a zero-phase Q-filter, designed on the model loop, run on the
    true loop, against an independent computation: the loops from python-control (feedback + c2d), Q as
    F^T F from scipy's Butterworth, and the recursion u_(k+1) = Q(u_k + p e_k) in numpy."""
    import control as ct
    import scipy.signal as sig

    ns: dict = {}
    exec(compile(_block("two_mass("), "README.md", "exec"), ns)
    history, law, fig, crit = ns["history"], ns["law"], ns["fig"], ns["crit"]
    assert (history.plant, history.model) == ("load +50 %", "model")
    assert law.q_filter_.zero_phase and not law.tags().causal  # forward-backward reads later samples
    N, T, p = 1000, 1e-3, 0.5

    def loop(Jl, Jm=4e-4, k=15.0, c=0.015, bm=2e-3, bl=1.5e-3):
        A = [[0, 1, 0, 0], [-k / Jm, -(c + bm) / Jm, k / Jm, c / Jm], [0, 0, 0, 1], [k / Jl, c / Jl, -k / Jl, -(c + bl) / Jl]]
        plant = ct.ss(A, [[0], [1 / Jm], [0], [0]], [[0, 0, 1, 0]], 0)
        pid = ct.tf([0.4], [1]) + ct.tf([1.2], [1, 0]) + ct.tf([0.04, 0], [1e-3, 1])
        return ct.c2d(ct.ss(ct.feedback(plant * pid, 1)), T, "zoh")

    true = loop(1.5e-3)
    h = np.array([(true.C @ np.linalg.matrix_power(true.A, m - 1) @ true.B)[0, 0] for m in range(1, N + 1)])
    G = np.zeros((N, N))  # relative degree 1: G[i, l] = h_(i - l + 1)
    for d in range(N):
        G[np.arange(d, N), np.arange(N - d)] = h[d]
    b, a = sig.butter(2, 20.0, fs=1 / T)
    f = sig.lfilter(b, a, np.r_[1.0, np.zeros(N - 1)])
    F = np.zeros((N, N))
    for d in range(N):
        F[np.arange(d, N), np.arange(N - d)] = f[d]
    Q = F.T @ F  # zero-phase: forward, then backward over the trial
    t = (np.arange(N) + 1) * T
    r = 64 * t**3 * (1 - t) ** 3
    u = np.zeros(N)
    for k in range(history.n_trials):
        e = r - G @ u
        np.testing.assert_allclose(history.e[k, :, 0], e, rtol=0, atol=1e-9 * np.abs(r).max())
        u = Q @ (u + p * e)
    # the error converges to the floor of the Q-filter, not to zero: e_inf = r - G u_inf
    u_inf = np.linalg.solve(np.eye(N) - Q @ (np.eye(N) - p * G), Q @ (p * r))
    floor = np.linalg.norm(r - G @ u_inf)
    assert floor > 1e-3 and abs(history.l2_error[-1] - floor) < 0.5 * floor
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), np.linalg.norm(history.e[:, :, 0], axis=1))
    # the criterion figure: |F|^2 |1 - p z G(z)| on the true loop
    line = crit.axes[0].get_lines()[1]
    w = 2 * np.pi * line.get_xdata()
    z = np.exp(1j * w * T)
    Gz = np.asarray(true(z)).reshape(-1)
    Fz = np.polyval(b[::-1], 1 / z) / np.polyval(a[::-1], 1 / z)  # F(z) = b(z^-1) / a(z^-1)
    np.testing.assert_allclose(line.get_ydata(), np.abs(Fz) ** 2 * np.abs(1 - p * z * Gz), rtol=1e-6)


# ---------------------------------------------------------------- the examples beyond the papers (issue 15)
def _run_block(marker: str) -> dict:
    """Run the README's python example that contains ``marker``; its namespace."""
    ns: dict = {}
    exec(compile(_block(marker), "README.md", "exec"), ns)
    return ns


def test_readme_measured_frf_example_brackets_the_model():
    import workbench as wb

    ns = _run_block("wb.load_frf(path)")
    res, G = ns["res"], ns["G"]
    w = np.linspace(0.0, np.pi / 0.01, 400001)
    z = np.exp(1j * w * 0.01)
    exact = np.max(np.abs(1 - z * 0.1 / (z - 0.9)))           # H = z, G = 0.1 / (z - 0.9), a dense grid
    worst = exact + 0.01                                      # + |H| r on the disc of radius 0.01 (|H| = 1)
    assert res.sampled_max <= worst + 1e-9 <= res.value + 1e-9 and res.state == "satisfied"
    np.testing.assert_allclose(wb.learning_criterion(G, ns["H"]).value, exact, rtol=1e-6)


def test_readme_frf_design_example_agrees_with_its_checks():
    ns = _run_block("wb.optimal_frf_filter(data")
    both, crit = ns["both"], ns["crit"]
    np.testing.assert_allclose(crit.sampled_max, both.point_criterion, rtol=1e-6)   # two evaluations of the data
    assert both.point_criterion < ns["plain"].objective                             # L and Q beat Q = 1


def test_readme_robust_example_against_the_closed_form():
    ns = _run_block("wb.ParametricPlantSet(plant")
    c = ns["c"]
    a, b = np.meshgrid(np.linspace(0.2, 0.6, 81), np.linspace(0.8, 1.2, 81))
    g = 0.5                                                   # sup |1 - g z b / (z - a)| over the unit circle
    brute = np.maximum(np.abs(1 - g * b - a) / (1 - a), np.abs(1 - g * b + a) / (1 + a)).max()
    assert brute <= c.value + 1e-9 and c.value - brute <= 0.05
    assert c.state == "converges"


def test_readme_basis_example_learns_the_stage():
    ns = _run_block("wb.BasisFunctionILC(")
    m, c, T = 2.0, 5.0, 2e-3
    np.testing.assert_allclose(ns["law"].theta_, [c, m - c * T / 2, -m * T / 2], rtol=2e-3, atol=2e-5)
    assert ns["new"].l2_error[0] < 1e-3 * np.linalg.norm(ns["new_move"])


def test_readme_point_to_point_example_contracts_by_the_gain_error():
    ns = _run_block("wb.PointToPoint(")
    err = ns["err"]
    np.testing.assert_allclose(err[2:] / err[1:-1], 0.3, rtol=1e-6)      # |1 - 1.3|: the true plant's extra gain
    assert ns["h"].max_input.max() <= 0.35 + 1e-7
