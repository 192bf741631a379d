"""Sweeps: the local pool and a Dask cluster give ``[func(p) for p in points]``, in order.

The Dask tests run a two-process ``LocalCluster`` on loopback; they are skipped when
``dask.distributed`` is not installed (``pip install 'ilc-workbench[cluster]'``).
"""

from __future__ import annotations

import functools
import http.server
import importlib.util
import os
import shutil
import socket
import sys
import threading
import time

import numpy as np
import pytest

from workbench import KimBien, Plant, lift, run_trials
from workbench.exceptions import ArgumentError, WorkbenchError
from workbench.sweeps import (
    CONNECT_TIMEOUT,
    ClusterError,
    DistributedMissingError,
    NotASchedulerError,
    NoWorkersError,
    SchedulerAddressError,
    SchedulerUnreachableError,
    sweep,
)

HAS_DISTRIBUTED = importlib.util.find_spec("distributed") is not None
needs_distributed = pytest.mark.skipif(
    not HAS_DISTRIBUTED, reason="dask.distributed is not installed (pip install 'ilc-workbench[cluster]')"
)

H = 0.005  # a coarse Kim-Bien grid (200 samples) keeps a point at a few milliseconds
N = 200
# Kim-Bien points, shuffled so that "in order" cannot come from sorted points
POINTS = [(float(phi), float(theta)) for phi in np.linspace(0.0, 2.0, 4) for theta in np.linspace(0.0, 2.0, 3)]
POINTS = [POINTS[i] for i in np.random.default_rng(0).permutation(len(POINTS))]


@functools.lru_cache(maxsize=1)
def _lifted():
    plant = Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], [[0.0, 1.0]]).discretize(H)
    return lift(plant, N)


def kim_bien_point(p: tuple[float, float]) -> tuple[float, float]:
    """One point of Figs. 2, 3 on the coarse grid: ``(sum_k int|e_k|, int|e_last|)`` over 5 trials."""
    phi, theta = p
    t = (np.arange(N) + 1) * H
    ref = (12 * t * (1 - t))[:, None]
    hist = run_trials(_lifted(), KimBien(gamma=0.7, lam=0.7, phi=phi, theta=theta, time="continuous"), ref, 5)
    iae = hist.iae[:, 0]
    return float(iae.sum()), float(iae[-1])


def fails_at_three(x: int) -> int:
    if x == 3:
        raise ValueError("point 3 is bad")
    return x


def closed_port() -> int:
    """A loopback port that nothing listens on (bound, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def expected():
    return [kim_bien_point(p) for p in POINTS]


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed")
    environ = dict(os.environ)  # the nannies set OMP_NUM_THREADS=1 etc. here: keep it from later tests
    try:
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as c:
            yield c
    finally:
        for k in set(os.environ) - set(environ):
            del os.environ[k]
        os.environ.update({k: v for k, v in environ.items() if os.environ.get(k) != v})


# ----------------------------------------------------------------------------- local
@pytest.mark.parametrize("workers", [1, 2])
def test_local_sweep_equals_the_list_comprehension(workers, expected):
    assert sweep(kim_bien_point, POINTS, workers=workers) == expected


def test_local_sweep_keeps_the_order_with_small_chunks():
    points = list(range(37, 0, -1))
    assert sweep(abs, points, workers=2, chunksize=3) == points


def test_local_sweep_rejects_no_workers():
    with pytest.raises(ValueError, match="workers must be >= 1"):
        sweep(abs, [1, 2], workers=0)


# ----------------------------------------------------------------------------- Dask cluster
@needs_distributed
def test_cluster_sweep_equals_the_local_sweep(cluster, expected):
    assert sweep(kim_bien_point, POINTS, scheduler=cluster.scheduler_address) == expected


@needs_distributed
def test_cluster_sweep_with_progress_and_odd_points(cluster, capsys):
    # tuples whose first item is callable must reach func as they are, not as Dask tasks
    points = [(abs, -1), [1, 2], {"a": (len, "ab")}, 5, ()]
    got = sweep(repr, points, scheduler=cluster.scheduler_address, progress=True)
    assert got == [repr(p) for p in points]
    assert "sweep" in capsys.readouterr().err
    assert sweep(abs, [], scheduler=cluster.scheduler_address) == []


@needs_distributed
def test_cluster_sweep_raises_the_function_error(cluster):
    with pytest.raises(ValueError, match="point 3 is bad"):
        sweep(fails_at_three, list(range(6)), scheduler=cluster.scheduler_address)


@needs_distributed
def test_cluster_sweep_closes_its_client(cluster):
    import distributed

    sweep(abs, [-1, -2], scheduler=cluster.scheduler_address)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as probe:
        clients = probe.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.clients))
    assert len([c for c in clients if c != "fire-and-forget"]) == 1  # only the probe itself


@needs_distributed
def test_unreachable_scheduler_raises_quickly():
    address = f"tcp://127.0.0.1:{closed_port()}"
    t0 = time.perf_counter()
    with pytest.raises(SchedulerUnreachableError, match="cannot reach the Dask scheduler at") as info:
        sweep(abs, [1, 2], scheduler=address)
    assert time.perf_counter() - t0 < 15
    assert address in str(info.value)
    assert isinstance(info.value, WorkbenchError) and isinstance(info.value, ConnectionError)
    assert CONNECT_TIMEOUT < 15


@needs_distributed
@pytest.mark.parametrize("address", ["", "foo://127.0.0.1:8786", "tcp://127.0.0.1", "tcp://127.0.0.1:port",
                                     "inproc://127.0.0.1/1/2", "ucx://127.0.0.1:8786", "ws://127.0.0.1:8786",
                                     "http://127.0.0.1:8787", "tcp://127.0.0.1:0", "tcp://127.0.0.1:70000",
                                     "127.0.0.1:8786", "tcp://:8786", "tcp://host:8786/path"])
def test_malformed_address(address):
    with pytest.raises(SchedulerAddressError, match="scheduler") as info:
        sweep(abs, [1, 2], scheduler=address)
    assert isinstance(info.value, ValueError) and isinstance(info.value, ClusterError)
    if address:
        assert repr(address) in str(info.value)


def test_missing_distributed_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes ``import distributed`` fail
    with pytest.raises(DistributedMissingError, match=r"pip install 'ilc-workbench\[cluster\]'") as info:
        sweep(abs, [1, 2], scheduler="tcp://127.0.0.1:8786")
    assert "tcp://127.0.0.1:8786" in str(info.value)
    assert isinstance(info.value, WorkbenchError) and isinstance(info.value, ImportError)


# ----------------------------------------------------------------------------- hostile or empty schedulers
@pytest.fixture
def http_port():
    """A real ``http.server`` on loopback (what the dashboard port or a web service looks like)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    server.RequestHandlerClass.log_message = lambda *a: None  # keep the test output quiet
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server.server_address[1]
    server.shutdown()
    server.server_close()


@pytest.fixture
def silent_port():
    """A loopback port that accepts connections and never says anything."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        s.listen(8)
        yield s.getsockname()[1]


@needs_distributed
@pytest.mark.parametrize("which", ["http_port", "silent_port"])
def test_not_a_scheduler_fails_within_the_timeout(which, request):
    # distributed.Client(timeout=3) alone waits for ever on a silent port (measured: killed after 120 s)
    address = f"tcp://127.0.0.1:{request.getfixturevalue(which)}"
    t0 = time.perf_counter()
    with pytest.raises(NotASchedulerError, match="did not answer as a Dask scheduler within 0.5 s") as info:
        sweep(abs, [1, 2], scheduler=address, connect_timeout=0.5)
    elapsed = time.perf_counter() - t0
    assert 0.5 <= elapsed < 4.0  # the handshake is waited for, and for no longer than the bound (+ slack)
    assert repr(address) in str(info.value)
    assert isinstance(info.value, SchedulerUnreachableError) and isinstance(info.value, ArgumentError)


@needs_distributed
def test_not_a_scheduler_exits_2_from_the_cli(silent_port, tmp_path, capsys):
    from workbench.cli import main

    problem = os.path.join(os.path.dirname(__file__), "..", "..", "problems", "example_servo.toml")
    t0 = time.perf_counter()
    code = main(["sweep", problem, "--grid", "design.NOILC.R=1e-6,1e-4", "--scheduler", f"tcp://127.0.0.1:{silent_port}",
                 "--out", str(tmp_path)])
    assert code == 2
    assert time.perf_counter() - t0 < CONNECT_TIMEOUT + 10
    assert "did not answer as a Dask scheduler" in capsys.readouterr().err


@needs_distributed
def test_scheduler_without_workers_fails_after_the_worker_timeout():
    import distributed

    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0", worker_dashboard_address=None) as empty:
        t0 = time.perf_counter()
        with pytest.raises(NoWorkersError, match="has no workers and none joined within 0.5 s") as info:
            sweep(abs, [1, 2], scheduler=empty.scheduler_address, worker_timeout=0.5)
        assert 0.5 <= time.perf_counter() - t0 < 5.0
        assert isinstance(info.value, ArgumentError) and isinstance(info.value, ClusterError)
        empty.scale(1)  # a worker joins: the same scheduler now runs the sweep
        assert sweep(abs, [-3, -1, -2], scheduler=empty.scheduler_address, worker_timeout=30) == [3, 1, 2]


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"connect_timeout": 0}, "connect_timeout must be a positive finite number of seconds; got 0"),
    ({"connect_timeout": float("nan")}, "connect_timeout must be a positive finite"),
    ({"worker_timeout": float("inf")}, "worker_timeout must be a positive finite number of seconds; got inf"),
    ({"worker_timeout": -1.0}, "worker_timeout must be a positive finite"),
])
def test_bad_timeouts(kwargs, fragment):
    with pytest.raises(ArgumentError, match=fragment):
        sweep(abs, [1], scheduler="tcp://127.0.0.1:8786", **kwargs)


def test_only_tcp_and_tls_schemes_are_named():
    with pytest.raises(SchedulerAddressError, match=r"only tcp:// and tls:// are accepted") as info:
        sweep(abs, [1], scheduler="ucx://127.0.0.1:8786")
    assert isinstance(info.value, ArgumentError)


@needs_distributed
@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl is needed to make a test certificate")
def test_tls_scheduler_with_security_passed_through(tmp_path):
    import subprocess

    import distributed
    from distributed.security import Security

    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
                    "-days", "1", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
                   check=True, capture_output=True, timeout=60)
    pem = {f"tls_{who}_{what}": str(path) for who in ("client", "scheduler", "worker")
           for what, path in (("cert", cert), ("key", key))}
    security = Security(tls_ca_file=str(cert), require_encryption=True, **pem)
    with distributed.LocalCluster(n_workers=1, processes=False, protocol="tls", host="127.0.0.1", security=security,
                                  dashboard_address=":0", worker_dashboard_address=None) as tls_cluster:
        address = tls_cluster.scheduler_address
        assert address.startswith("tls://")
        assert sweep(abs, [-4, 2, -1], scheduler=address, security=security) == [4, 2, 1]
        # without the certificates: a clear, bounded refusal, never a hang
        t0 = time.perf_counter()
        with pytest.raises(NotASchedulerError, match="pass security="):
            sweep(abs, [1], scheduler=address, connect_timeout=1.0)
        assert time.perf_counter() - t0 < 5.0
