# Walk on a circle: Kajita 2001 Fig. 7, the reference frame turned pi/10 per step, back to the start in 20 steps.
description: 20 steps turning pi/10 per step (Kajita 2001 Fig. 7), ending where it started
goal: every step taken without a fall or a controller failure; judged by closure_error_m and heading_error_rad
config:
  gait: {steps: 20, step_length_m: 0.2, turn_per_step_rad: 0.3141592653589793, single_support_s: 0.4, double_support_s: 0.1}
  controller: {kind: wbc}
