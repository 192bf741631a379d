"""Parameter sweeps on a local process pool or on a Dask cluster.

``sweep(func, points)`` evaluates a picklable function at every point and returns the results
in the order of the points, whether it ran in one process, several, or on the workers of a
Dask cluster (``scheduler="tcp://host:8786"``; needs ``pip install 'ilc-workbench[cluster]'``).
"""

from __future__ import annotations

import contextlib
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

from workbench.exceptions import (  # noqa: F401 - re-exported
    ClusterError,
    DistributedMissingError,
    OutOfRangeError,
    SchedulerAddressError,
    SchedulerUnreachableError,
    WorkbenchError,
)

__all__ = [
    "CONNECT_TIMEOUT", "ClusterError", "DistributedMissingError", "SchedulerAddressError",
    "SchedulerUnreachableError", "sweep",
]

T = TypeVar("T")

#: Seconds to wait for a Dask scheduler to answer before :class:`SchedulerUnreachableError`.
CONNECT_TIMEOUT = 5.0

_INSTALL_HINT = "pip install 'ilc-workbench[cluster]'"


def sweep(
    func: Callable[[Any], T],
    points: Sequence[Any],
    workers: int | None = None,
    progress: bool = False,
    chunksize: int | None = None,
    *,
    scheduler: str | None = None,
) -> list[T]:
    """``[func(p) for p in points]``, on ``workers`` processes (``None``: all cores; ``1``: here).

    ``func`` must be importable by the workers (a module-level function).

    Parameters
    ----------
    func
        The function of one point; picklable (module-level) whenever it runs outside this process.
    points
        The points, each passed to ``func`` as its single argument.
    workers
        Local processes (``None``: all cores; ``1``: in this process). Ignored with ``scheduler``:
        the cluster decides.
    progress
        Show a tqdm progress bar on stderr.
    chunksize
        Points per task (``None``: about four tasks per worker, local or on the cluster).
    scheduler
        The address of a running Dask scheduler (e.g. ``"tcp://127.0.0.1:8786"``). When given, the
        points run on that cluster's workers through a ``distributed.Client`` that is closed
        afterwards; the workers must be able to import ``func``'s module.

    Returns
    -------
    list
        The results, in the order of ``points``.

    Raises
    ------
    ValueError
        ``workers < 1``.
    SchedulerAddressError
        ``scheduler`` is empty or not a valid Dask address (e.g. an unknown scheme or no port); a ``ValueError``.
    DistributedMissingError
        ``scheduler`` was given but ``dask.distributed`` is not installed.
    SchedulerUnreachableError
        The scheduler did not answer within :data:`CONNECT_TIMEOUT` seconds.
    """
    points = list(points)
    if scheduler is not None:
        if workers is not None and workers < 1:
            raise OutOfRangeError(f"sweep: workers must be >= 1; got {workers}")
        return _sweep_on_cluster(func, points, scheduler, progress, chunksize)
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise OutOfRangeError(f"sweep: workers must be >= 1; got {workers}")
    if n == 1 or len(points) <= 1:
        it = map(func, points)
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(it, total=len(points), desc="sweep", leave=False)
        return list(it)
    chunk = chunksize or max(1, len(points) // (4 * n))
    # one BLAS thread per worker: the workers are the parallelism (benchmarks/sweeps.py measured
    # a 2-worker pool 3x slower than one process when each worker's OpenBLAS used both cores)
    with ProcessPoolExecutor(max_workers=n, initializer=_one_blas_thread) as pool:
        it = pool.map(func, points, chunksize=chunk)
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(it, total=len(points), desc="sweep", leave=False)
        return list(it)


def _sweep_on_cluster(func: Callable[[Any], T], points: list[Any], scheduler: str, progress: bool,
                      chunksize: int | None = None) -> list[T]:
    """The sweep on the Dask cluster at ``scheduler``: one task per point, results in point order."""
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise SchedulerAddressError(
            f"sweep: scheduler must be the address of a Dask scheduler such as 'tcp://127.0.0.1:8786'; got {scheduler!r}"
        )
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise DistributedMissingError(
            f"sweep: scheduler={scheduler!r} needs dask.distributed, which is not installed; {_INSTALL_HINT}"
        ) from exc
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:
        _close_half_started_client(exc, Client)
        if isinstance(exc, OSError | TimeoutError):  # distributed raises OSError("Timed out trying to connect ...")
            raise SchedulerUnreachableError(
                f"sweep: cannot reach the Dask scheduler at {scheduler!r} within {CONNECT_TIMEOUT:g} s "
                f"({type(exc).__name__}: {exc}); is a scheduler running there and reachable from this machine?"
            ) from exc
        if isinstance(exc, ValueError):
            raise SchedulerAddressError(
                f"sweep: {scheduler!r} is not a valid Dask scheduler address ({exc}); "
                f"expected e.g. 'tcp://127.0.0.1:8786'"
            ) from exc
        raise
    with client:
        # points in batches, several per worker: one task per cheap point costs more in scheduling
        # than the point itself (benchmarks/sweeps.py: 441 points of 4 ms ran slower than one process)
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        size = chunksize or max(1, len(points) // (4 * workers))
        batches = [points[i:i + size] for i in range(0, len(points), size)]
        futures = client.map(_apply_batch, [func] * len(batches), batches, pure=False)
        if progress:
            from tqdm.auto import tqdm

            done = as_completed(futures, loop=client.loop)  # the client is not the default: give its loop
            for _ in tqdm(done, total=len(futures), desc="sweep", leave=False, file=sys.stderr):
                pass
        return [r for batch in client.gather(futures) for r in batch]


def _apply_batch(func: Callable[[Any], T], batch: list[Any]) -> list[T]:
    """One cluster task: ``func`` over a batch of points, in order."""
    return [func(p) for p in batch]


def _close_half_started_client(exc: BaseException, client_type: type) -> None:
    """Close the ``Client`` whose constructor raised ``exc``, if distributed left it open.

    On some failures (e.g. a malformed address) ``Client.__init__`` raises with the client still
    "connecting"; its ``__del__`` would then block the interpreter's exit for twice the timeout.
    The half-built client is only reachable through the traceback's frames.
    """
    seen: set[int] = set()
    for frame, _ in traceback.walk_tb(exc.__traceback__):
        obj = frame.f_locals.get("self")
        if isinstance(obj, client_type) and id(obj) not in seen:
            seen.add(id(obj))
            with contextlib.suppress(Exception):
                obj.close(timeout=CONNECT_TIMEOUT)


def _one_blas_thread() -> None:
    """Pool initializer: limit the BLAS / OpenMP thread pools of a worker process to one thread."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
