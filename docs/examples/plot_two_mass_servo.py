r"""
Your own plant: a two-mass servo in a PID loop
==============================================

A flexible two-mass servo (motor inertia :math:`J_m`, load inertia :math:`J_l`, a belt of stiffness
:math:`k` and damping :math:`c`) in a PID loop on the load angle, sampled at 1 kHz. The problem file
``problems/two_mass_servo.toml`` states every number and its source (all of them assumptions of ours);
copy it for your machine. The law is designed on the **model** and run on the **true machine**,
whose load is 50 % heavier.

The learning law is P-type with a zero-phase Butterworth Q-filter (Norrlöf and Gunnarsson, 2002),

.. math:: u_{k+1} = Q\,(u_k + p\, e_k),

and the criterion :math:`\sup_\omega |Q (1 - H G)| < 1` (Suzuki et al.'s eq. (15) with the robustness
filter of Norrlöf and Gunnarsson, 2002; :math:`H = p z` here) decides monotone convergence on a long trial.
The price of :math:`Q \ne 1` is a nonzero limit error, the *Q floor* :func:`workbench.stability.q_floor`.
"""

# %%
# The problem file
# ----------------
# :func:`workbench.problems.load_problem` parses and validates the file; the model and the true loop
# are sampled with the file's controller (``learn_at = "reference"``: the loop's reference is learned).
import numpy as np

import workbench as wb
from workbench import plots
from workbench.problems import load_problem

prob = load_problem("two_mass_servo")
T = prob.periods[0]
model = prob.sampled_plant(T)
true = prob.true_plants(T)[0]
N = prob.trial_length(T)
model_trial, true_trial = wb.lift(model, N), wb.lift(true, N)
ref = prob.reference_signal(model_trial.t_output, 1)
print(f"T = {T * 1e3:g} ms, N = {N}, relative degree r = {model_trial.r}, max |ref| = {np.abs(ref).max():.4f} rad")

# %%
# Design on the model, run on the true machine
# --------------------------------------------
# The file's design ``"P-type, Q-filter"`` (:class:`workbench.PType`, gain 0.5, a second-order
# zero-phase Butterworth Q at 20 Hz) is built by :meth:`workbench.problems.Problem.build_operator`.
law = prob.build_operator("P-type, Q-filter", T).design(model_trial, ref)
print(type(law).__name__, law.get_params())
history = wb.run_trials(true_trial, law, ref, n_trials=prob.n_trials)
print(history)
l2 = history.l2_error
print("||e_k||_2 on the true machine, trials 1, 5, 10, 20:",
      " ".join(f"{l2[k]:.4g}" for k in (0, 4, 9, len(l2) - 1)))

# %%
# The criterion on the model and on the true machine
# --------------------------------------------------
# :func:`workbench.learning_criterion` computes :math:`\sup_\omega |Q (1 - H G)|` exactly (an
# H-infinity norm, by SLICOT); below 1 on both plants means the design is robust to the heavier load.
crit_model = wb.learning_criterion(model, law.filter_, q_filter=law.q_filter_)
crit_true = wb.learning_criterion(true, law.filter_, q_filter=law.q_filter_)
print(f"criterion on the model {crit_model.value:.4f} ({crit_model.state}), "
      f"on the true machine {crit_true.value:.4f} ({crit_true.state})")
fig = plots.criterion_response({"model": model, "load +50 %": true}, law, q_filter=law.q_filter_)

# %%
# The Q floor
# -----------
# With a low-pass ``Q`` the error converges to :math:`e_\infty = r - d - G u_\infty`, the fixed point
# of the update (:func:`workbench.stability.q_floor`), not to zero.
floor = wb.q_floor(true_trial, law, ref)
print(f"floor ||e_inf||_2 = {np.linalg.norm(floor):.4g}; last trial ||e||_2 = {l2[-1]:.4g}")
fig = plots.error_norms(history, floors=[float(np.linalg.norm(floor))])

# %%
# Tracking on the last trial
# --------------------------
fig = plots.tracking(history)
