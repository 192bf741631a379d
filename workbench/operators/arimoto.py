r"""Arimoto-type learning laws: P, D and PD on the error of the last trial.

For a sampled plant of relative degree :math:`r` (so that :math:`u(i)` first shows in
:math:`y(i + r)`), with sampling period :math:`T`,

.. math::

    u_{k+1}(i) = u_k(i) + \Gamma_p\, \delta y_k(i + r)
        + \Gamma_d\, \frac{\delta y_k(i + r) - \delta y_k(i + r - 1)}{T},

the discrete form of Arimoto, Kawamura and Miyazaki (1984) (Kim and Bien's ref. [1]; the
derivative by the difference over one sample). :math:`\Gamma_d = 0` gives the P-type law,
:math:`\Gamma_p = 0` the D-type law. The error before the trial, :math:`\delta y_k(r - 1)`, is
zero under the identical-reset condition (Kim and Bien, eqs. (10), (24)). As a learning filter,

.. math:: H(z) = z^{r} \Big(\Gamma_p + \frac{\Gamma_d}{T}\,(1 - z^{-1})\Big).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_real_array
from ..exceptions import DimensionError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from .base import LearningOperator
from .registry import register

__all__ = ["Arimoto", "DType", "PDType", "PType", "apply_rows", "fir_rows", "shift_matrix"]

#: A gain: a scalar (square or single-output plants) or a ``(nu, ny)`` matrix.
Gain = float | Sequence[Sequence[float]] | np.ndarray


def _check_gain(owner: str, name: str, value: object) -> None:
    """A gain is a finite real scalar or matrix (its shape is checked against the plant at design)."""
    g = as_real_array(owner, name, value)
    if g.ndim > 2:
        raise DimensionError(f"{owner}: {name} must be a scalar or a (nu, ny) matrix; got shape {g.shape}")


def _gain(owner: str, name: str, value, nu: int, ny: int) -> np.ndarray:
    """A gain of shape ``(nu, ny)``; a scalar only where that is square (times the identity)."""
    g = as_real_array(owner, name, value)
    if g.ndim == 0:
        if float(g) == 0.0:  # a zero gain (the default d of PType, p of DType) fits any shape
            return np.zeros((nu, ny))
        if nu != ny:
            raise DimensionError(
                f"{owner}: {name} must be a ({nu}, {ny}) matrix for a plant with {nu} input(s) and"
                f" {ny} output(s); got a scalar"
            )
        return float(g) * np.eye(ny)
    g = np.atleast_2d(g)
    if g.shape != (nu, ny):
        raise DimensionError(f"{owner}: {name} must have shape ({nu}, {ny}); got {g.shape}")
    return g


def shift_matrix(N: int) -> np.ndarray:
    """The ``N x N`` down-shift: ``(S x)(i) = x(i - 1)``, ``(S x)(0) = 0``."""
    return np.eye(N, k=-1)


def fir_rows(taps: np.ndarray, lead: int, dt: float, name: str) -> LearningFilter | list[LearningFilter]:
    """Learning filter rows from taps of shape ``(n_taps, nu, ny)``: one row per input."""
    rows = [
        LearningFilter.from_fir(taps[:, a, :].T, lead=lead, dt=dt, name=name) for a in range(taps.shape[1])
    ]
    return rows[0] if len(rows) == 1 else rows


@register
class Arimoto(LearningOperator):
    r"""PD-type Arimoto law :math:`\Delta u(i) = \Gamma_p e(i) + \Gamma_d (e(i) - e(i-1)) / T`.

    Here :math:`e(i) = \delta y(i + r)` is the lifted error. ``p`` and ``d`` are scalars (square
    or single-output plants) or ``(nu, ny)`` matrices (e.g. a ``1 x 2`` row for position and
    velocity errors). Causal in the lifted pairing: :math:`L_0` is lower triangular.

    Attributes
    ----------
    filter_ : LearningFilter or list of LearningFilter
        The law as a filter on the plant's error (one row per input), for ``learning_criterion``.
    taps_ : ndarray
        ``(2, nu, ny)``: the gains of ``e(i)`` and ``e(i - 1)``.
    """

    _tags = {"learning_filter": True, "causal": True}

    def __init__(self, p: Gain = 0.0, d: Gain = 0.0, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        self.p = p
        self.d = d
        self.q_filter = q_filter
        _check_gain(type(self).__name__, "p", p)
        _check_gain(type(self).__name__, "d", d)
        check_q_filter(type(self).__name__, q_filter)

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """The taps of ``e(i)`` and ``e(i - 1)`` and the learning filter for this trial."""
        owner = type(self).__name__
        nu, ny, T = lifted.nu, lifted.ny, lifted.dt
        Gp = _gain(owner, "p", self.p, nu, ny)
        Gd = _gain(owner, "d", self.d, nu, ny)
        c0 = Gp + Gd / T  # multiplies e(i)
        c1 = -Gd / T  # multiplies e(i - 1)
        self.taps_ = np.stack([c0, c1])
        self.filter_ = fir_rows(self.taps_, lead=lifted.r, dt=T, name=owner)
        self._L0: np.ndarray | None = None

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        r"""``(L0, None)`` with :math:`L_0 = I_N \otimes (\Gamma_p + \Gamma_d/T) - S \otimes \Gamma_d/T`."""
        lifted = self._check_designed("lifted_matrices")
        if self._L0 is None:
            N = lifted.N
            self._L0 = np.kron(np.eye(N), self.taps_[0]) + np.kron(shift_matrix(N), self.taps_[1])
        return self._L0, None

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        return apply_rows(self.filter_, e, self.lifted_.r)


def apply_rows(filt, e: np.ndarray, shift: int) -> np.ndarray:
    """Apply learning filter rows to a lifted error, O(N): ``(N, nu)``."""
    rows = filt if isinstance(filt, list) else [filt]
    return np.hstack([h.apply(e, shift=shift) for h in rows])


@register
class PType(Arimoto):
    r"""P-type law :math:`u_{k+1}(i) = u_k(i) + \Gamma\, \delta y_k(i + r)` (``Arimoto(p=gain)``).

    Problem files write the gain as ``p`` (``[[design]] kind = "PType"``).

    Examples
    --------
    On the lag :math:`1/(s + 1)` sampled at :math:`T = 0.1` s, the error map :math:`I - \Gamma G` is lower
    triangular with the diagonal :math:`1 - \Gamma h_1`, :math:`h_1 = 1 - e^{-T}`: its spectral radius.

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> law = wb.PType(gain=1.0).design(trial)
    >>> crit = wb.lifted_criteria(trial.G, *law.lifted_matrices())
    >>> h1 = plant.markov(2)[1, 0, 0]
    >>> print(f"{crit.spectral_radius:.4f} {abs(1 - 1.0 * h1):.4f}", crit.asymptotic, crit.monotone)
    0.9048 0.9048 True True

    A larger gain still converges (spectral radius below 1), but not monotonically: the induced norm is far
    above 1 and the error grows over the first trials before it decays.

    >>> big = wb.lifted_criteria(trial.G, *wb.PType(gain=15.0).design(trial).lifted_matrices())
    >>> print(f"{big.spectral_radius:.4f} {big.induced_norm:.2f}", big.asymptotic, big.monotone)
    0.4274 12.36 True False
    """

    def __init__(self, gain: Gain = 1.0, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        self.gain = gain
        _check_gain(type(self).__name__, "gain", gain)
        super().__init__(p=gain, d=0.0, q_filter=q_filter)


@register
class DType(Arimoto):
    r"""D-type law :math:`u_{k+1}(i) = u_k(i) + \Gamma\, (\delta y_k(i + r) - \delta y_k(i + r - 1)) / T`
    (``Arimoto(d=gain)``). Problem files write the gain as ``d``."""

    def __init__(self, gain: Gain = 1.0, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        self.gain = gain
        _check_gain(type(self).__name__, "gain", gain)
        super().__init__(p=0.0, d=gain, q_filter=q_filter)


@register
class PDType(Arimoto):
    """PD-type law: ``Arimoto(p, d)`` under its usual name.

    Examples
    --------
    The taps multiply ``e(i)`` by ``p + d/T`` and ``e(i - 1)`` by ``-d/T``; the spectral radius of the error
    map is that of its diagonal, ``|1 - (p + d/T) h1|``:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> law = wb.PDType(p=0.5, d=0.05).design(trial)
    >>> print(np.round(law.taps_[:, 0, 0], 6))
    [ 1.  -0.5]
    >>> crit = wb.lifted_criteria(trial.G, *law.lifted_matrices())
    >>> h1 = plant.markov(2)[1, 0, 0]
    >>> print(f"{crit.spectral_radius:.4f} {abs(1 - (0.5 + 0.05 / 0.1) * h1):.4f}")
    0.9048 0.9048
    """

    def __init__(self, p: Gain = 0.0, d: Gain = 0.0, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        super().__init__(p=p, d=d, q_filter=q_filter)

