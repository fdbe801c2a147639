# Robot description sidecar for compact_humanoid.urdf, drafted by `drake-lipm robot init` (docs/robots.md).
# Review every entry of `choices`, then run `drake-lipm robot check` on this file.
robot: compact_humanoid
urdf: compact_humanoid.urdf
description: 'compact_humanoid: drafted by drake-lipm robot init from compact_humanoid.urdf (33.4 kg)'
base_body: pelvis
feet:
  left:
    body: left_foot
    sole_offset_m: [0.0, 0.0, -0.06]
  right:
    body: right_foot
    sole_offset_m: [0.0, 0.0, -0.06]
sole: {length_m: 0.16, width_m: 0.05}
contact_points_m:
- [0.08, 0.025, 0.0]
- [0.08, -0.025, 0.0]
- [-0.08, 0.025, 0.0]
- [-0.08, -0.025, 0.0]
nominal_posture: {left_hip_pitch: -0.30255, left_hip_roll: 0.0, left_hip_yaw: 0.0, left_knee: 0.6, left_ankle_pitch: -0.29746,
  left_ankle_roll: 0.0, right_hip_pitch: -0.30255, right_hip_roll: 0.0, right_hip_yaw: 0.0, right_knee: 0.6, right_ankle_pitch: -0.29745,
  right_ankle_roll: 0.0}
nominal_com_height_m: 0.6713
nominal_step_width_m: 0.0757
knee_joints: [left_knee, right_knee]
total_mass_kg: 33.4
choices:
- {what: feet left_foot (left) and right_foot (right), why: the end bodies of the two six-joint leg chains; left
    has the larger y}
- {what: sole 0.16 x 0.05 m with 4 contact points, why: 'the foot''s lowest collision points in the zero posture:
    their bounding rectangle and extremes'}
- {what: 'knees left_knee +0.600 rad, right_knee +0.600 rad', why: 'the middle pitch joint of each leg, bent by
    robot init''s draft bend within the joint''s limits'}
- {what: nominal posture by inverse kinematics, why: 'soles flat on z = 0 at the zero posture''s hip spacing, pelvis
    upright, CoM over the soles, the other joints as near zero as the constraints allow: review it with drake-lipm
    robot check'}
