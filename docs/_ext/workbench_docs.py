"""Sphinx directives that generate parts of the user guide from the workbench itself.

* ``.. workbench-design-kinds::`` - one entry per registered learning law (``workbench.operators.registry``):
  the problem file's ``kind``, the class, its summary and the table of the parameters a ``[[design]]`` entry
  can hold (the same rows as ``workbench schema --markdown``, from ``workbench.problems._kind_schemas``).
* ``.. workbench-cli-help::`` - ``workbench --help`` and the help of every subcommand, from the argparse parser
  of :func:`workbench.cli.parser`, as literal blocks.

Both are generated at build time, so a new law (one ``@register``) or a new option appears in the docs
without an edit. Text from the package goes into docutils nodes as text (escaped by the writer); only the
docstring descriptions, which are reStructuredText already, are parsed as inline markup, and a description
that does not parse cleanly is shown as plain text instead.

The pure functions :func:`design_kind_entries` and :func:`cli_help_texts` hold the content; the directives
only turn it into nodes (``tests/unit/test_docs_guide.py`` tests both).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from docutils import nodes
from docutils.parsers.rst import Directive

__version__ = "1.0"

HELP_WIDTH = 80  # columns of the rendered argparse help (fixed: the docs do not depend on the terminal)


@dataclass(frozen=True)
class KindEntry:
    """One registered kind: what the docs show of it."""

    kind: str
    target: str  # the dotted name of the class, for :class:
    summary: str
    code_only: tuple[str, ...]
    file_configurable: bool
    rows: tuple[tuple[str, str, str, str, str], ...]  # (file key, type, default, required, meaning)


_MARKDOWN_CODE = re.compile(r"(?<![`:\w])`([^`\s]+)`(?![`_\w])")


def _rst_code(text: str) -> str:
    """Markdown's inline code (the schema rows are written for ``problems/README.md``) as RST's double backticks;
    roles (``:math:`x```), literals and references are left alone."""
    return _MARKDOWN_CODE.sub(r"``\1``", text)


def design_kind_entries() -> list[KindEntry]:
    """Every registered learning law, in the registry's order, with its problem-file parameters."""
    import workbench
    from workbench.operators import registry
    from workbench.problems import _kind_schemas

    schemas = _kind_schemas()
    out = []
    for kind, cls in registry.all_operators():
        ks = schemas[kind]
        top = getattr(workbench, cls.__name__, None)
        target = f"workbench.{cls.__name__}" if top is cls else f"{cls.__module__}.{cls.__qualname__}"
        rows = tuple((key, tp, default, req, _rst_code(desc)) for key, tp, default, req, desc in ks.rows)
        out.append(KindEntry(kind, target, ks.summary, tuple(ks.code_only), ks.model is not None, rows))
    return out


def cli_help_texts(width: int = HELP_WIDTH) -> list[tuple[str, str]]:
    """``[("workbench", help), ("workbench list", help), ...]``: the parser's help, then each subcommand's."""
    import argparse

    from workbench.cli import parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)  # argparse's HelpFormatter reads the width from shutil.get_terminal_size
    try:
        ap = parser()
        texts = [(ap.prog, ap.format_help())]
        subs = [a for a in ap._actions if isinstance(a, argparse._SubParsersAction)]
        for action in subs:
            for name, sub in action.choices.items():
                texts.append((f"{ap.prog} {name}", sub.format_help()))
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return texts


def _paragraph_from_rst(directive: Directive, text: str) -> nodes.paragraph:
    """``text`` (a docstring's reStructuredText) parsed as inline markup, or as plain text if it does not parse."""
    para = nodes.paragraph()
    if not text:
        return para
    parsed, messages = directive.state.inline_text(text, directive.lineno)
    if messages:
        para += nodes.Text(text)
    else:
        para.extend(parsed)
    return para


def _table(header: list[str], rows: list[list[nodes.Node]], widths: list[int]) -> nodes.table:
    table = nodes.table(classes=["workbench-kinds"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for w in widths:
        group += nodes.colspec(colwidth=w)
    head = nodes.thead()
    group += head
    row = nodes.row()
    for h in header:
        row += nodes.entry("", nodes.paragraph(text=h))
    head += row
    body = nodes.tbody()
    group += body
    for cells in rows:
        row = nodes.row()
        for cell in cells:
            entry = nodes.entry()
            entry += cell
            row += entry
        body += row
    return table


def _literal_paragraph(text: str) -> nodes.paragraph:
    return nodes.paragraph("", "", nodes.literal(text=text))


class DesignKindsDirective(Directive):
    """``.. workbench-design-kinds::``: the design kinds of problem files, from the operator registry."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        result: list[nodes.Node] = []
        entries = design_kind_entries()
        # an overview: kind -> class
        overview = nodes.bullet_list()
        for e in entries:
            ref, messages = self.state.inline_text(f":class:`{e.target}`", self.lineno)
            item = nodes.paragraph("", "", nodes.reference("", "", nodes.literal(text=e.kind),
                                                           refid=nodes.make_id(f"kind-{e.kind}")),
                                   nodes.Text(": "), *ref, *messages)
            overview += nodes.list_item("", item)
        result.append(overview)
        for e in entries:
            section_id = nodes.make_id(f"kind-{e.kind}")
            container = nodes.container(ids=[section_id], classes=["workbench-kind"])
            container += nodes.rubric("", "", nodes.literal(text=f'kind = "{e.kind}"'))
            ref, messages = self.state.inline_text(f"Class :class:`{e.target}`.", self.lineno)
            container += nodes.paragraph("", "", *ref, *messages)
            container += _paragraph_from_rst(self, e.summary)
            if not e.file_configurable:
                container += nodes.paragraph(text="Code only: it needs " + ", ".join(e.code_only)
                                             + ", which a problem file cannot hold.")
            elif e.code_only:
                container += nodes.paragraph(text="Parameters only the API can give (not in files): "
                                             + ", ".join(e.code_only) + ".")
            if e.rows:
                rows = [[_literal_paragraph(key), nodes.paragraph(text=tp), _literal_paragraph(default),
                         nodes.paragraph(text=req), _paragraph_from_rst(self, desc)]
                        for key, tp, default, req, desc in e.rows]
                container += _table(["key", "type", "default", "required", "meaning"], rows, [12, 18, 10, 6, 44])
            else:
                container += nodes.paragraph(text="No parameters a file can set.")
            result.append(container)
        return result


class CliHelpDirective(Directive):
    """``.. workbench-cli-help::``: ``workbench --help`` and every subcommand's help, as literal blocks."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        result: list[nodes.Node] = []
        for title, text in cli_help_texts():
            command = title.split()
            anchor = nodes.make_id("cli-" + ("-".join(command[1:]) or "main"))
            container = nodes.container(ids=[anchor], classes=["workbench-cli"])
            container += nodes.rubric("", "", nodes.literal(text=title + " --help"))
            block = nodes.literal_block(text.rstrip("\n"), text.rstrip("\n"))
            block["language"] = "text"
            container += block
            result.append(container)
        return result


def setup(app):  # noqa: ANN001, ANN201 - Sphinx's extension hook
    app.add_directive("workbench-design-kinds", DesignKindsDirective)
    app.add_directive("workbench-cli-help", CliHelpDirective)
    return {"version": __version__, "parallel_read_safe": True, "parallel_write_safe": True}
