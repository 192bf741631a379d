"""Problems are data: one TOML file per studied problem, every value with its source.

A problem file holds the plant, the trial, the reference, the operator settings and an
``[expected]`` table; a ``[sources]`` table gives, for every number in the file, where it comes
from (``"paper, eq. (21)"``, ``"Table 3"``, or ``"assumed: ..."``). The loader refuses a file with
a number of unknown origin, a non-finite number, or a malformed ``[expected]`` entry, and names
the file and the field. Nonlinear dynamics stay in code; a file holds only their constants.

Layout (see ``problems/README.md``)::

    [problem]    name, title, paper          (strings)
    [plant]      A, B, C[, D][, dt]  or  num, den[, dt]
    [...]        any further tables of numbers, strings, booleans and arrays
    [expected]   key = {value = ..., tol = ..., source = "..."}
    [sources]    "table.key" = "where it comes from"   (one per number outside [expected])
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import (
    ProblemError,  # noqa: F401 - re-exported
    WorkbenchError,
)
from .plants import Plant

#: The folder of the problems shipped with the workbench: the repository's ``problems/`` in the clone,
#: the wheel's copy once installed (:func:`workbench._resources.problems_dir`).
PROBLEMS_DIR = __import__("workbench._resources", fromlist=["problems_dir"]).problems_dir()


@dataclass(frozen=True)
class Expected:
    """An expected value with its tolerance and its source."""

    value: float
    tol: float
    source: str

    def check(self, got: float) -> bool:
        """``|got - value| <= tol``."""
        return abs(got - self.value) <= self.tol


@dataclass(frozen=True, eq=False)
class Problem:
    """A loaded and validated problem file."""

    name: str
    path: Path
    data: Mapping[str, Any]
    sources: Mapping[str, str]
    expected: Mapping[str, Expected]

    def get(self, dotted: str, default: Any = ...) -> Any:
        """The value at ``"table.key"`` (``default`` if given and missing, else ``ProblemError``)."""
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, Mapping) or part not in node:
                if default is not ...:
                    return default
                raise ProblemError(f"{self.path}: missing field {dotted!r}")
            node = node[part]
        return node

    def source(self, dotted: str) -> str:
        """Where the value at ``dotted`` comes from."""
        return self.sources.get(dotted, "")

    def plant(self, table: str = "plant") -> Plant:
        """The plant of table ``table``: ``A, B, C[, D]`` or ``num, den``, with optional ``dt``."""
        spec = self.get(table)
        dt = spec.get("dt")
        try:
            if "A" in spec:
                return Plant.from_ss(spec["A"], spec["B"], spec["C"], spec.get("D"), dt=dt, name=self.name)
            if "num" in spec and "den" in spec:
                return Plant.from_tf(spec["num"], spec["den"], dt=dt, name=self.name)
        except WorkbenchError as exc:
            raise ProblemError(f"{self.path}: [{table}] does not define a valid plant: {exc}") from exc
        raise ProblemError(f"{self.path}: [{table}] needs A, B, C (state space) or num, den (transfer function)")

    def array(self, dotted: str) -> np.ndarray:
        """A numeric field as a float array."""
        return np.asarray(self.get(dotted), dtype=float)


def _leaves(node: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            yield from _leaves(v, key + ".")
        else:
            yield key, v


def _numbers(value: Any) -> Iterator[float]:
    if isinstance(value, bool) or isinstance(value, str):
        return
    if isinstance(value, (int, float)):
        yield float(value)
    elif isinstance(value, list):
        for v in value:
            yield from _numbers(v)



# ---------------------------------------------------------------------------- the schema
def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _pos(x: Any) -> bool:
    return _is_num(x) and x > 0


def _posint(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and x > 0


def _numlist(x: Any) -> bool:
    return isinstance(x, list) and len(x) > 0 and all(_is_num(v) or _numlist(v) for v in x)


def _matrix(x: Any) -> bool:
    return isinstance(x, list) and len(x) > 0 and all(isinstance(r, list) and r and all(_is_num(v) for v in r) for r in x)


def _strlist(x: Any) -> bool:
    return isinstance(x, list) and all(isinstance(v, str) for v in x)


def _pos_or_list(x: Any) -> bool:
    return _pos(x) or (isinstance(x, list) and len(x) > 0 and all(_pos(v) for v in x))


def _bounds(x: Any) -> bool:
    return isinstance(x, list) and len(x) == 2 and all(_is_num(v) for v in x) and x[0] <= x[1]


def _weight(x: Any) -> bool:
    return (_is_num(x) and x >= 0) or _numlist(x)


#: field -> (check, what is expected) for the standard tables; other tables must be declared in
#: ``[problem] extensions`` (study-specific constants, checked only for finite numbers and sources).
_Check = tuple[Any, str]
TABLES: dict[str, dict[str, _Check]] = {
    "problem": {"name": (lambda x: isinstance(x, str) and bool(x), "a non-empty string"),
                "title": (lambda x: isinstance(x, str), "a string"), "paper": (lambda x: isinstance(x, str), "a string"),
                "report": (lambda x: isinstance(x, str), "a report module name"),
                "extensions": (_strlist, "a list of table names")},
    "plant": {"A": (_matrix, "a matrix (list of rows)"), "B": (_matrix, "a matrix"), "C": (_matrix, "a matrix"),
              "D": (_matrix, "a matrix"), "num": (_numlist, "a list of coefficients"),
              "den": (_numlist, "a list of coefficients"), "dt": (_pos, "a positive number (s)")},
    "sampling": {"T": (_pos_or_list, "a positive number or a list of them (s)"),
                 "sweep": (lambda x: isinstance(x, list) and len(x) == 3 and all(_pos(v) for v in x),
                           "[start, stop, points]")},
    "trial": {"duration": (_pos, "a positive number (s)"), "N": (_posint, "a positive integer"),
              "n_trials": (_posint, "a positive integer"), "grid": (_pos, "a positive number (s)")},
    "reference": {"kind": (lambda x: x in ("polynomial", "sinusoid", "step"), "'polynomial', 'sinusoid' or 'step'"),
                  "coefficients": (_numlist, "a list of coefficients, highest power first"),
                  "amplitude": (_is_num, "a number"), "frequency": (_pos, "a positive number (Hz)"),
                  "phase": (_is_num, "a number (rad)"), "value": (_is_num, "a number")},
}

_COMMON_DESIGN = {"name": (lambda x: isinstance(x, str) and bool(x), "a non-empty string"),
                  "kind": (lambda x: isinstance(x, str), "a design kind")}
#: kind -> its parameters (see problems/README.md)
DESIGNS: dict[str, dict[str, _Check]] = {
    "PType": {"p": (_is_num, "a number")},
    "DType": {"d": (_is_num, "a number")},
    "PDType": {"p": (_is_num, "a number"), "d": (_is_num, "a number")},
    "KimBien": {"gamma": (_is_num, "a number"), "lam": (_is_num, "a number"), "phi": (_is_num, "a number"),
                "theta": (_is_num, "a number"),
                "time": (lambda x: x in ("discrete", "continuous"), "'discrete' or 'continuous'")},
    "NormOptimal": {"Q": (_weight, "a weight >= 0 or a list"), "R": (_weight, "a weight > 0 or a list"),
                    "bounds": (_bounds, "[lower, upper]"), "rate_bounds": (_bounds, "[lower, upper]")},
    "ModelInverse": {"rho": (lambda x: _is_num(x) and x >= 0, "a number >= 0"), "gain": (_pos, "a positive number")},
    "OptimalFilter": {"n_causal": (lambda x: isinstance(x, int) and x >= 0, "an integer >= 0"),
                      "n_noncausal": (lambda x: isinstance(x, int) and x >= 0, "an integer >= 0"),
                      "n_grid": (_posint, "a positive integer")},
    "Filter": {"num": (_numlist, "a list of coefficients in z"), "den": (_numlist, "a list of coefficients in z")},
}
_REQUIRED_DESIGN = {"PType": {"p"}, "DType": {"d"}, "PDType": {"p", "d"}, "KimBien": {"gamma", "lam", "phi", "theta"},
                    "Filter": {"num", "den"}, "OptimalFilter": {"n_causal", "n_noncausal"}}


def _describe(x: Any) -> str:
    return f"{x!r} ({type(x).__name__})"


def validate_schema(path: Path, data: Mapping[str, Any]) -> None:
    """Check every field of the standard tables, the designs and the declared extensions.

    Raises ``ProblemError`` naming the file, the field, what was expected and what was found.
    """
    ext = data.get("problem", {}).get("extensions", [])
    if not _strlist(ext):
        raise ProblemError(f"{path}: [problem] extensions must be a list of table names; found {_describe(ext)}")
    known = set(TABLES) | {"design", "expected", "sources"} | set(ext)
    for table, body in data.items():
        if table not in known:
            raise ProblemError(
                f"{path}: unknown table [{table}]; the standard tables are {sorted(TABLES | {'design': 0})}, plus"
                f" [expected] and [sources]; declare study-specific tables in [problem] extensions"
            )
        if table in TABLES:
            if not isinstance(body, Mapping):
                raise ProblemError(f"{path}: [{table}] must be a table; found {_describe(body)}")
            for key, value in body.items():
                if key not in TABLES[table]:
                    raise ProblemError(f"{path}: unknown key {table}.{key}; expected one of {sorted(TABLES[table])}")
                check, what = TABLES[table][key]
                if not check(value):
                    raise ProblemError(f"{path}: {table}.{key} must be {what}; found {_describe(value)}")
    plant = data.get("plant")
    if plant is not None and not ({"A", "B", "C"} <= set(plant) or {"num", "den"} <= set(plant)):
        raise ProblemError(f"{path}: [plant] needs A, B, C (state space) or num, den (transfer function);"
                           f" found keys {sorted(plant)}")
    designs = data.get("design", [])
    if not isinstance(designs, list) or not all(isinstance(d, Mapping) for d in designs):
        raise ProblemError(f"{path}: design must be an array of tables ([[design]]); found {_describe(designs)}")
    names = set()
    for i, d in enumerate(designs):
        where = f"design[{i}]" + (f" {d.get('name')!r}" if isinstance(d.get("name"), str) else "")
        for key in ("name", "kind"):
            if key not in d:
                raise ProblemError(f"{path}: {where} is missing {key!r}")
        kind = d["kind"]
        if kind not in DESIGNS:
            raise ProblemError(f"{path}: {where}: unknown kind {kind!r}; expected one of {sorted(DESIGNS)}")
        if d["name"] in names:
            raise ProblemError(f"{path}: {where}: the name {d['name']!r} is used twice")
        names.add(d["name"])
        spec = {**_COMMON_DESIGN, **DESIGNS[kind]}
        for key, value in d.items():
            if key not in spec:
                raise ProblemError(f"{path}: {where}: unknown key {key!r} for a {kind}; expected one of {sorted(spec)}")
            check, what = spec[key]
            if not check(value):
                raise ProblemError(f"{path}: {where}.{key} must be {what}; found {_describe(value)}")
        missing = _REQUIRED_DESIGN.get(kind, set()) - set(d)
        if missing:
            raise ProblemError(f"{path}: {where}: a {kind} needs {sorted(missing)}")
    if designs:
        for table in ("plant", "trial", "reference"):
            if table not in data:
                raise ProblemError(f"{path}: a problem with [[design]] entries needs a [{table}] table")
        if not ("duration" in data["trial"] or "N" in data["trial"]):
            raise ProblemError(f"{path}: [trial] needs duration (s) or N (samples)")
        if "dt" not in data["plant"] and "T" not in data.get("sampling", {}):
            raise ProblemError(f"{path}: a continuous [plant] needs [sampling] T (or give the plant's dt)")
        if data["reference"].get("kind") is None:
            raise ProblemError(f"{path}: [reference] needs kind")


def known_problems() -> list[str]:
    """Names of the problem files shipped in ``problems/``."""
    return sorted(p.stem for p in PROBLEMS_DIR.glob("*.toml"))


def load_problem(name_or_path: str | Path) -> Problem:
    """Load and validate a problem: a name in ``problems/`` (``"kim_bien"``) or a path to a TOML file."""
    p = Path(name_or_path)
    if p.suffix != ".toml":
        p = PROBLEMS_DIR / f"{name_or_path}.toml"
    if not p.is_file():
        raise ProblemError(f"no problem file {str(p)!r}; known problems: {', '.join(known_problems())}")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"{p}: not valid TOML: {exc}") from exc
    for table in ("problem", "sources"):
        if not isinstance(data.get(table), Mapping):
            raise ProblemError(f"{p}: missing table [{table}]")
    validate_schema(p, data)
    name = data["problem"].get("name")
    if not isinstance(name, str) or not name:
        raise ProblemError(f"{p}: [problem] name must be a non-empty string; got {name!r}")
    sources = data["sources"]
    for k, v in sources.items():
        if not isinstance(v, str) or not v.strip():
            raise ProblemError(f"{p}: [sources] {k!r} must be a non-empty string; got {v!r}")
    expected: dict[str, Expected] = {}
    for k, v in data.get("expected", {}).items():
        if not isinstance(v, Mapping) or set(v) - {"value", "tol", "source"} or not {"value", "source"} <= set(v):
            raise ProblemError(
                f"{p}: [expected] {k!r} must be a table {{value = ..., tol = ..., source = \"...\"}}; got {v!r}"
            )
        val, tol = v["value"], v.get("tol", 0.0)
        for field, x in (("value", val), ("tol", tol)):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ProblemError(f"{p}: [expected] {k}.{field} must be a finite number; got {x!r}")
        if tol < 0:
            raise ProblemError(f"{p}: [expected] {k}.tol must be >= 0; got {tol}")
        expected[k] = Expected(float(val), float(tol), str(v["source"]))
    missing = []
    for key, value in _leaves({k: v for k, v in data.items() if k not in ("sources", "expected", "problem")}):
        nums = list(_numbers(value))
        for x in nums:
            if not math.isfinite(x):
                raise ProblemError(f"{p}: field {key!r} holds a non-finite number ({x})")
        if nums and key not in sources and key.rsplit(".", 1)[0] not in sources:
            missing.append(key)
    if missing:
        raise ProblemError(
            f"{p}: every number needs its source in [sources] (paper, table, figure or \"assumed: ...\");"
            f" missing for: {', '.join(missing)}"
        )
    return Problem(name=name, path=p, data=data, sources=dict(sources), expected=expected)
