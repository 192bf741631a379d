r"""Wang and Chen's adaptive learning loop (section 3.4) for the chain-of-integrators plant

.. math:: \dot x_{i-1} = x_i\ (i = 2..n), \qquad \dot x_n = x^T a + u, \qquad y = C x,

with unknown :math:`a, C`. Per trial :math:`k`:

* Step 1: the stable inverse of the current model :math:`\hat G_k = (\hat a_k, \hat C_k)` maps the
  error :math:`e_k` to :math:`u^e_{k+1}, x^e_{k+1}` (eqs. (19)-(20)); with the forgetting factor
  :math:`\alpha`, :math:`u^d_{k+1} = u^d_k + \alpha u^e_{k+1}`, :math:`x^d_{k+1} = x^d_k + \alpha x^e_{k+1}`
  (eqs. (23)-(24));
* Step 2: the trial runs with :math:`u^d_{k+1}` as feed-forward and the adaptive backstepping
  controller regulating :math:`x \to x^d_{k+1}` (eqs. (25)-(30));
* Steps 3-4: the error :math:`e_{k+1}` and the least-squares estimates :math:`\hat a_{k+1}` (filtered by
  :math:`1/(s + \lambda)`, with the memory factor :math:`d_k`, eqs. (31)-(34)) and :math:`\hat C_{k+1}`
  (eq. (35)).

The trial before the first (``k = 0``) is not run: :math:`u^d_0 = 0`, :math:`x^d_0 = 0` give
:math:`y_0 = 0` and :math:`e_0 = y_d`. The inverse needs pre-actuation before :math:`t = 0` (an
unstable zero) and post-actuation after :math:`T`: every trial runs on the extended grid the
stable inverse returns, from rest, and the error is measured on :math:`[0, T]`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import DimensionError, OutOfRangeError
from ..plants import Plant

__all__ = [
    "AdaptiveSettings", "TrialRecord", "adaptive_learning", "chain_plant", "memory_factor",
]



def chain_plant(a, C, name: str = "") -> Plant:
    """The continuous chain-of-integrators plant :math:`(a, C)` of Wang and Chen's Sigma_2."""
    a = np.asarray(a, dtype=float).reshape(-1)
    C = np.asarray(C, dtype=float).reshape(1, -1)
    n = a.size
    if C.shape[1] != n:
        raise DimensionError(f"chain_plant: a has {n} entries, C has {C.shape[1]}")
    A = np.eye(n, k=1)
    A[-1, :] = a
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    return Plant.from_ss(A, B, C, dt=None, name=name)


@dataclass(frozen=True)
class AdaptiveSettings:
    """The loop's constants (none printed in the paper; see the problem files)."""

    c: tuple[float, ...]            # backstepping gains c_i > 0
    Gamma: float                    # adaptation gain (times the identity)
    lam: float                      # least-squares filter 1 / (s + lam)
    alpha: float = 1.0              # forgetting factor of eqs. (23)-(24)
    memory: str | float = "average"  # d_k of eq. (31): a number, or "average" (d_k = k / (k + 1))
    dt: float = 0.01                # s, the grid of the simulation and of the inverse

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha <= 1.0:
            raise OutOfRangeError(f"AdaptiveSettings: the forgetting factor alpha must be in (0, 1]; got {self.alpha}")
        if not (self.dt > 0 and self.lam > 0 and self.Gamma > 0 and all(c > 0 for c in self.c)):
            raise OutOfRangeError("AdaptiveSettings: dt, lam, Gamma and every c_i must be positive")
        memory_factor(self.memory, 1)  # refuse a bad memory factor before any trial runs


@dataclass
class TrialRecord:
    """One trial: the estimates after it and its error (Tables 1 and 2 print these per ``k``)."""

    k: int
    e_inf: float
    a_hat: np.ndarray
    c_hat: np.ndarray
    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    u: np.ndarray = field(repr=False)


def memory_factor(memory: str | float, k: int) -> float:
    """:math:`d_k` of eq. (31) for the estimate after trial ``k`` (``k = 1, 2, ...``)."""
    if memory == "average":
        return k / (k + 1.0)
    d = float(memory)
    if not 0.0 <= d < 1.0:
        raise OutOfRangeError(f"memory factor d_k must be in [0, 1); got {memory}")
    return d


def adaptive_learning(a_true, C_true, a0, C0, y_d: Callable[[np.ndarray, int], np.ndarray], T: float,
                      n_trials: int, settings: AdaptiveSettings) -> list[TrialRecord]:
    """Run Wang and Chen's loop for ``n_trials`` trials; returns one record per trial ``k = 1..``.

    ``y_d(t, j)`` is the ``j``-th derivative of the desired output (zero outside ``[0, T]``).
    """
    from ..identification import estimate_chain, estimate_output_map
    from ..inversion import stable_inverse
    from .feedback import AdaptiveBackstepping

    a_true = np.asarray(a_true, dtype=float)
    C_true = np.asarray(C_true, dtype=float)
    a_hat, C_hat = np.asarray(a0, dtype=float).copy(), np.asarray(C0, dtype=float).copy()
    n = a_true.size
    t_trial = np.arange(0.0, T + settings.dt / 2, settings.dt)
    r = chain_plant(a_true, C_true).relative_degree
    ydt = np.column_stack([y_d(t_trial, j) for j in range(r + 1)])
    # trial 0 is not run: u_0 = 0, x_0 = 0, so e_0 = y_d
    e_derivs = ydt.copy()
    u_d = x_d = grid = None
    ctrl = AdaptiveBackstepping(n, np.asarray(settings.c, dtype=float), settings.Gamma * np.eye(n))
    records = []
    t_err = t_trial  # the grid of the error being inverted: [0, T] first, then the whole trial
    for k in range(1, n_trials + 1):
        model = chain_plant(a_hat, C_hat)
        inv = stable_inverse(model, e_derivs, t_err - t_err[0])
        inv_t = inv.t + t_err[0]
        if grid is None:
            grid = inv_t
            u_d = np.zeros(grid.size)
            x_d = np.zeros((grid.size, n))
        inv = dataclasses.replace(inv, t=inv_t)
        ue = np.interp(grid, inv.t, inv.u, left=0.0, right=0.0)
        xe = np.column_stack([np.interp(grid, inv.t, inv.x[:, j], left=0.0, right=0.0) for j in range(n)])
        u_d = u_d + settings.alpha * ue
        x_d = x_d + settings.alpha * xe
        sim = ctrl.simulate(a_true, C_true, a_hat, x_d, u_d, grid, np.zeros(n), a_hat.copy())
        y = np.asarray(sim.y).reshape(-1)
        # the error over the whole trial (y_d = 0 before 0 and after T): what happens during the
        # pre- and post-actuation is learned too; the tables' norm is over [0, T]
        e_full = y_d(grid, 0) - y
        on = (grid >= -1e-9) & (grid <= T + 1e-9)
        e_inf = float(np.max(np.abs(e_full[on])))
        est = estimate_chain(grid, np.asarray(sim.x), np.asarray(sim.u).reshape(-1), settings.lam, a_prev=a_hat,
                             memory=memory_factor(settings.memory, k))
        a_hat = np.asarray(est.a, dtype=float)
        C_hat = np.asarray(estimate_output_map(np.asarray(sim.x), y)[0], dtype=float).reshape(-1)
        records.append(TrialRecord(k=k, e_inf=e_inf, a_hat=a_hat.copy(), c_hat=C_hat.copy(), t=grid, y=y,
                                   u=np.asarray(sim.u).reshape(-1)))
        t_err = grid
        e_derivs = _derivatives(grid, e_full, r)
    return records


def _derivatives(t: np.ndarray, e: np.ndarray, r: int) -> np.ndarray:
    """``[e, e', ..., e^(r)]`` of a sampled error by a quintic interpolating spline."""
    from scipy.interpolate import make_interp_spline

    spl = make_interp_spline(t, e, k=5)
    return np.column_stack([spl(t, nu=j) for j in range(r + 1)])
