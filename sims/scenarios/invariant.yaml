# Razavi, Bloch, Chevallereau and Grizzle, section III: the M_P-invariant gait of the 9-DOF point-foot biped,
# from rest (Fig. 5). The parameters P = (theta_p^d, x0, y0, q_k^d) are planner.invariant_* keys.
description: walk 44 steps from rest under the M_P-invariant gait (posture control by the stance leg, foot placement by the swing leg, impact-triggered exchange)
goal: every step taken; the section coordinates (alpha, gamma, theta_y_dot, v) converge to a fixed point
config:
  gait: {steps: 44}
  planner: {kind: invariant}
  controller: {kind: wbc}
