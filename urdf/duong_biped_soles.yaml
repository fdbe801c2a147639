# Robot description sidecar for urdf/duong_biped_soles.urdf (read by drake_lipm.robot.description).
# The sole variant of duong_biped (Duong Mien Ka and Tran Huu Toan 2018, Table 1): the same body, hip bar, legs
# and masses, with an ankle (pitch, roll) at each tip and a small flat sole, so that the feet can hold a moment
# about the vertical, and a hip yaw, so that each leg has the six joints the sole-foot walking stack drives. Frames as duong_biped's: x forward, y left, z up (the paper's y is up).
robot: duong_biped_soles
urdf: duong_biped_soles.urdf
description: 7.3 kg biped of Duong & Tran with hip yaws, ankles and 0.09 x 0.05 m soles (12 joints; duong_biped has point tips)
base_body: body
feet:
  left: {body: l_foot, sole_offset_m: [0.0, 0.0, -0.0175]}
  right: {body: r_foot, sole_offset_m: [0.0, 0.0, -0.0175]}
sole: {length_m: 0.09, width_m: 0.05}
contact_points_m:
- [0.045, 0.025, 0.0]
- [0.045, -0.025, 0.0]
- [-0.045, 0.025, 0.0]
- [-0.045, -0.025, 0.0]
# Nominal standing posture (rad): duong_biped's legs (vertical, the hip 0.3216 m above the ankle), soles flat.
nominal_posture:
  l_hip_yaw: 0.0
  l_hip_roll: 0.0
  l_hip_pitch: -0.340590
  l_knee: 0.661
  l_ankle_pitch: -0.320410
  l_ankle_roll: 0.0
  r_hip_yaw: 0.0
  r_hip_roll: 0.0
  r_hip_pitch: -0.340590
  r_knee: 0.661
  r_ankle_pitch: -0.320410
  r_ankle_roll: 0.0
nominal_com_height_m: 0.293546
knee_joints: [l_knee, r_knee]
nominal_step_width_m: 0.10   # l6, the hip bar: the legs hang straight below its ends
leg_segments_m: {l1: 0.175, l2: 0.165, l3: 0.12, l4: 0.165, l5: 0.175, l6: 0.10}   # Table 1
total_mass_kg: 7.3
link_masses_kg:
  body: 4.3
  l_thigh: 1.0
  l_foot: 0.5
  r_thigh: 1.0
  r_foot: 0.5
choices:
  - what: why a variant at all
    why: on point tips (duong_biped) each swing turns the whole robot about the vertical (its legs hold 0.011 of
      its 0.017 kg m^2 yaw inertia, and a point takes no moment about the vertical), so it cannot walk straight
      (docs/limits.md). A sole's corners take that moment through friction; an ankle keeps the sole flat while
      the leg inclines. The paper has neither.
  - what: a massless hip yaw at each end of the hip bar, above the hip roll, 20 N m, +-0.8 rad
    why: the sole-foot stack (planner, whole-body QP) drives two six-joint legs; the yaw also lets the swing
      sole land along the plan's heading. It adds no mass, so the paper's mass distribution is kept.
  - what: ankle pitch then roll at the tip, 20 N m and 10 rad/s, pitch within +-1 rad and roll +-0.5 rad
    why: as the other joints of this robot (duong_biped); the ankle sits where the paper puts the tip, so the
      legs and masses stay the paper's, and the tip's 0.5 kg is the foot's.
  - what: sole 0.09 x 0.05 m, four corner spheres of 3 mm, the ankle 0.0175 m above the sole
    why: the sole's length is the paper's step length L_s, so that its ZMP can travel under the CoM for the
      whole of a long single phase (the paper's is 2 s, 10.7 LIP time constants); its width half the hip
      spacing l6, so the soles clear each other at the nominal step width; the ankle a tenth of the shank l1
      above the sole.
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
  - what: torque limits 20 N m at every joint, 10 rad/s
    why: the largest static torque is about the whole weight at 0.1 m (7 N m); 20 N m leaves room for the
      swing, as small servo-driven bipeds of this size have.
  - what: nominal knee 0.661 rad, hip pitch -0.3406 rad
    why: the hip at 0.3216 m, the height eq. 21b gives for y_G = 0.34 m with the legs vertical; the hip pitch
      puts the tip straight below the hip (unequal segments l1 and l2).
