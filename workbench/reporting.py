"""Design reports: ``report.md``, ``index.html``, PNG figures and ``numbers.json`` under ``reports/out/<name>/``.

A report is a deterministic function of its problem file and the workbench version: no time
stamps, fixed seeds, and the versions of Python, the workbench and its numerical libraries
recorded beside the numbers. ``index.html`` is the same content rendered to a self-contained
HTML page (figures embedded as data URIs), and :func:`write_index` writes a top-level
``index.html`` linking every report found under an output root (that page, and only that page,
shows when each report was written).
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import mimetypes
import platform
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any
from urllib.parse import quote, unquote, urlsplit

import markdown as _markdown
import numpy as np
from markdown.extensions import Extension
from markdown.preprocessors import Preprocessor
from markdown.treeprocessors import Treeprocessor

__all__ = [
    "OUT_DIR", "Report", "markdown_table", "render_html", "versions", "write_index",
]

#: Where reports go unless told otherwise: the repository's ``reports/out`` in the clone, ``reports/out``
#: in the working directory once installed (:func:`workbench._resources.reports_out_dir`).
OUT_DIR = __import__("workbench._resources", fromlist=["reports_out_dir"]).reports_out_dir()

_PACKAGES = ("workbench", "numpy", "scipy", "control", "slycot", "cvxpy", "clarabel", "casadi", "matplotlib")


def versions() -> dict[str, str]:
    """Versions of Python and of the packages the numbers depend on."""
    from ._version import __version__  # the code that ran (the distribution is called ilc-workbench)

    out = {"python": platform.python_version(), "workbench": __version__}
    for name in _PACKAGES[1:]:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else str(v)  # JSON has no inf/nan
    if isinstance(x, complex):
        return {"re": x.real, "im": x.imag}
    return x


def markdown_table(header: list[str], rows: list[list[Any]], fmt: str = ".4g") -> str:
    """A GitHub-flavoured markdown table; floats formatted with ``fmt``."""

    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return format(float(v), fmt)
        return str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(h.replace("|", "\\|") for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


#: The inline style sheet of the HTML pages (kept small: the pages must stand alone).
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; line-height: 1.45;
       max-width: 60em; margin: 2em auto; padding: 0 1em; color: #1a1a1a; background: #fff; }
h1 { border-bottom: 2px solid #ccc; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #ddd; padding-bottom: .1em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 1em 0; font-size: .92em; }
th, td { border: 1px solid #bbb; padding: .25em .6em; text-align: left; }
th { background: #eef1f5; }
tr:nth-child(even) td { background: #f8f9fb; }
img { max-width: 100%; height: auto; display: block; margin: 1em 0 .3em; }
code { background: #f3f3f3; padding: 0 .2em; border-radius: 3px; }
pre code { display: block; padding: .6em; overflow-x: auto; }
footer { margin-top: 2em; color: #555; font-size: .85em; }
"""


class _EmbedImages(Treeprocessor):
    """Replace the ``src`` of every ``<img>`` naming a local file in ``directory`` by a data URI."""

    def __init__(self, md: _markdown.Markdown, directory: Path) -> None:
        super().__init__(md)
        self.directory = directory

    def run(self, root: ET.Element) -> None:
        for img in root.iter("img"):
            src = img.get("src", "")
            parts = urlsplit(src)
            if parts.scheme or parts.netloc or not parts.path:
                continue
            path = self.directory / unquote(parts.path)
            if path.is_file():
                mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
                img.set("src", f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii"))


_LIST_ITEM = re.compile(r"^(?:[-*+]|\d+[.)])\s+\S")


class _ListsAfterText(Preprocessor):
    """Start a list that directly follows a paragraph or a table, as GitHub-flavoured markdown does.

    Python-Markdown needs a blank line before a list; the reports (written for GitHub) often have
    none, so one is inserted before an unindented list item that follows a non-list line.
    """

    def run(self, lines: list[str]) -> list[str]:
        out: list[str] = []
        in_list = False
        prev_blank = True
        for line in lines:
            blank = not line.strip()
            if not blank and _LIST_ITEM.match(line):
                if not prev_blank and not in_list:
                    out.append("")
                in_list = True
            elif not blank and not line[:1].isspace() and prev_blank:
                in_list = False  # an unindented paragraph after a blank line ends the list
            out.append(line)
            prev_blank = blank
        return out


class _ReportExtension(Extension):
    """Markdown extension for one report directory: embeds its images and starts lists after text."""

    def __init__(self, directory: Path) -> None:
        super().__init__()
        self.directory = directory

    def extendMarkdown(self, md: _markdown.Markdown) -> None:  # the markdown package's hook name
        md.preprocessors.register(_ListsAfterText(md), "lists_after_text", 25)
        md.treeprocessors.register(_EmbedImages(md, self.directory), "embed_images", 5)


def _page(title: str, body: str, footer: str = "") -> str:
    """A complete HTML5 document with the inline style sheet."""
    foot = f"<footer>\n<hr>\n{footer}\n</footer>\n" if footer else ""
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        f"{body}\n{foot}</body>\n</html>\n"
    )


def render_html(markdown_text: str, directory: Path, title: str, footer: str = "") -> str:
    """Render report markdown to a self-contained HTML page.

    ``title`` (plain text) is the page's title and its ``<h1>``; ``markdown_text`` is converted with
    the ``tables`` extension, images naming files in ``directory`` embedded as base64 data URIs;
    ``footer`` (plain text) goes in a ``<footer>``.
    """
    md = _markdown.Markdown(extensions=["tables", _ReportExtension(Path(directory))], output_format="html")
    body = f"<h1>{html.escape(title)}</h1>\n" + md.convert(markdown_text)
    foot = f"<p>{html.escape(footer)}</p>" if footer else ""
    return _page(title, body, foot)


@dataclass
class Report:
    """Collects the sections, figures and numbers of one report, then writes them.

    Usage::

        rep = Report("kim_bien", title="...")
        rep.section("Plant", "text ...")
        rep.figure("outputs", fig, caption="...")
        rep.numbers["conditions"] = {...}
        rep.write()
    """

    name: str
    title: str
    out_root: Path = OUT_DIR
    numbers: dict[str, Any] = field(default_factory=dict)
    _parts: list[str] = field(default_factory=list)

    @property
    def directory(self) -> Path:
        """``out_root / name``."""
        return Path(self.out_root) / self.name

    def section(self, heading: str, body: str) -> None:
        """Append a ``##`` section."""
        self._parts.append(f"## {heading}\n\n{body.strip()}\n")

    def figure(self, stem: str, fig, caption: str) -> Path:
        """Save a matplotlib figure as ``<stem>.png`` and reference it in the report."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f"{stem}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
        import matplotlib.pyplot as plt

        plt.close(fig)
        self._parts.append(f"![{caption}]({path.name})\n\n*{caption}*\n")
        return path

    def write(self) -> Path:
        """Write ``report.md``, ``index.html`` and ``numbers.json``; returns the report directory.

        ``index.html`` is ``report.md`` rendered to HTML, with the figures embedded, so that the
        file stands alone.
        """
        self.directory.mkdir(parents=True, exist_ok=True)
        v = versions()
        self.numbers["versions"] = v
        ver = ", ".join(f"{k} {val}" for k, val in v.items())
        body = "\n".join(self._parts)
        footer = f"Versions: {ver}"
        text = f"# {self.title}\n\n" + body + f"\n---\n{footer}\n"
        (self.directory / "report.md").write_text(text)
        (self.directory / "index.html").write_text(render_html(body, self.directory, self.title, footer))
        (self.directory / "numbers.json").write_text(
            json.dumps(_jsonable(self.numbers), indent=2, sort_keys=True) + "\n"
        )
        return self.directory


def _report_title(directory: Path) -> str:
    """The first ``# `` line of ``directory/report.md``, else the directory's name."""
    md = directory / "report.md"
    if md.is_file():
        for line in md.read_text(errors="replace").splitlines():
            if line.startswith("# "):
                return line[2:].strip()
    return directory.name


def write_index(out_root: Path = OUT_DIR) -> Path:
    """Write ``out_root/index.html`` linking every report directory under ``out_root``.

    A report directory is a subdirectory holding ``report.md`` or ``index.html``. Each is listed
    with its title (the first ``# `` line of ``report.md``), the time it was written (the
    modification time of its report files) and a link to its ``numbers.json``. Returns the path of
    the page written.
    """
    root = Path(out_root)
    root.mkdir(parents=True, exist_ok=True)
    rows = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        files = [d / f for f in ("index.html", "report.md") if (d / f).is_file()]
        if not files:
            continue
        page = files[0]
        written = max(f.stat().st_mtime for f in files)
        when = _dt.datetime.fromtimestamp(written).astimezone().strftime("%Y-%m-%d %H:%M:%S %Z").strip()
        name = quote(d.name)
        title = f'<a href="{name}/{quote(page.name)}">{html.escape(_report_title(d))}</a>'
        nums = d / "numbers.json"
        nums_link = f'<a href="{name}/numbers.json">numbers.json</a>' if nums.is_file() else ""
        rows.append(
            f"<tr><td>{title}</td><td><code>{html.escape(d.name)}</code></td>"
            f"<td>{html.escape(when)}</td><td>{nums_link}</td></tr>"
        )
    if rows:
        body = (
            "<table>\n<thead><tr><th>Report</th><th>Directory</th><th>Written</th><th>Numbers</th></tr></thead>\n"
            "<tbody>\n" + "\n".join(rows) + "\n</tbody>\n</table>"
        )
    else:
        body = "<p>No reports have been built yet.</p>"
    title = "Design reports"
    path = root / "index.html"
    path.write_text(_page(title, f"<h1>{title}</h1>\n{body}"))
    return path
