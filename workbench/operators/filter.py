r"""A learning filter :math:`H(z)` used as a learning law (the ``[[design]] kind = "Filter"`` of problem files).

.. math:: u_{k+1}(i) = u_k(i) + \big(H\, \delta y_k\big)(i), \qquad
          H(z) = \frac{n(z)}{d(z)} \ \text{(one channel per plant output, one input)},

a linear time-invariant, possibly non-causal law (Suzuki et al., eq. (3); a filter that leads by
:math:`\ell = \deg n - \deg d` samples uses :math:`\delta y(i + \ell)`). On the lifted error
:math:`e(i) = \delta y(i + r)` its matrix is ``H.lifted(N, shift=r)`` (errors outside the trial are zero),
causal in that pairing when :math:`\ell \le r`. Its convergence test is Suzuki et al.'s criterion
:math:`\sup_\omega |1 - H G| < 1` (eq. (15); :func:`workbench.stability.learning_criterion`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import ArgumentError, ArgumentTypeError, DimensionError, TimeDomainError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from .base import FilterLaw
from .registry import register

__all__ = ["FilterOperator"]

#: A polynomial in ``z`` (highest power first), or one per error channel.
Polynomials = Sequence[float] | Sequence[Sequence[float]] | np.ndarray


@register(kind="Filter")
class FilterOperator(FilterLaw):
    r"""A learning filter as a law, :math:`u_{k+1} = u_k + H e_k` on a plant with one input.

    Parameters
    ----------
    H : LearningFilter, optional
        The filter, with the trial's sampling period.
    num, den : polynomial or list of polynomials, optional
        Instead of ``H``: numerator(s) and denominator(s) in ``z``, highest power first (one per error
        channel, or one shared denominator); the filter is built at design time with the trial's period,
        ``LearningFilter.from_tf(num, den, lifted.dt, name)``.
    name : str
        The filter's name (with ``num, den``).

    Attributes
    ----------
    filter_ : LearningFilter
        ``H``, or the filter built from ``num, den``.
    """


    def __init__(self, H: LearningFilter | None = None, num: Polynomials | None = None,
                 den: Polynomials | None = None, name: str = "", q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.H, self.num, self.den, self.name, self.q_filter = H, num, den, name, q_filter
        check_q_filter(owner, q_filter)
        if not isinstance(name, str):
            raise ArgumentTypeError(f"{owner}: name must be a str; got {type(name).__name__}")
        if H is not None:
            if not isinstance(H, LearningFilter):
                raise ArgumentTypeError(f"{owner}: H must be a LearningFilter; got {type(H).__name__}")
            if num is not None or den is not None:
                raise ArgumentError(f"{owner}: give either H or (num, den), not both")
            if H.zero_phase:
                raise ArgumentError(f"{owner}: H {H!r} is zero-phase (a forward-backward pass on one grid); a learning"
                                    " filter maps the error onto the input grid with the shift r: use it as q_filter")
        elif num is None or den is None:
            raise ArgumentError(f"{owner}: needs a LearningFilter H or both polynomials num and den; got"
                                f" num={num!r}, den={den!r}")
        else:
            for arg, v in (("num", num), ("den", den)):
                if isinstance(v, str) or not isinstance(v, Sequence | np.ndarray):
                    raise ArgumentTypeError(f"{owner}: {arg} must be a polynomial (a list of numbers, highest power"
                                            f" first) or a list of them; got {type(v).__name__}")
            LearningFilter.from_tf(num, den, 1.0, name)  # validates the polynomials (finite, non-zero, matching)

    def _lead(self) -> int:
        """Samples of future error the filter uses (``max_j deg num_j - deg den_j``)."""
        H = self.H if self.H is not None else LearningFilter.from_tf(self.num, self.den, 1.0)
        return max(H.leads)

    def _more_tags(self) -> dict[str, Any]:
        # causal in the lifted pairing e(i) = dy(i + r) iff the filter leads by at most r samples
        r = self.lifted_.r if self.is_designed else 0
        return {"causal": self._lead() <= r}

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        owner = f"{type(self).__name__}.design"
        H = self.H if self.H is not None else LearningFilter.from_tf(self.num, self.den, lifted.dt, self.name)
        if H.channels != lifted.ny:
            raise DimensionError(
                f"{owner}: the filter has {H.channels} channel(s); the plant has {lifted.ny} output(s) (one channel"
                " per output)"
            )
        if not np.isclose(H.dt, lifted.dt, rtol=1e-12, atol=0.0):
            raise TimeDomainError(f"{owner}: the filter's sampling period {H.dt} differs from the trial's {lifted.dt}")
        self.filter_ = H
