# Robot description sidecar for urdf/meltran_v.urdf (read by drake_lipm.robot.description).
# Source: Kajita, Matsumoto and Saigo, "Real-time 3D walking pattern generation for a biped robot
# with telescopic legs" (Meltran V), section 2 and Table 1.
robot: meltran_v
urdf: meltran_v.urdf
description: 12-DOF, 46 kg, 1.4 m telescopic-leg biped Meltran V (prismatic legs instead of knees)
base_body: body
feet:
  left: {body: l_foot, sole_offset_m: [0.0, 0.0, -0.06]}
  right: {body: r_foot, sole_offset_m: [0.0, 0.0, -0.06]}
# Sole rectangle, centred on the sole frame origin: Table 1, 0.12 m x 0.08 m.
sole: {length_m: 0.12, width_m: 0.08}
contact_points_m:
  - [0.06, 0.04, 0.0]
  - [0.06, -0.04, 0.0]
  - [-0.06, 0.04, 0.0]
  - [-0.06, -0.04, 0.0]
# Nominal standing posture: legs vertical with a hip-to-ankle distance of 0.75 m (mid-stroke of 0.6-0.9 m).
nominal_posture:
  l_hip_roll: 0.0
  l_hip_pitch: 0.0
  l_hip_yaw: 0.0
  l_leg: 0.75
  l_ankle_roll: 0.0
  l_ankle_pitch: 0.0
  r_hip_roll: 0.0
  r_hip_pitch: 0.0
  r_hip_yaw: 0.0
  r_leg: 0.75
  r_ankle_roll: 0.0
  r_ankle_pitch: 0.0
nominal_com_height_m: 0.7980
nominal_step_width_m: 0.16   # the distance between the hip joints
total_mass_kg: 46.0
leg_extension_range_m: [0.6, 0.9]   # section 2: hip-to-ankle distance of the prismatic joints
link_masses_kg:
  body: 32.0
  l_hip_roll_link: 1.0
  l_hip_pitch_link: 1.0
  l_upper_leg: 3.5
  l_lower_leg: 1.0
  l_ankle_roll_link: 0.2
  l_foot: 0.3
  r_hip_roll_link: 1.0
  r_hip_pitch_link: 1.0
  r_upper_leg: 3.5
  r_lower_leg: 1.0
  r_ankle_roll_link: 0.2
  r_foot: 0.3
choices:
  - what: body 32 kg with its CoM 0.06 m above the hip line; inertia 0.80, 0.75, 0.35 kg m^2
    why: the paper says the mass is concentrated around the hip joints; a uniform 0.25 x 0.30 x 0.60 m
      box of 32 kg would have 1.2, 1.1, 0.41 kg m^2, the concentration makes it smaller.
  - what: each leg 7 kg; 3.0 kg at the hip (roll 1.0, pitch 1.0, yaw housing 1.0), the 2.5 kg ball-screw
      housing 0.10 m below the hip, 1.5 kg in the tube (1.0), ankle (0.2) and foot (0.3)
    why: the paper says the feet are light and the mass is concentrated around the hips; 32 + 2 x 7 = 46 kg.
  - what: hips at +-0.08 m; ankle 0.06 m above the sole
    why: not in the paper; plausible for a 0.08 m wide foot and the photograph of Fig. 1.
  - what: leg joint coordinate = hip-to-ankle distance, limits 0.6-0.9 m, 1500 N, 2 m/s
    why: section 2 gives the stroke; 1500 N is about 3.3 times the body weight above one leg.
  - what: torque limits hips 100 N m, ankles 40 N m; 10 rad/s
    why: the hips use 101 W motors with harmonic drives, the ankles 37 W motors (Table 1).
  - what: nominal hip-to-ankle 0.75 m, giving a CoM 0.798 m above the floor (Tc = 0.285 s)
    why: mid-stroke leaves room both to lift the swing foot and to reach down.
  - what: contact through four 5 mm corner spheres per sole, friction 0.5
    why: as for the humanoid; the rubber soles of Table 1 are not modelled.
