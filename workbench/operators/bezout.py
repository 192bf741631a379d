r"""Position + velocity learning operators for a single-input two-output joint (Suzuki et al., section 4).

With the position and velocity errors both available, the plant is

.. math:: G(z) = \frac{g_n(z)}{d_g(z)} \begin{pmatrix} g_1(z) \\ g_2(z) \end{pmatrix} \quad \text{(eq. (22))},

and a row :math:`H = (h_1, h_2)/d_h` gives the learning gain

.. math:: H G = \frac{g_n\,(h_1 g_1 + h_2 g_2)}{d_h\, d_g} = \frac{g_n\, a}{d_h\, d_g} \quad \text{(eqs. (24)-(26))}.

When :math:`g_1, g_2` are coprime, the Bezout identity :math:`h_1 g_1 + h_2 g_2 = a` has a solution for
every :math:`a(z)`, so the zeros of :math:`H G` can be put anywhere, and an unstable zero of the
position channel no longer blocks learning (compare eqs. (16)-(17)).

Two designs:

- :func:`bezout_operator`: the user gives the zeros of :math:`a` (or leaves the default
  :math:`a = d_g`, the exact inverse of the model through both outputs); :math:`d_h = 1`, so
  :math:`H` is polynomial (a non-causal FIR filter).
- :func:`pseudo_inverse_operator`: eq. (28), :math:`H = B_m^{+}(zI - A_m) C^{-1}` with
  :math:`B_m^{+} = (B_m^T B_m)^{-1} B_m^T` (the ``+`` lost in the OCR) for a two-state model
  :math:`(A_m, B_m, C)` with :math:`C` invertible; then :math:`H G_m = 1`.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import positive_int
from ..exceptions import ArgumentTypeError, DimensionError, NonFiniteError, OutOfRangeError, TimeDomainError
from ..filters import LearningFilter, QFilterSpec, check_q_filter
from ..lifted import LiftedSystem
from ..plants import Plant, as_plant, is_plant_like
from .base import FilterLaw
from .registry import register

__all__ = [
    "BezoutOperator", "OptimalBezoutOperator", "PositionVelocityDesign", "PseudoInverseOperator",
    "bezout_operator", "channel_polynomials", "model_polynomials", "optimal_bezout_operator",
    "pseudo_inverse_operator",
]


@dataclass(frozen=True, eq=False)
class PositionVelocityDesign:
    """A position + velocity learning operator and how it was made.

    Attributes
    ----------
    filter : LearningFilter
        The row ``H = (h1, h2) / d_h`` for ``learning_criterion``.
    h1, h2, d_h : ndarray
        Polynomials in ``z``, highest power first.
    a : ndarray or None
        The Bezout right-hand side ``h1 g1 + h2 g2`` (eq. (25)); ``None`` for the pseudo-inverse.
    a_zeros : ndarray or None
        Its zeros: the zeros of ``H G`` on the model (eq. (26)).
    method : str
        ``"bezout"`` or ``"pseudo_inverse"``.
    """

    filter: LearningFilter
    h1: np.ndarray
    h2: np.ndarray
    d_h: np.ndarray
    a: np.ndarray | None
    a_zeros: np.ndarray | None
    method: str


def _check_simo(model: Plant, owner: str) -> float:
    dt = model.require_discrete(owner)
    if model.nu != 1 or model.ny != 2:
        raise DimensionError(
            f"{owner}: needs a model with one input and two outputs (position, velocity); got"
            f" {model.nu} input(s) and {model.ny} output(s)"
        )
    return dt


def model_polynomials(model: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""``(g1, g2, d_g)``: numerators of both outputs over the common denominator :math:`\det(zI - A)`.

    Computed in state space: :math:`g_j(z) = \det(zI - A + b c_j) - \det(zI - A)` for strictly
    proper channels (plus :math:`D_j \det(zI - A)`), which avoids a transfer-function conversion.
    """
    if model.ny < 2:
        raise DimensionError(f"model_polynomials: the model needs two outputs (position, velocity); got {model.ny}")
    nums, d = channel_polynomials(model)
    return nums[0], nums[1], d


def channel_polynomials(model: Plant) -> tuple[list[np.ndarray], np.ndarray]:
    r"""``([g_1, ..., g_ny], d_g)``: the numerator of every output of a single-input model over
    :math:`d_g(z) = \det(zI - A)` (see :func:`model_polynomials`)."""
    if model.nu != 1:
        raise DimensionError(f"channel_polynomials: the model needs one input; got {model.nu}")
    A, b = model.A, model.B
    d = np.real(np.poly(A)) if model.nx else np.ones(1)
    nums = []
    for j in range(model.ny):
        c = model.C[j : j + 1]
        g = np.real(np.poly(A - b @ c)) - d  # det(zI - A + b c) - det(zI - A) = c adj(zI - A) b
        g = g + model.D[j, 0] * d
        nums.append(np.trim_zeros(np.where(np.abs(g) > 1e-13 * np.max(np.abs(g)), g, 0.0), "f"))
    return nums, d


def bezout_operator(
    model: Plant, a_zeros=None, evaluate_on: list[Plant] | None = None, name: str = "position+velocity (Bezout)"
) -> PositionVelocityDesign:
    r"""Solve :math:`h_1 g_1 + h_2 g_2 = a` (eq. (25)) for the model and return :math:`H = (h_1, h_2)`.

    Parameters
    ----------
    model : Plant
        Sampled, one input, outputs (position, velocity), with coprime numerators.
    a_zeros : array_like, optional
        The zeros of :math:`a(z)` (real, or complex in conjugate pairs), at most ``deg d_g`` of
        them. :math:`a` is scaled so that :math:`a(1) = d_g(1)`: unit learning gain at zero
        frequency on the model.
    evaluate_on : list of Plant, optional
        Without ``a_zeros``: choose :math:`a` (and the free parameter of the Bezout family) to
        minimise the criterion over these plants (:func:`optimal_bezout_operator`).

    Notes
    -----
    Without either, :math:`a = d_g`: :math:`H G = 1` on the model, which minimises the criterion
    there (to zero).
    """
    if a_zeros is None and evaluate_on:
        return optimal_bezout_operator(model, evaluate_on, name=name)
    from ..polynomials import bezout, poly_from_roots

    dt = _check_simo(model, "bezout_operator")
    g1, g2, d_g = model_polynomials(model)
    if a_zeros is None:
        a = d_g.copy()
        zeros = np.roots(a)
    else:
        zeros = np.atleast_1d(np.asarray(a_zeros, dtype=complex))
        if zeros.size > d_g.size - 1:
            raise DimensionError(
                f"bezout_operator: at most {d_g.size - 1} zeros of a(z) (the degree of d_g) keep H G"
                f" proper; got {zeros.size}"
            )
        a = poly_from_roots(zeros)
        a1 = np.polyval(a, 1.0)
        if abs(a1) < 1e-12 * np.max(np.abs(a)):
            raise DimensionError("bezout_operator: a zero of a(z) at z = 1 leaves no learning at zero frequency")
        a = a * (np.polyval(d_g, 1.0) / a1)
    h1, h2 = bezout(g1, g2, a)
    filt = LearningFilter.from_tf([h1, h2], [np.ones(1), np.ones(1)], dt, name=name)
    return PositionVelocityDesign(filt, np.asarray(h1), np.asarray(h2), np.ones(1), a, zeros, "bezout")


def pseudo_inverse_operator(model: Plant, name: str = "position+velocity (pseudo-inverse)") -> PositionVelocityDesign:
    r"""Eq. (28): :math:`H(z) = B_m^{+} (zI - A_m) C^{-1}`, :math:`B_m^{+} = (B_m^T B_m)^{-1} B_m^T`.

    ``model`` has two states and outputs with an invertible ``C`` (angle and velocity measured).
    Row entries are first-order polynomials, eq. (29): :math:`H = (g_0 (z - g_1),\ g_2 (z - g_3))`
    when the second channel is written the same way.
    """
    dt = _check_simo(model, "pseudo_inverse_operator")
    if model.nx != 2 or abs(np.linalg.det(model.C)) < 1e-14 * max(np.linalg.norm(model.C) ** 2, 1e-300):
        raise DimensionError(
            "pseudo_inverse_operator: needs a two-state model with an invertible C (eq. (28));"
            f" got {model.nx} states"
        )
    Bp = np.linalg.pinv(model.B)  # (B^T B)^-1 B^T, 1 x 2
    Ci = np.linalg.inv(model.C)
    # H(z) = Bp (z I - A) Ci = z (Bp Ci) - Bp A Ci
    lead_coef = (Bp @ Ci)[0]
    const = (Bp @ model.A @ Ci)[0]
    h1 = np.array([lead_coef[0], -const[0]])
    h2 = np.array([lead_coef[1], -const[1]])
    filt = LearningFilter.from_tf([h1, h2], [np.ones(1), np.ones(1)], dt, name=name)
    return PositionVelocityDesign(filt, h1, h2, np.ones(1), None, None, "pseudo_inverse")


def optimal_bezout_operator(
    model: Plant,
    evaluate_on: list[Plant],
    n_grid: int = 2048,
    q_degree: int = 0,
    name: str = "position+velocity (Bezout, optimised)",
) -> PositionVelocityDesign:
    r"""The Bezout operator whose :math:`a(z)` and free parameter minimise the criterion over plants.

    Every solution of eq. (25) is :math:`(h_1 + q g_2,\ h_2 - q g_1)` for the minimal one and a
    polynomial :math:`q` (Wolovich, 1974); on the model all give the same :math:`H G = a / d_g`, on
    another plant they do not. :math:`a` keeps the degree of :math:`d_g` and :math:`a(1) = d_g(1)`,
    :math:`a = d_g + \sum_{k=1}^{m} \theta_k (z^k - 1)`; :math:`q` has degree ``q_degree``. The
    objective is :math:`\max_{P} \sup_\omega |1 - H P|` over ``evaluate_on`` on ``n_grid``
    frequencies, minimised by Nelder-Mead from :math:`a = d_g` with :math:`q = 0` and, for a
    two-state model, also from the pseudo-inverse of eq. (28) (itself a member of the family).
    Check the result with :func:`workbench.stability.learning_criterion`.
    """
    import scipy.optimize as opt

    from ..polynomials import diophantine

    dt = _check_simo(model, "optimal_bezout_operator")
    if not evaluate_on:
        raise DimensionError("optimal_bezout_operator: evaluate_on needs at least one plant")
    for P in evaluate_on:
        if P.nu != 1 or P.ny != 2 or P.dt != dt:
            raise DimensionError(
                f"optimal_bezout_operator: every plant of evaluate_on needs one input, two outputs and"
                f" dt={dt}; got {P!r}"
            )
    g1, g2, d_g = model_polynomials(model)
    m = d_g.size - 1
    nq = int(q_degree) + 1
    scale = np.max(np.abs(d_g))
    q_scale = max(np.max(np.abs(d_g)) / max(np.max(np.abs(g1)), np.max(np.abs(g2))), 1e-300)
    # (h1, h2) is linear in (a, q): solve eq. (25) once per basis polynomial, then superpose.
    #   a = d_g + scale sum_k x_k (z^k - 1),   q = q_scale sum_j x_(m+j) z^(nq-1-j)
    cols1, cols2 = [], []
    for k in range(m + 1):
        a_k = d_g if k == 0 else scale * np.concatenate([[1.0], np.zeros(k - 1), [-1.0]])
        sol = diophantine(g1, g2, a_k)
        cols1.append(sol.h1)
        cols2.append(sol.h2)
    for j in range(nq):
        z_j = q_scale * np.concatenate([[1.0], np.zeros(nq - 1 - j)])
        cols1.append(np.polymul(z_j, g2))
        cols2.append(-np.polymul(z_j, g1))

    def columns(cols):
        width = max(c.size for c in cols)
        return np.stack([np.concatenate([np.zeros(width - c.size), c]) for c in cols], axis=1)

    M1, M2 = columns(cols1), columns(cols2)  # h_i(x) = M_i @ [1, x]
    w = np.linspace(0.0, np.pi / dt, n_grid)
    z = np.exp(1j * w * dt)
    V1, V2 = np.vander(z, M1.shape[0]) @ M1, np.vander(z, M2.shape[0]) @ M2
    responses = [P.frequency_response(w)[:, :, 0] for P in evaluate_on]  # fixed: computed once

    def objective(x):
        c = np.concatenate([[1.0], x])
        h1w, h2w = V1 @ c, V2 @ c
        return max(float(np.max(np.abs(1.0 - h1w * G[:, 0] - h2w * G[:, 1]))) for G in responses)

    starts = [np.zeros(m + nq)]
    if model.nx == 2:
        try:
            pinv = pseudo_inverse_operator(model)
        except DimensionError:  # C not invertible: no pseudo-inverse start
            pinv = None
        if pinv is not None:
            # eq. (28) is a member of the family: h2_pinv = h2_min - q g1  =>  q = (h2_min - h2_pinv) / g1
            q, _ = np.polydiv(np.polysub(cols2[0], pinv.h2), g1)
            x0 = np.zeros(m + nq)
            x0[m + nq - min(nq, q.size):] = (q / q_scale)[-nq:]
            starts.append(x0)
    best_x, best_f = starts[0], objective(starts[0])
    for x0 in starts:
        res = opt.minimize(objective, x0, method="Nelder-Mead",
                           options={"xatol": 1e-10, "fatol": 1e-10, "maxiter": 4000})
        for x, f in ((x0, objective(x0)), (res.x, float(res.fun))):
            if f < best_f:
                best_x, best_f = x, f
    c = np.concatenate([[1.0], best_x])
    h1, h2 = M1 @ c, M2 @ c
    a = d_g + scale * sum(best_x[k - 1] * np.concatenate([np.zeros(m - k), [1.0], np.zeros(k - 1), [-1.0]])
                          for k in range(1, m + 1))
    filt = LearningFilter.from_tf([h1, h2], [np.ones(1), np.ones(1)], dt, name=name)
    return PositionVelocityDesign(filt, filt.num[0].copy(), filt.num[1].copy(), np.ones(1), a, np.roots(a), "bezout")


# --------------------------------------------------------------------------- the operators


def _check_model(owner: str, model: object) -> None:
    if model is not None and not is_plant_like(model):
        raise ArgumentTypeError(f"{owner}: model must be a Plant, a python-control LTI system or None (the trial's"
                                f" plant); got {type(model).__name__}")


def _check_name(owner: str, name: object) -> None:
    if not isinstance(name, str):
        raise ArgumentTypeError(f"{owner}: name must be a str; got {type(name).__name__}")


class _PositionVelocityOperator(FilterLaw):
    r"""A row :math:`H = (h_1, h_2)` on the position and velocity errors of a single-input two-output joint,
    :math:`u_{k+1} = u_k + h_1 e_{k,1} + h_2 e_{k,2}` (eq. (23)); ``filter_`` is the row and ``design_`` the
    :class:`PositionVelocityDesign`. The model is ``model`` or the trial's plant."""

    def _model(self, lifted: LiftedSystem) -> Plant:
        owner = f"{type(self).__name__}.design"
        if lifted.nu != 1 or lifted.ny != 2:
            raise DimensionError(f"{owner}: the trial needs one input and two outputs (position, velocity); got"
                                 f" {lifted.nu} input(s), {lifted.ny} output(s)")
        model = lifted.plant if self.model is None else as_plant(self.model, owner=owner, argument="model")
        if not np.isclose(model.require_discrete(owner), lifted.dt, rtol=1e-12, atol=0.0):
            raise TimeDomainError(f"{owner}: the model's sampling period {model.dt} differs from the trial's {lifted.dt}")
        return model

    @abstractmethod
    def _make(self, model: Plant, lifted: LiftedSystem) -> PositionVelocityDesign:
        """The design for ``model`` (and, where the law needs it, the trial)."""

    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        self.design_ = self._make(self._model(lifted), lifted)
        self.filter_ = self.design_.filter


@register
class BezoutOperator(_PositionVelocityOperator):
    r"""Suzuki et al.'s position + velocity operator with the zeros of :math:`H G` placed: the solution of
    :math:`h_1 g_1 + h_2 g_2 = a` (eq. (25)) for :math:`a(z)` with the zeros ``a_zeros`` (or :math:`a = d_g`,
    :math:`H G = 1` on the model), by :func:`bezout_operator`.

    Parameters
    ----------
    model : Plant, optional
        The design model (one input, outputs position and velocity); by default the trial's plant.
    a_zeros : sequence of float or complex, optional
        The zeros of :math:`a(z)` (at most ``deg d_g``, complex ones in conjugate pairs).
    name : str
        The filter's name.
    """

    def __init__(self, model: Plant | None = None, a_zeros: Sequence[float] | np.ndarray | None = None,
                 name: str = "position+velocity (Bezout)", q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.model, self.a_zeros, self.name, self.q_filter = model, a_zeros, name, q_filter
        check_q_filter(owner, q_filter)
        _check_model(owner, model)
        _check_name(owner, name)
        if a_zeros is not None:
            if isinstance(a_zeros, str) or not isinstance(a_zeros, Sequence | np.ndarray):
                raise ArgumentTypeError(f"{owner}: a_zeros must be a sequence of zeros; got {type(a_zeros).__name__}")
            z = np.asarray(a_zeros)
            if z.ndim != 1 or not np.issubdtype(z.dtype, np.number) or np.issubdtype(z.dtype, np.bool_):
                raise ArgumentTypeError(f"{owner}: a_zeros must be a 1-D sequence of real or complex numbers; got"
                                        f" {a_zeros!r}")
            if not np.all(np.isfinite(z)):
                raise NonFiniteError(f"{owner}: a_zeros must be finite; got {a_zeros!r}")

    def _make(self, model: Plant, lifted: LiftedSystem) -> PositionVelocityDesign:
        return bezout_operator(model, a_zeros=self.a_zeros, name=self.name)


@register
class OptimalBezoutOperator(_PositionVelocityOperator):
    r"""The Bezout operator whose :math:`a(z)` and free parameter minimise
    :math:`\max_P \sup_\omega |1 - H P|` over plants (:func:`optimal_bezout_operator`).

    Parameters
    ----------
    model : Plant, optional
        The design model; by default the trial's plant.
    evaluate_on : sequence of Plant, optional
        The plants of the criterion; by default the trial's plant.
    n_grid, q_degree : int
        Frequencies of the criterion, degree of the free polynomial :math:`q`.
    name : str
        The filter's name.
    """

    def __init__(self, model: Plant | None = None, evaluate_on: Sequence[Plant] | None = None, n_grid: int = 2048,
                 q_degree: int = 0, name: str = "position+velocity (Bezout, optimised)",
                 q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.model, self.evaluate_on, self.n_grid, self.q_degree, self.name = model, evaluate_on, n_grid, q_degree, name
        self.q_filter = q_filter
        check_q_filter(owner, q_filter)
        _check_model(owner, model)
        _check_name(owner, name)
        if evaluate_on is not None:
            if isinstance(evaluate_on, Plant) or not isinstance(evaluate_on, Sequence):
                raise ArgumentTypeError(f"{owner}: evaluate_on must be a sequence of Plant; got"
                                        f" {type(evaluate_on).__name__}")
            for k, P in enumerate(evaluate_on):
                if not isinstance(P, Plant):
                    raise ArgumentTypeError(f"{owner}: evaluate_on[{k}] must be a Plant; got {type(P).__name__}")
            if not evaluate_on:
                raise DimensionError(f"{owner}: evaluate_on needs at least one plant (or None: the trial's plant)")
        if positive_int(owner, "n_grid", n_grid) < 2:
            raise OutOfRangeError(f"{owner}: n_grid must be >= 2; got {n_grid}")
        if isinstance(q_degree, bool) or not isinstance(q_degree, int | np.integer):
            raise ArgumentTypeError(f"{owner}: q_degree must be a non-negative integer; got {type(q_degree).__name__}")
        if q_degree < 0:
            raise OutOfRangeError(f"{owner}: q_degree must be >= 0; got {q_degree}")

    def _make(self, model: Plant, lifted: LiftedSystem) -> PositionVelocityDesign:
        plants = [lifted.plant] if self.evaluate_on is None else list(self.evaluate_on)
        return optimal_bezout_operator(model, plants, n_grid=int(self.n_grid), q_degree=int(self.q_degree),
                                       name=self.name)


@register
class PseudoInverseOperator(_PositionVelocityOperator):
    r"""Eq. (28): :math:`H(z) = B_m^{+} (zI - A_m) C^{-1}` for a two-state model with invertible :math:`C`
    (:func:`pseudo_inverse_operator`); :math:`H G_m = 1`.

    Parameters
    ----------
    model : Plant, optional
        The two-state design model; by default the trial's plant.
    name : str
        The filter's name.
    """

    def __init__(self, model: Plant | None = None, name: str = "position+velocity (pseudo-inverse)",
                 q_filter: LearningFilter | QFilterSpec | None = None) -> None:
        owner = type(self).__name__
        self.model, self.name, self.q_filter = model, name, q_filter
        check_q_filter(owner, q_filter)
        _check_model(owner, model)
        _check_name(owner, name)

    def _make(self, model: Plant, lifted: LiftedSystem) -> PositionVelocityDesign:
        return pseudo_inverse_operator(model, name=self.name)
