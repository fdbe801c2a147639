# Robot description sidecar for urdf/kajita_humanoid.urdf (read by drake_lipm.robot.description).
# Source: Kajita et al. 2001, "The 3D Linear Inverted Pendulum Mode", section 5 and Table 1.
robot: kajita_humanoid
urdf: kajita_humanoid.urdf
description: 12-DOF, 56 kg humanoid of Kajita et al. 2001 (arms and head lumped into the body)
base_body: body
feet:
  left: {body: l_foot, sole_offset_m: [0.0, 0.0, -0.11]}
  right: {body: r_foot, sole_offset_m: [0.0, 0.0, -0.11]}
# Sole rectangle, centred on the sole frame origin (x forward), Table 1: 0.21 m x 0.10 m.
sole: {length_m: 0.21, width_m: 0.10}
# Contact points in the sole frame: the lowest points of the four corner spheres.
contact_points_m:
  - [0.105, 0.05, 0.0]
  - [0.105, -0.05, 0.0]
  - [-0.105, 0.05, 0.0]
  - [-0.105, -0.05, 0.0]
# Nominal standing posture (rad): knee bent so that the CoM is 0.542 m above the floor
# (Kajita 2001 section 5); hip and ankle pitch -knee/2 keep the body upright and the soles flat.
nominal_posture:
  l_hip_yaw: 0.0
  l_hip_roll: 0.0
  l_hip_pitch: -0.311950
  l_knee: 0.623899
  l_ankle_pitch: -0.311950
  l_ankle_roll: 0.0
  r_hip_yaw: 0.0
  r_hip_roll: 0.0
  r_hip_pitch: -0.311950
  r_knee: 0.623899
  r_ankle_pitch: -0.311950
  r_ankle_roll: 0.0
nominal_com_height_m: 0.542
# Straight, a leg is singular (the whole-body controller keeps these bent: controller.knee_min_rad).
knee_joints: [l_knee, r_knee]
nominal_step_width_m: 0.12   # the distance between the hip joints (Table 1)
total_mass_kg: 56.0
link_masses_kg:  # Table 1, per leg where the table lists leg links
  body: 20.0
  l_crotch_yaw: 1.0
  l_crotch_roll: 2.0
  l_thigh: 5.0
  l_shank: 4.0
  l_ankle_pitch_link: 3.0
  l_foot: 3.0
  r_crotch_yaw: 1.0
  r_crotch_roll: 2.0
  r_thigh: 5.0
  r_shank: 4.0
  r_ankle_pitch_link: 3.0
  r_foot: 3.0
# Choices the paper does not fix, each with its reason.
choices:
  - what: body CoM 0.22 m above the hip axis and 0.0414 m behind it
    why: the body block carries arms and head (its CoM well above the hips); the backward offset
      puts the whole-robot CoM straight above the ankles in the nominal posture, since the bent
      thighs and shanks lean forward.
  - what: knee 0.623899 rad, hip and ankle pitch -0.311950 rad (hip height 0.6810 m)
    why: solved by bisection in urdf/generate.py so that the nominal CoM height is 0.542 m.
  - what: ankle joint above the sole centre; foot CoM 0.03 m above the sole
    why: the paper gives no offsets; a centred ankle makes the sole rectangle symmetric about it.
  - what: torque limits hip yaw 100, hip roll 200, hip pitch 200, knee 250, ankle pitch 200, ankle roll 150 N m
    why: about twice the peak torques (about 90 N m) a walking prototype needed; 12 rad/s speed limit.
  - what: link inertias of the leg links from solid rods and boxes of their mass
    why: Table 1 gives only the body's inertia.
  - what: contact through four 5 mm spheres per sole corner, friction 0.5 (static and dynamic)
    why: a single box per foot does not stand under point contact (docs/drake-notes.md); mu from section 5.
  - what: collision shells on the body, thighs and shanks; self-collision is filtered out
    why: the shells let the simulation detect a fall (a non-foot body touching the ground).
