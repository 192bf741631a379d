"""Input checks shared by every module: one place that formats the error messages.

Messages follow one pattern, ``"<owner>: <parameter> must be <expected>; got <received>"``,
in the spirit of scikit-learn's parameter validation and python-control's ``_check_shape``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .exceptions import ArgumentTypeError, DimensionError, NonFiniteError, OutOfRangeError


def _describe(value: object) -> str:
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    return f"{type(value).__name__} {value!r}"[:200]


def as_real_array(owner: str, name: str, value: object, ndim: int | None = None) -> np.ndarray:
    """Convert ``value`` to a finite float array, or raise an error naming ``owner.name``."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DimensionError(
            f"{owner}: {name} must be an array of real numbers; got {_describe(value)} ({exc})"
        ) from None
    if ndim is not None:
        if ndim == 2 and arr.ndim < 2:
            arr = np.atleast_2d(arr)
        if arr.ndim != ndim:
            raise DimensionError(
                f"{owner}: {name} must be {ndim}-dimensional; got shape {arr.shape}"
            )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(
            f"{owner}: {name} must be finite; got {arr[tuple(bad)]} at index {tuple(bad.tolist())}"
        )
    return arr


def check_shape(owner: str, name: str, arr: np.ndarray, shape: Sequence[int | None]) -> None:
    """Raise ``DimensionError`` unless ``arr.shape`` matches ``shape`` (``None`` is any size)."""
    ok = arr.ndim == len(shape) and all(
        want is None or want == got for want, got in zip(shape, arr.shape, strict=False)
    )
    if not ok:
        expected = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
        raise DimensionError(f"{owner}: {name} must have shape {expected}; got {arr.shape}")


def as_trial_signal(owner: str, name: str, value: object, n: int, width: int) -> np.ndarray:
    """A trial signal is always an ``(N, width)`` array; a 1-D array is accepted for width 1."""
    arr = as_real_array(owner, name, value)
    if arr.ndim == 1 and width == 1:
        arr = arr[:, None]
    check_shape(owner, name, arr, (n, width))
    return arr


def positive_float(owner: str, name: str, value: object) -> float:
    """A finite, strictly positive real scalar."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ArgumentTypeError(
            f"{owner}: {name} must be a positive real number; got {_describe(value)}"
        ) from None
    if not np.isfinite(x):
        raise NonFiniteError(f"{owner}: {name} must be a finite positive number; got {x}")
    if x <= 0:
        raise OutOfRangeError(f"{owner}: {name} must be > 0; got {x}")
    return x


def positive_int(owner: str, name: str, value: object) -> int:
    """A strictly positive integer (a bool is refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ArgumentTypeError(f"{owner}: {name} must be a positive integer; got {_describe(value)}")
    if value <= 0:
        raise OutOfRangeError(f"{owner}: {name} must be a positive integer (>= 1); got {value}")
    return int(value)


def real_gain(owner: str, name: str, value: object, shape: tuple[int, int]) -> np.ndarray:
    """A gain matrix: a scalar is broadcast to ``shape`` only when ``shape`` is square."""
    arr = as_real_array(owner, name, value)
    if arr.ndim == 0:
        if shape[0] != shape[1]:
            raise DimensionError(
                f"{owner}: {name} must be a {shape[0]}x{shape[1]} matrix; got a scalar"
            )
        return float(arr) * np.eye(shape[0])
    arr = np.atleast_2d(arr)
    check_shape(owner, name, arr, shape)
    return arr


def first_non_finite(rows: np.ndarray) -> int | None:
    """Index of the first row of a trajectory that holds NaN or infinity, or None (divergence checks)."""
    finite = np.isfinite(rows).all(axis=1)
    return None if finite.all() else int(np.argmin(finite))
