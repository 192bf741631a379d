r"""
Point-to-point ILC: only a few points matter
============================================

When a task fixes the output only at some instants or windows (a via point, a dwell while a tool acts),
:class:`workbench.PointToPoint` learns an input that meets those targets and leaves the rest of the trial
free. With ``criterion="energy"`` (Owens, Freeman and Chu, 2014) each trial solves

.. math:: \min_u \|u\|^2 \quad \text{s.t.}\quad \varepsilon_{k+1} = (1 - \gamma)\,\varepsilon_k
          \ \text{(predicted on the model)}, \quad |u| \le u_{\max},

where :math:`\varepsilon` is the error at the target samples. Only the increment comes from the model,
so the measured error corrects it every trial: for a true plant :math:`G' = \beta G` the target error is
multiplied by :math:`1 - \gamma\beta` per trial. Here the true plant has 30 % more gain than the model
(:math:`\beta = 1.3`, :math:`\gamma = 1`): the error should fall by 0.3 per trial, even while the bound
is active. Plant and numbers are ours.
"""

# %%
# The model, the true plant and the targets
# -----------------------------------------
import numpy as np

import workbench as wb
from workbench import plots

G = wb.Plant.from_tf([0.5, -0.15], np.polymul([1, -0.8], [1, -0.5]), dt=0.01)      # the model
true = wb.Plant.from_tf([0.65, -0.195], np.polymul([1, -0.8], [1, -0.5]), dt=0.01)  # 30 % more gain
ref = np.zeros((60, 1))                                   # no trajectory: only the targets count
law = wb.PointToPoint(points=[0.2, 0.4], windows=[(0.5, 0.55)], targets=[1.0, -0.5, 0.3],
                      bounds=(-0.35, 0.35))               # least input energy, |u| <= 0.35
law.design(wb.lift(G, 60), ref)
print(f"{law.backend_}: {len(law.samples_)} target samples")

# %%
# Six trials on the true plant
# ----------------------------
h = wb.run_trials(wb.lift(true, 60), law, ref, n_trials=6)
err = np.abs(law.targets_ - h.y[:, law.samples_]).max(axis=(1, 2))
print("target error per trial:", " ".join(f"{x:.2g}" for x in err))
print("ratio per trial:", " ".join(f"{b / a:.3f}" for a, b in zip(err[:-1], err[1:], strict=True)))
print("max |u| per trial:", " ".join(f"{x:.3g}" for x in h.max_input))
fig = plots.target_errors(h, law.samples_, law.targets_)
fig2 = plots.inputs(h)
