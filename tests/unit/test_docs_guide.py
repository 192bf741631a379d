"""The user guide's generated content and its code.

* The directives of ``docs/_ext/workbench_docs.py`` render every registered design kind (listed here from
  the registry itself, not from the extension's helper) and every subcommand of the CLI (listed from
  ``workbench.cli.COMMANDS``, the dispatch table, not from the parser the extension reads).
* Every ``.. code-block:: python`` of ``docs/*.rst`` and ``docs/guide/*.rst`` runs (the blocks of one page in
  order, in one namespace, as a reader would paste them), and where a block is followed by a
  ``.. code-block:: text`` with ``:caption: Output``, it prints exactly those lines.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import re
import sys
from pathlib import Path

import docutils.nodes
import pytest

DOCS = Path(__file__).resolve().parents[2] / "docs"
EXT = DOCS / "_ext" / "workbench_docs.py"



def _extension():
    spec = importlib.util.spec_from_file_location("workbench_docs_under_test", EXT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


# --- reading the code blocks of a page ------------------------------------------------------------------

_DIRECTIVE = re.compile(r"^(?P<indent>[ \t]*)\.\. code-block::[ \t]*(?P<lang>\S*)[ \t]*$")


def code_blocks(text: str) -> list[tuple[str, str, dict[str, str], int, int]]:
    """``[(language, body, options, first line, end), ...]`` of every ``code-block`` directive of an RST text, in
    order (lines counted from 1; ``end``: the line after the body's last non-blank line)."""
    lines = text.splitlines()
    out = []
    i = 0
    while i < len(lines):
        m = _DIRECTIVE.match(lines[i])
        if not m:
            i += 1
            continue
        start, base = i + 1, len(m["indent"])
        i += 1
        options: dict[str, str] = {}
        while i < len(lines) and re.match(r"^[ \t]+:[\w-]+:", lines[i]) and len(lines[i]) - len(lines[i].lstrip()) > base:
            key, _, value = lines[i].strip()[1:].partition(":")
            options[key] = value.strip()
            i += 1
        body: list[str] = []
        end = i
        while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > base):
            body.append(lines[i])
            i += 1
            if lines[i - 1].strip():
                end = i
        while body and not body[-1].strip():
            body.pop()
        while body and not body[0].strip():
            body.pop(0)
        indent = min((len(b) - len(b.lstrip()) for b in body if b.strip()), default=0)
        out.append((m["lang"], "\n".join(b[indent:] for b in body) + "\n", options, start, end + 1))
    return out


def page_programs(text: str) -> list[tuple[str, str | None, int]]:
    """``[(python code, expected output or None, line), ...]``: a python block and the Output block right after it
    (nothing but blank lines between them)."""
    lines = text.splitlines()
    blocks = code_blocks(text)
    out = []
    for j, (lang, body, _options, line, end) in enumerate(blocks):
        if lang not in ("python", "py", "python3"):
            continue
        expected = None
        if j + 1 < len(blocks):
            nlang, nbody, nopts, nline, _ = blocks[j + 1]
            gap = lines[end - 1:nline - 1]
            if nlang == "text" and nopts.get("caption") == "Output" and not any(g.strip() for g in gap):
                expected = nbody
        out.append((body, expected, line))
    return out


def test_code_block_reader_finds_blocks_and_outputs():
    text = (".. code-block:: python\n\n   x = 1\n\n   print(x + 1)\n\n.. code-block:: text\n   :caption: Output\n\n   2\n\n"
            "Prose.\n\n.. code-block:: python\n\n   print('a')\n\nProse between.\n\n"
            ".. code-block:: text\n   :caption: Output\n\n   a\n")
    programs = page_programs(text)
    assert [p[0] for p in programs] == ["x = 1\n\nprint(x + 1)\n", "print('a')\n"]
    assert programs[0][1] == "2\n"
    assert programs[1][1] is None  # prose between: not this block's output


PAGES = sorted(DOCS.glob("*.rst")) + sorted((DOCS / "guide").glob("*.rst"))


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_python_blocks_run_and_print_their_output(page, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)  # a block that writes files writes them here
    namespace: dict = {"__name__": "__docs__"}
    for code, expected, line in page_programs(page.read_text()):
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            exec(compile(code, f"{page.name}:{line}", "exec"), namespace)  # noqa: S102 - our own docs
        if expected is not None:
            got = [s.rstrip() for s in buffer.getvalue().rstrip("\n").splitlines()]
            want = [s.rstrip() for s in expected.rstrip("\n").splitlines()]
            assert got == want, f"{page.name}, the block at line {line} printed\n" + "\n".join(got)


def test_the_guide_has_python_blocks_with_outputs():
    """The check above is not vacuous: the pages have blocks, and some show their output."""
    programs = [p for page in PAGES for p in page_programs(page.read_text())]
    assert len(programs) >= 5
    assert sum(p[1] is not None for p in programs) >= 3


# --- the directives -------------------------------------------------------------------------------------


def _render(directive_name: str):
    """The directive's output in a plain docutils document (the extension's directives and stubs of Sphinx's
    roles registered for the call only; docutils' registries restored afterwards)."""
    from docutils.core import publish_doctree
    from docutils.parsers.rst import directives, roles

    ext = _extension()

    def _stub_role(name, rawtext, text, lineno, inliner, options=None, content=None):
        return [docutils.nodes.literal(rawtext, text.lstrip("~"))], []

    saved = dict(directives._directives), dict(roles._roles)
    try:
        directives.register_directive("workbench-design-kinds", ext.DesignKindsDirective)
        directives.register_directive("workbench-cli-help", ext.CliHelpDirective)
        for role in ("class", "func", "meth", "data", "mod", "attr"):
            roles.register_local_role(role, _stub_role)
        return publish_doctree(f".. {directive_name}::\n", settings_overrides={"report_level": 5, "halt_level": 5})
    finally:
        directives._directives.clear()
        directives._directives.update(saved[0])
        roles._roles.clear()
        roles._roles.update(saved[1])


def test_design_kinds_directive_lists_every_registered_kind():
    from workbench.operators import registry

    kinds = [k for k, _ in registry.all_operators()]
    assert len(kinds) >= 20
    doc = _render("workbench-design-kinds")
    text = doc.astext()
    ids = {i for node in doc.findall() if hasattr(node, "get") for i in node.get("ids", [])}
    for kind in kinds:
        assert f'kind = "{kind}"' in text, kind
        assert docutils.nodes.make_id(f"kind-{kind}") in ids, kind
    # and every parameter a file can write, under the key the file writes (PType's gain is "p")
    ptype = text.split('kind = "PType"', 1)[1].split("kind = ", 1)[0]
    assert "p" in ptype.split() and "q_filter" in ptype


def test_design_kind_entries_match_the_registry_and_the_file_keys():
    from workbench.operators import registry
    from workbench.problems import PARAMETER_ALIASES, design_model

    entries = {e.kind: e for e in _extension().design_kind_entries()}
    assert set(entries) == set(registry.OPERATORS) | {k for k, _ in registry.all_operators()}
    for kind, entry in entries.items():
        if entry.file_configurable:  # the rows are the pydantic model's fields, under their aliases
            fields = design_model(kind).model_fields
            keys = {f.alias or name for name, f in fields.items() if name not in ("kind", "name")}
            assert {row[0] for row in entry.rows} == keys, kind
    assert PARAMETER_ALIASES["PType"]["gain"] == "p"
    assert "p" in {row[0] for row in entries["PType"].rows}


def test_markdown_code_becomes_rst_literals_and_roles_stay():
    ext = _extension()
    assert ext._rst_code("(the constructor's `gain`)") == "(the constructor's ``gain``)"
    for kept in (":math:`x`", "``a``", "`link`_", ":class:`~workbench.PType`"):
        assert ext._rst_code(kept) == kept
    ptype = {e.kind: e for e in ext.design_kind_entries()}["PType"]
    assert any("``gain``" in row[4] for row in ptype.rows)


def test_cli_help_directive_shows_every_subcommand():
    from workbench.cli import COMMANDS

    assert set(COMMANDS) >= {"list", "check", "run", "step", "report", "sweep", "schema"}
    texts = dict(_extension().cli_help_texts())
    assert "workbench" in texts and "usage: workbench" in texts["workbench"]
    for name in COMMANDS:
        assert f"workbench {name}" in texts, name
        assert texts[f"workbench {name}"].startswith(f"usage: workbench {name}"), name
    assert "--scheduler" in texts["workbench sweep"] and "--strict" in texts["workbench check"]
    text = _render("workbench-cli-help").astext()
    for name in COMMANDS:
        assert f"workbench {name} --help" in text and f"usage: workbench {name}" in text, name


def test_cli_help_width_is_fixed():
    ext = _extension()
    narrow, wide = dict(ext.cli_help_texts(width=60)), dict(ext.cli_help_texts(width=100))
    assert narrow["workbench sweep"] != wide["workbench sweep"]  # the width is the one given, not the terminal's
    assert ext.cli_help_texts(width=100) == ext.cli_help_texts(width=100)


def test_the_first_design_against_its_closed_forms():
    """The numbers the getting-started page derives by hand: G(z) = b / (z - a), a = exp(-T / tau), b = 1 - a;
    the P-type map's diagonal 1 - b (spectral radius) and |1 - HG| at the Nyquist frequency 1 - b / (1 + a)."""
    import numpy as np

    import workbench as wb

    a = np.exp(-0.01 / 0.1)
    b = 1 - a
    plant = wb.Plant.from_tf([1.0], [0.1, 1.0]).discretize(0.01)
    trial = wb.lift(plant, N=100)
    law = wb.PType(gain=1.0).design(trial)
    lc = wb.lifted_criteria(trial.G, *law.lifted_matrices())
    assert abs(lc.spectral_radius - (1 - b)) < 1e-12
    assert abs(wb.learning_criterion(plant, law.filter_).value - (1 - b / (1 + a))) < 1e-8
    # the true plant of the concepts page: the diagonal 1 - 2.5 (1 - exp(-T / 0.13)), below 1 in magnitude
    true = wb.Plant.from_tf([2.5], [0.13, 1.0]).discretize(0.01)
    lc_true = wb.lifted_criteria(wb.lift(true, 100).G, *law.lifted_matrices())
    assert abs(lc_true.spectral_radius - abs(1 - 2.5 * (1 - np.exp(-0.01 / 0.13)))) < 1e-12
