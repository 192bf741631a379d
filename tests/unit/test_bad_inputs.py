"""Issue 13, section 6: a table of bad inputs across the API, the command line and problem files.

Each row is ``(what, input, expected error class, message fragment, exit code)``: an API row is a
callable that must raise the class with the fragment in its message; a CLI row is an argv for
``workbench.cli.main`` (``{small}`` is a valid small problem file, ``{bad}`` the row's problem text)
that must exit with the code and print the fragment on stderr; a problem-file row is TOML text that
``load_problem`` must refuse with ``ProblemError`` naming the table and field. No row is expected to
fail: each one is the behaviour the workbench has.
"""

from __future__ import annotations

import re
import subprocess
import sys
import warnings

import numpy as np
import pytest

import workbench as wb
from tests.unit.test_problems_schema import GOOD
from workbench import exceptions as X
from workbench import polynomials, sweeps
from workbench.cli import EXIT_FAILED, EXIT_INPUT, main
from workbench.problems import load_problem


# ---------------------------------------------------------------------------- API fixtures (small, cheap)
def _plant():
    return wb.Plant.from_ss([[0, 1], [-2, -3]], [[0], [1]], [[1, 0]]).discretize(0.1)


def _trial(N=20):
    return wb.lift(_plant(), N)


def _H():
    return wb.LearningFilter.from_tf([1.0, 0.0], [1.0], dt=0.1)


def _run(op, n=3, **kw):
    t = _trial()
    return wb.run_trials(t, op.design(t), reference=lambda s: s, n_trials=n, **kw)


def _norm_opt(**kw):
    t = _trial()
    op = wb.NormOptimal(**kw).design(t, np.ones((20, 1)))
    e = np.ones((20, 1))
    return op.update(np.zeros((20, 1)), e)


def _cvxpy_quiet(call, *args, **kw):
    """``call`` without cvxpy's own "Solution may be inaccurate" UserWarning (the workbench's error is the row)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
        return call(*args, **kw)


def _diverge():
    with warnings.catch_warnings():
        warnings.simplefilter("error", wb.LearningDivergenceWarning)
        return _run(wb.PType(1e6), n=30)


def _bounded(expr: str, timeout: float = 8.0):
    """Evaluate ``expr`` in a child interpreter (``wb`` and ``X`` imported) and re-raise its error class and
    message here; a call that does not return within ``timeout`` seconds raises ``TimeoutError``."""
    code = ("import sys, workbench as wb\nfrom workbench import exceptions as X\n"
            f"try:\n    {expr}\nexcept Exception as exc:\n"
            "    print(type(exc).__name__); print(exc); sys.exit(0)\nprint('returned')")
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout).stdout
    except subprocess.TimeoutExpired as exc:
        raise TimeoutError(f"{expr} did not return within {timeout} s") from exc
    name, _, message = out.partition("\n")
    raise getattr(X, name, RuntimeError)(message.strip() or out)


def _http_scheduler():
    """A sweep pointed at a plain HTTP server (not a Dask scheduler): it must fail within a bounded time."""
    import http.server
    import socketserver
    import threading

    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args):  # no request log on stderr
            pass

    with socketserver.TCPServer(("127.0.0.1", 0), Quiet) as server:
        threading.Thread(target=server.serve_forever, daemon=True).start()
        try:
            return sweeps.sweep(abs, [1, 2], scheduler=f"tcp://127.0.0.1:{server.server_address[1]}")
        finally:
            server.shutdown()


A1 = [[0.5]]
API = [
    # ---- plants: shapes, NaN/inf, improper, periods
    ("from_ss A not square", lambda: wb.Plant.from_ss([[1, 2]], [[1]], [[1]]), X.DimensionError, "A"),
    ("from_ss B rows", lambda: wb.Plant.from_ss(A1, [[1], [1]], [[1]]), X.DimensionError, "B"),
    ("from_ss C columns", lambda: wb.Plant.from_ss(A1, [[1]], [[1, 1]]), X.DimensionError, "C"),
    ("from_ss D shape", lambda: wb.Plant.from_ss(A1, [[1]], [[1]], [[1, 2]]), X.DimensionError, "D"),
    ("from_ss A NaN", lambda: wb.Plant.from_ss([[np.nan]], [[1]], [[1]]), X.NonFiniteError, "A"),
    ("from_ss B inf", lambda: wb.Plant.from_ss(A1, [[np.inf]], [[1]]), X.NonFiniteError, "B"),
    ("from_ss C NaN", lambda: wb.Plant.from_ss(A1, [[1]], [[np.nan]]), X.NonFiniteError, "C"),
    ("from_ss dt zero", lambda: wb.Plant.from_ss(A1, [[1]], [[1]], dt=0.0), X.OutOfRangeError, "dt"),
    ("from_ss dt negative", lambda: wb.Plant.from_ss(A1, [[1]], [[1]], dt=-1.0), X.OutOfRangeError, "dt"),
    ("from_ss dt NaN", lambda: wb.Plant.from_ss(A1, [[1]], [[1]], dt=np.nan), X.ArgumentError, "dt"),
    ("from_ss dt inf", lambda: wb.Plant.from_ss(A1, [[1]], [[1]], dt=np.inf), X.ArgumentError, "dt"),
    ("from_ss dt=True", lambda: wb.Plant.from_ss(A1, [[1]], [[1]], dt=True), (X.ArgumentTypeError, X.ArgumentError),
     "True"),  # a type error today; NUMBERS (section 5) may give it its own argument error
    ("from_ss A string", lambda: wb.Plant.from_ss("abc", [[1]], [[1]]), X.ArgumentError, "A"),
    ("from_tf improper", lambda: wb.Plant.from_tf([1, 0, 0], [1, 1]), X.ImproperError, "proper"),
    ("from_tf zero den", lambda: wb.Plant.from_tf([1], [0.0]), X.ArgumentError, "den"),
    ("from_tf empty den", lambda: wb.Plant.from_tf([1], []), X.ArgumentError, "den"),
    ("from_tf empty num", lambda: wb.Plant.from_tf([], [1, 1]), X.ArgumentError, "num"),
    ("from_tf NaN num", lambda: wb.Plant.from_tf([np.nan], [1, 1]), X.NonFiniteError, "num"),
    ("from_tf inf den", lambda: wb.Plant.from_tf([1], [1, np.inf]), X.NonFiniteError, "den"),
    ("from_tf complex", lambda: wb.Plant.from_tf([1j], [1, 1]), X.ArgumentError, "num"),
    ("from_tf dt negative", lambda: wb.Plant.from_tf([1], [1, 0.5], dt=-0.1), X.OutOfRangeError, "dt"),
    ("discretize T zero", lambda: wb.Plant.from_tf([1], [1, 1]).discretize(0.0), X.OutOfRangeError, "T"),
    ("discretize T negative", lambda: wb.Plant.from_tf([1], [1, 1]).discretize(-0.1), X.OutOfRangeError, "T"),
    ("discretize T NaN", lambda: wb.Plant.from_tf([1], [1, 1]).discretize(np.nan), X.ArgumentError, "T"),
    ("discretize method", lambda: wb.Plant.from_tf([1], [1, 1]).discretize(0.1, method="magic"),
     X.ChoiceError, "magic"),
    ("discretize twice", lambda: _plant().discretize(0.1), X.TimeDomainError, "discrete"),
    ("discretize T=1e-300", lambda: wb.Plant.from_tf([1], [1, 1]).discretize(1e-300), X.ArgumentError,
     "period is too small"),
    # ---- lifting
    ("lift N zero", lambda: wb.lift(_plant(), 0), X.OutOfRangeError, "N"),
    ("lift N negative", lambda: wb.lift(_plant(), -5), X.OutOfRangeError, "N"),
    ("lift N float", lambda: wb.lift(_plant(), 2.5), X.ArgumentTypeError, "N must be a positive integer"),
    ("lift continuous", lambda: wb.lift(wb.Plant.from_tf([1], [1, 1]), 10), X.TimeDomainError, "continuous"),
    ("lift x0 shape", lambda: wb.lift(_plant(), 10, x0=[1, 2, 3]), X.DimensionError, "x0"),
    ("lift x0 NaN", lambda: wb.lift(_plant(), 10, x0=[np.nan, 0]), X.NonFiniteError, "x0"),
    ("lift not a plant", lambda: wb.lift("plant", 10), X.ArgumentTypeError, "plant"),
    ("lift zero relative degree", lambda: wb.lift(wb.Plant.from_ss(A1, [[0]], [[0]], dt=0.1), 10),
     X.DimensionError, "zero transfer function"),
    # ---- learning laws
    ("PType gain NaN", lambda: wb.PType(np.nan), X.NonFiniteError, "gain"),
    ("PType gain inf", lambda: wb.PType(np.inf), X.NonFiniteError, "gain"),
    ("PType gain string", lambda: wb.PType("big"), X.ArgumentError, "gain"),
    ("PType gain shape", lambda: wb.PType(np.ones((2, 2))).design(_trial()), X.DimensionError, "p must have shape (1, 1)"),
    ("PDType d NaN", lambda: wb.PDType(1.0, np.nan), X.NonFiniteError, "d"),
    ("KimBien time", lambda: wb.KimBien(0.5, time="sometimes"), X.ChoiceError, "sometimes"),
    ("KimBien gamma NaN", lambda: wb.KimBien(np.nan), X.NonFiniteError, "gamma"),
    ("update before design", lambda: wb.PType(1.0).update(np.zeros((20, 1)), np.zeros((20, 1))),
     X.NotDesignedError, "design"),
    ("update u shape", lambda: wb.PType(1.0).design(_trial()).update(np.zeros((7, 1)), np.zeros((20, 1))),
     X.DimensionError, "u"),
    ("update e shape", lambda: wb.PType(1.0).design(_trial()).update(np.zeros((20, 1)), np.zeros((3, 1))),
     X.DimensionError, "e"),
    ("update e NaN", lambda: wb.PType(1.0).design(_trial()).update(np.zeros((20, 1)), np.full((20, 1), np.nan)),
     X.NonFiniteError, "e"),
    ("design not lifted", lambda: wb.PType(1.0).design("trial"), X.ArgumentTypeError, "LiftedSystem"),
    ("Gradient step negative", lambda: wb.Gradient(step=-1.0), X.OutOfRangeError, "step"),
    ("Gradient step NaN", lambda: wb.Gradient(step=np.nan), X.ArgumentError, "step"),
    ("NormOptimal R negative", lambda: wb.NormOptimal(R=-1.0), X.ArgumentError, "R"),
    ("NormOptimal Q NaN", lambda: wb.NormOptimal(Q=np.nan), X.NonFiniteError, "Q"),
    ("NormOptimal formulation", lambda: wb.NormOptimal(formulation="fast"), X.ChoiceError, "fast"),
    ("NormOptimal bounds reversed", lambda: _norm_opt(bounds=(1.0, -1.0)), X.InfeasibleError, "lower 1 > upper -1"),
    ("InputBounds reversed", lambda: _norm_opt(bounds=wb.InputBounds(1.0, -1.0)), X.InfeasibleError,
     "lower 1 > upper -1"),
    ("InputBounds NaN", lambda: _norm_opt(bounds=wb.InputBounds(np.nan, 1.0)), X.NonFiniteError, "bounds.lower"),
    ("NormOptimal unknown solver", lambda: _norm_opt(solver="NOPE", bounds=(-1, 1)), X.SolverFailure, "NOPE"),
    ("NormOptimal infeasible output bounds", lambda: _norm_opt(bounds=(-1e-3, 1e-3), output_bounds=(0.5, 1.0)),
     X.InfeasibleError, "infeasible"),
    ("NormOptimal contradictory rate", lambda: _norm_opt(bounds=(0.5, 1.0), rate_bounds=(0.1, 0.2)),
     X.InfeasibleError, "infeasible"),
    ("NormOptimal max_iter 1", lambda: _cvxpy_quiet(_norm_opt, bounds=(-1, 1), solver_options={"max_iter": 1}),
     X.SolverFailure, "max_iter"),
    ("ModelInverse rho negative", lambda: wb.ModelInverse(rho=-1.0), X.OutOfRangeError, "rho"),
    ("ModelInverse gain NaN", lambda: wb.ModelInverse(gain=np.nan), X.ArgumentError, "gain"),
    ("OptimalFilter n_causal negative", lambda: wb.OptimalFilter(n_causal=-1, n_noncausal=1), X.OutOfRangeError,
     "n_causal"),
    ("OptimalFilter max_iter 1", lambda: _cvxpy_quiet(wb.OptimalFilter(n_causal=5, n_noncausal=1,
                                                                       solver_options={"max_iter": 1}).design,
                                                      _trial()),
     X.SolverFailure, "max_iter"),
    # ---- trials
    ("run_trials n_trials zero", lambda: _run(wb.PType(1.0), n=0), X.OutOfRangeError, "n_trials"),
    ("run_trials n_trials negative", lambda: _run(wb.PType(1.0), n=-2), X.OutOfRangeError, "n_trials"),
    ("run_trials reference shape", lambda: wb.run_trials(_trial(), wb.PType(1.0).design(_trial()),
                                                         reference=np.ones(7)), X.DimensionError, "reference"),
    ("run_trials reference NaN", lambda: wb.run_trials(_trial(), wb.PType(1.0).design(_trial()),
                                                       reference=np.full(20, np.nan)), X.NonFiniteError,
     "reference"),
    ("run_trials u0 shape", lambda: _run(wb.PType(1.0), u0=np.ones((3, 1))), X.DimensionError, "u0"),
    ("run_trials threshold NaN", lambda: _run(wb.PType(1.0), divergence_threshold=np.nan), X.ArgumentError,
     "divergence_threshold"),
    ("run_trials threshold negative", lambda: _run(wb.PType(1.0), divergence_threshold=-1.0), X.ArgumentError,
     "divergence_threshold"),
    ("run_trials diverging learning", _diverge, wb.LearningDivergenceWarning, "diverged"),
    ("run_trials operator type", lambda: wb.run_trials(_trial(), "PType"), X.ArgumentTypeError, "operator"),
    # ---- stability
    ("criterion continuous plant", lambda: wb.learning_criterion(wb.Plant.from_tf([1], [1, 1]), _H()),
     X.TimeDomainError, "continuous"),
    ("criterion method", lambda: wb.learning_criterion(_plant(), _H(), method="guess"), X.ChoiceError, "guess"),
    ("criterion n_grid zero", lambda: wb.learning_criterion(_plant(), _H(), method="grid", n_grid=0),
     X.OutOfRangeError, "n_grid"),
    ("criterion dt mismatch", lambda: wb.learning_criterion(_plant(), wb.LearningFilter.from_tf([1], [1], dt=0.2)),
     X.TimeDomainError, "dt"),
    ("criterion unstable plant", lambda: wb.learning_criterion(wb.Plant.from_tf([1], [1, -2], dt=0.1), _H()),
     X.UnstableSystemError, "unstable"),
    ("LearningFilter dt zero", lambda: wb.LearningFilter.from_tf([1], [1], dt=0.0), X.OutOfRangeError, "dt"),
    ("LearningFilter NaN", lambda: wb.LearningFilter.from_tf([np.nan], [1], dt=0.1), X.NonFiniteError, "num"),
    ("lifted_criteria shapes", lambda: wb.lifted_criteria(np.eye(3), np.eye(4)), X.DimensionError, "L0"),
    pytest.param("lifted_criteria NaN", lambda: wb.lifted_criteria(np.full((2, 2), np.nan), np.eye(2)),
                 X.NonFiniteError, "G"),
    # today this loops for ever (a negative horizon makes the bracket search diverge): run in a child with a timeout
    pytest.param("kim_bien_conditions horizon", lambda: _bounded(
        "wb.kim_bien_conditions(wb.Plant.from_tf([1], [1, 1]), 0.5, 0, 0, 0, horizon=-1.0)"), X.OutOfRangeError,
        "horizon"),
    # ---- polynomials
    ("coprimeness common zero", lambda: polynomials.bezout([1, -0.5], [1, -0.5, 0], [1, 0, 0]),
     X.CoprimenessError, "0.5"),
    ("bezout both zero", lambda: polynomials.bezout([0.0], [0.0], [1.0]), X.ArgumentError, "g1"),
    ("coprimeness NaN", lambda: polynomials.coprimeness([np.nan, 1], [1, 2]), X.NonFiniteError, "g1"),
    ("coprimeness tol negative", lambda: polynomials.coprimeness([1, 1], [1, 2], tol=-1.0), X.ArgumentError,
     "tol must be a finite non-negative number"),
    ("sylvester matrix input", lambda: polynomials.sylvester(np.eye(2), [1, 2]), X.DimensionError, "g1"),
    ("poly_from_roots lone complex", lambda: polynomials.poly_from_roots([1 + 1j]), X.ConjugatePairError, "conjugate"),
    # ---- loops
    ("PID kp NaN", lambda: wb.PID(np.nan), X.NonFiniteError, "kp"),
    ("PID tf negative", lambda: wb.PID(1.0, kd=1.0, tf=-1.0), X.OutOfRangeError, "tf"),
    ("ClosedLoop learn_at", lambda: wb.ClosedLoop(wb.Plant.from_tf([1], [1, 1]), wb.PID(1.0), learn_at="middle"),
     X.ChoiceError, "middle"),
    ("ClosedLoop plant type", lambda: wb.ClosedLoop("plant", wb.PID(1.0)), X.ArgumentTypeError, "plant"),
    # ---- schedulers
    ("sweep scheduler http", lambda: sweeps.sweep(abs, [1, 2], scheduler="http://127.0.0.1:8787"),
     X.SchedulerAddressError, "http"),
    ("sweep scheduler no port", lambda: sweeps.sweep(abs, [1, 2], scheduler="tcp://127.0.0.1"),
     X.SchedulerAddressError, "port"),
    ("sweep scheduler bad port", lambda: sweeps.sweep(abs, [1, 2], scheduler="tcp://127.0.0.1:99999"),
     X.SchedulerAddressError, "port"),
    ("sweep scheduler empty", lambda: sweeps.sweep(abs, [1, 2], scheduler=""), X.SchedulerAddressError, "got ''"),
    ("sweep scheduler unreachable", lambda: sweeps.sweep(abs, [1, 2], scheduler="tcp://127.0.0.1:9"),
     X.SchedulerUnreachableError, "127.0.0.1"),
    ("sweep scheduler is an HTTP server", _http_scheduler, X.SchedulerUnreachableError,
     "did not answer as a Dask scheduler"),
    ("sweep workers zero", lambda: sweeps.sweep(abs, [1, 2], workers=0), X.OutOfRangeError, "workers"),
]


def _api_param(row):
    return row if hasattr(row, "marks") else pytest.param(*row, id=row[0])


@pytest.mark.parametrize(("what", "call", "error", "fragment"), [_api_param(r) for r in API])
def test_api_refuses(what, call, error, fragment):
    if isinstance(error, type) and issubclass(error, Warning):
        with pytest.raises(error, match=re.escape(fragment)):
            call()
        return
    with pytest.raises(error) as info:
        call()
    assert fragment.lower() in str(info.value).lower(), f"{what}: {info.value}"


# ---------------------------------------------------------------------------- problem files
def _mut(old: str, new: str) -> str:
    """GOOD with one change (the change must apply: a stale row is a broken row)."""
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


FILES = [
    ("not TOML", "[problem\nname = 1", "not valid TOML"),
    ("empty file", "", "problem"),
    ("binary junk", "\x00\x01\x02", "not valid TOML"),
    ("duplicate key", _mut('name = "mine"', 'name = "mine"\nname = "again"'), "not valid TOML"),
    ("no plant", _mut("[plant]\nnum = [20.0]\nden = [1.0, 12.0, 20.0]\n", ""), "plant"),
    ("no sampling", _mut("[sampling]\nT = 0.01\n", ""), "sampling"),
    ("no trial", _mut("[trial]\nduration = 1.0\nn_trials = 5\n", ""), "trial"),
    ("no reference", _mut('[reference]\nkind = "polynomial"\ncoefficients = [1.0, 0.0]\n', ""), "reference"),
    ("no sources", GOOD.split("[sources]")[0], "sources"),
    ("name missing", _mut('name = "mine"\n', ""), "name"),
    ("name a number", _mut('name = "mine"', "name = 3"), "name"),
    ("unknown table", GOOD + "\n[mystery]\nx = 1\n", "mystery"),
    ("unknown plant key", _mut("num = [20.0]", "num = [20.0]\nzeros = [1.0]"), "zeros"),
    ("unknown design key", _mut("p = 5.0", "p = 5.0\nturbo = true"), "turbo"),
    ("num a string", _mut("num = [20.0]", 'num = "twenty"'), "num"),
    ("num empty", _mut("num = [20.0]", "num = []"), "num"),
    ("den empty", _mut("den = [1.0, 12.0, 20.0]", "den = []"), "den"),
    ("den zero", _mut("den = [1.0, 12.0, 20.0]", "den = [0.0]"), "den"),
    ("num nan", _mut("num = [20.0]", "num = [nan]"), "num"),
    ("den inf", _mut("den = [1.0, 12.0, 20.0]", "den = [1.0, inf, 20.0]"), "den"),
    ("num bool", _mut("num = [20.0]", "num = [true]"), "num"),
    ("num nested", _mut("num = [20.0]", "num = [[[20.0]]]"), "num"),
    ("improper plant", _mut("num = [20.0]", "num = [1.0, 2.0, 3.0, 4.0]"), "proper"),
    ("T zero", _mut("T = 0.01", "T = 0.0"), "T"),
    ("T negative", _mut("T = 0.01", "T = -0.01"), "T"),
    ("T nan", _mut("T = 0.01", "T = nan"), "T"),
    ("T inf", _mut("T = 0.01", "T = inf"), "T"),
    ("T string", _mut("T = 0.01", 'T = "fast"'), "T"),
    ("T bool", _mut("T = 0.01", "T = true"), "T"),
    ("T date", _mut("T = 0.01", "T = 1979-05-27"), "T"),
    ("duration zero", _mut("duration = 1.0", "duration = 0.0"), "duration"),
    ("duration negative", _mut("duration = 1.0", "duration = -1.0"), "duration"),
    ("duration nan", _mut("duration = 1.0", "duration = nan"), "duration"),
    ("n_trials zero", _mut("n_trials = 5", "n_trials = 0"), "n_trials"),
    ("n_trials negative", _mut("n_trials = 5", "n_trials = -3"), "n_trials"),
    ("n_trials float", _mut("n_trials = 5", "n_trials = 2.5"), "n_trials"),
    ("n_trials string", _mut("n_trials = 5", 'n_trials = "five"'), "n_trials"),
    pytest.param("n_trials absurd", _mut("n_trials = 5", "n_trials = 1000000000000"), "n_trials"),
    pytest.param("duration absurd", _mut("duration = 1.0", "duration = 1e9"), "duration"),
    ("reference kind unknown", _mut('kind = "polynomial"', 'kind = "fractal"'), "fractal"),
    ("reference coefficients empty", _mut("coefficients = [1.0, 0.0]", "coefficients = []"), "coefficients"),
    ("reference coefficients nan", _mut("coefficients = [1.0, 0.0]", "coefficients = [nan, 0.0]"),
     "coefficients"),
    ("reference coefficients strings", _mut("coefficients = [1.0, 0.0]", 'coefficients = ["a", "b"]'),
     "coefficients"),
    ("design kind unknown", _mut('kind = "PType"', 'kind = "Magic"'), "Magic"),
    ("design kind missing", _mut('kind = "PType"\n', ""), "kind"),
    ("design name missing", _mut('name = "P"\n', ""), "name"),
    ("design p nan", _mut("p = 5.0", "p = nan"), "p"),
    ("design p inf", _mut("p = 5.0", "p = inf"), "p"),
    ("design p string", _mut("p = 5.0", 'p = "five"'), "p"),
    ("design p table", _mut("p = 5.0", "p = {value = 5.0}"), "p"),
    ("design duplicate name", _mut('[[design]]\nname = "P"\nkind = "PType"\np = 5.0\n',
                                   '[[design]]\nname = "P"\nkind = "PType"\np = 5.0\n\n'
                                   '[[design]]\nname = "P"\nkind = "PType"\np = 2.0\n'), "P"),
    ("design not an array", _mut('[[design]]\nname = "P"\nkind = "PType"\np = 5.0\n',
                                 '[design]\nname = "P"\nkind = "PType"\np = 5.0\n'), "design"),
    ("NormOptimal R negative", _mut('kind = "PType"\np = 5.0', 'kind = "NormOptimal"\nQ = 1.0\nR = -1.0'), "R"),
    ("NormOptimal formulation", _mut('kind = "PType"\np = 5.0', 'kind = "NormOptimal"\nformulation = "fast"'),
     "formulation"),
    ("KimBien time", _mut('kind = "PType"\np = 5.0', 'kind = "KimBien"\ngamma = 0.5\ntime = "never"'), "time"),
    ("missing source", _mut('"design" = "assumed"\n', ""), "design"),
    ("source not a string", _mut('"design" = "assumed"', '"design" = 3'), "design"),
    ("sources not a table", GOOD.split("[sources]")[0] + "sources = 3\n", "sources"),
    ("plant table an array", _mut("[plant]\nnum = [20.0]\nden = [1.0, 12.0, 20.0]\n",
                                  "[[plant]]\nnum = [20.0]\nden = [1.0, 12.0, 20.0]\n"), "plant"),
    ("plant both forms", _mut("num = [20.0]", "num = [20.0]\nA = [[0.0]]\nB = [[1.0]]\nC = [[1.0]]"), "plant"),
    ("plant A not square", _mut("num = [20.0]\nden = [1.0, 12.0, 20.0]",
                                "A = [[0.0, 1.0]]\nB = [[1.0]]\nC = [[1.0]]"), "A"),
    ("plant ragged A", _mut("num = [20.0]\nden = [1.0, 12.0, 20.0]",
                            "A = [[0.0, 1.0], [1.0]]\nB = [[1.0], [0.0]]\nC = [[1.0, 0.0]]"), "A"),
    ("plant dt negative", _mut("den = [1.0, 12.0, 20.0]", "den = [1.0, 12.0, 20.0]\ndt = -1.0"), "dt"),
    ("expected tol negative", GOOD + '\n[expected]\n"P.criterion" = {value = 1.0, tol = -0.1, source = "x"}\n',
     "tol"),
    ("expected value nan", GOOD + '\n[expected]\n"P.criterion" = {value = nan, tol = 0.1, source = "x"}\n',
     "value"),
    ("huge nesting", GOOD + "\n[deep]\nx = " + "[" * 200 + "]" * 200 + "\n", "deep"),
    ("long string", _mut('title = "My plant"', 'title = "' + "x" * 100000 + '"\nbogus = 1'), "bogus"),
    ("hostile design name", _mut('name = "P"', 'name = "../../etc/passwd"\nbogus = 1'), "bogus"),
    ("deep nesting in a parameter", _mut("p = 5.0", "p = " + "[" * 600 + "]" * 600), "nested too deeply"),
    ("deep nesting in num", _mut("num = [20.0]", "num = " + "[" * 900 + "1.0" + "]" * 900), "nested too deeply"),
    ("T a 400-digit integer", _mut("T = 0.01", "T = 1" + "0" * 400), "[sampling] T"),
    ("num a 400-digit integer", _mut("num = [20.0]", "num = [1" + "0" * 400 + "]"), "[plant] num"),
    ("A a 400-digit integer", _mut("num = [20.0]\nden = [1.0, 12.0, 20.0]",
                                   "A = [[1" + "0" * 400 + "]]\nB = [[1.0]]\nC = [[1.0]]"), "[plant] A"),
    ("A empty rows", _mut("num = [20.0]\nden = [1.0, 12.0, 20.0]", "A = [[]]\nB = [[]]\nC = [[]]"), "[plant] A"),
    ("subnormal leading den", _mut("den = [1.0, 12.0, 20.0]", "den = [1e-320, 12.0, 20.0]"),
     "does not define a valid plant"),
    ("num three levels", _mut("num = [20.0]", "num = [[[20.0]]]"), "[plant] num"),
    ("T empty list", _mut("T = 0.01", "T = []"), "[sampling] T"),
    ("T nested list", _mut("T = 0.01", "T = [[0.01]]"), "[sampling] T"),
    ("name empty", _mut('name = "mine"', 'name = ""'), "non-empty string"),
    ("problem not a table", _mut('[problem]\nname = "mine"\ntitle = "My plant"\n', "problem = 3\n"),
     "[problem]"),
    ("reference kind an int", _mut('kind = "polynomial"', "kind = 3"), "[reference] kind"),
    ("design kind a list", _mut('kind = "PType"', 'kind = ["PType"]'), "unknown kind"),
    ("q_filter cutoff nan", _mut("p = 5.0", "p = 5.0\nq_filter = {cutoff = nan, order = 2}"), "cutoff"),
    ("q_filter a list", _mut("p = 5.0", "p = 5.0\nq_filter = [1, 2]"), "q_filter"),
    pytest.param("q_filter order absurd", _mut("p = 5.0", "p = 5.0\nq_filter = {cutoff = 10.0, order = 10000000000}"),
                 "order"),
    ("expected not a table", GOOD + '\n[expected]\n"P.criterion" = 3\n', "[expected]"),
    ("expected value a string", GOOD + '\n[expected]\n"P.criterion" = {value = "a", tol = 0.1, source = "x"}\n',
     "value"),
    ("true_plant empty", GOOD + "\n[true_plant]\n", "[true_plant]"),
    ("plant_set of ints", GOOD + "\nplant_set = [1]\n", "plant_set"),
    ("controller PID nan", GOOD + '\n[controller]\nkind = "PID"\nkp = nan\n', "[controller] kp"),
    ("controller kind unknown", GOOD + '\n[controller]\nkind = "LQR"\n', "LQR"),
    ("sinusoid amplitude nan", _mut('kind = "polynomial"\ncoefficients = [1.0, 0.0]',
                                    'kind = "sinusoid"\namplitude = nan\nfrequency = 1.0'), "amplitude"),
    ("step reference unknown keys", _mut('kind = "polynomial"\ncoefficients = [1.0, 0.0]',
                                         'kind = "step"\namplitude = 1.0'), "amplitude"),
    ("script in title", _mut('title = "My plant"', 'title = "<script>alert(1)</script>"\nzzz = 1'), "zzz"),
]


def _file_param(row):
    return row if hasattr(row, "marks") else pytest.param(*row, id=row[0])


@pytest.mark.parametrize(("what", "text", "fragment"), [_file_param(r) for r in FILES])
def test_problem_file_refused(tmp_path, what, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(X.ProblemError) as info:
        load_problem(path)
    message = str(info.value)
    assert str(path) in message, f"{what}: the message does not name the file: {message}"
    assert fragment.lower() in message.lower(), f"{what}: {message}"


# ---------------------------------------------------------------------------- the command line
SMALL_CLI = GOOD  # one P-type design; a run of it takes milliseconds
P5000 = _mut("p = 5.0", "p = 5000.0")  # |1 - p CB| = 4 with CB = 1e-3: diverges
G = "design.P.p=1,2"
STEP = ["--input", "/nonexistent/u.csv", "--error", "/nonexistent/e.csv", "--out", "{tmp}/u1.csv"]
EXPECT = '\n[expected]\n"P.{key}" = {{value = {value}, tol = 0.1, source = "x"}}\n'

CLI = [
    # (what, argv, the problem text behind {bad} or None, exit code, stderr fragment)
    ("unknown command", ["frobnicate"], None, EXIT_INPUT, "invalid choice"),
    ("check without problem", ["check"], None, EXIT_INPUT, "required"),
    ("unknown problem name", ["check", "nope_problem"], None, EXIT_INPUT, "known problems"),
    ("missing file", ["check", "/nonexistent/x.toml"], None, EXIT_INPUT, "no problem file"),
    ("not TOML", ["check", "{bad}"], "[problem", EXIT_INPUT, "not valid TOML"),
    ("unknown table", ["check", "{bad}"], GOOD + "\n[mystery]\n", EXIT_INPUT, "mystery"),
    ("design kind unknown", ["check", "{bad}"], _mut('kind = "PType"', 'kind = "Magic"'), EXIT_INPUT, "Magic"),
    ("zero numerator", ["check", "{bad}"], _mut("num = [20.0]", "num = [0.0]"), EXIT_INPUT,
     "zero transfer function"),
    ("T tiny", ["check", "{bad}"], _mut("T = 0.01", "T = 1e-300"), EXIT_INPUT, "T = 1e-300 s is 1e+300 samples, above the limit"),
    ("T huge", ["check", "{bad}"], _mut("T = 0.01", "T = 1e3"), EXIT_INPUT, "period is too large"),
    ("duration shorter than T", ["check", "{bad}"], _mut("duration = 1.0", "duration = 0.001"), EXIT_INPUT,
     "shorter than the period"),
    ("unstable sampled plant", ["check", "{bad}"], _mut("den = [1.0, 12.0, 20.0]", "den = [1.0, -12.0, 20.0]"),
     EXIT_INPUT, "unstable"),
    ("huge numerator", ["check", "{bad}"], _mut("num = [20.0]", "num = [1e308]"), EXIT_INPUT, "[plant]"),
    ("expected not met", ["check", "{bad}"], GOOD + EXPECT.format(key="criterion", value=100.0), EXIT_FAILED,
     "expected 100"),
    pytest.param("expected names no quantity", ["check", "{bad}"], GOOD + EXPECT.format(key="nonsense", value=1.0),
                 EXIT_INPUT, "nonsense"),
    ("strict on a diverging design", ["check", "{bad}", "--strict", "--no-run"], P5000, EXIT_FAILED,
     "fails (an error mode grows"),
    ("diverging learning warns", ["run", "{bad}", "--trials", "3"], _mut("p = 5.0", "p = 1e8"), 0,
     "learning diverged"),
    ("run --trials 0", ["run", "{small}", "--trials", "0"], None, EXIT_INPUT, "positive integer"),
    ("run --trials negative", ["run", "{small}", "--trials", "-1"], None, EXIT_INPUT, "positive integer"),
    ("run --trials text", ["run", "{small}", "--trials", "x"], None, EXIT_INPUT, "invalid int"),
    ("run --design unknown", ["run", "{small}", "--design", "nope"], None, EXIT_INPUT, "no design 'nope'"),
    ("run --T not a period", ["run", "{small}", "--T", "0.5"], None, EXIT_INPUT, "not one of the problem's periods"),
    ("run --T nan", ["run", "{small}", "--T", "nan"], None, EXIT_INPUT, "not one of the problem's periods"),
    ("run --plant unknown", ["run", "{small}", "--plant", "nope"], None, EXIT_INPUT, "not a plant of the problem"),
    ("sweep unknown metric", ["sweep", "{small}", "--grid", G, "--metric", "nope"], None, EXIT_INPUT,
     "not a numeric column"),
    ("sweep repeated grid", ["sweep", "{small}", "--grid", G, "--grid", "design.P.p=3"], None, EXIT_INPUT,
     "given twice"),
    ("sweep empty scheduler", ["sweep", "{small}", "--grid", G, "--scheduler", ""], None, EXIT_INPUT,
     "empty address"),
    ("sweep http scheduler", ["sweep", "{small}", "--grid", G, "--scheduler", "http://127.0.0.1:8787"], None,
     EXIT_INPUT, "only tcp:// and tls://"),
    ("sweep unreachable scheduler", ["sweep", "{small}", "--grid", G, "--scheduler", "tcp://127.0.0.1:9"], None,
     EXIT_INPUT, "cannot reach the Dask scheduler"),
    ("sweep grid nan", ["sweep", "{small}", "--grid", "design.P.p=nan"], None, EXIT_INPUT, "finite"),
    ("sweep grid no values", ["sweep", "{small}", "--grid", "design.P.p="], None, EXIT_INPUT, "field=v1,v2"),
    ("sweep grid no field", ["sweep", "{small}", "--grid", "nofield"], None, EXIT_INPUT, "field=v1,v2"),
    ("sweep grid unknown design", ["sweep", "{small}", "--grid", "design.Q.p=1"], None, EXIT_INPUT,
     "no design named 'Q'"),
    ("sweep grid bad period", ["sweep", "{small}", "--grid", "sampling.T=-1,-2"], None, EXIT_INPUT,
     "[sampling] T"),
    ("sweep workers zero", ["sweep", "{small}", "--grid", G, "--workers", "0"], None, EXIT_INPUT,
     "workers must be >= 1"),
    ("sweep trials zero", ["sweep", "{small}", "--grid", G, "--trials", "0"], None, EXIT_INPUT, "positive integer"),
    ("step missing input file", ["step", "{small}", "--design", "P", *STEP], None, EXIT_INPUT, "no such file"),
    ("step unknown design", ["step", "{small}", "--design", "nope", *STEP], None, EXIT_INPUT, "no design 'nope'"),
    ("report unknown", ["report", "nonexistent_report"], None, EXIT_INPUT, "unknown report"),
]


def _cli_param(row):
    return row if hasattr(row, "marks") else pytest.param(*row, id=row[0])


@pytest.mark.parametrize(("what", "argv", "text", "code", "fragment"), [_cli_param(r) for r in CLI])
def test_cli_refuses(tmp_path, capsys, what, argv, text, code, fragment):
    (tmp_path / "small.toml").write_text(SMALL_CLI)
    if text is not None:
        (tmp_path / "bad.toml").write_text(text)
    argv = [a.replace("{small}", str(tmp_path / "small.toml")).replace("{bad}", str(tmp_path / "bad.toml"))
            .replace("{tmp}", str(tmp_path)) for a in argv]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wb.WorkbenchWarning)  # the CLI prints them; the row checks stderr
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = exc.code
    out = capsys.readouterr()
    err = out.err if code != EXIT_FAILED else out.out + out.err  # a verdict's reason is in the table (stdout)
    assert rc == code, f"{what}: exit {rc}, wanted {code}; stderr: {out.err}"
    assert fragment.lower() in err.lower(), f"{what}: {err}"
    assert "Traceback" not in err
