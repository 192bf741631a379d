"""Plants from measured data (``workbench.frf``) and the learning criterion on FRF data.

Independent references: the exact criterion of the model the data were sampled from (SLICOT's H-infinity norm
through ``learning_criterion`` on the Plant), brute-force sampling of every uncertainty disc, python-control's own
frequency response of the same system, and least squares redone with numpy for the identified plants.
"""

from __future__ import annotations

import os

import control as ct
import numpy as np
import pytest

from workbench import LearningFilter, MeasuredFRF, Plant, learning_criterion, load_frf
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    DimensionError,
    NonFiniteError,
    OutOfRangeError,
    ProblemError,
    TimeDomainError,
    UnsafePathError,
)
from workbench.frf import MIN_PERIODS, etfe_miss_probability, frf_from_trials, identify_plant
from workbench.stability import frf_criterion_response

DT = 1e-3
NYQ = np.pi / DT


def resonant(dt: float = DT) -> Plant:
    """A lightly damped resonance at 50 Hz (zeta 0.1), ZOH-sampled at 1 kHz: a peaky |1 - HG|."""
    wn = 2 * np.pi * 50.0
    return Plant.from_tf([wn**2], [1.0, 2 * 0.1 * wn, wn**2]).discretize(dt)


def p_type(gain: float = 0.6, dt: float = DT) -> LearningFilter:
    """H = gain z (a P-type law with one sample of lead: the relative degree of a ZOH plant)."""
    return LearningFilter.from_fir([gain], 1, dt, name="P")


Q = {"cutoff": 150.0, "order": 2, "zero_phase": False}


# --------------------------------------------------------------------------- criterion on data vs the model
@pytest.mark.parametrize("q_filter", [None, Q], ids=["no-Q", "Q"])
def test_criterion_on_sampled_data_brackets_the_exact_model_value(q_filter):
    G, H = resonant(), p_type()
    exact = learning_criterion(G, H, q_filter=q_filter).value  # AB13DD through slycot
    excess = []
    for nw in (400, 1600, 6400):  # fine enough that the data's slope has found the resonance's
        w = np.linspace(0.0, NYQ, nw)
        res = learning_criterion(MeasuredFRF.from_plant(G, w), H, q_filter=q_filter)
        assert res.method == "frf" and res.value == res.between_points_bound
        assert res.sampled_max <= exact + 1e-9
        assert exact <= res.between_points_bound + 1e-9
        # the points are exactly the model's: the sampled max is the model's response at its grid
        ref = np.max(np.abs(1 - H.frequency_response(w)[:, 0, 0] * G.frequency_response(w)[:, 0, 0])
                     * (1.0 if q_filter is None else np.abs(
                         ct.tf(*_butter(), DT)(np.exp(1j * w * DT)))))
        assert res.sampled_max == pytest.approx(ref, rel=1e-12)
        assert res.value - exact <= res.lipschitz * (NYQ / (nw - 1)) / 2 + 1e-12
        excess.append(res.between_points_bound - exact)
    # the bound's excess is L dw / 2 + O(dw^2): a quarter of the step, a quarter of the excess (0.25 +- 0.05)
    for a, b in zip(excess, excess[1:], strict=False):
        assert 0.2 < b / a < 0.3, excess


def _butter():
    import scipy.signal as sig

    return sig.butter(2, 150.0, fs=1 / DT)


def test_log_grid_bounds_the_band_edges():
    """A log grid from 1 rad/s leaves [0, 1) and (w_last, pi/T] uncovered: the bound covers them by L times the gap."""
    G, H = resonant(), p_type()
    w = np.logspace(0, np.log10(0.9 * NYQ), 300)
    res = learning_criterion(MeasuredFRF.from_plant(G, w), H)
    f = np.abs(1 - H.frequency_response(w)[:, 0, 0] * G.frequency_response(w)[:, 0, 0])
    L = 2 * np.max(np.abs(np.diff(f)) / np.diff(w))
    inner = np.max((f[:-1] + f[1:]) / 2 + L * np.diff(w) / 2)
    edges = max(f[0] + L * w[0], f[-1] + L * (NYQ - w[-1]))
    assert res.lipschitz == pytest.approx(L, rel=1e-12)
    assert res.value == pytest.approx(max(inner, edges), rel=1e-12)
    assert res.value >= learning_criterion(G, H).value - 1e-9
    assert "Lipschitz" in res.assumption and f"{L:.6g}" in res.assumption


def test_mimo_criterion_on_data_brackets_the_model():
    A = np.diag([0.9, 0.8])
    B = np.array([[1.0, 0.2], [0.1, 1.0]])
    G = Plant.from_ss(A, B, np.eye(2), dt=DT)
    rows = [LearningFilter.from_fir([[0.5], [0.0]], 1, DT), LearningFilter.from_fir([[0.0], [0.5]], 1, DT)]
    exact = learning_criterion(G, rows).value
    res = learning_criterion(MeasuredFRF.from_plant(G, np.linspace(0, NYQ, 800)), rows)
    assert res.form == "mimo"
    assert res.sampled_max <= exact + 1e-9 <= res.value + 2e-9
    # each interval's bound is at most max(f) + L dw / 2 <= exact + L dw / 2 (the grid covers [0, pi/T])
    assert res.value - exact <= res.lipschitz * (NYQ / 799) / 2 + 1e-12


def test_frequency_response_data_is_accepted_and_needs_a_period():
    G, H = resonant(), p_type()
    w = np.linspace(0, NYQ, 500)
    frd = ct.frd(G.to_control(), w)  # python-control's own evaluation, discrete: dt carried
    ours = learning_criterion(MeasuredFRF.from_plant(G, w), H)
    theirs = learning_criterion(frd, H)
    assert theirs.value == pytest.approx(ours.value, rel=1e-9)
    with pytest.raises(TimeDomainError, match="dt"):
        learning_criterion(ct.frd(frd.frdata, w), H)  # continuous (dt = 0)


# --------------------------------------------------------------------------- the disc term
def test_disc_term_is_the_exact_worst_case_over_each_disc():
    rng = np.random.default_rng(7)
    nw = 40
    w = np.sort(rng.uniform(0, NYQ, nw))
    g = rng.normal(size=nw) + 1j * rng.normal(size=nw)
    r = rng.uniform(0.01, 0.5, nw)
    H = LearningFilter.from_fir([0.4, 0.2], 1, DT)
    frf = MeasuredFRF(w, g, DT, r)
    nominal, worst = frf_criterion_response(frf, H, Q)
    h = H.frequency_response(w)[:, 0, 0]
    q = np.abs(ct.tf(*_butter(), DT)(np.exp(1j * w * DT)))
    theta = np.linspace(0, 2 * np.pi, 4001)
    for k in range(nw):
        boundary = g[k] + r[k] * np.exp(1j * theta)  # the maximum of a convex function lies on the boundary
        inside = g[k] + r[k] * np.sqrt(rng.uniform(size=2000)) * np.exp(2j * np.pi * rng.uniform(size=2000))
        vals = q[k] * np.abs(1 - h[k] * np.concatenate([boundary, inside]))
        assert vals.max() <= worst[k] * (1 + 1e-12)
        assert vals.max() >= worst[k] * (1 - 1e-6)  # 4001 angles: within (pi/4000)^2 / 2 of the peak
        # the peak itself: Delta = -r e^{j phi} conj(h)/|h|, phi the phase of 1 - h g
        phi = np.angle(1 - h[k] * g[k])
        peak = q[k] * abs(1 - h[k] * (g[k] - r[k] * np.exp(1j * phi) * np.conj(h[k]) / abs(h[k])))
        assert peak == pytest.approx(worst[k], rel=1e-9)
        assert nominal[k] == pytest.approx(q[k] * abs(1 - h[k] * g[k]), rel=1e-12)


def test_disc_term_simo_never_exceeded_and_attained():
    rng = np.random.default_rng(3)
    w = np.array([1.0, 100.0, 1000.0])
    g = rng.normal(size=(3, 2, 1)) + 1j * rng.normal(size=(3, 2, 1))
    r = np.array([0.1, 0.2, 0.3])
    H = LearningFilter.from_fir([[0.3], [0.1]], 0, DT)
    _, worst = frf_criterion_response(MeasuredFRF(w, g, DT, r), H)
    h = H.frequency_response(w)  # (3, 1, 2)
    for k in range(3):
        d = rng.normal(size=(5000, 2)) + 1j * rng.normal(size=(5000, 2))
        d *= r[k] / np.linalg.norm(d, axis=1, keepdims=True)
        vals = np.abs(1 - (h[k] @ (g[k][None] + d[..., None]))[:, 0, 0])
        assert vals.max() <= worst[k] * (1 + 1e-12)
        hv = h[k][0]
        phi = np.angle(1 - hv @ g[k][:, 0])
        dstar = -r[k] * np.exp(1j * phi) * np.conj(hv) / np.linalg.norm(hv)
        assert abs(1 - hv @ (g[k][:, 0] + dstar)) == pytest.approx(worst[k], rel=1e-9)


def test_radius_raises_the_certified_value():
    G, H = resonant(), p_type()
    w = np.linspace(0, NYQ, 400)
    bare = learning_criterion(MeasuredFRF.from_plant(G, w), H)
    disc = learning_criterion(MeasuredFRF.from_plant(G, w, radius=np.full(w.size, 0.05)), H)
    assert disc.sampled_max == pytest.approx(bare.sampled_max + 0.05 * 0.6, rel=1e-9)  # |H| = 0.6 everywhere


# --------------------------------------------------------------------------- files and conversions
def _mimo_frf(radius=True) -> MeasuredFRF:
    rng = np.random.default_rng(1)
    w = np.linspace(0.5, NYQ, 17)
    g = rng.normal(size=(17, 2, 3)) + 1j * rng.normal(size=(17, 2, 3))
    return MeasuredFRF(w, g, DT, rng.uniform(0, 1, 17) if radius else None, "mimo")


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
@pytest.mark.parametrize("radius", [True, False])
def test_round_trip(tmp_path, suffix, radius):
    a = _mimo_frf(radius)
    b = load_frf(a.save(tmp_path / f"x{suffix}"))
    assert np.array_equal(a.omega, b.omega) and np.array_equal(a.response, b.response) and b.dt == a.dt
    assert (b.radius is None) if not radius else np.array_equal(a.radius, b.radius)
    assert (b.ny, b.nu, b.nw) == (2, 3, 17)


def test_csv_in_hz_with_dt_argument(tmp_path):
    p = tmp_path / "hz.csv"
    p.write_text("# no period in the file\nf_hz, re_1_1, im_1_1\n0, 1, 0\n10, 0.5, -0.5\n500, 0.1, 0.0\n")
    f = load_frf(p, dt=DT)
    assert np.allclose(f.omega, 2 * np.pi * np.array([0, 10, 500]), rtol=1e-15)
    assert f.response[1, 0, 0] == 0.5 - 0.5j and f.radius is None


def test_control_round_trip_against_python_control():
    G = resonant()
    w = np.geomspace(1.0, NYQ, 50)
    frd = ct.frd(ct.ss2tf(G.to_control()), w)  # python-control evaluates its own transfer function
    ours = MeasuredFRF.from_plant(G, w)
    assert np.allclose(MeasuredFRF.from_control(frd).response, ours.response, rtol=1e-9, atol=1e-12)
    back = ours.to_control()
    assert back.dt == DT
    assert np.allclose(np.array([back.eval(x) for x in w]), ours.response[:, 0, 0], rtol=1e-12)


# --------------------------------------------------------------------------- bad input named
GOOD = "# dt = 0.001\nomega,re_1_1,im_1_1,radius\n0,1,0,0.1\n10,0.5,0.1,0.1\n"
BAD = {
    "missing-im": ("# dt = 0.001\nomega,re_1_1\n0,1\n", ProblemError, "im_1_1 is missing"),
    "missing-pair": ("# dt = 0.001\nomega,re_1_1,im_1_1,re_2_2,im_2_2\n0,1,0,1,0\n", ProblemError, "re_1_2"),
    "no-frequency": ("# dt = 0.001\nre_1_1,im_1_1\n1,0\n", ProblemError, "frequency column"),
    "two-frequencies": ("# dt = 0.001\nomega,f_hz,re_1_1,im_1_1\n0,0,1,0\n", ProblemError, "exactly one"),
    "unknown-column": ("# dt = 0.001\nomega,re_1_1,im_1_1,phase\n0,1,0,0\n", ProblemError, "unknown column 'phase'"),
    "zero-index": ("# dt = 0.001\nomega,re_0_1,im_0_1\n0,1,0\n", ProblemError, "1-based"),
    "repeated": ("# dt = 0.001\nomega,re_1_1,im_1_1,im_1_1\n0,1,0,0\n", ProblemError, "twice"),
    "non-increasing": ("# dt = 0.001\nomega,re_1_1,im_1_1\n10,1,0\n10,1,0\n", ArgumentError, "strictly increasing"),
    "beyond-nyquist": ("# dt = 0.001\nomega,re_1_1,im_1_1\n0,1,0\n3200,1,0\n", OutOfRangeError, "Nyquist"),
    "negative-omega": ("# dt = 0.001\nomega,re_1_1,im_1_1\n-1,1,0\n", OutOfRangeError, ">= 0"),
    "nan": ("# dt = 0.001\nomega,re_1_1,im_1_1\n0,nan,0\n", NonFiniteError, "line 3, column 're_1_1'"),
    "not-a-number": ("# dt = 0.001\nomega,re_1_1,im_1_1\n0,x,0\n", ProblemError, "not a number"),
    "short-row": ("# dt = 0.001\nomega,re_1_1,im_1_1\n0,1\n", ProblemError, "2 values for 3 columns"),
    "negative-radius": ("# dt = 0.001\nomega,re_1_1,im_1_1,radius\n0,1,0,-0.1\n", OutOfRangeError, "radius"),
    "dt-with-unit": ("# dt = 0.001 s\nomega,re_1_1,im_1_1\n0,1,0\n", ProblemError, "looks like a sampling period"),
    "dt-colon": ("#dt: 0.001\nomega,re_1_1,im_1_1\n0,1,0\n", ProblemError, "looks like a sampling period"),
    "same-pair-two-spellings": ("# dt = 0.001\nomega,re_1_1,im_1_1,re_01_1\n0,1,0,2\n", ProblemError,
                                "'re_01_1' appears twice \\(the same as 're_1_1'\\)"),
    "no-dt": ("omega,re_1_1,im_1_1\n0,1,0\n", TimeDomainError, "no sampling period"),
    "no-rows": ("# dt = 0.001\nomega,re_1_1,im_1_1\n", ProblemError, "no data lines"),
}


@pytest.mark.parametrize("key", list(BAD))
def test_bad_csv_is_named(tmp_path, key):
    text, exc, msg = BAD[key]
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(exc, match=msg):
        load_frf(tmp_path / "bad.csv")


def test_dt_conflict_and_bad_suffix(tmp_path):
    (tmp_path / "g.csv").write_text(GOOD)
    assert load_frf(tmp_path / "g.csv").dt == 0.001
    with pytest.raises(TimeDomainError, match="conflicts"):
        load_frf(tmp_path / "g.csv", dt=0.002)
    (tmp_path / "g.txt").write_text(GOOD)
    with pytest.raises(ArgumentError, match=r"\.csv or \.npz"):
        load_frf(tmp_path / "g.txt")


@pytest.mark.parametrize("arrays, exc, msg", [
    ({"omega": [0.0, 1.0]}, ProblemError, "'response' is missing"),
    ({"omega": [0.0, 1.0], "response": np.ones((3, 1, 1))}, DimensionError, r"\(nw, ny, nu\)"),
    ({"omega": [0.0, 1.0], "response": np.ones(2), "extra": [1]}, ProblemError, "unknown arrays"),
    ({"omega": [0.0, 1.0], "response": np.ones(2), "dt": [1e-3, 1e-3]}, DimensionError, "scalar"),
    ({"omega": [0.0, 1.0], "response": np.ones(2), "dt": 1e-3, "radius": [1.0]}, DimensionError, "radius"),
    ({"omega": np.array([0.0, "a"], dtype=object), "response": np.ones(2)}, ProblemError, "'omega'.*pickle"),
    ({"omega": [0.0, 1.0], "response": np.ones(2), "dt": True}, ProblemError, "dtype bool"),
])
def test_bad_npz_is_named(tmp_path, arrays, exc, msg):
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(exc, match=msg):
        load_frf(tmp_path / "bad.npz", dt=None if "dt" in arrays else DT)


def test_paths_outside_the_root_are_refused(tmp_path):
    root = tmp_path / "problems"
    (root / "data").mkdir(parents=True)
    (tmp_path / "outside.csv").write_text(GOOD)
    (root / "data" / "in.csv").write_text(GOOD)
    assert load_frf("data/in.csv", root=root).nw == 2
    with pytest.raises(UnsafePathError, match="outside"):
        load_frf("../outside.csv", root=root)
    with pytest.raises(UnsafePathError, match="absolute"):
        load_frf(str(tmp_path / "outside.csv"), root=root)
    os.symlink(tmp_path / "outside.csv", root / "data" / "link.csv")
    with pytest.raises(UnsafePathError, match="outside"):
        load_frf("data/link.csv", root=root)


def test_criterion_arguments_are_checked():
    G, H = resonant(), p_type()
    frf = MeasuredFRF.from_plant(G, np.linspace(0, NYQ, 50))
    with pytest.raises(OutOfRangeError, match="safety"):
        learning_criterion(frf, H, safety=0.5)
    with pytest.raises(OutOfRangeError, match="largest slope"):
        learning_criterion(frf, H, lipschitz=1e-9)
    with pytest.raises(ArgumentError, match="grid"):
        learning_criterion(frf, H, method="grid")
    with pytest.raises(ArgumentError, match="measured data"):
        learning_criterion(G, H, lipschitz=1.0)
    with pytest.raises(TimeDomainError, match="dt"):
        learning_criterion(frf, p_type(dt=2e-3))
    with pytest.raises(DimensionError, match="channel"):
        learning_criterion(frf, LearningFilter.from_fir([[1.0], [1.0]], 1, DT))
    with pytest.raises(ArgumentError, match="too few"):
        learning_criterion(MeasuredFRF.from_plant(G, [10.0]), H)
    one = learning_criterion(MeasuredFRF.from_plant(G, [10.0]), H, lipschitz=0.0)
    assert one.value == pytest.approx(one.sampled_max)
    with pytest.raises(ArgumentTypeError):
        MeasuredFRF.from_control("not an frd")
    with pytest.raises(DimensionError, match="shape"):
        MeasuredFRF([0.0, 1.0], np.ones((2, 1)), DT)


# --------------------------------------------------------------------------- identified plants
def _excite(N=400, trials=1, seed=0):
    return np.random.default_rng(seed).normal(size=(trials, N))


def test_identify_fir_and_arx_noise_free_recover_the_plant():
    G = resonant()
    u = _excite(trials=2)
    y = np.stack([G.simulate(ui[:, None]).y[:, 0] for ui in u])
    arx = identify_plant(u, y, DT, "arx", na=2, nb=2, delay=1)  # a ZOH-sampled 2nd order: b z^-1 + b2 z^-2 over a
    w = np.linspace(0, NYQ, 200)
    assert np.allclose(arx.frequency_response(w), G.frequency_response(w), rtol=1e-8, atol=1e-10)
    fir_true = Plant.from_tf([0.5, -0.2, 0.1], [1.0, 0.0, 0.0], DT)
    yf = fir_true.simulate(u[0][:, None]).y[:, 0]
    fir = identify_plant(u[0], yf, DT, "fir", n=3)
    assert np.allclose(fir.markov(3).ravel(), [0.5, -0.2, 0.1], atol=1e-8)


def test_identify_fir_with_noise_within_its_standard_error():
    """Output noise sigma: the least-squares taps err by N(0, sigma^2 (Phi^T Phi)^-1); 5 standard errors."""
    taps = np.array([0.0, 0.5, 0.3, -0.1])
    u = _excite(N=2000, trials=3, seed=4)
    sigma = 0.05
    noise = np.random.default_rng(5).normal(scale=sigma, size=u.shape)
    y = np.stack([np.convolve(ui, taps)[:ui.size] for ui in u]) + noise
    est = identify_plant(u, y, DT, "fir", n=4).markov(4).ravel()
    Phi = np.vstack([np.column_stack([np.r_[np.zeros(k), ui[:ui.size - k]] for k in range(4)]) for ui in u])
    se = sigma * np.sqrt(np.diag(np.linalg.inv(Phi.T @ Phi)))
    assert np.all(np.abs(est - taps) < 5 * se)
    assert np.any(np.abs(est - taps) > 1e-6)  # the noise is there


def test_identify_plant_bad_input():
    u = _excite()[0]
    with pytest.raises(ArgumentError, match="needs n"):
        identify_plant(u, u, DT, "fir")
    with pytest.raises(ArgumentError, match="'fir' or 'arx'"):
        identify_plant(u, u, DT, "oe")
    with pytest.raises(DimensionError, match="same shape"):
        identify_plant(u, u[:-1], DT, "fir", n=3)


def test_frf_from_periodic_trials_matches_the_plant():
    G = resonant()
    P, periods = 200, 6
    rng = np.random.default_rng(2)
    one = np.fft.irfft(np.exp(2j * np.pi * rng.uniform(size=P // 2 + 1)), n=P)  # a random-phase multisine
    u = np.tile(one, periods + 4)
    y = G.simulate(u[:, None]).y[:, 0]
    keep = slice(4 * P, None)  # after the transient (the resonance decays by e^-31 in 4 periods)
    est = frf_from_trials(u[keep], y[keep], DT, P)
    assert np.allclose(est.response, G.frequency_response(est.omega), rtol=1e-8, atol=1e-10)
    assert est.radius.max() < 1e-8  # identical periods: no spread
    noisy = frf_from_trials(u[keep], y[keep] + rng.normal(scale=0.01, size=y[keep].size), DT, P)
    err = np.abs(noisy.response - G.frequency_response(est.omega))[:, 0, 0]
    assert np.mean(err <= noisy.radius) > 0.9  # a 3-standard-error radius covers nearly every bin


# --------------------------------------------------------------------------- problem files name data files
def _problem_text(frf: str) -> str:
    return (f'[problem]\nname = "p"\n[measured]\nfrf = "{frf}"\n[sources]\n')


def test_problem_measured_table_resolves_inside_its_folder(tmp_path):
    from workbench.problems import load_problem

    folder = tmp_path / "probs"
    (folder / "data").mkdir(parents=True)
    (folder / "data" / "g.csv").write_text(GOOD)
    (folder / "ok.toml").write_text(_problem_text("data/g.csv"))
    frf = load_problem(folder / "ok.toml").measured_frf()
    assert frf.nw == 2 and frf.dt == 0.001 and np.array_equal(frf.radius, [0.1, 0.1])
    (tmp_path / "outside.csv").write_text(GOOD)
    os.symlink(tmp_path / "outside.csv", folder / "data" / "link.csv")
    for name, bad in (("up", "../outside.csv"), ("abs", str(tmp_path / "outside.csv")), ("link", "data/link.csv")):
        (folder / f"{name}.toml").write_text(_problem_text(bad))
        with pytest.raises(ProblemError, match=r"\[measured\] frf.*(outside|absolute)"):
            load_problem(folder / f"{name}.toml")
    (folder / "fir.toml").write_text('[problem]\nname = "p"\n[measured]\ntrials = "t.npz"\nstructure = "fir"\n'
                                     '[sources]\n')
    with pytest.raises(ProblemError, match="needs n"):
        load_problem(folder / "fir.toml")


def test_shipped_measured_servo_data_cover_the_machine():
    """The synthetic data of problems/measured_servo.toml: the machine (its [true_plant] in the PID loop) lies in
    every disc, and the certified value on the data is at least the machine's exact one (AB13DD)."""
    from workbench.problems import load_problem

    prob = load_problem("measured_servo")
    frf = prob.measured_frf()
    machine = prob.true_plants(frf.dt)[0]
    err = np.abs(frf.response - machine.frequency_response(frf.omega))[:, 0, 0]
    assert np.all(err <= frf.radius)
    H, q = LearningFilter.from_fir([0.5], 1, frf.dt), {"cutoff": 20.0, "order": 2, "zero_phase": True}
    on_data = learning_criterion(frf, H, q_filter=q)
    exact = learning_criterion(machine, H, q_filter=q).value
    assert on_data.sampled_max - 1e-12 <= on_data.value and exact <= on_data.value
    u, y, dt = prob.measured_trials()
    assert u.shape == y.shape == (1, 8000) and dt == frf.dt


def test_shipped_data_are_what_the_script_makes(tmp_path):
    """problems/data/make_measured_servo.py reproduces the shipped files bit for bit (seeded): the data, the
    script and the numbers of [measured_servo] agree."""
    import importlib.util
    from pathlib import Path

    data = Path(__file__).resolve().parents[2] / "problems" / "data"
    spec = importlib.util.spec_from_file_location("make_measured_servo", data / "make_measured_servo.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for made in mod.make(out=tmp_path):
        shipped = data / made.name
        if made.suffix == ".csv":
            assert made.read_bytes() == shipped.read_bytes(), made.name
        else:  # an npz is a zip: compare the arrays (y to rounding: the simulation is compiled or NumPy)
            with np.load(made) as a, np.load(shipped) as b:
                assert sorted(a.files) == sorted(b.files)
                assert np.array_equal(a["u"], b["u"]) and a["dt"] == b["dt"]
                np.testing.assert_allclose(a["y"], b["y"], rtol=0, atol=1e-12)


# --------------------------------------------------------------------------- review of issue 15: the FRF criterion
def test_csv_pair_spelled_with_a_leading_zero_is_the_same_column(tmp_path):
    (tmp_path / "z.csv").write_text("# dt = 0.001\nomega,re_01_01,im_1_1\n0,1,0.5\n10,0.5,0.1\n")
    frf = load_frf(tmp_path / "z.csv")
    np.testing.assert_array_equal(frf.response[:, 0, 0], [1 + 0.5j, 0.5 + 0.1j])


def test_bad_periods_and_omega_are_refused():
    w = np.linspace(0, NYQ, 5)
    with pytest.raises(ArgumentTypeError, match="bool"):
        MeasuredFRF(w, np.ones(5), True)
    with pytest.raises(ArgumentTypeError, match="complex"):
        MeasuredFRF(w + 1j, np.ones(5), DT)
    frd = ct.frd(np.ones(5), w)  # continuous: G(jw)
    with pytest.raises(TimeDomainError, match="continuous"):
        MeasuredFRF.from_control(frd, dt=DT)
    with pytest.raises(ArgumentTypeError, match="bool"):
        MeasuredFRF.from_control(ct.frd(np.ones(5), w, dt=True), dt=True)
    assert MeasuredFRF.from_control(ct.frd(np.ones(5), w, dt=True), dt=DT).dt == DT


def test_flat_or_sparse_data_need_a_lipschitz_constant():
    G = resonant()
    zero = LearningFilter.from_fir([0.0], 1, DT)  # |1 - 0 G| = 1 at every point: slope 0
    flat = MeasuredFRF.from_plant(G, np.linspace(10, 1000, 30))
    with pytest.raises(ArgumentError, match="slope is 0.*lipschitz="):
        learning_criterion(flat, zero)
    two = MeasuredFRF.from_plant(G, [10.0, 1000.0])
    with pytest.raises(ArgumentError, match="too few.*lipschitz="):
        learning_criterion(two, p_type())
    given = learning_criterion(flat, zero, lipschitz=1e-3)  # the band edges [0, 10] and [1000, pi/T] add L x gap
    assert given.value == pytest.approx(1.0 + 1e-3 * (NYQ - 1000.0), rel=1e-12)


def test_safety_with_a_given_lipschitz_constant_is_refused():
    frf = MeasuredFRF.from_plant(resonant(), np.linspace(0, NYQ, 50))
    with pytest.raises(ArgumentError, match="safety=3.*lipschitz"):
        learning_criterion(frf, p_type(), safety=3.0, lipschitz=100.0)


def test_frequency_is_where_the_bound_peaks():
    """The bound against an independent brute force: min_k (f_k + L |w - w_k|) on a fine grid of [0, pi/T] (the
    cones of all points, not just the neighbours); its maximum is the value and its argmax the frequency."""
    G, H = resonant(), p_type()
    frf = MeasuredFRF.from_plant(G, np.linspace(20, 0.9 * NYQ, 25))
    res = learning_criterion(frf, H)
    _, f = frf_criterion_response(frf, H)
    grid = np.linspace(0, NYQ, 400001)
    env = np.min(f[None] + res.lipschitz * np.abs(grid[:, None] - frf.omega[None]), axis=1)
    k = int(np.argmax(env))
    assert res.value == pytest.approx(env[k], abs=res.lipschitz * (grid[1] - grid[0]))
    assert res.frequency == pytest.approx(grid[k], abs=2 * (grid[1] - grid[0]))
    assert res.sampled_frequency == frf.omega[np.argmax(f)] and res.sampled_max == f.max()
    assert abs(res.frequency - res.sampled_frequency) > 10.0  # here the two differ: the test can tell them apart
    assert res.attained == res.sampled_max  # one input: the disc worst case is attained


def _worst_over_ball(M: np.ndarray, H: np.ndarray, r: float, n: int = 200001) -> float:
    """max over real unit x of ||M x|| + r ||H x|| (2x2 real diagonal M, H): the worst case of
    sigma_max(M - D H) over sigma_max(D) <= r (for each x a rank-one D attains it; the triangle inequality bounds it)."""
    th = np.linspace(0, np.pi, n)
    X = np.stack([np.cos(th), np.sin(th)])
    return float(np.max(np.linalg.norm(M @ X, axis=0) + r * np.linalg.norm(H @ X, axis=0)))


def test_mimo_attained_lies_between_the_nominal_and_the_true_worst_case():
    """G = I, H = diag(0.1, 0.9), r = 0.2: sampled_max = 0.9 + 0.2 * 0.9 = 1.08 (the triangle-inequality upper
    bound), the true worst over the disc 0.923 (brute force); attained is reached by a plant inside the disc."""
    w = np.linspace(0, NYQ, 20)
    G = np.broadcast_to(np.eye(2), (20, 2, 2)).astype(complex)
    rows = [LearningFilter.from_fir([[0.1], [0.0]], 0, DT), LearningFilter.from_fir([[0.0], [0.9]], 0, DT)]
    data = MeasuredFRF(w, G, DT, radius=np.full(20, 0.2))
    res = learning_criterion(data, rows, lipschitz=0.0)
    truth = _worst_over_ball(np.diag([0.9, 0.1]), np.diag([0.1, 0.9]), 0.2)
    assert res.sampled_max == pytest.approx(1.08, rel=1e-12)
    assert 0.9 + 0.2 * 0.1 - 1e-12 <= res.attained <= truth + 1e-9 < res.sampled_max
    assert "upper bound" in res.assumption
    # a random search over the disc never exceeds the brute-force worst case nor finds much above attained
    rng = np.random.default_rng(0)
    M, Hm = np.diag([0.9, 0.1]), np.diag([0.1, 0.9])
    found = 0.0
    for _ in range(4000):
        D = rng.normal(size=(2, 2)) + 1j * rng.normal(size=(2, 2))
        D *= 0.2 / np.linalg.norm(D, 2)
        found = max(found, np.linalg.norm(M - D @ Hm, 2))
    assert found <= truth + 1e-9 and res.attained >= found - 0.01
    q = learning_criterion(data, rows, q_filter=Q, lipschitz=5.0)  # the input map: still inside the disc
    _, fq = frf_criterion_response(data, rows, q_filter=Q)
    assert np.min(fq) * 0 <= q.attained <= q.sampled_max + 1e-12


def test_etfe_miss_probability_against_scipy_and_monte_carlo():
    from scipy import stats

    for c, M in ((3.0, 2), (3.0, 5), (2.0, 12)):
        # M |G_hat - G|^2 / s^2 ~ F(2, 2(M - 1)) for circular Gaussian errors
        assert etfe_miss_probability(c, M) == pytest.approx(stats.f.sf(c * c, 2, 2 * (M - 1)), rel=1e-10)
    assert etfe_miss_probability(3.0, 2) == pytest.approx(0.1) and etfe_miss_probability(3.0, 5) < 0.009
    rng = np.random.default_rng(5)
    M, n = 5, 200000
    e = (rng.normal(size=(n, M)) + 1j * rng.normal(size=(n, M))) / np.sqrt(2)
    mean = e.mean(axis=1)
    s = np.sqrt(np.sum(np.abs(e - mean[:, None]) ** 2, axis=1) / (M - 1))
    miss = np.mean(np.abs(mean) > 2.0 * s / np.sqrt(M))
    p = etfe_miss_probability(2.0, M)
    assert miss == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / n))


def test_etfe_needs_min_periods():
    P = 50
    u = np.tile(np.cos(2 * np.pi * np.arange(P) / P * 3), MIN_PERIODS - 1)
    with pytest.raises(DimensionError, match=f"at least {MIN_PERIODS} periods.*probability"):
        frf_from_trials(u, u, DT, P)
    assert frf_from_trials(np.tile(u[:P], MIN_PERIODS), np.tile(u[:P], MIN_PERIODS), DT, P).nw == 1


def test_trials_npz_dt_is_checked(tmp_path):
    from workbench.problems import load_problem

    text = ('[problem]\nname = "p"\n[measured]\ntrials = "t.npz"\nstructure = "fir"\nn = 2\n[sources]\n'
            '"measured" = "assumed: a test"\n')
    (tmp_path / "p.toml").write_text(text)
    u = np.arange(10.0)
    for dt, msg in (([1e-3, 1e-3], "real scalar"), (-1e-3, "finite number > 0"), (np.inf, "finite number > 0"),
                    (True, "real scalar")):
        np.savez(tmp_path / "t.npz", u=u, y=u, dt=dt)
        with pytest.raises(ProblemError, match=msg):
            load_problem(tmp_path / "p.toml").measured_trials()
    np.savez(tmp_path / "t.npz", u=u, y=u, dt=1e-3)
    assert load_problem(tmp_path / "p.toml").measured_trials()[2] == 1e-3
