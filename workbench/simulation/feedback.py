r"""Adaptive backstepping tracking control of a chain of integrators: Wang and Chen, eqs. (25)-(30).

Source: X. Z. Wang and D. J. Chen, *Adaptive Learning Control for Nonminimum Phase Systems*
(``shared/papers/004_b2106ca974801572.txt``), section 3.2, which follows Krstic, Kanellakopoulos and
Kokotovic, *Nonlinear and Adaptive Control Design* (1995), the adaptive backstepping design for the
parametric-strict-feedback form.

The plant (:math:`\Sigma_2`) and the desired trajectory of the model (:math:`\Sigma_3`) are

.. math::

    \dot x_i = x_{i+1}\ (i < n),\quad \dot x_n = x^T a + u; \qquad
    \dot x^d_i = x^d_{i+1}\ (i < n),\quad \dot x^d_n = \hat a^T x^d + u^d,

with :math:`a` unknown and :math:`\hat a` the model's estimate. The error :math:`\tilde x = x - x^d`
obeys (:math:`\Sigma_4`) :math:`\dot{\tilde x}_i = \tilde x_{i+1}`,
:math:`\dot{\tilde x}_n = \psi^T a - \hat a^T x^d + u - u^d` with the regressor :math:`\psi = x`.
With :math:`\vartheta` the on-line estimate of :math:`a`, the recursion (eqs. (28)-(30)) is, for
:math:`z_0 = 0`, :math:`\alpha_0 = 0`,

.. math::

    z_i &= \tilde x_i - \alpha_{i-1}(\tilde x_1, \dots, \tilde x_{i-1}), \\
    \alpha_i &= -c_i z_i - z_{i-1} + \sum_{j=1}^{i-1} \frac{\partial \alpha_{i-1}}{\partial \tilde x_j}\tilde x_{j+1},
        \qquad i = 1, \dots, n-1, \\
    \alpha_n &= -c_n z_n - z_{n-1} - \psi^T\vartheta
        + \sum_{j=1}^{n-1} \frac{\partial \alpha_{n-1}}{\partial \tilde x_j}\tilde x_{j+1},

and the control and the adaptation (eqs. (25)-(27)) are

.. math::

    u = u^d + \hat a^T x^d + \alpha_n, \qquad \dot\vartheta = \Gamma \psi z_n .

Two deviations from the printed equations, both forced by the Lyapunov function
:math:`V = \tfrac12 \sum_i z_i^2 + \tfrac12 (a - \vartheta)^T \Gamma^{-1} (a - \vartheta)`:

1. **Sign of** :math:`c_i`. The paper prints :math:`\alpha_i = c_i z_i - z_{i-1} + \dots`. With the
   recursion above, :math:`\dot z_i = -c_i z_i - z_{i-1} + z_{i+1}` (:math:`i < n`) and
   :math:`\dot z_n = -c_n z_n - z_{n-1} + \psi^T (a - \vartheta)`, so the cross terms cancel in
   :math:`\dot V` and the adaptation law cancels the parameter term:

   .. math:: \dot V = -\sum_{i=1}^n c_i z_i^2 \le 0 .

   With the printed :math:`+c_i z_i` the same computation gives :math:`\dot V = +\sum c_i z_i^2`:
   destabilising for the positive gains the design needs. The standard (KKK) sign :math:`-c_i` is used.
2. **The certainty-equivalence term is counted once.** The paper's eq. (25),
   :math:`u = u^d + \tilde u_2 - \tilde x^T\vartheta - (\vartheta - \hat a)^T x^d`, already cancels
   :math:`\psi^T\vartheta - \hat a^T x^d` (its :math:`\tilde u_2` enters as
   :math:`\dot{\tilde x}_n = \psi^T (a - \vartheta) + \tilde u_2`), and eq. (30) subtracts
   :math:`\psi^T \vartheta` once more. Taking (25), (26) and (30) literally leaves
   :math:`\dot V = -\sum c_i z_i^2 - z_n \psi^T\vartheta`, which has no sign. Here :math:`\alpha_n`
   keeps the :math:`-\psi^T\vartheta` of (30) and the control is :math:`u = u^d + \hat a^T x^d + \alpha_n`,
   which equals eq. (25) with :math:`\tilde u_2 = \alpha_n + \psi^T\vartheta` (eq. (30) without its
   :math:`-\psi^T\vartheta`).

The guarantee does not need :math:`\hat a = a`: it needs :math:`(x^d, u^d)` to be a trajectory of the
model with :math:`\hat a` (as the stable inversion of section 3.1 provides). The stabilising functions
are built symbolically (casadi SX) by the recursion for any order :math:`n \ge 1`; the partial
derivatives are casadi's exact ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import as_real_array, as_trial_signal, check_shape, first_non_finite, positive_int
from ..exceptions import BacksteppingDivergenceError, DimensionError, GainError, WorkbenchError  # noqa: F401 - re-exported

__all__ = ["AdaptiveBackstepping", "BacksteppingDivergenceError", "BacksteppingTrial", "GainError"]


@dataclass(frozen=True, eq=False)
class BacksteppingTrial:
    r"""One simulated trial of :meth:`AdaptiveBackstepping.simulate` (``N`` samples, order ``n``).

    Attributes
    ----------
    t : ndarray (N,)
        The time grid.
    x : ndarray (N, n)
        The plant state.
    u : ndarray (N, 1)
        The control :math:`u = u^d + \hat a^T x^d + \alpha_n` at the samples.
    y : ndarray (N, ny)
        The output :math:`y = C x`.
    theta : ndarray (N, n)
        The on-line estimate :math:`\vartheta` of :math:`a`.
    tracking_error : ndarray (N, n)
        :math:`\tilde x = x - x^d`.
    z : ndarray (N, n)
        The backstepping coordinates :math:`z_i` of eq. (28).
    V : ndarray (N,)
        :math:`V = \tfrac12 \sum z_i^2 + \tfrac12 (a - \vartheta)^T \Gamma^{-1} (a - \vartheta)` with the true
        :math:`a`: non-increasing along exact trajectories when :math:`(x^d, u^d)` obey the model.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    tracking_error: np.ndarray
    z: np.ndarray
    V: np.ndarray


class AdaptiveBackstepping:
    r"""The adaptive backstepping tracking controller of Wang and Chen (eqs. (25)-(30)) for order ``n``.

    Parameters
    ----------
    n : int
        Order of the chain of integrators, ``n >= 1``.
    c : float or array_like (n,)
        The gains :math:`c_1, \dots, c_n > 0` (a scalar is used for every step).
    Gamma : float or array_like (n,) or (n, n)
        The adaptation gain :math:`\Gamma`, symmetric positive definite (a scalar means
        :math:`\gamma I`, a vector a diagonal matrix).

    See the module docstring for the equations and the two corrections to the printed ones (the
    sign of :math:`c_i`, and :math:`\psi^T\vartheta` counted once).
    """

    def __init__(self, n: int, c, Gamma):
        owner = "AdaptiveBackstepping"
        self.n = n = positive_int(owner, "n", n)
        c_arr = as_real_array(owner, "c", c)
        if c_arr.ndim == 0:
            c_arr = np.full(n, float(c_arr))
        if c_arr.shape != (n,):
            raise DimensionError(f"{owner}: c must be a scalar or have shape ({n},) (one gain per step); got {c_arr.shape}")
        if not np.all(c_arr > 0):
            raise GainError(f"{owner}: c must be positive (c_i > 0 makes dV/dt = -sum c_i z_i^2 < 0); got {c_arr.tolist()}")
        G = as_real_array(owner, "Gamma", Gamma)
        if G.ndim == 0:
            G = float(G) * np.eye(n)
        elif G.ndim == 1 and G.shape == (n,):
            G = np.diag(G)
        if G.shape != (n, n):
            raise DimensionError(f"{owner}: Gamma must be a scalar, ({n},) or ({n}, {n}); got shape {G.shape}")
        if not np.allclose(G, G.T, rtol=1e-12, atol=1e-14 * max(1.0, float(np.max(np.abs(G))))):
            raise GainError(f"{owner}: Gamma must be symmetric; got {G.tolist()}")
        G = 0.5 * (G + G.T)
        eig = np.linalg.eigvalsh(G)
        if not eig[0] > 0:
            raise GainError(f"{owner}: Gamma must be positive definite; got eigenvalues {eig.tolist()}")
        self.c = c_arr
        self.Gamma = G
        self.Gamma_inv = np.linalg.inv(G)
        for arr in (self.c, self.Gamma, self.Gamma_inv):
            arr.setflags(write=False)
        self._build()
        self._trials: dict[tuple[int, int], ca.Function] = {}

    # ------------------------------------------------------------------ symbolic construction
    def _build(self) -> None:
        n, c = self.n, self.c
        xt = ca.SX.sym("xt", n)      # tracking error x - x_d
        x = ca.SX.sym("x", n)        # plant state (the regressor psi)
        theta = ca.SX.sym("theta", n)
        z: list[ca.SX] = []
        alpha: list[ca.SX] = []
        alpha_prev = ca.SX(0)
        z_prev = ca.SX(0)
        for i in range(n):           # 0-based: step i + 1 of the recursion
            z_i = xt[i] - alpha_prev
            # sum_{j < i} d alpha_{i-1} / d xt_j * xt_{j+1}  (alpha_{i-1} depends on xt_1..xt_{i-1} only)
            drift = ca.SX(0)
            for j in range(i):
                drift += ca.jacobian(alpha_prev, xt[j]) * xt[j + 1]
            a_i = -c[i] * z_i - z_prev + drift
            if i == n - 1:
                a_i = a_i - ca.dot(x, theta)   # the -psi^T theta of eq. (30)
            z.append(z_i)
            alpha.append(a_i)
            alpha_prev, z_prev = a_i, z_i
        Z, A = ca.vertcat(*z), ca.vertcat(*alpha)
        self._alphas = ca.Function("backstepping_alphas", [xt, x, theta], [Z, A], ["xt", "x", "theta"], ["z", "alpha"])

        x_d, u_d, a_hat, a = ca.SX.sym("x_d", n), ca.SX.sym("u_d"), ca.SX.sym("a_hat", n), ca.SX.sym("a", n)
        Zs, As = self._alphas(x - x_d, x, theta)
        u = u_d + ca.dot(a_hat, x_d) + As[n - 1]
        theta_dot = ca.mtimes(ca.DM(self.Gamma), x) * Zs[n - 1]
        self._control = ca.Function("backstepping_control", [x, theta, x_d, u_d, a_hat], [u, theta_dot, Zs],
                                    ["x", "theta", "x_d", "u_d", "a_hat"], ["u", "theta_dot", "z"])
        x_dot = ca.vertcat(x[1:], ca.dot(x, a) + u) if n > 1 else ca.dot(x, a) + u
        self._closed_loop = ca.Function("backstepping_closed_loop", [x, theta, x_d, u_d, a_hat, a],
                                        [x_dot, theta_dot, u], ["x", "theta", "x_d", "u_d", "a_hat", "a"],
                                        ["x_dot", "theta_dot", "u"])

    def alphas(self) -> ca.Function:
        r"""``(xt[n], x[n], theta[n]) -> (z[n], alpha[n])``: the recursion (28)-(30), with :math:`\psi = x`.

        :math:`\alpha_1, \dots, \alpha_{n-1}` depend on ``xt`` only; :math:`\alpha_n` also on
        :math:`\psi^T\vartheta`. For ``n = 2``:
        :math:`\alpha_1 = -c_1\tilde x_1`, :math:`z_2 = \tilde x_2 + c_1 \tilde x_1`,
        :math:`\alpha_2 = -c_2 z_2 - \tilde x_1 - c_1 \tilde x_2 - x^T\vartheta`.
        """
        return self._alphas

    def control_law(self) -> ca.Function:
        r"""``(x, theta, x_d, u_d, a_hat) -> (u, theta_dot, z)``: :math:`u = u^d + \hat a^T x^d + \alpha_n`,
        :math:`\dot\vartheta = \Gamma x z_n` (eqs. (25)-(27) as corrected in the module docstring)."""
        return self._control

    def closed_loop(self) -> ca.Function:
        r"""``(x, theta, x_d, u_d, a_hat, a) -> (x_dot, theta_dot, u)``: plant :math:`\Sigma_2` with the true
        ``a``, controller and adaptation; ``x_d``, ``u_d``, ``a_hat`` are the (time-varying) inputs."""
        return self._closed_loop

    def lyapunov(self, z, a, theta) -> np.ndarray:
        r""":math:`V = \tfrac12 \sum z_i^2 + \tfrac12 (a - \vartheta)^T \Gamma^{-1} (a - \vartheta)` row by row
        (``z``, ``theta`` ``(N, n)``, ``a`` ``(n,)``)."""
        z = np.atleast_2d(np.asarray(z, float))
        e = np.asarray(a, float)[None, :] - np.atleast_2d(np.asarray(theta, float))
        return 0.5 * np.sum(z**2, axis=1) + 0.5 * np.einsum("ki,ij,kj->k", e, self.Gamma_inv, e)

    # ------------------------------------------------------------------ simulation
    def _trial_function(self, N: int, substeps: int) -> ca.Function:
        """One sample interval (RK4, ``substeps`` unrolled steps, inputs linear in time) mapped over ``N - 1`` intervals."""
        key = (N, substeps)
        if key not in self._trials:
            n = self.n
            s = ca.SX.sym("s", 2 * n)
            xd0, xd1 = ca.SX.sym("xd0", n), ca.SX.sym("xd1", n)
            ud0, ud1 = ca.SX.sym("ud0"), ca.SX.sym("ud1")
            a_hat, a, h = ca.SX.sym("a_hat", n), ca.SX.sym("a", n), ca.SX.sym("h")

            def f(state, tau):  # tau in [0, 1]: fraction of the interval
                xd = xd0 + tau * (xd1 - xd0)
                ud = ud0 + tau * (ud1 - ud0)
                dx, dth, _ = self._closed_loop(state[:n], state[n:], xd, ud, a_hat, a)
                return ca.vertcat(dx, dth)

            dtau = 1.0 / substeps
            sk = s
            for k in range(substeps):
                tau = k * dtau
                k1 = f(sk, tau)
                k2 = f(sk + 0.5 * h * dtau * k1, tau + 0.5 * dtau)
                k3 = f(sk + 0.5 * h * dtau * k2, tau + 0.5 * dtau)
                k4 = f(sk + h * dtau * k3, tau + dtau)
                sk = sk + (h * dtau / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
            step = ca.Function("backstepping_step", [s, xd0, xd1, ud0, ud1, a_hat, a, h], [sk],
                               ["s", "xd0", "xd1", "ud0", "ud1", "a_hat", "a", "h"], ["s_next"])
            self._trials[key] = step.mapaccum("backstepping_trial", N - 1)
        return self._trials[key]

    def simulate(self, a_true, C_true, a_hat, x_d, u_d, t, x0, theta0, *, substeps: int = 10) -> BacksteppingTrial:
        r"""Integrate plant, controller and adaptation over the grid ``t`` (one casadi call for the trial).

        Parameters
        ----------
        a_true : array_like (n,)
            The plant's :math:`a` (unknown to the controller; used by the plant and for :math:`V`).
        C_true : array_like (n,) or (ny, n)
            The output map, :math:`y = C x`.
        a_hat : array_like (n,)
            The model's estimate :math:`\hat a` with which ``x_d``, ``u_d`` were computed.
        x_d : array_like (N, n)
            The desired state sampled on ``t`` (a trajectory of the model :math:`\Sigma_3` for the guarantee).
        u_d : array_like (N,) or (N, 1)
            The feedforward input sampled on ``t``.
        t : array_like (N,)
            Strictly increasing sample times, ``N >= 2`` (need not be uniform).
        x0, theta0 : array_like (n,)
            Initial plant state and initial parameter estimate :math:`\vartheta(t_0)`.
        substeps : int
            Fixed-step RK4 sub-steps per sample interval. Between samples ``x_d`` and ``u_d`` are
            linear in time (first-order hold), so the integrand is smooth within each interval.
            (Interpolated linearly, samples of a model trajectory satisfy :math:`\dot x^d_i = x^d_{i+1}` only
            to :math:`O(h)` inside an interval; that mismatch, not RK4, limits the tracking accuracy on coarse grids.)

        Raises ``BacksteppingDivergenceError`` naming the first sample whose state is not finite.
        """
        owner = "AdaptiveBackstepping.simulate"
        n = self.n
        t = as_real_array(owner, "t", t, ndim=1)
        N = t.size
        if N < 2:
            raise DimensionError(f"{owner}: t must have at least 2 samples; got {N}")
        h = np.diff(t)
        if not np.all(h > 0):
            raise DimensionError(f"{owner}: t must be strictly increasing")
        a_true = _vector(owner, "a_true", a_true, n)
        a_hat = _vector(owner, "a_hat", a_hat, n)
        x0 = _vector(owner, "x0", x0, n)
        theta0 = _vector(owner, "theta0", theta0, n)
        C = np.atleast_2d(as_real_array(owner, "C_true", C_true))
        check_shape(owner, "C_true", C, (None, n))
        X_d = as_trial_signal(owner, "x_d", x_d, N, n)
        U_d = as_trial_signal(owner, "u_d", u_d, N, 1)[:, 0]
        substeps = positive_int(owner, "substeps", substeps)

        F = self._trial_function(N, substeps)
        S = np.asarray(F(np.concatenate([x0, theta0]), X_d[:-1].T, X_d[1:].T, U_d[None, :-1], U_d[None, 1:],
                         a_hat, a_true, h[None, :]))
        S = np.vstack([np.concatenate([x0, theta0]), S.T])
        k = first_non_finite(S)
        if k is not None:
            raise BacksteppingDivergenceError(
                f"{owner}: the closed-loop state is not finite from sample {k} (t = {t[k]:.6g}) of {N}; last finite"
                f" state {S[k - 1].tolist()}; reduce the sample interval or raise substeps (now {substeps})",
                sample=k, time=float(t[k]))
        X, Theta = S[:, :n], S[:, n:]
        control = self._control.map(N)
        u, _, Z = control(X.T, Theta.T, X_d.T, U_d[None, :], a_hat)
        u = np.asarray(u).T
        Z = np.asarray(Z).T
        V = self.lyapunov(Z, a_true, Theta)
        out = {"t": t, "x": X, "u": u, "y": X @ C.T, "theta": Theta, "tracking_error": X - X_d, "z": Z, "V": V}
        for arr in out.values():
            arr.setflags(write=False)
        return BacksteppingTrial(**out)

    def __repr__(self) -> str:
        eig = np.linalg.eigvalsh(self.Gamma).tolist()
        return f"<AdaptiveBackstepping: n={self.n}, c={self.c.tolist()}, Gamma eigenvalues {eig}>"


def _vector(owner: str, name: str, value: object, n: int) -> np.ndarray:
    arr = as_real_array(owner, name, value).reshape(-1)
    check_shape(owner, name, arr, (n,))
    return arr
