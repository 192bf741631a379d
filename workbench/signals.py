"""Signals over a trial: references sampled on the output grid, disturbances and noise.

Disturbance and noise generators are callables ``g(k, rng, shape) -> ndarray`` that
:func:`workbench.simulation.trials.run_trials` calls once per trial ``k`` with its own seeded
``numpy.random.Generator``, so a run is reproducible from its seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._validation import as_real_array, positive_float, positive_int

__all__ = [
    "HeldNoise", "SignalGenerator", "Sinusoid", "WhiteNoise", "integral_abs", "polynomial",
]

SignalGenerator = Callable[[int, np.random.Generator, tuple[int, int]], np.ndarray]


def polynomial(coefficients) -> Callable[[np.ndarray], np.ndarray]:
    """A reference ``y_d(t)`` given by polynomial coefficients, highest power first.

    Kim and Bien's ``y_d = 12 t (1 - t)`` is ``polynomial([-12, 12, 0])``.
    """
    c = as_real_array("polynomial", "coefficients", coefficients, ndim=1)
    return lambda t: np.polyval(c, np.asarray(t, dtype=float))


@dataclass(frozen=True)
class WhiteNoise:
    """Independent Gaussian samples of standard deviation ``std`` (per channel), new every trial."""

    std: float | tuple[float, ...]

    def __call__(self, k: int, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        std = np.broadcast_to(np.asarray(self.std, dtype=float), (shape[1],))
        return rng.standard_normal(shape) * std


@dataclass(frozen=True)
class HeldNoise:
    """Gaussian values of standard deviation ``std`` held for ``hold`` samples: a band-limited
    disturbance (its bandwidth about ``1 / (2 hold T)``), new every trial."""

    std: float | tuple[float, ...]
    hold: int

    def __post_init__(self) -> None:
        positive_int("HeldNoise", "hold", self.hold)

    def __call__(self, k: int, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        n_blocks = -(-shape[0] // self.hold)
        std = np.broadcast_to(np.asarray(self.std, dtype=float), (shape[1],))
        v = rng.standard_normal((n_blocks, shape[1])) * std
        return np.repeat(v, self.hold, axis=0)[: shape[0]]


@dataclass(frozen=True)
class Sinusoid:
    """A trial-invariant sinusoid ``amplitude * sin(2 pi f t + phase)`` on a grid of period ``dt``."""

    amplitude: float
    frequency: float
    dt: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        positive_float("Sinusoid", "dt", self.dt)

    def __call__(self, k: int, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        t = np.arange(shape[0]) * self.dt
        s = self.amplitude * np.sin(2 * np.pi * self.frequency * t + self.phase)
        return np.repeat(s[:, None], shape[1], axis=1)


def integral_abs(e: np.ndarray, dt: float) -> np.ndarray:
    r"""Integral of the absolute error, :math:`T \sum_i |e(i)|` per channel (rectangle rule)."""
    return dt * np.sum(np.abs(e), axis=-2)
