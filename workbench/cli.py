"""The command line: ``workbench list | check | run | report | sweep | schema`` (also ``python -m workbench``).

Exit codes, for scripts:

* 0 - done (for ``check``: every ``[expected]`` value met);
* 1 - ``check`` ran but an ``[expected]`` value is not met (or, with ``--strict``, a design does not
  meet its convergence criteria);
* 2 - bad input: an unknown problem or report, a malformed problem file (an unstable sampled plant
  included: the criteria need a stable one), bad arguments;
* 3 - a numerical failure raised by the computation (a solver that did not return an optimum, ...).

Progress bars go to stderr, only when it is a terminal, and never with ``--quiet``.
"""

from __future__ import annotations

import argparse
import copy
import csv
import importlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ArgumentError, ArgumentTypeError, WorkbenchError
from .problems import PROBLEMS_DIR, Problem, ProblemError, known_problems, load_problem, parse_problem

__all__ = [
    "EXIT_FAILED", "EXIT_INPUT", "EXIT_NUMERICAL", "EXIT_OK", "main", "parser", "sweep_point",
]

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_NUMERICAL = 0, 1, 2, 3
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
    for key, exp in problem.expected.items():
        design, _, field = key.rpartition(".")
        hits = [r for r in rows if r.get("design") == design and field in r] if design else \
            [r for r in rows if field in r][:1]
        if not hits:
            bad.append(f"{key}: no such design/field in the check")
            continue
        for r in hits:
            got = r[field]
            got = float(got) if got is not None else float("nan")
            if not exp.check(got):
                bad.append(f"{key} at T = {r.get('T')}: got {got:.6g}, expected {exp.value:.6g} +- {exp.tol:g}"
                           f" ({exp.source})")
    return bad


def check_rows(problem: Problem) -> list[dict]:
    """The criteria of a problem's designs; study problems through their study's ``check`` (the registry
    :data:`workbench.studies.STUDIES`: the study whose ``problems`` name it, or the file's ``[problem] report``)."""
    if problem.designs:
        from .designs import check_case, design_cases

        return [check_case(c) for c in design_cases(problem)]
    studies = _reports_module()
    study = studies.study_for_problem(problem.name) or studies.STUDIES.get(problem.spec.problem.report or "")
    if study is None:
        raise ProblemError(f"{problem.path}: a study problem without [[design]] entries that no study covers"
                           f" (workbench.studies.STUDIES: {', '.join(studies.report_names())})")
    return study.check(problem)


def cmd_check(args) -> int:
    problem = load_problem(args.problem)
    rows = check_rows(problem)
    bad = _expected_failures(problem, rows)
    if args.json:
        print(json.dumps({"problem": problem.name, "rows": rows, "expected_failures": bad}, default=float, indent=2))
    else:
        keys = [k for k in rows[0] if not k.endswith("_error")] if rows else []
        print(_table(keys, [[r.get(k) for k in keys] for r in rows]))
        for b in bad:
            print(f"expected value not met: {b}", file=sys.stderr)
    if bad:
        return EXIT_FAILED
    if args.strict and any(r.get("converges") is False for r in rows):
        return EXIT_FAILED
    return EXIT_OK


# ---------------------------------------------------------------------------- run
def cmd_run(args) -> int:
    """Run the trials of a problem's designs (periods, trial counts and laws from the typed problem)."""
    from .designs import design_cases, run_case

    problem = load_problem(args.problem)
    T = None
    if args.T is not None:
        T = next((t for t in problem.periods if abs(args.T - t) <= 1e-12 * t), None)
        if T is None:
            raise ProblemError(f"{problem.path}: --T {args.T} is not one of the problem's periods {problem.periods}")
    if args.trials is not None and args.trials < 1:
        print(f"workbench run: --trials must be a positive integer; got {args.trials}", file=sys.stderr)
        return EXIT_INPUT
    n = args.trials or problem.n_trials
    out = []
    for case in design_cases(problem, T=T, design=args.design):
        h = run_case(case, n, progress=_progress(args))
        out.append({"design": case.name, "T": case.T, "N": case.lifted.N, "sup_error": h.sup_error.tolist(),
                    "l2_error": h.l2_error.tolist(), "diverged_at": h.diverged_at})
    if args.json:
        print(json.dumps({"problem": problem.name, "trials": n, "runs": out}, indent=2))
        return EXIT_OK
    for r in out:
        print(f"\n{r['design']}  (T = {r['T']:g} s, N = {r['N']})" + (
            f"  diverged at trial {r['diverged_at'] + 1}" if r["diverged_at"] is not None else ""))
        print(_table(["trial", "sup |e|", "||e||_2"],
                     [[k + 1, s, l2] for k, (s, l2) in enumerate(zip(r["sup_error"], r["l2_error"], strict=True))]))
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
    grid = {}
    for spec in specs:
        field, sep, values = spec.partition("=")
        if not sep or not field or not values:
            raise ArgumentError(f"--grid expects field=v1,v2,...; got {spec!r}")
        try:
            grid[field] = [float(v) for v in values.split(",") if v.strip()]
        except ValueError as exc:
            raise ArgumentError(f"--grid {field}: the values must be numbers; got {values!r}") from exc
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
    """One sweep point: the check and the final error of every design (module level: picklable)."""
    from .designs import check_case, design_cases, run_case

    path, overrides, n_trials = task
    rows = []
    try:
        problem = with_overrides(load_problem(path), overrides)
        n = n_trials or problem.n_trials  # an overridden n_trials counts
        cases = design_cases(problem)
    except WorkbenchError as exc:  # one bad point must not lose the others
        return [{**overrides, "design": None, "point_error": str(exc)}]
    for case in cases:
        try:
            row = {**overrides, **check_case(case)}
        except WorkbenchError as exc:
            rows.append({**overrides, "design": case.name, "T": case.T, "point_error": str(exc)})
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
    out = Path(args.out) if args.out else OUT_DIR / "sweeps" / problem.name
    out.mkdir(parents=True, exist_ok=True)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "sweep.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    (out / "sweep.json").write_text(json.dumps({"problem": problem.name, "grid": grid, "rows": rows}, indent=2,
                                               default=float) + "\n")
    if len(fields) == 2:
        _heat_maps(out, rows, fields, grid, args.metric)
    print(f"sweep: {len(points)} points x {len(rows) // max(len(points), 1)} designs -> {out}")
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
            if r.get("design") == d and r.get("T") == T and r.get(metric) is not None:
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
                                 epilog="exit codes: 0 done, 1 an expected value not met, 2 bad input, 3 numerical failure",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    from ._version import __version__

    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the problems and reports there are")
    c = sub.add_parser("check", help="the stability criteria of a problem's designs")
    c.add_argument("problem", help="a name in problems/ or a path to a TOML file")
    c.add_argument("--json", action="store_true")
    c.add_argument("--strict", action="store_true", help="exit 1 if a design does not meet its criteria")
    r = sub.add_parser("run", help="run the trials and print the error per trial")
    r.add_argument("problem")
    r.add_argument("--trials", type=int)
    r.add_argument("--design", help="only this design")
    r.add_argument("--T", type=float, help="only this sampling period")
    r.add_argument("--json", action="store_true")
    r.add_argument("--quiet", action="store_true")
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


COMMANDS = {"list": cmd_list, "check": cmd_check, "run": cmd_run, "report": cmd_report, "sweep": cmd_sweep,
            "schema": cmd_schema}


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except (ArgumentError, ArgumentTypeError) as exc:  # bad input: a problem file, an argument (ProblemError too)
        print(f"workbench {args.command}: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except WorkbenchError as exc:  # raised by the computation: numerical
        print(f"workbench {args.command}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_NUMERICAL
    except (ValueError, TypeError) as exc:  # our own argument checks
        print(f"workbench {args.command}: {exc}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())
