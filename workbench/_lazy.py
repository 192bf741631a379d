"""Lazy attributes of a package (PEP 562): a name's module is imported when the name is first used.

``import workbench`` then costs little: casadi, cvxpy, scipy.signal, matplotlib and python-control
load with the first function or class that needs them, not with the package. A package's
``__init__`` keeps a table ``{public name: submodule}`` and installs the module-level hooks::

    __getattr__, __dir__ = attach(__name__, {"Plant": "plants", ...})

``from package import *`` works (it reads ``__all__`` and calls ``__getattr__`` for each name), and
any submodule is still an attribute of its package after its first use (``workbench.plants``), as
the eager imports made it before.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["attach"]


def attach(package: str, names: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` that import ``names`` on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    names : mapping of str to str
        Public name -> the submodule (relative to ``package``, e.g. ``"plants"`` or
        ``"operators.base"``) that defines it. A name that is itself a submodule maps to ``""``.

    Returns
    -------
    (__getattr__, __dir__)
        ``__getattr__(name)`` imports the name's submodule, binds the name in the package (so the
        hook runs once per name) and returns it; names not in the table that are submodules of
        the package are imported as submodules; anything else raises ``AttributeError`` (what
        ``getattr`` and ``hasattr`` expect). ``__dir__()`` lists the eager and the lazy names.
    """
    table = dict(names)

    def __getattr__(name: str) -> Any:
        module = sys.modules[package]
        where = table.get(name)
        if where is None:
            if name.startswith("__") or importlib.util.find_spec(f"{package}.{name}") is None:
                raise AttributeError(f"module {package!r} has no attribute {name!r}")
            value: Any = importlib.import_module(f"{package}.{name}")
        elif where == "":
            value = importlib.import_module(f"{package}.{name}")
        else:
            value = getattr(importlib.import_module(f"{package}.{where}"), name)
        setattr(module, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__
