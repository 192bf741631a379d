"""Compiled kernels on demand: numba's ``njit``, loaded lazily, with a pure-Python fallback.

``@njit`` marks a kernel. Nothing is imported or compiled when the module defining it loads
(``import workbench`` stays light): the first call imports numba and compiles the kernel (``cache=True``
keeps the machine code on disk for the next process). Without numba, or with ``WORKBENCH_NO_JIT=1``,
:func:`available` is False; callers then take their uncompiled path (banded LAPACK, cvxpy, a numpy
loop), and :func:`notice` tells the user so once per reason, in one line on stderr.

The kernel's plain Python function stays at ``kernel.py_func`` (the reference the tests compare with).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any

__all__ = ["available", "loaded", "njit", "notice"]

_STATE: dict[str, Any] = {}
_NOTICED: set[str] = set()


def available() -> bool:
    """True if numba imports and ``WORKBENCH_NO_JIT`` is not set to a true value."""
    if os.environ.get("WORKBENCH_NO_JIT", "").strip().lower() in ("1", "true", "yes", "on"):
        return False
    if "numba" not in _STATE:
        try:
            import numba  # noqa: F401
        except Exception:  # noqa: BLE001 - a broken numba install is the same as none
            _STATE["numba"] = None
        else:
            _STATE["numba"] = sys.modules["numba"]
    return _STATE["numba"] is not None


def loaded() -> bool:
    """True if numba is already imported in this process (a compiled path then costs no import)."""
    return "numba" in sys.modules


def notice(what: str, fallback: str, reason: str | None = None) -> None:
    """One line on stderr, once per ``what``: the compiled path is missing (for ``reason``; by default numba's
    absence or ``WORKBENCH_NO_JIT``) and ``fallback`` runs instead."""
    if what in _NOTICED:
        return
    _NOTICED.add(what)
    if reason is None:
        reason = "WORKBENCH_NO_JIT is set" if os.environ.get("WORKBENCH_NO_JIT") else "numba is not installed"
    print(f"workbench: {what}: {reason}; using {fallback}", file=sys.stderr)


class Kernel:
    """A function compiled by numba on its first call (see the module docstring)."""

    def __init__(self, func: Callable, options: dict[str, Any]) -> None:
        self.py_func = func
        self._options = options
        self._compiled: Callable | None = None
        self.__name__ = func.__name__
        self.__doc__ = func.__doc__
        self.__wrapped__ = func

    def compile(self) -> Callable:
        """The compiled dispatcher (the Python function itself when numba is unavailable)."""
        if self._compiled is None:
            if not available():
                return self.py_func
            numba = _STATE["numba"]
            self._compiled = numba.njit(**self._options)(self.py_func)
        return self._compiled

    def __call__(self, *args: Any) -> Any:
        f = self._compiled
        if f is None:
            f = self.compile()
        return f(*args)


def njit(func: Callable | None = None, **options: Any):
    """Decorator: ``@njit`` or ``@njit(fastmath=False, ...)``; numba options default to
    ``cache=True, nogil=True`` (no ``fastmath``: the kernels must agree with numpy to round-off)."""
    opts = {"cache": True, "nogil": True, **options}
    if func is None:
        return lambda f: Kernel(f, opts)
    return Kernel(func, opts)
