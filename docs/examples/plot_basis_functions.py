r"""
Basis-function ILC: a feedforward that carries over to a new move
=================================================================

Ordinary ILC learns one input for one task; change the reference and it must learn again.
Basis-function ILC (Bolder and Oomen, 2015; van de Wijdeven and Bosgra, 2010) learns the feedforward as a
combination of functions of the reference,

.. math:: u = \Psi(r)\,\theta,

here its velocity, acceleration and jerk (finite differences on the paired output grid), and updates the
coefficients :math:`\theta` in parameter space. With ``rule="inverse"`` (:class:`workbench.BasisFunctionILC`)

.. math:: \theta_{k+1} = \theta_k + \gamma\, (G \Psi)^{+} e_k .

For a mass-damper stage :math:`m \ddot y + c \dot y = u` the exact feedforward is
:math:`u = c \dot r + m \ddot r`, so :math:`\theta` should approach :math:`(c, m, 0)`, up to the
zero-order hold's half-sample lag (:math:`m - cT/2` and :math:`-mT/2`). The mass and damping are ours.
"""

# %%
# Learning on one move
# --------------------
import numpy as np

import workbench as wb
from workbench import plots
from workbench.studies.basis import septic

m, c, T = 2.0, 5.0, 2e-3                                              # kg, N s/m, s
stage = wb.Plant.from_tf([1.0], [m, c, 0.0]).discretize(T)
trial = wb.lift(stage, 300)
t = trial.t_output                                                    # the paired output grid (i + r) T
law = wb.BasisFunctionILC(bases=["velocity", "acceleration", "jerk"], rule="inverse")
move = septic(t, 1.0, 0.05, 0.4)                                      # 1 m in 0.4 s, at rest at both ends
old = wb.run_trials(trial, law, move, n_trials=3)
print("theta =", np.array2string(law.theta_, precision=5))
print(f"expected (c, m - c T/2, -m T/2) = ({c:g}, {m - c * T / 2:g}, {-m * T / 2:g})")
print("||e_k||_2:", " ".join(f"{x:.3g}" for x in old.l2_error))

# %%
# A new move, learned before its first trial
# ------------------------------------------
# :meth:`~workbench.BasisFunctionILC.retarget` rebuilds :math:`\Psi` for the new reference and keeps
# :math:`\theta`; the first trial on the new task starts from :meth:`~workbench.BasisFunctionILC.feedforward`.
new_move = septic(t, -0.3, 0.1, 0.25)
law.retarget(new_move)
new = wb.run_trials(trial, law, new_move, n_trials=1, u0=law.feedforward())
print(f"new move: ||r||_2 = {np.linalg.norm(new_move):.3g}, first-trial ||e||_2 = {new.l2_error[0]:.2g}")
fig = plots.tracking(new, title="the new move, first trial")
