"""problems/two_mass_servo.toml: its physics against independent computations (the equations of motion
rebuilt here, the resonance sqrt(k (1/Jm + 1/Jl)) against the plant's poles, the PID loops against
python-control's feedback + c2d), and the problem through the workbench (check on the model and the true
plant, the generic report)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from workbench.problems import PROBLEMS_DIR

FILE = PROBLEMS_DIR / "two_mass_servo.toml"


@pytest.fixture(scope="module")
def data() -> dict:
    return tomllib.loads(FILE.read_text())


def equations_of_motion(Jm, Jl, k, c, bm, bl):
    """Jm th_m'' = tau - k (th_m - th_l) - c (w_m - w_l) - bm w_m;  Jl th_l'' = k (th_m - th_l) + c (w_m - w_l) - bl w_l,
    x = [th_m, w_m, th_l, w_l], output th_l: written out term by term."""
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1] = [-k / Jm, -(c + bm) / Jm, k / Jm, c / Jm]
    A[3] = [k / Jl, c / Jl, -k / Jl, -(c + bl) / Jl]
    return A, np.array([[0.0], [1.0 / Jm], [0.0], [0.0]]), np.array([[0.0, 0.0, 1.0, 0.0]])


def constants(data, true=False):
    m = data["two_mass"]
    return m["Jm"], m["Jl_true"] if true else m["Jl"], m["k"], m["c"], m["bm"], m["bl"]


def test_the_plant_tables_are_the_equations_of_motion(data):
    assert data["two_mass"]["Jl_true"] == pytest.approx(1.5 * data["two_mass"]["Jl"], rel=1e-12)  # 50 % heavier
    for table, true in (("plant", False), ("true_plant", True)):
        A, B, C = equations_of_motion(*constants(data, true))
        np.testing.assert_allclose(np.array(data[table]["A"]), A, rtol=1e-12, atol=0, err_msg=table)
        np.testing.assert_allclose(np.array(data[table]["B"]), B, rtol=1e-12, atol=0, err_msg=table)
        np.testing.assert_array_equal(np.array(data[table]["C"]), C, err_msg=table)


@pytest.mark.parametrize("true", [False, True])
def test_the_resonance_is_sqrt_k_over_the_reduced_inertia(data, true):
    Jm, Jl, k, c, bm, bl = constants(data, true)
    w0 = np.sqrt(k * (1 / Jm + 1 / Jl))
    # without damping and friction: poles 0, 0 (the rigid body) and +-j w0, exactly
    p = np.linalg.eigvals(equations_of_motion(Jm, Jl, k, 0.0, 0.0, 0.0)[0])
    p = p[np.argsort(np.abs(p))]
    np.testing.assert_allclose(p[2:], [1j * w0, -1j * w0] if p[2].imag > 0 else [-1j * w0, 1j * w0], rtol=1e-10)
    np.testing.assert_allclose(p[:2], 0.0, atol=1e-6 * w0)  # a double pole: found to about sqrt(eps)
    # the file's plant (through the workbench): the oscillating pair sits at w0 to 0.1 %, lightly damped
    from workbench import Plant

    table = data["true_plant" if true else "plant"]
    poles = Plant.from_ss(table["A"], table["B"], table["C"]).poles()
    pair = poles[np.abs(poles.imag) > 0]
    np.testing.assert_allclose(np.abs(pair), w0, rtol=1e-3)
    zeta = -pair.real / np.abs(pair)
    assert np.all((zeta > 0.05) & (zeta < 0.3))
    assert 10 < w0 / (2 * np.pi) < 100  # "some tens of Hz"


def _python_control_loop(data, true, learn_at):
    import control as ct

    A, B, C = equations_of_motion(*constants(data, true))
    P = ct.ss(A, B, C, 0)
    g = data["controller"]
    K = ct.tf([g["kp"]], [1]) + ct.tf([g["ki"]], [1, 0]) + ct.tf([g["kd"], 0], [g["tf"], 1])
    loop = ct.feedback(P * K, 1) if learn_at == "reference" else ct.feedback(P, K)
    return P, K, ct.c2d(ct.ss(loop), data["sampling"]["T"], "zoh")


@pytest.mark.parametrize("learn_at", ["reference", "input"])
@pytest.mark.parametrize("true", [False, True])
def test_the_pid_loops_against_python_control(data, true, learn_at):
    import control as ct

    from workbench import PID, ClosedLoop, Plant

    g = data["controller"]
    A, B, C = equations_of_motion(*constants(data, true))
    ours = ClosedLoop(Plant.from_ss(A, B, C), PID(g["kp"], g["ki"], g["kd"], tf=g["tf"]),
                      learn_at=learn_at).discretize(data["sampling"]["T"])
    P, K, ref = _python_control_loop(data, true, learn_at)
    np.testing.assert_allclose(np.sort_complex(ours.poles()), np.sort_complex(ref.poles()), rtol=1e-9, atol=1e-12)
    w = np.linspace(1.0, np.pi / data["sampling"]["T"], 50)
    np.testing.assert_allclose(ours.frequency_response(w)[:, 0, 0],
                               np.asarray(ref(np.exp(1j * w * data["sampling"]["T"]))).reshape(-1), rtol=1e-7)
    assert np.max(np.abs(ref.poles())) < 1  # the sampled loop is stable
    Jm, Jl, k = constants(data, true)[:3]
    gm, pm, _, wc = ct.margin(P * K)  # the loop the file assumes: margins, crossover well below the resonance
    assert gm > 1.5 and pm > 45 and wc < 0.3 * np.sqrt(k * (1 / Jm + 1 / Jl))


# ---------------------------------------------------------------------------- through the workbench
SHORT_N = 250  # a shortened trial (0.25 s) keeps the lifted checks fast; the file's own trial is 1 s


def _lifted(sys_d, N):
    """The lifted N x N map of a SISO discrete system of relative degree 1: G[i, l] = h_(i - l + 1)."""
    h = [(sys_d.C @ np.linalg.matrix_power(sys_d.A, m - 1) @ sys_d.B)[0, 0] for m in range(1, N + 1)]
    G = np.zeros((N, N))
    for d in range(N):
        G[np.arange(d, N), np.arange(N - d)] = h[d]
    return G


def _zero_phase_q(spec, T, N):
    import scipy.signal as sig

    b, a = sig.butter(spec["order"], spec["cutoff"], fs=1 / T)
    f = sig.lfilter(b, a, np.r_[1.0, np.zeros(N - 1)])
    F = np.zeros((N, N))
    for d in range(N):
        F[np.arange(d, N), np.arange(N - d)] = f[d]
    return F.T @ F, b, a


@pytest.fixture(scope="module")
def short(data, tmp_path_factory):
    """The file with its trial shortened to SHORT_N samples and 6 trials (everything else as shipped)."""
    import re

    text = FILE.read_text()
    text, n1 = re.subn(r"(?m)^duration = [0-9.e+-]+", f"duration = {SHORT_N * data['sampling']['T']!r}", text)
    text, n2 = re.subn(r"(?m)^n_trials = \d+", "n_trials = 6", text)
    assert n1 == n2 == 1
    path = tmp_path_factory.mktemp("two_mass") / "two_mass_servo.toml"
    path.write_text(text)
    assert tomllib.loads(text)["trial"] == {"duration": SHORT_N * data["sampling"]["T"], "n_trials": 6}
    return path


def test_the_file_declares_the_worked_example(data):
    from workbench.problems import load_problem

    prob = load_problem("two_mass_servo")
    assert [d.kind for d in prob.designs] == ["PType", "ModelInverse", "NormOptimal", "Gradient", "ModelFree"]
    assert [d.params.get("q_filter") is not None for d in prob.designs] == [True, True, False, False, False]
    c = prob.spec.controller
    assert (c.kind, c.learn_at) == ("PID", "reference")
    model, (true,) = prob.sampled_plant(1e-3), prob.true_plants(1e-3)
    _, _, ref = _python_control_loop(data, True, "reference")
    np.testing.assert_allclose(np.sort_complex(true.poles()), np.sort_complex(ref.poles()), rtol=1e-9, atol=1e-12)
    assert model.is_stable() and true.is_stable()
    # ModelFree's fixed step lies below the monotone limit 2 / ||G||^2 of the model's trial
    G = _lifted(_python_control_loop(data, False, "reference")[2], 1000)
    assert prob.design("model-free").params["step"] < 2 / np.linalg.norm(G, 2) ** 2


def test_check_on_the_model_and_the_true_plant_against_numpy(data, short, capsys):
    import json

    from workbench.cli import main

    assert main(["check", str(short), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    designs = [d["name"] for d in data["design"]]
    assert [(r["design"], r["plant"]) for r in rows] == [(d, p) for d in designs for p in ("model", "true plant")]
    # P-type with its zero-phase Q: the induced norm and spectral radius of Q (I - p G), independently
    spec = data["design"][0]["q_filter"]
    p = data["design"][0]["p"]
    T = data["sampling"]["T"]
    for row, true in zip(rows[:2], (False, True), strict=True):
        G = _lifted(_python_control_loop(data, true, "reference")[2], SHORT_N)
        Q, b, a = _zero_phase_q(spec, T, SHORT_N)
        M = Q @ (np.eye(SHORT_N) - p * G)
        np.testing.assert_allclose(row["induced_norm"], np.linalg.norm(M, 2), rtol=1e-8)
        np.testing.assert_allclose(row["spectral_radius"], np.max(np.abs(np.linalg.eigvals(M))), rtol=1e-6)
        # the frequency criterion sup |F|^2 |1 - p z G(z)| on a dense grid
        sys_d = _python_control_loop(data, true, "reference")[2]
        w = np.linspace(0, np.pi / T, 20001)
        z = np.exp(1j * w * T)
        Fz = np.polyval(b[::-1], 1 / z) / np.polyval(a[::-1], 1 / z)
        dense = np.max(np.abs(Fz) ** 2 * np.abs(1 - p * z * np.asarray(sys_d(z)).reshape(-1)))
        np.testing.assert_allclose(row["criterion"], dense, rtol=1e-5)
        assert row["asymptotic"] == row["monotone"] == "converges"


def test_the_generic_report_shows_both_plants_the_floor_and_the_figures(data, short, tmp_path):
    import json

    from workbench.studies import generic

    out = generic.build_report(tmp_path, short)
    text = (out / "report.md").read_text()
    assert "`true plant`" in text and "learning at the reference" in text
    assert "The same designs learning at the input" in text
    nums = json.loads((out / "numbers.json").read_text())
    runs = {(r["design"], r["plant"]): r for r in nums["runs"]}
    assert set(runs) == {(d["name"], p) for d in data["design"] for p in ("model", "true plant")}
    assert runs[("model-free", "true plant")]["plant_runs"] == 2 * 6  # the trial and the adjoint experiment
    # the P-type floor on the true plant, independently: e_inf = r - G u_inf, u_inf = (I - Q(I - pG))^-1 Q p r
    T, p = data["sampling"]["T"], data["design"][0]["p"]
    G = _lifted(_python_control_loop(data, True, "reference")[2], SHORT_N)
    Q, _, _ = _zero_phase_q(data["design"][0]["q_filter"], T, SHORT_N)
    t = (np.arange(SHORT_N) + 1) * T
    r = np.polyval(data["reference"]["coefficients"], t)
    u_inf = np.linalg.solve(np.eye(SHORT_N) - Q @ (np.eye(SHORT_N) - p * G), Q @ (p * r))
    np.testing.assert_allclose(runs[("P-type, Q-filter", "true plant")]["floor"], np.linalg.norm(r - G @ u_inf),
                               rtol=1e-8)
    assert runs[("NOILC", "true plant")]["floor"] is None  # no Q-filter, no floor
    for stem in ("errors_T0p001", "p_type_q_filter_tracking", "p_type_q_filter_inputs", "p_type_q_filter_criterion",
                 "p_type_q_filter_nyquist", "model_free_tracking", "gradient_inputs"):
        assert (out / f"{stem}.png").is_file(), stem
