"""Design reports: ``report.md``, ``index.html``, PNG figures and ``numbers.json`` under ``reports/out/<name>/``.

A report is a deterministic function of its problem file and the workbench version: no time
stamps, fixed seeds, and the versions of Python, the workbench and its numerical libraries
recorded beside the numbers. ``index.html`` is the same content rendered to a self-contained
HTML page (figures embedded as data URIs), and :func:`write_index` writes a top-level
``index.html`` linking every report found under an output root (that page, and only that page,
shows when each report was written).

Everything from a problem file is untrusted (files are shared between colleagues):

- names become safe slugs (:func:`slug`) and every output path goes through one resolver
  (:func:`resolve_output`) that refuses, with :class:`~workbench.exceptions.UnsafePathError`, anything
  that could leave the output root (absolute names, ``..``, ``.``, separators, reserved names, links);
- file-derived strings are escaped for Markdown (:func:`escape_md`, :func:`md_code`; the cells of
  :func:`markdown_table`), raw HTML in the Markdown is rendered as text, links other than ``http(s)``,
  ``mailto`` and relative ones lose their target, and images are embedded only from the report's own
  folder; every page carries a Content-Security-Policy (:data:`CSP`) that allows no script;
- every file is written to a temporary file in its folder and ``os.replace``-d into place, and a report
  is assembled in a temporary folder beside its final one and swapped in whole under an ``fcntl.flock``
  lock, so an interrupted run leaves the previous report intact and two runs never mix their files
  (the last complete one wins);
- ``report.md`` and ``numbers.json`` are reproducible: wall times go to ``timings.json``
  (:attr:`Report.timings`).
"""

from __future__ import annotations

import base64
import ctypes
import datetime as _dt
import errno
import fcntl
import hashlib
import html
import io
import json
import math
import mimetypes
import os
import platform
import re
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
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

from .exceptions import ArgumentTypeError, UnsafePathError

__all__ = [
    "CSP", "OUT_DIR", "RESERVED_NAMES", "MarkdownText", "Report", "UnsafePathError", "escape_md", "markdown_table", "md_code",
    "render_html", "resolve_output", "slug", "versions", "write_atomic", "write_index",
]

#: Where reports go unless told otherwise: the repository's ``reports/out`` in the clone, ``reports/out``
#: in the working directory once installed (:func:`workbench._resources.reports_out_dir`).
OUT_DIR = __import__("workbench._resources", fromlist=["reports_out_dir"]).reports_out_dir()

_PACKAGES = ("workbench", "numpy", "scipy", "control", "slycot", "cvxpy", "clarabel", "casadi", "matplotlib")


# ---------------------------------------------------------------------------- names and paths
#: Names no report, figure or file derived from a problem may take: the files a report writes, the
#: output root's own entries, and the device names of Windows (compared without case or extension).
RESERVED_NAMES = frozenset({
    "index.html", "index", "report.md", "numbers.json", "timings.json", "sweeps", ".lock",
    "con", "prn", "aux", "nul", *(f"com{i}" for i in range(10)), *(f"lpt{i}" for i in range(10)),
})

#: A slug: letters, digits, ``_`` and ``-``, starting with a letter or a digit.
_SLUG = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
_SLUG_MAX = 80


def slug(text: Any, default: str = "item") -> str:
    """A safe file or folder name from any string (a design's, a plant's or a problem's name).

    Runs of characters other than letters, digits, ``_`` and ``-`` become one ``_`` (so ``/``, ``\\``,
    ``.``, spaces, control and non-ASCII characters never reach a path), leading and trailing ``_``/``-``
    are dropped, an empty result is ``default``, a reserved name (:data:`RESERVED_NAMES`) gets a trailing
    ``_``, and a name longer than 80 characters is cut and suffixed with 8 hex digits of its SHA-256 (names
    that differ stay different). The result always matches ``[A-Za-z0-9][A-Za-z0-9_-]*`` and passes
    :func:`resolve_output`.
    """
    s = re.sub(r"[^A-Za-z0-9_-]+", "_", str(text)).strip("_-")
    if not s:
        s = default
    if len(s) > _SLUG_MAX:
        s = s[: _SLUG_MAX - 9].rstrip("_-") + "_" + hashlib.sha256(str(text).encode("utf-8", "replace")).hexdigest()[:8]
    if _reserved(s):
        s += "_"
    return s


def _reserved(name: str) -> bool:
    low = name.lower()
    return low in RESERVED_NAMES or low.split(".", 1)[0] in RESERVED_NAMES - {"index"}


def resolve_output(root: Path | str, *parts: str, owner: str = "reporting.resolve_output",
                   reserved_ok: bool = False) -> Path:
    """``root / parts[0] / parts[1] ...``, refused unless it stays inside ``root``.

    Each part must be one plain name (``[A-Za-z0-9][A-Za-z0-9_.-]*``, no separator, not ``.`` or ``..``,
    not absolute); unless ``reserved_ok`` (the writer's own files), it must not be a reserved name
    (:data:`RESERVED_NAMES`, case-insensitive); no existing entry below ``root`` on the way may be a
    symbolic link; and the resolved path must lie under the resolved ``root``. ``root`` itself (the
    ``--out`` folder) is the caller's choice and may be anything that is, or can become, a folder.

    Raises
    ------
    UnsafePathError
        Naming ``owner``, the offending part and what was expected.
    """
    if not isinstance(root, (str, os.PathLike)):
        raise ArgumentTypeError(f"{owner}: root must be a path; got {type(root).__name__} {root!r}")
    base = Path(root)
    if base.exists() and not base.is_dir():
        raise UnsafePathError(f"{owner}: the output root {str(base)!r} exists and is not a folder")
    path = base
    for part in parts:
        if not isinstance(part, str):
            raise ArgumentTypeError(f"{owner}: a path part must be a str; got {type(part).__name__} {part!r}")
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", part) or ".." in part:
            raise UnsafePathError(
                f"{owner}: {part!r} is not a plain name (expected letters, digits, '_', '-', '.', starting with a "
                f"letter or a digit: no separator, no absolute name, no '.' or '..'); use reporting.slug")
        if not reserved_ok and _reserved(part):
            raise UnsafePathError(f"{owner}: {part!r} is a reserved name (one of the report writer's own files or"
                                  f" folders, or a device name); use reporting.slug")
        path = path / part
        if path.is_symlink():
            raise UnsafePathError(f"{owner}: {str(path)!r} is a symbolic link; the writer follows no link below"
                                  f" the output root {str(base)!r}")
    real_root = base.resolve()
    real = path.resolve()
    if real != real_root and real_root not in real.parents:
        raise UnsafePathError(f"{owner}: {str(path)!r} resolves to {str(real)!r}, outside the output root"
                              f" {str(real_root)!r}")
    return path


# ---------------------------------------------------------------------------- atomic writes
def write_atomic(path: Path | str, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder, flushed to disk, then
    ``os.replace``-d: a reader (or a crash) sees the old file or the new one, never a part."""
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600
        os.replace(tmp, path)
    except BaseException:
        with _quiet():
            os.unlink(tmp)
        raise
    return path


@contextmanager
def _quiet() -> Iterator[None]:
    """Ignore a missing file while cleaning up."""
    try:
        yield
    except FileNotFoundError:
        pass


@contextmanager
def _locked(lock_path: Path) -> Iterator[None]:
    """Hold an exclusive ``fcntl.flock`` on ``lock_path`` (created if missing) for the block."""
    fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


_RENAME_EXCHANGE = 2  # linux/fs.h


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _swap_in(staging: Path, target: Path) -> None:
    """Put the complete folder ``staging`` at ``target`` in one step, under the target's lock.

    With ``renameat2(RENAME_EXCHANGE)`` the old and the new report swap atomically; elsewhere the old one
    is renamed aside first and put back by the next run if this one is interrupted in between. Staging
    folders of dead processes are removed.
    """
    root, name = target.parent, target.name
    old = root / f".{name}.old"
    with _locked(root / f".{name}.lock"):
        if old.is_dir() and not target.exists():  # a run interrupted between the two renames
            os.rename(old, target)
        if old.exists():
            shutil.rmtree(old, ignore_errors=True)
        for stale in root.glob(f".{name}.partial-*"):
            pid = stale.name.rsplit("-", 2)[-2]
            if stale != staging and pid.isdigit() and not _pid_alive(int(pid)):
                shutil.rmtree(stale, ignore_errors=True)
        if target.is_symlink() or (target.exists() and not target.is_dir()):
            raise UnsafePathError(f"reporting.Report.write: {str(target)!r} exists and is not a plain folder;"
                                  " refusing to replace it")
        if not target.exists():
            os.rename(staging, target)
        elif _exchange(staging, target):
            shutil.rmtree(staging, ignore_errors=True)  # staging now holds the previous report
        else:
            os.rename(target, old)
            os.rename(staging, target)
            shutil.rmtree(old, ignore_errors=True)


# ---------------------------------------------------------------------------- escaping
_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+\-.!|])")


def escape_md(text: Any) -> str:
    """``text`` as literal Markdown text: it renders as itself, never as markup, a link, an image or HTML.

    ``&``, ``<`` and ``>`` become character references (Markdown keeps them; HTML shows the character), the
    characters Markdown gives a meaning (``\\ ` * _ { } [ ] ( ) # + - . ! |``; ``~`` is none in
    Python-Markdown) are backslash-escaped, and line breaks become spaces (a string cannot end a table
    row or start a block).
    """
    s = re.sub(r"[\r\n\t\v\f\x00-\x08\x0e-\x1f\x7f\u2028\u2029]+", " ", str(text))
    s = s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return _MD_SPECIAL.sub(r"\\\1", s)


def md_code(text: Any) -> str:
    """``text`` as a Markdown code span: fenced by more backticks than its longest run of them, padded by
    spaces, line breaks as spaces (in a code span Markdown interprets nothing and HTML is escaped)."""
    s = re.sub(r"[\r\n\t\v\f\x00-\x08\x0e-\x1f\x7f\u2028\u2029]+", " ", str(text))
    runs = [len(m) for m in re.findall(r"`+", s)]
    fence = "`" * (max(runs, default=0) + 1)
    return f"{fence} {s} {fence}" if runs or s.startswith(" ") or s.endswith(" ") else f"{fence}{s}{fence}"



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


class MarkdownText(str):
    """A string that is already Markdown (written by the workbench, not taken from a file):
    :func:`markdown_table` puts it in a cell as it is."""


def markdown_table(header: list[str], rows: list[list[Any]], fmt: str = ".4g") -> str:
    """A GitHub-flavoured markdown table; floats formatted with ``fmt``.

    Every other cell and every header is text, escaped with :func:`escape_md` (a cell from a file, such as
    ``<script>`` or ``![x](/etc/passwd)``, shows as itself), unless it is a :class:`MarkdownText`.
    """

    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return format(float(v), fmt)
        if isinstance(v, MarkdownText):
            return str(v).replace("\n", " ")
        return escape_md(v)

    lines = ["| " + " | ".join(cell(h) for h in header) + " |", "|" + "---|" * len(header)]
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


#: The Content-Security-Policy of every page: no script, no plug-in, no remote fetch; images only as
#: data URIs (the figures are embedded), the inline style sheet, links to anywhere.
CSP = ("default-src 'none'; script-src 'none'; object-src 'none'; img-src data:; style-src 'unsafe-inline'; "
       "base-uri 'none'; form-action 'none'; frame-ancestors 'none'")

#: Link schemes an ``<a href>`` may keep (others, such as ``javascript:`` or ``data:``, lose the target).
_SAFE_SCHEMES = ("", "http", "https", "mailto")


class _EmbedImages(Treeprocessor):
    """Embed the figures of ``directory``; make every other image (and every unsafe link) text.

    An ``<img>`` is embedded as a data URI only if its ``src`` is one plain file name (no scheme, no
    folder, no ``..``) of a regular file (not a link) directly in ``directory``; any other image becomes
    its alt text in ``<em>[image not embedded: ...]</em>``, so a report can neither fetch a remote image nor
    copy a local file (``/etc/passwd``) into the page. An ``<a>`` whose scheme is not in ``_SAFE_SCHEMES``
    keeps its text and loses its ``href``.
    """

    def __init__(self, md: _markdown.Markdown, directory: Path) -> None:
        super().__init__(md)
        self.directory = directory

    def _local(self, src: str) -> Path | None:
        parts = urlsplit(src)
        name = unquote(parts.path)
        if parts.scheme or parts.netloc or parts.query or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name) \
                or ".." in name:
            return None
        path = self.directory / name
        if path.is_symlink() or not path.is_file() or path.resolve().parent != self.directory.resolve():
            return None
        return path

    def run(self, root: ET.Element) -> None:
        parents = {child: parent for parent in root.iter() for child in parent}
        for img in list(root.iter("img")):
            path = self._local(img.get("src", ""))
            if path is not None:
                mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
                img.set("src", f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii"))
                continue
            note = ET.Element("em")
            note.text = f"[image not embedded: {img.get('alt', '')} ({img.get('src', '')})]"
            note.tail = img.tail
            parent = parents[img]
            parent.insert(list(parent).index(img), note)
            parent.remove(img)
        for a in root.iter("a"):
            href = a.get("href", "")
            if urlsplit(href.strip()).scheme.lower() not in _SAFE_SCHEMES or href.strip().lower().startswith("//"):
                del a.attrib["href"]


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
        # raw HTML in the Markdown is text (escaped), never markup: a string that escaped escaping stays inert
        md.preprocessors.deregister("html_block")
        md.inlinePatterns.deregister("html")
        md.preprocessors.register(_ListsAfterText(md), "lists_after_text", 25)
        md.treeprocessors.register(_EmbedImages(md, self.directory), "embed_images", 5)


def _page(title: str, body: str, footer: str = "") -> str:
    """A complete HTML5 document with the inline style sheet."""
    foot = f"<footer>\n<hr>\n{footer}\n</footer>\n" if footer else ""
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<meta http-equiv=\"Content-Security-Policy\" content=\"{html.escape(CSP)}\">\n"
        "<meta name=\"referrer\" content=\"no-referrer\">\n"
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
    """Collects the sections, figures and numbers of one report, then writes them whole.

    Usage::

        rep = Report("kim_bien", title="...")
        rep.section("Plant", "text ...")
        rep.figure("outputs", fig, caption="...")
        rep.numbers["conditions"] = {...}
        rep.timings["design"] = 0.42          # wall times: timings.json, not numbers.json
        rep.write()

    ``name`` may come from a file: the folder is ``out_root / slug(name)`` (:func:`slug`,
    :func:`resolve_output`). Nothing is written before :meth:`write`, which assembles the report in a
    temporary folder beside its final one and swaps it in whole (see the module's notes).
    """

    name: str
    title: str
    out_root: Path = OUT_DIR
    numbers: dict[str, Any] = field(default_factory=dict)
    _parts: list[str] = field(default_factory=list)
    #: Wall times and anything else that differs between two builds of the same problem (``timings.json``).
    timings: dict[str, Any] = field(default_factory=dict)
    _figures: dict[str, bytes] = field(default_factory=dict)

    @property
    def slug(self) -> str:
        """The report's folder name, :func:`slug` of ``name``."""
        return slug(self.name, default="report")

    @property
    def directory(self) -> Path:
        """``out_root / slug(name)``, through :func:`resolve_output` (refused if it could leave ``out_root``)."""
        return resolve_output(self.out_root, self.slug, owner=f"reporting.Report({self.name!r})")

    def section(self, heading: str, body: str) -> None:
        """Append a ``##`` section. ``heading`` is text (escaped); ``body`` is Markdown written by the
        caller, who escapes what came from a file (:func:`escape_md`, :func:`md_code`, :func:`markdown_table`)."""
        self._parts.append(f"## {escape_md(heading)}\n\n{body.strip()}\n")

    def figure(self, stem: str, fig, caption: str) -> Path:
        """Render a matplotlib figure as ``<slug(stem)>.png`` (written by :meth:`write`) and reference it in
        the report; returns the figure's final path. ``caption`` is text (escaped)."""
        name = f"{slug(stem, default='figure')}.png"
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
        import matplotlib.pyplot as plt

        plt.close(fig)
        self._figures[name] = buf.getvalue()
        cap = escape_md(caption)
        self._parts.append(f"![{cap}]({name})\n\n*{cap}*\n")
        return self.directory / name

    def write(self) -> Path:
        """Write ``report.md``, ``index.html``, ``numbers.json``, ``timings.json`` and the figures; returns
        the report directory.

        ``index.html`` is ``report.md`` rendered to HTML, with the figures embedded, so that the file stands
        alone. ``report.md`` and ``numbers.json`` hold no time: two builds of the same problem give the same
        bytes. Every file goes through :func:`write_atomic` into a staging folder ``.<slug>.partial-<pid>-*``
        beside the report, which then replaces the previous report in one step (:func:`_swap_in`).
        """
        target = self.directory
        root = target.parent
        root.mkdir(parents=True, exist_ok=True)
        v = versions()
        self.numbers["versions"] = v
        ver = ", ".join(f"{k} {val}" for k, val in v.items())
        body = "\n".join(self._parts)
        footer = f"Versions: {ver}"
        title = escape_md(self.title)
        text = f"# {title}\n\n" + body + f"\n---\n{footer}\n"
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-{os.getpid()}-", dir=root))
        try:
            for fname, png in self._figures.items():
                write_atomic(resolve_output(staging, fname, owner="reporting.Report.figure"), png)
            write_atomic(staging / "report.md", text)
            write_atomic(staging / "index.html", render_html(body, staging, self.title, footer))
            write_atomic(staging / "numbers.json", json.dumps(_jsonable(self.numbers), indent=2, sort_keys=True) + "\n")
            write_atomic(staging / "timings.json", json.dumps(_jsonable(self.timings), indent=2, sort_keys=True) + "\n")
            os.chmod(staging, 0o755)  # mkdtemp makes it 0700
            _swap_in(staging, target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
        return target


def _report_title(directory: Path) -> str:
    """The first ``# `` line of ``directory/report.md``, else the directory's name."""
    md = directory / "report.md"
    if md.is_file():
        for line in md.read_text(errors="replace").splitlines():
            if line.startswith("# "):  # written by escape_md: undo it (write_index escapes for HTML)
                return html.unescape(re.sub(r"\\(.)", r"\1", line[2:].strip()))
    return directory.name


def write_index(out_root: Path = OUT_DIR) -> Path:
    """Write ``out_root/index.html`` linking every report directory under ``out_root``.

    A report directory is a subdirectory (not a link, named as a :func:`slug`) holding ``report.md`` or
    ``index.html``; the page is written atomically (:func:`write_atomic`). Each is listed
    with its title (the first ``# `` line of ``report.md``), the time it was written (the
    modification time of its report files) and a link to its ``numbers.json``. Returns the path of
    the page written.
    """
    root = Path(out_root)
    root.mkdir(parents=True, exist_ok=True)
    rows = []
    # the report folders: plain (no link, no staging folder ``.name.partial-*``), named as slugs
    for d in sorted(p for p in root.iterdir() if p.is_dir() and not p.is_symlink() and _SLUG.fullmatch(p.name)):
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
    path = resolve_output(root, "index.html", owner="reporting.write_index", reserved_ok=True)
    write_atomic(path, _page(title, f"<h1>{title}</h1>\n{body}"))
    return path
