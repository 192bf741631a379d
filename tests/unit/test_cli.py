"""The command line, in process (``workbench.cli.main``) and as ``python -m workbench``: outputs
checked against independent computations, exit codes as documented."""

from __future__ import annotations

import json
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
        rc, out, err = run(capsys, "check", name, "--json")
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
