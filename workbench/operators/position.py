r"""Suzuki et al.'s position-only learning operator: the inverse of the position channel of the design model.

For the sampled servo around the design model :math:`G'` (outputs angle and velocity over the common
denominator :math:`d_g(z)`, position numerator :math:`g_1(z)`),

.. math:: H(z) = \frac{d_g(z)}{g_1(z)} = \frac{(z - d_1)(z - d_2)}{e_0 (z - e_1)} \qquad \text{(eq. (21))},

which leads the position error by the relative degree of :math:`g_1 / d_g` (one sample for the servo).
:math:`H G' = 1` on the model's position channel; on the true joint the criterion
:math:`\sup_\omega |1 - H G| < 1` (eq. (15)) decides. Its poles are the zeros of :math:`g_1`, so at
small sampling periods, where a sampling zero leaves the unit circle, :math:`H` is unstable: the
paper's eqs. (16)-(17), and the reason for the position + velocity operators of
:mod:`workbench.operators.bezout`. (``/work/shared/papers/README.md``: the zeros :math:`d_1, d_2` of
eq. (21) depend on the unprinted gains ``Kp, Kv``, backed out of Table 3.)
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ArgumentTypeError, DimensionError, TimeDomainError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from ..plants import Plant, as_plant, is_plant_like
from .base import FilterLaw
from .bezout import channel_polynomials
from .registry import register

__all__ = ["PositionInverse", "position_inverse_filter"]


def position_inverse_filter(model: Plant, name: str = "position (inverse of G')") -> LearningFilter:
    r"""Eq. (21), :math:`H = d_g / g_1`: the inverse of the first output (the position) of a sampled
    single-input model, as a one-channel :class:`~workbench.filters.LearningFilter`."""
    owner = "position_inverse_filter"
    if not isinstance(model, Plant):
        raise ArgumentTypeError(f"{owner}: model must be a Plant; got {type(model).__name__}")
    dt = model.require_discrete(owner)
    nums, d_g = channel_polynomials(model)
    return LearningFilter.from_tf(d_g, nums[0], dt, name=name)


@register
class PositionInverse(FilterLaw):
    r"""Eq. (21): :math:`u_{k+1} = u_k + H\, e_{k,\mathrm{position}}` with :math:`H = d_g / g_1`, the inverse
    of the position channel of the design model (see the module docstring).

    Parameters
    ----------
    model : Plant, optional
        The sampled design model :math:`G'` with one input, position first (a two-output model's first
        output is the position); by default the trial's plant.

    Notes
    -----
    The trial's output 0 is the position; on a trial with more outputs (position and velocity) the law
    uses the position error only.

    Attributes
    ----------
    filter_ : LearningFilter
        :math:`H(z)` (one channel: the position error).
    """


    def __init__(self, model: Plant | None = None, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        self.model, self.q_filter = model, q_filter
        check_q_filter(type(self).__name__, q_filter)
        if model is not None and not is_plant_like(model):
            raise ArgumentTypeError(f"{type(self).__name__}: model must be a Plant, a python-control LTI system or"
                                    f" None; got {type(model).__name__}")

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        owner = f"{type(self).__name__}.design"
        model = lifted.plant if self.model is None else as_plant(self.model, owner=owner, argument="model")
        if model.nu != 1:
            raise DimensionError(f"{owner}: the model needs one input; got {model.nu}")
        if not np.isclose(model.require_discrete(owner), lifted.dt, rtol=1e-12, atol=0.0):
            raise TimeDomainError(f"{owner}: the model's sampling period {model.dt} differs from the trial's {lifted.dt}")
        self.filter_ = position_inverse_filter(model)

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        """``(L0, None)``: ``filter_.lifted(N, shift=r)`` on the position columns, zero on the others."""
        lifted = self._check_designed("lifted_matrices")
        if "L0" not in self._cache:
            N, ny = lifted.N, lifted.ny
            L0 = np.zeros((N, N * ny))
            L0[:, 0::ny] = self.filter_.lifted(N, shift=lifted.r)  # sample-major columns: position is j = 0
            self._cache["L0"] = L0
        return self._cache["L0"], None

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        return self.filter_.apply(e[:, :1], shift=self.lifted_.r)
