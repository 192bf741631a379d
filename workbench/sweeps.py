"""Parameter sweeps on a local process pool or on a Dask cluster.

``sweep(func, points)`` evaluates a picklable function at every point and returns the results
in the order of the points, whether it ran in one process, several, or on the workers of a
Dask cluster (``scheduler="tcp://host:8786"``; needs ``pip install 'ilc-workbench[cluster]'``).

Safety: Dask moves *pickled* tasks and results between the client, the scheduler and the workers,
and unpickling runs code. Point ``scheduler=`` only at a cluster you trust, on a network you trust;
across machines use ``tls://`` with certificates (``security=`` a ``distributed.Security``, or Dask's
configuration ``distributed.comm.tls.*``).

Nothing waits for ever: before the client is built, the address is checked (``tcp://`` or ``tls://``,
a host and a port), the port is connected to and asked for its Dask identity, each within
``connect_timeout`` (:data:`CONNECT_TIMEOUT`) seconds, so an HTTP server or a port that accepts and
stays silent fails in bounded time (:class:`NotASchedulerError`); a scheduler without workers fails
after ``worker_timeout`` (:data:`WORKER_TIMEOUT`) seconds (:class:`NoWorkersError`). All are
``ArgumentError``: the CLI exits 2.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import re
import socket
import sys
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any, TypeVar

from workbench.exceptions import (  # noqa: F401 - re-exported
    ArgumentTypeError,
    ClusterError,
    DistributedMissingError,
    NotASchedulerError,
    NoWorkersError,
    OutOfRangeError,
    SchedulerAddressError,
    SchedulerUnreachableError,
    WorkbenchError,
)

__all__ = [
    "CONNECT_TIMEOUT", "ClusterError", "DistributedMissingError", "NoWorkersError", "NotASchedulerError",
    "SCHEMES", "SchedulerAddressError", "SchedulerUnreachableError", "WORKER_TIMEOUT", "sweep",
]

T = TypeVar("T")

#: Seconds to wait for a Dask scheduler to answer before :class:`SchedulerUnreachableError`.
CONNECT_TIMEOUT = 5.0
#: Seconds to wait for the first worker of a scheduler that has none before :class:`NoWorkersError`.
WORKER_TIMEOUT = 30.0
#: The address schemes accepted for ``scheduler=``.
SCHEMES = ("tcp", "tls")
# scheme://host:port, host a name, an IPv4 address or a bracketed IPv6 address
_ADDRESS = re.compile(r"(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://(?P<host>\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+):(?P<port>[^/]*)")

_INSTALL_HINT = "pip install 'ilc-workbench[cluster]'"


def sweep(
    func: Callable[[Any], T],
    points: Sequence[Any],
    workers: int | None = None,
    progress: bool = False,
    chunksize: int | None = None,
    *,
    scheduler: str | None = None,
    security: Any = None,
    connect_timeout: float | None = None,
    worker_timeout: float | None = None,
) -> list[T]:
    """``[func(p) for p in points]``, on ``workers`` processes (``None``: all cores; ``1``: here).

    ``func`` must be importable by the workers (a module-level function). Each local worker, this
    process included when ``workers=1``, runs its points with one BLAS / OpenMP thread
    (``threadpoolctl.threadpool_limits(1)``; restored afterwards in this process): the workers are the
    parallelism.

    Parameters
    ----------
    func
        The function of one point; picklable (module-level) whenever it runs outside this process.
    points
        The points, each passed to ``func`` as its single argument.
    workers
        Local processes (``None``: all cores; ``1``: in this process, with one BLAS thread). Ignored
        with ``scheduler``: the cluster decides.
    progress
        Show a tqdm progress bar on stderr.
    chunksize
        Points per task (``None``: about four tasks per worker, local or on the cluster).
    scheduler
        The address of a running Dask scheduler (e.g. ``"tcp://127.0.0.1:8786"``). When given, the
        points run on that cluster's workers through a ``distributed.Client`` that is closed
        afterwards; the workers must be able to import ``func``'s module. Only ``tcp://`` and
        ``tls://`` addresses. The scheduler runs pickled tasks: it must be trusted.
    security
        A ``distributed.Security`` (TLS certificates) for the client; ``None``: Dask's configuration
        (``distributed.comm.tls.ca-file``, ``.client.cert``, ``.client.key``, e.g. from the environment
        ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``).
    connect_timeout
        Seconds for the connection and the identity handshake (default :data:`CONNECT_TIMEOUT`).
    worker_timeout
        Seconds to wait for a first worker when the scheduler has none (default :data:`WORKER_TIMEOUT`).

    Returns
    -------
    list
        The results, in the order of ``points``.

    Raises
    ------
    OutOfRangeError
        ``workers < 1``, or a timeout that is not a positive finite number of seconds.
    SchedulerAddressError
        ``scheduler`` is empty or not a ``tcp://host:port`` / ``tls://host:port`` address.
    DistributedMissingError
        ``scheduler`` was given but ``dask.distributed`` is not installed.
    SchedulerUnreachableError
        Nothing accepts connections at the address within ``connect_timeout`` seconds.
    NotASchedulerError
        Something accepts, but does not answer as a Dask scheduler within ``connect_timeout`` seconds
        (an HTTP server, the dashboard port, a silent port); a ``SchedulerUnreachableError``.
    NoWorkersError
        The scheduler has no workers and none joined within ``worker_timeout`` seconds.
    """
    points = list(points)
    if scheduler is not None:
        if workers is not None and workers < 1:
            raise OutOfRangeError(f"sweep: workers must be >= 1; got {workers}")
        return _sweep_on_cluster(func, points, scheduler, progress, chunksize, security=security,
                                 connect_timeout=_seconds("connect_timeout", connect_timeout, CONNECT_TIMEOUT),
                                 worker_timeout=_seconds("worker_timeout", worker_timeout, WORKER_TIMEOUT))
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise OutOfRangeError(f"sweep: workers must be >= 1; got {workers}")
    if n == 1 or len(points) <= 1:
        it = map(func, points)
        if progress:
            from tqdm.auto import tqdm

            it = tqdm(it, total=len(points), desc="sweep", leave=False)
        if n > 1:  # a single point of a parallel sweep: its own BLAS threads may use the cores
            return list(it)
        # one worker is one core, with one BLAS thread like each pool worker (issue 14: without the limit
        # OpenBLAS's threads on the small matrices of a sweep made one worker 5.7x slower than the pool)
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):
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


def _seconds(arg: str, value: float | None, default: float) -> float:
    """A timeout in seconds: ``default`` for ``None``, else a positive finite number."""
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ArgumentTypeError(f"sweep: {arg} must be a number of seconds; got {type(value).__name__}")
    if not 0 < value < float("inf"):
        raise OutOfRangeError(f"sweep: {arg} must be a positive finite number of seconds; got {value!r}")
    return float(value)


def _parse_address(scheduler: Any) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a ``tcp://host:port`` or ``tls://host:port`` scheduler address."""
    example = "expected e.g. 'tcp://127.0.0.1:8786' or 'tls://scheduler.example:8786'"
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise SchedulerAddressError(
            f"sweep: scheduler must be the address of a Dask scheduler; {example}; got {scheduler!r}"
        )
    m = _ADDRESS.fullmatch(scheduler.strip())
    if m is None:
        raise SchedulerAddressError(f"sweep: {scheduler!r} is not a valid Dask scheduler address "
                                    f"(scheme://host:port); {example}")
    if m["scheme"].lower() not in SCHEMES:
        raise SchedulerAddressError(f"sweep: scheduler {scheduler!r} has the scheme {m['scheme']!r}; only "
                                    f"{' and '.join(f'{x}://' for x in SCHEMES)} are accepted; {example}")
    port = m["port"]
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise SchedulerAddressError(f"sweep: scheduler {scheduler!r} has the port {port!r}; expected an integer "
                                    f"in 1..65535; {example}")
    return m["scheme"].lower(), m["host"].strip("[]"), int(port)


def _probe_scheduler(scheduler: str, host: str, port: int, security: Any, timeout: float) -> dict:
    """Connect to ``scheduler`` and ask for its Dask identity, each step within ``timeout`` seconds.

    Returns the identity (``{"type": "Scheduler", "workers": {...}, ...}``). A refused or timed-out TCP
    connection is :class:`SchedulerUnreachableError`; a port that accepts but does not complete Dask's
    handshake and ``identity`` call (an HTTP server answers with garbage, a silent port with nothing) is
    :class:`NotASchedulerError`. ``distributed.Client(timeout=...)`` alone does not bound the handshake:
    against a silent port it waits for ever.
    """
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise SchedulerUnreachableError(
            f"sweep: cannot reach the Dask scheduler at {scheduler!r} within {timeout:g} s "
            f"({type(exc).__name__}: {exc}); is a scheduler running there and reachable from this machine?"
        ) from exc

    from distributed.comm import connect

    async def identity() -> Any:
        kwargs = security.get_connection_args("client") if security is not None else {}
        comm = await connect(scheduler, timeout=timeout, **kwargs)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded() -> Any:
        return await asyncio.wait_for(identity(), timeout)

    # a thread of its own: the caller may already run an event loop (a notebook)
    with ThreadPoolExecutor(max_workers=1) as ex:
        try:
            reply = ex.submit(asyncio.run, bounded()).result()
        except Exception as exc:
            reply = exc
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        if isinstance(reply, BaseException):
            got = f"{type(reply).__name__}: {reply or 'no complete Dask handshake'}"
        else:
            got = f"the reply {reply!r:.80}"
        raise NotASchedulerError(
            f"sweep: {scheduler!r} accepts connections but did not answer as a Dask scheduler within {timeout:g} s "
            f"({got}); is this the scheduler's port (8786 by default) and not e.g. its dashboard (8787) "
            f"or another service? For a tls:// scheduler, pass security= or set Dask's distributed.comm.tls.* "
            f"configuration"
        ) from (reply if isinstance(reply, BaseException) else None)
    return reply


def _sweep_on_cluster(func: Callable[[Any], T], points: list[Any], scheduler: str, progress: bool,
                      chunksize: int | None = None, *, security: Any = None,
                      connect_timeout: float = CONNECT_TIMEOUT, worker_timeout: float = WORKER_TIMEOUT) -> list[T]:
    """The sweep on the Dask cluster at ``scheduler``: one task per point, results in point order."""
    _, host, port = _parse_address(scheduler)
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise DistributedMissingError(
            f"sweep: scheduler={scheduler!r} needs dask.distributed, which is not installed; {_INSTALL_HINT}"
        ) from exc
    scheduler = scheduler.strip()
    identity = _probe_scheduler(scheduler, host, port, security, connect_timeout)
    try:
        client = Client(scheduler, timeout=connect_timeout, set_as_default=False, security=security)
    except Exception as exc:
        _close_half_started_client(exc, Client)
        if isinstance(exc, OSError | TimeoutError):  # distributed raises OSError("Timed out trying to connect ...")
            raise SchedulerUnreachableError(
                f"sweep: cannot reach the Dask scheduler at {scheduler!r} within {connect_timeout:g} s "
                f"({type(exc).__name__}: {exc}); is a scheduler running there and reachable from this machine?"
            ) from exc
        if isinstance(exc, ValueError):
            raise SchedulerAddressError(
                f"sweep: {scheduler!r} is not a valid Dask scheduler address ({exc}); "
                f"expected e.g. 'tcp://127.0.0.1:8786'"
            ) from exc
        raise
    if not identity.get("workers") and points:
        try:
            client.wait_for_workers(1, timeout=worker_timeout)
        except TimeoutError as exc:
            client.close(timeout=connect_timeout)
            raise NoWorkersError(
                f"sweep: the Dask scheduler at {scheduler!r} has no workers and none joined within "
                f"{worker_timeout:g} s; start workers (dask worker {scheduler}) or pass a larger worker_timeout"
            ) from exc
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
