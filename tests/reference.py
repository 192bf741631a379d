"""Independent reference computations for the tests (numpy/scipy only, no workbench code).

Transfer functions are evaluated from polynomials (``scipy.signal.ss2tf`` for a state-space
plant, the raw coefficients for a filter) with ``numpy.polyval``; suprema are taken by brute
force on a dense uniform grid, then on two successively finer grids around the best sample, so
that the reference is accurate far below the tolerances the tests use.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.signal as sig


def dense_sup(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, n: int = 200_001,
              zoom_rounds: int = 2, n_zoom: int = 2001) -> tuple[float, float]:
    """``(max f, argmax)`` over ``[lo, hi]``: ``n`` samples, then ``zoom_rounds`` finer grids."""
    w = np.linspace(lo, hi, n)
    v = f(w)
    k = int(np.argmax(v))
    best_v, best_w = float(v[k]), float(w[k])
    for _ in range(zoom_rounds):
        a, b = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
        w = np.linspace(a, b, n_zoom)
        v = f(w)
        k = int(np.argmax(v))
        if v[k] > best_v:
            best_v, best_w = float(v[k]), float(w[k])
    return best_v, best_w


def plant_response(A, B, C, D, z: np.ndarray) -> np.ndarray:
    """``G(z)`` of ``(A, B, C, D)`` from its transfer-function polynomials: shape ``(len(z), ny, nu)``."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    ny, nu = C.shape[0], B.shape[1]
    out = np.empty((z.size, ny, nu), dtype=complex)
    for k in range(nu):
        nums, den = sig.ss2tf(A, B, C, D, input=k)
        dz = np.polyval(den, z)
        for j in range(ny):
            out[:, j, k] = np.polyval(nums[j], z) / dz
    return out


def filter_row_response(nums, dens, z: np.ndarray) -> np.ndarray:
    """A filter row ``(num_j / den_j)_j`` at ``z`` from raw polynomials: shape ``(len(z), n_channels)``."""
    return np.stack([np.polyval(n, z) / np.polyval(d, z) for n, d in zip(nums, dens, strict=True)], axis=1)


def criterion_function(plant, rows_polys) -> Callable[[np.ndarray], np.ndarray]:
    r"""``w -> |1 - H G|`` (one input) or ``sigma_max(I - G H)`` (square), evaluated independently.

    ``rows_polys`` is a list (one per plant input) of ``(nums, dens)`` polynomial lists.
    """
    dt = plant.dt
    A, B, C, D = (np.array(m) for m in (plant.A, plant.B, plant.C, plant.D))
    nu, ny = B.shape[1], C.shape[0]

    def f(w: np.ndarray) -> np.ndarray:
        z = np.exp(1j * np.asarray(w, dtype=float) * dt)
        G = plant_response(A, B, C, D, z)  # (n, ny, nu)
        H = np.stack([filter_row_response(n, d, z) for n, d in rows_polys], axis=1)  # (n, nu, ny)
        if nu == 1:
            return np.abs(1.0 - np.einsum("nj,nj->n", H[:, 0, :], G[:, :, 0]))
        S = np.eye(ny)[None] - G @ H
        return np.linalg.svd(S, compute_uv=False)[:, 0]

    return f


def markov_parameters(A, B, C, n: int) -> np.ndarray:
    """``h_k = C A^{k-1} B`` for ``k = 1..n`` (``h_0 = D`` is not included): shape ``(n, ny, nu)``."""
    A, B, C = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C))
    out = []
    v = B.copy()
    for _ in range(n):
        out.append(C @ v)
        v = A @ v
    return np.array(out)


def lifted_plant(A, B, C, N: int, r: int) -> np.ndarray:
    """Lifted ``(N ny, N nu)`` matrix, block ``(i, l) = h_{i - l + r}`` for ``i >= l``, by explicit loops."""
    h = markov_parameters(A, B, C, N + r)  # h[k] is h_{k+1}
    ny, nu = h.shape[1:]
    G = np.zeros((N * ny, N * nu))
    for i in range(N):
        for j in range(i + 1):
            G[i * ny:(i + 1) * ny, j * nu:(j + 1) * nu] = h[i - j + r - 1]
    return G
