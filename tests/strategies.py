"""Hypothesis strategies: random stable sampled plants and trial signals."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from workbench import Plant


@st.composite
def stable_discrete_plants(draw, max_states: int = 4, max_outputs: int = 2, dt: float = 0.01,
                           radius: float = 0.95, relative_degree_one: bool = False):
    """A random stable sampled plant: one input, 1..max_outputs outputs, poles in |z| <= radius.

    Built from random real or complex-pair poles (a real block-diagonal A, then a random
    similarity), so stability is by construction.
    """
    n = draw(st.integers(1, max_states))
    ny = draw(st.integers(1, max_outputs))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    blocks = []
    k = 0
    while k < n:
        if n - k >= 2 and rng.random() < 0.5:
            r = rng.uniform(0.05, radius)
            th = rng.uniform(0.05, np.pi - 0.05)
            blocks.append(r * np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]))
            k += 2
        else:
            blocks.append(np.array([[rng.uniform(-radius, radius)]]))
            k += 1
    import scipy.linalg as sla

    A0 = sla.block_diag(*blocks)
    V = rng.standard_normal((n, n)) + 3 * np.eye(n)
    A = V @ A0 @ np.linalg.inv(V)
    B = rng.standard_normal((n, 1))
    C = rng.standard_normal((ny, n))
    if relative_degree_one:
        # make CB clearly non-zero
        C[0] += np.sign(C[0] @ B[:, 0] or 1.0) * B[:, 0] / max(np.dot(B[:, 0], B[:, 0]), 1e-12)
    return Plant.from_ss(A, B, C, dt=dt)


def trial_signals(N: int, width: int):
    """An ``(N, width)`` array of moderate random values."""
    return st.integers(0, 2**32 - 1).map(
        lambda s: np.random.default_rng(s).standard_normal((N, width))
    )
