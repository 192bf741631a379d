r"""
Suzuki's joint at 2 ms: the unstable sampling zero and the Bezout operator
==========================================================================

Suzuki, Yasue, Okuma and Uchikawa learn the input of a robot joint (link 1 of their Table 2: a DC motor
with gear, in a sampled position/velocity servo) with the discrete-time criterion

.. math:: \sup_{\omega \in [0, \pi/T]} \bigl|1 - H(e^{j\omega T})\, G(e^{j\omega T})\bigr| < 1
          \qquad \text{(their eqs. (9), (15))}.

The designs use a simpler model :math:`G'` (no armature inductance, :math:`J = J_m`) and are judged on
the true joint (inductance, :math:`J = 3 J_m`). With the inductance the joint has pole excess 3, and
sampled fast (:math:`T = 2` ms) its position channel gets a sampling zero *outside* the unit circle
(Åström, Hagander and Sternby, 1984). At such a zero :math:`z_0`, :math:`1 - H(z_0) G(z_0) = 1` for any
stable :math:`H`, so by the maximum principle position-only learning cannot satisfy the criterion
(eqs. (16)-(17)). Learning from the position **and** the velocity, with :math:`H = (h_1, h_2)` solving
the Bezout identity :math:`h_1 g_1 + h_2 g_2 = a` (eq. (25)) for a stable :math:`a(z)`, restores it.

The numbers and the servo gains are in ``problems/suzuki_joint.toml`` (with the sources, and the
misprint of Table 2 that it corrects); the study is :mod:`workbench.studies.suzuki_joint`.
"""

# %%
# The joint and its model at T = 2 ms
# ------------------------------------
# :func:`workbench.studies.suzuki_joint.joint_models` returns the sampled servo loops around the true
# joint ``G`` and the model ``Gm`` (outputs: angle, velocity) and the servo gains.
import numpy as np

import workbench as wb
from workbench import plots
from workbench.operators.bezout import optimal_bezout_operator
from workbench.problems import load_problem
from workbench.studies import suzuki_joint

prob = load_problem("suzuki_joint")
T = 0.002
G, Gm, Kp, Kv = suzuki_joint.joint_models(prob, T)
print(f"servo gains Kp = {Kp:.1f}, Kv = {Kv:.2f}")
zeros = G.output(0).zeros().per_output[0]
print("zeros of the true joint's position channel:", np.array2string(np.real_if_close(zeros), precision=4))
z0 = zeros[np.argmax(np.abs(zeros))]
print(f"largest |zero| = {abs(z0):.4f} (outside the unit circle); "
      f"model G' largest |zero| = {suzuki_joint.max_zero(suzuki_joint.motor_of(prob), T, False):.4f}")

# %%
# Position-only learning, eq. (21)
# --------------------------------
# :math:`H = d_g / g_1`, the inverse of the model's position channel
# (:func:`workbench.studies.suzuki_joint.position_operator`). At the unstable zero the learning factor
# is exactly 1, and the criterion on the unit circle exceeds 1.
Hp = suzuki_joint.position_operator(Gm)
lam_z0 = 1 - Hp.evaluate([z0])[0, 0, 0] * G.output(0).evaluate([z0])[0, 0, 0]
crit_p = wb.learning_criterion(G.output(0), Hp)
print(f"1 - H(z0) G(z0) = {complex(lam_z0).real:.6f}{complex(lam_z0).imag:+.1e}j")
print(f"position learning: sup |1 - H G| = {crit_p.value:.4f} at {crit_p.frequency:.1f} rad/s ({crit_p.state})")
fig_p = plots.criterion_response({"true joint, position": G.output(0)}, Hp,
                                 title="position learning, eq. (21), T = 2 ms")

# %%
# Position + velocity learning: the Bezout operator
# -------------------------------------------------
# :func:`workbench.operators.bezout.optimal_bezout_operator` chooses the zeros of :math:`a(z)` (with
# :math:`a(1) = d_g(1)`, unit learning gain at zero frequency) and the free parameter of the Bezout
# family to minimise the criterion on the true joint; :func:`workbench.learning_criterion` re-checks the
# result exactly (an H-infinity norm).
bz = optimal_bezout_operator(Gm, [G])
crit_b = wb.learning_criterion(G, bz.filter)
print("zeros of a(z):", np.array2string(bz.a_zeros, precision=4), "moduli", np.round(np.abs(bz.a_zeros), 4))
print(f"position + velocity: sup |1 - H G| = {crit_b.value:.3e} ({crit_b.state})")
# %%
# The operator is chosen for the true joint: on the simpler model :math:`G'` the same :math:`H` is not
# a contraction at high frequency. A design is judged on the plant it will run on.
crit_bm = wb.learning_criterion(Gm, bz.filter)
print(f"the same H on the model G': sup |1 - H G'| = {crit_bm.value:.4f} ({crit_bm.state})")
fig_b = plots.criterion_response({"true joint": G, "model G'": Gm}, bz.filter,
                                 title="position + velocity learning (Bezout), T = 2 ms")
