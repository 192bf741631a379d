"""Where the workbench's data files are: the clone's ``problems/``, or the copy inside the wheel.

``problems/`` at the top of the repository is the source of the problem files. A wheel carries a
copy in ``workbench/_problems/`` (``setup.py`` copies it at build time), so an installed workbench
finds its problems from any directory. An editable install runs from the clone and reads the
source itself, so an edited problem file is seen without a rebuild.
"""

from __future__ import annotations

from pathlib import Path

from .exceptions import WorkbenchError

__all__ = ["problems_dir", "reports_out_dir"]

_PACKAGE = Path(__file__).resolve().parent


def _clone_problems() -> Path | None:
    """The repository's ``problems/`` when this package is the clone's ``workbench/``, else None.

    The clone is recognised by its ``pyproject.toml`` beside ``problems/README.md`` (a bare
    ``problems`` folder in ``site-packages`` is not taken for it).
    """
    root = _PACKAGE.parent
    if (root / "pyproject.toml").is_file() and (root / "problems" / "README.md").is_file():
        return root / "problems"
    return None


def problems_dir() -> Path:
    """The folder of the problem files that ship with the workbench.

    Returns
    -------
    Path
        The repository's ``problems/`` when running from the clone (an editable install or the
        source tree on ``sys.path``), otherwise ``workbench/_problems/`` inside the installed wheel.

    Raises
    ------
    WorkbenchError
        Neither is there: the package was installed without its data files.
    """
    clone = _clone_problems()
    if clone is not None:
        return clone
    packaged = _PACKAGE / "_problems"
    if (packaged / "README.md").is_file():
        return packaged
    raise WorkbenchError(
        f"workbench: the problem files are missing: expected {packaged} (an installed wheel) or the "
        f"repository's problems/ beside {_PACKAGE} (a clone); reinstall with `pip install ilc-workbench` "
        f"or `pip install .` from the clone"
    )


def reports_out_dir() -> Path:
    """Where reports go unless told otherwise.

    Returns
    -------
    Path
        The repository's ``reports/out`` when running from the clone; otherwise ``reports/out``
        relative to the working directory (an installed workbench never writes into its own
        installation).
    """
    clone = _clone_problems()
    if clone is not None:
        return clone.parent / "reports" / "out"
    return Path("reports") / "out"
