r"""Inverse-based learning: the lifted model inverse and its regularised, constrained forms.

With the lifted model :math:`\hat G` of the trial (square and invertible for one input and one
output, :mod:`workbench.lifted`), the inverse law

.. math:: u_{k+1} = Q_f\big(u_k + \gamma\, \hat G^{-1} e_k\big)

gives :math:`e_{k+1} = (1 - \gamma) e_k` on the model: dead-beat for :math:`\gamma = 1`. On the
plant :math:`G = (I + \Delta) \hat G` (left multiplicative uncertainty), the error evolves by
:math:`e_{k+1} = (I - \gamma (I + \Delta)) e_k`, so it converges monotonically iff
:math:`\|I - \gamma (I + \Delta)\| < 1` (Harte, Hätönen and Owens, 2005), and the optional
Q-filter :math:`Q_f` (a zero-phase low-pass learning filter) trades the final error for
robustness. For a nonminimum-phase model the lifted inverse grows like :math:`|z_0|^N`
(Wang and Chen's motivation for stable inversion), which :meth:`ModelInverse.design` detects
from the condition number of :math:`\hat G` and reports.

The regularised inverse is the convex least-squares programme

.. math:: \Delta u = \arg\min \|e_k - \hat G \Delta u\|^2 + \rho \|\Delta u\|^2 \quad (+\ \text{constraints}),

i.e. :class:`~workbench.operators.norm_optimal.NormOptimal` with ``Q = 1`` and ``R = rho``,
which is what :class:`ModelInverse` delegates to when ``rho > 0`` or constraints are given.
The frequency-domain inverse, an FIR filter that minimises Suzuki et al.'s criterion, is
:class:`~workbench.operators.optimal_filter.OptimalFilter`.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.linalg.lapack as lapack

from .._validation import as_real_array
from ..convex import KKTCertificate
from ..exceptions import (
    ArgumentError,
    ArgumentTypeError,
    DimensionError,
    InaccurateSolutionWarning,
    OutOfRangeError,
    SolverFailure,
    TimeDomainError,
    WorkbenchError,
)
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem, lift, unvec, vec
from ..plants import Plant, as_plant, is_plant_like
from .base import LearningOperator
from .norm_optimal import BoundsLike, NormOptimal, check_bounds
from .registry import register

__all__ = ["CONDITION_LIMIT", "ModelInverse", "StableInverseLaw", "condition_number"]


def _check_model(owner: str, model: object) -> None:
    if model is not None and not is_plant_like(model):
        raise ArgumentTypeError(
            f"{owner}: model must be a Plant, a python-control LTI system or None; got {type(model).__name__}"
        )


def _scalar(owner: str, name: str, value: object) -> float:
    """A finite real scalar (``ArgumentTypeError`` for a non-number, ``NonFiniteError`` for NaN / inf)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating | np.ndarray):
        raise ArgumentTypeError(f"{owner}: {name} must be a real number; got {type(value).__name__} {value!r}")
    return float(as_real_array(owner, name, value, ndim=0))

#: Above this condition number of the lifted model, the inverse loses more than half of the
#: double-precision digits and :class:`ModelInverse` warns.
CONDITION_LIMIT = 1e8


def condition_number(G: np.ndarray, lower_triangular: bool = False) -> float:
    r"""An estimate of :math:`\kappa_1(G) = \|G\|_1 \|G^{-1}\|_1` (LAPACK ``trcon`` / ``gecon``).

    :math:`O(N^2)` for a lower-triangular ``G``; :math:`O(N^3)` by LU otherwise. ``inf`` for a
    singular matrix.
    """
    if lower_triangular:
        rcond, info = lapack.dtrcon(G, norm="1", uplo="L", diag="N")
    else:
        lu, piv, info = lapack.dgetrf(G)
        if info > 0:
            return float("inf")
        rcond, info = lapack.dgecon(lu, np.abs(G).sum(axis=0).max(), norm="1")
    return float("inf") if rcond == 0.0 else float(1.0 / rcond)


@register
class ModelInverse(LearningOperator):
    r"""The lifted model inverse :math:`u_{k+1} = Q_f(u_k + \gamma \hat G^{-1} e_k)` and its
    regularised form (see the module docstring).

    Parameters
    ----------
    model : Plant, optional
        The model :math:`\hat G`, a sampled plant with the trial's sampling period, inputs,
        outputs and relative degree; by default the plant of the lifted trial.
    rho : float
        Regularisation :math:`\rho \ge 0`; ``rho = 0`` is the exact inverse (one input and one
        output, or square MIMO), ``rho > 0`` the least-squares programme.
    gain : float
        Learning gain :math:`\gamma` of the unconstrained law (``0 < gain``).
    bounds, rate_bounds, output_bounds : optional
        Constraints, as for :class:`NormOptimal` (then ``gain`` must be 1, and no ``q_filter``).
    condition_limit : float
        Warn (``InaccurateSolutionWarning``) when the condition number of :math:`\hat G` exceeds it
        (exact inverse only; ``rho > 0`` regularises it).
    q_filter : LearningFilter, QFilterSpec or python-control transfer function, optional
        :math:`Q_f`, a one-channel (usually zero-phase) filter applied to every input channel of
        :math:`u_k + \Delta u` by the update template, as for every law; ``lifted_matrices`` stay the
        increment's and ``lifted_q()`` is its matrix.

    Attributes
    ----------
    condition_ : float
        1-norm condition number estimate of the lifted model.
    model_lifted_ : LiftedSystem
    inner_ : NormOptimal or None
        The regularised or constrained programme.

    Examples
    --------
    On the plant it inverts, the exact inverse removes the error in one trial. On a true plant with 20 %
    more gain and ``gain=0.5``, the error map is :math:`I - 0.5 \cdot 1.2\, I`: spectral radius and induced
    norm are both :math:`|1 - 0.6| = 0.4`.

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> ref = np.sin(np.pi * trial.t_output / 5)[:, None] ** 2
    >>> law = wb.ModelInverse().design(trial)
    >>> u = law.update(np.zeros((50, 1)), ref - trial.response(np.zeros((50, 1))))
    >>> print(np.abs(ref - trial.response(u)).max() < 1e-12)
    True
    >>> true = wb.lift(wb.Plant.from_tf([1.2], [1.0, 1.0]).discretize(0.1), N=50)
    >>> detuned = wb.ModelInverse(model=plant, gain=0.5).design(true)
    >>> crit = wb.lifted_criteria(true.G, *detuned.lifted_matrices())
    >>> print(f"{crit.spectral_radius:.4f} {crit.induced_norm:.4f}")
    0.4000 0.4000
    """

    def __init__(self, model: Plant | None = None, rho: float = 0.0, gain: float = 1.0,
                 bounds: BoundsLike = None, rate_bounds: BoundsLike = None,
                 output_bounds: BoundsLike = None, solver: str = "CLARABEL",
                 condition_limit: float = CONDITION_LIMIT, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.model, self.rho, self.gain, self.q_filter = model, rho, gain, q_filter
        self.bounds, self.rate_bounds, self.output_bounds = bounds, rate_bounds, output_bounds
        self.solver, self.condition_limit = solver, condition_limit
        _check_model(owner, model)
        if _scalar(owner, "rho", rho) < 0:
            raise OutOfRangeError(f"{owner}: rho must be >= 0; got {rho}")
        if _scalar(owner, "gain", gain) <= 0:
            raise OutOfRangeError(f"{owner}: gain must be > 0; got {gain}")
        check_q_filter(owner, q_filter)
        for name, v in (("bounds", bounds), ("rate_bounds", rate_bounds), ("output_bounds", output_bounds)):
            check_bounds(owner, name, v)
        if q_filter is not None and self.constrained:
            raise ArgumentError(f"{owner}: q_filter with constraints: Q(u + du) would leave the set the programme"
                                " keeps u in; give the constraints or the Q-filter")
        if self.constrained and float(gain) != 1.0:
            raise ArgumentError(f"{owner}: with constraints the increment is the programme's optimum; gain must be 1;"
                                f" got {gain}")
        if not isinstance(solver, str):
            raise ArgumentTypeError(f"{owner}: solver must be a cvxpy solver name (a str); got {type(solver).__name__}")
        if isinstance(condition_limit, bool) or not isinstance(condition_limit, int | float | np.integer | np.floating):
            raise ArgumentTypeError(f"{owner}: condition_limit must be a real number (inf: never warn); got"
                                    f" {type(condition_limit).__name__}")
        if not float(condition_limit) > 0:  # NaN fails too
            raise OutOfRangeError(f"{owner}: condition_limit must be > 0 (inf: never warn); got {condition_limit}")

    @property
    def constrained(self) -> bool:
        """True if any constraint is set."""
        return any(c is not None for c in (self.bounds, self.rate_bounds, self.output_bounds))

    @property
    def _exact(self) -> bool:
        return float(self.rho) == 0.0 and not self.constrained

    def _more_tags(self) -> dict[str, Any]:
        # the exact inverse of a block lower-triangular lifted model is block lower triangular
        # (a non-causal q_filter makes the law non-causal: LearningOperator.tags)
        return {"linear": not self.constrained, "constrained": self.constrained, "causal": self._exact,
                "uses_reference": self.output_bounds is not None, "requires_reference": self.output_bounds is not None}

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Lift the model over the trial, check its conditioning and factor (or pose) the inverse."""
        owner = f"{type(self).__name__}.design"
        model = lifted.plant if self.model is None else as_plant(self.model, owner=owner, argument="model")
        if model.dt != lifted.plant.dt:
            raise TimeDomainError(f"{owner}: the model's sampling period {model.dt} differs from the trial's {lifted.dt}")
        if (model.nu, model.ny) != (lifted.nu, lifted.ny):
            raise DimensionError(
                f"{owner}: the model has {model.nu} input(s), {model.ny} output(s); the trial {lifted.nu}, {lifted.ny}"
            )
        if model.relative_degree != lifted.r:
            raise DimensionError(
                f"{owner}: the model's relative degree {model.relative_degree} differs from the plant's {lifted.r};"
                " the lifted error would be paired with the wrong input samples"
            )
        if model is lifted.plant:
            ml = lifted
        elif not np.any(lifted.x0):
            ml = lift(model, lifted.N)  # the model's own state, at rest like the plant's
        elif model.nx == lifted.plant.nx:
            ml = lift(model, lifted.N, lifted.x0)
        else:
            raise DimensionError(
                f"{owner}: the trial starts from x0 != 0 but the model has {model.nx} states, the plant"
                f" {lifted.plant.nx}: the model's initial state is unknown"
            )
        exact = self._exact
        if exact and lifted.nu != lifted.ny:
            raise DimensionError(
                f"{owner}: the exact inverse needs as many inputs as outputs (got {lifted.nu}, {lifted.ny}); use rho > 0"
            )
        if exact and len(set(model.relative_degrees)) > 1:
            raise DimensionError(
                f"{owner}: the model's outputs have different relative degrees {model.relative_degrees}: its lifted"
                " matrix is singular (an output sees the input a sample later than the pairing assumes); use rho > 0"
            )
        G = ml.G
        siso = lifted.nu == lifted.ny == 1
        self.condition_ = condition_number(G, lower_triangular=siso)
        limit = float(self.condition_limit)
        if exact and not np.isfinite(self.condition_):
            raise SolverFailure(f"{owner}: the lifted model is singular (condition number inf); use rho > 0")
        if exact and self.condition_ > limit:  # the regularised forms are well posed
            warnings.warn(
                f"{owner}: the lifted model{' ' + model.name if model.name else ''} over N = {lifted.N} samples has"
                f" condition number"
                f" {self.condition_:.3g} (> {limit:.0e}): its inverse amplifies rounding errors by that"
                " factor (a zero outside the unit circle makes it grow like |z0|^N); use rho > 0, a shorter trial"
                " or stable inversion", InaccurateSolutionWarning, stacklevel=3,
            )
        self.model_lifted_ = ml
        self.inner_: NormOptimal | None = None
        self._lu = None
        if exact:
            self._lu = None if siso else sla.lu_factor(G)
        else:
            self.inner_ = NormOptimal(Q=1.0, R=float(self.rho), bounds=self.bounds,
                                      rate_bounds=self.rate_bounds, output_bounds=self.output_bounds,
                                      solver=self.solver)
            self.inner_.design(ml, reference=reference)

    def _inverse_increment(self, u: np.ndarray, e: np.ndarray) -> np.ndarray:
        """:math:`\\gamma \\hat G^{-1} e` (or the programme's optimum) as an ``(N, nu)`` signal."""
        gain = float(self.gain)
        if self.inner_ is not None:
            return gain * (self.inner_.update(u, e) - u)  # gain is 1 with constraints
        G = self.model_lifted_.G
        ev = vec(e)
        du = sla.solve_triangular(G, ev, lower=True) if self._lu is None else sla.lu_solve(self._lu, ev)
        return gain * unvec(du, self.lifted_.nu)

    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray]) -> np.ndarray:
        """:math:`u_k + \\Delta u` (the template applies :math:`Q_f`); see the class docstring."""
        return u + self._inverse_increment(u, e)

    @property
    def certificate_(self) -> KKTCertificate:
        """The KKT certificate of the last programme solve (regularised or constrained form only)."""
        if self.inner_ is None:
            raise WorkbenchError(f"{type(self).__name__}: the exact inverse is a triangular solve; it has no certificate")
        return self.inner_.certificate_

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        r"""``(L0, None)`` with :math:`L_0 = \gamma \hat G^{-1}` or :math:`(\hat G^T \hat G + \rho I)^{-1} \hat G^T`."""
        self._check_designed("lifted_matrices")
        if self.inner_ is not None:
            L0, _ = self.inner_.lifted_matrices()
            return float(self.gain) * L0, None
        G = self.model_lifted_.G
        eye = np.eye(G.shape[0])
        inv = sla.solve_triangular(G, eye, lower=True) if self._lu is None else sla.lu_solve(self._lu, eye)
        return float(self.gain) * inv, None


@register
class StableInverseLaw(LearningOperator):
    r"""Stable inversion as a learning law for a sampled plant (Wang and Chen's eq. (19) in discrete time):

    .. math:: u_{k+1} = u_k + \gamma\, \hat H e_k,

    with :math:`\hat H e` the bounded inverse of the model
    (:func:`workbench.inversion.stable_inverse_discrete`: zeros inside the unit circle forward, those
    outside backward). The inverse of a nonminimum-phase model needs input *before* the error it
    corrects (pre-actuation); within a trial that starts at sample 0 the part before 0 is lost, so
    on a nonminimum-phase model this law converges to a floor unless the trial is started early (the
    report ``wang_chen`` measures it), whereas the exact lifted inverse (:class:`ModelInverse`)
    diverges numerically. The pre-actuation dropped at the last update is ``dropped_``.
    """

    _tags = {"multi_input": False, "multi_output": False}

    def _more_tags(self) -> dict[str, Any]:
        # without zeros outside the unit circle the stable inverse runs forward only: no pre-actuation, causal
        if not self.is_designed:
            return {"causal": False}
        zeros = self._model.zeros().per_output[0]
        return {"causal": bool(zeros.size == 0 or np.max(np.abs(zeros)) < 1.0)}

    def __init__(self, model: Plant | None = None, gain: float = 1.0,
                 q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.model, self.gain, self.q_filter = model, gain, q_filter
        _check_model(owner, model)
        check_q_filter(owner, q_filter)
        if _scalar(owner, "gain", gain) <= 0:
            raise OutOfRangeError(f"{owner}: gain must be > 0; got {gain}")

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        owner = f"{type(self).__name__}.design"
        model = lifted.plant if self.model is None else as_plant(self.model, owner=owner, argument="model")
        if model.nu != 1 or model.ny != 1:
            raise DimensionError(f"{owner}: the model must have one input and one output; got {model.nu}, {model.ny}")
        if model.dt != lifted.plant.dt:
            raise TimeDomainError(f"{owner}: the model's sampling period {model.dt} differs from the trial's {lifted.dt}")
        if model.relative_degree != lifted.r:
            raise DimensionError(f"{owner}: the model's relative degree {model.relative_degree} differs from the"
                                 f" trial's {lifted.r}")
        self._model = model

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        """:math:`\\gamma \\hat H e` over the trial; the pre-actuation before sample 0 is dropped (``dropped_``)."""
        from ..inversion import stable_inverse_discrete

        N = self.lifted_.N
        res = stable_inverse_discrete(self._model, e[:, 0])
        i0 = int(round(-res.t[0] / self.lifted_.dt))  # samples of pre-actuation
        du = res.u[i0:i0 + N]
        self.dropped_ = float(np.max(np.abs(res.u[:i0]))) if i0 else 0.0
        return float(self.gain) * du[:, None]

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        """The update is linear in ``e``: its matrix, column by column (``N`` inverses)."""
        lifted = self._check_designed("lifted_matrices")
        N = lifted.N
        eye = np.eye(N)
        return np.column_stack([self._increment(eye[:, [j]], None)[:, 0] for j in range(N)]), None
