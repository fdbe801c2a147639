# Robot description sidecar for urdf/duong_biped.urdf (read by drake_lipm.robot.description).
# Source: Duong Mien Ka and Tran Huu Toan, "Planning balanced motion for a humanoid robot based on a 3D inverted
# pendulum model" (2018), Table 1 and section 3.1. The paper stops at kinematics: what it leaves open is chosen
# below, each choice with its reason. Frames: the paper's x is forward, its y up and its z to the side; the
# product's x is forward, its y to the left and its z up (paper y -> product z, paper z -> product -y).
robot: duong_biped
urdf: duong_biped.urdf
description: 7.3 kg 7-DOF biped of Duong & Tran (body on a hip bar, legs of declination, hip pitch and knee, point tips)
base_body: body
feet:
  type: point          # the paper's leg tips are points on the ground
  radius_m: 0.005
  left: {body: l_foot, sole_offset_m: [0.0, 0.0, 0.0]}
  right: {body: r_foot, sole_offset_m: [0.0, 0.0, 0.0]}
# Nominal standing posture (rad): legs vertical, knees bent so that the hip is 0.3216 m up, where eq. 21b puts it
# for y_G = 0.34 m (urdf/generate_duong.py prints the resulting heights).
nominal_posture:
  l_hip_roll: 0.0
  l_hip_pitch: -0.340590
  l_knee: 0.661
  r_hip_roll: 0.0
  r_hip_pitch: -0.340590
  r_knee: 0.661
nominal_com_height_m: 0.281046
knee_joints: [l_knee, r_knee]
nominal_step_width_m: 0.10   # l6, the hip bar: the legs hang straight below its ends
leg_segments_m: {l1: 0.175, l2: 0.165, l3: 0.12, l4: 0.165, l5: 0.175, l6: 0.10}   # Table 1
total_mass_kg: 7.3
link_masses_kg:
  body: 4.3
  l_hip: 0.0
  l_thigh: 1.0
  l_shank: 0.0
  l_foot: 0.5
  r_hip: 0.0
  r_thigh: 1.0
  r_shank: 0.0
  r_foot: 0.5
choices:
  - what: m2 = m4 = 1.0 kg, m3 = 1.0 kg
    why: Table 1 prints m1, m5, m6 and m7 only; the text's sums (each leg 1.5 kg, the body m3 + m6 + m7 = 4.3
      kg, the whole 7.3 kg) give the three missing masses.
  - what: every part's mass at the joint the text names (shanks' at the tips, thighs' at the knees, parts 3 and 6
      at the hip bar's middle, part 7 l3 = 0.12 m above it)
    why: section 3.1 states these locations. With them each leg's CoM is 0.223 m below its hip and the robot's
      CoM 0.045 m below the hip, not 0.041 + 0.023 m above it as eq. 21b has (docs/papers.md); the model
      follows the text and the Table, not the printed CoM formula.
  - what: point masses get the inertia of solid spheres of 0.02 m radius; the hip bar a 0.1 m rod's; part 7 a
      uniform 0.1 m cube's (0.0042 kg m^2)
    why: the paper gives no inertias and calls part 7 homogeneous; small spheres keep the masses nearly points
      and the mass matrix well conditioned. The hip-roll and shank links carry no mass of their own.
  - what: the body (parts 3, 6, 7) is one rigid link and the floating base
    why: the paper keeps the body vertical (theta_3 = 0) and names no joint between the body and the hip bar;
      theta_3 is the base's pitch.
  - what: actuated joints per leg are the hip roll (the declination theta_r or theta_l), hip pitch and knee; the tips are
      unactuated points
    why: the paper's 7 angles with the stance tip on the ground are theta_1 to theta_5 and the two
      declinations; theta_1 and theta_r are the stance leg's angles at the tip, where the paper has no
      actuator ("no input constraint torque on supporting leg", u_r = u_G = 0).
  - what: point foot = one sphere of 0.005 m radius, friction 0.5
    why: the paper's tips are points; a 5 mm sphere keeps the rolling small on a 0.34 m leg.
  - what: torque limits 20 N m at every joint, 10 rad/s
    why: the largest static torque is about the whole weight at 0.1 m (7 N m); 20 N m leaves room for the
      swing, as small servo-driven bipeds of this size have.
  - what: nominal knee 0.661 rad, hip pitch -0.3406 rad
    why: the hip at 0.3216 m, the height eq. 21b gives for y_G = 0.34 m with the legs vertical; the hip pitch
      puts the tip straight below the hip (unequal segments l1 and l2).
