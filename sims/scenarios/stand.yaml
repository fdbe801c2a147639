# Stand still in the nominal posture under the joint PD controller.
description: the robot stands in its nominal posture for sim.duration_s (default 3 s)
goal: stay upright (no fall) for the whole duration
config:
  gait: {steps: 0}
  controller: {kind: pd}
  sim: {duration_s: 3.0}
