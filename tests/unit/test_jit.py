"""``workbench._jit``: kernels compile on their first call, agree with their Python function, and step
aside (with one notice) when numba is switched off."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from workbench import _jit

pytestmark = pytest.mark.skipif(not _jit.available(), reason="numba is not installed")


@_jit.njit
def _recursion(a: float, u: np.ndarray) -> np.ndarray:
    """x(i+1) = a x(i) + u(i): a loop numba compiles and Python runs alike."""
    x = np.empty(u.size + 1)
    x[0] = 0.0
    for i in range(u.size):
        x[i + 1] = a * x[i] + u[i]
    return x


def test_kernel_compiles_on_first_call_and_matches_its_python_function():
    u = np.random.default_rng(1).standard_normal(500)
    assert _recursion._compiled is None or callable(_recursion._compiled)
    got = _recursion(0.9, u)
    ref = _recursion.py_func(0.9, u)
    assert _recursion._compiled is not None and _recursion._compiled is not _recursion.py_func
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14)
    # the closed form for a constant input: x(n) = (1 - a^n) / (1 - a)
    x = _recursion(0.5, np.ones(30))
    np.testing.assert_allclose(x[-1], (1 - 0.5**30) / 0.5, rtol=1e-15)


def _run(code: str, **env: str) -> subprocess.CompletedProcess:
    import os

    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, **env})


def test_switched_off_kernels_run_their_python_function_and_the_notice_is_printed_once():
    res = _run("""
        import sys
        from workbench import _jit
        print(_jit.available())
        _jit.notice("the Riccati sweep", "the banded LAPACK solve")
        _jit.notice("the Riccati sweep", "the banded LAPACK solve")
        print("numba" in sys.modules)
    """, WORKBENCH_NO_JIT="1")
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["False", "False"]
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("workbench:")]
    assert lines == ["workbench: the Riccati sweep: WORKBENCH_NO_JIT is set; using the banded LAPACK solve"]


def test_defining_a_kernel_imports_nothing():
    res = _run("""
        import sys
        from workbench._jit import njit
        @njit
        def f(x):
            return x + 1
        print("numba" in sys.modules)
    """)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"
