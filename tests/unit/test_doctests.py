"""The docstring examples of the workbench run as doctests in the default test suite (issue 16).

Every module of the package is searched with :class:`doctest.DocTestFinder` and its examples are run
with :class:`doctest.DocTestRunner` (``ELLIPSIS | NORMALIZE_WHITESPACE``), one test per module, so that
``make test`` (``pytest -m "not slow"``) runs them without ``--doctest-modules``. A second test pins the
public names that must keep an example: deleting one makes it fail.
"""

from __future__ import annotations

import doctest
import importlib
import io
import pkgutil

import numpy as np
import pytest

import workbench

OPTIONS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

# modules that are entry points, not libraries: importing them runs a program
SKIP = {"workbench.__main__"}


def _module_names() -> list[str]:
    names = [workbench.__name__]
    for info in pkgutil.walk_packages(workbench.__path__, prefix=workbench.__name__ + "."):
        if info.name not in SKIP:
            names.append(info.name)
    return sorted(names)


MODULES = _module_names()


def _tests_of(module_name: str) -> list[doctest.DocTest]:
    module = importlib.import_module(module_name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    return [t for t in finder.find(module, module_name) if t.examples]


@pytest.mark.parametrize("module_name", MODULES)
def test_docstring_examples_run(module_name: str) -> None:
    tests = _tests_of(module_name)
    if not tests:
        return  # nothing to run (test_key_names_have_examples pins the names that must have one)
    out = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=OPTIONS, verbose=False)
    state = np.get_printoptions()
    try:
        for test in tests:
            runner.run(test, out=out.write)
    finally:
        np.set_printoptions(**state)  # an example may change numpy's print options
    result = runner.summarize(verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {module_name}:\n{out.getvalue()}"


# The key public names of the API, each of which must carry at least one runnable example
# (the qualified name as doctest reports it: module.object or module.Class.method).
REQUIRED = [
    "workbench.plants.Plant",
    "workbench.plants.Plant.from_tf",
    "workbench.plants.Plant.discretize",
    "workbench.plants.Plant.zeros",
    "workbench.plants.Plant.relative_degree",
    "workbench.lifted.lift",
    "workbench.lifted.LiftedSystem",
    "workbench.filters.LearningFilter",
    "workbench.filters.LearningFilter.from_fir",
    "workbench.operators.arimoto.PType",
    "workbench.operators.arimoto.PDType",
    "workbench.operators.higher_order.KimBien",
    "workbench.operators.norm_optimal.NormOptimal",
    "workbench.operators.inverse.ModelInverse",
    "workbench.operators.optimal_filter.OptimalFilter",
    "workbench.stability.learning_criterion",
    "workbench.stability.lifted_criteria",
    "workbench.stability.q_floor",
    "workbench.verdict",
    "workbench.verdict.classify",
    "workbench.simulation.trials.run_trials",
    "workbench.simulation.trials.History",
    "workbench.frf.MeasuredFRF",
    "workbench.frf.load_frf",
    "workbench.robust.robust_criterion",
    "workbench.operators.basis.BasisFunctionILC",
    "workbench.operators.point_to_point.PointToPoint",
    "workbench.inversion.stable_inverse",
    "workbench.problems.load_problem",
]


def test_key_names_have_examples() -> None:
    documented = {t.name for m in MODULES for t in _tests_of(m)}
    missing = [n for n in REQUIRED if n not in documented]
    assert not missing, f"public names without a docstring example: {missing}"


def test_runner_reports_a_wrong_example() -> None:
    """The harness itself can fail: an example whose shown output is not the computed one is counted."""
    wrong = doctest.DocTestParser().get_doctest(">>> import workbench as wb\n>>> wb.verdict.classify(0.5)\n'fails'\n",
                                                {}, "wrong", "wrong.py", 0)
    runner = doctest.DocTestRunner(optionflags=OPTIONS)
    runner.run(wrong, out=lambda text: None)
    assert runner.summarize(verbose=False).failed == 1
