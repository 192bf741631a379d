"""The wheel, built and run outside the clone: the problem files ship with it, the command line works.

Two variants run the same checks:

* fast (the default run): the wheel is built once (``pip wheel --no-deps --no-build-isolation``, from a
  copy of the sources, so a stale ``build/`` of the clone cannot leak in), unpacked, and run as
  ``python -m workbench`` with ``PYTHONPATH=<unpacked wheel>`` from a temporary directory, on this
  environment's dependencies. ``workbench.__file__`` must lie in the unpacked wheel, so the clone is
  not what runs.
* full (``slow``): a fresh virtual environment, the wheel installed with its dependencies from the
  package index, the console script ``workbench`` run from a temporary directory.

The references are independent of the code: the problem files of the clone (the wheel must carry
them byte for byte), the version in ``workbench/_version.py`` (the wheel's metadata, ``--version``),
the closed form of the first trial's error and Amann et al.'s monotone error of norm-optimal ILC
(``run``), and Suzuki et al.'s verdicts (``check``).
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
#: What a build needs from the clone (the sdist's content).
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "workbench", "problems")
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
#: The version, read from its single source without importing the package.
VERSION = ast.literal_eval(
    next(n.value for n in ast.parse((ROOT / "workbench" / "_version.py").read_text()).body
         if isinstance(n, ast.Assign) and n.targets[0].id == "__version__")  # type: ignore[attr-defined]
)
TIMEOUT = 600


def build_wheel(workdir: Path, python: str, *, isolation: bool) -> Path:
    """Copy the sources into ``workdir/src`` and build the wheel there; returns the wheel's path."""
    src = workdir / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "_problems", "*.egg-info")
    src.mkdir(parents=True)
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=ignore)
        else:
            shutil.copy2(ROOT / name, src / name)
    cmd = [python, "-m", "pip", "wheel", ".", "--no-deps", "-w", str(workdir / "dist"), "-q"]
    if not isolation:
        cmd.append("--no-build-isolation")
    res = subprocess.run(cmd, cwd=src, capture_output=True, text=True, timeout=TIMEOUT)
    assert res.returncode == 0, f"pip wheel failed:\n{res.stdout}\n{res.stderr}"
    (wheel,) = (workdir / "dist").glob("ilc_workbench-*.whl")
    return wheel


@dataclass(frozen=True)
class Workbench:
    """How to run a built workbench: a command prefix, an environment and a working directory."""

    command: tuple[str, ...]
    python: str
    env: dict[str, str]
    cwd: Path

    def __call__(self, *args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*self.command, *args], cwd=self.cwd, env=self.env, capture_output=True, text=True,
                              timeout=TIMEOUT)

    def python_json(self, code: str):
        res = subprocess.run([self.python, "-c", code], cwd=self.cwd, env=self.env, capture_output=True, text=True,
                             timeout=TIMEOUT)
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without anything that would put the clone on ``sys.path``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    env.update(MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1", **extra)
    return env


WHERE = ("import importlib.util, json, workbench, workbench.problems as p; "
         "print(json.dumps({'file': workbench.__file__, 'problems': str(p.PROBLEMS_DIR), "
         "'reports_importable': importlib.util.find_spec('reports') is not None}))")


# ---------------------------------------------------------------------------- the checks, shared
def check_runs_from(wb: Workbench, root: Path) -> None:
    """The package that runs, and its problem files, are the installed ones under ``root``."""
    where = wb.python_json(WHERE)
    assert Path(where["file"]).resolve().is_relative_to(root.resolve()), where
    assert Path(where["problems"]).resolve() == (Path(where["file"]).parent / "_problems").resolve(), where
    assert not where["reports_importable"], "the clone's reports/ is importable: the test would not be outside it"


def check_version(wb: Workbench) -> None:
    res = wb("--version")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f"workbench {VERSION}"


def check_list(wb: Workbench) -> None:
    res = wb("list")
    assert res.returncode == 0, res.stderr
    listed = {line.split()[0] for line in res.stdout.splitlines() if line.strip()}
    assert {p.stem for p in PROBLEMS} <= listed, res.stdout
    assert "INVALID" not in res.stdout, res.stdout


def check_suzuki_joint(wb: Workbench) -> None:
    """Suzuki et al., section 3 and Table 3: at T = 2 ms the sampled zero b1 = -2.05 lies outside the
    unit circle and the position law (eq. (21)) fails the criterion; it meets it at 12 and 30 ms, and
    the position + velocity design (eq. (28)) meets it at every period."""
    res = wb("check", "suzuki_joint", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["expected_failures"] == []
    verdict = {(r["design"], r["T"]): r["converges"] for r in out["rows"]}
    assert verdict == {
        ("position, eq. (21)", 0.002): False, ("position, eq. (21)", 0.012): True, ("position, eq. (21)", 0.03): True,
        ("position + velocity, eq. (28)", 0.002): True, ("position + velocity, eq. (28)", 0.012): True,
        ("position + velocity, eq. (28)", 0.03): True,
    }


def check_example_servo(wb: Workbench) -> None:
    """The first trial (u = 0, x0 = 0) has error y_d: sup over [0, 2] of 0.5 t - 0.25 t^2 is 0.25 (t = 1);
    norm-optimal ILC decreases ||e||_2 monotonically (Amann, Owens and Rogers 1996)."""
    res = wb("run", "example_servo", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    runs = {(r["design"], r["T"]): r for r in out["runs"]}
    assert {d for d, _ in runs} >= {"P-type", "PD-type", "NOILC"}
    for r in runs.values():
        np.testing.assert_allclose(r["sup_error"][0], 0.25, rtol=1e-12)
    for (design, _), r in runs.items():
        if design == "NOILC":
            assert r["diverged_at"] is None
            assert np.all(np.diff(r["l2_error"]) <= 1e-12 * r["l2_error"][0]), r["l2_error"]
            assert r["l2_error"][-1] < 1e-2 * r["l2_error"][0]


def check_report(wb: Workbench, out: Path, installed: Path) -> None:
    """The Kim-Bien report is written where asked, and nothing into the installation."""
    before = sorted(p.relative_to(installed) for p in installed.rglob("*"))
    res = wb("report", "kim_bien", "--out", str(out))
    assert res.returncode == 0, res.stderr
    for name in ("report.md", "index.html", "numbers.json"):
        assert (out / "kim_bien" / name).is_file(), name
    numbers = json.loads((out / "kim_bien" / "numbers.json").read_text())
    assert numbers["versions"]["workbench"] == VERSION
    assert (out / "index.html").is_file()
    assert sorted(p.relative_to(installed) for p in installed.rglob("*")) == before


# ---------------------------------------------------------------------------- fast: the unpacked wheel
@pytest.fixture(scope="session")
def wheel(tmp_path_factory) -> Path:
    return build_wheel(tmp_path_factory.mktemp("wheel"), sys.executable, isolation=False)


@pytest.fixture(scope="session")
def unpacked(wheel, tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("unpacked")
    with zipfile.ZipFile(wheel) as z:
        z.extractall(target)
    return target


@pytest.fixture(scope="session")
def fast(unpacked, tmp_path_factory) -> Workbench:
    return Workbench((sys.executable, "-m", "workbench"), sys.executable, clean_env(PYTHONPATH=str(unpacked)),
                     tmp_path_factory.mktemp("cwd"))


def test_wheel_carries_the_problem_files_and_py_typed(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        for p in [*PROBLEMS, ROOT / "problems" / "README.md", ROOT / "problems" / "schema.json"]:
            assert z.read(f"workbench/_problems/{p.name}") == p.read_bytes(), p.name
        data = sorted([*(ROOT / "problems" / "data").glob("*.csv"), *(ROOT / "problems" / "data").glob("*.npz")])
        assert data  # the [measured] files of measured_servo.toml
        for p in data:
            assert z.read(f"workbench/_problems/data/{p.name}") == p.read_bytes(), p.name
        assert "workbench/py.typed" in names
        (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        fields = dict(line.split(": ", 1) for line in z.read(meta).decode().splitlines() if ": " in line)
        assert fields["Name"] == "ilc-workbench" and fields["Version"] == VERSION
        (entry,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
        assert "workbench = workbench.cli:main" in z.read(entry).decode()
    assert not any(n.startswith(("tests/", "reports/", "problems/", "benchmarks/")) for n in names)


def test_unpacked_wheel_is_what_runs(fast, unpacked):
    check_runs_from(fast, unpacked)


def test_unpacked_wheel_version(fast):
    check_version(fast)


def test_unpacked_wheel_list(fast):
    check_list(fast)


def test_unpacked_wheel_check_suzuki_joint(fast):
    check_suzuki_joint(fast)


def test_unpacked_wheel_run_example_servo(fast):
    check_example_servo(fast)


def test_unpacked_wheel_report_kim_bien(fast, unpacked, tmp_path):
    check_report(fast, tmp_path / "out", unpacked)


# ---------------------------------------------------------------------------- full: a fresh venv
@pytest.mark.slow
def test_wheel_in_a_fresh_venv(tmp_path):
    """Build with build isolation, install with the dependencies from the package index into a new
    virtual environment, and run the console script from a temporary directory."""
    whl = build_wheel(tmp_path / "build", sys.executable, isolation=True)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=TIMEOUT)
    py = venv / "bin" / "python"
    res = subprocess.run([str(py), "-m", "pip", "install", "-q", str(whl)], capture_output=True, text=True,
                         timeout=3 * TIMEOUT)
    assert res.returncode == 0, res.stderr
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    wb = Workbench((str(venv / "bin" / "workbench"),), str(py), clean_env(), cwd)
    site = Path(wb.python_json("import json, sysconfig; print(json.dumps(sysconfig.get_paths()['purelib']))"))
    check_runs_from(wb, site)
    check_version(wb)
    check_list(wb)
    check_suzuki_joint(wb)
    check_example_servo(wb)
    check_report(wb, tmp_path / "out", site / "workbench")
