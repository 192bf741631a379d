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

# ---- sphinx-gallery ---------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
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
exclude_patterns = ["_build", "**.ipynb_checkpoints", "sg_execution_times.rst"]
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
