"""Resource limits: a memory budget for dense lifted work and sane trial lengths and counts.

A lifted trial of ``N`` samples is an ``(N ny, N nu)`` matrix: ``8 N^2`` bytes for one input and one
output, 8 GB at ``N = 31623``. Dense operations check the bytes they are about to allocate against a
budget *before* allocating (:func:`check_dense`), and raise :class:`MemoryBudgetError` saying what to
do instead of letting the machine swap or ``numpy`` raise a bare ``MemoryError`` after trying.

The budget is, in order of precedence, the value given to :func:`set_memory_budget`, the environment
variable ``WORKBENCH_MEMORY_BUDGET`` (bytes; suffixes ``K``, ``M``, ``G`` for powers of 1024), or
:data:`DEFAULT_FRACTION` of the machine's physical memory (``os.sysconf`` pages times page size).

Trial lengths and counts have limits (:data:`MAX_SAMPLES`, :data:`MAX_TRIALS`); the environment
variable ``WORKBENCH_LIMITS`` (e.g. ``"N=20000000,n_trials=1000000"``) or an explicit argument
raises them.
"""

from __future__ import annotations

import os
import re

from .exceptions import ArgumentTypeError, LimitError, MemoryBudgetError, OutOfRangeError

__all__ = [
    "DEFAULT_FRACTION", "MAX_SAMPLES", "MAX_TRIALS", "check_dense", "check_n_trials", "check_samples",
    "dense_bytes", "get_memory_budget", "limit", "physical_memory", "set_memory_budget",
]

#: Fraction of the physical memory that dense lifted work may allocate by default.
DEFAULT_FRACTION = 0.25
#: Default largest trial length (samples).
MAX_SAMPLES = 10**7
#: Default largest number of trials of one run.
MAX_TRIALS = 10**5

_BUDGET_ENV = "WORKBENCH_MEMORY_BUDGET"
_LIMITS_ENV = "WORKBENCH_LIMITS"
_DEFAULTS = {"N": MAX_SAMPLES, "n_trials": MAX_TRIALS}
_SUFFIX = {"": 1, "K": 1024, "M": 1024**2, "G": 1024**3, "T": 1024**4}
_budget: int | None = None


def physical_memory() -> int:
    """The machine's physical memory in bytes, ``SC_PHYS_PAGES * SC_PAGE_SIZE`` (``os.sysconf``)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # not a POSIX system: assume a modest 8 GiB
        return 8 * 1024**3


def _parse_bytes(text: str) -> int:
    m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?(?:[eE][0-9]+)?)\s*([KMGT]?)i?B?\s*", text, flags=re.IGNORECASE)
    if m is None:
        raise OutOfRangeError(
            f"{_BUDGET_ENV}: expected a positive number of bytes (e.g. '2000000000' or '2G'); got {text!r}"
        )
    value = float(m.group(1)) * _SUFFIX[m.group(2).upper()]
    if not value >= 1:
        raise OutOfRangeError(f"{_BUDGET_ENV}: expected a positive number of bytes; got {text!r}")
    return int(value)


def set_memory_budget(nbytes: int | None) -> int | None:
    """Set the memory budget of dense lifted work to ``nbytes`` (``None``: back to the default).

    Returns the previous explicit budget (``None`` if there was none), so a caller can restore it.
    Raises ``ArgumentTypeError`` for a non-integer and ``OutOfRangeError`` for ``nbytes < 1``.
    """
    global _budget
    if nbytes is not None:
        if isinstance(nbytes, bool) or not isinstance(nbytes, int | float):
            raise ArgumentTypeError(f"set_memory_budget: nbytes must be a number of bytes; got {type(nbytes).__name__}")
        if not nbytes >= 1 or nbytes != nbytes:
            raise OutOfRangeError(f"set_memory_budget: nbytes must be >= 1 byte; got {nbytes!r}")
        nbytes = int(nbytes)
    previous, _budget = _budget, nbytes
    return previous


def get_memory_budget() -> int:
    """The memory budget in bytes: :func:`set_memory_budget`, else ``WORKBENCH_MEMORY_BUDGET``, else
    :data:`DEFAULT_FRACTION` of :func:`physical_memory`."""
    if _budget is not None:
        return _budget
    env = os.environ.get(_BUDGET_ENV)
    if env:
        return _parse_bytes(env)
    return int(DEFAULT_FRACTION * physical_memory())


def dense_bytes(*shape: int, itemsize: int = 8) -> int:
    """Bytes of a dense array of ``shape`` (float64 by default), in exact integer arithmetic."""
    n = itemsize
    for s in shape:
        n *= int(s)
    return n


def _fmt(nbytes: float) -> str:
    for unit, scale in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{int(nbytes)} B"


def check_dense(owner: str, what: str, nbytes: int, hint: str = "") -> None:
    """Raise :class:`MemoryBudgetError` if ``nbytes`` exceeds :func:`get_memory_budget` (call *before* allocating).

    ``owner`` and ``what`` name the operation and the array in the message; ``hint`` adds the
    structured alternative of that operation.
    """
    budget = get_memory_budget()
    if nbytes > budget:
        raise MemoryBudgetError(
            f"{owner}: {what} needs {_fmt(nbytes)} ({nbytes} bytes), more than the memory budget of "
            f"{_fmt(budget)} ({budget} bytes). "
            + (hint + " " if hint else "")
            + "Use a shorter trial, or raise the budget with workbench.set_memory_budget(bytes) "
            f"or the environment variable {_BUDGET_ENV}."
        )


def limit(name: str) -> int:
    """The limit ``name`` (``"N"`` or ``"n_trials"``): :data:`MAX_SAMPLES` / :data:`MAX_TRIALS`, or as
    raised by ``WORKBENCH_LIMITS="N=...,n_trials=..."``."""
    value = _DEFAULTS[name]
    env = os.environ.get(_LIMITS_ENV, "").strip()
    if env:
        for item in env.split(","):
            key, sep, text = item.partition("=")
            key = key.strip()
            if not sep or key not in _DEFAULTS:
                raise OutOfRangeError(
                    f"{_LIMITS_ENV}: expected comma-separated 'N=<int>' / 'n_trials=<int>'; got item {item!r}"
                )
            try:
                v = int(float(text))
            except ValueError:
                v = 0
            if v < 1:
                raise OutOfRangeError(f"{_LIMITS_ENV}: {key} must be a positive integer; got {text.strip()!r}")
            if key == name:
                value = v
    return value


def _check(owner: str, arg: str, name: str, value: int, max_value: int | None, env_key: str) -> int:
    top = limit(name) if max_value is None else int(max_value)
    if value > top:
        raise LimitError(
            f"{owner}: {arg} = {value} exceeds the limit of {top}; if that is intended, pass a larger "
            f"limit or set the environment variable {_LIMITS_ENV}='{env_key}={value}'"
        )
    return value


def check_samples(owner: str, N: int, max_samples: int | None = None, arg: str = "N") -> int:
    """``N`` if ``N <= max_samples`` (default :func:`limit` ``("N")``), else :class:`LimitError`."""
    return _check(owner, arg, "N", N, max_samples, "N")


def check_n_trials(owner: str, n_trials: int, max_trials: int | None = None, arg: str = "n_trials") -> int:
    """``n_trials`` if ``<= max_trials`` (default :func:`limit` ``("n_trials")``), else :class:`LimitError`."""
    return _check(owner, arg, "n_trials", n_trials, max_trials, "n_trials")
