"""The command line, in process (``workbench.cli.main``) and as ``python -m workbench``: outputs
checked against independent computations, exit codes as documented."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
import scipy.signal as sig

from tests.unit.test_problems_schema import GOOD
from workbench.cli import EXIT_FAILED, EXIT_INPUT, EXIT_OK, main

SMALL = GOOD.replace('[[design]]\nname = "P"\nkind = "PType"\np = 5.0\n', '''[[design]]
name = "P"
kind = "PType"
p = 5.0

[[design]]
name = "NOILC"
kind = "NormOptimal"
Q = 1.0
R = 1e-6
''')


@pytest.fixture
def small(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p


def run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_list_names_problems_and_reports(capsys):
    rc, out, _ = run(capsys, "list")
    assert rc == EXIT_OK
    for name in ("kim_bien", "suzuki_joint", "example_servo", "suzuki_stability", "noilc", "suzuki_arm"):
        assert name in out


def test_check_json_against_an_independent_criterion(capsys, small):
    rc, out, _ = run(capsys, "check", str(small), "--json")
    assert rc == EXIT_OK
    rows = {r["design"]: r for r in json.loads(out)["rows"]}
    # P-type: H(z) = p z (one lead), G = ZOH sample of 20 / (s^2 + 12 s + 20) at 10 ms
    num, den, _ = sig.cont2discrete(([20.0], [1.0, 12.0, 20.0]), 0.01, method="zoh")
    w = np.linspace(0, np.pi / 0.01, 200001)
    z = np.exp(1j * w * 0.01)
    G = np.polyval(num.ravel(), z) / np.polyval(den, z)
    ref = np.max(np.abs(1 - 5.0 * z * G))
    np.testing.assert_allclose(rows["P"]["criterion"], ref, rtol=1e-6)
    assert rows["NOILC"]["converges"] is True and rows["NOILC"]["induced_norm"] < 1


def test_check_exit_codes(capsys, small, tmp_path):
    rc, _, err = run(capsys, "check", "no_such_problem")
    assert rc == EXIT_INPUT and "known problems" in err and "kim_bien" in err
    bad = tmp_path / "expect.toml"
    bad.write_text(SMALL.replace("[sources]", '[expected]\n"P.converges" = { value = 1.0, tol = 0.0, source = "wish" }\n\n'
                                 "[sources]"))
    rc, _, err = run(capsys, "check", str(bad))
    p_row = json.loads(run(capsys, "check", str(small), "--json")[1])["rows"][0]
    assert (rc == EXIT_FAILED and "P.converges" in err) == (not p_row["converges"])
    rc, _, err = run(capsys, "check", str(small), "--strict")
    assert rc == (EXIT_FAILED if not p_row["converges"] else EXIT_OK)


def test_run_json_first_trial_is_the_reference(capsys, small):
    rc, out, _ = run(capsys, "run", str(small), "--trials", "3", "--json", "--design", "NOILC")
    assert rc == EXIT_OK
    r = json.loads(out)["runs"][0]
    assert len(r["sup_error"]) == 3 and r["N"] == 100
    t = (np.arange(100) + 1) * 0.01  # outputs paired with the inputs (relative degree 1)
    np.testing.assert_allclose(r["sup_error"][0], np.max(np.abs(t)), rtol=1e-12)  # y_d = t, u_1 = 0
    assert r["sup_error"][2] < r["sup_error"][1] < r["sup_error"][0]


def test_sweep_writes_table_and_heat_map(capsys, small, tmp_path):
    out_dir = tmp_path / "sw"
    rc, out, err = run(capsys, "sweep", str(small), "--grid", "design.P.p=1,5", "--grid", "design.NOILC.R=1e-6,1e-4",
                       "--trials", "3", "--workers", "1", "--out", str(out_dir), "--quiet")
    assert rc == EXIT_OK, err
    data = json.loads((out_dir / "sweep.json").read_text())
    assert len(data["rows"]) == 4 * 2
    assert (out_dir / "sweep.csv").read_text().count("\n") == 1 + 8
    assert (out_dir / "heatmap.png").exists()
    # the P-type criterion scales with p as |1 - p z G|: p = 1 below p = 5 at high frequency
    crit = {r["design.P.p"]: r["criterion"] for r in data["rows"] if r["design"] == "P"}
    assert crit[1.0] < crit[5.0]
    rc, _, err = run(capsys, "sweep", str(small), "--grid", "design.P.q=1,2")
    assert rc == EXIT_INPUT and "not a numeric field" in err
    rc, _, err = run(capsys, "sweep", str(small), "--grid", "trial.duration")
    assert rc == EXIT_INPUT and "field=v1,v2" in err


def test_report_builds_the_generic_report_and_the_index(capsys, tmp_path):
    rc, out, err = run(capsys, "report", "example_servo", "--out", str(tmp_path))
    assert rc == EXIT_OK, err
    assert (tmp_path / "example_servo" / "report.md").exists() and (tmp_path / "index.html").exists()
    rc, _, err = run(capsys, "report", "nonsense")
    assert rc == EXIT_INPUT and "unknown report" in err


def test_python_dash_m_workbench():
    res = subprocess.run([sys.executable, "-m", "workbench", "check", "suzuki_joint", "--json"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)["rows"]
    crit = {(r["design"], r["T"]): r["criterion"] for r in rows}
    np.testing.assert_allclose(crit[("position, eq. (21)", 0.002)], 2.3073, rtol=1e-4)  # the suzuki report's value


def test_review_findings(capsys, small, tmp_path):
    """A sweep over n_trials runs that many trials; a study problem's [expected] is checked; --T must
    be one of the problem's periods; one bad sweep point does not lose the others."""
    out_dir = tmp_path / "n"
    rc, _, err = run(capsys, "sweep", str(small), "--grid", "trial.n_trials=2,6", "--workers", "1", "--out", str(out_dir),
                     "--quiet")
    assert rc == EXIT_OK, err
    rows = json.loads((out_dir / "sweep.json").read_text())["rows"]
    e = {r["trial.n_trials"]: r["final_sup_error"] for r in rows if r["design"] == "NOILC"}
    assert e[6.0] < e[2.0]
    text = (__import__("workbench").problems.PROBLEMS_DIR / "kim_bien.toml").read_text()
    wrong = tmp_path / "kim_bien.toml"
    wrong.write_text(text.replace("rho = { value = 0.3,", "rho = { value = 0.9,"))
    rc, _, err = run(capsys, "check", str(wrong))
    assert rc == EXIT_FAILED and "rho" in err
    rc, _, err = run(capsys, "run", str(small), "--T", "0.015")
    assert rc == EXIT_INPUT and "not one of the problem's periods" in err
    rc, _, err = run(capsys, "sweep", str(small), "--grid", "trial.duration=1,0.001", "--workers", "1",
                     "--out", str(tmp_path / "bad"), "--quiet")
    assert rc == EXIT_OK, err
    rows = json.loads((tmp_path / "bad" / "sweep.json").read_text())["rows"]
    assert any("point_error" in r for r in rows) and any(r.get("final_sup_error") is not None for r in rows)


def test_every_shipped_problem_checks(capsys):
    """`workbench check` works for every shipped problem; spot values against independent facts."""
    from workbench.problems import known_problems

    for name in known_problems():
        if name == "suzuki_arm":
            continue  # a few seconds of Bezout fits; its report test covers the same criteria
        rc, out, err = run(capsys, "check", name, "--json", "--no-run")  # the criteria; the runs are tested below
        assert rc == EXIT_OK, (name, err)
        rows = json.loads(out)["rows"]
        assert rows, name
        if name == "wang_chen_nmp2":
            true = next(r for r in rows if r["design"] == "true plant")
            assert true["unstable_zeros"] == 1 and true["pre_actuation_s"] > 1.0  # the zero at +10


def test_with_overrides_parses_the_modified_problem_again(small):
    """A sweep point is a typed problem again: the override shows in the typed view, and a bad value is
    refused with the loader's message (file, table, field)."""
    from workbench.cli import with_overrides
    from workbench.problems import ProblemError, load_problem

    base = load_problem(small)
    moved = with_overrides(base, {"design.P.p": 2.5, "trial.n_trials": 7, "trial.duration": 0.5})
    assert moved.design("P").params == {"gain": 2.5} and moved.n_trials == 7 and moved.trial_length(0.01) == 50
    assert base.design("P").params == {"gain": 5.0} and base.n_trials == 5  # the original is untouched
    with pytest.raises(ProblemError, match=r"small\.toml: \[trial\] duration: expected a positive number; found -1\.0"):
        with_overrides(base, {"trial.duration": -1.0})
    with pytest.raises(ProblemError, match=r"small\.toml: \[\[design\]\] 'NOILC' \(NormOptimal\): NormOptimal: R must be >= 0"):
        with_overrides(base, {"design.NOILC.R": -1.0})
    with pytest.raises(ProblemError, match=r"--grid design\.Q\.p: no design named 'Q'"):
        with_overrides(base, {"design.Q.p": 1.0})


def test_run_refuses_a_non_positive_trial_count(capsys, small):
    rc, _, err = run(capsys, "run", str(small), "--trials", "0")
    assert rc == EXIT_INPUT and "--trials must be a positive integer; got 0" in err


# --------------------------------------------------------------------------- verdicts, true plants, max |u|
VERIFIED = SMALL.replace("[sampling]", """[true_plant]
num = [30.0]
den = [1.0, 12.0, 20.0]

[sampling]""").replace('"design" = "assumed"', '"design" = "assumed"\n"true_plant" = "assumed: 50 % more gain"')


@pytest.fixture
def verified(tmp_path):
    p = tmp_path / "verified.toml"
    p.write_text(VERIFIED)
    return p


def test_check_shows_the_verdicts_the_tolerance_and_max_input(capsys, verified):
    from workbench.verdict import MARGIN

    rc, out, err = run(capsys, "check", str(verified))
    assert rc == EXIT_OK, err
    header = out.splitlines()[0].split()
    assert header[:4] == ["design", "T", "N", "plant"] and {"asymptotic", "monotone", "|u|"} <= set(header)
    assert f"marginal when |value - 1| <= {MARGIN:g}" in out
    rc, out, _ = run(capsys, "check", str(verified), "--json")
    rows = json.loads(out)["rows"]
    assert [(r["design"], r["plant"]) for r in rows] == [("P", "model"), ("P", "true plant"), ("NOILC", "model"),
                                                         ("NOILC", "true plant")]
    # u_1 = 0, u_2 = p e_1 = p y_d (P-type on the lifted pairing), and the peak only grows from there for p = 5
    t = (np.arange(100) + 1) * 0.01
    p_true = next(r for r in rows if r["design"] == "P" and r["plant"] == "true plant")
    assert p_true["max_input"] >= 5.0 * np.max(np.abs(t)) - 1e-12
    for r in rows:
        assert r["asymptotic"] in ("converges", "marginal", "fails") and r["tolerance"] == MARGIN and r["reason"]
    rc, out, _ = run(capsys, "check", str(verified), "--json", "--no-run")
    assert all("max_input" not in r for r in json.loads(out)["rows"])


def test_run_runs_on_the_true_plant_and_shows_max_input_per_trial(capsys, verified):
    rc, out, err = run(capsys, "run", str(verified), "--trials", "3", "--json", "--design", "P")
    assert rc == EXIT_OK, err
    (r,) = json.loads(out)["runs"]
    assert (r["plant"], r["designed_on"], r["on_model"]) == ("true plant", "model", False)
    t = (np.arange(100) + 1) * 0.01
    np.testing.assert_allclose(r["max_input"][:2], [0.0, 5.0 * np.max(t)], rtol=1e-12)  # u_1 = 0, u_2 = p y_d
    assert r["plant_runs"] == [1, 1, 1]
    rc, out, _ = run(capsys, "run", str(verified), "--trials", "2", "--design", "P")
    assert "on 'true plant', designed on the model" in out and "max |u|" in out
    rc, out, _ = run(capsys, "run", str(verified), "--trials", "2", "--design", "P", "--plant", "model", "--json")
    assert json.loads(out)["runs"][0]["on_model"] is True
    rc, _, err = run(capsys, "run", str(verified), "--plant", "mars")
    assert rc == EXIT_INPUT and "--plant 'mars': not a plant of the problem; plants: model, true plant" in err


# --------------------------------------------------------------------------- step
def _write_csv(path, header, columns):
    rows = [",".join(header)] + [",".join(repr(float(v)) for v in row) for row in zip(*columns, strict=True)]
    path.write_text("\n".join(rows) + "\n")


def _recorded_trial(small, design="P"):
    """u_k and e_k of trial 3 of a run of the model (what the hardware would have recorded)."""
    from workbench.designs import design_cases, run_case
    from workbench.problems import load_problem

    (case,) = design_cases(load_problem(small), design=design)
    h = run_case(case, 3)
    return case, h.u[2], h.e[2]


@pytest.mark.parametrize("design", ["P", "NOILC"])
def test_step_from_csv_equals_the_api_update(capsys, small, tmp_path, design):
    case, u, e = _recorded_trial(small, design)
    _write_csv(tmp_path / "u.csv", ["t", "torque"], [case.lifted.t_input, u[:, 0]])
    _write_csv(tmp_path / "e.csv", ["angle error"], [e[:, 0]])
    out = tmp_path / "out" / "u_next.csv"
    rc, _, err = run(capsys, "step", str(small), "--design", design, "--input", str(tmp_path / "u.csv"),
                     "--error", str(tmp_path / "e.csv"), "--out", str(out), "--quiet")
    assert rc == EXIT_OK, err
    lines = out.read_text().splitlines()
    assert lines[0] == "t,torque"
    got = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    np.testing.assert_allclose(got[:, 0], case.lifted.t_input, rtol=0, atol=0)
    np.testing.assert_allclose(got[:, 1:], case.operator.update(u, e), rtol=0, atol=1e-12)
    # NPZ in and out
    np.savez(tmp_path / "trial.npz", u=u, e=e)
    rc, _, err = run(capsys, "step", str(small), "--design", design, "--input", str(tmp_path / "trial.npz"),
                     "--error", str(tmp_path / "trial.npz"), "--out", str(tmp_path / "next.npz"), "--quiet")
    assert rc == EXIT_OK, err
    with np.load(tmp_path / "next.npz") as data:
        np.testing.assert_allclose(data["u"], case.operator.update(u, e), rtol=0, atol=1e-12)


def test_step_enforces_the_designs_bounds(capsys, tmp_path):
    text = SMALL.replace('R = 1e-6\n', 'R = 1e-6\nbounds = [-0.2, 0.2]\n', 1)
    path = tmp_path / "bounded.toml"
    path.write_text(text)
    case, u, e = _recorded_trial(path, "NOILC")
    _write_csv(tmp_path / "u.csv", ["u"], [u[:, 0]])
    _write_csv(tmp_path / "e.csv", ["e"], [10.0 * e[:, 0]])  # a large error: the unconstrained step would leave the bounds
    rc, _, err = run(capsys, "step", str(path), "--design", "NOILC", "--input", str(tmp_path / "u.csv"), "--error",
                     str(tmp_path / "e.csv"), "--out", str(tmp_path / "n.csv"), "--quiet")
    assert rc == EXIT_OK, err
    got = np.array([float(line.split(",")[1]) for line in (tmp_path / "n.csv").read_text().splitlines()[1:]])
    assert np.max(np.abs(got)) <= 0.2 + 1e-7 and np.max(np.abs(got)) > 0.19  # on the bound, not beyond it


@pytest.mark.parametrize("content, words", [
    ("u,v\n" + "1.0,2.0\n" * 100, r"u\.csv: 2 channel column\(s\) \['u', 'v'\]; the design's trial has 1 input"),
    ("u\n" + "1.0\n" * 99, r"u\.csv: 99 samples; the design's trial has N = 100"),
    ("u\n" + "1.0\n" * 50 + "one\n" + "1.0\n" * 49, r"u\.csv line 52 column 'u': not a number: 'one'"),
    ("u\n" + "1.0\n" * 50 + "nan\n" + "1.0\n" * 49, r"u\.csv column 'u': sample 51 is nan"),
    ("1.0\n" * 100, r"u\.csv: the first row must be a header"),
    ("t,u\n" + "".join(f"{0.02 * i!r},1.0\n" for i in range(100)), r"u\.csv column 't': the times must be the trial's grid"),
], ids=["columns", "samples", "not-a-number", "nan", "no-header", "period"])
def test_step_refuses_bad_files_naming_the_file_and_column(capsys, small, tmp_path, content, words):
    (tmp_path / "u.csv").write_text(content)
    _write_csv(tmp_path / "e.csv", ["e"], [np.zeros(100)])
    out = tmp_path / "n.csv"
    rc, _, err = run(capsys, "step", str(small), "--design", "P", "--input", str(tmp_path / "u.csv"), "--error",
                     str(tmp_path / "e.csv"), "--out", str(out))
    assert rc == EXIT_INPUT and re.search(words, err), err
    assert not out.exists()  # nothing written


def test_step_refuses_a_missing_npz_array(capsys, small, tmp_path):
    np.savez(tmp_path / "t.npz", u=np.zeros((100, 1)))
    rc, _, err = run(capsys, "step", str(small), "--design", "P", "--input", str(tmp_path / "t.npz"), "--error",
                     str(tmp_path / "t.npz"), "--out", str(tmp_path / "n.csv"))
    assert rc == EXIT_INPUT and "t.npz: no array 'e' (arrays: u)" in err



def test_step_of_a_two_trial_law_reads_the_previous_error(capsys, tmp_path):
    text = SMALL.replace('[[design]]\nname = "NOILC"', '[[design]]\nname = "KB"\nkind = "KimBien"\ngamma = 0.5\n'
                         'phi = 0.3\ntheta = 0.2\n\n[[design]]\nname = "NOILC"', 1)
    path = tmp_path / "kb.toml"
    path.write_text(text)
    from workbench.designs import design_cases

    (case,) = design_cases(__import__("workbench").problems.load_problem(path), design="KB")
    rng = np.random.default_rng(3)
    u, e, e_prev = rng.standard_normal((100, 1)), rng.standard_normal((100, 1)), rng.standard_normal((100, 1))
    for name, v in (("u", u), ("e", e), ("ep", e_prev)):
        _write_csv(tmp_path / f"{name}.csv", [name], [v[:, 0]])
    rc, _, err = run(capsys, "step", str(path), "--design", "KB", "--input", str(tmp_path / "u.csv"), "--error",
                     str(tmp_path / "e.csv"), "--previous-error", str(tmp_path / "ep.csv"), "--out", str(tmp_path / "n.csv"),
                     "--quiet")
    assert rc == EXIT_OK, err
    got = np.array([float(line.split(",")[1]) for line in (tmp_path / "n.csv").read_text().splitlines()[1:]])
    np.testing.assert_allclose(got, case.operator.update(u, e, history=[e_prev])[:, 0], rtol=0, atol=1e-12)
    assert np.max(np.abs(got - case.operator.update(u, e)[:, 0])) > 1e-3  # the previous error counts
