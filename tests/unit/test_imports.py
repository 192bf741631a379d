"""``import workbench`` is light, and every public name is where ``__all__`` says.

The heavy libraries (casadi, cvxpy, matplotlib, scipy.signal, python-control) load on first use: each
probe runs in a fresh interpreter and reads ``sys.modules`` after the import. A positive control shows
that the probe sees them when a module that needs them is imported.
"""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys
import types

import pytest

import workbench

HEAVY = ("casadi", "cvxpy", "matplotlib", "scipy.signal", "control", "numba", "piqp")

def loaded_after(statement: str) -> list[str]:
    """The heavy libraries in ``sys.modules`` of a fresh interpreter after ``statement``."""
    code = f"import json, sys\n{statement}\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


@pytest.mark.parametrize("statement", [
    "import workbench",
    "import workbench.operators",
    "import workbench.simulation",
    "from workbench import Plant, lift",
    "from workbench import Plant, lift, LearningFilter, LiftedSystem, PType",
    "import workbench; workbench.__version__; dir(workbench)",
    # filtering a trial needs no scipy.signal (workbench.filters.recursive_filter), nor numba on a short one
    "import numpy as np\nfrom workbench import LearningFilter\n"
    "LearningFilter.from_tf([1.0], [1.0, -0.5], dt=0.1).apply(np.ones((4, 1)))",
])
def test_light_imports_leave_the_heavy_libraries_out(statement):
    assert loaded_after(statement) == []


@pytest.mark.parametrize(("statement", "heavy"), [
    ("from workbench.simulation import TwoLinkArm", "casadi"),
    ("from workbench.filters import q_filter\nq_filter({'order': 2, 'cutoff': 5.0}, 0.01)", "scipy.signal"),
    ("from workbench import Plant; Plant.from_tf([1.0], [1.0, 1.0]).to_control()", "control"),
])
def test_probe_sees_a_heavy_library_once_it_is_used(statement, heavy):
    """The positive control: the probe is not blind (the library loads at first use, not never)."""
    assert heavy in loaded_after(statement)


def test_every_exported_name_resolves():
    """``workbench.__all__`` resolves to the objects of the defining modules; ``dir`` lists the names."""
    listed = dir(workbench)
    for name in workbench.__all__:
        assert name in listed, name
        assert getattr(workbench, name) is not None
    assert workbench.Plant is importlib.import_module("workbench.plants").Plant
    assert workbench.NormOptimal is importlib.import_module("workbench.operators.norm_optimal").NormOptimal
    assert workbench.History is importlib.import_module("workbench.simulation.trials").History
    assert isinstance(workbench.stability, types.ModuleType) and workbench.stability.__name__ == "workbench.stability"
    for sub in ("operators", "simulation"):
        mod = importlib.import_module(f"workbench.{sub}")
        for name in mod.__all__:
            assert name in dir(mod) and getattr(mod, name) is not None, f"workbench.{sub}.{name}"


def test_unknown_names_raise_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        _ = workbench.no_such_name
    assert not hasattr(workbench.operators, "no_such_name")


def test_star_import_defines_every_exported_name():
    code = ("import json\nfrom workbench import *\nimport workbench\n"
            "print(json.dumps([n for n in workbench.__all__ if n not in globals()]))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout) == []


def _public_modules() -> list[str]:
    """Every module of the package without a leading underscore in its dotted name (``__main__``
    excluded: importing it runs the command line)."""
    names = ["workbench"]
    for info in pkgutil.walk_packages(workbench.__path__, "workbench."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("module", _public_modules())
def test_public_module_has_all_and_it_resolves(module):
    mod = importlib.import_module(module)
    assert isinstance(getattr(mod, "__all__", None), list | tuple), f"{module} has no __all__"
    assert len(set(mod.__all__)) == len(mod.__all__), f"{module}.__all__ lists a name twice"
    for name in mod.__all__:
        assert not name.startswith("_"), f"{module}.__all__ lists the private {name}"
        assert hasattr(mod, name), f"{module}.__all__ lists {name}, which it does not define"


def test_check_of_an_everyday_problem_loads_only_what_it_needs():
    """``workbench check example_servo`` (issue 14: under 2 s) runs on numpy, scipy.linalg, slycot, PIQP and clarabel:
    no numba (trials of 1000 samples, below COLD_MIN_SAMPLES), no cvxpy (the SOCP filter on clarabel directly), no
    python-control (the exact criterion on slycot), no scipy.signal (filters by recursive_filter). Timing belongs to
    benchmarks/criteria.py; this guards the imports that made it slow."""
    statement = ("import contextlib, io\nfrom workbench.cli import main\n"
                 "with contextlib.redirect_stdout(io.StringIO()):\n    rc = main(['check', 'example_servo'])\n"
                 "assert rc == 0, rc")
    # casadi (a few tens of ms) comes with the registry: gauss_newton's module imports workbench.nonlinear
    assert set(loaded_after(statement)) <= {"piqp", "casadi"}
