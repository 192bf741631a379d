"""The documentation site (``docs/``, ``make docs``): the API reference is complete, and the site builds and renders.

* ``test_every_public_name_is_in_the_api_reference`` parses ``docs/api/*.rst`` (no Sphinx): every name of
  ``workbench.__all__`` and every public submodule must sit in an ``autosummary`` directive, so a name added
  to the package without its documentation fails here.
* ``test_docs_build_and_render`` builds a copy of ``docs/`` exactly as ``make docs`` does (warnings as errors,
  every gallery script executed), checks the built pages against the package (one page per public name,
  math marked up for MathJax and MathJax shipped locally, every gallery page embedding the PNG figures its
  script drew) and opens the landing page and one gallery page in headless chromium (skipped without
  chromium, as the reports' browser test), where MathJax must typeset the learning criterion's math.

Measured on the 2-core development machine (issue 16): the whole build takes about 110 s with the seven
gallery scripts executed and about 95 s without execution (``-D plot_gallery=0``; autodoc and writing the
~360 API pages dominate), so the executed build itself is the default-run test.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import workbench

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"

# The submodules users import (the brief of the API reference); each needs its own page.
PUBLIC_SUBMODULES = (
    "frf", "robust", "verdict", "stability", "convex", "filters", "problems", "designs", "plots", "simulation",
    "identification", "inversion", "studies", "operators", "exceptions", "sweeps", "reporting", "signals",
)

_DIRECTIVE = re.compile(r"^(\s*)\.\. (\S+)::\s*(.*)$")


def autosummary_names(text: str) -> list[str]:
    """The fully qualified names listed in the ``autosummary`` directives of an RST text.

    A bare entry is qualified by the ``currentmodule`` (or ``module``) in force; ``~`` prefixes are dropped.
    Options (``:toctree: ...``) and blank lines are skipped; the directive ends at the first line indented
    no deeper than the directive itself.
    """
    names: list[str] = []
    current = ""
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = _DIRECTIVE.match(lines[i])
        i += 1
        if not m:
            continue
        indent, name, arg = len(m.group(1)), m.group(2), m.group(3).strip()
        if name in ("currentmodule", "module", "py:currentmodule", "py:module"):
            current = "" if arg == "None" else arg
            continue
        if name != "autosummary":
            continue
        while i < len(lines):
            line = lines[i]
            if line.strip() and len(line) - len(line.lstrip()) <= indent:
                break
            i += 1
            entry = line.strip()
            if not entry or entry.startswith(":") or entry.startswith(".."):
                continue
            entry = entry.split()[0].lstrip("~")
            names.append(f"{current}.{entry}" if current and not entry.startswith(current + ".") else entry)
    return names


def documented_names() -> list[str]:
    names: list[str] = []
    for page in sorted((DOCS / "api").glob("*.rst")):
        names += autosummary_names(page.read_text(encoding="utf-8"))
    return names


def test_the_autosummary_parser_finds_entries_and_misses_none():
    """The parser itself, on a text whose answer is known: options, ``~``, module switches, nesting."""
    text = """
Title
=====

.. currentmodule:: pkg

.. autosummary::
   :toctree: generated

   Alpha
   ~beta

Prose that ends the directive.

   not_an_entry

.. currentmodule:: pkg.sub

.. autosummary::
   :toctree: generated
   :nosignatures:

   gamma
   pkg.sub.delta
"""
    assert autosummary_names(text) == ["pkg.Alpha", "pkg.beta", "pkg.sub.gamma", "pkg.sub.delta"]


def test_every_public_name_is_in_the_api_reference():
    names = documented_names()
    assert names, "no autosummary entries under docs/api/"
    expected = {f"workbench.{n}" for n in workbench.__all__} | {f"workbench.{m}" for m in PUBLIC_SUBMODULES}
    missing = sorted(expected - set(names))
    assert not missing, f"public names without an entry in docs/api/*.rst: {missing}"
    twice = sorted({n for n in names if names.count(n) > 1})
    assert not twice, f"documented twice (duplicate object descriptions): {twice}"
    for full in names:  # every entry resolves, so autosummary has something to document
        obj = workbench
        for part in full.split(".")[1:]:
            obj = getattr(obj, part)


def test_the_completeness_check_can_fail(tmp_path: Path):
    """Drop one entry from a copy of a group page: the check must then report that name."""
    page = DOCS / "api" / "stability.rst"
    text = page.read_text(encoding="utf-8")
    assert "   learning_criterion\n" in text
    names = autosummary_names(text.replace("   learning_criterion\n", ""))
    assert "workbench.learning_criterion" not in names
    assert "workbench.lifted_criteria" in names


# ---- building the site ------------------------------------------------------------------------------

def _copy_docs(dst: Path) -> Path:
    """A copy of docs/ without build products, so that a test build never writes into the work tree."""
    ignore = shutil.ignore_patterns("_build", "auto_examples", "generated", "sg_execution_times.rst", "__pycache__")
    shutil.copytree(DOCS, dst, ignore=ignore)
    return dst


def _sphinx(src: Path, out: Path, *extra: str, timeout: float) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
           "-d", str(out.parent / "doctrees"), *extra, str(src), str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False, cwd=src)
    assert proc.returncode == 0, f"sphinx failed (exit {proc.returncode}):\n{proc.stderr[-6000:]}"
    # numpydoc reports a section it does not know (and drops it) as a Python warning, which -W misses
    dropped = [line for line in proc.stderr.splitlines() if "numpydoc" in line and "Warning" in line]
    assert not dropped, "numpydoc dropped docstring sections:\n" + "\n".join(dropped)
    return proc


def _gallery_pages(html: Path) -> list[Path]:
    return sorted((html / "auto_examples").glob("plot_*.html"))


def _check_site(html: Path) -> None:
    """What any build must contain, checked against the package rather than against the sources."""
    index = (html / "index.html").read_text(encoding="utf-8")
    for target in ("getting_started.html", "guide/index.html", "auto_examples/index.html", "studies.html",
                   "api/index.html"):
        assert f'href="{target}' in index, f"the landing page does not link {target}"
        assert (html / target).is_file(), f"{target} was not built"
    generated = html / "api" / "generated"
    for name in workbench.__all__:
        assert (generated / f"workbench.{name}.html").is_file(), f"no API page for workbench.{name}"
    for mod in PUBLIC_SUBMODULES:
        assert (generated / f"workbench.{mod}.html").is_file(), f"no API page for workbench.{mod}"
    # numpydoc's math reaches MathJax, and MathJax itself is shipped (no network at read time)
    criterion = (generated / "workbench.learning_criterion.html").read_text(encoding="utf-8")
    assert 'class="math' in criterion, "the learning criterion's math is not marked up"
    assert "_static/mathjax/tex-chtml.js" in criterion
    assert (html / "_static" / "mathjax" / "tex-chtml.js").is_file()
    assert _gallery_pages(html), "no gallery page was built"


def _chromium_or_skip() -> str:
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("chromium is not installed (Debian package chromium; .ci/run installs it)")
    return chromium


def _screenshot(chromium: str, page: Path, tmp_path: Path, name: str):
    """Render ``page`` in headless chromium; returns the screenshot's RGB array (as the reports' test)."""
    import matplotlib.image as mpimg
    import numpy as np

    shot = tmp_path / f"{name}.png"
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
           f"--user-data-dir={tmp_path / ('profile-' + name)}", f"--screenshot={shot}", "--window-size=1200,900",
           "--virtual-time-budget=5000", page.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=90, check=False)
    assert shot.is_file(), f"no screenshot of {page.name} (exit {proc.returncode}): {proc.stderr[-2000:]}"
    rgb = mpimg.imread(shot)[..., :3]
    assert rgb.shape[:2] == (900, 1200)
    colours = np.unique(rgb.reshape(-1, 3), axis=0)
    assert rgb.std() > 0.02 and len(colours) > 10, f"the screenshot of {page.name} is blank"
    return rgb


def _dom(chromium: str, page: Path, tmp_path: Path, name: str) -> str:
    """The page's DOM after its scripts ran (MathJax typesets there)."""
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
           f"--user-data-dir={tmp_path / ('profile-dom-' + name)}", "--virtual-time-budget=10000", "--dump-dom",
           page.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=90, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_docs_build_and_render(tmp_path: Path):
    # the build below is the one of ``make docs``
    assert "$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html" in (ROOT / "Makefile").read_text()
    src = _copy_docs(tmp_path / "docs")
    html = tmp_path / "html"
    _sphinx(src, html, timeout=1800)
    _check_site(html)
    scripts = sorted((DOCS / "examples").glob("plot_*.py"))
    pages = _gallery_pages(html)
    assert [p.stem for p in pages] == [s.stem for s in scripts]
    for script, page in zip(scripts, pages, strict=True):
        text = page.read_text(encoding="utf-8")
        images = re.findall(r'src="(\.\./_images/sphx_glr_' + re.escape(script.stem) + r'_\d+\.png)"', text)
        assert images, f"{page.name} embeds no figure of {script.name}"
        for rel in images:
            png = (page.parent / rel).resolve()
            assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{rel} is not a PNG"

    chromium = _chromium_or_skip()
    _screenshot(chromium, html / "index.html", tmp_path, "index")
    _screenshot(chromium, pages[0], tmp_path, "gallery")
    dom = _dom(chromium, html / "api" / "generated" / "workbench.learning_criterion.html", tmp_path, "criterion")
    assert "mjx-container" in dom, "MathJax did not typeset the learning criterion's math"
