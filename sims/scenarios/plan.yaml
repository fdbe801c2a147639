# Duong & Tran: the gait cycle of their 7-DOF biped planned from the 3D-LIPM (section 3), reproduced (the
# printed and the derived plan, the joint angles of the printed equations, pydrake IK on the model's own CoM),
# then played open loop under joint PD in the contact simulation (the paper's proposed "damping control").
description: Duong & Tran's gait plan (y_G 0.34 m, L_s 0.09 m, T_s 2 s) reproduced, checked and played back under joint PD
goal: the plan's figures and IK residuals; the playback shows when and why a 2 s point-foot single support falls
runner: plan
config:
  # the playback's joint PD: about 5 Hz on a leg's 0.085 kg m^2 about the hip (1.0 kg at the knee, 0.5 kg at
  # the tip), damping ratio 0.7: kp = I (2 pi 5)^2, kd = 2 (0.7) sqrt(kp I)
  controller: {kind: pd, joint_kp: 84.0, joint_kd: 3.7}
