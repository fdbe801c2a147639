# Track a walking-velocity command with the LIPM MPC: stand, 0.3 m/s, a turn, stop.
description: stand 1 s, ramp to 0.3 m/s, turn at 0.4 rad/s for 2 s, ramp down from 7 s, stand (LIPM MPC)
goal: the CoM speed follows the command (cmd_vx_mps, cmd_vy_mps in timeseries.csv), every step taken, no fall
config:
  gait: {single_support_s: 0.4, double_support_s: 0.1}
  planner: {kind: mpc}
  controller: {kind: wbc}
  command: {enabled: true, speed_mps: 0.3, start_s: 1.0, ramp_s: 1.0, turn_start_s: 4.0, turn_duration_s: 2.0, turn_rate_radps: 0.4, stop_s: 7.0}
