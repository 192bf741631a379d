r"""Learning filters: linear time-invariant learning operators :math:`H(z)`, possibly non-causal.

Between trials the whole error of the last trial is known, so a learning operator may use
future error samples. A filter with more zeros than poles leads the error by
``lead = deg(num) - deg(den)`` samples; Suzuki et al.'s inverse of the sampled model,

.. math:: H(z) = \frac{(z - d_1)(z - d_2)}{e_0 (z - e_1)} \qquad \text{(eq. (21))},

leads by one. For a plant with two outputs the operator is a row
:math:`H = (h_1, h_2)` acting on the position and velocity errors (eqs. (23), (28)-(29)).
Applied to a trial, the update is

.. math:: \Delta u(i) = \sum_j \sum_{l} c_{j,l}\, e_j(i + \mathrm{lead} - l),

with :math:`c_{j,l}` the impulse response of the causal filter :math:`z^{-\mathrm{lead}} H_j(z)`
and error samples outside the trial taken as zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ._validation import as_real_array, as_trial_signal, positive_float, positive_int
from .exceptions import DimensionError
from .plants import Plant

__all__ = [
    "LearningFilter",
]



def _poly(owner: str, name: str, p) -> np.ndarray:
    a = np.trim_zeros(as_real_array(owner, name, p, ndim=1), "f")
    if a.size == 0:
        raise DimensionError(f"{owner}: {name} must be a non-zero polynomial; got {p!r}")
    return a


@dataclass(frozen=True, eq=False)
class LearningFilter:
    """A row of rational learning filters in ``z``, one per error channel.

    Attributes
    ----------
    num, den : tuple of ndarray
        Numerator and denominator of each channel, highest power of ``z`` first.
    dt : float
        Sampling period (s).
    name : str
        Used in reports.
    """

    num: tuple[np.ndarray, ...]
    den: tuple[np.ndarray, ...]
    dt: float
    name: str = ""

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_tf(cls, num, den, dt: float, name: str = "") -> LearningFilter:
        """A learning filter from polynomials in ``z`` (highest power first).

        ``num``, ``den`` are one polynomial each (one error channel) or lists of polynomials,
        one per channel (a row ``H = (h1, h2)`` for position and velocity errors). A single
        denominator polynomial is shared by every channel.
        """
        owner = f"LearningFilter.from_tf{f' {name!r}' if name else ''}"
        dt = positive_float(owner, "dt", dt)
        nums = list(num) if _is_poly_list(num) else [num]
        dens = list(den) if _is_poly_list(den) else [den] * len(nums)
        if len(dens) != len(nums):
            raise DimensionError(
                f"{owner}: needs one denominator per numerator (or one shared); got"
                f" {len(nums)} numerators and {len(dens)} denominators"
            )
        n = tuple(_poly(owner, f"num[{j}]", p) for j, p in enumerate(nums))
        d = tuple(_poly(owner, f"den[{j}]", p) for j, p in enumerate(dens))
        for arr in n + d:
            arr.setflags(write=False)
        return cls(n, d, dt, name)

    @classmethod
    def from_fir(cls, taps, lead: int, dt: float, name: str = "") -> LearningFilter:
        r"""An FIR filter :math:`H(z) = z^{\mathrm{lead}} \sum_l c_l z^{-l}` per channel.

        ``taps`` is ``(n_taps,)`` for one channel or ``(n_channels, n_taps)``.
        """
        owner = f"LearningFilter.from_fir{f' {name!r}' if name else ''}"
        c = np.atleast_2d(as_real_array(owner, "taps", taps))
        if not isinstance(lead, (int, np.integer)) or isinstance(lead, bool):
            raise DimensionError(f"{owner}: lead must be an integer; got {lead!r}")
        n_taps = c.shape[1]
        # z^lead * sum_l c_l z^-l = (sum_l c_l z^(n-1-l)) / z^(n-1-lead)
        nums, dens = [], []
        for row in c:
            if not np.any(row):
                row = np.zeros(1)
                nums.append(row)
                dens.append(np.ones(1))
                continue
            p = n_taps - 1 - lead
            if p >= 0:
                nums.append(row)
                dens.append(np.concatenate([[1.0], np.zeros(p)]))
            else:
                nums.append(np.concatenate([row, np.zeros(-p)]))
                dens.append(np.ones(1))
        return cls(tuple(nums), tuple(dens), positive_float(owner, "dt", dt), name)

    # ------------------------------------------------------------------ structure
    @property
    def channels(self) -> int:
        """Number of error channels (outputs of the plant it learns from)."""
        return len(self.num)

    @property
    def leads(self) -> list[int]:
        """Lead of each channel, ``deg(num) - deg(den)`` (negative for a delay)."""
        return [n.size - d.size for n, d in zip(self.num, self.den, strict=True)]

    @property
    def lead(self) -> int:
        """Samples of future error the filter uses (``0`` for a causal filter)."""
        return max(0, max(self.leads))

    def poles(self) -> list[np.ndarray]:
        """Poles of each channel (roots of its denominator)."""
        return [np.roots(d) for d in self.den]

    def is_stable(self) -> bool:
        """All poles strictly inside the unit circle."""
        return all(p.size == 0 or np.max(np.abs(p)) < 1.0 for p in self.poles())

    def _causal_coefficients(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(b, a)`` in powers of ``z^-1`` of ``z^-lead H_j`` for each channel (lfilter form)."""
        out = []
        for n, d in zip(self.num, self.den, strict=True):
            a = np.concatenate([d, np.zeros(self.lead)])
            b = np.concatenate([np.zeros(a.size - n.size), n])
            out.append((b / a[0], a / a[0]))
        return out

    def causal_part(self) -> Plant:
        r"""State-space realisation of :math:`z^{-\mathrm{lead}} H(z)`: ``channels`` inputs, one output."""
        blocks = []
        for b, a in self._causal_coefficients():
            blocks.append(Plant.from_tf(b, a, self.dt))
        A = sla.block_diag(*[p.A for p in blocks]) if any(p.nx for p in blocks) else np.zeros((0, 0))
        nxs = [p.nx for p in blocks]
        B = np.zeros((sum(nxs), len(blocks)))
        C = np.zeros((1, sum(nxs)))
        D = np.zeros((1, len(blocks)))
        k = 0
        for j, p in enumerate(blocks):
            B[k : k + p.nx, j] = p.B[:, 0]
            C[0, k : k + p.nx] = p.C[0]
            D[0, j] = p.D[0, 0]
            k += p.nx
        return Plant(A, B, C, D, self.dt, self.name)

    # ------------------------------------------------------------------ responses
    def evaluate(self, z) -> np.ndarray:
        """Response at complex points ``z``, shape ``(len(z), 1, channels)``."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        out = np.empty((z.size, 1, self.channels), dtype=complex)
        for j, (n, d) in enumerate(zip(self.num, self.den, strict=True)):
            out[:, 0, j] = np.polyval(n, z) / np.polyval(d, z)
        return out

    def frequency_response(self, w) -> np.ndarray:
        r""":math:`H(e^{j\omega T})` at ``w`` (rad/s), shape ``(len(w), 1, channels)``."""
        w = np.atleast_1d(as_real_array("LearningFilter", "w", w))
        return self.evaluate(np.exp(1j * w * self.dt))

    def impulse_response(self, n: int) -> np.ndarray:
        r"""First ``n`` coefficients of :math:`z^{-\mathrm{lead}} H_j`, shape ``(n, channels)``."""
        n = positive_int("LearningFilter", "n", n)
        imp = np.zeros(n)
        imp[0] = 1.0
        import scipy.signal as sig  # on first use: scipy.signal takes longer to import than numpy and scipy.linalg

        return np.stack([sig.lfilter(b, a, imp) for b, a in self._causal_coefficients()], axis=1)

    def lifted(self, N: int, shift: int = 0) -> np.ndarray:
        r"""The ``(N, N * channels)`` matrix of the filter over one trial.

        Entry :math:`(i, l\,n_c + j)` is :math:`c_{j,\, i - l + \mathrm{lead} - \mathrm{shift}}`:
        banded Toeplitz with ``lead - shift`` super-diagonals, columns in the sample-major order
        of :func:`workbench.lifted.vec`. With ``shift = r`` it acts on the lifted error
        :math:`e(i) = \delta y(i + r)` of a plant of relative degree ``r``; error samples outside
        the trial are zero (the reset condition before it, unknown after it).
        """
        N = positive_int("LearningFilter", "N", N)
        m = self.lead - int(shift)
        c = self.impulse_response(N + max(m, 0))  # (N + m, channels)
        i = np.arange(N)[:, None]
        l_idx = np.arange(N)[None, :]
        k = i - l_idx + m
        valid = (k >= 0) & (k < c.shape[0])
        L = np.where(valid[:, :, None], c[np.clip(k, 0, c.shape[0] - 1)], 0.0)  # (N, N, channels)
        return L.reshape(N, N * self.channels)

    def apply(self, e, shift: int = 0) -> np.ndarray:
        """Filter a trial error ``e`` of shape ``(N, channels)``; returns ``(N, 1)``.

        The same as ``lifted(N, shift) @ vec(e)``, computed by recursive filtering in O(N).
        """
        e_arr = as_real_array("LearningFilter.apply", "e", e)
        N = e_arr.shape[0] if e_arr.ndim else 0
        e_arr = as_trial_signal("LearningFilter.apply", "e", e_arr, N, self.channels)
        m = self.lead - int(shift)
        import scipy.signal as sig  # on first use, as in impulse_response

        out = np.zeros(N)
        for j, (b, a) in enumerate(self._causal_coefficients()):
            if m >= 0:
                padded = np.concatenate([e_arr[:, j], np.zeros(m)])
                out += sig.lfilter(b, a, padded)[m:]
            else:
                padded = np.concatenate([np.zeros(-m), e_arr[:, j]])
                out += sig.lfilter(b, a, padded)[:N]
        return out[:, None]

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<LearningFilter{label}: {self.channels} channel(s), lead {self.lead}, dt={self.dt:g}>"


def _is_poly_list(p) -> bool:
    if isinstance(p, np.ndarray):
        return p.ndim == 2
    return isinstance(p, (list, tuple)) and len(p) > 0 and all(
        isinstance(q, (list, tuple, np.ndarray)) for q in p
    )
