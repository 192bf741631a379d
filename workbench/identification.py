r"""Least-squares identification between trials: Wang and Chen, section 3.3 (eqs. (31)-(35)).

Source: X. Z. Wang and D. J. Chen, *Adaptive Learning Control for Nonminimum Phase Systems*
(``shared/papers/004_b2106ca974801572.txt``), for the plant class :math:`\Sigma_2`

.. math::

    \dot x_1 = x_2,\ \dots,\ \dot x_{n-1} = x_n, \qquad \dot x_n = x^T a + u, \qquad y = C x,

with unknown vectors :math:`a, C \in \mathbb R^n`. Three estimators:

- :func:`estimate_chain`: :math:`a` from one trial's state and input through the filter
  :math:`1/(s + \lambda)` (eqs. (32)-(34)), blended with the previous estimate by the memory factor
  (eq. (31));
- :func:`estimate_output_map`: :math:`C` from :math:`y = C x` (eq. (35)), no filtering;
- :func:`estimate_markov`: the first Markov parameters of a sampled SISO system (a lifted model's
  lower-triangular Toeplitz matrix) from one trial with zero initial state.

Every least-squares problem is checked before it is solved: a regressor whose condition number (after
scaling its columns to unit norm) exceeds ``max_condition`` raises :class:`IdentificationError`,
naming the condition number, instead of returning a minimum-norm answer that means nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from ._validation import as_real_array, as_trial_signal, check_shape, positive_float, positive_int
from .exceptions import (
    DimensionError,
    IdentificationError,  # noqa: F401 - re-exported
    )

__all__ = [
    "MAX_CONDITION", "ChainEstimate", "IdentificationError", "estimate_chain", "estimate_markov",
    "estimate_output_map", "first_order_filter",
]

#: Default bound on the (column-scaled) condition number of a least-squares regressor.
MAX_CONDITION = 1e8


@dataclass(frozen=True, eq=False)
class ChainEstimate:
    r"""The result of :func:`estimate_chain`.

    Attributes
    ----------
    a : ndarray, shape (n,)
        The blended estimate :math:`\hat a_{k+1} = d_k \hat a_k + (1 - d_k) \bar a_k` (eq. (31)).
    a_bar : ndarray, shape (n,)
        This trial's least-squares estimate :math:`\bar a_k` (eq. (34) with the shift by
        :math:`\lambda` undone).
    residual : float
        Root-mean-square equation error :math:`\|\Phi \hat a_\lambda - \Psi\| / \sqrt M` of the
        filtered regression.
    condition : float
        Condition number of the column-scaled regressor :math:`\Phi`.
    """

    a: np.ndarray
    a_bar: np.ndarray
    residual: float
    condition: float


# ---------------------------------------------------------------------------------------------- helpers
def _checked_lstsq(owner: str, what: str, Phi: np.ndarray, Psi: np.ndarray, max_condition: float):
    """Least squares ``Phi theta = Psi`` after a condition check on the column-scaled ``Phi``.

    Returns ``(theta, rms_residual, condition)``; raises :class:`IdentificationError` when the scaled
    condition number exceeds ``max_condition`` (``inf`` for a zero column or rank deficiency).
    """
    norms = np.linalg.norm(Phi, axis=0)
    if Phi.shape[0] < Phi.shape[1]:
        raise IdentificationError(
            f"{owner}: {what} has {Phi.shape[0]} rows for {Phi.shape[1]} unknowns; the data cannot determine"
            " the parameters (condition number inf)", condition=float("inf"))
    if not np.all(norms > 0):
        zero = np.flatnonzero(~(norms > 0)).tolist()
        raise IdentificationError(
            f"{owner}: {what} is rank deficient (columns {zero} are identically zero; condition number inf);"
            " the data do not excite the parameters: use a non-zero, sufficiently rich input", condition=float("inf"))
    scaled = Phi / norms
    s = np.linalg.svd(scaled, compute_uv=False)
    condition = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if not condition <= max_condition:
        raise IdentificationError(
            f"{owner}: {what} is ill-conditioned (condition number {condition:.3g} of the column-scaled regressor"
            f" > max_condition = {max_condition:.3g}); the data do not determine the parameters: use a richer input",
            condition=condition)
    theta_scaled, *_ = np.linalg.lstsq(scaled, Psi, rcond=None)
    theta = theta_scaled / (norms if theta_scaled.ndim == 1 else norms[:, None])
    err = Phi @ theta - Psi
    residual = float(np.sqrt(np.mean(err**2)))
    return theta, residual, condition


def _time_grid(owner: str, t: object, minimum: int) -> np.ndarray:
    t = as_real_array(owner, "t", t, ndim=1)
    if t.size < minimum:
        raise DimensionError(f"{owner}: t must have at least {minimum} samples; got {t.size}")
    if not np.all(np.diff(t) > 0):
        raise DimensionError(f"{owner}: t must be strictly increasing")
    return t


def _phi1(x: np.ndarray) -> np.ndarray:
    """``(1 - exp(-x)) / x``, accurate for small ``x``."""
    x = np.asarray(x, float)
    small = x < 1e-3
    safe = np.where(small, 1.0, x)
    return np.where(small, 1 - x / 2 + x**2 / 6 - x**3 / 24, -np.expm1(-safe) / safe)


def _phi2(x: np.ndarray) -> np.ndarray:
    """``(x - 1 + exp(-x)) / x**2``, accurate for small ``x``."""
    x = np.asarray(x, float)
    small = x < 1e-3
    safe = np.where(small, 1.0, x)
    return np.where(small, 0.5 - x / 6 + x**2 / 24 - x**3 / 120, (safe + np.expm1(-safe)) / safe**2)


def first_order_filter(t: np.ndarray, v: np.ndarray, lam: float) -> np.ndarray:
    r"""The output of :math:`1/(s + \lambda)` from zero initial state, for ``v`` linearly interpolated.

    The filter :math:`\dot w = -\lambda w + v`, :math:`w(t_0) = 0`, is integrated exactly for ``v``
    linear between the samples (a first-order hold): over an interval of length :math:`h`, with
    :math:`E = e^{-\lambda h}`,

    .. math::

        w_{i+1} = E\,w_i + \beta_0 v_i + \beta_1 v_{i+1},\quad
        \beta_1 = h\,\frac{\lambda h - 1 + E}{(\lambda h)^2},\quad \beta_0 = h\,\frac{1 - E}{\lambda h} - \beta_1,

    the same as ``scipy.signal.lsim(([1], [1, lam]), v, t)`` (its ``interp=True``). ``v`` is ``(M,)`` or
    ``(M, m)`` (each column filtered). Uniform grids run through ``scipy.signal.lfilter``.
    """
    v = np.asarray(v, float)
    flat = v.ndim == 1
    V = v[:, None] if flat else v
    h = np.diff(t)
    x = lam * h
    b1 = h * _phi2(x)
    b0 = h * _phi1(x) - b1
    E = np.exp(-x)
    if np.allclose(h, h[0], rtol=1e-9, atol=0.0):
        # direct form II transposed; the state is chosen so that w_0 = 0
        zi = -b1[0] * V[0:1]
        W, _ = scipy.signal.lfilter([b1[0], b0[0]], [1.0, -E[0]], V, axis=0, zi=zi)
    else:
        W = np.empty_like(V)
        W[0] = 0.0
        for i in range(h.size):
            W[i + 1] = E[i] * W[i] + b0[i] * V[i] + b1[i] * V[i + 1]
    return W[:, 0] if flat else W


# ---------------------------------------------------------------------------------------------- estimators
def estimate_chain(t, x, u, lam: float, a_prev=None, memory: float = 0.0, *,
                   max_condition: float = MAX_CONDITION) -> ChainEstimate:
    r"""Estimate :math:`a` of :math:`\dot x_n = x^T a + u` from one trial (Wang and Chen, eqs. (31)-(34)).

    Parameters
    ----------
    t : array_like, shape (M,)
        Sample times, strictly increasing (not necessarily uniform).
    x : array_like, shape (M, n)
        The measured state of the chain :math:`\dot x_i = x_{i+1}` (only :math:`x_n` and the filtered
        states are used; the chain structure itself is assumed).
    u : array_like, shape (M,) or (M, 1)
        The applied input.
    lam : float
        The filter constant :math:`\lambda > 0`.
    a_prev : array_like, shape (n,), optional
        The previous estimate :math:`\hat a_k`; required when ``memory > 0``.
    memory : float
        The memory factor :math:`d_k \in [0, 1)` of eq. (31).
    max_condition : float
        Bound on the condition number of the column-scaled regressor.

    Notes
    -----
    Write :math:`F = 1/(s + \lambda)` for the filter started at rest at :math:`t_0`. For any signal
    :math:`v`, :math:`q = F[\dot v]` solves :math:`\dot q = -\lambda q + \dot v`, :math:`q(t_0) = 0`;
    so does :math:`v - \lambda F[v] - v(t_0) e^{-\lambda (t - t_0)}` (differentiate it; it is zero at
    :math:`t_0`). Hence

    .. math::

        F[\dot x_n] = x_n - \lambda F[x_n] - x_n(t_0)\,e^{-\lambda (t - t_0)},

    and filtering the last state equation (eq. (32)), :math:`F[\dot x_n] = F[x]^T a + F[u]`, gives

    .. math::

        Z := x_n - F[u] - x_n(t_0)\,e^{-\lambda (t - t_0)} = F[x]^T (a + \lambda e_n) =: W^T a_\lambda,

    which is eq. (33) (only the last entry shifted by :math:`\lambda`) with the initial-condition term
    the paper drops (it is exact there only for :math:`x_n(t_0) = 0`; here :math:`x_n(t_0)` is measured,
    so the term is subtracted). Stacking the :math:`M` samples, :math:`\Phi = [W_1, \dots, W_M]^T`,
    :math:`\Psi = [Z_1, \dots, Z_M]^T`, the least-squares solution (eq. (34)) is
    :math:`\hat a_\lambda`, and :math:`\bar a = \hat a_\lambda - \lambda e_n`. Finally (eq. (31))

    .. math:: \hat a_{k+1} = d_k \hat a_k + (1 - d_k) \bar a_k .

    The filters are integrated exactly for data linear between samples (:func:`first_order_filter`); for
    smooth data the remaining equation error is :math:`O(h^2)` (to leading order
    :math:`\tfrac{h^2}{12}(\ddot x_n - \ddot x_n(t_0)e^{-\lambda(t - t_0)})` on a uniform grid of step
    :math:`h`), so sample finely enough for the accuracy wanted.

    Raises
    ------
    IdentificationError
        The regressor :math:`\Phi` is rank deficient or ill-conditioned (e.g. zero input and zero state).
    """
    owner = "estimate_chain"
    t = _time_grid(owner, t, 2)
    M = t.size
    x = as_real_array(owner, "x", x)
    if x.ndim == 1:
        x = x[:, None]
    check_shape(owner, "x", x, (M, None))
    n = x.shape[1]
    if n < 1:
        raise DimensionError(f"{owner}: x must have at least one state column; got shape {x.shape}")
    u = as_trial_signal(owner, "u", u, M, 1)[:, 0]
    lam = positive_float(owner, "lam", lam)
    memory = _memory(owner, memory)
    if a_prev is not None:
        a_prev = as_real_array(owner, "a_prev", a_prev).reshape(-1)
        check_shape(owner, "a_prev", a_prev, (n,))
    elif memory > 0:
        raise DimensionError(f"{owner}: memory = {memory} > 0 needs a_prev (the previous estimate); got None")

    filtered = first_order_filter(t, np.column_stack([x, u]), lam)
    W, Fu = filtered[:, :n], filtered[:, n]
    Z = x[:, -1] - Fu - x[0, -1] * np.exp(-lam * (t - t[0]))
    a_lam, residual, condition = _checked_lstsq(owner, "the filtered state regressor W = x/(s + lam)", W, Z, max_condition)
    a_bar = a_lam.copy()
    a_bar[-1] -= lam
    a = a_bar.copy() if a_prev is None else memory * a_prev + (1.0 - memory) * a_bar
    for arr in (a, a_bar):
        arr.setflags(write=False)
    return ChainEstimate(a=a, a_bar=a_bar, residual=residual, condition=condition)


def estimate_output_map(x, y, *, max_condition: float = MAX_CONDITION) -> tuple[np.ndarray, float]:
    r"""Estimate :math:`C` of :math:`y = C x` by least squares (Wang and Chen, eq. (35); no filtering).

    ``x`` is ``(M, n)``; ``y`` is ``(M,)`` (then ``C_hat`` is ``(n,)``) or ``(M, ny)`` (then ``(ny, n)``).
    Returns ``(C_hat, residual)``, the residual the root-mean-square of :math:`y - x \hat C^T`. Raises
    :class:`IdentificationError` when the column-scaled ``x`` is rank deficient or ill-conditioned.
    """
    owner = "estimate_output_map"
    x = as_real_array(owner, "x", x)
    if x.ndim == 1:
        x = x[:, None]
    check_shape(owner, "x", x, (None, None))
    M = x.shape[0]
    y = as_real_array(owner, "y", y)
    if y.ndim not in (1, 2) or y.shape[0] != M:
        raise DimensionError(f"{owner}: y must have shape ({M},) or ({M}, ny); got {y.shape}")
    theta, residual, _ = _checked_lstsq(owner, "the state regressor x", x, y, max_condition)
    C_hat = theta if y.ndim == 1 else theta.T
    C_hat.setflags(write=False)
    return C_hat, residual


def estimate_markov(u, y, n_markov: int, *, fir: bool = False, max_condition: float = MAX_CONDITION) -> np.ndarray:
    r"""The first ``n_markov`` Markov parameters of a sampled SISO system from one trial at rest.

    With zero initial state, :math:`y(i) = \sum_{k=0}^{i} h_k u(i - k)`: the lifted trial
    :math:`y = T(u) h` with :math:`T(u)` the lower-triangular Toeplitz matrix of the input
    (:math:`h_0 = D`, :math:`h_k = C A^{k-1} B`, as :meth:`Plant.markov`).

    - ``fir=False`` (default, exact for any causal LTI system): the samples :math:`0, \dots, m-1`
      (:math:`m` = ``n_markov``) depend on :math:`h_0, \dots, h_{m-1}` only, so the square
      :math:`m \times m` lower-triangular Toeplitz system of those samples is solved. Its conditioning
      is that of the input's inverse series: an input dominated by :math:`u(0)` (an impulse, or any
      minimum-phase input sequence) is well conditioned, a random one usually is not.
    - ``fir=True``: all :math:`N` samples, the system assumed FIR of length :math:`m`
      (:math:`h_k = 0` for :math:`k \ge m`): an :math:`N \times m` Toeplitz least-squares problem,
      well conditioned for a rich input and averaging measurement noise, but biased by the neglected
      tail :math:`\sum_{k \ge m} h_k u(i - k)` when the system is not FIR.

    ``u``, ``y`` are ``(N,)`` or ``(N, 1)``. Returns ``h``, shape ``(n_markov,)``, ``h[0] = D``. Raises
    :class:`IdentificationError` for a rank-deficient or ill-conditioned Toeplitz regressor (e.g.
    ``u(0) = 0`` with ``fir=False``, a zero input, or a random input with ``n_markov`` in the hundreds
    and ``fir=False``: the inverse series of a random sequence grows geometrically).
    """
    owner = "estimate_markov"
    u = as_real_array(owner, "u", u)
    N = u.shape[0] if u.ndim else 0
    u = as_trial_signal(owner, "u", u, N, 1)[:, 0]
    y = as_trial_signal(owner, "y", y, N, 1)[:, 0]
    m = positive_int(owner, "n_markov", n_markov)
    if m > N:
        raise DimensionError(f"{owner}: n_markov = {m} exceeds the trial length N = {N}")
    rows = N if fir else m
    T = scipy.linalg.toeplitz(u[:rows], np.zeros(m))
    h, _, _ = _checked_lstsq(owner, f"the {rows}x{m} lower-triangular Toeplitz matrix of u", T, y[:rows], max_condition)
    h.setflags(write=False)
    return h


def _memory(owner: str, memory: object) -> float:
    try:
        d = float(memory)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise DimensionError(f"{owner}: memory must be a real number in [0, 1); got {memory!r}") from None
    if not (0.0 <= d < 1.0):
        raise DimensionError(f"{owner}: memory must be in [0, 1) (the factor d_k of eq. (31)); got {d}")
    return d
