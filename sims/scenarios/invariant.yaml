# Razavi, Bloch, Chevallereau and Grizzle, section III: the M_P-invariant gait of the 9-DOF point-foot biped,
# from rest (Fig. 5). The parameters P = (theta_p^d, x0, y0, q_k^d) are planner.invariant_* keys.
description: walk 44 steps from rest under the M_P-invariant gait (posture control by the stance leg, foot placement by the swing leg, impact-triggered exchange)
goal: every step taken; the section coordinates (alpha, gamma, theta_y_dot, v) converge to a fixed point
config:
  gait: {steps: 44}
  planner: {kind: invariant}
  # 4 kHz: the impact is nearly grazing (the swing foot comes down with H, about 0.05 m/s), so at 1 kHz a tick's
  # shift of the support exchange moves the next impact's alpha by up to 4e-3 rad, above the convergence it measures
  controller: {kind: wbc, period_s: 0.00025}
  sim: {time_step_s: 0.00025}
