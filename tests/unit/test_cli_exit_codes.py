"""The exit-code contract of the command line (issue 13, section 3), path by path, on real problem files.

0 done; 1 an ``[expected]`` value not met (or a ``--strict`` failure); 2 bad input; 3 numerical failure;
4 internal error (a bug: one line with the hint, the traceback only under ``--debug`` / ``WORKBENCH_DEBUG=1``).
The numbers that decide 0 against 1 and 3 are computed here independently (scipy's ZOH and numpy's
lifted matrices), so a wrong criterion would change the code and fail the test.
"""

from __future__ import annotations

import csv
import json
import zipfile

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as sig

from tests.unit.test_cli import SMALL
from workbench import cli
from workbench.cli import BUG_HINT, EXIT_FAILED, EXIT_INPUT, EXIT_INTERNAL, EXIT_NUMERICAL, EXIT_OK, exit_code, main
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    ChoiceError,
    DimensionError,
    InfeasibleError,
    NotDesignedError,
    ProblemError,
    SolverFailure,
)

T, N = 0.01, 100  # SMALL: 20 / (s^2 + 12 s + 20) sampled at 10 ms over 1 s


def markov() -> np.ndarray:
    """The Markov parameters h_0..h_N of SMALL's plant, from scipy's ZOH (independent of the workbench)."""
    num, den, _ = sig.cont2discrete(([20.0], [1.0, 12.0, 20.0]), T, method="zoh")
    _, (h,) = sig.dimpulse((num.ravel(), den, T), n=N + 1)
    return h.ravel()


def write(tmp_path, text: str, name: str = "p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture
def small(tmp_path):
    return write(tmp_path, SMALL, "small.toml")


#: A non-minimum-phase plant (zero at s = 300) whose exact lifted inverse over 5 s is numerically singular.
NMP = SMALL.replace("num = [20.0]", "num = [-1.0, 300.0]").replace("duration = 1.0", "duration = 5.0") \
    .replace('kind = "PType"\np = 5.0', 'kind = "ModelInverse"\nrho = 0.0')


# ---------------------------------------------------------------------------- 0 and 1
def test_expected_value_met_is_0_and_missed_is_1(capsys, tmp_path):
    """``[expected] P.induced_norm`` against ||I - p G||_2 of the lifted Toeplitz matrix (numpy): met -> 0,
    off by 0.01 -> 1 (never 2 or 3)."""
    h = markov()
    G = sla.toeplitz(h[1:N + 1], np.zeros(N))
    ref = float(np.linalg.norm(np.eye(N) - 5.0 * G, 2))
    for value, code in ((ref, EXIT_OK), (ref + 0.01, EXIT_FAILED)):
        text = SMALL.replace("[sources]", f'[expected]\n"P.induced_norm" = {{ value = {value!r}, tol = 1e-6,'
                             ' source = "numpy" }\n\n[sources]')
        rc, _, err = run(capsys, "check", write(tmp_path, text), "--no-run")
        assert rc == code, err
        assert ("expected value not met: P.induced_norm" in err) == (code == EXIT_FAILED)


def test_strict_fails_with_1_when_a_design_diverges(capsys, tmp_path):
    """p = 5000: spectral radius |1 - p h_1| = 3.8 > 1 (scipy's h_1), so ``--strict`` exits 1; without it 0."""
    path = write(tmp_path, SMALL.replace("p = 5.0", "p = 5000.0"))
    rc, out, _ = run(capsys, "check", path, "--json", "--no-run")
    assert rc == EXIT_OK
    row = next(r for r in json.loads(out)["rows"] if r["design"] == "P")
    np.testing.assert_allclose(row["spectral_radius"], abs(1 - 5000.0 * markov()[1]), rtol=1e-9)
    assert row["asymptotic"] == "fails"
    assert run(capsys, "check", path, "--no-run", "--strict")[0] == EXIT_FAILED
    ok = write(tmp_path, SMALL, "ok.toml")  # p = 5: |1 - 5 h_1| < 1 and NOILC converges: --strict is 0
    assert abs(1 - 5.0 * markov()[1]) < 1
    assert run(capsys, "check", ok, "--no-run", "--strict")[0] == EXIT_OK


def test_an_expected_key_naming_no_quantity_is_2(capsys, tmp_path):
    text = SMALL.replace("[sources]", '[expected]\n"P.nonsense" = { value = 1.0, tol = 0.1, source = "x" }\n\n[sources]')
    rc, _, err = run(capsys, "check", write(tmp_path, text), "--no-run")
    assert rc == EXIT_INPUT and "[expected] 'P.nonsense': no such design/field" in err and "induced_norm" in err, err


# ---------------------------------------------------------------------------- 3
def test_a_numerically_singular_inverse_is_3(capsys, tmp_path):
    """The exact inverse of a lifted model with a zero far outside the unit circle: SolverFailure -> 3. The
    lifted matrix is singular to working precision by numpy's own condition number."""
    path = write(tmp_path, NMP)
    rc, _, err = run(capsys, "check", path, "--no-run")
    assert rc == EXIT_NUMERICAL and "SolverFailure" in err and "use rho > 0" in err
    num, den, _ = sig.cont2discrete(([-1.0, 300.0], [1.0, 12.0, 20.0]), T, method="zoh")
    _, (h,) = sig.dimpulse((num.ravel(), den, T), n=501)
    assert np.linalg.cond(sla.toeplitz(h.ravel()[1:501], np.zeros(500))) > 1e15


def test_a_sweep_whose_every_point_fails_is_not_0(capsys, tmp_path):
    """Every point of the grid fails in the design (numerical): exit 3 and say so; one good point is enough
    for 0, with the failed point in the table."""
    path = write(tmp_path, NMP)
    out_dir = tmp_path / "sw"
    rc, _, err = run(capsys, "sweep", path, "--grid", "trial.duration=5,6", "--workers", "1", "--out", out_dir,
                     "--quiet")
    assert rc == EXIT_NUMERICAL and "every sweep point failed (2 points)" in err and "singular" in err
    rc, _, err = run(capsys, "sweep", path, "--grid", "design.P.rho=1e-3,0", "--trials", "2", "--workers", "1",
                     "--out", out_dir, "--quiet")  # rho > 0: the regularised inverse is well posed
    assert rc == EXIT_OK, err
    rows = json.loads((out_dir / "sweep.json").read_text())["rows"]
    good, bad = [r for r in rows if r["design.P.rho"] > 0], [r for r in rows if r["design.P.rho"] == 0]
    assert sorted(r["design"] for r in good) == ["NOILC", "P"]  # both designs of the good point
    assert all(r.get("point_error") is None and np.isfinite(r["final_sup_error"]) for r in good)
    assert len(bad) == 1 and "singular" in bad[0]["point_error"] and bad[0]["point_error_code"] == EXIT_NUMERICAL


# ---------------------------------------------------------------------------- 2: the refusals
@pytest.mark.parametrize("command", ["run", "sweep"])
@pytest.mark.parametrize("trials", ["0", "-3"])
def test_non_positive_trials_are_refused(capsys, small, command, trials):
    extra = ["--grid", "design.P.p=1,2", "--workers", "1"] if command == "sweep" else []
    rc, _, err = run(capsys, command, small, "--trials", trials, *extra)
    assert rc == EXIT_INPUT and f"--trials must be a positive integer; got {trials}" in err


def test_unknown_metric_is_refused_with_the_columns(capsys, small, tmp_path):
    rc, _, err = run(capsys, "sweep", small, "--grid", "design.P.p=1,2", "--grid", "design.NOILC.R=1e-6,1e-4",
                     "--metric", "final_sup_eror", "--trials", "2", "--workers", "1", "--out", tmp_path / "m")
    assert rc == EXIT_INPUT and "--metric 'final_sup_eror': not a numeric column" in err
    assert "final_sup_error" in err and "spectral_radius" in err
    assert not (tmp_path / "m" / "heatmap.png").exists()  # refused before writing


@pytest.mark.parametrize(("grid", "words"), [
    (["design.P.p=1,2", "design.P.p=3"], "--grid design.P.p: the field is given twice"),
    (["design.P.p=1,inf"], "--grid design.P.p: the values must be finite; got inf"),
    (["trial.n_trials=1e999"], "--grid trial.n_trials: the values must be finite"),
    (["design.P.p=nan"], "the values must be finite; got nan"),
    (["design.P.p=,"], "--grid design.P.p: no values"),
    (["design.P.p="], "--grid expects field=v1,v2,..."),
    (["design.P.p=1,x"], "--grid design.P.p: the values must be numbers"),
    (["trial.duration=-1,2"], r"[trial] duration: expected a positive number"),  # the first point fails fast
    (["design.Nope.p=1"], "no design named 'Nope'"),
    (["trial.nothing.x=1"], "no table 'nothing'"),
])
def test_bad_grids_are_refused(capsys, small, grid, words):
    argv = [a for g in grid for a in ("--grid", g)]
    rc, _, err = run(capsys, "sweep", small, *argv, "--workers", "1")
    assert rc == EXIT_INPUT and words in err, err


@pytest.mark.parametrize("address", ["", "   "])
def test_an_empty_scheduler_is_refused(capsys, small, address):
    rc, _, err = run(capsys, "sweep", small, "--grid", "design.P.p=1", "--scheduler", address)
    assert rc == EXIT_INPUT and "--scheduler: an empty address" in err


def test_unreadable_problem_files_are_2_naming_the_file(capsys, tmp_path):
    """OSError (reading /proc/self/mem fails with EIO even as root), bytes that are not UTF-8, nesting beyond
    the parser's stack: each a ProblemError naming the file, never an internal error."""
    mem = tmp_path / "mem.toml"
    mem.symlink_to("/proc/self/mem")
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe[problem]\n")
    deep = write(tmp_path, "x = " + "[" * 100_000 + "]" * 100_000 + "\n", "deep.toml")
    for path, words in ((mem, "cannot be read (OSError"), (binary, "not UTF-8 text"), (deep, "values nested too deeply")):
        rc, _, err = run(capsys, "check", path)
        assert rc == EXIT_INPUT and f"{path}: {words}" in err, err
    with pytest.raises(ProblemError, match="nested too deeply"):
        cli.load_problem(deep)


def test_malformed_problem_is_2(capsys, tmp_path):
    rc, _, err = run(capsys, "check", write(tmp_path, SMALL.replace("T = 0.01", "T = -0.01")))
    assert rc == EXIT_INPUT and "[sampling]" in err and "T" in err


# ---------------------------------------------------------------------------- 2: step's files and --out
def _signal_csv(path, name: str, values: np.ndarray) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([name])
        w.writerows([[repr(float(v))] for v in values])


@pytest.fixture
def recorded(tmp_path):
    """u_k = 0 and e_k = y_d = t (SMALL's reference) on the trial's grid, as CSV files."""
    u, e = tmp_path / "u.csv", tmp_path / "e.csv"
    _signal_csv(u, "u", np.zeros(N))
    _signal_csv(e, "e", T * np.arange(1, N + 1))
    return u, e


def step(capsys, small, u, e, out):
    return run(capsys, "step", small, "--design", "P", "--input", u, "--error", e, "--out", out, "--quiet")


def test_step_round_trip_is_0_and_equals_the_p_type_update(capsys, small, recorded, tmp_path):
    """u_(k+1) = u_k + p e_k for the one-lead P-type law (its own closed form), exit 0."""
    u, e = recorded
    rc, _, err = step(capsys, small, u, e, tmp_path / "next.csv")
    assert rc == EXIT_OK, err
    got = np.loadtxt(tmp_path / "next.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(got[:, 1], 5.0 * T * np.arange(1, N + 1), rtol=1e-12)


def test_unreadable_step_files_are_2(capsys, small, recorded, tmp_path):
    u, e = recorded
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"u\n\xff\xfe\x00\n")
    huge = tmp_path / "huge.csv"
    huge.write_text("u\n" + '"' + "1" * 200_000 + '"\n')  # beyond csv's field size limit
    torn = tmp_path / "torn.npz"
    np.savez(torn, u=np.zeros(N))
    torn.write_bytes(torn.read_bytes()[:60])  # a zip cut short
    assert not zipfile.is_zipfile(torn)
    text_npz = tmp_path / "text.npz"
    text_npz.write_text("u\n0\n")
    for path, words in ((binary, "not a readable CSV text file (UnicodeDecodeError"),
                        (huge, "not a readable CSV text file (Error: field larger than field limit"),
                        (torn, "not a readable NPZ file"), (text_npz, "not a readable NPZ file")):
        rc, _, err = step(capsys, small, path, e, tmp_path / "next.csv")
        assert rc == EXIT_INPUT and f"--input {path}: {words}" in err, err
    assert not (tmp_path / "next.csv").exists()
    for bad, dtype in ((np.zeros(N, dtype=complex), "complex128"), (np.array(["0"] * N), "<U1")):
        arr = tmp_path / f"{dtype[-3:]}.npz"
        np.savez(arr, u=bad)
        rc, _, err = step(capsys, small, arr, e, tmp_path / "next.csv")
        assert rc == EXIT_INPUT and f"--input {arr}: array 'u' must hold real numbers; got dtype {dtype}" in err, err


def test_bad_out_paths_are_2(capsys, small, recorded, tmp_path):
    u, e = recorded
    blocker = tmp_path / "a_file"
    blocker.write_text("in the way\n")
    rc, _, err = step(capsys, small, u, e, blocker / "next.csv")
    assert rc == EXIT_INPUT and f"--out {blocker}: cannot be made a folder (FileExistsError" in err, err
    rc, _, err = step(capsys, small, u, e, tmp_path)
    assert rc == EXIT_INPUT and f"--out {tmp_path}: is a folder" in err
    rc, _, err = run(capsys, "sweep", small, "--grid", "design.P.p=1", "--trials", "2", "--workers", "1",
                     "--out", blocker / "sw", "--quiet")
    assert rc == EXIT_INPUT and f"--out {blocker / 'sw'}: cannot be made a folder" in err
    rc, _, err = run(capsys, "report", small, "--out", blocker)
    assert rc == EXIT_INPUT and f"--out {blocker}: cannot be made a folder" in err, err
    assert blocker.read_text() == "in the way\n"


# ---------------------------------------------------------------------------- 4
@pytest.mark.parametrize(("exc", "code"), [
    (ProblemError("f.toml: [trial] duration"), EXIT_INPUT), (DimensionError("x"), EXIT_INPUT),
    (ChoiceError("x"), EXIT_INPUT), (ArgumentError("x"), EXIT_INPUT), (ArgumentTypeError("x"), EXIT_INPUT),
    (SolverFailure("x"), EXIT_NUMERICAL), (InfeasibleError("x"), EXIT_NUMERICAL),
    (NotDesignedError("x"), EXIT_NUMERICAL),
    (ValueError("x"), EXIT_INTERNAL), (TypeError("x"), EXIT_INTERNAL), (KeyError("x"), EXIT_INTERNAL),
    (IndexError("x"), EXIT_INTERNAL), (OSError("x"), EXIT_INTERNAL), (OverflowError("x"), EXIT_INTERNAL),
    (RecursionError("x"), EXIT_INTERNAL), (ZeroDivisionError("x"), EXIT_INTERNAL),
])
def test_exit_code_of_each_family(exc, code):
    assert exit_code(exc) == code


def _a_bug(args) -> int:
    """A command with a real bug: numpy refuses to reshape 6 numbers into 4 (a builtin ValueError)."""
    np.arange(6).reshape(2, 2)
    return EXIT_OK


def test_an_internal_error_is_4_with_one_line_and_the_hint(capsys, monkeypatch):
    monkeypatch.setitem(cli.COMMANDS, "list", _a_bug)
    monkeypatch.delenv(cli.DEBUG_ENV, raising=False)
    rc, _, err = run(capsys, "list")
    assert rc == EXIT_INTERNAL and rc != EXIT_FAILED
    assert err.count("\n") == 1 and BUG_HINT in err and "internal error ValueError: cannot reshape" in err
    assert "Traceback" not in err
    rc, _, err = run(capsys, "--debug", "list")
    assert rc == EXIT_INTERNAL and "Traceback (most recent call last)" in err and "_a_bug" in err and BUG_HINT in err
    monkeypatch.setenv(cli.DEBUG_ENV, "1")
    rc, _, err = run(capsys, "list")
    assert rc == EXIT_INTERNAL and "Traceback (most recent call last)" in err


def test_the_contract_is_documented():
    text = cli.parser().format_help()
    for words in ("0 done", "2 bad input", "3 numerical failure", "4 internal error", "--debug"):
        assert words in text
    assert "* 4 - an internal error" in cli.__doc__
