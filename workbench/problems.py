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

from .exceptions import WorkbenchError
from .plants import Plant

#: The folder of the problems shipped with the workbench (the repository's ``problems/``).
PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"


class ProblemError(WorkbenchError, ValueError):
    """A problem file is malformed; the message names the file and the field."""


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
