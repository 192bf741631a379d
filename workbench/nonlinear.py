r"""Your own nonlinear plant: a casadi model, sampled with a zero-order hold, run and linearised trial by trial.

A :class:`NonlinearPlant` is a nonlinear state-space model, continuous or sampled,

.. math:: \dot x = f(x, u) \quad\text{or}\quad x(i+1) = f(x(i), u(i)), \qquad y = h(x),

given as casadi Functions or as Python functions written with casadi operations (``casadi.sin``, ...,
traced once into casadi's scalar graph SX). :meth:`NonlinearPlant.discretize` samples a continuous one
with the input held over each period (zero-order hold),

.. math:: x(i+1) = F_T(x(i), u(i)) = x(i) + \int_0^T f(x(t), u(i))\, dt,

by the classical fourth-order Runge-Kutta method with ``n`` sub-steps of ``h = T / n`` unrolled into one
expression graph (the default; checked against casadi's CVODES (SUNDIALS' BDF/Adams code) in
``tests/unit/test_nonlinear.py``), or by CVODES itself (``method="cvodes"``). One trial of ``N`` samples
from the identical reset :math:`x(0) = x_0` is a :class:`NonlinearTrial`: the map :math:`u \mapsto y`
with :math:`u(i)` paired with :math:`y(i + r)` (the lifted convention of :mod:`workbench.lifted`).

Linear laws are designed on the linearisation (casadi's Jacobians of the sampled step and of ``h``),

.. math:: \delta x(i+1) = A\, \delta x(i) + B\, \delta u(i), \quad \delta y = C\, \delta x, \qquad
          A = \frac{\partial F_T}{\partial x}, \ B = \frac{\partial F_T}{\partial u}, \ C = \frac{\partial h}{\partial x}

at an operating point (:meth:`NonlinearPlant.linearise`, :meth:`NonlinearTrial.linearised`), or along a
whole trial, :math:`(A_t, B_t, C_t)`, the linear time-varying model that Gauss-Newton ILC re-linearises
every trial (:meth:`NonlinearPlant.linearise_along`; Avrachenkov, 1998; Amann, Owens and Rogers, 1996).
The two-link arm (:class:`~workbench.simulation.arm.TwoLinkArm`) is one instance.

A trial of a continuous model under sampled state feedback can also run as compiled C
(:class:`CompiledRK4Trial`): casadi's code generator writes the RK4 sub-step, a C loop runs the periods,
and the states agree with casadi's evaluation of the unrolled step to round-off (the arm's trials use it
when a C compiler is present; casadi's evaluation otherwise).
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from . import _jit
from ._validation import as_real_array, as_trial_signal, check_shape, positive_float, positive_int
from .exceptions import (
    ArgumentTypeError,
    ChoiceError,
    DimensionError,
    OutOfRangeError,
    SolverFailure,
    TimeDomainError,
)

__all__ = ["COMPILE_FLAGS", "RK4_STEP", "CompiledRK4Trial", "NonlinearPlant", "NonlinearTrial", "c_compiler"]

#: Default RK4 sub-step: ``h rho <= RK4_STEP``, with ``rho`` the spectral radius of :math:`\partial f/\partial x`
#: at the plant's ``x0`` and zero input. RK4's local error is about :math:`(h\lambda)^5 / 120` of the state on the
#: fastest mode, 3e-11 at 0.02; measured on the damped pendulum of the tests at T = 20 ms (5 sub-steps), the
#: states of a 200-sample trial agree with CVODES (tolerances 1e-12) to 6e-9 (2e-7 with 0.05).
RK4_STEP = 0.02
#: RK4 is stable for :math:`|h \lambda| < 2.785` on the real axis (2.83 on the imaginary one); sub-steps
#: coarser than this bound are refused.
RK4_LIMIT = 2.0

Model = ca.Function | Callable[..., Any]


# ---------------------------------------------------------------------------- casadi plumbing
def _symbols(fn: ca.Function) -> Any:
    """The symbol class a Function can be called with symbolically: SX for an SX Function, else MX."""
    return ca.SX if fn.is_a("SXFunction") else ca.MX


def _traced(owner: str, name: str, fn: Any, sizes: tuple[int, ...], n_out: int | None) -> ca.Function:
    """``fn`` as a casadi Function of inputs of ``sizes`` (column vectors) with one output of ``n_out`` rows.

    A casadi Function is checked and kept; a Python callable is traced once with SX symbols (it must use
    casadi-compatible operations: ``casadi.sin``, arithmetic, indexing).
    """
    labels = ("x", "u")[: len(sizes)]
    if isinstance(fn, ca.Function):
        if fn.n_in() != len(sizes) or fn.n_out() != 1:
            raise ArgumentTypeError(f"{owner}: {name} must be a casadi Function ({', '.join(labels)}) -> one output;"
                                    f" got {fn.n_in()} input(s) and {fn.n_out()} output(s)")
        got = tuple(int(fn.numel_in(k)) for k in range(len(sizes)))
        if got != sizes:
            raise DimensionError(f"{owner}: {name}'s inputs must have sizes {sizes} ({', '.join(labels)}); got {got}")
        if n_out is not None and fn.numel_out(0) != n_out:
            raise DimensionError(f"{owner}: {name} must return {n_out} value(s); got {fn.numel_out(0)}")
        if any(fn.size2_in(k) != 1 for k in range(len(sizes))) or fn.size2_out(0) != 1:
            syms = [_symbols(fn).sym(lab, n) for lab, n in zip(labels, sizes, strict=True)]
            out = ca.reshape(fn(*[ca.reshape(s, fn.size1_in(k), fn.size2_in(k)) for k, s in enumerate(syms)]), -1, 1)
            return ca.Function(name, syms, [out], list(labels), [name])
        return fn
    if not callable(fn):
        raise ArgumentTypeError(f"{owner}: {name} must be a casadi Function or a Python function of"
                                f" ({', '.join(labels)}); got {type(fn).__name__}")
    syms = [ca.SX.sym(lab, n) for lab, n in zip(labels, sizes, strict=True)]
    try:
        value = fn(*syms)
        if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.dtype == object):
            value = ca.vertcat(*list(np.ravel(np.asarray(value, dtype=object))))
        out = ca.reshape(ca.SX(value), -1, 1)
    except Exception as exc:  # the user's function failed on symbols: say how to write it
        raise ArgumentTypeError(
            f"{owner}: {name} could not be traced with casadi symbols ({type(exc).__name__}: {exc}); write it with"
            " casadi-compatible operations (casadi.sin, casadi.exp, arithmetic, x[0], ...), not numpy or math"
        ) from None
    if n_out is not None and out.numel() != n_out:
        raise DimensionError(f"{owner}: {name} must return {n_out} value(s); got {out.numel()}")
    traced = ca.Function(name, syms, [out], list(labels), [name])
    # math.sin(x) or float(x) on a casadi symbol gives NaN without an error: NaN at every point is that mistake
    rng = np.random.default_rng(0)
    values = [np.asarray(traced(*[rng.uniform(-1, 1, n) for n in sizes])).ravel() for _ in range(3)]
    dead = np.all([~np.isfinite(v) for v in values], axis=0)
    if np.any(dead):
        raise ArgumentTypeError(
            f"{owner}: {name} is not finite anywhere in its output(s) {np.flatnonzero(dead).tolist()} (at three random"
            " points): math.* or float() on a casadi symbol gives NaN; write it with casadi operations (casadi.sin, ...)"
        )
    return traced


def _output_matrix(h: ca.Function, nx: int) -> np.ndarray | None:
    """The matrix ``C`` when ``h(x) = C x`` exactly (constant Jacobian, ``h(0) = 0``), else None."""
    x = _symbols(h).sym("x", nx)
    J = ca.jacobian(h(x), x)
    if ca.depends_on(J, x):
        return None
    C = np.asarray(ca.Function("C", [x], [J])(np.zeros(nx)), dtype=float).reshape(-1, nx)
    if np.any(np.asarray(h(np.zeros(nx))) != 0.0):
        return None
    return C


def _rk4_substep(f: ca.Function, x: Any, u: Any, h: Any) -> Any:
    r"""One classical RK4 step of :math:`\dot x = f(x, u)` with ``u`` held:
    :math:`x + \tfrac h6 (k_1 + 2k_2 + 2k_3 + k_4)` (``h`` a number or a symbol: the same arithmetic)."""
    k1 = f(x, u)
    k2 = f(x + 0.5 * h * k1, u)
    k3 = f(x + 0.5 * h * k2, u)
    k4 = f(x + h * k3, u)
    return x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)


def _vector(owner: str, name: str, value: Any, n: int) -> np.ndarray:
    arr = np.atleast_1d(as_real_array(owner, name, value))
    check_shape(owner, name, arr, (n,))
    return arr


def _jacobians(mapped: Any, N: int, nx: int, nu: int, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A_t, B_t)`` of a mapped Jacobian Function over ``N`` samples, as ``(N, nx, nx)`` and ``(N, nx, nu)``."""
    A, B = mapped(np.asarray(X)[:N].T, np.asarray(U).T)
    A = np.asarray(A).reshape(nx, N, nx).transpose(1, 0, 2)  # casadi stacks the N blocks side by side
    B = np.asarray(B).reshape(nx, N, nu).transpose(1, 0, 2)
    return A, B


# ---------------------------------------------------------------------------- the plant
class NonlinearPlant:
    r"""A nonlinear plant :math:`\dot x = f(x, u)` (or :math:`x^+ = f(x, u)` with ``dt``), :math:`y = h(x)`.

    Parameters
    ----------
    f : casadi.Function or callable
        :math:`(x, u) \mapsto \dot x` (continuous) or :math:`x(i+1)` (sampled, ``dt`` given); ``nx`` and
        ``nu`` column vectors in, ``nx`` values out. A Python function is traced once with casadi SX
        symbols, so it must use casadi operations (``casadi.sin``, ``casadi.vertcat``, or return a list).
    h : casadi.Function, callable or array_like ``(ny, nx)``
        The output map :math:`x \mapsto y`; a matrix ``C`` means :math:`y = C x`.
    nx, nu : int
        States and inputs.
    ny : int, optional
        Outputs (checked against ``h``; by default read from it).
    x0 : array_like ``(nx,)``, optional
        The initial state of every trial (the identical reset), zeros by default.
    name : str
        For messages, trials and reports.
    dt : float, optional
        Sampling period (s) of a sampled plant; None (the default) for a continuous one.

    Attributes
    ----------
    f, h : casadi.Function
        The model as casadi Functions ``(x, u) -> x_dot or x_next`` and ``x -> y``.
    C : ndarray or None
        The output matrix when ``h`` is linear (:math:`h(x) = C x`), else None.
    """

    def __init__(self, f: Model, h: Model | np.ndarray | list[list[float]], nx: int, nu: int, ny: int | None = None,
                 x0: Any = None, name: str = "", dt: float | None = None) -> None:
        owner = f"NonlinearPlant{f' {name!r}' if name else ''}"
        self.nx = positive_int(owner, "nx", nx)
        self.nu = positive_int(owner, "nu", nu)
        self.name = str(name)
        self.dt = None if dt is None else positive_float(owner, "dt", dt)
        self.f: ca.Function = _traced(owner, "f", f, (self.nx, self.nu), self.nx)
        if isinstance(h, ca.Function) or callable(h):
            self.h: ca.Function = _traced(owner, "h", h, (self.nx,), None if ny is None else positive_int(owner, "ny", ny))
        else:
            C = as_real_array(owner, "h", h, ndim=2)
            check_shape(owner, "h (the output matrix C)", C, (None if ny is None else positive_int(owner, "ny", ny), self.nx))
            x = ca.SX.sym("x", self.nx)
            self.h = ca.Function("h", [x], [ca.mtimes(ca.DM(C), x)], ["x"], ["h"])
        self.ny = int(self.h.numel_out(0))  # checked against ny above, when given
        self.C: np.ndarray | None = _output_matrix(self.h, self.nx)
        self.x0 = np.zeros(self.nx) if x0 is None else _vector(owner, "x0", x0, self.nx)
        self.x0.setflags(write=False)
        self._cache: dict[Any, Any] = {}

    # ------------------------------------------------------------------ facts
    @property
    def is_discrete(self) -> bool:
        """True for a sampled plant (``dt`` given)."""
        return self.dt is not None

    def _label(self) -> str:
        return f"NonlinearPlant{f' {self.name!r}' if self.name else ''}"

    def __repr__(self) -> str:
        kind = f"sampled at {self.dt:g} s" if self.dt is not None else "continuous"
        out = "y = C x" if self.C is not None else "nonlinear y = h(x)"
        return f"<NonlinearPlant {self.name!r}: {self.nx} states, {self.nu} input(s), {self.ny} output(s), {kind}, {out}>"

    @property
    def step(self) -> ca.Function:
        """The sampled step ``(x, u) -> x_next`` (``f`` of a sampled plant; a continuous one needs ``discretize``)."""
        if self.dt is None:
            raise TimeDomainError(f"{self._label()}.step: the plant is continuous; sample it first with discretize(T)")
        return self.f

    def output(self, x: Any) -> np.ndarray:
        """:math:`y = h(x)`: ``x`` ``(nx,)`` gives ``(ny,)``, ``(n, nx)`` gives ``(n, ny)``."""
        X = as_real_array(f"{self._label()}.output", "x", x)
        if X.shape[-1:] != (self.nx,) or X.ndim > 2:
            raise DimensionError(f"{self._label()}.output: x must have shape ({self.nx},) or (n, {self.nx}); got {X.shape}")
        Y = np.asarray(self.h.map(max(1, X.reshape(-1, self.nx).shape[0]))(X.reshape(-1, self.nx).T)).T
        return Y[0] if X.ndim == 1 else Y

    def spectral_radius(self, x: Any = None, u: Any = None) -> float:
        r""":math:`\rho(\partial f / \partial x)` at ``(x, u)`` (default ``x0`` and zero input)."""
        x = self.x0 if x is None else _vector(f"{self._label()}.spectral_radius", "x", x, self.nx)
        u = np.zeros(self.nu) if u is None else _vector(f"{self._label()}.spectral_radius", "u", u, self.nu)
        A = np.asarray(self._jacobian_function()(x, u)[0], dtype=float)
        return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0

    def _jacobian_function(self) -> ca.Function:
        """``(x, u) -> (df/dx, df/du)`` (cached)."""
        if "jac" not in self._cache:
            S = _symbols(self.f)
            x, u = S.sym("x", self.nx), S.sym("u", self.nu)
            xn = self.f(x, u)
            self._cache["jac"] = ca.Function("f_jacobians", [x, u], [ca.jacobian(xn, x), ca.jacobian(xn, u)])
        return self._cache["jac"]

    def _output_jacobian(self) -> ca.Function:
        """``x -> dh/dx`` (cached)."""
        if "hjac" not in self._cache:
            x = _symbols(self.h).sym("x", self.nx)
            self._cache["hjac"] = ca.Function("h_jacobian", [x], [ca.jacobian(self.h(x), x)])
        return self._cache["hjac"]

    # ------------------------------------------------------------------ sampling and feedback
    def default_substeps(self, T: float) -> int:
        r"""RK4 sub-steps per period ``T``: the fewest with :math:`(T/n)\,\rho \le` :data:`RK4_STEP`,
        :math:`\rho` the spectral radius of :math:`\partial f/\partial x` at ``x0`` and zero input."""
        T = positive_float(f"{self._label()}.default_substeps", "T", T)
        return max(1, math.ceil(T * self.spectral_radius() / RK4_STEP - 1e-9))

    def discretize(self, T: float, substeps: int | None = None, method: str = "rk4", name: str | None = None
                   ) -> NonlinearPlant:
        r"""The plant sampled with a zero-order hold: :math:`x(i+1) = F_T(x(i), u(i))` (module docstring).

        Parameters
        ----------
        T : float
            Sampling period (s).
        substeps : int, optional
            RK4 sub-steps per period (default :meth:`default_substeps`); refused when
            :math:`(T/n)\,\rho >` :data:`RK4_LIMIT` (RK4 would be unstable on the fastest mode).
        method : {"rk4", "cvodes"}
            ``"rk4"``: the classical Runge-Kutta method, unrolled into one SX graph (fast, exact
            derivatives of the same arithmetic). ``"cvodes"``: casadi's SUNDIALS CVODES integrator
            (variable step, tolerances 1e-12; a reference, much slower per trial).
        name : str, optional
            The sampled plant's name (default: this one's).
        """
        owner = f"{self._label()}.discretize"
        if self.dt is not None:
            raise TimeDomainError(f"{owner}: the plant is already sampled (dt = {self.dt}); discretize a continuous one")
        T = positive_float(owner, "T", T)
        if method not in ("rk4", "cvodes"):
            raise ChoiceError(f"{owner}: method must be 'rk4' or 'cvodes'; got {method!r}")
        label = self.name if name is None else name
        if method == "cvodes":
            step = self._cvodes_step(T)
        else:
            n = self.default_substeps(T) if substeps is None else positive_int(owner, "substeps", substeps)
            rho = self.spectral_radius()
            if (T / n) * rho > RK4_LIMIT:
                raise OutOfRangeError(
                    f"{owner}: {n} sub-step(s) of {T / n:.3g} s are too coarse for the fastest mode |lambda| = {rho:.3g} 1/s"
                    f" (RK4 needs h |lambda| <= {RK4_LIMIT}); use substeps >= {math.ceil(T * rho / RK4_LIMIT)}"
                )
            step = self._rk4_step(T, n)
        return NonlinearPlant(step, self.h, self.nx, self.nu, x0=self.x0, name=label, dt=T)

    def _rk4_step(self, T: float, n: int) -> ca.Function:
        r"""``(x, u) -> x(T)``: ``n`` RK4 sub-steps of ``h = T / n`` with ``u`` held,
        :math:`x + \tfrac h6 (k_1 + 2k_2 + 2k_3 + k_4)` (unrolled: one flat expression graph)."""
        S = _symbols(self.f)
        x, u = S.sym("x", self.nx), S.sym("u", self.nu)
        h = T / n
        xk = x
        for _ in range(n):
            xk = _rk4_substep(self.f, xk, u, h)
        return ca.Function("rk4_step", [x, u], [xk], ["x", "u"], ["x_next"])

    def _cvodes_step(self, T: float) -> ca.Function:
        """``(x, u) -> x(T)`` by CVODES, ``u`` a parameter held over the period (tolerances 1e-12)."""
        S = _symbols(self.f)
        x, u = S.sym("x", self.nx), S.sym("u", self.nu)
        dae = {"x": x, "p": u, "ode": self.f(x, u)}
        F = ca.integrator("cvodes_period", "cvodes", dae, 0.0, T, {"abstol": 1e-12, "reltol": 1e-12})
        X, P = ca.MX.sym("x", self.nx), ca.MX.sym("u", self.nu)
        return ca.Function("cvodes_step", [X, P], [F(x0=X, p=P)["xf"]], ["x", "u"], ["x_next"])

    def with_state_feedback(self, K: Any, name: str | None = None) -> NonlinearPlant:
        r"""The plant under the state feedback :math:`u = v - K x`, with the new input :math:`v`.

        On a sampled plant the feedback is sampled too: :math:`u(i) = v(i) - K x(i)` is held over the
        period (Suzuki et al.'s servo of Fig. 3, eq. (18), is ``discretize(T).with_state_feedback(K)``); on a
        continuous one it is continuous, :math:`\dot x = f(x, v - K x)`. ``K`` is ``(nu, nx)``.
        """
        owner = f"{self._label()}.with_state_feedback"
        K = as_real_array(owner, "K", K, ndim=2)
        check_shape(owner, "K", K, (self.nu, self.nx))
        S = _symbols(self.f)
        x, v = S.sym("x", self.nx), S.sym("v", self.nu)
        u = []
        for j in range(self.nu):  # v_j - K_j0 x_0 - K_j1 x_1 - ..., the structural zeros of K left out
            uj = v[j]
            for k in np.flatnonzero(K[j]):
                uj = uj - float(K[j, k]) * x[int(k)]
            u.append(uj)
        fb = ca.Function("f_feedback", [x, v], [self.f(x, ca.vertcat(*u))], ["x", "v"], ["f"])
        return NonlinearPlant(fb, self.h, self.nx, self.nu, x0=self.x0, name=self.name if name is None else name,
                              dt=self.dt)

    # ------------------------------------------------------------------ trials and linearisations
    def trial(self, N: int, x0: Any = None, r: int = 1) -> NonlinearTrial:
        """One trial of ``N`` input samples from ``x0`` (default the plant's): a :class:`NonlinearTrial`."""
        if self.dt is None:
            raise TimeDomainError(f"{self._label()}.trial: the plant is continuous; sample it first with discretize(T)")
        return NonlinearTrial(self.f, self.C if self.C is not None else self.h, N, self.dt,
                              self.x0 if x0 is None else x0, name=self.name, r=r)

    def linearise(self, x: Any = None, u: Any = None, name: str | None = None) -> Any:
        r"""The linearisation at ``(x, u)`` (default ``x0`` and zero input) as a :class:`~workbench.plants.Plant`:
        :math:`A = \partial f/\partial x`, :math:`B = \partial f/\partial u`, :math:`C = \partial h/\partial x`,
        :math:`D = 0` (casadi Jacobians; sampled with ``dt`` for a sampled plant, continuous otherwise).

        It is the model of the deviations :math:`\delta x = x - x^*`, :math:`\delta u = u - u^*`,
        :math:`\delta y = y - h(x^*)`; at a point that is not an equilibrium the plant also drifts by
        :math:`f(x^*, u^*) - x^*` (sampled) or :math:`f(x^*, u^*)` (continuous), which the deviation model leaves out.
        """
        from .plants import Plant

        owner = f"{self._label()}.linearise"
        x = self.x0 if x is None else _vector(owner, "x", x, self.nx)
        u = np.zeros(self.nu) if u is None else _vector(owner, "u", u, self.nu)
        A, B = (np.asarray(m, dtype=float).reshape(self.nx, -1) for m in self._jacobian_function()(x, u))
        C = np.asarray(self._output_jacobian()(x), dtype=float).reshape(self.ny, self.nx)
        label = f"{self.name} linearised" if name is None else name
        return Plant.from_ss(A, B, C, np.zeros((self.ny, self.nu)), dt=self.dt, name=label)

    def linearise_along(self, u: Any, x0: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""The linear time-varying model along the trial of ``u`` ``(N, nu)`` from ``x0`` (default the plant's):

        .. math:: \delta x(t+1) = A_t\, \delta x(t) + B_t\, \delta u(t), \qquad \delta y(t) = C_t\, \delta x(t),

        with :math:`A_t, B_t` the Jacobians of the step at :math:`(x(t), u(t))`, ``t = 0..N-1``, and
        :math:`C_t = \partial h/\partial x\,(x(t))`, ``t = 0..N``. Returns ``(A_t, B_t, C_t)`` of shapes
        ``(N, nx, nx)``, ``(N, nx, nu)``, ``(N + 1, ny, nx)``. A sampled plant only.
        """
        owner = f"{self._label()}.linearise_along"
        if self.dt is None:
            raise TimeDomainError(f"{owner}: the plant is continuous; sample it first with discretize(T)")
        U = as_real_array(owner, "u", u)
        if U.ndim == 1 and self.nu == 1:
            U = U[:, None]
        check_shape(owner, "u", U, (None, self.nu))
        tr = self.trial(U.shape[0], x0)
        X = tr.simulate(U)
        A, B = tr.state_jacobians(X, U)
        Cmap = self._output_jacobian().map(X.shape[0])
        C = np.asarray(Cmap(X.T)).reshape(self.ny, X.shape[0], self.nx).transpose(1, 0, 2)
        return A, B, C


# ---------------------------------------------------------------------------- one trial
class NonlinearTrial:
    r"""One trial of a nonlinear sampled plant: simulate it and linearise it along a trajectory.

    The trial protocol of :func:`~workbench.simulation.run_trials` (``N, nu, ny, r, dt, t_output, x0, name``
    and ``response(u, w=None)``), like a :class:`~workbench.lifted.LiftedSystem`.

    Parameters
    ----------
    step : casadi.Function
        :math:`(x, u) \mapsto x_{next} = f(x, u)`, one sampling period (``nx`` and ``nu`` column vectors).
    C : array_like ``(ny, nx)``, or casadi.Function / callable
        The output map: a matrix for :math:`y = C x`, or a function :math:`y = h(x)` (casadi, or Python
        traced with casadi symbols).
    N : int
        Input samples per trial.
    dt : float
        Sampling period (s).
    x0 : array_like ``(nx,)``, optional
        Initial state (the same every trial: identical reset); zeros by default.
    name : str
        For messages and ``History.plant``.
    r : int
        Relative degree: :math:`u(i)` first shows in :math:`y(i + r)` (default 1); the outputs are
        :math:`y(r..N+r-1)`.

    Attributes
    ----------
    N, nu, ny, nx, dt, r : int or float
        The trial's sizes, period and relative degree.
    t_output : ndarray
        Output times :math:`(i + r) T`, ``i = 0..N-1`` (the reference's grid).
    output_map : casadi.Function
        :math:`x \mapsto y`.
    linear_output : bool
        True when the output map is a matrix, :math:`y = C x`.
    C : ndarray
        For a linear output the ``(ny, nx)`` matrix. For a nonlinear one, the ``(ny, nx + ny)`` selector
        :math:`[0\ I]` of the output-extended state :math:`z = (x, y)`, :math:`z^+ = (f(x, u), h(f(x, u)))`,
        whose :meth:`jacobians` are returned: its output is linear again, exactly (Gauss-Newton ILC uses it).
    """

    def __init__(self, step: Any, C: Any, N: int, dt: float, x0: Any = None, name: str = "", r: int = 1) -> None:
        owner = f"NonlinearTrial{f' {name!r}' if name else ''}"
        if not isinstance(step, ca.Function) or step.n_in() != 2 or step.n_out() != 1:
            raise ArgumentTypeError(f"{owner}: step must be a casadi Function (x, u) -> x_next; got {step!r}")
        self.step = step
        self.nx, self.nu = int(step.size1_in(0)), int(step.size1_in(1))
        self.N = positive_int(owner, "N", N)
        self.dt = positive_float(owner, "dt", dt)
        self.r = positive_int(owner, "r", r)
        self.name = name
        S = _symbols(step)
        x, u = S.sym("x", self.nx), S.sym("u", self.nu)
        if isinstance(C, ca.Function) or callable(C):
            self.output_map = _traced(owner, "C (the output function h)", C, (self.nx,), None)
            matrix = _output_matrix(self.output_map, self.nx)
        else:
            matrix = as_real_array(owner, "C", C, ndim=2)
            check_shape(owner, "C", matrix, (None, self.nx))
            xs = ca.SX.sym("x", self.nx)
            self.output_map = ca.Function("h", [xs], [ca.mtimes(ca.DM(matrix), xs)], ["x"], ["y"])
        self.ny = int(self.output_map.numel_out(0))
        self.linear_output = matrix is not None
        self.x0 = np.zeros(self.nx) if x0 is None else as_real_array(owner, "x0", x0).reshape(-1)
        check_shape(owner, "x0", self.x0, (self.nx,))
        self.t_output = self.dt * np.arange(self.r, self.N + self.r)
        xn = step(x, u)
        if matrix is not None:
            self.C = matrix
            self._nz = self.nx
        else:
            self._nz = self.nx + self.ny
            self.C = np.hstack([np.zeros((self.ny, self.nx)), np.eye(self.ny)])
        self._maps: dict[str, ca.Function] = {}  # the mapped Jacobian Functions, built on first use
        # x(i+1) = step(x(i), u(i)) + w(i), over the trial
        w = S.sym("w", self.nx)
        self._trial = ca.Function("step_w", [x, u, w], [xn + w]).mapaccum("trial", self.N + self.r - 1)
        self._compiled: CompiledRK4Trial | None = None  # the same step compiled to C (set by :meth:`arm`)

    def _jacobian_map(self, which: str) -> ca.Function:
        """The Jacobians mapped over the trial (built once, on first use): ``"state"`` those of the step,
        ``"model"`` those of the model whose output is linear (the state itself, or ``z = (x, y)``)."""
        if self._nz == self.nx:
            which = "state"  # the same Functions
        if which not in self._maps:
            S = _symbols(self.step)
            x, u = S.sym("x", self.nx), S.sym("u", self.nu)
            xn = self.step(x, u)
            Ax, Bu = ca.jacobian(xn, x), ca.jacobian(xn, u)
            if which == "state":
                self._maps[which] = ca.Function("step_jacobians", [x, u], [Ax, Bu]).map(self.N)
            else:
                Hx = self._output_jacobian_at(xn)  # dh/dx at x(i+1)
                Az = ca.vertcat(ca.horzcat(Ax, S.zeros(self.nx, self.ny)),
                                ca.horzcat(ca.mtimes(Hx, Ax), S.zeros(self.ny, self.ny)))
                Bz = ca.vertcat(Bu, ca.mtimes(Hx, Bu))
                self._maps[which] = ca.Function("extended_jacobians", [x, u], [Az, Bz]).map(self.N)
        return self._maps[which]

    def _output_jacobian_at(self, xn: Any) -> Any:
        """:math:`\\partial h / \\partial x` evaluated at the symbolic ``xn``."""
        S = _symbols(self.output_map)
        xs = S.sym("x", self.nx)
        return ca.Function("h_jacobian", [xs], [ca.jacobian(self.output_map(xs), xs)])(xn)

    @classmethod
    def arm(cls, arm: Any, T: float, Kp: Any, Kv: Any, N: int, x0: Any = None) -> NonlinearTrial:
        """The servoed arm's trial (``TwoLinkArm.servo_step``): states ``(q1, q2, w1, w2, i1, i2)``, outputs
        the angles and velocities (Suzuki et al., Fig. 3, eq. (18))."""
        step = arm.servo_step(float(T), np.asarray(Kp, dtype=float), np.asarray(Kv, dtype=float))
        nx = int(step.size1_in(0))
        C = np.hstack([np.eye(4), np.zeros((4, nx - 4))])
        trial = cls(step, C, N, T, x0, name="arm")
        if hasattr(arm, "compiled_trial"):  # the same trial in C (round-off agreement), for simulate without w
            trial._compiled = arm.compiled_trial(float(T), np.asarray(Kp, dtype=float), np.asarray(Kv, dtype=float))
        return trial

    # ------------------------------------------------------------------ simulation
    def simulate(self, u: Any, w: Any = None) -> np.ndarray:
        """The states ``x(0..N+r-1)``, ``(N + r, nx)``, for the inputs ``u`` ``(N, nu)`` (zero after the trial,
        which the outputs ``y(r..N+r-1)`` do not see) and the state disturbance ``w`` ``(N, nx)`` added to
        ``x(i+1)`` (or None)."""
        owner = f"NonlinearTrial{f' {self.name!r}' if self.name else ''}.simulate"
        u = as_trial_signal(owner, "u", u, self.N, self.nu)
        if self._compiled is not None and w is None and self.r == 1:
            return self._compiled(self.x0, u)
        M = self.N + self.r - 1
        W = np.zeros((M, self.nx))
        if w is not None:
            w = as_real_array(owner, "w", w)
            check_shape(owner, "w", w, (self.N, self.nx))
            W[: self.N] = w
        U = np.vstack([u, np.zeros((self.r - 1, self.nu))])
        X = np.asarray(self._trial(self.x0, U.T, W.T)).T
        return np.vstack([self.x0, X.reshape(M, self.nx)])

    def outputs(self, X: np.ndarray) -> np.ndarray:
        """:math:`y(r..N+r-1) = h(x(r..N+r-1))`, ``(N, ny)``, from the states ``x(0..N+r-1)``."""
        Xr = np.asarray(X)[self.r: self.N + self.r]
        if self.linear_output and self._nz == self.nx:
            return Xr @ self.C.T
        return np.asarray(self.output_map.map(self.N)(Xr.T)).T

    def response(self, u: Any, w: Any = None) -> np.ndarray:
        """The outputs ``y(r..N+r-1)``, ``(N, ny)``, of one trial with the inputs ``u`` (and state disturbance ``w``)."""
        return self.outputs(self.simulate(u, w))

    def state_jacobians(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""``(A_t, B_t)`` of the step, ``(N, nx, nx)`` and ``(N, nx, nu)``, along states ``X`` and inputs ``U``
        (compiled C for the arm when a compiler is present, :meth:`CompiledRK4Trial.jacobians`; casadi's otherwise)."""
        if self._compiled is not None:
            return self._compiled.jacobians(X, U)
        return _jacobians(self._jacobian_map("state"), self.N, self.nx, self.nu, X, U)

    def jacobians(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A_t, B_t)`` of the model whose output matrix is :attr:`C`, along states ``X`` ``(>= N, nx)`` and
        inputs ``U`` ``(N, nu)``: the step's (linear output), or those of the output-extended state ``z = (x, y)``
        (nonlinear output; ``(N, nx + ny, nx + ny)`` and ``(N, nx + ny, nu)``)."""
        if self._compiled is not None and self._nz == self.nx:
            return self._compiled.jacobians(X, U)
        return _jacobians(self._jacobian_map("model"), self.N, self._nz, self.nu, X, U)

    def linearised(self, u: Any = None, x: Any = None) -> Any:
        r"""The lifted LTI linearisation (a :class:`~workbench.lifted.LiftedSystem`) for designing linear laws.

        At the state ``x`` (default the trial's ``x0``) and the input ``u`` (a value ``(nu,)``, or a trial
        input ``(N, nu)`` whose first sample is taken; default zero): Jacobians of the step and of the
        output map, lifted over ``N`` samples from :math:`\delta x(0) = x_0 - x` (the deviation model of
        :meth:`NonlinearPlant.linearise`; give an equilibrium ``(x, u)`` for a model valid near it).

        Raises
        ------
        DimensionError
            The linearisation's relative degree differs from the trial's ``r`` (the pairing of ``u(i)``
            with ``y(i + r)`` would not be the model's).
        """
        from .lifted import lift
        from .plants import Plant

        owner = f"NonlinearTrial{f' {self.name!r}' if self.name else ''}.linearised"
        xs = self.x0 if x is None else _vector(owner, "x", x, self.nx)
        if u is None:
            us = np.zeros(self.nu)
        else:
            arr = as_real_array(owner, "u", u)
            if arr.ndim == 2 or (arr.ndim == 1 and arr.size == self.N * self.nu and arr.size != self.nu):
                arr = as_trial_signal(owner, "u", arr, self.N, self.nu)[0]
            us = _vector(owner, "u", arr, self.nu)
        S = _symbols(self.step)
        xx, uu = S.sym("x", self.nx), S.sym("u", self.nu)
        xn = self.step(xx, uu)
        jac = ca.Function("step_jacobian", [xx, uu], [ca.jacobian(xn, xx), ca.jacobian(xn, uu)])
        A, B = (np.asarray(m, dtype=float).reshape(self.nx, -1) for m in jac(xs, us))
        Ch = np.asarray(self._output_jacobian_at(ca.DM(xs)), dtype=float).reshape(self.ny, self.nx)
        plant = Plant.from_ss(A, B, Ch, np.zeros((self.ny, self.nu)), dt=self.dt,
                              name=f"{self.name} linearised" if self.name else "linearised")
        lifted = lift(plant, self.N, x0=self.x0 - xs)
        if lifted.r != self.r:
            raise DimensionError(
                f"{owner}: the linearisation at x = {xs.tolist()}, u = {us.tolist()} has relative degree {lifted.r}"
                f" (first non-zero Markov parameter), but the trial pairs u(i) with y(i + {self.r}) (r = {self.r});"
                f" build the trial with r={lifted.r}"
            )
        return lifted

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return f"<NonlinearTrial{label}: N={self.N}, {self.nx} states, {self.nu} input(s), {self.ny} output(s)>"


# ---------------------------------------------------------------------------- compiled trials
#: Flags of the compiled trial: optimised, and no contraction into fused multiply-adds (``-ffp-contract=off``)
#: and no ``-ffast-math``, so that the C code rounds exactly like casadi's virtual machine.
COMPILE_FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")

_LIBRARIES: dict[str, Any] = {}  # content hash of the C source -> ctypes library, or the reason it failed
_TEMPDIRS: list[Any] = []  # private build directories when the disk cache cannot be used

_DRIVER = r"""
/* The trial loop (workbench.nonlinear.CompiledRK4Trial): N periods, each with the sampled feedback
   u = v(i) - K x(i) held over n RK4 sub-steps of h. */
#define WB_NX {nx}
#define WB_NU {nu}
int wb_trial(const casadi_real* x0, const casadi_real* V, const casadi_real* K, casadi_real h, int n, int N,
             casadi_real* X) {{
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_int iw[{sz_iw}];
  casadi_real w[{sz_w}];
  casadi_real x[WB_NX], u[WB_NU], xn[WB_NX];
  int i, j, k, s;
  for (k = 0; k < WB_NX; ++k) x[k] = x0[k];
  for (i = 0; i < N; ++i) {{
    for (j = 0; j < WB_NU; ++j) {{  /* u_j = v_j - K_j0 x_0 - K_j1 x_1 - ..., structural zeros left out */
      u[j] = V[i * WB_NU + j];
      for (k = 0; k < WB_NX; ++k)
        if (K[j * WB_NX + k] != 0.0) u[j] = u[j] - K[j * WB_NX + k] * x[k];
    }}
    for (s = 0; s < n; ++s) {{
      arg[0] = x; arg[1] = u; arg[2] = &h; res[0] = xn;
      if (wb_rk4_substep(arg, res, iw, w, 0)) return 1;
      for (k = 0; k < WB_NX; ++k) x[k] = xn[k];
    }}
    for (k = 0; k < WB_NX; ++k) X[i * WB_NX + k] = x[k];
  }}
  return 0;
}}

/* The Jacobians of the period map at each (x(i), v(i)), i < N, by the chain rule over the sub-steps:
   P = dx/dx(i), G = dx/du; per sub-step P <- Jx P, G <- Jx G + Ju (Jx, Ju of wb_rk4_jacobian, dense and
   column-major); with u = v - K x(i), A_i = P - G K and B_i = G (row-major). */
int wb_jacobians(const casadi_real* X, const casadi_real* V, const casadi_real* K, casadi_real h, int n, int N,
                 casadi_real* A, casadi_real* B) {{
  const casadi_real* arg[{sz_arg}];
  casadi_real* res[{sz_res}];
  casadi_int iw[{sz_iw}];
  casadi_real w[{sz_w}];
  casadi_real x[WB_NX], u[WB_NU], xn[WB_NX], Jx[WB_NX * WB_NX], Ju[WB_NX * WB_NU];
  casadi_real P[WB_NX * WB_NX], G[WB_NX * WB_NU], P1[WB_NX * WB_NX], G1[WB_NX * WB_NU];
  int i, j, k, r, c, s;
  for (i = 0; i < N; ++i) {{
    for (k = 0; k < WB_NX; ++k) x[k] = X[i * WB_NX + k];
    for (j = 0; j < WB_NU; ++j) {{
      u[j] = V[i * WB_NU + j];
      for (k = 0; k < WB_NX; ++k)
        if (K[j * WB_NX + k] != 0.0) u[j] = u[j] - K[j * WB_NX + k] * x[k];
    }}
    for (k = 0; k < WB_NX * WB_NX; ++k) P[k] = 0.0;
    for (k = 0; k < WB_NX; ++k) P[k * WB_NX + k] = 1.0;
    for (k = 0; k < WB_NX * WB_NU; ++k) G[k] = 0.0;
    for (s = 0; s < n; ++s) {{
      arg[0] = x; arg[1] = u; arg[2] = &h; res[0] = xn; res[1] = Jx; res[2] = Ju;
      if (wb_rk4_jacobian(arg, res, iw, w, 0)) return 1;
      for (r = 0; r < WB_NX; ++r) {{
        for (c = 0; c < WB_NX; ++c) {{
          casadi_real acc = 0.0;
          for (k = 0; k < WB_NX; ++k) acc += Jx[r + k * WB_NX] * P[k * WB_NX + c];
          P1[r * WB_NX + c] = acc;
        }}
        for (c = 0; c < WB_NU; ++c) {{
          casadi_real acc = Ju[r + c * WB_NX];
          for (k = 0; k < WB_NX; ++k) acc += Jx[r + k * WB_NX] * G[k * WB_NU + c];
          G1[r * WB_NU + c] = acc;
        }}
      }}
      for (k = 0; k < WB_NX * WB_NX; ++k) P[k] = P1[k];
      for (k = 0; k < WB_NX * WB_NU; ++k) G[k] = G1[k];
      for (k = 0; k < WB_NX; ++k) x[k] = xn[k];
    }}
    for (r = 0; r < WB_NX; ++r) {{
      for (c = 0; c < WB_NX; ++c) {{
        casadi_real acc = P[r * WB_NX + c];
        for (j = 0; j < WB_NU; ++j) acc -= G[r * WB_NU + j] * K[j * WB_NX + c];
        A[(i * WB_NX + r) * WB_NX + c] = acc;
      }}
      for (c = 0; c < WB_NU; ++c) B[(i * WB_NX + r) * WB_NU + c] = G[r * WB_NU + c];
    }}
  }}
  return 0;
}}
"""


def c_compiler() -> str | None:
    """The C compiler of the compiled trials: ``$CC`` if it names a program on the PATH, else ``gcc``, else ``cc``."""
    import shutil

    for name in (os.environ.get("CC", "").strip(), "gcc", "cc"):
        if name and (path := shutil.which(name)):
            return path
    return None


def compiled_unavailable() -> str | None:
    """Why trials cannot be compiled here (``WORKBENCH_NO_JIT`` set, no C compiler), or None if they can."""
    if os.environ.get("WORKBENCH_NO_JIT", "").strip().lower() in ("1", "true", "yes", "on"):
        return "WORKBENCH_NO_JIT is set"
    if c_compiler() is None:
        return "no C compiler (gcc or cc) on the PATH"
    return None


def cache_dir() -> Path | None:
    """The on-disk cache of compiled trials, ``$XDG_CACHE_HOME/ilc-workbench/compiled`` (default ``~/.cache/...``).

    Created private (mode 0700). None (compile in a temporary directory for this process only) when it cannot be
    created, or is not owned by this user, or others can write to it: a library loaded from there runs code.
    """
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    path = Path(base) / "ilc-workbench" / "compiled"
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        infos = (path.stat(), path.parent.stat())  # the parent too: its owner could swap the directory
    except OSError:
        return None
    if hasattr(os, "getuid") and any(st.st_uid != os.getuid() or st.st_mode & 0o022 for st in infos):
        return None
    return path


def _library(source: str, stem: str) -> Any:
    """The shared library compiled from ``source``, loaded with ctypes; cached in the process and on disk.

    The file name carries a hash of the source, the compiler and the flags (a changed model or compiler builds
    a new library); it is written under a temporary name and renamed, so concurrent processes never load a
    half-written file. Returns the reason (a str) when compilation fails.
    """
    import ctypes
    import hashlib
    import subprocess
    import tempfile

    cc = c_compiler()
    key = [source, str(cc), *COMPILE_FLAGS, ca.__version__, sys.platform, platform.machine()]
    digest = hashlib.sha256("\0".join(key).encode()).hexdigest()[:20]
    if digest in _LIBRARIES:
        return _LIBRARIES[digest]
    where = cache_dir()
    tmp = None
    if where is None:
        tmp = tempfile.TemporaryDirectory(prefix="workbench-compiled-")
        where = Path(tmp.name)
    lib_path = where / f"{stem}-{digest}.so"
    lib: Any = None
    if lib_path.exists():  # built earlier by this user (the directory is private)
        try:
            lib = ctypes.CDLL(str(lib_path))
        except OSError:
            lib = None  # a stale or foreign file: build it again
    if lib is None:
        c_name = so_tmp = ""
        try:
            fd, c_name = tempfile.mkstemp(suffix=".c", prefix=f"{stem}-", dir=where)
            with os.fdopen(fd, "w") as fh:
                fh.write(source)
            so_tmp = c_name[:-2] + ".so"
            subprocess.run([str(cc), *COMPILE_FLAGS, c_name, "-o", so_tmp, "-lm"], check=True, capture_output=True,
                           text=True, timeout=300)
            os.replace(so_tmp, lib_path)
            lib = ctypes.CDLL(str(lib_path))
        except (OSError, subprocess.SubprocessError) as exc:
            detail = getattr(exc, "stderr", "") or str(exc)
            _LIBRARIES[digest] = f"compiling with {cc} failed ({detail.strip().splitlines()[0] if detail.strip() else exc})"
            return _LIBRARIES[digest]
        finally:
            for leftover in (c_name, so_tmp):
                if leftover:
                    with contextlib.suppress(OSError):
                        os.remove(leftover)
    _LIBRARIES[digest] = lib
    if tmp is not None:  # the library stays mapped; the directory goes with the process
        _TEMPDIRS.append(tmp)
    return lib


class CompiledRK4Trial:
    r"""A trial of :math:`\dot x = f(x, u)` under the sampled state feedback :math:`u(i) = v(i) - K x(i)`, compiled C.

    Each period holds :math:`u(i)` over ``n`` classical RK4 sub-steps of ``h = T / n``, the arithmetic of
    ``NonlinearPlant(f).discretize(T, n).with_state_feedback(K)`` operation for operation: casadi's code
    generator writes the sub-step :func:`_rk4_substep` (``h`` an input) as C, a C loop runs the periods and
    sub-steps, and the whole trial is one ctypes call. Compiled with :data:`COMPILE_FLAGS` (no fused
    multiply-adds, no fast-math), the states agree with casadi's evaluation to round-off (bit for bit here).
    The library depends on ``f`` alone (``K``, ``T``, ``n`` are arguments): one per model, cached in the
    process and on disk (:func:`cache_dir`).

    Build it with :meth:`build`, which returns None (and says why once on stderr) when there is no C
    compiler, ``WORKBENCH_NO_JIT`` is set or compilation fails; the caller then takes casadi's path.
    """

    def __init__(self, function: Any, jacobians: Any, nx: int, nu: int, K: np.ndarray, T: float, n: int) -> None:
        self._fn = function
        self._jac = jacobians
        self.nx, self.nu, self.n = nx, nu, n
        self.T = T
        self.h = T / n  # as in NonlinearPlant._rk4_step
        self.K = np.ascontiguousarray(K, dtype=float)

    @classmethod
    def build(cls, f: ca.Function, K: Any, T: float, n: int, what: str = "compiled trial",
              fallback: str = "casadi's evaluation") -> CompiledRK4Trial | None:
        """The compiled trial of the continuous model ``f`` ``(x, u) -> x_dot`` (an SX Function), feedback ``K``
        ``(nu, nx)``, period ``T``, ``n`` sub-steps; None when it cannot be compiled (a one-line notice)."""
        import ctypes

        owner = "CompiledRK4Trial.build"
        if not isinstance(f, ca.Function) or f.n_in() != 2 or f.n_out() != 1:
            raise ArgumentTypeError(f"{owner}: f must be a casadi Function (x, u) -> x_dot; got {f!r}")
        nx, nu = int(f.numel_in(0)), int(f.numel_in(1))
        K = as_real_array(owner, "K", K, ndim=2)
        check_shape(owner, "K", K, (nu, nx))
        T, n = positive_float(owner, "T", T), positive_int(owner, "n", n)
        reason = compiled_unavailable()
        if not f.is_a("SXFunction"):
            reason = "the model is not a casadi SX Function (code generation needs the scalar graph)"
        if reason is not None:
            _jit.notice(what, fallback, reason)
            return None
        x, u, h = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("h")
        xn = _rk4_substep(f, x, u, h)
        sub = ca.Function("wb_rk4_substep", [x, u, h], [xn], ["x", "u", "h"], ["x_next"])
        jac = ca.Function("wb_rk4_jacobian", [x, u, h], [xn, ca.densify(ca.jacobian(xn, x)), ca.densify(ca.jacobian(xn, u))],
                          ["x", "u", "h"], ["x_next", "Jx", "Ju"])
        cg = ca.CodeGenerator("wb_trial.c", {"with_header": False, "casadi_real": "double"})
        cg.add(sub)
        cg.add(jac)
        sizes = {k: max(1, getattr(sub, f"sz_{k}")(), getattr(jac, f"sz_{k}")()) for k in ("arg", "res", "iw", "w")}
        source = cg.dump() + _DRIVER.format(nx=nx, nu=nu, **{f"sz_{k}": v for k, v in sizes.items()})
        lib = _library(source, "wb_trial")
        if isinstance(lib, str):
            _jit.notice(what, fallback, lib)
            return None
        ptr, c_int = ctypes.POINTER(ctypes.c_double), ctypes.c_int
        fn, jac_fn = lib.wb_trial, lib.wb_jacobians
        fn.argtypes = [ptr, ptr, ptr, ctypes.c_double, c_int, c_int, ptr]
        jac_fn.argtypes = [ptr, ptr, ptr, ctypes.c_double, c_int, c_int, ptr, ptr]
        fn.restype = jac_fn.restype = c_int
        return cls(fn, jac_fn, nx, nu, K, T, n)

    def __call__(self, x0: Any, V: Any) -> np.ndarray:
        """The states ``x(0..N)``, ``(N + 1, nx)``, from ``x0`` ``(nx,)`` for the inputs ``v`` ``(N, nu)``."""
        import ctypes

        x0 = np.ascontiguousarray(x0, dtype=float).reshape(self.nx)
        V = np.ascontiguousarray(V, dtype=float)
        N = V.shape[0]
        if V.shape != (N, self.nu):
            raise DimensionError(f"CompiledRK4Trial: v must have shape (N, {self.nu}); got {V.shape}")
        X = np.empty((N + 1, self.nx))
        X[0] = x0
        ptr = ctypes.POINTER(ctypes.c_double)
        rc = self._fn(x0.ctypes.data_as(ptr), V.ctypes.data_as(ptr), self.K.ctypes.data_as(ptr), self.h, self.n, N,
                      X[1:].ctypes.data_as(ptr))
        if rc:
            raise SolverFailure(f"CompiledRK4Trial: the generated RK4 sub-step returned the error code {rc}")
        return X

    def jacobians(self, X: Any, V: Any) -> tuple[np.ndarray, np.ndarray]:
        r"""``(A_t, B_t)``, ``(N, nx, nx)`` and ``(N, nx, nu)``: the Jacobians of the period map
        :math:`x(i+1) = F(x(i), v(i))` at the states ``X`` ``(>= N, nx)`` and inputs ``v`` ``(N, nu)``.

        By the chain rule over the sub-steps (each sub-step's Jacobian generated by casadi), with
        :math:`u = v - K x` inside: :math:`A = \partial F/\partial x - (\partial F/\partial u) K`,
        :math:`B = \partial F/\partial u`. The same derivative as casadi's of the unrolled step, summed in another
        order: they agree to round-off (not bit for bit).
        """
        import ctypes

        V = np.ascontiguousarray(V, dtype=float)
        N = V.shape[0]
        X = np.ascontiguousarray(np.asarray(X, dtype=float)[:N])
        if V.shape != (N, self.nu) or X.shape != (N, self.nx):
            raise DimensionError(f"CompiledRK4Trial.jacobians: X must have >= N rows of {self.nx} and v shape (N, "
                                 f"{self.nu}); got {X.shape} and {V.shape}")
        A, B = np.empty((N, self.nx, self.nx)), np.empty((N, self.nx, self.nu))
        ptr = ctypes.POINTER(ctypes.c_double)
        rc = self._jac(X.ctypes.data_as(ptr), V.ctypes.data_as(ptr), self.K.ctypes.data_as(ptr), self.h, self.n, N,
                       A.ctypes.data_as(ptr), B.ctypes.data_as(ptr))
        if rc:
            raise SolverFailure(f"CompiledRK4Trial: the generated RK4 Jacobian returned the error code {rc}")
        return A, B
