r"""Plants: linear time-invariant models in state space, continuous or sampled.

The canonical form is the state-space quadruple

.. math::

    \dot x = A x + B u,\quad y = C x + D u \qquad\text{or}\qquad
    x(i+1) = A x(i) + B u(i),\quad y(i) = C x(i) + D u(i),

with one input and one or more outputs (a joint with position and velocity outputs, as in
Suzuki et al., eqs. (1)-(3)); several inputs are accepted too, for square MIMO learning.
Transfer functions are only an entry point (:meth:`Plant.from_tf`); everything inside works
in state space, so that nothing is lost converting back and forth. python-control's
``StateSpace`` and ``TransferFunction`` (continuous or discrete, SISO or MIMO) are accepted
wherever a ``Plant`` is: :func:`as_plant` is the one coercion at every entry point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import scipy.linalg as sla

from . import _sim_kernels
from ._validation import as_real_array, check_shape, positive_float, positive_int
from .exceptions import (
    ArgumentError,
    ArgumentTypeError,
    ChoiceError,
    DimensionError,
    ImproperError,
    OutOfRangeError,
    SamplingPeriodError,
    TimeDomainError,
    UnstableSystemError,
)
from .verdict import MARGIN

#: ``discretize`` refuses a period with ``max |s| T`` below this (every pole maps to 1 within rounding).
PERIOD_SMALL = 1e-10
#: The largest magnitude of a plant's coefficient: beyond it squares (norms, Gramians, the lifted G^T G) overflow.
COEFFICIENT_LIMIT = 1e150
#: ``discretize`` refuses a period with ``max Re(s) T`` above this: ``exp`` of it is :data:`COEFFICIENT_LIMIT`.
PERIOD_OVERFLOW = float(np.log(COEFFICIENT_LIMIT))
#: The rule, as the messages state it.
PERIOD_RULE = (
    "rule: a period is refused when max |s| T < 1e-10 (every pole maps to 1 within rounding), when"
    " max Re(s) T < ln(eps) = -36.04 (every pole maps to 0 within rounding) or when max Re(s) T > ln(1e150) = 345.4"
    " (the sampled model's entries beyond 1e150, whose squares overflow)"
)

__all__ = [
    "MARKOV_FLUSH", "Plant", "PlantLike", "PlantZeros", "SimulationResult", "as_plant", "is_plant_like",
]

#: Markov parameters below this fraction of the largest one are set to zero: past a few
#: thousand samples those of a stable plant fall into subnormal numbers, which make dense
#: linear algebra several times slower and carry no information.
MARKOV_FLUSH = 1e-150


@dataclass(frozen=True, eq=False)
class PlantZeros:
    """Zeros of a plant.

    Attributes
    ----------
    per_output : list of ndarray
        The transmission zeros of each output channel (row ``j`` of ``C, D``) on its own.
    invariant : ndarray
        The invariant zeros of the whole system: for one input and several outputs, the
        zeros that all outputs share (Suzuki et al., section 4.1: only these block learning).
    """

    per_output: list[np.ndarray]
    invariant: np.ndarray


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A discrete-time simulation: ``y`` of shape ``(n, ny)``, ``x`` of shape ``(n + 1, nx)``."""

    y: np.ndarray
    x: np.ndarray


@dataclass(frozen=True, eq=False)
class Plant:
    """A linear time-invariant plant in state space.

    Parameters
    ----------
    A, B, C, D : array_like
        ``(nx, nx)``, ``(nx, nu)``, ``(ny, nx)``, ``(ny, nu)``.
    dt : float or None
        Sampling period in seconds, or ``None`` for a continuous-time plant.
    name : str
        Used in messages and reports.

    Notes
    -----
    Build it with :meth:`from_ss`, :meth:`from_tf` or :meth:`from_control`. Instances are
    immutable; arrays are read-only copies.

    Examples
    --------
    The mass-spring-damper :math:`x'' + 2 x' + x = u` with the position as output, in state space;
    its poles are the double root of :math:`s^2 + 2 s + 1`:

    >>> import workbench as wb
    >>> plant = wb.Plant.from_ss([[0, 1], [-1, -2]], [[0], [1]], [[1, 0]])
    >>> print(plant.nx, plant.nu, plant.ny, plant.dt)
    2 1 1 None
    >>> print([round(float(p.real), 6) for p in plant.poles()])
    [-1.0, -1.0]
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None = None
    name: str = ""
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = f"Plant{f' {self.name!r}' if self.name else ''}"
        A = as_real_array(owner, "A", self.A)
        if A.ndim == 0:
            A = A.reshape(1, 1)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise DimensionError(f"{owner}: A must be a square matrix; got shape {A.shape}")
        nx = A.shape[0]
        B = as_real_array(owner, "B", self.B)
        if B.ndim == 1 and nx > 0 and B.shape[0] == nx:
            B = B[:, None]
        B = np.atleast_2d(B)
        if B.shape[0] != nx:
            raise DimensionError(f"{owner}: B must have {nx} rows (the states); got {B.shape}")
        nu = B.shape[1]
        C = np.atleast_2d(as_real_array(owner, "C", self.C))
        if C.shape[1] != nx:
            raise DimensionError(f"{owner}: C must have {nx} columns (the states); got {C.shape}")
        ny = C.shape[0]
        D = np.zeros((ny, nu)) if self.D is None else as_real_array(owner, "D", self.D)
        if D.ndim < 2:
            if D.size == 1:
                D = np.broadcast_to(D, (ny, nu)).copy()
            elif ny > 0 and D.size % ny == 0:
                D = D.reshape(ny, -1)
            # otherwise check_shape below reports the size mismatch as a DimensionError
        check_shape(owner, "D", D, (ny, nu))
        if nu < 1 or ny < 1:
            raise DimensionError(f"{owner}: needs at least one input and one output")
        if isinstance(self.dt, (bool, np.bool_)):
            raise ArgumentTypeError(
                f"{owner}: dt must be a sampling period in seconds (a positive number) or None (continuous);"
                f" got the bool {self.dt!r} (python-control's dt=True, discrete without a period, is not a period)"
            )
        dt = None if self.dt is None else positive_float(owner, "dt", self.dt)
        for key, value in (("A", A), ("B", B), ("C", C), ("D", D)):
            if value.size and float(np.max(np.abs(value))) > COEFFICIENT_LIMIT:
                raise OutOfRangeError(
                    f"{owner}: {key} has an entry of magnitude {float(np.max(np.abs(value))):.3g}, beyond"
                    f" {COEFFICIENT_LIMIT:g}: its square overflows in norms, Gramians and the lifted G^T G; rescale"
                    " the units of the inputs, states or outputs"
                )
        for key, value in (("A", A), ("B", B), ("C", C), ("D", D)):
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, key, value)
        object.__setattr__(self, "dt", dt)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_ss(cls, A, B, C, D=None, dt: float | None = None, name: str = "") -> Plant:
        """A plant from its state-space matrices (``D`` defaults to zero)."""
        return cls(A, B, C, D, dt, name)

    @classmethod
    def from_tf(cls, num, den, dt: float | None = None, name: str = "") -> Plant:
        r"""A plant from a transfer function, polynomials highest power first.

        ``num`` is one polynomial, or a list of polynomials over the common denominator
        ``den`` for several outputs (position and velocity of one joint, say):

        .. math:: G(\cdot) = \frac{1}{\mathrm{den}}\,(\mathrm{num}_1, \dots, \mathrm{num}_{n_y})^T.

        Raises ``ImproperError`` when a numerator has a higher degree than ``den``.

        Examples
        --------
        :math:`G(s) = 1 / (s^2 + 3 s + 2)`, poles at -1 and -2; two numerators over one denominator give a
        plant with two outputs (here position and velocity, of relative degrees 2 and 1):

        >>> import workbench as wb
        >>> g = wb.Plant.from_tf([1.0], [1.0, 3.0, 2.0])
        >>> print(g.nx, sorted(round(float(p.real), 6) for p in g.poles()))
        2 [-2.0, -1.0]
        >>> two = wb.Plant.from_tf([[1.0], [1.0, 0.0]], [1.0, 3.0, 2.0])
        >>> print(two.ny, two.relative_degrees)
        2 [2, 1]

        A numerator of higher degree has no state-space realisation:

        >>> wb.Plant.from_tf([1.0, 0.0, 0.0], [1.0, 1.0])
        Traceback (most recent call last):
            ...
        workbench.exceptions.ImproperError: Plant.from_tf: num[0] has degree 2 > degree 1 of den; ...
        """
        owner = f"Plant.from_tf{f' {name!r}' if name else ''}"
        den_a = np.trim_zeros(as_real_array(owner, "den", den, ndim=1), "f")
        if den_a.size == 0:
            raise DimensionError(f"{owner}: den must be a non-zero polynomial; got {den!r}")
        nums = num if _is_list_of_polys(num) else [num]
        rows = []
        if len(nums) == 0:
            raise DimensionError(f"{owner}: num must be a polynomial or a non-empty list of polynomials; got {num!r}")
        for j, n_j in enumerate(nums):
            n_raw = as_real_array(owner, f"num[{j}]", n_j, ndim=1)
            if n_raw.size == 0:
                raise DimensionError(
                    f"{owner}: num[{j}] is an empty polynomial; give its coefficients, highest power first"
                    " ([0.0] for a zero transfer function)"
                )
            n_a = np.trim_zeros(n_raw, "f")
            if n_a.size > den_a.size:
                raise ImproperError(
                    f"{owner}: num[{j}] has degree {n_a.size - 1} > degree {den_a.size - 1} of den;"
                    " an improper plant has no state-space realisation (a learning operator that"
                    " leads the error belongs in LearningFilter)"
                )
            rows.append(np.concatenate([np.zeros(den_a.size - n_a.size), n_a]))
        if den_a.size == 1:  # a static gain
            D = np.array(rows)[:, :1] / den_a[0]
            return cls(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((len(rows), 0)), D, dt, name)
        # controllable canonical form of the common denominator
        b = np.array(rows) / den_a[0]
        a = den_a / den_a[0]
        for what, coef in (("num", b), ("den", a)):
            big = float(np.max(np.abs(coef)))
            if not np.isfinite(big) or big > COEFFICIENT_LIMIT:
                raise OutOfRangeError(
                    f"{owner}: {what} divided by the leading coefficient of den has a coefficient of magnitude"
                    f" {big:.3g}, beyond {COEFFICIENT_LIMIT:g} (its square overflows in norms and the lifted"
                    " G^T G); rescale the units of the input or the output"
                )
        n = a.size - 1
        D = b[:, :1]
        C = b[:, 1:] - D * a[1:]
        A = np.zeros((n, n))
        A[0] = -a[1:]
        A[1:, :-1] = np.eye(n - 1)
        B = np.zeros((n, 1))
        B[0, 0] = 1.0
        return cls(A, B, C, D, dt, name)

    @classmethod
    def from_control(cls, sys, name: str = "") -> Plant:
        """A plant from a python-control ``StateSpace`` or ``TransferFunction``."""
        import control as ct

        if not isinstance(sys, (ct.StateSpace, ct.TransferFunction)):
            raise ArgumentTypeError(
                f"Plant.from_control: sys must be a control.StateSpace or TransferFunction;"
                f" got {type(sys).__name__}"
            )
        if isinstance(sys, ct.TransferFunction):
            sys = ct.tf2ss(sys)
        dt = sys.dt
        if dt is True:
            raise TimeDomainError(
                "Plant.from_control: sys is discrete with an unspecified sampling period"
                " (dt=True); give it a number"
            )
        dt = None if (dt is None or dt == 0) else float(dt)
        return cls(sys.A, sys.B, sys.C, sys.D, dt, name)

    # ------------------------------------------------------------------ basic facts
    @property
    def nx(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    @property
    def ny(self) -> int:
        """Number of outputs."""
        return self.C.shape[0]

    @property
    def is_discrete(self) -> bool:
        """True for a sampled plant (``dt`` set)."""
        return self.dt is not None

    def _label(self) -> str:
        return f"Plant{f' {self.name!r}' if self.name else ''}"

    def require_discrete(self, what: str) -> float:
        """Return ``dt``, or raise ``TimeDomainError`` saying that ``what`` needs a sampled plant."""
        if self.dt is None:
            raise TimeDomainError(
                f"{self._label()}: {what} needs a discrete-time plant; this one is continuous"
                " (use discretize(T) first)"
            )
        return self.dt

    def require_continuous(self, what: str) -> None:
        """Raise ``TimeDomainError`` unless the plant is continuous-time."""
        if self.dt is not None:
            raise TimeDomainError(
                f"{self._label()}: {what} needs a continuous-time plant; this one is discrete"
                f" with dt={self.dt}"
            )

    def with_name(self, name: str) -> Plant:
        """The same plant under another name."""
        return Plant(self.A, self.B, self.C, self.D, self.dt, name)

    def output(self, j: int) -> Plant:
        """The plant restricted to output ``j``."""
        if not 0 <= j < self.ny:
            raise DimensionError(f"{self._label()}: output index must be in [0, {self.ny}); got {j}")
        return Plant(self.A, self.B, self.C[j : j + 1], self.D[j : j + 1], self.dt, self.name)

    def to_control(self):
        """The python-control ``StateSpace`` of this plant (``dt=0`` when continuous)."""
        import control as ct

        return ct.ss(self.A, self.B, self.C, self.D, 0 if self.dt is None else self.dt)

    def allclose(self, other: Plant, rtol: float = 1e-9, atol: float = 0.0) -> bool:
        """Same matrices (to tolerance) and the same sampling period."""
        if self.dt != other.dt:
            return False
        return all(
            a.shape == b.shape and np.allclose(a, b, rtol=rtol, atol=atol)
            for a, b in ((self.A, other.A), (self.B, other.B), (self.C, other.C), (self.D, other.D))
        )

    # ------------------------------------------------------------------ sampling
    def discretize(self, T: float, method: str = "zoh") -> Plant:
        r"""Sample at period ``T``: a zero-order hold (Suzuki et al., eq. (2)) or Tustin's rule.

        ``method="zoh"`` (the input held over each period, exact for a plant behind a DAC):

        .. math:: A_d = e^{A T}, \qquad B_d = \int_0^T e^{A t}\,dt\; B,

        both read off one matrix exponential of ``[[A, B], [0, 0]] T`` (Van Loan).

        ``method="tustin"`` (the bilinear map :math:`s = \frac{2}{T}\frac{z - 1}{z + 1}`, for a
        controller that runs in the computer; Franklin, Powell and Workman, *Digital Control of
        Dynamic Systems*, sec. 6.3.2), with :math:`M = I - A T / 2`:

        .. math:: A_d = M^{-1}(I + A T/2),\quad B_d = M^{-1} B T,\quad C_d = C M^{-1},\quad
            D_d = D + C B_d / 2.

        Examples
        --------
        The zero-order hold maps each pole :math:`s` to :math:`e^{s T}` (checked against numpy's ``exp``):

        >>> import numpy as np
        >>> import workbench as wb
        >>> gd = wb.Plant.from_tf([1.0], [1.0, 3.0, 2.0]).discretize(0.1)
        >>> print(gd.dt, np.allclose(sorted(gd.poles().real), np.exp([-0.2, -0.1])))
        0.1 True
        """
        self.require_continuous("discretize")
        if isinstance(T, (bool, np.bool_)):
            raise ArgumentTypeError(f"{self._label()}: discretize: T must be a sampling period in seconds; got the"
                                    f" bool {T!r}")
        T = positive_float(self._label(), "T", T)
        self._check_period(T)
        n, m = self.nx, self.nu
        if method == "zoh":
            M = np.zeros((n + m, n + m))
            M[:n, :n] = self.A
            M[:n, n:] = self.B
            E = sla.expm(M * T)
            return Plant(E[:n, :n], E[:n, n:], self.C, self.D, T, self.name)
        if method == "tustin":
            if n == 0:
                return Plant(self.A, self.B, self.C, self.D, T, self.name)
            M = np.eye(n) - 0.5 * T * self.A
            if np.linalg.cond(M) > 1e12:
                raise ArgumentError(
                    f"{self._label()}: discretize(T={T:g}, method='tustin'): A has an eigenvalue at"
                    f" 2/T = {2 / T:g}, which the bilinear map sends to infinity; choose another T"
                )
            Ad = np.linalg.solve(M, np.eye(n) + 0.5 * T * self.A)
            Bd = np.linalg.solve(M, T * self.B)
            Cd = np.linalg.solve(M.T, self.C.T).T
            return Plant(Ad, Bd, Cd, self.D + 0.5 * self.C @ Bd, T, self.name)
        raise ChoiceError(
            f"{self._label()}: discretize method must be 'zoh' or 'tustin'; got {method!r}"
        )

    def _check_period(self, T: float) -> None:
        r"""Refuse a period at which sampling loses the model (the rule of :data:`PERIOD_RULE`).

        A pole :math:`s` samples to :math:`e^{sT}`. Too small: when the fastest pole has
        :math:`\max|s|\,T < 10^{-10}` (:data:`PERIOD_SMALL`) every pole maps to 1 within rounding: the
        distance :math:`1 - |e^{sT}| \approx |\mathrm{Re}\,s|\,T` that decides stability carries a relative
        rounding error above :math:`\epsilon / 10^{-10} \approx 2\cdot10^{-6}` (more than
        :data:`workbench.verdict.MARGIN`), and at :math:`T = 10^{-300}` it is exactly 1 ("unstable").
        Too large: when :math:`\max \mathrm{Re}\,s\; T < \ln \epsilon` every pole maps to 0 within rounding
        (a pure delay; at :math:`T = 10^3` the sampled response has no dynamics left), or when
        :math:`\max \mathrm{Re}\,s\; T > 700` the hold overflows (:math:`e^{700} \approx 10^{304}`).
        """
        p = self.poles()
        if p.size == 0:
            return
        fastest = float(np.max(np.abs(p)))
        if fastest > 0 and fastest * T < PERIOD_SMALL:
            raise SamplingPeriodError(
                f"{self._label()}: discretize(T={T:g}): the period is too small for the model: the fastest pole"
                f" (|s| = {fastest:.6g} rad/s) has |s| T = {fastest * T:.3g} < {PERIOD_SMALL:g}, so every pole"
                f" maps to exp(s T) = 1 within rounding ({PERIOD_RULE}); choose T >= {PERIOD_SMALL / fastest:.3g} s"
            )
        growth = float(np.max(p.real)) * T
        if growth < np.log(np.finfo(float).eps):
            raise SamplingPeriodError(
                f"{self._label()}: discretize(T={T:g}): the period is too large for the model: the slowest pole"
                f" (Re s = {float(np.max(p.real)):.6g} rad/s) has exp(Re(s) T) = {np.exp(growth):.3g} below the"
                f" rounding unit {np.finfo(float).eps:.3g}, so every pole maps to 0 ({PERIOD_RULE}); choose"
                f" T <= {np.log(np.finfo(float).eps) / float(np.max(p.real)):.3g} s"
            )
        if growth > PERIOD_OVERFLOW:
            raise SamplingPeriodError(
                f"{self._label()}: discretize(T={T:g}): the period is too large for the model: the unstable pole"
                f" (Re s = {float(np.max(p.real)):.6g} rad/s) grows by exp({growth:.3g}) per sample, beyond"
                f" exp({PERIOD_OVERFLOW:g}) ({PERIOD_RULE}); choose T <= {PERIOD_OVERFLOW / float(np.max(p.real)):.3g} s"
            )

    # ------------------------------------------------------------------ poles and zeros
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A``, sorted by decreasing modulus (computed once: ``A`` is read-only; a copy each call)."""
        if "poles" not in self._cache:
            p = np.linalg.eigvals(self.A) if self.nx else np.zeros(0, complex)
            self._cache["poles"] = p[np.argsort(-np.abs(p), kind="stable")]
        return self._cache["poles"].copy()

    def _margin(self, margin: float | None) -> float:
        """The stability margin: ``margin`` as given, or by default :data:`workbench.verdict.MARGIN`
        (discrete: from the unit circle; continuous: times ``max(1, max |p|)``, the size of the rounding
        in the eigenvalues of ``A``)."""
        if margin is None:
            p = self.poles()
            scale = 1.0 if self.is_discrete or p.size == 0 else max(1.0, float(np.max(np.abs(p))))
            return MARGIN * scale
        if isinstance(margin, bool) or not isinstance(margin, (int, float, np.floating)):
            raise ArgumentTypeError(f"{self._label()}: margin must be a real number; got {type(margin).__name__}")
        if not np.isfinite(margin) or margin < 0:
            raise OutOfRangeError(f"{self._label()}: margin must be a finite number >= 0; got {margin!r}")
        return float(margin)

    def is_stable(self, margin: float | None = None) -> bool:
        r"""Asymptotic stability with a margin: every pole inside the disc :math:`|p| < 1 - m`
        (discrete) or left of :math:`\mathrm{Re}\, p < -m` (continuous).

        By default :math:`m` is :data:`workbench.verdict.MARGIN` (scaled by ``max(1, max |p|)`` when
        continuous): a pole within rounding of the boundary (the root of :math:`z - 1` computed as
        :math:`1 - 10^{-16}`) is ``marginal`` (see :attr:`stability`), not stable.
        """
        p = self.poles()
        if p.size == 0:
            return True
        m = self._margin(margin)
        if self.is_discrete:
            return bool(np.max(np.abs(p)) < 1.0 - m)
        return bool(np.max(p.real) < -m)

    @property
    def stability(self) -> str:
        """``"stable"``, ``"marginal"`` (a pole within the default margin of the boundary) or ``"unstable"``."""
        p = self.poles()
        if p.size == 0:
            return "stable"
        m = self._margin(None)
        worst = float(np.max(np.abs(p)) - 1.0) if self.is_discrete else float(np.max(p.real))
        return "stable" if worst < -m else ("marginal" if worst <= m else "unstable")

    def unstable_poles(self) -> np.ndarray:
        """The poles on or outside the unit circle (discrete) or in the closed right half-plane, counting
        those within the default margin of the boundary (:meth:`is_stable`) as on it."""
        p = self.poles()
        m = self._margin(None)
        return p[np.abs(p) >= 1.0 - m] if self.is_discrete else p[p.real >= -m]

    def _instability_hint(self) -> str:
        return "close a feedback loop first (workbench.ClosedLoop), or use lifted_criteria over a finite trial"

    def require_stable(self, what: str) -> None:
        """Raise ``UnstableSystemError`` naming the unstable poles unless the plant is stable.

        ``what`` names the computation that needs stability (it starts the message).
        """
        if self.is_stable():
            return
        bad = self.unstable_poles()
        where = "on or outside the unit circle" if self.is_discrete else "in the closed right half-plane"
        listed = ", ".join(f"{complex(z):.6g}" for z in bad[:8]) + (" ..." if bad.size > 8 else "")
        raise UnstableSystemError(
            f"{what}: {self._label()} is unstable (pole of modulus {np.max(np.abs(bad)):.6g};"
            f" {bad.size} pole(s) {where}: {listed}); {self._instability_hint()}"
        )

    def zeros(self) -> PlantZeros:
        """Transmission zeros of each output and the invariant zeros of the system.

        Square channels use the generalised eigenvalues of the Rosenbrock pencil
        ``[[A, B], [C, D]] - z [[I, 0], [0, 0]]``; non-square systems (one input, two outputs)
        use SLICOT's ``AB08ND`` through python-control, which needs slycot.

        Examples
        --------
        Sampling adds zeros: :math:`1/(s^2 + 3s + 2)` has none, its zero-order hold at 0.1 s has one near
        :math:`z = -1` (the sampling zero of a relative degree 2; Astrom, Hagander and Sternby, 1984), here checked
        against the numerator of scipy's ``cont2discrete``:

        >>> import numpy as np
        >>> from scipy.signal import cont2discrete
        >>> import workbench as wb
        >>> z = wb.Plant.from_tf([1.0], [1.0, 3.0, 2.0]).discretize(0.1).zeros()
        >>> print([round(float(v.real), 4) for v in z.invariant])
        [-0.9048]
        >>> num, den, _ = cont2discrete(([1.0], [1.0, 3.0, 2.0]), 0.1, method="zoh")
        >>> print(np.round(np.roots(np.trim_zeros(num[0], "f")), 4))
        [-0.9048]
        """
        per = [_square_zeros(self.A, self.B, self.C[j : j + 1], self.D[j : j + 1])
               if self.nu == 1 else _slicot_zeros(self.output(j)) for j in range(self.ny)]
        if self.ny == self.nu:
            inv = _square_zeros(self.A, self.B, self.C, self.D)
        else:
            inv = _slicot_zeros(self)
        return PlantZeros(per_output=per, invariant=inv)

    # ------------------------------------------------------------------ Markov parameters
    def markov(self, n: int) -> np.ndarray:
        r"""The first ``n`` Markov parameters, shape ``(n, ny, nu)``.

        .. math:: h_0 = D, \qquad h_k = C A^{k-1} B \quad (k \ge 1).

        For a sampled plant these are the impulse response; for a continuous one, the
        derivatives of the impulse response at ``t = 0+``. Values below ``MARKOV_FLUSH`` times
        the largest are set to zero (no subnormal numbers).
        """
        n = positive_int(f"{self._label()}.markov", "n", n)
        # compiled for long sequences (workbench._sim_kernels); it stops once A^k B has decayed below 1e-300
        h = _sim_kernels.markov(self.A, self.B, self.C, self.D, n)
        peak = np.max(np.abs(h)) if h.size else 0.0
        if peak > 0:
            h[np.abs(h) < MARKOV_FLUSH * peak] = 0.0
        return h

    @property
    def relative_degrees(self) -> list[int]:
        """Relative degree of each output: the index of its first non-zero Markov parameter."""
        h = self.markov(self.nx + 2)
        scale = _markov_scale(self.A, self.B, self.C, self.D, self.nx + 2)
        out = []
        for j in range(self.ny):
            nz = [k for k in range(h.shape[0]) if np.max(np.abs(h[k, j])) > 1e-12 * scale[k, j]]
            if not nz:
                raise DimensionError(f"{self._label()}: output {j} has a zero transfer function")
            out.append(nz[0])
        return out

    @property
    def relative_degree(self) -> int:
        """The relative degree ``r``: the first Markov parameter ``h_r`` that is non-zero.

        For several outputs, the smallest over the outputs (the shift of the lifted trial).

        Examples
        --------
        A continuous :math:`1/(s^2 + 3s + 2)` has relative degree 2; its zero-order hold has 1, since
        :math:`h_1 = C B_d` is no longer zero (the first Markov parameters show it):

        >>> import workbench as wb
        >>> g = wb.Plant.from_tf([1.0], [1.0, 3.0, 2.0])
        >>> gd = g.discretize(0.1)
        >>> print(g.relative_degree, gd.relative_degree)
        2 1
        >>> print([round(float(h), 6) for h in gd.markov(3)[:, 0, 0]])
        [0.0, 0.004528, 0.011901]
        """
        return min(self.relative_degrees)

    # ------------------------------------------------------------------ frequency domain
    def frequency_response(self, w) -> np.ndarray:
        r"""Complex response at angular frequencies ``w`` (rad/s), shape ``(len(w), ny, nu)``.

        :math:`G(e^{j\omega T}) = C (e^{j\omega T} I - A)^{-1} B + D` for a sampled plant,
        :math:`G(j\omega)` for a continuous one.
        """
        w = np.atleast_1d(as_real_array(self._label(), "w", w))
        if w.ndim != 1:
            raise DimensionError(f"{self._label()}: w must be 1-D; got shape {w.shape}")
        z = np.exp(1j * w * self.dt) if self.is_discrete else 1j * w
        return self.evaluate(z)

    def evaluate(self, z) -> np.ndarray:
        """Transfer matrix at complex points ``z`` (s or z), shape ``(len(z), ny, nu)``."""
        z = np.atleast_1d(np.asarray(z, dtype=complex))
        if self.nx == 0:
            return np.broadcast_to(self.D, (z.size, self.ny, self.nu)).astype(complex)
        # Hessenberg form: the same response, better conditioned solves
        H, Q = sla.hessenberg(self.A, calc_q=True)
        Bh, Ch = Q.T @ self.B, self.C @ Q
        M = z[:, None, None] * np.eye(self.nx) - H[None]
        X = np.linalg.solve(M, np.broadcast_to(Bh, (z.size, self.nx, self.nu)).astype(complex))
        return Ch[None] @ X + self.D[None]

    # ------------------------------------------------------------------ simulation
    def simulate(self, u, x0=None, w=None) -> SimulationResult:
        r"""Simulate a sampled plant: :math:`x(i+1) = A x(i) + B u(i) + w(i)`, :math:`y = Cx + Du`.

        ``u`` is ``(n, nu)``; ``w`` (a state disturbance) is ``(n, nx)`` or ``None``. The recursion runs
        as a compiled loop (numba, :mod:`workbench._sim_kernels`) for long signals, as a NumPy loop for
        short ones or without numba; both agree to round-off and give the whole state trajectory.
        """
        self.require_discrete("simulate")
        owner = self._label() + ".simulate"
        ready = _sim_kernels.finite_signal(u, self.nu)  # a long signal is read, not copied
        if ready is None:
            u = as_real_array(owner, "u", u)
            if u.ndim == 1 and self.nu == 1:
                u = u[:, None]
            check_shape(owner, "u", u, (None, self.nu))
        else:
            u = ready
        n = u.shape[0]
        x = np.zeros(self.nx) if x0 is None else as_real_array(owner, "x0", x0).reshape(-1)
        check_shape(owner, "x0", x, (self.nx,))
        if w is not None:
            w = as_real_array(owner, "w", w)
            check_shape(owner, "w", w, (n, self.nx))
        X, y = _sim_kernels.simulate(self.A, self.B, self.C, self.D, u, x, w)
        return SimulationResult(y=y, x=X)

    def __repr__(self) -> str:
        kind = "continuous" if self.dt is None else f"discrete, dt={self.dt:g}"
        label = f" {self.name!r}" if self.name else ""
        return f"<Plant{label}: {self.nx} states, {self.nu} input(s), {self.ny} output(s), {kind}>"


def _is_list_of_polys(num) -> bool:
    if isinstance(num, np.ndarray):
        return num.ndim == 2
    return isinstance(num, (list, tuple)) and len(num) > 0 and all(
        isinstance(n, (list, tuple, np.ndarray)) for n in num
    )


def _markov_scale(A, B, C, D, n) -> np.ndarray:
    """Size of each Markov parameter if nothing cancelled: |C| |A|^(k-1) |B| (per output)."""
    a = max(np.linalg.norm(A, 2), 1e-300) if A.size else 0.0
    b = np.linalg.norm(B, 2) if B.size else 0.0
    out = np.empty((n, C.shape[0]))
    for j in range(C.shape[0]):
        c = np.linalg.norm(C[j]) if C.size else 0.0
        out[0, j] = max(np.linalg.norm(D[j]), c * b, 1e-300)
        for k in range(1, n):
            out[k, j] = max(c * b * a ** (k - 1), 1e-300)
    return out


def _square_zeros(A, B, C, D) -> np.ndarray:
    """Finite generalised eigenvalues of the Rosenbrock pencil of a square system."""
    n, m = A.shape[0], B.shape[1]
    if n == 0:
        return np.zeros(0, complex)
    M = np.block([[A, B], [C, D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    alpha, beta = sla.eig(M, N, right=False, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-10 * np.maximum(np.abs(alpha), 1.0)
    z = alpha[finite] / beta[finite]
    # a whole-plane degenerate pencil (det identically zero) is not expected for m outputs
    del m
    return np.sort_complex(z)


def _slicot_zeros(plant: Plant) -> np.ndarray:
    try:
        import slycot  # noqa: F401
    except ImportError as exc:  # pragma: no cover - slycot is a dependency
        raise ImportError(
            "invariant zeros of a non-square system need slycot (SLICOT AB08ND);"
            " pip install slycot"
        ) from exc
    import control as ct

    sys = ct.ss(plant.A, plant.B, plant.C, plant.D, 0 if plant.dt is None else plant.dt)
    return np.sort_complex(np.asarray(sys.zeros(), dtype=complex))


#: What the entry points accept where a plant is needed: a :class:`Plant` or a python-control
#: ``StateSpace`` / ``TransferFunction`` (continuous or discrete). Type checkers see the union; at
#: run time it is ``Any``, so that resolving a signature's hints does not import python-control.
if TYPE_CHECKING:
    import control

    PlantLike: TypeAlias = "Plant | control.StateSpace | control.TransferFunction"
else:
    PlantLike = Any


def _is_control_lti(obj: object) -> bool:
    """A python-control StateSpace or TransferFunction, found without importing python-control."""
    if not type(obj).__module__.split(".")[0] == "control":
        return False
    import control as ct

    return isinstance(obj, (ct.StateSpace, ct.TransferFunction))


def is_plant_like(obj: object) -> bool:
    """True for what :func:`as_plant` converts: a ``Plant`` or a python-control LTI system."""
    return isinstance(obj, Plant) or _is_control_lti(obj)


def as_plant(obj: PlantLike, name: str = "", owner: str = "as_plant", argument: str = "plant") -> Plant:
    """The one coercion at every entry point that takes a plant.

    Parameters
    ----------
    obj : Plant, control.StateSpace or control.TransferFunction
        A ``Plant`` (a :class:`~workbench.loops.ClosedLoop` too) is returned as it is (renamed by
        :meth:`Plant.with_name` only when ``name`` is given and differs); a python-control system,
        continuous (``dt = 0``, or ``None``: python-control's unspecified time base is taken as
        continuous) or discrete, SISO or MIMO, goes through :meth:`Plant.from_control`.
    name : str
        The name of the result (python-control's automatic names ``sys[3]`` are not kept).
    owner, argument : str
        The function and its argument, named in the error message.

    Raises
    ------
    ArgumentTypeError
        For anything else (the message names ``owner``, ``argument``, what is accepted and what came).
    TimeDomainError
        For a python-control system with ``dt=True`` (discrete without a period).
    """
    if isinstance(obj, Plant):
        return obj if not name or name == obj.name else obj.with_name(name)
    if _is_control_lti(obj):
        return Plant.from_control(obj, name=name)
    raise ArgumentTypeError(
        f"{owner}: {argument} must be a workbench Plant (or ClosedLoop) or a python-control"
        f" StateSpace or TransferFunction; got {type(obj).__module__}.{type(obj).__name__}"
    )
