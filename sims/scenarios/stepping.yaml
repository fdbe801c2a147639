# Meltran V's steady stepping in place (Kajita, Matsumoto and Saigo, Figs. 8 and 9): lateral orbital-energy
# control (eqs. 25-27), a double support of 2 beta s at v_ex (eq. 30), the state-triggered exchange.
description: step in place 12 times under Meltran V's lateral energy control and energy-triggered exchange
goal: every step taken; the orbital energy held at E_ref
config:
  gait: {steps: 12, step_length_m: 0.0, turn_per_step_rad: 0.0, lateral_alpha: 0.6, lateral_beta: 0.1}
  planner: {kind: energy}
  controller: {kind: wbc}
