# Walk forward and take a push on the pelvis at mid single support; the LIPM MPC adapts the next steps.
description: 10 steps of 0.2 m straight ahead under the LIPM MPC, a push of 0.182 of the robot's weight (100 N on the 56 kg humanoid) forward for 0.2 s on the pelvis at mid single support of the fourth step
goal: walk on after the push without a fall, every step taken, the CoM ending at rest over the feet
config:
  gait: {steps: 10, step_length_m: 0.2, turn_per_step_rad: 0.0, single_support_s: 0.4, double_support_s: 0.1}
  planner: {kind: mpc}
  controller: {kind: wbc}
  push: {force_per_weight: 0.182, direction_rad: 0.0, start_s: 2.2, duration_s: 0.2}
