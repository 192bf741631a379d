r"""Gradient learning laws: the adjoint of the model, or the adjoint measured on the plant.

With the lifted trial :math:`e = r - d - G u` (:mod:`workbench.lifted`), the gradient of
:math:`\tfrac12 \|e\|^2` with respect to :math:`u` is :math:`-G^T e`, and the gradient law

.. math:: u_{k+1} = u_k + \beta_k\, G^T e_k, \qquad e_{k+1} = (I - \beta_k G G^T)\, e_k

(Owens, Hätönen and Daley, "Robust monotone gradient-based discrete-time iterative learning control",
Int. J. Robust Nonlinear Control 19 (2009) 634-661; the steepest-descent step in Owens and Hätönen,
"Iterative learning control - an optimization paradigm", Annual Reviews in Control 29 (2005) 57-70).

* A fixed step :math:`\beta` gives :math:`\|I - \beta G G^T\| < 1`, monotone convergence on the model, iff
  :math:`0 < \beta < 2 / \|G\|_2^2` (when :math:`G` is invertible; the eigenvalues of :math:`GG^T` are
  the :math:`\sigma_i^2`). :meth:`Gradient.step_limit` returns that bound.
* The steepest-descent step minimises the next error on the model:
  :math:`\beta_k = \arg\min_\beta \|e_k - \beta G G^T e_k\|^2 = \|G^T e_k\|^2 / \|G G^T e_k\|^2`, so that
  :math:`\|e_{k+1}\|^2 = \|e_k\|^2 - \|G^T e_k\|^4 / \|G G^T e_k\|^2` (monotone, on the model).

**Model-free: the adjoint experiment.** For a SISO LTI plant the lifted :math:`G` is lower-triangular
Toeplitz, :math:`G_{il} = h_{i - l + r}`, and with :math:`J` the flip of the trial
(:math:`(Jv)_i = v_{N-1-i}`), :math:`(JGJ)_{il} = h_{l - i + r} = (G^T)_{il}`:

.. math:: G^T e = J\, G\, J e .

So :math:`G^T e` is *measured*: feed the time-reversed error as the input, :math:`u'(i) = e(N-1-i)` for
:math:`i = 0..N-1` (the input is zero after the trial), record the output on the paired grid
:math:`y'(i + r)`, :math:`i = 0..N-1` (the plant runs :math:`r` samples past the last input), and reverse it:
:math:`(G^T e)(l) = y'(N - 1 - l + r)`. From :math:`x_0 \ne 0` the run also holds the free response
:math:`d`, which one more run with zero input measures and removes: :math:`G^T e = J (y' - d)`. A trial of
:class:`ModelFree` thus costs 2 plant runs (the trial and the adjoint experiment), 3 when :math:`x_0 \ne 0`
(``tags().experiments`` is 1 or 2). The idea is Janssens, Pipeleers and Swevers, "Model-free iterative
learning control for LTI systems and experimental validation on a linear motor test setup" (ACC 2011).
With several inputs or outputs :math:`G^T \ne JGJ` (the blocks :math:`h^T` need one experiment per
input-output pair), so :class:`ModelFree` takes one input and one output.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..exceptions import ArgumentTypeError, CapabilityError, NonFiniteError, OutOfRangeError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from .base import LearningOperator
from .registry import register

__all__ = ["Gradient", "ModelFree", "adjoint_experiment"]

#: Up to this many lifted rows or columns ``N * max(nu, ny)`` the induced norm of G is a dense SVD.
_DENSE_NORM_LIMIT = 2000


def _step(owner: str, step: object, optional: bool) -> None:
    if step is None and optional:
        return
    if isinstance(step, bool) or not isinstance(step, int | float | np.integer | np.floating):
        what = "a positive real number or None (the steepest-descent step)" if optional else "a positive real number"
        raise ArgumentTypeError(f"{owner}: step must be {what}; got {type(step).__name__} {step!r}")
    if not np.isfinite(step):
        raise NonFiniteError(f"{owner}: step must be finite; got {step}")
    if step <= 0:
        raise OutOfRangeError(f"{owner}: step must be > 0; got {step}")


def induced_norm(lifted: LiftedSystem) -> float:
    r""":math:`\|G\|_2` of a lifted trial, or for a long trial of a stable plant its bound :math:`\|G\|_\infty`.

    Short trials (``N max(nu, ny) <= 2000``): the dense SVD. Long trials of a stable plant: the H-infinity
    norm (SLICOT ``AB13DD`` through python-control), :math:`\|G_N\|_2 \le \|G\|_\infty` with equality as
    :math:`N \to \infty` (a step below :math:`2/\|G\|_\infty^2` is then safe for every trial length). Long
    trials of an unstable plant: ARPACK (``svds``) on ``apply``/``apply_adjoint``, no dense ``G``.
    """
    if lifted.N * max(lifted.nu, lifted.ny) <= _DENSE_NORM_LIMIT:
        return float(np.linalg.norm(lifted.G, 2))
    if lifted.plant.is_stable():
        import control as ct

        return float(ct.linfnorm(lifted.plant.to_control(), tol=1e-10)[0])
    import scipy.sparse.linalg as spla

    n_out, n_in = lifted.N * lifted.ny, lifted.N * lifted.nu
    op = spla.LinearOperator((n_out, n_in), dtype=float,
                             matvec=lambda v: lifted.apply(v.reshape(lifted.N, lifted.nu)).ravel(),
                             rmatvec=lambda v: lifted.apply_adjoint(v.reshape(lifted.N, lifted.ny)).ravel())
    return float(spla.svds(op, k=1, return_singular_vectors=False, tol=1e-10)[0])


@register
class Gradient(LearningOperator):
    r"""Gradient ILC on the model, :math:`u_{k+1} = u_k + \beta_k G^T e_k` (Owens, Hätönen and Daley 2009;
    see the module docstring).

    :math:`G^T e` is computed by ``lifted.apply_adjoint`` (the adjoint system run backwards for long
    trials: no dense :math:`G`).

    Parameters
    ----------
    step : float, optional
        The fixed step :math:`\beta > 0` (monotone on the model iff :math:`\beta <` :meth:`step_limit`);
        None: the steepest-descent step :math:`\beta_k = \|G^T e_k\|^2 / \|G G^T e_k\|^2` of each trial,
        which minimises the next error on the model.
    q_filter : LearningFilter, QFilterSpec or python-control transfer function, optional
        The robustness filter: :math:`u_{k+1} = Q(u_k + \beta_k G^T e_k)`.

    Attributes
    ----------
    step_ : float
        The step of the last update.
    """

    _tags = {"causal": False}

    def __init__(self, step: float | None = None, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.step, self.q_filter = step, q_filter
        _step(owner, step, optional=True)
        check_q_filter(owner, q_filter)

    def _more_tags(self) -> dict[str, Any]:
        # a fixed step is the linear law L0 = beta G^T; the steepest-descent step depends on e
        return {"linear": self.step is not None}

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Nothing to compute: the law reads the model's trial (``lifted_``) at each update."""

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        model = self.lifted_
        g = model.apply_adjoint(e)  # G^T e
        if self.step is not None:
            self.step_ = float(self.step)
        else:  # argmin_beta ||e - beta G g||^2 = <e, G g> / ||G g||^2 = ||g||^2 / ||G g||^2
            Gg = model.apply(g)
            den = float(np.vdot(Gg, Gg))
            self.step_ = float(np.vdot(g, g)) / den if den > 0 else 0.0
        return self.step_ * g

    def step_limit(self) -> float:
        r"""The fixed-step bound :math:`2 / \|G\|_2^2` of monotone convergence on the model (for a long trial of
        a stable model :math:`2 / \|G\|_\infty^2`, slightly smaller: see :func:`induced_norm`)."""
        return 2.0 / induced_norm(self._check_designed("step_limit")) ** 2

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        r"""``(beta G^T, None)`` for a fixed step (the dense :math:`G` of the model's trial)."""
        lifted = self._check_designed("lifted_matrices")
        if self.step is None:
            raise CapabilityError(f"{type(self).__name__}: the steepest-descent step depends on the error (step=None):"
                                  " the update is not linear in e (tags().linear is False); give a fixed step")
        return float(self.step) * lifted.G.T, None


def adjoint_experiment(experiment: Callable[[np.ndarray], np.ndarray], e: np.ndarray,
                       free_response: np.ndarray | None = None) -> np.ndarray:
    r""":math:`G^T e` of a SISO LTI plant measured by one run: :math:`J (y' - d)` with
    :math:`y' = ` ``experiment(J e)`` (module docstring); ``free_response`` is :math:`d` (None: zero)."""
    y = np.asarray(experiment(np.ascontiguousarray(e[::-1])), dtype=float)
    if free_response is not None:
        y = y - free_response
    return y[::-1].copy()


@register
class ModelFree(LearningOperator):
    r"""Model-free gradient ILC: :math:`u_{k+1} = u_k + \beta\, G^T e_k` with :math:`G^T e_k` **measured** on
    the plant by the adjoint experiment :math:`J G J e_k` (Janssens, Pipeleers and Swevers 2011; module
    docstring). It needs no model: the trial it is designed on gives only the sizes and whether
    :math:`x_0 \ne 0`.

    Every update runs the plant through ``update(u, e, experiment=...)``: once with the reversed error,
    and once more with zero input when :math:`x_0 \ne 0` (the free response, removed). A trial costs
    ``1 + tags().experiments`` plant runs: 2, or 3 from :math:`x_0 \ne 0`. One input and one output only.

    Parameters
    ----------
    step : float
        The step :math:`\beta > 0`; on the plant :math:`G` the error map is :math:`I - \beta G G^T`,
        monotone iff :math:`\beta < 2 / \|G\|_2^2` (of the plant, unknown to the law: a bound from a rough
        model or an experiment).
    q_filter : LearningFilter, QFilterSpec or python-control transfer function, optional
        The robustness filter: :math:`u_{k+1} = Q(u_k + \beta G^T e_k)`.

    Attributes
    ----------
    gradient_ : ndarray
        The measured :math:`G^T e_k` of the last update, ``(N, 1)``.
    """

    # linear in e on an LTI plant, but the matrix is the plant's (measured, not known to the law)
    _tags = {"linear": False, "causal": False, "multi_input": False, "multi_output": False}
    _width_note = (": the time-reversed experiment measures G^T e for one input and one output (a MIMO plant needs"
                   " one experiment per input-output pair)")

    def __init__(self, step: float, q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.step, self.q_filter = step, q_filter
        _step(owner, step, optional=False)
        check_q_filter(owner, q_filter)

    def _more_tags(self) -> dict[str, Any]:
        free = self.is_designed and bool(np.any(self.lifted_.x0))
        return {"experiments": 2 if free else 1}

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """Only the trial's sizes (checked by the template) and its initial state are used."""

    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray],
                experiment: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
        assert experiment is not None  # the template passes it (tags().experiments > 0)
        d = experiment(np.zeros_like(u)) if np.any(self.lifted_.x0) else None
        self.gradient_ = adjoint_experiment(experiment, e, d)
        return u + float(self.step) * self.gradient_
