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

**Robustness (Q) filters.** A law with a Q-filter updates :math:`u_{k+1} = Q(u_k + L e_k)`
(Norrlöf and Gunnarsson, 2002; Bristow, Tharayil and Alleyne, 2006, eq. (8)). :func:`q_filter` builds
``Q`` from a :class:`QFilterSpec` (a Butterworth low-pass of ``scipy.signal.butter``), a
:class:`LearningFilter` or a python-control transfer function. A *zero-phase* Q-filter runs the causal
filter :math:`F` forward over the finite trial, then backward: with :math:`F` the lower-triangular
Toeplitz matrix of the causal filter on the trial and :math:`J` the flip, the backward pass is
:math:`J F J = F^T`, so the whole filter is the symmetric matrix

.. math:: Q = F^T F, \qquad Q(e^{j\omega T}) = |F(e^{j\omega T})|^2 \ \text{(its long-trial view)}.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NotRequired, TypedDict

import numpy as np
import scipy.linalg as sla

from ._validation import as_real_array, as_trial_signal, positive_float, positive_int
from .exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    DimensionError,
    OutOfRangeError,
    TimeDomainError,
)
from .plants import Plant

__all__ = [
    "LearningFilter", "QFilterSpec", "Q_ORDER_MAX", "apply_q", "check_q_filter", "is_control_lti", "lifted_q", "q_filter",
    "q_filter_is_causal",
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
    zero_phase : bool
        Run the (one-channel) filter forward over the trial, then backward: lifted matrix
        :math:`F^T F`, frequency response :math:`|F|^2` (module docstring). ``num``, ``den``,
        :attr:`leads`, :meth:`impulse_response` and :meth:`causal_part` then describe the forward pass
        :math:`F`.

    Examples
    --------
    The one-sample lead :math:`H(z) = z` (``num = [1, 0]``, ``den = [1]``) reads the next error sample: it
    is not causal, and applied to a trial it shifts the error one sample earlier (zero past the end):

    >>> import numpy as np
    >>> import workbench as wb
    >>> H = wb.LearningFilter.from_tf([1.0, 0.0], [1.0], dt=0.1)
    >>> print(H.lead, H.is_causal, H.channels)
    1 False 1
    >>> print(H.apply(np.arange(5.0)[:, None]).ravel())
    [1. 2. 3. 4. 0.]
    """

    num: tuple[np.ndarray, ...]
    den: tuple[np.ndarray, ...]
    dt: float
    name: str = ""
    zero_phase: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.zero_phase, bool | np.bool_):
            raise ArgumentTypeError(f"LearningFilter {self.name!r}: zero_phase must be True or False; got"
                                    f" {self.zero_phase!r}")
        if self.zero_phase and len(self.num) != 1:
            raise DimensionError(f"LearningFilter {self.name!r}: a zero-phase filter has one channel; got"
                                 f" {len(self.num)}")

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

        Examples
        --------
        :math:`H(z) = z (2 - z^{-1}) = 2 z - 1`; its frequency response is :math:`H(1) = 1` at
        :math:`\omega = 0` and :math:`H(-1) = -3` at the Nyquist frequency :math:`\pi / T`:

        >>> import numpy as np
        >>> import workbench as wb
        >>> H = wb.LearningFilter.from_fir([2.0, -1.0], lead=1, dt=0.1)
        >>> Hw = H.frequency_response([0.0, np.pi / 0.1])
        >>> print(H.lead, Hw.shape, np.round(Hw[:, 0, 0].real, 6))
        1 (2, 1, 1) [ 1. -3.]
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

    @classmethod
    def from_control(cls, sys: Any, name: str = "", zero_phase: bool = False) -> LearningFilter:
        """A learning filter from a discrete python-control ``TransferFunction`` (or ``StateSpace``).

        One output; each input is an error channel (a ``1 x channels`` system). The inverse of
        :meth:`to_control`. An improper transfer function (more zeros than poles) is a filter with lead.
        """
        import control as ct

        owner = f"LearningFilter.from_control{f' {name!r}' if name else ''}"
        if not isinstance(sys, ct.TransferFunction | ct.StateSpace):
            raise ArgumentTypeError(f"{owner}: sys must be a control.TransferFunction or StateSpace; got"
                                    f" {type(sys).__name__}")
        if sys.dt is True:
            raise TimeDomainError(f"{owner}: sys is discrete with an unspecified sampling period (dt=True); give it"
                                  " the trial's period")
        if sys.dt is None or sys.dt == 0:
            raise TimeDomainError(f"{owner}: sys is continuous (dt={sys.dt}); a learning filter is discrete: sample"
                                  " it first (control.sample_system)")
        tf = ct.ss2tf(sys) if isinstance(sys, ct.StateSpace) else sys
        if tf.noutputs != 1:
            raise DimensionError(f"{owner}: sys must have one output (the learning signal) and one input per error"
                                 f" channel; got {tf.noutputs} outputs")
        nums = [np.asarray(tf.num[0][j], dtype=float) for j in range(tf.ninputs)]
        dens = [np.asarray(tf.den[0][j], dtype=float) for j in range(tf.ninputs)]
        f = cls.from_tf(nums if len(nums) > 1 else nums[0], dens if len(dens) > 1 else dens[0], float(sys.dt), name)
        return cls(f.num, f.den, f.dt, name, zero_phase)

    def to_control(self) -> Any:
        """This filter as a python-control ``TransferFunction`` in ``z`` (``1 x channels``; improper when it
        leads). A zero-phase filter has no such form (its backward pass is no causal system): raises."""
        import control as ct

        if self.zero_phase:
            raise CapabilityError(
                f"{self!r}.to_control: a zero-phase filter is a forward-backward pass over the finite trial;"
                " as a transfer function it would be F(z) F(1/z), with poles outside the unit circle that"
                " python-control would run as a causal unstable filter. Convert the forward pass:"
                " dataclasses.replace(f, zero_phase=False).to_control()"
            )
        if self.channels == 1:
            return ct.tf(self.num[0], self.den[0], self.dt, name=self.name or None)
        return ct.tf([[list(n) for n in self.num]], [[list(d) for d in self.den]], self.dt, name=self.name or None)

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
        """Samples of future error the filter uses (``0`` for a causal filter; of the forward pass for a
        zero-phase filter, which reads the rest of the trial: see :attr:`is_causal`)."""
        return max(0, max(self.leads))

    @property
    def is_causal(self) -> bool:
        """Output sample ``i`` reads input samples ``j <= i`` only: no lead and not zero-phase."""
        return self.lead == 0 and not self.zero_phase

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
        """Response at complex points ``z``, shape ``(len(z), 1, channels)``; for a zero-phase filter
        :math:`F(z) F(1/z)` (:math:`|F|^2` on the unit circle)."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        out = np.empty((z.size, 1, self.channels), dtype=complex)
        for j, (n, d) in enumerate(zip(self.num, self.den, strict=True)):
            out[:, 0, j] = np.polyval(n, z) / np.polyval(d, z)
            if self.zero_phase:
                out[:, 0, j] *= np.polyval(n, 1 / z) / np.polyval(d, 1 / z)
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
        return np.stack([recursive_filter(b, a, imp) for b, a in self._causal_coefficients()], axis=1)

    def lifted(self, N: int, shift: int = 0) -> np.ndarray:
        r"""The ``(N, N * channels)`` matrix of the filter over one trial.

        Entry :math:`(i, l\,n_c + j)` is :math:`c_{j,\, i - l + \mathrm{lead} - \mathrm{shift}}`:
        banded Toeplitz with ``lead - shift`` super-diagonals, columns in the sample-major order
        of :func:`workbench.lifted.vec`. With ``shift = r`` it acts on the lifted error
        :math:`e(i) = \delta y(i + r)` of a plant of relative degree ``r``; error samples outside
        the trial are zero (the reset condition before it, unknown after it).

        A zero-phase filter (``shift = 0`` only) is :math:`F^T F`, with :math:`F` its forward pass's matrix.
        """
        N = positive_int("LearningFilter", "N", N)
        if self.zero_phase:
            self._check_zero_phase_shift("lifted", shift)
            F = self.forward().lifted(N)
            return F.T @ F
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
        if self.zero_phase:  # forward, then backward over the trial: J F J F e = F^T F e
            self._check_zero_phase_shift("apply", shift)
            fwd = self.forward()
            return fwd.apply(fwd.apply(e_arr)[::-1])[::-1]
        m = self.lead - int(shift)
        out = np.zeros(N)
        for j, (b, a) in enumerate(self._causal_coefficients()):
            if m >= 0:
                padded = np.concatenate([e_arr[:, j], np.zeros(m)])
                out += recursive_filter(b, a, padded)[m:]
            else:
                padded = np.concatenate([np.zeros(-m), e_arr[:, j]])
                out += recursive_filter(b, a, padded)[:N]
        return out[:, None]

    def forward(self) -> LearningFilter:
        """The forward pass :math:`F` of a zero-phase filter (the filter itself otherwise)."""
        return LearningFilter(self.num, self.den, self.dt, self.name) if self.zero_phase else self

    def _check_zero_phase_shift(self, what: str, shift: int) -> None:
        if int(shift) != 0:
            raise ArgumentError(f"{self!r}.{what}: a zero-phase filter acts on one grid (shift 0, e.g. a Q-filter on"
                                f" the input); got shift={shift}")

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        kind = ", zero-phase" if self.zero_phase else f", lead {self.lead}"
        return f"<LearningFilter{label}: {self.channels} channel(s){kind}, dt={self.dt:g}>"


def recursive_filter(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    r"""The difference equation :math:`\sum_k a_k\, y(i-k) = \sum_k b_k\, x(i-k)` from rest (what
    ``scipy.signal.lfilter(b, a, x)`` computes), ``a[0] != 0``.

    The numerator is a convolution (``np.convolve``); the denominator is a lower-triangular banded Toeplitz
    system solved by forward substitution (LAPACK ``dtbtrs``), which is the recursion itself, in O(N
    ``len(a)``). Importing ``scipy.signal`` for ``lfilter`` costs more than a second (it pulls in
    ``scipy.stats``): longer than every filter of a ``workbench check`` together.
    """
    b = np.asarray(b, dtype=float) / a[0]
    a = np.asarray(a, dtype=float) / a[0]
    x = np.asarray(x, dtype=float)
    v = np.convolve(x, b)[: x.size] if x.size else np.zeros(0)
    k = int(np.max(np.flatnonzero(a))) if a.size else 0
    if k == 0 or x.size == 0:
        return v
    ab = np.repeat(a[: k + 1, None], x.size, axis=1)  # lower band storage: ab[j, i] = T[i + j, i] = a_j
    y, info = sla.lapack.dtbtrs(ab, v[:, None], uplo="L")
    if info != 0:  # a[0] = 1 on the diagonal: never singular
        raise ArgumentError(f"recursive_filter: LAPACK dtbtrs info {info}")
    return y[:, 0]


def _is_poly_list(p) -> bool:
    if isinstance(p, np.ndarray):
        return p.ndim == 2
    return isinstance(p, (list, tuple)) and len(p) > 0 and all(
        isinstance(q, (list, tuple, np.ndarray)) for q in p
    )


# ---------------------------------------------------------------------------- robustness (Q) filters
class QFilterSpec(TypedDict):
    """A TOML-able Q-filter: a Butterworth low-pass (``scipy.signal.butter``) on the trial.

    Attributes
    ----------
    cutoff : float
        The -3 dB frequency of the forward pass (Hz, ``0 < cutoff < 1 / (2 dt)``).
    order : int
        The Butterworth order (``>= 1``).
    zero_phase : bool, optional
        Filter forward then backward over the trial (default True): lifted matrix :math:`F^T F`.
    """

    cutoff: float
    order: int
    zero_phase: NotRequired[bool]


#: The highest Q-filter order accepted: a Butterworth filter beyond it is numerically meaningless as a transfer
#: function (its coefficients lose their digits), and an absurd order makes scipy allocate arrays of that size.
Q_ORDER_MAX = 20

_SPEC_KEYS = ("cutoff", "order", "zero_phase")


def is_control_lti(obj: object) -> bool:
    """True for a python-control ``TransferFunction`` or ``StateSpace`` (without importing control)."""
    if type(obj).__module__.split(".")[0] != "control":
        return False
    import control as ct

    return isinstance(obj, ct.TransferFunction | ct.StateSpace)


def _spec_values(owner: str, spec: Mapping[str, Any]) -> tuple[float, int, bool]:
    """``(cutoff, order, zero_phase)`` of a :class:`QFilterSpec`, checked."""
    unknown = sorted(set(spec) - set(_SPEC_KEYS))
    if unknown:
        raise ArgumentError(f"{owner}: q_filter has unknown key(s) {unknown}; a QFilterSpec has {list(_SPEC_KEYS)}")
    missing = [k for k in ("cutoff", "order") if k not in spec]
    if missing:
        raise ArgumentError(f"{owner}: q_filter needs {missing} (a QFilterSpec: cutoff in Hz, order >= 1,"
                            f" zero_phase); got {dict(spec)!r}")
    cutoff, order, zero_phase = spec["cutoff"], spec["order"], spec.get("zero_phase", True)
    if isinstance(cutoff, bool) or not isinstance(cutoff, int | float | np.integer | np.floating):
        raise ArgumentTypeError(f"{owner}: q_filter cutoff must be a frequency in Hz (a number); got {cutoff!r}")
    positive_float(owner, "q_filter cutoff (Hz)", cutoff)
    positive_int(owner, "q_filter order", order)
    if order > Q_ORDER_MAX:
        raise OutOfRangeError(f"{owner}: q_filter order must be at most {Q_ORDER_MAX} (a Butterworth filter of higher"
                              f" order is numerically meaningless in transfer-function form); got {order}")
    if not isinstance(zero_phase, bool | np.bool_):
        raise ArgumentTypeError(f"{owner}: q_filter zero_phase must be True or False; got {zero_phase!r}")
    return float(cutoff), int(order), bool(zero_phase)


def check_q_filter(owner: str, q: object) -> None:
    """Validate a law's ``q_filter`` argument (before the trial's period is known)."""
    if q is None:
        return
    if isinstance(q, LearningFilter):
        if q.channels != 1:
            raise DimensionError(f"{owner}: q_filter must be a one-channel LearningFilter (it filters each input"
                                 f" channel); got {q!r}")
        if not q.is_stable():
            raise OutOfRangeError(f"{owner}: q_filter {q!r} is unstable (poles {np.round(q.poles()[0], 6).tolist()})")
    elif is_control_lti(q):
        check_q_filter(owner, LearningFilter.from_control(q, name="Q"))
    elif isinstance(q, Mapping):
        _spec_values(owner, q)
    else:
        raise ArgumentTypeError(f"{owner}: q_filter must be a LearningFilter, a python-control transfer function, a"
                                f" QFilterSpec {{cutoff, order, zero_phase}} or None; got {type(q).__name__}")


def q_filter_is_causal(q: object) -> bool:
    """True when the Q-filter (as a law's ``q_filter`` takes it) reads no later input sample (None: no Q)."""
    if q is None:
        return True
    if isinstance(q, Mapping):
        return not q.get("zero_phase", True)
    if is_control_lti(q):
        q = LearningFilter.from_control(q)
    return isinstance(q, LearningFilter) and q.is_causal


def q_filter(spec_or_filter: LearningFilter | QFilterSpec | Any, dt: float) -> LearningFilter:
    r"""The one-channel Q-filter of a law for a trial sampled at ``dt``.

    Parameters
    ----------
    spec_or_filter : QFilterSpec, LearningFilter or python-control transfer function
        A spec gives the Butterworth low-pass ``scipy.signal.butter(order, cutoff, fs=1/dt)``,
        :math:`F(z) = b(z^{-1}) / a(z^{-1})`, causal, or zero-phase (default: forward then backward over the
        trial, :math:`Q = F^T F` on the trial, :math:`|F|^2` in frequency). A filter must have one channel and
        the period ``dt``.
    dt : float
        The trial's sampling period (s).

    Raises
    ------
    ArgumentTypeError, ArgumentError, OutOfRangeError
        A bad spec (unknown key, cutoff not in ``(0, 1/(2 dt))``, order < 1), or not a filter at all.
    TimeDomainError
        A filter with another sampling period.
    """
    owner = "q_filter"
    dt = positive_float(owner, "dt", dt)
    check_q_filter(owner, spec_or_filter)
    if spec_or_filter is None:
        raise ArgumentTypeError(f"{owner}: needs a QFilterSpec, a LearningFilter or a python-control transfer"
                                " function; got None")
    if isinstance(spec_or_filter, Mapping):
        cutoff, order, zero_phase = _spec_values(owner, spec_or_filter)
        nyquist = 0.5 / dt
        if not cutoff < nyquist:
            raise OutOfRangeError(f"{owner}: cutoff must be below the Nyquist frequency 1/(2 dt) = {nyquist:g} Hz;"
                                  f" got {cutoff:g} Hz")
        import scipy.signal as sig

        b, a = sig.butter(order, cutoff, btype="low", fs=1.0 / dt)  # equal lengths: the same arrays in z
        label = f"Butterworth low-pass order {order}, {cutoff:g} Hz{', zero-phase' if zero_phase else ''}"
        f = LearningFilter.from_tf(b, a, dt, name=label)
        return LearningFilter(f.num, f.den, dt, label, zero_phase)
    f = spec_or_filter if isinstance(spec_or_filter, LearningFilter) else LearningFilter.from_control(
        spec_or_filter, name="Q")
    if not np.isclose(f.dt, dt, rtol=1e-12, atol=0.0):
        raise TimeDomainError(f"{owner}: the filter {f!r} has dt={f.dt}; the trial's is {dt}")
    return f


def lifted_q(Q: LearningFilter, N: int, nu: int) -> np.ndarray:
    r"""The ``(N nu, N nu)`` matrix of the one-channel ``Q`` on every input channel (sample-major):
    :math:`Q_N \otimes I_{n_u}`."""
    return np.kron(Q.lifted(N), np.eye(nu))


def apply_q(Q: LearningFilter, u: np.ndarray) -> np.ndarray:
    """``Q`` on every channel of an ``(N, nu)`` input, in O(N) (equals ``lifted_q(Q, N, nu) @ vec(u)``)."""
    return np.hstack([Q.apply(u[:, [j]]) for j in range(u.shape[1])])
