"""Issue 13, section 6: the problem loader fuzzed with hypothesis.

Random TOML trees (tables, keys, nested arrays, numbers including nan and inf, strings, booleans),
random mutations of the shipped problem files (a value replaced, a key deleted or added, the text cut
or a byte changed) are written to a temporary file and loaded. The loader must either return a
:class:`~workbench.problems.Problem` or refuse the file with the workbench's bad-input error
(``ProblemError`` / ``ArgumentError``) whose message names the file; anything else (a ``KeyError``, a
``TypeError``, a recursion error, ...) is a bug. ``HYPOTHESIS_PROFILE=thorough`` runs ten times as many
examples (tests/conftest.py).
"""

from __future__ import annotations

import json
import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from workbench.exceptions import ArgumentError
from workbench.problems import PROBLEMS_DIR, Problem, ProblemError, load_problem

SHIPPED = sorted(PROBLEMS_DIR.glob("*.toml"))
SHIPPED_DATA = {p.name: tomllib.loads(p.read_text()) for p in SHIPPED}
SHIPPED_TEXT = {p.name: p.read_text() for p in SHIPPED}

def _keys(tree: Any) -> set[str]:
    """Every key of a TOML tree, at any depth."""
    if isinstance(tree, dict):
        return set(tree) | {k for v in tree.values() for k in _keys(v)}
    if isinstance(tree, list):
        return {k for v in tree for k in _keys(v)}
    return set()


# the keys the loader knows, so that random trees reach past the first "unknown table" check
KEYS = sorted(set().union(*(_keys(d) for d in SHIPPED_DATA.values())))


# ---------------------------------------------------------------------------- a small TOML writer
def _toml_value(v: Any) -> str:
    """One TOML value, inline (tables as inline tables, so a whole document is ``key = value`` lines)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string (\\uXXXX escapes included)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise AssertionError(f"no TOML for {type(v).__name__}")  # the strategies make only the above


def toml_text(tree: dict[str, Any]) -> str:
    return "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in tree.items())


def test_the_writer_round_trips_every_shipped_file():
    for name, data in SHIPPED_DATA.items():
        assert tomllib.loads(toml_text(data)) == data, name


# ---------------------------------------------------------------------------- strategies
SAFE_TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=20)
KEY = st.one_of(st.sampled_from(KEYS), SAFE_TEXT.filter(bool))
SCALAR = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**63), 2**63 - 1),
    st.sampled_from([0.0, -1.0, 1e-300, 1e300, 1e308, 2.5, 1, 0, -1, 10**9]), st.booleans(), SAFE_TEXT,
    st.sampled_from(KEYS),
)
VALUE = st.recursive(
    SCALAR,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(KEY, inner, max_size=4)),
    max_leaves=12,
)
TREE = st.dictionaries(KEY, VALUE, max_size=6)


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path to a value of a TOML tree (dict keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, prefix + (i,))
    return out


@st.composite
def mutated_shipped(draw) -> dict[str, Any]:
    """A shipped file's tree with one to three values replaced, keys deleted or keys added."""
    tree = json.loads(json.dumps(SHIPPED_DATA[draw(st.sampled_from(sorted(SHIPPED_DATA)))]))  # a deep copy
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(tree)
        path = draw(st.sampled_from(paths))
        parent = tree
        for step in path[:-1]:
            parent = parent[step]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(VALUE)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(KEY)] = draw(VALUE)
        else:
            parent.append(draw(VALUE))
    return tree


@st.composite
def mangled_text(draw) -> str:
    """A shipped file's text cut short, or with one character changed or deleted."""
    text = SHIPPED_TEXT[draw(st.sampled_from(sorted(SHIPPED_TEXT)))]
    i = draw(st.integers(0, len(text) - 1))
    action = draw(st.sampled_from(["cut", "change", "delete"]))
    if action == "cut":
        return text[:i]
    if action == "delete":
        return text[:i] + text[i + 1:]
    return text[:i] + draw(st.sampled_from(list("[]{}=\"'#,.0123456789-+e\n x"))) + text[i + 1:]


# ---------------------------------------------------------------------------- the property
def _loads_or_refuses(text: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.toml"
        path.write_text(text)
        try:
            problem = load_problem(path)
        except ProblemError as exc:
            assert str(path) in str(exc), f"the message does not name the file: {exc}"
            return
        except ArgumentError:
            return
        assert isinstance(problem, Problem)


@given(TREE)
def test_random_trees_load_or_are_refused(tree):
    _loads_or_refuses(toml_text(tree))


@given(mutated_shipped())
def test_mutated_shipped_files_load_or_are_refused(tree):
    _loads_or_refuses(toml_text(tree))


@given(mangled_text())
def test_mangled_shipped_text_loads_or_is_refused(text):
    _loads_or_refuses(text)


@pytest.mark.parametrize("name", sorted(SHIPPED_DATA))
def test_every_shipped_file_loads_through_the_writer(tmp_path, name):
    path = tmp_path / name
    path.write_text(toml_text(SHIPPED_DATA[name]))
    assert load_problem(path).name == load_problem(PROBLEMS_DIR / name).name
