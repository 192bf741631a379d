r"""Feedback loops as plants: learning on top of a controller, at its input or its reference.

A plant :math:`G` under a feedback controller :math:`C` (both LTI, in state space) is itself an LTI
system from the learning signal :math:`v` to the plant's output :math:`y`; ILC then designs on that
loop as on any plant. The two standard configurations (Bristow, Tharayil and Alleyne, "A survey of
iterative learning control", IEEE Control Systems Magazine 26(3), 2006, Fig. 3):

- learning at the **input**: the loop regulates to zero and the learned feedforward is added to
  the control signal, :math:`u = C(0 - y) + v`, so that

  .. math:: y = \frac{G}{1 + G C}\, v \qquad (\text{MIMO: } (I + G C)^{-1} G);

- learning at the **reference**: the loop's reference is learned, :math:`u = C (v - y)`, so that

  .. math:: y = \frac{G C}{1 + G C}\, v \qquad (\text{MIMO: } (I + G C)^{-1} G C).

The loop is closed in state space. With :math:`P = (A_p, B_p, C_p, D_p)`,
:math:`K = (A_c, B_c, C_c, D_c)`, :math:`u = C_c x_c + D_c e + a v`, :math:`e = b v - y`
(:math:`a = I, b = 0` at the input; :math:`a = 0, b = I` at the reference), the plant input solves
:math:`(I + D_c D_p) u = -D_c C_p x_p + C_c x_c + (D_c b + a) v`; a loop with
:math:`D_c D_p \ne 0` (an algebraic loop) is **solved exactly** when :math:`I + D_c D_p` is
invertible (a well-posed loop) and refused with an ``ArgumentError`` when it is singular.

Sampling (the learning runs on a sampled loop): a continuous plant with a continuous controller is
closed in continuous time and the whole loop is sampled with a zero-order hold (``method="zoh"``:
the learning signal is held); with ``method="tustin"`` the plant is sampled with a zero-order hold
and the controller by Tustin's rule (it runs in the computer), and the loop is closed in discrete
time. A discrete controller: the plant is sampled with a zero-order hold at the controller's period
and the loop is closed in discrete time.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg as sla

from ._validation import as_real_array, positive_float
from .exceptions import ArgumentError, ChoiceError, DimensionError, ImproperError, TimeDomainError
from .plants import Plant, PlantLike, as_plant

__all__ = ["LEARN_AT", "METHODS", "PID", "ClosedLoop"]

#: Where the learning signal enters the loop.
LEARN_AT = ("input", "reference")
#: How a continuous loop (or a continuous controller) is sampled.
METHODS = ("zoh", "tustin")

#: ``I + D_c D_p`` with a condition number above this is an ill-posed loop.
_ILL_POSED = 1e12


def _close(P: Plant, K: Plant, learn_at: str, owner: str) -> tuple[np.ndarray, ...]:
    """The state-space matrices of the loop of ``P`` and ``K`` (same time domain), state ``[x_p, x_c]``."""
    nu, ny = P.nu, P.ny
    width = nu if learn_at == "input" else ny
    a = np.eye(nu) if learn_at == "input" else np.zeros((nu, width))  # v -> u directly
    b = np.zeros((ny, width)) if learn_at == "input" else np.eye(ny)  # v -> the loop's reference
    M = np.eye(nu) + K.D @ P.D
    if np.linalg.cond(M) > _ILL_POSED:
        raise ArgumentError(
            f"{owner}: the loop is ill-posed: I + D_controller D_plant is singular (D_plant ="
            f" {P.D.tolist()}, D_controller = {K.D.tolist()}), so the algebraic loop u = C(v - y)"
            " has no unique solution; give the plant or the controller a strictly proper part"
        )
    # u = Ux x + Uv v with x = [x_p, x_c]
    Ux = np.linalg.solve(M, np.hstack([-K.D @ P.C, K.C]))
    Uv = np.linalg.solve(M, K.D @ b + a)
    # y = Cy x + Dy v ; e = b v - y
    Cy = np.hstack([P.C, np.zeros((ny, K.nx))]) + P.D @ Ux
    Dy = P.D @ Uv
    Bu = np.vstack([P.B, np.zeros((K.nx, nu))])  # where u enters the state
    Be = np.vstack([np.zeros((P.nx, ny)), K.B])  # where e enters the state
    A = sla.block_diag(P.A, K.A) + Bu @ Ux - Be @ Cy
    B = Bu @ Uv + Be @ (b - Dy)
    return A, B, Cy, Dy


class ClosedLoop(Plant):
    r"""A plant under feedback control, seen from the learning signal (see the module docstring).

    A subclass of :class:`~workbench.plants.Plant`: ``lift``, ``learning_criterion``,
    ``discretize``, ``run_trials`` and every ``Plant`` method take it as they are. Its input is the
    learning signal (``nu`` channels at the input, ``ny`` at the reference), its outputs the plant's
    outputs; its state is ``[x_plant, x_controller]``.

    Parameters
    ----------
    plant : Plant or python-control LTI system
        The plant, ``nu`` inputs and ``ny`` outputs, continuous or discrete.
    controller : Plant or python-control LTI system
        The feedback controller from the ``ny`` errors ``reference - y`` to the ``nu`` plant inputs,
        continuous or discrete (e.g. :func:`PID`).
    learn_at : {"input", "reference"}
        Where learning acts: added to the control signal, or as the loop's reference.
    method : {"zoh", "tustin"}
        How a continuous controller is sampled: ``"zoh"`` samples the continuous loop as a whole
        (here, or by :meth:`discretize`), or the controller with a zero-order hold when the plant
        is discrete; ``"tustin"`` samples the controller by Tustin's rule and closes the loop in
        discrete time. A discrete controller allows only ``"zoh"`` (there is nothing to sample).
    name : str
        Used in messages and reports.
    dt : float, optional
        Sample the loop at this period at once (``ClosedLoop(P, K, dt=T)`` is
        ``ClosedLoop(P, K).discretize(T)``). Must match a discrete part's period.

    Attributes
    ----------
    plant, controller : Plant
        The parts as given (python-control systems converted), continuous or discrete.
    learn_at, method : str
        As given.

    Raises
    ------
    ChoiceError
        For an unknown ``learn_at`` or ``method``, or ``method="tustin"`` with a discrete controller.
    DimensionError
        When the controller does not map the plant's ``ny`` outputs to its ``nu`` inputs.
    TimeDomainError
        When a discrete plant and a discrete controller (or ``dt``) have different periods.
    ArgumentError
        For an ill-posed algebraic loop (``I + D_c D_p`` singular).

    Notes
    -----
    An unstable loop is constructed (it may still be learned over a finite trial):
    :meth:`is_stable` says so, and the frequency-domain criteria refuse it with an
    ``UnstableSystemError`` that lists the loop's unstable poles.
    """

    plant: Plant
    controller: Plant
    learn_at: str
    method: str

    def __init__(
        self,
        plant: PlantLike,
        controller: PlantLike,
        learn_at: str = "input",
        method: str = "zoh",
        name: str = "",
        *,
        dt: float | None = None,
    ) -> None:
        owner = f"ClosedLoop{f' {name!r}' if name else ''}"
        P = as_plant(plant, owner=owner, argument="plant")
        K = as_plant(controller, owner=owner, argument="controller")
        if learn_at not in LEARN_AT:
            raise ChoiceError(f"{owner}: learn_at must be one of {LEARN_AT}; got {learn_at!r}")
        if method not in METHODS:
            raise ChoiceError(f"{owner}: method must be one of {METHODS}; got {method!r}")
        if K.nu != P.ny or K.ny != P.nu:
            raise DimensionError(
                f"{owner}: the controller must map the plant's {P.ny} output(s) to its {P.nu}"
                f" input(s), i.e. have {P.ny} input(s) and {P.nu} output(s); got a controller with"
                f" {K.nu} input(s) and {K.ny} output(s)"
            )
        if method == "tustin" and K.is_discrete:
            raise ChoiceError(
                f"{owner}: method='tustin' samples a continuous controller; this controller is"
                f" already discrete (dt={K.dt:g}): use method='zoh' (the plant is sampled with a"
                " zero-order hold)"
            )
        T = None if dt is None else positive_float(owner, "dt", dt)
        periods = {f"{what} dt": p.dt for what, p in (("plant", P), ("controller", K)) if p.is_discrete}
        if T is not None:
            periods["dt"] = T
        if len(set(periods.values())) > 1:
            raise TimeDomainError(
                f"{owner}: the sampling periods differ ("
                + ", ".join(f"{k}={v:g}" for k, v in periods.items())
                + "); resample one part first"
            )
        period = next(iter(periods.values()), None)
        if period is None:  # all continuous: close in continuous time
            matrices = _close(P, K, learn_at, owner)
        elif method == "zoh" and not P.is_discrete and not K.is_discrete:
            # the continuous loop, sampled as a whole with the learning signal held
            A, B, C, D = _close(P, K, learn_at, owner)
            cont = Plant(A, B, C, D, None, name)
            sampled = cont.discretize(period)
            matrices = (sampled.A, sampled.B, sampled.C, sampled.D)
        else:
            Pd = P if P.is_discrete else P.discretize(period, "zoh")
            Kd = K if K.is_discrete else K.discretize(period, method)
            matrices = _close(Pd, Kd, learn_at, owner)
        super().__init__(*matrices, period, name)
        object.__setattr__(self, "plant", P)
        object.__setattr__(self, "controller", K)
        object.__setattr__(self, "learn_at", learn_at)
        object.__setattr__(self, "method", method)

    def __setattr__(self, key: str, value: object) -> None:
        # a frozen dataclass only guards its own class; a loop is as immutable as a Plant
        raise dataclasses.FrozenInstanceError(f"cannot assign to field {key!r} of an immutable ClosedLoop")

    def __delattr__(self, key: str) -> None:
        raise dataclasses.FrozenInstanceError(f"cannot delete field {key!r} of an immutable ClosedLoop")

    # ------------------------------------------------------------------ Plant methods kept a loop
    def discretize(self, T: float, method: str | None = None) -> ClosedLoop:
        """The loop sampled at period ``T`` by its ``method`` (see the class docstring).

        ``method`` may be given only as the loop's own (a loop is sampled as it was built).
        """
        self.require_continuous("discretize")
        if method is not None and method != self.method:
            raise ChoiceError(
                f"{self._label()}: discretize method must be the loop's own method {self.method!r}"
                f" (build ClosedLoop(..., method={method!r}) to sample otherwise); got {method!r}"
            )
        return ClosedLoop(self.plant, self.controller, self.learn_at, self.method, self.name, dt=T)

    def with_name(self, name: str) -> ClosedLoop:
        """The same loop under another name."""
        return ClosedLoop(self.plant, self.controller, self.learn_at, self.method, name, dt=self.dt)

    def _label(self) -> str:
        return f"ClosedLoop{f' {self.name!r}' if self.name else ''}"

    def _instability_hint(self) -> str:
        return (
            f"the controller {self.controller.name!r} does not stabilise the plant"
            f" {self.plant.name!r} (learning at the {self.learn_at}): retune it, or use"
            " lifted_criteria over a finite trial"
        )

    def __repr__(self) -> str:
        kind = "continuous" if self.dt is None else f"discrete, dt={self.dt:g} ({self.method})"
        label = f" {self.name!r}" if self.name else ""
        parts = f"plant {self.plant.name!r} + controller {self.controller.name!r}"
        stable = "stable" if self.is_stable() else "UNSTABLE"
        return (
            f"<ClosedLoop{label}: {parts}, learning at the {self.learn_at}, {self.nx} states,"
            f" {self.nu} input(s), {self.ny} output(s), {kind}, {stable}>"
        )


def PID(
    kp: float, ki: float = 0.0, kd: float = 0.0, tf: float | None = None, dt: float | None = None,
    name: str = "PID",
) -> Plant:
    r"""A PID controller with a filtered derivative, as a controller ``Plant`` (one input, one output).

    .. math:: C(s) = k_p + \frac{k_i}{s} + \frac{k_d\, s}{t_f\, s + 1}

    (Åström and Murray, *Feedback Systems*, 2nd ed., sec. 11.5, eq. (11.10) with the derivative
    filtered by a first-order low-pass of time constant :math:`t_f`). Realised in state space with
    one state per dynamic term (integral :math:`x_i' = e`; filter :math:`x_f' = (e - x_f)/t_f`,
    derivative output :math:`k_d (e - x_f)/t_f`), so nothing cancels. With ``dt``, the discrete
    controller by Tustin's rule, :math:`s = \frac{2}{T}\frac{z-1}{z+1}` (:meth:`Plant.discretize`).

    Parameters
    ----------
    kp, ki, kd : float
        Proportional, integral and derivative gains (finite reals).
    tf : float, optional
        The derivative filter's time constant (s), ``> 0``; required when ``kd != 0`` (a pure
        derivative :math:`k_d s` is improper). With ``kd = 0`` the filtered term is zero and
        ``tf`` only has to be valid.
    dt : float, optional
        Sampling period (s): the Tustin-sampled controller.
    name : str
        The controller's name.

    Raises
    ------
    ImproperError
        ``kd != 0`` without ``tf``.
    """
    owner = f"PID {name!r}"
    gains = {k: float(as_real_array(owner, k, v, ndim=0)) for k, v in (("kp", kp), ("ki", ki), ("kd", kd))}
    kp_, ki_, kd_ = gains["kp"], gains["ki"], gains["kd"]
    tau = None if tf is None else positive_float(owner, "tf", tf)
    if kd_ != 0.0 and tau is None:
        raise ImproperError(
            f"{owner}: kd={kd_:g} needs the derivative filter's time constant tf > 0 (kd s / (tf s + 1));"
            " a pure derivative kd s is improper and has no state-space realisation; got tf=None"
        )
    A, B, C = [], [], []
    if ki_ != 0.0:  # integral: x_i' = e, contributes ki x_i
        A.append(0.0)
        B.append(1.0)
        C.append(ki_)
    D = kp_
    if kd_ != 0.0:  # filtered derivative: x_f' = (e - x_f)/tf, contributes kd (e - x_f)/tf
        assert tau is not None
        A.append(-1.0 / tau)
        B.append(1.0 / tau)
        C.append(-kd_ / tau)
        D += kd_ / tau
    n = len(A)
    ctrl = Plant(np.diag(A).reshape(n, n), np.reshape(B, (n, 1)), np.reshape(C, (1, n)), [[D]], None, name)
    return ctrl if dt is None else ctrl.discretize(positive_float(owner, "dt", dt), "tustin")
