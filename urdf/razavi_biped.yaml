# Robot description sidecar for urdf/razavi_biped.urdf (read by drake_lipm.robot.description).
# Source: Razavi, Bloch, Chevallereau and Grizzle, "Restricted discrete invariance and self-synchronization for
# stable walking of bipedal robots", section III (the 9-DOF 3D biped, a simplified ATRIAS). Fig. 4's dimensions
# are not in the text: the values below are ATRIAS-like choices, each with its reason.
robot: razavi_biped
urdf: razavi_biped.urdf
description: 9-DOF 3D point-foot biped of Razavi et al. (torso with three rotations, legs of hip roll, hip pitch, knee)
base_body: torso
feet:
  type: point          # one contact sphere per foot: no sole, no ankle torque
  radius_m: 0.01       # the sphere's radius; the foot frame is its centre
  left: {body: l_foot, sole_offset_m: [0.0, 0.0, 0.0]}
  right: {body: r_foot, sole_offset_m: [0.0, 0.0, 0.0]}
# Nominal standing posture (rad): legs vertical, knees bent by the invariant gait's q_k^d, the torso upright.
nominal_posture:
  l_hip_roll: 0.0
  l_hip_pitch: -0.3
  l_knee: 0.6
  r_hip_roll: 0.0
  r_hip_pitch: -0.3
  r_knee: 0.6
nominal_com_height_m: 0.952275
knee_joints: [l_knee, r_knee]
nominal_step_width_m: 0.20   # the hip width W: the legs hang straight below the hip-pitch joints
leg_segments_m: {thigh: 0.45, shank: 0.45, hip_width: 0.20}   # L1, L2, W of eqs. 19-20
total_mass_kg: 52.4
link_masses_kg:
  torso: 44.0
  l_hip: 1.0
  l_thigh: 2.2
  l_shank: 0.9
  l_foot: 0.1
  r_hip: 1.0
  r_thigh: 2.2
  r_shank: 0.9
  r_foot: 0.1
choices:
  - what: thigh L1 = shank L2 = 0.45 m, hip width W = 0.20 m
    why: ATRIAS's legs are about 0.9 m long with equal upper and lower segments of its four-bar; its hips are
      about 0.2 m apart. Eqs. 19-20 need both hip-roll axes through the hip point H, the W/2 offset on the
      roll link, so the model is built that way (urdf/generate_razavi.py).
  - what: torso 44 kg of 52.4 kg, its CoM 0.15 m above H, a uniform 0.30 x 0.34 x 0.50 m box's inertia
    why: ATRIAS puts most of its mass (motors, batteries) in the torso above the hips, and its legs are light
      carbon four-bars; §III asks for most of the mass in the torso.
  - what: each leg 4.2 kg, hip 1.0, thigh 2.2, shank 0.9, foot 0.1
    why: light legs as on ATRIAS, the mass falling off toward the foot.
  - what: point foot = one sphere of 0.01 m radius, friction 0.5
    why: the paper's feet are points; a 1 cm sphere rolls at most a few mm in a stance, and its centre is
      the foot frame the controller and the logger read.
  - what: nominal knee 0.6 rad (hip 0.87 m above the ground), hip pitch -0.3 rad
    why: the knee must stay bent (a straight leg is singular) and it is the default q_k^d of the invariant
      gait; hip pitch -knee/2 puts each foot straight below its hip.
  - what: torque limits 250 N m at every joint, 15 rad/s
    why: ATRIAS's series-elastic actuators give a few hundred N m at the leg; the walk needs well under that.
