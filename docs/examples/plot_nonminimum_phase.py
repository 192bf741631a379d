r"""
A nonminimum-phase plant: stable inversion and pre-actuation
============================================================

Wang and Chen's Example 1 is the unstable, nonminimum-phase chain plant

.. math:: \dot x_1 = x_2, \quad \dot x_2 = 3 x_1 + 7 x_2 + u, \quad y = 10 x_1 - x_2,
          \qquad G(s) = \frac{-(s - 10)}{s^2 - 7 s - 3},

with a zero at :math:`s = 10`. Its causal inverse is unbounded. The *stable inverse* (Chen and Paden,
1996; Wang and Chen's eqs. (6)-(17)) splits the zero dynamics into a stable part, integrated forward,
and an unstable part, integrated **backward** from the end: the bounded input that makes
:math:`y = y_d` exactly starts *before* the trial (pre-actuation) when there are unstable zeros, and
runs on after it (post-actuation) when there are stable ones
(:func:`workbench.inversion.stable_inverse`).

In trials, the law :class:`workbench.operators.StableInverseLaw` applies the sampled stable inverse of
the model to the error, :math:`u_{k+1} = u_k + \gamma \hat H e_k`. A trial that starts at sample 0
has no room for the pre-actuation, so the law converges to a floor; started early, it does not.
The numbers are in ``problems/wang_chen_nmp2.toml``; the study is :mod:`workbench.studies.wang_chen`.
"""

# %%
# The plant and the desired output
# --------------------------------
import numpy as np
import scipy.signal as sig
from matplotlib.figure import Figure

import workbench as wb
from workbench import plots
from workbench.inversion import stable_inverse
from workbench.operators import StableInverseLaw
from workbench.problems import load_problem
from workbench.simulation.adaptive import chain_plant
from workbench.studies import wang_chen

prob = load_problem("wang_chen_nmp2")
chain = prob.get("chain")
plant = chain_plant(chain["a"], chain["C"], name="Wang-Chen example 1")
y_d, T_end = wang_chen.desired(prob)          # y_d(t, j): the j-th derivative, zero outside [0, T]
print("poles", np.round(plant.poles(), 4), "zero", np.round(plant.zeros().invariant.real, 4))

# %%
# The stable inverse
# ------------------
# The default pre-actuation is long enough that the neglected tail is below 1e-10 of the peak:
# :math:`\ln(10^{10}) / 10 = 2.3` s for the zero at 10.
t = np.arange(0.0, T_end + 1e-9, 0.01)
inv = stable_inverse(plant, y_d, t)
y_inv = inv.x @ plant.C[0]
print(f"pre-actuation {inv.pre:.2f} s, post-actuation {inv.post:.2f} s, "
      f"{inv.n_unstable} unstable / {inv.n_stable} stable zero(s)")
on_trial = (inv.t >= 0) & (inv.t <= T_end)
print(f"max |C x_d - y_d| on the trial = {np.abs(y_inv[on_trial] - y_d(inv.t[on_trial])).max():.2e}; "
      f"max |u_d| = {np.abs(inv.u).max():.3f}, |u_d| at t = -pre: {abs(inv.u[0]):.1e}")

fig = Figure(figsize=(8, 3.5), layout="constrained")
ax0, ax1 = fig.subplots(1, 2)
ax0.plot(inv.t, inv.u, label="u_d")
ax0.axvspan(-inv.pre, 0.0, color="0.85", label="pre-actuation")
ax0.set(xlabel="t (s)", ylabel="u", title="the stable inverse's input")
ax0.legend(fontsize="small")
ax1.plot(inv.t, y_d(inv.t), "k-", label="y_d")
ax1.plot(inv.t, y_inv, "--", label="C x_d")
ax1.set(xlabel="t (s)", ylabel="y", title="output of the inverse")
ax1.legend(fontsize="small")

# %%
# Learning with the sampled stable inverse
# ----------------------------------------
# Beyond the paper: the plant in a stabilising state-feedback loop (poles
# :func:`workbench.studies.wang_chen.loop_poles`), sampled at 50 ms with a zero-order hold. The sampled
# loop keeps a zero outside the unit circle.
K = sig.place_poles(plant.A, plant.B, wang_chen.loop_poles(plant.nx)).gain_matrix
loop = wb.Plant.from_ss(plant.A - plant.B @ K, plant.B, plant.C).discretize(0.05)
print(f"largest |zero| of the sampled loop = {np.abs(loop.zeros().per_output[0]).max():.4f}")
N = int(round(T_end / 0.05))
trial = wb.lift(loop, N)
ref = y_d(trial.t_output)[:, None]
from_zero = wb.run_trials(trial, StableInverseLaw(model=loop), ref, n_trials=8)

n_pre = int(np.ceil(inv.pre / 0.05))          # start the trial early by the pre-actuation
early_trial = wb.lift(loop, N + n_pre)
early_ref = np.vstack([np.zeros((n_pre, 1)), ref])
early = wb.run_trials(early_trial, StableInverseLaw(model=loop), early_ref, n_trials=8)
e_early = np.abs(early.e[:, n_pre:, 0]).max(axis=1)
print("sup |e_k|, trial from 0:   ", " ".join(f"{x:.3g}" for x in from_zero.sup_error))
print("sup |e_k|, trial started early:", " ".join(f"{x:.3g}" for x in e_early))
fig = plots.error_norms({"trial from t = 0": from_zero, "started early": early}, norm="sup")
