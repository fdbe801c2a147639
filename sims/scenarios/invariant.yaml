# Razavi, Bloch, Chevallereau and Grizzle, section III: the M_P-invariant gait of the 9-DOF point-foot biped,
# from rest (Fig. 5). The parameters P = (theta_p^d, x0, y0, q_k^d) are planner.invariant_* keys.
description: walk 44 steps from rest under the M_P-invariant gait (posture control by the stance leg, foot placement by the swing leg, impact-triggered exchange)
goal: every step taken; the section coordinates (alpha, gamma, theta_y_dot, v) converge to a fixed point
config:
  gait: {steps: 44}
  planner: {kind: invariant}
  # 20 kHz: the impact is nearly grazing (the swing foot comes down with H, about 0.05-0.09 m/s), so where in a tick
  # the impact falls moves the next impact's alpha: by up to 4e-3 rad at 1 kHz, 2e-3 at 4 kHz, 1e-3 at 10 kHz and
  # 8e-4 at 20 kHz, the first rate at which every section coordinate settles below 1e-3 by step 30 (docs/limits.md)
  controller: {kind: wbc, period_s: 0.00005}
  sim: {time_step_s: 0.00005}
