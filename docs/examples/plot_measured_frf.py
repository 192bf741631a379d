r"""
A design from measured frequency-response data
==============================================

When the machine is known only by measurements, the learning criterion is checked on the data
themselves. A measured frequency response (:class:`workbench.MeasuredFRF`) gives at each frequency
:math:`\omega_k` a response :math:`G_k` and a radius :math:`r_k` such that the true response lies in the
disc :math:`|G(e^{j\omega_k T}) - G_k| \le r_k`. At each point the worst case over the disc is

.. math:: |Q_k|\,\bigl(|1 - H_k G_k| + |H_k|\, r_k\bigr),

and between the points :func:`workbench.learning_criterion` bounds the function by a Lipschitz
constant (an **assumption**: ``safety`` times the data's largest slope), so its ``value`` is a bound
over the whole band, not only at the points.

The learning filter itself can be designed from the data alone: :func:`workbench.optimal_frf_filter`
minimises the worst case at the points over a FIR :math:`H` (a second-order cone programme, as
:class:`workbench.OptimalFilter` on a model), and with ``q_taps`` it designs the zero-phase :math:`Q`
together with it. The price of :math:`Q \ne 1` is an error floor
:math:`|e_\infty / r| \le |1 - Q| / (1 - t)` (Norrlöf and Gunnarsson, 2002).

All data here are **synthetic**: the two-mass servo's true machine in its PID loop
(``problems/two_mass_servo.toml``), measured with seeded noise.
"""

# %%
# Checking a given law on measured data
# -------------------------------------
# ``problems/measured_servo.toml`` names its data file in ``[measured]``;
# :meth:`workbench.problems.Problem.measured_frf` loads it (4096 points from 0 to the Nyquist frequency).
# The law is P-type, :math:`H = 0.5 z`, with a 20 Hz zero-phase Butterworth Q.
import warnings

import numpy as np

import workbench as wb
from workbench import plots
from workbench.problems import load_problem
from workbench.studies import frf_design

prob = load_problem("measured_servo")
T = prob.periods[0]
data = prob.measured_frf()
H = wb.LearningFilter.from_fir([0.5], 1, T, name="P-type, H = 0.5 z")
q = {"cutoff": 20.0, "order": 2, "zero_phase": True}
print(data)
on_data = wb.learning_criterion(data, H, q_filter=q, safety=2.0)
machine = prob.true_plants(T)[0]
exact = wb.learning_criterion(machine, H, q_filter=q)
print(f"on the data: worst case at the points {on_data.sampled_max:.4f}, bound between them "
      f"{on_data.value:.4f} ({on_data.state}; Lipschitz constant {on_data.lipschitz:.3g})")
print(f"exact on the machine (known here, the data being synthetic): {exact.value:.4f}")
fig = plots.frf_criterion(data, H, q_filter=q, plants={"machine (truth)": machine})

# %%
# Designing L and Q from the data alone
# -------------------------------------
# :func:`workbench.studies.frf_design.measure` makes a second synthetic measurement of the same machine
# (1 Hz bins, 3 % noise plus a floor, a stated radius that covers it). Above some frequency the discs
# hold 0 (the loop's response is below the noise there), so with :math:`Q = 1` no :math:`H` reaches
# :math:`t < 1`; designing :math:`Q` as well restores a margin.
st = frf_design.setup()
meas, facts = frf_design.measure(st)
print(f"{meas.omega.size} points; the discs hold 0 from {facts['disc_holds_zero_from_hz']:g} Hz")
with warnings.catch_warnings(record=True) as caught:      # clarabel may say 'optimal_inaccurate': the
    warnings.simplefilter("always", wb.InaccurateSolutionWarning)   # warning carries our own KKT residual
    plain = wb.optimal_frf_filter(meas, 30, 10, hf_bound=(0.0, 20.0))
    both = wb.optimal_frf_filter(meas, 30, 10, q_taps=30, band=2 * np.pi * 5.0, band_tol=0.02,
                                 hf_bound=(0.0, 20.0))
for w in caught:
    print("warning:", w.message)
print(f"Q = 1: t = {plain.objective:.4f}; L and Q together: t = {both.point_criterion:.4f} "
      f"after {len(both.history)} alternations")

# %%
# The data's own check of the design, and the truth
# -------------------------------------------------
crit = wb.learning_criterion(meas, both.L, q_filter=both.Q, safety=2.0)
truth = wb.learning_criterion(st["true"], both.L, q_filter=both.Q)
print(f"at the points {crit.sampled_max:.4f}, bound between them {crit.value:.4f} ({crit.state}); "
      f"exact on the machine {truth.value:.4f}")
w_band = meas.omega[meas.omega <= 2 * np.pi * 5.0]
q_band = np.abs(1 - both.Q.frequency_response(w_band)[:, 0, 0]).max()
print(f"max |1 - Q| in the 5 Hz band = {q_band:.4f}: error floor <= {q_band / (1 - crit.value):.4f} of the reference there")
fig = plots.frf_criterion(meas, both.L, q_filter=both.Q, plants={"machine (truth)": st["true"]},
                          title="L and Q designed from the data")
