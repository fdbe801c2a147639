# Walk straight ahead: Kajita 2001 Fig. 5 (0.4 s single + 0.1 s double support), 0.2 m steps.
description: 20 steps of 0.2 m straight ahead (single support 0.4 s, double support 0.1 s; Kajita 2001 Fig. 5)
goal: every step taken without a fall or a controller failure
config:
  gait: {steps: 20, step_length_m: 0.2, turn_per_step_rad: 0.0, single_support_s: 0.4, double_support_s: 0.1}
  controller: {kind: wbc}
