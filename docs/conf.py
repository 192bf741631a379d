"""Sphinx configuration of the ILC workbench documentation.

Build: ``make docs`` (``python -m sphinx -W --keep-going -b html docs docs/_build/html``).
Sphinx + numpydoc because the docstrings are numpydoc with RST math (``:math:``, ``.. math::``),
which Sphinx renders natively through MathJax; sphinx-gallery executes ``docs/examples/plot_*.py``
at build time and embeds their figures. No intersphinx: the docs build offline.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the workbench of this checkout, even without an install
sys.path.insert(0, str(HERE / "_ext"))  # local extensions (workbench_docs: directives of the guide)

import workbench  # noqa: E402

project = "ILC design workbench"
author = "the workbench authors"
copyright = "the workbench authors"  # noqa: A001
version = release = workbench.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 copied into _static: the math renders without a network
    "sphinx.ext.viewcode",
]
if os.path.exists(HERE / "_ext" / "workbench_docs.py"):
    extensions.append("workbench_docs")
if os.path.isdir(HERE / "examples"):
    extensions.append("sphinx_gallery.gen_gallery")

# ---- autodoc / autosummary / numpydoc ---------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "inherited-members": False, "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()  # rendering, not style validation
numpydoc_xref_param_type = False

# autosummary's one-line summaries end at the first ". " that is not a known abbreviation; the docstrings
# cite equations ("Kim and Bien's law (eq. (21))"), so "eq." and "eqs." are abbreviations here too.
import sphinx.ext.autosummary as _autosummary  # noqa: E402

_autosummary.WELL_KNOWN_ABBREVIATIONS = (*_autosummary.WELL_KNOWN_ABBREVIATIONS, "eq.", "eqs.", "Eq.", "Eqs.")

# The public submodules of the API reference. Each object is documented ONCE: a name of
# ``workbench.__all__`` at ``workbench.<name>`` (the group pages of docs/api/), any other object in the
# module that defines it (else the first module below that lists it); every other module that
# re-exports it links there ("Also importable from here"). Read by _templates/autosummary/module.rst.
API_MODULES = [
    "plants", "lifted", "loops", "signals", "nonlinear", "operators", "filters", "stability", "verdict",
    "convex", "frf", "robust", "simulation", "plots", "inversion", "identification", "problems", "designs",
    "studies", "sweeps", "reporting", "cli", "exceptions",
]


def _api_homes() -> tuple[dict[str, list[str]], dict[str, list[tuple[str, str]]]]:
    import importlib
    import inspect

    top = {n: getattr(workbench, n) for n in workbench.__all__}
    listed: dict[object, list[tuple[str, str]]] = {}  # one key per object: its places (module, name)
    for short in API_MODULES:
        mod = importlib.import_module(f"workbench.{short}")
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if inspect.ismodule(obj):
                continue
            if name in top and top[name] is obj:
                key: object = f"workbench.{name}"  # documented on a group page
            elif inspect.isclass(obj) or inspect.isfunction(obj):
                key = obj
            else:
                key = f"{mod.__name__}.{name}"  # a constant: its own entry
            listed.setdefault(key, []).append((mod.__name__, name))
    home: dict[str, list[str]] = {}
    elsewhere: dict[str, list[tuple[str, str]]] = {}
    for key, places in listed.items():
        if isinstance(key, str) and key.count(".") == 1:
            target, rest = key, places
        else:
            mod0, name0 = places[0]
            owner = getattr(getattr(importlib.import_module(mod0), name0), "__module__", "") or ""
            best = [pl for pl in places if owner == pl[0] or owner.startswith(pl[0] + ".")]
            chosen = max(best, key=lambda pl: len(pl[0])) if best else places[0]
            home.setdefault(chosen[0], []).append(chosen[1])
            target = f"{chosen[0]}.{chosen[1]}"
            rest = [pl for pl in places if pl != chosen]
        for mod_name, name in rest:
            elsewhere.setdefault(mod_name, []).append((name, target))
    return home, elsewhere


_HOME, _ELSEWHERE = _api_homes()
autosummary_context = {"wb_home": _HOME, "wb_elsewhere": _ELSEWHERE}

# ---- sphinx-gallery ---------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "matplotlib_animations": False,
    # workbench.plots returns Figures pyplot does not manage: _ext/gallery_scraper.py saves those
    "image_scrapers": ("matplotlib", "gallery_scraper.figure_scraper"),
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "show_memory": False,
    "reference_url": {},
    "backreferences_dir": None,
    "download_all_examples": False,
    "within_subsection_order": "FileNameSortKey",
    "remove_config_comments": True,
}
os.environ.setdefault("MPLBACKEND", "agg")

# ---- general ----------------------------------------------------------------------------------
templates_path = ["_templates"]
exclude_patterns = ["_build", "**.ipynb_checkpoints", "sg_execution_times.rst", "examples"]  # examples: the gallery sources
source_suffix = {".rst": "restructuredtext"}
root_doc = "index"
nitpicky = False
# no default_role: single backticks in docstrings stay emphasis (parameter names), never dangling refs
pygments_style = "sphinx"
suppress_warnings: list[str] = []

# ---- HTML -------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"ILC workbench {release}"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_with_keys": False,
    "icon_links": [],
    "show_toc_level": 2,
    "navbar_end": ["theme-switcher", "navbar-icon-links"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {"index": []}
html_show_sourcelink = False
html_copy_source = False


def _data_docstring(app, what, name, obj, options, lines) -> None:
    """A constant re-exported at the top level (``workbench.MARGIN``) has its ``#:`` comment in the module that
    defines it, where autodoc does not look; without this it would show the docstring of ``float``."""
    if what != "data" or not name.startswith("workbench."):
        return
    text = [line.strip() for line in lines if line.strip() and not line.lstrip().startswith(("..", "!!"))]
    if not type(obj).__doc__ or " ".join(text) != " ".join(type(obj).__doc__.split()):
        return
    from sphinx.pycode import ModuleAnalyzer

    short = name.rsplit(".", 1)[-1]
    module = getattr(workbench, "_LAZY", {}).get(short)
    if not module:
        return
    docs = ModuleAnalyzer.for_module(f"workbench.{module}").find_attr_docs().get(("", short))
    if docs:
        lines[:] = list(docs)


def setup(app):
    app.connect("autodoc-process-docstring", _data_docstring)
