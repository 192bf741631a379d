r"""Compiled state-space loops: simulation, the lifted products ``G u`` and ``G^T e``, Markov parameters.

Every loop here is the plain recursion of a sampled plant

.. math:: x(i+1) = A x(i) + B u(i) + w(i), \qquad y(i) = C x(i) + D u(i),

written once as a numba kernel (:mod:`workbench._jit`: compiled on first call, cached on disk) and
once as the NumPy loop the workbench has always used, which runs when numba is unavailable (one
notice on stderr) and for short signals (below :data:`COMPILED_MIN_SAMPLES`, or
:data:`COLD_MIN_SAMPLES` while numba is not yet loaded: importing it would cost more than the
loop). The two agree to round-off: the same operations, summed in another order.

Why not ``scipy.signal.lfilter`` for one input and one output? Its transfer-function coefficients
lose accuracy where poles cluster: for :math:`1/(s+1)^3` sampled at 10 ms (a triple pole at
0.990) the coefficient rounding moves the poles by about :math:`\epsilon^{1/3}` and the output
differs from the state-space recursion by 6e-10 of its scale at :math:`N = 10^5`; it also gives
no state trajectory, which :class:`~workbench.plants.SimulationResult` carries. The compiled
state-space loop is exact to round-off and within a small factor of ``lfilter``'s speed.

The adjoint (Amann, Owens and Rogers' :math:`G^T`) is the backward sweep of the transposed system,

.. math:: \lambda(l-1) = A^T \lambda(l) + C^T \tilde e(l), \qquad (G^T e)(l) = B^T \lambda(l) + D^T \tilde e(l),

from :math:`\lambda(N + r - 1) = 0`, where :math:`\tilde e(m) = e(m - r)` is the error at output
sample :math:`m` (zero before :math:`r`).
"""

from __future__ import annotations

import numpy as np

from . import _jit

__all__ = [
    "COLD_MIN_SAMPLES", "COMPILED_MIN_SAMPLES", "finite_signal", "markov", "markov_reference", "simulate",
    "simulate_reference", "trial_adjoint", "trial_output", "use_compiled", "worth_compiling",
]

#: Signals shorter than this run the NumPy loop (a few milliseconds at most): the compiled loop would
#: first cost the import of numba (about half a second) to a program that simulates only short trials.
COMPILED_MIN_SAMPLES = 1000
#: ... and so do signals shorter than this while numba is not yet loaded in the process: importing it and
#: loading the cached kernels costs about 1-1.5 s here, the NumPy loop about 8 us per sample, so a check
#: or a short study of trials of a few thousand samples is faster without it (``workbench check
#: example_servo``, N = 1000, stays under 2 s). Once numba is loaded, every signal from
#: COMPILED_MIN_SAMPLES up runs compiled.
COLD_MIN_SAMPLES = 20000

#: A Markov sequence stops early once every entry of ``A^k B`` is below this (the rest is zero).
_MARKOV_STOP = 1e-300


def worth_compiling(n: int) -> bool:
    """True if a loop of ``n`` samples is long enough to run compiled (see :data:`COLD_MIN_SAMPLES`);
    whether it can (numba present, not switched off) is :func:`workbench._jit.available`."""
    return n >= COMPILED_MIN_SAMPLES and (n >= COLD_MIN_SAMPLES or _jit.loaded())


def use_compiled(n: int, what: str) -> bool:
    """True if a loop of ``n`` samples runs compiled; tells the user once when numba is missing."""
    if not worth_compiling(n):
        return False
    if _jit.available():
        return True
    _jit.notice(what, "the NumPy loop")
    return False


# ---------------------------------------------------------------------------- kernels
@_jit.njit
def _simulate_kernel(A, B, C, D, u, x0, w, has_w):  # pragma: no cover - compiled; py_func tested
    """States ``X`` (n + 1, nx) and outputs ``y`` (n, ny) of the recursion (module docstring)."""
    n, nx, nu, ny = u.shape[0], A.shape[0], B.shape[1], C.shape[0]
    X = np.empty((n + 1, nx))
    y = np.empty((n, ny))
    for k in range(nx):
        X[0, k] = x0[k]
    for i in range(n):
        for k in range(ny):
            s = 0.0
            for j in range(nx):
                s += C[k, j] * X[i, j]
            for j in range(nu):
                s += D[k, j] * u[i, j]
            y[i, k] = s
        for k in range(nx):
            s = w[i, k] if has_w else 0.0
            for j in range(nx):
                s += A[k, j] * X[i, j]
            for j in range(nu):
                s += B[k, j] * u[i, j]
            X[i + 1, k] = s
    return X, y


@_jit.njit
def _trial_kernel(A, B, C, D, u, x0, w, has_w, r):  # pragma: no cover - compiled; py_func tested
    """Outputs ``y(r), ..., y(N - 1 + r)`` for inputs ``u(0..N-1)`` (and ``w``), zero input past the
    trial; the state lives in two vectors (O(N) memory for the output only)."""
    N, nx, nu, ny = u.shape[0], A.shape[0], B.shape[1], C.shape[0]
    out = np.empty((N, ny))
    x = x0.copy()
    xn = np.empty(nx)
    for i in range(N + r):
        if i >= r:
            for k in range(ny):
                s = 0.0
                for j in range(nx):
                    s += C[k, j] * x[j]
                if i < N:
                    for j in range(nu):
                        s += D[k, j] * u[i, j]
                out[i - r, k] = s
        if i == N + r - 1:
            break
        for k in range(nx):
            s = w[i, k] if (has_w and i < N) else 0.0
            for j in range(nx):
                s += A[k, j] * x[j]
            if i < N:
                for j in range(nu):
                    s += B[k, j] * u[i, j]
            xn[k] = s
        for k in range(nx):
            x[k] = xn[k]
    return out


@_jit.njit
def _adjoint_kernel(A, B, C, D, e, r):  # pragma: no cover - compiled; py_func tested
    """``(G^T e)(l)`` for ``l = 0..N-1`` by the backward sweep of the module docstring."""
    N, nx, nu, ny = e.shape[0], A.shape[0], B.shape[1], C.shape[0]
    out = np.empty((N, nu))
    lam = np.zeros(nx)
    ln = np.empty(nx)
    for m in range(N + r - 1, -1, -1):
        live = m >= r  # e~(m) = e(m - r), zero before r
        if m < N:
            for k in range(nu):
                s = 0.0
                for j in range(nx):
                    s += B[j, k] * lam[j]
                if live:
                    for j in range(ny):
                        s += D[j, k] * e[m - r, j]
                out[m, k] = s
        if m == 0:
            break
        for k in range(nx):
            s = 0.0
            for j in range(nx):
                s += A[j, k] * lam[j]
            if live:
                for j in range(ny):
                    s += C[j, k] * e[m - r, j]
            ln[k] = s
        for k in range(nx):
            lam[k] = ln[k]
    return out


@_jit.njit
def _markov_kernel(A, B, C, D, n, stop_after, tiny):  # pragma: no cover - compiled; py_func tested
    """``h_0 = D``, ``h_k = C A^(k-1) B``; zero from the first ``k > stop_after`` where ``|A^k B| <= tiny``."""
    nx, nu, ny = A.shape[0], B.shape[1], C.shape[0]
    h = np.zeros((n, ny, nu))
    for a in range(ny):
        for b in range(nu):
            h[0, a, b] = D[a, b]
    v = B.copy()
    vn = np.empty((nx, nu))
    for k in range(1, n):
        for a in range(ny):
            for b in range(nu):
                s = 0.0
                for j in range(nx):
                    s += C[a, j] * v[j, b]
                h[k, a, b] = s
        big = 0.0
        for a in range(nx):
            for b in range(nu):
                s = 0.0
                for j in range(nx):
                    s += A[a, j] * v[j, b]
                vn[a, b] = s
                if abs(s) > big:
                    big = abs(s)
        for a in range(nx):
            for b in range(nu):
                v[a, b] = vn[a, b]
        if k > stop_after and not big > tiny:
            break
    return h


# ---------------------------------------------------------------------------- NumPy references
def simulate_reference(A, B, C, D, u, x0, w=None) -> tuple[np.ndarray, np.ndarray]:
    """The NumPy loop (the workbench's original ``Plant.simulate``): ``(X, y)``."""
    n = u.shape[0]
    bu = u @ B.T
    if w is not None:
        bu = bu + w
    X = np.empty((n + 1, A.shape[0]))
    X[0] = x0
    A_T = A.T
    for i in range(n):
        X[i + 1] = X[i] @ A_T + bu[i]
    y = X[:n] @ C.T + u @ D.T
    return X, y


def markov_reference(A, B, C, D, n: int) -> np.ndarray:
    """The NumPy loop of the original ``Plant.markov`` (before the flush), shape ``(n, ny, nu)``."""
    h = np.empty((n, C.shape[0], B.shape[1]))
    h[0] = D
    v = B.copy()
    for k in range(1, n):
        h[k] = C @ v
        v = A @ v
        # stop early once the powers have decayed to nothing
        if k > 2 * A.shape[0] + 2 and not np.any(np.abs(v) > _MARKOV_STOP):
            h[k + 1 :] = 0.0
            break
    return h


# ---------------------------------------------------------------------------- entry points
def finite_signal(value, width: int, n: int | None = None) -> np.ndarray | None:
    """``value`` itself (as ``(n, width)``, a 1-D array taken as one column) when it is already a float64
    array of that shape with finite entries, else ``None``: the caller then validates it the usual way
    (``as_trial_signal`` / ``as_real_array``, which copy and name the problem).

    The loops only read their input, so a long signal need not be copied: at N = 1e5 the copy costs more
    than the compiled loop itself (fresh pages, one fault each). The entries are finite exactly when
    their sum is not NaN or infinite, unless the sum overflows, and then the caller's check decides.
    """
    if type(value) is not np.ndarray or value.dtype != np.float64:
        return None
    if value.ndim == 1 and width == 1:
        value = value[:, None]
    if value.ndim != 2 or value.shape[1] != width or (n is not None and value.shape[0] != n):
        return None
    with np.errstate(over="ignore", invalid="ignore"):  # inf - inf or an overflow: the caller's check decides
        total = np.add.reduce(value, axis=None)
    if not np.isfinite(total):
        return None
    return value


def _c(a: np.ndarray) -> np.ndarray:
    """C-contiguous, writeable float64: one compiled signature per kernel (numba types a read-only array,
    such as a plant's matrices, apart and would compile the kernel again for it)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def simulate(A, B, C, D, u, x0, w=None) -> tuple[np.ndarray, np.ndarray]:
    """States ``(n + 1, nx)`` and outputs ``(n, ny)`` for ``u`` ``(n, nu)``, ``x0`` ``(nx,)``, ``w`` ``(n, nx)``
    or ``None``; compiled when :func:`use_compiled`, the NumPy loop otherwise."""
    if not use_compiled(u.shape[0], "Plant.simulate"):
        return simulate_reference(A, B, C, D, u, x0, w)
    has_w = w is not None
    ww = _c(w) if has_w else np.zeros((0, A.shape[0]))
    return _simulate_kernel(_c(A), _c(B), _c(C), _c(D), _c(u), _c(x0), ww, has_w)


def trial_output(A, B, C, D, u, r: int, x0=None, w=None, what: str = "LiftedSystem.apply") -> np.ndarray:
    """``y(r), ..., y(N - 1 + r)`` for ``u`` ``(N, nu)`` from ``x0`` (zero if ``None``), with ``w``
    ``(N, nx)`` or ``None``, the input and disturbance zero past the trial: the lifted ``G u + d + G_w w``."""
    N, nx = u.shape[0], A.shape[0]
    x = np.zeros(nx) if x0 is None else x0
    if not use_compiled(N + r, what):
        u_ext = np.vstack([u, np.zeros((r, u.shape[1]))])
        w_ext = None if w is None else np.vstack([w, np.zeros((r, nx))])
        return simulate_reference(A, B, C, D, u_ext, x, w_ext)[1][r:]
    has_w = w is not None
    ww = _c(w) if has_w else np.zeros((0, nx))
    return _trial_kernel(_c(A), _c(B), _c(C), _c(D), _c(u), _c(x), ww, has_w, int(r))


def trial_adjoint(A, B, C, D, e, r: int) -> np.ndarray:
    """:math:`G^T e` as ``(N, nu)`` for ``e`` ``(N, ny)``: the backward sweep (module docstring), or
    the NumPy loop on the adjoint system ``(A^T, C^T, B^T, D^T)`` run on the time-reversed error."""
    N = e.shape[0]
    if not use_compiled(N + r, "LiftedSystem.apply_adjoint"):
        # (G^T e)(l) = sum_{i>=l} h_{i-l+r}^T e(i): an anti-causal filter with the shift r
        rev = np.vstack([e[::-1], np.zeros((r, e.shape[1]))])
        y = simulate_reference(A.T, C.T, B.T, D.T, rev, np.zeros(A.shape[0]))[1][r:]
        return y[::-1]
    return _adjoint_kernel(_c(A), _c(B), _c(C), _c(D), _c(e), int(r))


def markov(A, B, C, D, n: int) -> np.ndarray:
    """The Markov parameters ``(n, ny, nu)`` before the flush (see ``Plant.markov``)."""
    if not use_compiled(n, "Plant.markov"):
        return markov_reference(A, B, C, D, n)
    return _markov_kernel(_c(A), _c(B), _c(C), _c(D), int(n), 2 * A.shape[0] + 2, _MARKOV_STOP)
