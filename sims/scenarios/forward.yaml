# Walk straight ahead: Kajita 2001 Fig. 5 (0.4 s single + 0.1 s double support), 0.2 m steps.
description: 20 steps of 0.2 m straight ahead (single support 0.4 s, double support 0.1 s; Kajita 2001 Fig. 5)
goal: every step taken without a fall or a controller failure
config:
  gait: {steps: 20, step_length_m: 0.2, turn_per_step_rad: 0.0, single_support_s: 0.4, double_support_s: 0.1}
  controller: {kind: wbc}
robots:
  # Meltran V: the paper's Fig. 11 experiment, 6 steps of 0.15 m under its own controller (lateral energy
  # control, state-triggered exchange, placement law eqs. 32-34); alpha 0.59 makes the single support
  # 0.55 s (drake_lipm.planners.energy.SteppingTiming: from y = s in to alpha s and out to (1 - 2 beta) s).
  meltran_v:
    gait: {steps: 6, step_length_m: 0.15, single_support_s: 0.55, lateral_alpha: 0.59}
    planner: {kind: energy}
  # Duong & Tran's 7-DOF biped: point tips and legs of 41 % of its mass, so timed point-foot steps placed by the
  # angular momentum about the stance tip (planner.kind=alip), at the paper's step length L_s = 0.09 m; the single
  # support of 0.3 s (1.7 LIP time constants) is one the dynamics allow, not the paper's 2 s (docs/limits.md)
  duong_biped:
    gait: {steps: 20, step_length_m: 0.09, single_support_s: 0.3}
    planner: {kind: alip}
  # Its sole variant (hip yaws, ankles, 0.09 x 0.05 m soles): the paper's own gait, L_s = 0.09 m, T_s = 2 s and
  # the double phase T_D = 0.186 s it implies (drake_lipm.lipm.duong), under the LIPM MPC, which moves the ZMP in
  # the sole all through the 10.7 time constants of each single phase (the placement planner corrects only at
  # lift-off and falls after 3 steps at T_s = 2 s; it walks at 0.4-0.8 s)
  duong_biped_soles:
    gait: {step_length_m: 0.09, single_support_s: 2.0, double_support_s: 0.186}
    planner: {kind: mpc}
