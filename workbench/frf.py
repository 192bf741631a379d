r"""Plants known from measurements: frequency-response data (FRF) and plants identified from trials.

Motion-control practice designs from a measured frequency response function (FRF) rather than a
parametric model (Oomen, *Learning for advanced motion control*, 2020, section 3). A
:class:`MeasuredFRF` is a sampled plant known on a frequency grid :math:`0 \le \omega_k \le \pi/T` by
its complex response :math:`G_k \approx G(e^{j\omega_k T})` and, optionally, an additive uncertainty
disc of radius :math:`r_k`:

.. math:: \bar\sigma\big(G_\mathrm{true}(e^{j\omega_k T}) - G_k\big) \le r_k

(for one input and one output: :math:`|G_\mathrm{true} - G_k| \le r_k`, a disc in the complex plane; the
additive uncertainty model of Skogestad and Postlethwaite, *Multivariable Feedback Control*, 2nd ed.,
section 7.4). :func:`workbench.learning_criterion` evaluates the learning criterion on such data.

File formats (:func:`load_frf`, :meth:`MeasuredFRF.save`)
---------------------------------------------------------

**CSV** (parsed with numpy): lines starting with ``#`` are comments; a comment ``# dt = 0.001`` gives
the sampling period in seconds (it may instead be passed as ``dt=``; both given and different is an
error; a comment that starts like one, ``# dt = 1 ms`` or ``#dt: 0.001``, is refused rather than read as plain
text). The first non-comment line is the header, comma-separated, in any order:

- ``omega`` (rad/s) **or** ``f_hz`` (Hz, :math:`\omega = 2\pi f`), exactly one of them;
- ``re_<out>_<in>`` and ``im_<out>_<in>`` for every output/input pair, **1-based** indices
  (``re_1_1, im_1_1`` for a SISO plant); the sizes ``ny``, ``nu`` are the largest indices, and every
  pair up to them must be present;
- ``radius`` (optional): the disc radius :math:`r_k \ge 0` per frequency.

Each following line is one frequency. Unknown or repeated columns (also the same pair spelled twice,
``re_1_1`` and ``re_01_1``), a missing pair, a non-numeric or
non-finite entry, frequencies not strictly increasing, negative or beyond the Nyquist frequency
:math:`\pi/T` (within a relative ``1e-12``), or a negative radius raise an error naming the file,
the column and the line.

**NPZ** (``numpy.savez``): arrays ``omega`` ``(nw,)`` rad/s, ``response`` ``(nw, ny, nu)`` complex (a
``(nw,)`` array is taken as SISO), optional ``radius`` ``(nw,)`` and ``dt`` (a real scalar). Loaded with
``allow_pickle=False`` (an object array is a :class:`ProblemError`).

Identified plants
-----------------

:func:`identify_plant` fits a finite impulse response (FIR) or an ARX model by least squares to
recorded trials that start at rest (reusing :func:`workbench.identification.estimate_markov` and its
conditioned least squares). :func:`frf_from_trials` estimates an FRF from periodic trials by the
averaged empirical transfer function estimate (Ljung, *System Identification*, 2nd ed., section 6.3;
Pintelon and Schoukens, *System Identification: A Frequency Domain Approach*, 2012, section 2.4), its
radius from the spread between the trials.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import as_real_array, positive_float, positive_int
from .exceptions import (
    ArgumentError,
    ArgumentTypeError,
    ChoiceError,
    DimensionError,
    NonFiniteError,
    OutOfRangeError,
    ProblemError,
    TimeDomainError,
    UnsafePathError,
)
from .plants import Plant, as_plant

__all__ = ["MIN_PERIODS", "MeasuredFRF", "etfe_miss_probability", "frf_from_trials", "identify_plant", "load_frf"]

#: Relative tolerance on the Nyquist frequency: ``omega <= (1 + NYQUIST_RTOL) pi / dt`` (a grid given in Hz and
#: converted to rad/s may exceed pi/dt by rounding).
NYQUIST_RTOL = 1e-12


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MeasuredFRF:
    r"""A sampled plant known by its frequency response on a grid (discrete time, period ``dt``).

    Attributes
    ----------
    omega : ndarray ``(nw,)``
        Frequencies (rad/s), strictly increasing, :math:`0 \le \omega_k \le \pi/T`.
    response : ndarray ``(nw, ny, nu)`` complex
        :math:`G_k`, the measured :math:`G(e^{j\omega_k T})` (finite).
    dt : float
        The sampling period :math:`T` (s) the FRF belongs to (``> 0``).
    radius : ndarray ``(nw,)`` or None
        :math:`r_k \ge 0` with :math:`\bar\sigma(G_\mathrm{true}(\omega_k) - G_k) \le r_k` (an additive disc),
        or None (the data taken as exact).
    name : str
        A label for reports.

    Notes
    -----
    The arrays are copied and made read-only.

    Examples
    --------
    A "measurement" of the lag made from its model at 1000 frequencies, with an uncertainty disc of radius 0.01
    around each point. The worst case over a disc is :math:`|1 - H G_k| + |H| r_k`, so the largest sampled value
    is the model's criterion :math:`1 - b / (1 + a)` plus 0.01 (:math:`|H| = 1`); between the points a Lipschitz
    bound holds (:func:`~workbench.learning_criterion`, Notes), a little larger:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> frf = wb.MeasuredFRF.from_plant(plant, np.linspace(0, np.pi / 0.1, 1000), radius=np.full(1000, 0.01))
    >>> frf  # doctest: +ELLIPSIS
    <MeasuredFRF ...: 1x1, 1000 frequencies in [0, 31.42] rad/s, dt=0.1, with radius>
    >>> crit = wb.learning_criterion(frf, wb.LearningFilter.from_fir([1.0], lead=1, dt=0.1))
    >>> a = np.exp(-0.1)
    >>> print(f"{crit.sampled_max:.4f} {1 - (1 - a) / (1 + a) + 0.01:.4f} {crit.value:.4f}", crit.satisfied)
    0.9600 0.9600 0.9899 True
    """

    omega: np.ndarray
    response: np.ndarray
    dt: float
    radius: np.ndarray | None = None
    name: str = "measured"

    def __post_init__(self) -> None:
        owner = f"MeasuredFRF {self.name!r}"
        if not isinstance(self.name, str):
            raise ArgumentTypeError(f"MeasuredFRF: name must be a str; got {type(self.name).__name__}")
        if isinstance(self.dt, (bool, np.bool_)):
            raise ArgumentTypeError(f"{owner}: dt must be the sampling period in seconds; got a bool ({self.dt!r})")
        dt = positive_float(owner, "dt", self.dt)
        for field in ("omega", "radius"):
            if np.iscomplexobj(getattr(self, field)):
                raise ArgumentTypeError(f"{owner}: {field} must be real; got a complex array (its imaginary part"
                                        " would be dropped)")
        w = as_real_array(owner, "omega", self.omega)
        if w.ndim != 1 or w.size == 0:
            raise DimensionError(f"{owner}: omega must be a non-empty 1-D array; got shape {w.shape}")
        if np.any(np.diff(w) <= 0):
            k = int(np.flatnonzero(np.diff(w) <= 0)[0])
            raise ArgumentError(f"{owner}: omega must be strictly increasing; omega[{k + 1}] = {w[k + 1]:.12g}"
                                f" follows omega[{k}] = {w[k]:.12g}")
        if w[0] < 0:
            raise OutOfRangeError(f"{owner}: omega must be >= 0; got omega[0] = {w[0]:.12g}")
        nyq = np.pi / dt
        if w[-1] > nyq * (1 + NYQUIST_RTOL):
            raise OutOfRangeError(f"{owner}: omega must be <= the Nyquist frequency pi/dt = {nyq:.12g} rad/s"
                                  f" (dt = {dt:g} s); got omega[-1] = {w[-1]:.12g}")
        try:
            g = np.array(self.response, dtype=complex)
        except (TypeError, ValueError) as exc:
            raise DimensionError(f"{owner}: response must be an array of complex numbers ({exc})") from None
        if g.ndim == 1:
            g = g[:, None, None]
        if g.ndim != 3 or g.shape[0] != w.size or 0 in g.shape:
            raise DimensionError(f"{owner}: response must have shape (nw, ny, nu) = ({w.size}, ny, nu) (one"
                                 f" matrix per frequency); got {g.shape}")
        if not np.all(np.isfinite(g)):
            k = int(np.argwhere(~np.isfinite(g))[0][0])
            raise NonFiniteError(f"{owner}: response must be finite; got {g[k].ravel().tolist()} at omega[{k}] ="
                                 f" {w[k]:.6g} rad/s")
        r = None
        if self.radius is not None:
            r = as_real_array(owner, "radius", self.radius)
            if r.shape != w.shape:
                raise DimensionError(f"{owner}: radius must have shape ({w.size},) (one per frequency); got {r.shape}")
            if np.any(r < 0):
                k = int(np.flatnonzero(r < 0)[0])
                raise OutOfRangeError(f"{owner}: radius must be >= 0; got radius[{k}] = {r[k]:.6g}")
            r = _frozen(r)
        object.__setattr__(self, "omega", _frozen(w))
        object.__setattr__(self, "response", _frozen(g))
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "radius", r)

    # ------------------------------------------------------------------ sizes
    @property
    def nw(self) -> int:
        """The number of frequencies."""
        return int(self.omega.size)

    @property
    def ny(self) -> int:
        """The number of outputs."""
        return int(self.response.shape[1])

    @property
    def nu(self) -> int:
        """The number of inputs."""
        return int(self.response.shape[2])

    @property
    def nyquist(self) -> float:
        r""":math:`\pi / T` (rad/s)."""
        return float(np.pi / self.dt)

    def __repr__(self) -> str:
        disc = "with radius" if self.radius is not None else "no radius"
        return (f"<MeasuredFRF {self.name!r}: {self.ny}x{self.nu}, {self.nw} frequencies in"
                f" [{self.omega[0]:.4g}, {self.omega[-1]:.4g}] rad/s, dt={self.dt:g}, {disc}>")

    def at(self, omega) -> np.ndarray:
        r"""The response at ``omega`` (rad/s) by linear interpolation of the real and imaginary parts between
        the two neighbouring measured points (the measured value at a measured point). Not an estimate of
        the plant between the points with any guarantee; outside :math:`[\omega_0, \omega_{n-1}]` it raises
        :class:`OutOfRangeError` (no extrapolation). Shape ``(len(omega), ny, nu)``."""
        w = np.atleast_1d(as_real_array("MeasuredFRF.at", "omega", omega))
        lo, hi = self.omega[0], self.omega[-1]
        if np.any(w < lo) or np.any(w > hi):
            raise OutOfRangeError(f"MeasuredFRF.at: omega must lie in the measured range [{lo:.6g}, {hi:.6g}]"
                                  f" rad/s (no extrapolation); got [{w.min():.6g}, {w.max():.6g}]")
        flat = self.response.reshape(self.nw, -1)
        out = np.empty((w.size, flat.shape[1]), dtype=complex)
        for j in range(flat.shape[1]):
            out[:, j] = np.interp(w, self.omega, flat[:, j].real) + 1j * np.interp(w, self.omega, flat[:, j].imag)
        return out.reshape(w.size, self.ny, self.nu)

    # ------------------------------------------------------------------ constructors and conversion
    @classmethod
    def from_plant(cls, plant, omega, radius=None, name: str | None = None) -> MeasuredFRF:
        r"""The FRF of a sampled model at ``omega`` (rad/s): :math:`G_k = C (e^{j\omega_k T} I - A)^{-1} B + D`
        (:meth:`Plant.frequency_response`)."""
        p = as_plant(plant, owner="MeasuredFRF.from_plant")
        dt = p.require_discrete("MeasuredFRF.from_plant")
        w = as_real_array("MeasuredFRF.from_plant", "omega", omega)
        label = name if name is not None else (p.name or "sampled")
        return cls(w, p.frequency_response(w), dt, radius, label)

    @classmethod
    def from_control(cls, frd: Any, dt: float | None = None, radius=None, name: str | None = None) -> MeasuredFRF:
        r"""From a python-control ``FrequencyResponseData``; ``dt`` defaults to ``frd.dt`` (which must then be a
        discrete period: ``dt=True`` or ``None`` (period unspecified) needs ``dt``); both given and different is an
        error. A continuous FRD (``frd.dt == 0``) is refused even with ``dt``: it holds :math:`G(j\omega)`, not the
        sampled :math:`G(e^{j\omega T})` the criterion needs."""
        import control as ct

        owner = "MeasuredFRF.from_control"
        if not isinstance(frd, ct.FrequencyResponseData):
            raise ArgumentTypeError(f"{owner}: frd must be a control.FrequencyResponseData; got {type(frd).__name__}")
        own = frd.dt
        if own is not None and own is not True and own == 0:
            raise TimeDomainError(f"{owner}: the FrequencyResponseData is continuous (dt=0): it holds G(jw), not the"
                                  " sampled G(e^(jwT)); build it from the sampled system (control.frd(..., dt=T))")
        own_dt = None if (own is None or own is True or own == 0) else float(own)
        if dt is None:
            if own_dt is None:
                raise TimeDomainError(
                    f"{owner}: the FrequencyResponseData has dt={own!r} (not a sampled system with a known period);"
                    " the criterion needs the sampling period: pass dt= or build it with control.frd(..., dt=T)")
            dt = own_dt
        else:
            if isinstance(dt, (bool, np.bool_)):
                raise ArgumentTypeError(f"{owner}: dt must be the sampling period in seconds; got a bool ({dt!r})")
            dt = positive_float(owner, "dt", dt)
            if own_dt is not None and not np.isclose(own_dt, dt, rtol=1e-12, atol=0.0):
                raise TimeDomainError(f"{owner}: dt={dt} conflicts with the FrequencyResponseData's dt={own_dt}")
        data = np.asarray(frd.frdata if hasattr(frd, "frdata") else frd.fresp)  # (ny, nu, nw)
        label = name if name is not None else (getattr(frd, "name", None) or "measured")
        return cls(np.asarray(frd.omega, float), np.transpose(data, (2, 0, 1)), dt, radius, str(label))

    def to_control(self) -> Any:
        """A python-control ``FrequencyResponseData`` with the same points and ``dt`` (the radius is not carried)."""
        import control as ct

        return ct.frd(np.transpose(self.response, (1, 2, 0)), self.omega, dt=self.dt)

    def with_radius(self, radius) -> MeasuredFRF:
        """The same data with another radius (``None``: none)."""
        return MeasuredFRF(self.omega, self.response, self.dt, radius, self.name)

    # ------------------------------------------------------------------ files
    def to_csv(self) -> str:
        """The CSV text of the module docstring's format (``omega`` in rad/s, 1-based pairs, ``# dt =``),
        every number with 17 significant digits (a float survives the round trip)."""
        cols = ["omega"]
        data = [self.omega]
        for i in range(self.ny):
            for j in range(self.nu):
                cols += [f"re_{i + 1}_{j + 1}", f"im_{i + 1}_{j + 1}"]
                data += [self.response[:, i, j].real, self.response[:, i, j].imag]
        if self.radius is not None:
            cols.append("radius")
            data.append(self.radius)
        buf = io.StringIO()
        label = " ".join(self.name.split())  # one comment line, whatever the name holds
        buf.write(f"# {label}\n# dt = {self.dt!r}\n")
        np.savetxt(buf, np.column_stack(data), delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
        return buf.getvalue()

    def save(self, path: Path | str) -> Path:
        """Write to ``path`` (``.csv`` or ``.npz``), atomically (:func:`workbench.reporting.write_atomic`)."""
        from .reporting import write_atomic

        path = Path(path)
        kind = path.suffix.lower()
        if kind == ".csv":
            return write_atomic(path, self.to_csv())
        if kind == ".npz":
            buf = io.BytesIO()
            arrays: dict[str, Any] = {"omega": self.omega, "response": self.response, "dt": np.array(self.dt)}
            if self.radius is not None:
                arrays["radius"] = self.radius
            np.savez(buf, **arrays)
            return write_atomic(path, buf.getvalue())
        raise ChoiceError(f"MeasuredFRF.save: the file must end in .csv or .npz; got {path.name!r}")


# ---------------------------------------------------------------------------- loading
def _inside(path: Path | str, root: Path | str | None, owner: str) -> Path:
    """``path`` (relative to ``root`` when relative), refused unless it resolves inside ``root``."""
    p = Path(path)
    if root is None:
        return p
    base = Path(root).resolve()
    if p.is_absolute():
        raise UnsafePathError(f"{owner}: {str(p)!r} is an absolute path; a data file must be named relative to"
                              f" {str(base)!r}")
    real = (base / p).resolve()
    if not real.is_relative_to(base):
        raise UnsafePathError(f"{owner}: {str(p)!r} resolves to {str(real)!r}, outside {str(base)!r} (no '..' and no"
                              " symbolic link leading out)")
    return real


_PAIR = re.compile(r"(re|im)_(\d+)_(\d+)")
_DT_LINE = re.compile(r"#\s*dt\s*=\s*(\S+)\s*$")
_DT_LIKE = re.compile(r"#\s*dt\b", re.IGNORECASE)  # a comment that looks like a dt line but is not one


def _dt_of(owner: str, given: float | None, in_file: float | None) -> float:
    if given is not None:
        if isinstance(given, (bool, np.bool_)):
            raise ArgumentTypeError(f"{owner}: dt must be the sampling period in seconds; got a bool ({given!r})")
        given = positive_float(owner, "dt", given)
    if in_file is not None and given is not None and not np.isclose(in_file, given, rtol=1e-12, atol=0.0):
        raise TimeDomainError(f"{owner}: dt={given} conflicts with the file's dt = {in_file}")
    dt = given if given is not None else in_file
    if dt is None:
        raise TimeDomainError(f"{owner}: no sampling period: give dt= or a '# dt = <seconds>' line (CSV) / a 'dt'"
                              " array (NPZ)")
    return dt


def _load_csv(path: Path, dt: float | None, name: str) -> MeasuredFRF:
    owner = f"load_frf {path.name!r}"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise ProblemError(f"{owner}: not a UTF-8 text file ({exc})") from None
    file_dt = None
    header: list[str] | None = None
    rows: list[tuple[int, str]] = []
    for n, line in enumerate(lines, start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _DT_LINE.fullmatch(s)
            if m:
                if file_dt is not None:
                    raise ProblemError(f"{owner}: line {n}: a second '# dt =' line")
                try:
                    file_dt = positive_float(owner, f"dt (line {n})", m.group(1))
                except ArgumentTypeError:
                    raise ProblemError(f"{owner}: line {n}: dt must be a number of seconds; got {m.group(1)!r}") from None
            elif _DT_LIKE.match(s):
                raise ProblemError(f"{owner}: line {n}: {s!r} looks like a sampling period but is not the form"
                                   " '# dt = <seconds>' (a number only, no unit); write it so, or reword the comment")
            continue
        if header is None:
            header = [c.strip() for c in s.split(",")]
            head_line = n
        else:
            rows.append((n, s))
    if header is None:
        raise ProblemError(f"{owner}: no header line (expected e.g. 'omega,re_1_1,im_1_1[,radius]')")
    seen: dict[object, str] = {}  # the parsed column (a name, or (part, out, in)) -> its spelling
    for c in header:
        m = _PAIR.fullmatch(c)
        if c not in ("omega", "f_hz", "radius") and not m:
            raise ProblemError(f"{owner}: line {head_line}: unknown column {c!r} (expected omega or f_hz,"
                               " re_<out>_<in>, im_<out>_<in> (1-based), radius)")
        key: object = (m.group(1), int(m.group(2)), int(m.group(3))) if m else c
        if key in seen:
            same = f" (the same as {seen[key]!r})" if seen[key] != c else ""
            raise ProblemError(f"{owner}: line {head_line}: the column {c!r} appears twice{same}")
        seen[key] = c
    freq = [c for c in header if c in ("omega", "f_hz")]
    if len(freq) != 1:
        raise ProblemError(f"{owner}: line {head_line}: exactly one frequency column, 'omega' (rad/s) or 'f_hz' (Hz),"
                           f" is needed; got {freq or 'none'}")
    pairs = [_PAIR.fullmatch(c) for c in header]
    idx = [(int(m.group(2)), int(m.group(3))) for m in pairs if m]
    if not idx:
        raise ProblemError(f"{owner}: line {head_line}: no response columns re_<out>_<in>, im_<out>_<in>")
    if min(min(i) for i in idx) < 1:
        raise ProblemError(f"{owner}: line {head_line}: the output and input indices are 1-based; got a 0")
    ny, nu = max(i for i, _ in idx), max(j for _, j in idx)
    for i in range(1, ny + 1):
        for j in range(1, nu + 1):
            for part in ("re", "im"):
                if (part, i, j) not in seen:
                    raise ProblemError(f"{owner}: line {head_line}: the column {part}_{i}_{j} is missing (a {ny}x{nu}"
                                       " plant needs re_ and im_ of every pair)")
    if not rows:
        raise ProblemError(f"{owner}: no data lines after the header")
    table = np.empty((len(rows), len(header)))
    for r, (n, s) in enumerate(rows):
        cells = s.split(",")
        if len(cells) != len(header):
            raise ProblemError(f"{owner}: line {n}: {len(cells)} values for {len(header)} columns")
        for c, cell in enumerate(cells):
            try:
                table[r, c] = float(cell)
            except ValueError:
                raise ProblemError(f"{owner}: line {n}, column {header[c]!r}: not a number: {cell.strip()!r}") from None
            if not np.isfinite(table[r, c]):
                raise NonFiniteError(f"{owner}: line {n}, column {header[c]!r}: must be finite; got {cell.strip()!r}")
    col = {c: table[:, k] for k, c in enumerate(header)}
    for key, c in seen.items():
        if isinstance(key, tuple):
            col[f"{key[0]}_{key[1]}_{key[2]}"] = col[c]  # the canonical spelling
    omega = col["omega"] if "omega" in col else 2 * np.pi * col["f_hz"]
    g = np.empty((len(rows), ny, nu), dtype=complex)
    for i in range(ny):
        for j in range(nu):
            g[:, i, j] = col[f"re_{i + 1}_{j + 1}"] + 1j * col[f"im_{i + 1}_{j + 1}"]
    return MeasuredFRF(omega, g, _dt_of(owner, dt, file_dt), col.get("radius"), name)


def _load_npz(path: Path, dt: float | None, name: str) -> MeasuredFRF:
    owner = f"load_frf {path.name!r}"
    try:
        data = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise ProblemError(f"{owner}: not a readable NPZ file ({exc})") from None
    with data:
        keys = set(data.files)
        unknown = keys - {"omega", "response", "radius", "dt"}
        if unknown:
            raise ProblemError(f"{owner}: unknown arrays {sorted(unknown)} (expected omega, response, radius, dt)")
        for need in ("omega", "response"):
            if need not in keys:
                raise ProblemError(f"{owner}: the array {need!r} is missing (expected omega, response[, radius, dt])")
        arrays = {}
        for k in sorted(keys):
            try:
                arrays[k] = np.asarray(data[k])
            except ValueError as exc:  # an object array (it would need pickle)
                raise ProblemError(f"{owner}: the array {k!r} cannot be read without pickle (an object array?):"
                                   f" {exc}") from None
        file_dt = None
        if "dt" in arrays:
            d = arrays["dt"]
            if d.shape != ():
                raise DimensionError(f"{owner}: dt must be a scalar array; got shape {d.shape}")
            if d.dtype.kind not in "iuf":
                raise ProblemError(f"{owner}: dt must be a real number of seconds; got an array of dtype {d.dtype}")
            file_dt = positive_float(owner, "dt (in the file)", d.item())
        return MeasuredFRF(arrays["omega"], arrays["response"], _dt_of(owner, dt, file_dt), arrays.get("radius"),
                           name)


def load_frf(path: Path | str, dt: float | None = None, name: str | None = None,
             root: Path | str | None = None) -> MeasuredFRF:
    """Load a measured FRF from a ``.csv`` or ``.npz`` file (formats in the module docstring).

    Parameters
    ----------
    path : path
        The file; with ``root``, relative to ``root`` and refused (:class:`UnsafePathError`) if absolute or if
        it resolves outside ``root`` (``..`` or a symbolic link leading out).
    dt : float, optional
        The sampling period (s), if the file does not give it; both given and different: :class:`TimeDomainError`.
    name : str, optional
        The label (default: the file's stem).

    Raises
    ------
    ProblemError, NonFiniteError, DimensionError, OutOfRangeError, ArgumentError
        A malformed file (the message names the file, the column and the line).

    Examples
    --------
    A CSV written by :meth:`MeasuredFRF.save` (the period in a ``# dt =`` comment) reads back unchanged:

    >>> import os
    >>> import tempfile
    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> frf = wb.MeasuredFRF.from_plant(plant, np.linspace(0, np.pi / 0.1, 50))
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = frf.save(os.path.join(folder, "lag.csv"))
    ...     print(path.read_text().splitlines()[1:3])
    ...     back = wb.load_frf(path)
    ['# dt = 0.1', 'omega,re_1_1,im_1_1']
    >>> print(back.nw, back.dt, back.name, np.allclose(back.response, frf.response))
    50 0.1 lag True
    """
    owner = "load_frf"
    if not isinstance(path, (str, Path)):
        raise ArgumentTypeError(f"{owner}: path must be a str or a Path; got {type(path).__name__}")
    p = _inside(path, root, owner)
    if not p.is_file():
        raise ProblemError(f"{owner}: no such file {str(p)!r}")
    label = name if name is not None else p.stem
    kind = p.suffix.lower()
    if kind == ".csv":
        return _load_csv(p, dt, label)
    if kind == ".npz":
        return _load_npz(p, dt, label)
    raise ChoiceError(f"{owner}: the file must end in .csv or .npz; got {p.name!r}")


# ---------------------------------------------------------------------------- identification from trials
def _trials(owner: str, name: str, value: object) -> np.ndarray:
    """Trials as ``(M, N)``: one trial ``(N,)`` / ``(N, 1)``, or ``M`` trials ``(M, N)``."""
    a = as_real_array(owner, name, value)
    if a.ndim == 2 and a.shape[1] == 1:
        a = a[:, 0]
    if a.ndim == 1:
        a = a[None]
    if a.ndim != 2 or a.shape[1] < 2:
        raise DimensionError(f"{owner}: {name} must be one trial (N,) or several (M, N) of one channel; got shape"
                             f" {np.shape(value)}")
    return a


def _shifted(x: np.ndarray, k: int) -> np.ndarray:
    """``x(i - k)`` with ``x(i) = 0`` before the trial (at rest), per trial (rows)."""
    out = np.zeros_like(x)
    if k < x.shape[1]:
        out[:, k:] = x[:, :x.shape[1] - k]
    return out


def identify_plant(u, y, dt: float, structure: str = "fir", *, n: int | None = None, na: int | None = None,
                   nb: int | None = None, delay: int = 1, max_condition: float | None = None,
                   name: str = "identified") -> Plant:
    r"""A SISO sampled plant fitted by least squares to recorded trials that start at rest.

    ``structure="fir"`` (``n`` taps): :math:`y(i) = \sum_{k=0}^{n-1} h_k u(i-k)`, :math:`G(z) = \sum_k h_k z^{-k}`;
    one trial by :func:`workbench.identification.estimate_markov` (``fir=True``), several by the same Toeplitz
    least squares stacked over the trials.

    ``structure="arx"`` (``na``, ``nb``, ``delay``): the equation error model (Ljung, 1999, section 4.2)

    .. math:: y(i) + \sum_{k=1}^{n_a} a_k y(i-k) = \sum_{k=0}^{n_b-1} b_k u(i - d - k), \qquad
       G(z) = z^{-d} \frac{\sum_k b_k z^{-k}}{1 + \sum_k a_k z^{-k}},

    with the signals zero before the trial. Exact for noise-free data of a plant of that structure at rest;
    with output noise the ARX estimate is biased (the noise enters the regressor), the FIR estimate is not.

    Parameters
    ----------
    u, y : array_like ``(N,)`` or ``(M, N)``
        Input and output of one or ``M`` trials, sample ``i`` at time ``i dt``.
    max_condition : float, optional
        Bound on the column-scaled condition number of the regressor (default
        :data:`workbench.identification.MAX_CONDITION`): beyond it :class:`IdentificationError`.

    Returns
    -------
    Plant
        Discrete, period ``dt``.
    """
    from .identification import MAX_CONDITION, _checked_lstsq, estimate_markov

    owner = "identify_plant"
    dt = positive_float(owner, "dt", dt)
    U, Y = _trials(owner, "u", u), _trials(owner, "y", y)
    if U.shape != Y.shape:
        raise DimensionError(f"{owner}: u and y must have the same shape; got {U.shape} and {Y.shape}")
    cond = MAX_CONDITION if max_condition is None else positive_float(owner, "max_condition", max_condition)
    N = U.shape[1]
    if structure == "fir":
        if n is None:
            raise ArgumentError(f"{owner}: structure 'fir' needs n (the number of taps)")
        n = positive_int(owner, "n", n)
        if n > N:
            raise DimensionError(f"{owner}: n = {n} taps exceed the trial length N = {N}")
        if U.shape[0] == 1:
            h = np.asarray(estimate_markov(U[0], Y[0], n, fir=True, max_condition=cond))
        else:
            Phi = np.vstack([np.column_stack([_shifted(U[m:m + 1], k)[0] for k in range(n)]) for m in range(U.shape[0])])
            h, _, _ = _checked_lstsq(owner, f"the stacked {Phi.shape[0]}x{n} Toeplitz matrix of u", Phi,
                                     Y.reshape(-1), cond)
        den = np.zeros(n)
        den[0] = 1.0
        return Plant.from_tf(h, den, dt, name)
    if structure == "arx":
        if na is None or nb is None:
            raise ArgumentError(f"{owner}: structure 'arx' needs na and nb (and delay, default 1)")
        if isinstance(na, bool) or not isinstance(na, (int, np.integer)) or na < 0:
            raise OutOfRangeError(f"{owner}: na must be an integer >= 0; got {na!r}")
        nb = positive_int(owner, "nb", nb)
        if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
            raise OutOfRangeError(f"{owner}: delay must be an integer >= 0; got {delay!r}")
        cols = [-_shifted(Y, k) for k in range(1, na + 1)] + [_shifted(U, delay + k) for k in range(nb)]
        Phi = np.column_stack([c.reshape(-1) for c in cols])
        theta, _, _ = _checked_lstsq(owner, f"the {Phi.shape[0]}x{Phi.shape[1]} ARX regressor", Phi, Y.reshape(-1), cond)
        a = np.concatenate([[1.0], theta[:na]])
        b = np.concatenate([np.zeros(delay), theta[na:]])
        L = max(a.size, b.size)  # polynomials in z^-1, padded to one length: the same coefficients in z
        return Plant.from_tf(np.pad(b, (0, L - b.size)), np.pad(a, (0, L - a.size)), dt, name)
    raise ChoiceError(f"{owner}: structure must be 'fir' or 'arx'; got {structure!r}")


#: Fewest periods :func:`frf_from_trials` accepts: with ``coverage=3`` the true response leaves a disc with
#: probability 0.89 % per frequency at 5 periods (10 % at 2; :func:`etfe_miss_probability`).
MIN_PERIODS = 5


def etfe_miss_probability(coverage: float, periods: int) -> float:
    r"""The probability, per frequency, that the true response lies outside the disc of radius
    ``coverage`` :math:`\cdot s_k/\sqrt M` of :func:`frf_from_trials` (``periods`` :math:`= M`).

    Under the assumption that the per-period estimates :math:`Y_m/U_m` are the true :math:`G_k` plus independent
    circular complex Gaussian errors of one variance :math:`\sigma^2` (output noise, a periodic input in steady
    state; Pintelon and Schoukens 2012, section 2.4), :math:`2M|\hat G_k - G_k|^2/\sigma^2 \sim \chi^2_2` and
    :math:`2(M-1)s_k^2/\sigma^2 \sim \chi^2_{2(M-1)}` independently, so
    :math:`M |\hat G_k - G_k|^2 / s_k^2 \sim F(2, 2(M-1))` (the complex Hotelling :math:`T^2`), whose tail is
    :math:`P(F > c^2) = (1 + c^2/(M-1))^{-(M-1)}` (:math:`\to e^{-c^2}` for many periods).
    """
    c = positive_float("etfe_miss_probability", "coverage", coverage)
    M = positive_int("etfe_miss_probability", "periods", periods)
    if M < 2:
        raise OutOfRangeError(f"etfe_miss_probability: periods must be >= 2 (a spread); got {M}")
    return float((1.0 + c * c / (M - 1)) ** (-(M - 1)))


def frf_from_trials(u, y, dt: float, period: int, *, coverage: float = 3.0, name: str = "etfe") -> MeasuredFRF:
    r"""The FRF of a SISO plant from periodic trials, by the averaged empirical transfer function estimate.

    Each trial holds whole periods of a periodic input of ``period`` samples in steady state (the user
    drops the transient). With :math:`U_m(\omega_k)`, :math:`Y_m(\omega_k)` the DFTs of the periods
    :math:`m = 1..M` at the excited bins :math:`\omega_k = 2\pi k / (P T)` (:math:`|U_m| > 0`), the estimate
    is the mean :math:`\hat G_k = \frac1M \sum_m Y_m / U_m` (ETFE per period, Ljung 1999 section 6.3, averaged
    as in Pintelon and Schoukens 2012 section 2.4), and the radius is ``coverage`` times its standard
    error :math:`s_k / \sqrt M`, :math:`s_k` the sample standard deviation of :math:`|Y_m/U_m - \hat G_k|`
    about the mean (complex). The radius is statistical, not a hard bound: with circular Gaussian errors the
    true response leaves the disc with probability :math:`(1 + c^2/(M-1))^{-(M-1)}` per frequency
    (:func:`etfe_miss_probability`; ``coverage=3``: 0.89 % at :math:`M = 5`, 0.012 % for many periods). It needs
    :math:`M \ge` :data:`MIN_PERIODS` periods (at 2 the miss rate is 10 %: the spread of few periods is itself
    too uncertain).
    """
    owner = "frf_from_trials"
    dt = positive_float(owner, "dt", dt)
    P = positive_int(owner, "period", period)
    coverage = positive_float(owner, "coverage", coverage)
    U, Y = _trials(owner, "u", u), _trials(owner, "y", y)
    if U.shape != Y.shape:
        raise DimensionError(f"{owner}: u and y must have the same shape; got {U.shape} and {Y.shape}")
    if U.shape[1] % P:
        raise DimensionError(f"{owner}: the trial length {U.shape[1]} is not a whole number of periods of {P}")
    Up, Yp = U.reshape(-1, P), Y.reshape(-1, P)
    M = Up.shape[0]
    if M < MIN_PERIODS:
        raise DimensionError(f"{owner}: needs at least {MIN_PERIODS} periods (the radius is their spread; with"
                             f" {M} the true response would leave a {coverage:g}-standard-error disc with probability"
                             f" {etfe_miss_probability(coverage, max(M, 2)):.3g} per frequency); got {M}")
    Uf, Yf = np.fft.rfft(Up, axis=1), np.fft.rfft(Yp, axis=1)
    level = np.abs(Uf).max() * 1e-9
    excited = np.all(np.abs(Uf) > level, axis=0)
    if not excited.any():
        raise ArgumentError(f"{owner}: the input excites no frequency")
    G = Yf[:, excited] / Uf[:, excited]
    mean = G.mean(axis=0)
    spread = np.sqrt(np.sum(np.abs(G - mean) ** 2, axis=0) / (M - 1))
    omega = 2 * np.pi * np.flatnonzero(excited) / (P * dt)
    return MeasuredFRF(omega, mean, dt, coverage * spread / np.sqrt(M), name)
