r"""
Constrained norm-optimal ILC and its certificate
================================================

Norm-optimal ILC (NOILC; Amann, Owens and Rogers, 1996) chooses the next input as the minimiser of

.. math:: J(u_{k+1}) = \|e_{k+1}\|_Q^2 + \|u_{k+1} - u_k\|_R^2, \qquad e_{k+1} = r - d - G u_{k+1},

on the lifted trial :math:`y = G u + d` (:func:`workbench.lift`). With bounds on the input and on its
rate, :math:`u_{\min} \le u(i) \le u_{\max}` and :math:`|u(i) - u(i-1)| \le \Delta`, every trial is a
quadratic programme (:class:`workbench.NormOptimal`). The workbench does not take the solver's word for
optimality: each solve carries a certificate of the Karush-Kuhn-Tucker conditions computed with our own
arithmetic (:class:`workbench.convex.KKTCertificate`; Boyd and Vandenberghe, section 5.5.3).

The plant is Kim and Bien's second-order system :math:`\ddot x + 2 \dot x + x = u`, velocity output,
sampled at 10 ms over one second.
"""

# %%
# The trial and the law
# ---------------------
import numpy as np

import workbench as wb
from workbench import plots

plant = wb.Plant.from_ss([[0, 1], [-1, -2]], [[0], [1]], [[0, 1]]).discretize(0.01)
trial = wb.lift(plant, N=100)
ref = 12 * trial.t_output * (1 - trial.t_output)
u_max, rate = 10.0, 0.3
op = wb.NormOptimal(Q=1.0, R=1e-4, bounds=wb.InputBounds(-u_max, u_max), rate_bounds=(-rate, rate)).design(trial)

# %%
# Five trials
# -----------
# :func:`workbench.run_trials` calls :meth:`~workbench.NormOptimal.update` once per trial; each call solves
# the programme and raises :class:`workbench.SolverFailure` unless the solve is optimal.
history = wb.run_trials(trial, op, ref, n_trials=5)
print("||e_k||_2, k = 1..5:", " ".join(f"{x:.4g}" for x in history.l2_error))
print(f"solved by {op.method_} on {op.backend_}: {op.status_}")
u = history.u[-1]                       # the input of the last trial
fig = plots.error_norms(history, title="NOILC with input and rate bounds")

# %%
# The certificate of the last solve
# ---------------------------------
# Each residual is scaled and is 0 at an exact primal-dual optimum; ``active`` counts the rows at a bound
# per constraint family.
c = op.certificate_
print(f"stationarity {c.stationarity:.2e}, primal feasibility {c.primal_feasibility:.2e}, "
      f"complementarity {c.complementarity:.2e}, duality gap {c.duality_gap:.2e}")
print(f"max residual {c.max_residual:.2e}; active rows {c.active}")
print(f"max |u| = {np.abs(u).max():.4f} (bound {u_max}), "
      f"max |u(i) - u(i-1)| = {np.abs(np.diff(u[:, 0])).max():.4f} (bound {rate})")

# %%
# The inputs against their bounds
# -------------------------------
# The reference asks for more than the bounds allow: the input sits at its upper bound while the
# velocity rises, then falls at the largest rate allowed (the ``active`` rows above count both).
from matplotlib.figure import Figure  # noqa: E402

fig = Figure(figsize=(8, 3.5), layout="constrained")
ax0, ax1 = fig.subplots(1, 2)
t_in = trial.t_output - trial.r * plant.dt
for k in (1, 2, 5):
    ax0.plot(t_in, history.u[k - 1][:, 0], label=f"u_{k}")
ax0.axhline(u_max, color="k", ls="--", lw=0.8, label="|u| bound")
ax0.axhline(-u_max, color="k", ls="--", lw=0.8)
ax0.set(xlabel="t (s)", ylabel="u", title="inputs")
ax0.legend(fontsize="small")
ax1.plot(t_in[1:], np.diff(u[:, 0]), label="u(i) - u(i-1), last trial")
ax1.axhline(rate, color="k", ls="--", lw=0.8, label="rate bound")
ax1.axhline(-rate, color="k", ls="--", lw=0.8)
ax1.set(xlabel="t (s)", title="rate")
ax1.legend(fontsize="small")
