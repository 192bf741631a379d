"""The version of the workbench, in one place.

setuptools reads it for the distribution's metadata (``[tool.setuptools.dynamic]`` in
``pyproject.toml``), ``workbench.__version__`` and ``workbench --version`` print it.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
