"""Parameter sweeps on a local process pool.

``sweep(func, points)`` evaluates a picklable function at every point and returns the results
in the order of the points, whether it ran in one process or several.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")


def sweep(
    func: Callable[[Any], T],
    points: Sequence[Any],
    workers: int | None = None,
    progress: bool = False,
    chunksize: int | None = None,
) -> list[T]:
    """``[func(p) for p in points]``, on ``workers`` processes (``None``: all cores; ``1``: here).

    ``func`` must be importable by the workers (a module-level function).
    """
    points = list(points)
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise ValueError(f"sweep: workers must be >= 1; got {workers}")
    if n == 1 or len(points) <= 1:
        it = map(func, points)
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(it, total=len(points), desc="sweep", leave=False)
        return list(it)
    chunk = chunksize or max(1, len(points) // (4 * n))
    with ProcessPoolExecutor(max_workers=n) as pool:
        it = pool.map(func, points, chunksize=chunk)
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(it, total=len(points), desc="sweep", leave=False)
        return list(it)
