"""The command line: ``workbench list | check | run | step | report | sweep | schema`` (also ``python -m workbench``).

* ``check``: every criterion of every design on the model, on each true plant (``[true_plant]``) and the
  worst case over ``[[plant_set]]``, with the verdicts (:mod:`workbench.verdict`: ``converges`` /
  ``marginal`` / ``fails``, the tolerance stated) and ``max |u|`` of a run on each plant;
* ``run``: the trials on the true plant (the law designed on the model), the error and ``max |u|`` per trial;
* ``step``: one update of a designed law from a trial recorded on real hardware (CSV or NPZ files), with the
  same checks as the API, written atomically.

Exit codes, for scripts:

* 0 - done (for ``check``: every ``[expected]`` value met);
* 1 - ``check`` ran but an ``[expected]`` value is not met (or, with ``--strict``, a design does not
  meet its convergence criteria);
* 2 - bad input: an unknown problem or report, a malformed problem file (an unstable sampled plant
  included: the criteria need a stable one), bad arguments;
* 3 - a numerical failure raised by the computation (a solver that did not return an optimum, ...);
* 4 - an internal error: a bug in the workbench (never 1 or 2). One line names it, with the hint
  "this is a bug in the workbench: please report it with the command line"; the traceback only with
  ``workbench --debug ...`` or ``WORKBENCH_DEBUG=1``.

How an exception maps to a code (:func:`exit_code`): the workbench's own argument errors
(``ArgumentError`` and its subclasses, ``ProblemError`` among them, and ``ArgumentTypeError``) are 2; every
other ``WorkbenchError`` (``SolverFailure``, ``NotDesignedError``, ...) is 3; anything else, a builtin
``ValueError`` or ``KeyError`` raised inside a computation included, is 4. A ``KeyError``, ``IndexError``,
``OSError``, ``OverflowError`` or ``RecursionError`` that user input can cause (reading a problem file, the
CSV/NPZ files of ``step``, the ``--out`` paths, the ``--grid`` fields) is converted where the input is read
into a ``ProblemError`` / ``ArgumentError`` naming the file, the table and the field, so it is 2.

The commands refuse (exit 2, with a message) what they would otherwise silently accept: ``--trials`` of 0 or
less, an unknown ``--metric`` (the message lists the table's columns), a repeated ``--grid`` field or a
non-finite grid value, an empty ``--scheduler``, an ``--out`` that cannot be a folder or file; a sweep in
which every point fails exits non-zero (2 when every failure is bad input, else 3) and says so.

Progress bars go to stderr, only when it is a terminal, and never with ``--quiet``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import importlib
import json
import math
import os
import sys
import traceback
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ArgumentError, ArgumentTypeError, ChoiceError, NonFiniteError, OutOfRangeError, WorkbenchError
from .problems import PROBLEMS_DIR, Problem, ProblemError, known_problems, load_problem, parse_problem

__all__ = [
    "BUG_HINT", "EXIT_FAILED", "EXIT_INPUT", "EXIT_INTERNAL", "EXIT_NUMERICAL", "EXIT_OK", "check_rows", "exit_code",
    "main", "parser", "sweep_point", "with_overrides",
]

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_NUMERICAL, EXIT_INTERNAL = 0, 1, 2, 3, 4
#: The one-line hint printed with an internal error (exit 4).
BUG_HINT = "this is a bug in the workbench: please report it with the command line"
#: The environment variable that, set to ``1``, prints the traceback of an internal error (as ``--debug``).
DEBUG_ENV = "WORKBENCH_DEBUG"
REPO = PROBLEMS_DIR.parent


def _reports_module():
    """The studies registry, :mod:`workbench.studies` (inside the package: never ``reports/``), imported on use."""
    return importlib.import_module(f"{__package__}.studies")


def _progress(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def _table(header: list[str], rows: list[list[Any]]) -> str:
    def cell(v: Any) -> str:
        if v is None:
            return "-"
        if isinstance(v, bool):
            return "yes" if v else "NO"
        if isinstance(v, float):
            return f"{v:.6g}"
        return str(v)

    cells = [[cell(v) for v in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(header)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in cells]
    return "\n".join(x.rstrip() for x in out)


# ---------------------------------------------------------------------------- list
def cmd_list(args) -> int:
    rows = []
    for name in known_problems():
        try:
            p = load_problem(name)
            rows.append([name, len(p.designs) or "study", p.spec.problem.title or ""])
        except ProblemError as exc:
            rows.append([name, "INVALID", str(exc)])
    print("Problems (problems/*.toml):")
    print(_table(["name", "designs", "title"], rows))
    studies = _reports_module()
    print("\nReports (workbench report NAME; --all builds them all):")
    print(_table(["report", "problems", "title"],
                 [[s.name, ", ".join(s.problems), s.title] for s in studies.STUDIES.values()]))
    print("  and any problem with [[design]] entries (the generic report)")
    return EXIT_OK


# ---------------------------------------------------------------------------- check
def _expected_failures(problem: Problem, rows: list[dict]) -> list[str]:
    """``[expected] "design.field" = {value, tol}`` against the rows (every period); a key without a
    design (a study problem's ``rho``) is the field of the first row that has it (the study's main design)."""
    bad = []
    rows = [r for r in rows if r.get("plant", "model") == "model"]  # the expected values are the model's
    for key, exp in problem.expected.items():
        design, _, field = key.rpartition(".")
        hits = [r for r in rows if r.get("design") == design and field in r] if design else \
            [r for r in rows if field in r][:1]
        if not hits:  # a typo in the file, not a value missed: bad input (2), never "not met" (1)
            fields = sorted({k for r in rows for k in r if k != "design"})
            raise ProblemError(f"{problem.path}: [expected] {key!r}: no such design/field in the check (designs:"
                               f" {', '.join(sorted({str(r.get('design')) for r in rows}))}; fields: {', '.join(fields)})")
        for r in hits:
            got = r[field]
            got = float(got) if got is not None else float("nan")
            if not exp.check(got):
                bad.append(f"{key} at T = {r.get('T')}: got {got:.6g}, expected {exp.value:.6g} +- {exp.tol:g}"
                           f" ({exp.source})")
    return bad


def check_rows(problem: Problem, run: bool = True) -> list[dict]:
    """The criteria of a problem's designs on the model and on every true plant
    (:func:`workbench.designs.check_problem`, with a run on each plant unless ``run`` is False); study
    problems through their study's ``check`` (the registry :data:`workbench.studies.STUDIES`: the study whose
    ``problems`` name it, or the file's ``[problem] report``)."""
    if problem.designs:
        from .designs import check_problem

        return check_problem(problem, run=run)
    studies = _reports_module()
    study = studies.study_for_problem(problem.name) or studies.STUDIES.get(problem.spec.problem.report or "")
    if study is None:
        raise ProblemError(f"{problem.path}: a study problem without [[design]] entries that no study covers"
                           f" (workbench.studies.STUDIES: {', '.join(studies.report_names())})")
    return study.check(problem)


#: The columns ``check`` shows of a design problem's rows (file key, heading); ``--json`` has every key.
_CHECK_COLUMNS = (("design", "design"), ("T", "T"), ("N", "N"), ("plant", "plant"), ("criterion", "criterion"),
                  ("spectral_radius", "spectral radius"), ("induced_norm", "induced norm"),
                  ("asymptotic", "asymptotic"), ("monotone", "monotone"), ("max_input", "max |u|"))


def _robust_rows(problem: Problem, rows: list[dict]) -> list[dict]:
    """For a problem with a ``[[plant_set]]``: the robust certificate of each design over the model, the
    ``[true_plant]`` and the set's members (:func:`workbench.robust.certificates_from_rows`, exact per member),
    as rows (``--json``: the key ``robust``)."""
    if not problem.designs or not problem.spec.plant_set:
        return []
    from .robust import certificates_from_rows

    return [c.as_row() for c in certificates_from_rows(rows)]


def cmd_check(args) -> int:
    problem = load_problem(args.problem)
    # one BLAS thread: the check is many small products and decompositions, which BLAS threads slow down (a
    # tall-skinny SVD took 0.28 s with two threads on a busy machine, 2 ms with one); restored afterwards
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        rows = check_rows(problem, run=not args.no_run)
    bad = _expected_failures(problem, rows)
    robust = _robust_rows(problem, rows)
    if args.json:
        print(json.dumps({"problem": problem.name, "rows": rows, "expected_failures": bad}
                         | ({"robust": robust} if robust else {}), default=float, indent=2))
    elif problem.designs:
        cols = [(k, h) for k, h in _CHECK_COLUMNS if any(k in r for r in rows)]
        print(_table([h for _, h in cols], [[r.get(k) for k, _ in cols] for r in rows]))
        tol = next((r["tolerance"] for r in rows if r.get("tolerance") is not None), None)
        print(f"\nverdicts: converges / marginal / fails; marginal when |value - 1| <= {tol:g} (relative to 1);"
              " asymptotic: the finite trial's spectral radius decides (the criterion sup |Q(1 - H G)| is the"
              " long-trial view); monotone: the induced norm decides. The laws are designed on the model; the other"
              " rows run the same law on that plant." + ("" if args.no_run else
                                                          f" max |u|: the largest input over {problem.n_trials} trials."))
        for r in rows:
            notes = [r["reason"]] + (["the learned input grows at the end of the trial"] if r.get("input_growth") else [])
            if r.get("diverged_at") is not None:
                notes.append(f"diverged at trial {r['diverged_at'] + 1}")
            if r.get("criterion_error"):
                notes.append(f"no frequency criterion: {r['criterion_error']}")
            print(f"  {r['design']} (T = {r['T']:g} s) on {r['plant']}: " + "; ".join(notes))
        if robust:
            print("\nrobust certificates (workbench.robust_criterion) over the model and every plant it is verified on:")
            print(_table(["design", "members", "criterion", "value", "margin", "method", "worst", "state",
                          "induced norm", "monotone"],
                         [[r["design"], r["members"], r["criterion"], r["value"], r["margin"], r["method"], r["worst"],
                           r["state"], r["induced_norm"], r["induced_norm_state"]] for r in robust]))
    else:
        keys = [k for k in rows[0] if not k.endswith("_error")] if rows else []
        print(_table(keys, [[r.get(k) for k in keys] for r in rows]))
    for b in bad:
        print(f"expected value not met: {b}", file=sys.stderr)
    if bad:
        return EXIT_FAILED
    if args.strict and any(r.get("converges") is False or r.get("asymptotic") == "marginal" for r in rows):
        return EXIT_FAILED
    return EXIT_OK


# ---------------------------------------------------------------------------- run
def _check_trials(trials: int | None) -> None:
    """``--trials``: None (the problem's count) or a positive integer, never 0 or negative (refused, not ignored)."""
    if trials is not None and trials < 1:
        raise OutOfRangeError(f"--trials must be a positive integer; got {trials}")


def _period(problem: Problem, T: float | None, required: bool = False) -> float | None:
    """``--T`` as one of the problem's periods (None when not given, unless ``required`` and there are several)."""
    if T is None:
        if required:
            if len(problem.periods) == 1:
                return problem.periods[0]
            raise ProblemError(f"{problem.path}: give --T, one of the problem's periods {problem.periods}")
        return None
    hit = next((t for t in problem.periods if abs(T - t) <= 1e-12 * t), None)
    if hit is None:
        raise ProblemError(f"{problem.path}: --T {T} is not one of the problem's periods {problem.periods}")
    return hit


def _run_target(problem: Problem, case: Any, plant: str | None) -> Any:
    """The case to run: on ``--plant`` (``model``, ``true plant`` or a set member's name), by default the true
    plant when the problem declares one, else the model."""
    from .designs import verification_cases

    cases = {"model": case} | {c.plant_name: c for c in verification_cases(problem, case)}
    if plant is None:
        return next((c for c in cases.values() if c.role == "true"), case)
    if plant not in cases:
        raise ProblemError(f"{problem.path}: --plant {plant!r}: not a plant of the problem; plants: {', '.join(cases)}")
    return cases[plant]


def cmd_run(args) -> int:
    """Run the trials of a problem's designs on the true plant (the laws designed on the model; periods, trial
    counts and laws from the typed problem); on the model when the problem declares no true plant."""
    import warnings

    from .designs import design_cases, run_case
    from .exceptions import InputGrowthWarning, LearningDivergenceWarning

    _check_trials(args.trials)
    problem = load_problem(args.problem)
    T = _period(problem, args.T)
    n = args.trials or problem.n_trials
    out = []
    for model_case in design_cases(problem, T=T, design=args.design):
        case = _run_target(problem, model_case, args.plant)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LearningDivergenceWarning)
            warnings.simplefilter("always", InputGrowthWarning)
            h = run_case(case, n, progress=_progress(args))
        for w in caught:
            if issubclass(w.category, (LearningDivergenceWarning, InputGrowthWarning)):
                print(f"warning: {case.name} (T = {case.T:g} s) on {case.plant_name}: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        out.append({"design": case.name, "T": case.T, "N": case.lifted.N, "plant": case.plant_name,
                    "designed_on": "model", "on_model": case.on_model, "sup_error": h.sup_error.tolist(),
                    "l2_error": h.l2_error.tolist(), "max_input": h.max_input.tolist(),
                    "plant_runs": h.plant_runs.tolist(), "input_growth": h.input_growth, "diverged_at": h.diverged_at})
    if args.json:
        print(json.dumps({"problem": problem.name, "trials": n, "runs": out}, indent=2))
        return EXIT_OK
    for r in out:
        where = "on the model (no [true_plant] declared)" if r["on_model"] else \
            f"on {r['plant']!r}, designed on the model"
        print(f"\n{r['design']}  (T = {r['T']:g} s, N = {r['N']}) {where}" + (
            f"  diverged at trial {r['diverged_at'] + 1}" if r["diverged_at"] is not None else ""))
        extra = any(k > 1 for k in r["plant_runs"])
        header = ["trial", "sup |e|", "||e||_2", "max |u|"] + (["plant runs"] if extra else [])
        print(_table(header, [[k + 1, s, l2, m] + ([pr] if extra else []) for k, (s, l2, m, pr) in enumerate(
            zip(r["sup_error"], r["l2_error"], r["max_input"], r["plant_runs"], strict=True))]))
    return EXIT_OK


# ---------------------------------------------------------------------------- step
#: The NPZ array of each ``step`` file (``--input``, ``--error``, ``--previous-error``).
_NPZ_KEYS = {"input": "u", "error": "e", "previous-error": "e_prev"}
#: A CSV column with this header is the time (s), checked against the trial's grid; the others are channels.
_TIME_COLUMN = "t"


def _read_signal(path: str, what: str, N: int, width: int, t_grid: np.ndarray, T: float) -> tuple[np.ndarray, list[str]]:
    """A recorded trial signal ``(N, width)`` from a CSV (a header row, one column per channel, an optional
    time column ``t``) or an NPZ file (array ``u``, ``e`` or ``e_prev``), with the checks of the API: shape,
    finite values, and the period (a time column must be the trial's grid ``t_grid``). Returns the signal and
    its channel names. Errors name the file, the column and the row."""
    from .exceptions import DimensionError, NonFiniteError, TimeDomainError

    p = Path(path)
    if not p.is_file():
        raise ArgumentError(f"--{what} {path}: no such file")
    names: list[str]
    t = None
    if p.suffix == ".npz":
        key = _NPZ_KEYS[what]
        try:
            with np.load(p, allow_pickle=False) as data:
                if key not in data.files:
                    raise ArgumentError(f"--{what} {path}: no array {key!r} (arrays: {', '.join(data.files) or 'none'})")
                for name in (key, _TIME_COLUMN):  # real numbers only: a complex array would lose its imaginary part
                    if name in data.files and data[name].dtype.kind not in "biuf":
                        raise ArgumentError(f"--{what} {path}: array {name!r} must hold real numbers; got dtype"
                                            f" {data[name].dtype}")
                arr = np.array(data[key], dtype=float)
                if _TIME_COLUMN in data.files:
                    t = np.array(data[_TIME_COLUMN], dtype=float).reshape(-1)
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:  # unreadable, not a zip, pickled
            raise ArgumentError(f"--{what} {path}: not a readable NPZ file of numbers ({type(exc).__name__}: {exc})") from exc
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise DimensionError(f"--{what} {path}: array {key!r} must be (N, channels); got shape {arr.shape}")
        names = [f"{key}{j}" for j in range(arr.shape[1])]
        where = [f"array {key!r} column {j}" for j in range(arr.shape[1])]
    else:
        try:
            with open(p, newline="") as fh:
                table = [row for row in csv.reader(fh) if row and any(c.strip() for c in row)]
        except (OSError, UnicodeDecodeError, csv.Error) as exc:  # unreadable, not text, a malformed or huge field
            raise ArgumentError(f"--{what} {path}: not a readable CSV text file ({type(exc).__name__}: {exc})") from exc
        if not table:
            raise ArgumentError(f"--{what} {path}: empty file (expected a header row and one row per sample)")
        header = [h.strip() for h in table[0]]
        if any(_is_number(h) for h in header):
            raise ArgumentError(f"--{what} {path}: the first row must be a header (channel names); got {table[0]}")
        values = np.empty((len(table) - 1, len(header)))
        for i, row in enumerate(table[1:], start=2):
            if len(row) != len(header):
                raise DimensionError(f"--{what} {path} line {i}: {len(row)} values; the header has {len(header)}"
                                     f" columns {header}")
            for j, cell in enumerate(row):
                try:
                    values[i - 2, j] = float(cell)
                except ValueError:
                    raise ArgumentError(f"--{what} {path} line {i} column {header[j]!r}: not a number: {cell!r}") from None
        if _TIME_COLUMN in header:
            k = header.index(_TIME_COLUMN)
            t = values[:, k]
            values = np.delete(values, k, axis=1)
            header = header[:k] + header[k + 1:]
        arr, names = values, header
        where = [f"column {h!r}" for h in header]
    if arr.shape[1] != width:
        raise DimensionError(f"--{what} {path}: {arr.shape[1]} channel column(s) {names}; the design's trial has"
                             f" {width} {'input' if what == 'input' else 'output'}(s)")
    if arr.shape[0] != N:
        raise DimensionError(f"--{what} {path}: {arr.shape[0]} samples; the design's trial has N = {N}")
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        i, j = bad[0]
        raise NonFiniteError(f"--{what} {path} {where[j]}: sample {i + 1} is {arr[i, j]} (the values must be finite)")
    if t is not None:
        if t.shape != (N,) or not np.allclose(t, t_grid, rtol=0, atol=1e-9 * T):
            k = int(np.argmax(np.abs(t - t_grid))) if t.shape == (N,) else 0
            raise TimeDomainError(f"--{what} {path} column {_TIME_COLUMN!r}: the times must be the trial's grid"
                                  f" {'(i + r) T' if what != 'input' else 'i T'} with T = {T:g} s, from {t_grid[0]:g} s;"
                                  f" sample {k + 1} is {t[k] if t.size > k else 'missing'} s, expected {t_grid[k]:g} s")
    return arr, names


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _out_folder(folder: Path) -> Path:
    """``folder`` (an ``--out`` folder, or the folder of an ``--out`` file) made if missing; an ``OSError`` (a file
    in the way, no permission, a name too long) is bad input naming the path."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ArgumentError(f"--out {folder}: cannot be made a folder ({type(exc).__name__}: {exc})") from exc
    return folder


def _write_atomically(path: Path, write: Any) -> None:
    """``write(fh)`` into a temporary file next to ``path``, then rename it over ``path`` (never half a file)."""
    import tempfile

    if path.is_dir():
        raise ArgumentError(f"--out {path}: is a folder (expected a file name ending in .csv or .npz)")
    _out_folder(path.parent)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise ArgumentError(f"--out {path}: cannot write in {path.parent} ({type(exc).__name__}: {exc})") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):  # a full disk, a name the file system refuses: the --out path, not a bug
            raise ArgumentError(f"--out {path}: could not be written ({type(exc).__name__}: {exc})") from exc
        raise


def cmd_step(args) -> int:
    r"""One update :math:`u_{k+1}` of a designed law from a trial recorded on the hardware: the law is designed
    on the problem's model at ``--T`` (the trial's length from the problem), reads ``u_k`` (``--input``),
    ``e_k`` (``--error``; sample ``i`` is :math:`y_d(i + r) - y(i + r)`) and, for a two-trial law,
    :math:`e_{k-1}` (``--previous-error``), and writes :math:`u_{k+1}` to ``--out`` (CSV or NPZ, atomically)."""
    from .designs import design_cases
    from .exceptions import SolverFailure

    problem = load_problem(args.problem)
    T = _period(problem, args.T, required=True)
    (case,) = design_cases(problem, T=T, design=args.design)
    op, lifted = case.operator, case.lifted
    if getattr(op.tags(), "experiments", 0):
        raise ArgumentError(f"workbench step: design {case.name!r} ({case.kind}) measures on the plant during its"
                              f" update ({op.tags().experiments} extra run(s)); it cannot step from recorded files")
    u, names = _read_signal(args.input, "input", lifted.N, lifted.nu, lifted.t_input, T)
    e, _ = _read_signal(args.error, "error", lifted.N, lifted.ny, lifted.t_output, T)
    history = None
    if args.previous_error is not None:
        e_prev, _ = _read_signal(args.previous_error, "previous-error", lifted.N, lifted.ny, lifted.t_output, T)
        history = [e_prev]
    u_next = op.update(u, e, history=history)
    bounds = getattr(op, "bounds", None)
    if bounds is not None:  # the design's input bounds hold (the constrained programme enforces them; never clipped here)
        from .operators.norm_optimal import check_bounds

        lo, hi = check_bounds(case.name, "bounds", bounds).arrays(case.name, "bounds", lifted.N, lifted.nu)
        v = u_next.reshape(-1)
        slack = 1e-7 * max(1.0, float(np.max(np.abs(v))))
        if np.any(v < lo - slack) or np.any(v > hi + slack):
            i = int(np.argmax(np.maximum(lo - v, v - hi)))
            raise SolverFailure(f"workbench step: design {case.name!r}: u_next violates its bounds at sample"
                                f" {i // lifted.nu + 1}, channel {i % lifted.nu}: {v[i]:.6g} outside [{lo[i]:g}, {hi[i]:g}]")
    out = Path(args.out)
    if out.suffix == ".npz":
        _write_atomically(out, lambda fh: np.savez(fh, u=u_next, t=lifted.t_input))
    else:
        def write_csv(fh):
            lines = [",".join([_TIME_COLUMN, *names])]
            lines += [",".join(repr(float(x)) for x in (t, *row)) for t, row in zip(lifted.t_input, u_next, strict=True)]
            fh.write(("\n".join(lines) + "\n").encode())

        _write_atomically(out, write_csv)
    if not args.quiet:
        print(f"step: {case.name} ({case.kind}, T = {T:g} s, N = {lifted.N}) designed on the model: u_next -> {out}"
              f" (max |u_next| = {float(np.max(np.abs(u_next))):.6g})")
    return EXIT_OK


# ---------------------------------------------------------------------------- report
def cmd_report(args) -> int:
    """Build study reports (by report name), generic reports (a problem with ``[[design]]`` entries, by name or
    path), or ``--all``; then the index page. Everything through :mod:`workbench.studies`."""
    studies = _reports_module()
    from .reporting import OUT_DIR

    out_root = Path(args.out) if args.out else OUT_DIR
    names = studies.report_names() if args.all else list(args.names)
    if not names:
        print("workbench report: give report names or --all; reports: " + ", ".join(studies.report_names()),
              file=sys.stderr)
        return EXIT_INPUT
    chosen, generic = [], []
    for n in names:
        if n in studies.STUDIES:
            chosen.append(n)
        elif n in known_problems() or n.endswith(".toml"):
            study = studies.study_for_problem(n) if n in known_problems() else None
            if study is not None:  # a study's problem: its study report
                chosen.append(study.name)
            else:
                generic.append(n)
        else:
            print(f"workbench report: unknown report {n!r}; reports: {', '.join(studies.report_names())};"
                  f" problems: {', '.join(known_problems())}", file=sys.stderr)
            return EXIT_INPUT
    if args.out:
        _out_folder(out_root)  # a file in the way or no permission: bad input naming --out, before any work
    if args.all:
        studies.build_reports(None, out_root)  # every study report, the generic ones, and the index
        return EXIT_OK
    from .reporting import write_index
    from .studies import generic as generic_report

    for n in dict.fromkeys(chosen):
        print(f"report {n}: {studies.STUDIES[n].build_report(out_root)}")
    for g in generic:
        print(f"report {g}: {generic_report.build_report(out_root, g)}")
    print(f"index: {write_index(out_root)}")
    return EXIT_OK


# ---------------------------------------------------------------------------- sweep
def _parse_grid(specs: list[str]) -> dict[str, list[float]]:
    """``--grid field=v1,v2,...`` (repeatable) as ``{field: [v1, v2, ...]}``: each field once, at least one value,
    every value a finite number (an infinite value would overflow an integer field; NaN compares with nothing)."""
    grid: dict[str, list[float]] = {}
    for spec in specs:
        field, sep, values = spec.partition("=")
        field = field.strip()
        if not sep or not field or not values.strip():
            raise ArgumentError(f"--grid expects field=v1,v2,...; got {spec!r}")
        if field in grid:
            raise ArgumentError(f"--grid {field}: the field is given twice (once per field: --grid {field}=v1,v2,...)")
        try:
            vals = [float(v) for v in values.split(",") if v.strip()]
        except ValueError as exc:
            raise ArgumentError(f"--grid {field}: the values must be numbers; got {values!r}") from exc
        if not vals:
            raise ArgumentError(f"--grid {field}: no values; got {values!r}")
        bad = [v for v in vals if not math.isfinite(v)]
        if bad:
            raise NonFiniteError(f"--grid {field}: the values must be finite; got {bad[0]} in {values!r}")
        grid[field] = vals
    return grid


def with_overrides(problem: Problem, overrides: dict[str, float]) -> Problem:
    """A copy of ``problem`` with numeric fields replaced (``table.key`` or ``design.NAME.param``, the file's
    keys), parsed again into a typed problem (:func:`workbench.problems.parse_problem`: every check of a load)."""
    data = copy.deepcopy(dict(problem.data))
    for field, value in overrides.items():
        parts = field.split(".")
        if parts[0] == "design" and len(parts) >= 3:
            name = ".".join(parts[1:-1])  # a design's name may hold dots
            node = next((d for d in data.get("design", []) if d.get("name") == name), None)
            if node is None:
                raise ProblemError(f"{problem.path}: --grid {field}: no design named {name!r}")
            key = parts[-1]
        else:
            node = data
            for p in parts[:-1]:
                if not isinstance(node.get(p), dict):
                    raise ProblemError(f"{problem.path}: --grid {field}: no table {p!r}")
                node = node[p]
            key = parts[-1]
        old = node.get(key)
        if old is None or isinstance(old, (bool, str)) or not isinstance(old, (int, float)):
            raise ProblemError(f"{problem.path}: --grid {field}: not a numeric field of the problem (found {old!r})")
        node[key] = int(value) if isinstance(old, int) and float(value).is_integer() else float(value)
    return parse_problem(problem.path, data)


def sweep_point(task: tuple[str, dict[str, float], int]) -> list[dict]:
    """One sweep point: the check and the final error of every design (module level: picklable). A point that
    fails has ``point_error`` (the message) and ``point_error_code`` (its exit code, :func:`exit_code`)."""
    from .designs import check_case, design_cases, run_case

    path, overrides, n_trials = task
    rows = []
    try:
        problem = with_overrides(load_problem(path), overrides)
        n = n_trials or problem.n_trials  # an overridden n_trials counts
        cases = design_cases(problem)
    except WorkbenchError as exc:  # one bad point must not lose the others
        return [{**overrides, "design": None, "point_error": str(exc), "point_error_code": exit_code(exc)}]
    for case in cases:
        try:
            row = {**overrides, **check_case(case)}
        except WorkbenchError as exc:
            rows.append({**overrides, "design": case.name, "T": case.T, "point_error": str(exc),
                         "point_error_code": exit_code(exc)})
            continue
        try:
            h = run_case(case, n)
            row["final_sup_error"] = float(h.sup_error[-1])
            row["diverged_at"] = h.diverged_at
        except WorkbenchError as exc:
            row["final_sup_error"], row["run_error"] = float("nan"), str(exc)
        rows.append(row)
    return rows


def cmd_sweep(args) -> int:
    import itertools
    import warnings

    from .reporting import OUT_DIR
    from .sweeps import sweep

    _check_trials(args.trials)
    if args.scheduler is not None and not args.scheduler.strip():
        raise ArgumentError("--scheduler: an empty address (expected e.g. tcp://host:8786; leave it out to run"
                            " on local processes)")
    problem = load_problem(args.problem)
    grid = _parse_grid(args.grid)
    fields = list(grid)
    with_overrides(problem, {f: v[0] for f, v in grid.items()})  # fail fast on a bad field
    points = [dict(zip(fields, combo, strict=True)) for combo in itertools.product(*grid.values())]
    tasks = [(str(problem.path), p, args.trials) for p in points]
    kwargs: dict[str, Any] = {"workers": args.workers, "progress": _progress(args)}
    if args.scheduler:
        kwargs["scheduler"] = args.scheduler
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        results = sweep(sweep_point, tasks, **kwargs)
    rows = [r for res in results for r in res]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    failed = [r for r in rows if r.get("point_error") is not None]
    numeric = [k for k in keys if k not in fields and k != "point_error_code" and any(
        isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool) for r in rows)]
    if args.metric not in numeric and len(failed) < len(rows):  # a typo would give an empty heat map
        raise ChoiceError(f"--metric {args.metric!r}: not a numeric column of the sweep table; columns:"
                          f" {', '.join(numeric)}")
    out = _out_folder(Path(args.out) if args.out else OUT_DIR / "sweeps" / problem.name)
    with open(out / "sweep.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (out / "sweep.json").write_text(json.dumps({"problem": problem.name, "grid": grid, "rows": rows}, indent=2,
                                               default=float) + "\n")
    if len(fields) == 2 and len(failed) < len(rows):
        _heat_maps(out, rows, fields, grid, args.metric)
    print(f"sweep: {len(points)} points x {len(rows) // max(len(points), 1)} designs -> {out}")
    if rows and len(failed) == len(rows):  # nothing computed: say so, and never exit 0
        codes = {r.get("point_error_code", EXIT_NUMERICAL) for r in failed}
        print(f"workbench sweep: every sweep point failed ({len(points)} points); the first: {failed[0]['point_error']}",
              file=sys.stderr)
        return EXIT_INPUT if codes == {EXIT_INPUT} else EXIT_NUMERICAL
    return EXIT_OK


def _heat_maps(out: Path, rows: list[dict], fields: list[str], grid: dict[str, list[float]], metric: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    designs = sorted({(r["design"], r["T"]) for r in rows if r.get("design") is not None})
    fig, axes = plt.subplots(1, len(designs), figsize=(4 * len(designs), 3.6), squeeze=False, layout="constrained")
    for ax, (d, T) in zip(axes[0], designs, strict=True):
        Z = np.full((len(grid[fields[1]]), len(grid[fields[0]])), np.nan)
        for r in rows:
            if r.get("design") == d and r.get("T") == T and isinstance(r.get(metric), (int, float)):
                Z[grid[fields[1]].index(r[fields[1]]), grid[fields[0]].index(r[fields[0]])] = r[metric]
        im = ax.imshow(Z, origin="lower", aspect="auto",
                       extent=(min(grid[fields[0]]), max(grid[fields[0]]), min(grid[fields[1]]), max(grid[fields[1]])))
        fig.colorbar(im, ax=ax)
        ax.set(xlabel=fields[0], ylabel=fields[1], title=f"{d}, T = {T:g}: {metric}")
    fig.savefig(out / "heatmap.png", dpi=100)
    plt.close(fig)


# ---------------------------------------------------------------------------- schema
def cmd_schema(args) -> int:
    """Print the JSON Schema of problem files, generated from the operator registry (``problems/schema.json``
    is this output); ``--markdown``: the table of ``[[design]]`` kinds and parameters (``problems/README.md``)."""
    from .problems import design_kinds_markdown, json_schema_text, write_schema_files

    if args.write:
        for path in write_schema_files():
            print(f"wrote {path}")
        return EXIT_OK
    print(design_kinds_markdown() if args.markdown else json_schema_text(), end="")
    return EXIT_OK


# ---------------------------------------------------------------------------- main
def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="workbench", description=__doc__.split("\n\n")[0],
                                 epilog="exit codes: 0 done, 1 an expected value not met (or a --strict failure), 2 bad input,"
                                        " 3 numerical failure, 4 internal error (a bug: please report it; --debug"
                                        f" or {DEBUG_ENV}=1 shows the traceback)",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    from ._version import __version__

    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    ap.add_argument("--debug", action="store_true", help=f"the traceback of an internal error (or {DEBUG_ENV}=1)")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the problems and reports there are")
    c = sub.add_parser("check", help="the stability criteria of a problem's designs")
    c.add_argument("problem", help="a name in problems/ or a path to a TOML file")
    c.add_argument("--json", action="store_true")
    c.add_argument("--strict", action="store_true",
                   help="exit 1 if a design's asymptotic verdict is not 'converges' on the model or a true plant")
    c.add_argument("--no-run", action="store_true", help="the criteria only: no trials (no max |u|)")
    r = sub.add_parser("run", help="run the trials and print the error per trial")
    r.add_argument("problem")
    r.add_argument("--trials", type=int)
    r.add_argument("--design", help="only this design")
    r.add_argument("--T", type=float, help="only this sampling period")
    r.add_argument("--plant", help="run on this plant: model, true plant, or a [[plant_set]] name (default: the true"
                   " plant if declared, else the model)")
    r.add_argument("--json", action="store_true")
    r.add_argument("--quiet", action="store_true")
    st = sub.add_parser("step", help="one update of a designed law from a recorded trial (CSV or NPZ), for hardware")
    st.add_argument("problem")
    st.add_argument("--design", required=True, help="the [[design]] name")
    st.add_argument("--input", required=True, help="u_k: CSV (header row, one column per input, optional t) or NPZ (u)")
    st.add_argument("--error", required=True, help="e_k = y_d - y on the paired grid: CSV or NPZ (e)")
    st.add_argument("--previous-error", help="e_(k-1), for a two-trial law: CSV or NPZ (e_prev)")
    st.add_argument("--out", required=True, help="where u_(k+1) goes: CSV (t and the input's columns) or NPZ (u, t)")
    st.add_argument("--T", type=float, help="the sampling period (one of the problem's; needed when it has several)")
    st.add_argument("--quiet", action="store_true")
    p = sub.add_parser("report", help="build reports into reports/out/ (with an index.html)")
    p.add_argument("names", nargs="*")
    p.add_argument("--all", action="store_true")
    p.add_argument("--out", help="output folder (default reports/out)")
    s = sub.add_parser("sweep", help="a parameter sweep over numeric fields of a problem")
    s.add_argument("problem")
    s.add_argument("--grid", action="append", required=True, help="field=v1,v2,... (repeatable)")
    s.add_argument("--trials", type=int)
    s.add_argument("--workers", type=int, default=None)
    s.add_argument("--scheduler", help="a Dask scheduler address, e.g. tcp://host:8786")
    s.add_argument("--metric", default="final_sup_error", help="heat-map metric (a column of the table)")
    s.add_argument("--out")
    s.add_argument("--quiet", action="store_true")
    sc = sub.add_parser("schema", help="the JSON Schema of problem files (problems/schema.json), or --markdown")
    sc.add_argument("--markdown", action="store_true", help="the table of design kinds and their parameters instead")
    sc.add_argument("--write", action="store_true",
                    help="regenerate problems/schema.json and the design-kinds table of problems/README.md (after a new law)")
    return ap


COMMANDS = {"list": cmd_list, "check": cmd_check, "run": cmd_run, "step": cmd_step, "report": cmd_report,
            "sweep": cmd_sweep, "schema": cmd_schema}


def exit_code(exc: BaseException) -> int:
    """The exit code of an exception that ended a command (the contract of the module docstring).

    ``ArgumentError`` (``ProblemError``, ``DimensionError``, ...) and ``ArgumentTypeError`` are bad input
    (:data:`EXIT_INPUT`, 2); any other ``WorkbenchError`` is a numerical failure (:data:`EXIT_NUMERICAL`, 3);
    everything else is a bug (:data:`EXIT_INTERNAL`, 4): user input that can raise a builtin error is
    converted where it is read, so a builtin ``ValueError``, ``KeyError``, ... reaching here is the
    workbench's fault, never "bad input".
    """
    if isinstance(exc, (ArgumentError, ArgumentTypeError)):
        return EXIT_INPUT
    if isinstance(exc, WorkbenchError):
        return EXIT_NUMERICAL
    return EXIT_INTERNAL


def _debug(args: argparse.Namespace) -> bool:
    return bool(getattr(args, "debug", False)) or os.environ.get(DEBUG_ENV, "") == "1"


def main(argv: list[str] | None = None) -> int:
    """Run a command; returns its exit code (0 done, 1 an expected value not met, 2 bad input, 3 numerical
    failure, 4 internal error: :func:`exit_code`). Argument-syntax errors exit 2 through ``argparse``."""
    args = parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except Exception as exc:  # noqa: BLE001 - every exception gets its code of the contract
        code = exit_code(exc)
        if code == EXIT_INPUT:  # bad input: a problem file, an argument (ProblemError too)
            print(f"workbench {args.command}: {exc}", file=sys.stderr)
        elif code == EXIT_NUMERICAL:  # raised by the computation
            print(f"workbench {args.command}: {type(exc).__name__}: {exc}", file=sys.stderr)
        else:  # a bug: one line and the hint; the traceback only when asked for
            if _debug(args):
                traceback.print_exception(exc, file=sys.stderr)
            text = str(exc).splitlines()[0] if str(exc) else ""
            print(f"workbench {args.command}: internal error {type(exc).__name__}: {text} ({BUG_HINT}"
                  + ("" if _debug(args) else f"; --debug or {DEBUG_ENV}=1 shows the traceback") + ")", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
