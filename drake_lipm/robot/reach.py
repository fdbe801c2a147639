"""How far a walking plan keeps the knees bent: the legs' reach, from the robot's own model.

A straight leg is singular: its Jacobian loses the direction along the leg, so a whole-body QP can
no longer hold the CoM height through it, and with both legs straight in a double support the
stabilized no-slip rows have no solution. The controller keeps the knees bent by
``controller.knee_min_rad`` (a joint limit in the QP). A plan that needs them straighter makes
the controller lower the CoM on its own, off the plan: on Kajita's circle the CoM then fell 8 mm
below its reference where the legs were spread, and the circle closed 32 mm off instead of 1 mm.

The geometry (all at the nominal posture, from the plant): each hip joint's position relative to
the CoM (base frame), each ankle joint's relative to its sole frame, and the thigh and shank
lengths (hip to knee, knee to ankle). With the knee bent by kappa the hip-to-ankle distance is
    d(kappa) = sqrt(l_t^2 + l_s^2 + 2 l_t l_s cos kappa)
(law of cosines, kappa = 0 straight). A stance foot whose ankle is a horizontal distance r from
its hip allows the hip at most sqrt(d^2 - r^2) above the ankle; :func:`hip_height_margin_m` is how
far below that the plan keeps the hips, sample by sample. A pelvis pitching by theta moves the whole
CoM relative to the hips by (m_base / m) (R_y(theta) - I) r_base (r_base: the base's CoM from the
hip point), which the margin includes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.robot.description import RobotDescription

SIDES = ("left", "right")


@dataclasses.dataclass(frozen=True)
class LegGeometry:
    """The legs' reach at the nominal posture (see the module text)."""

    hip_from_com_m: dict
    """side -> (3,) hip joint minus the whole CoM, base frame."""
    ankle_from_sole_m: dict
    """side -> (3,) ankle joint minus the sole frame's origin, sole frame."""
    thigh_m: float
    shank_m: float
    base_mass_share: float
    """Mass of the base body over the robot's."""
    base_com_from_hip_m: np.ndarray
    """(3,) the base body's CoM minus the hips' midpoint, base frame."""
    sole_from_com_m: dict
    """side -> (3,) sole frame's origin minus the whole CoM, base frame."""
    com_gains: dict
    """side -> (3, 3) G of :func:`drake_lipm.robot.momentum.foot_momentum_gains`: the CoM's displacement relative to the
    base per displacement of that sole relative to the base (base frame). A foot a step ahead drags the CoM
    ahead of the hips (by 4 cm for a 0.25 m step on the humanoid)."""

    def leg_length_m(self, knee_rad: float) -> float:
        """Hip-to-ankle distance with the knee bent by ``knee_rad`` (0 straight)."""
        a, b = self.thigh_m, self.shank_m
        return math.sqrt(a * a + b * b + 2.0 * a * b * math.cos(knee_rad))


def leg_geometry(robot: RobotDescription, momentum_gains: dict | None = None) -> LegGeometry | None:
    """The legs' reach from the robot's plant; None for a robot without ``knee_joints``.

    ``momentum_gains``: :func:`drake_lipm.robot.momentum.foot_momentum_gains` of the robot when the caller has them.
    """
    from drake_lipm.robot.momentum import foot_momentum_gains, nominal_model

    if not robot.knee_joints:
        return None
    plant, model, context = nominal_model(robot)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    hips, ankles, soles, thighs, shanks = {}, {}, {}, [], []
    for name in robot.knee_joints:
        knee = plant.GetJointByName(name, model)
        hip = _joint_with_child(plant, model, knee.parent_body())
        ankle = _joint_with_parent(plant, model, knee.child_body())
        p_hip, p_knee, p_ankle = (_joint_point(j, context) for j in (hip, knee, ankle))
        side = _side_of(robot, plant, model, context, p_ankle)
        sole = plant.GetFrameByName(robot.feet[side].sole_frame, model).CalcPoseInWorld(context)
        hips[side] = p_hip - com
        soles[side] = np.asarray(sole.translation()) - com
        ankles[side] = sole.rotation().inverse().multiply(p_ankle - sole.translation())
        thighs.append(np.linalg.norm(p_knee - p_hip))
        shanks.append(np.linalg.norm(p_ankle - p_knee))
    if set(hips) != set(SIDES):
        return None
    base = plant.GetBodyByName(robot.base_body, model)
    base_com = base.EvalPoseInWorld(context).multiply(base.CalcCenterOfMassInBodyFrame(context))
    mid_hip = 0.5 * (hips["left"] + hips["right"]) + com
    return LegGeometry(
        hip_from_com_m=hips,
        ankle_from_sole_m=ankles,
        thigh_m=float(np.mean(thighs)),
        shank_m=float(np.mean(shanks)),
        base_mass_share=float(base.get_mass(context) / plant.CalcTotalMass(context)),
        base_com_from_hip_m=np.asarray(base_com - mid_hip),
        sole_from_com_m=soles,
        com_gains={side: g for side, (_, g) in (momentum_gains or foot_momentum_gains(robot)).items()},
    )


def _joint_point(joint, context) -> np.ndarray:
    return np.asarray(joint.frame_on_child().CalcPoseInWorld(context).translation())


def _joint_with_child(plant, model, body):
    for index in plant.GetJointIndices(model):
        joint = plant.get_joint(index)
        if joint.child_body().index() == body.index():
            return joint
    raise ValueError(f"no joint moves body {body.name()}")


def _joint_with_parent(plant, model, body):
    """The ankle below a knee: the 1-DOF joint hanging from ``body``, else a fixed one (a point foot's tip)."""
    hanging = [plant.get_joint(i) for i in plant.GetJointIndices(model)]
    hanging = [j for j in hanging if j.parent_body().index() == body.index()]
    for joint in sorted(hanging, key=lambda j: j.num_velocities() != 1):
        if joint.num_velocities() <= 1:
            return joint
    raise ValueError(f"no joint hangs from body {body.name()}")


def _side_of(robot, plant, model, context, point) -> str:
    """The foot whose sole frame is nearest to ``point`` (the ankle of that leg)."""
    distance = {
        side: np.linalg.norm(plant.GetFrameByName(f.sole_frame, model).CalcPoseInWorld(context).translation() - point)
        for side, f in robot.feet.items()
    }
    return min(distance, key=distance.get)


def hip_height_margin_m(pattern, geometry: LegGeometry, com_height_m: float, knee_min_rad: float) -> np.ndarray:
    """(n,) how far each planned sample keeps its hips below where a stance knee would bend only ``knee_min_rad``.

    Negative where the plan needs a stance knee straighter than that. Uses the pattern's CoM, base yaw,
    pelvis pitch and stance feet (every foot on the ground counts); +inf where no foot stands.
    """
    n = len(pattern.t)
    reach = geometry.leg_length_m(knee_min_rad)
    yaw = np.asarray(pattern.base_yaw)
    cos_y, sin_y = np.cos(yaw), np.sin(yaw)
    theta = np.asarray(pattern.base_pitch[:, 0]) if pattern.base_pitch is not None else np.zeros(n)
    # the pelvis pitch moves the whole CoM relative to the hips (base frame, pitch about the lateral axis)
    bx, _, bz = geometry.base_com_from_hip_m
    share = geometry.base_mass_share
    shift_x = share * (bx * (np.cos(theta) - 1.0) + bz * np.sin(theta))
    shift_z = share * (-bx * np.sin(theta) + bz * (np.cos(theta) - 1.0))
    # the legs move the CoM relative to the base: e = (I - sum G)^-1 sum G (u - u0), u a sole from the CoM
    # (base frame), so the hips sit at the CoM + R (hip_from_com - e)
    drag = np.zeros((n, 3))
    for side in SIDES:
        u = np.column_stack(
            [pattern.feet[side]["pos"][:, :2] - pattern.com, pattern.feet[side]["pos"][:, 2] - com_height_m]
        )
        u_base = np.column_stack([cos_y * u[:, 0] + sin_y * u[:, 1], -sin_y * u[:, 0] + cos_y * u[:, 1], u[:, 2]])
        drag += (u_base - geometry.sole_from_com_m[side]) @ geometry.com_gains[side].T
    total = geometry.com_gains["left"] + geometry.com_gains["right"]
    drag = drag @ np.linalg.inv(np.eye(3) - total).T
    margin = np.full(n, np.inf)
    for side in SIDES:
        foot = pattern.feet[side]
        stance = np.asarray(foot["stance"], dtype=bool)
        hx, hy, hz = geometry.hip_from_com_m[side]
        hx = hx - shift_x - drag[:, 0]
        hy = hy - drag[:, 1]
        hip_x = pattern.com[:, 0] + cos_y * hx - sin_y * hy
        hip_y = pattern.com[:, 1] + sin_y * hx + cos_y * hy
        hip_z = com_height_m + hz - shift_z - drag[:, 2]
        ax, ay, az = geometry.ankle_from_sole_m[side]
        fy_c, fy_s = np.cos(foot["yaw"]), np.sin(foot["yaw"])
        ankle_x = foot["pos"][:, 0] + fy_c * ax - fy_s * ay
        ankle_y = foot["pos"][:, 1] + fy_s * ax + fy_c * ay
        ankle_z = foot["pos"][:, 2] + az
        horizontal = np.hypot(hip_x - ankle_x, hip_y - ankle_y)
        # beyond reach the margin goes on falling with the distance still missing
        room = np.sqrt(np.clip(reach * reach - horizontal * horizontal, 0.0, None)) + (reach - horizontal).clip(max=0.0)
        mine = ankle_z + room - hip_z
        margin = np.where(stance, np.minimum(margin, mine), margin)
    return margin


def highest_standing_com_m(robot: RobotDescription, knee_min_rad: float = 0.0) -> float:
    """The highest CoM height the robot can stand at, m: any robot, whatever its legs (knees or telescopic).

    Inverse kinematics (pydrake ``InverseKinematics`` with the joint limits, the knees of ``knee_joints`` kept
    bent by ``knee_min_rad``) maximizes the CoM's height with both soles where and as the nominal posture puts
    them and the pelvis as upright as there.
    """
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
    from pydrake.solvers import Solve

    from drake_lipm.robot.description import make_model_plant, nominal_positions

    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    q0 = nominal_positions(plant, model, robot)
    plant.SetPositions(context, q0)
    world = plant.world_frame()
    ik = InverseKinematics(plant, with_joint_limits=True)
    frames = [plant.GetFrameByName(f.sole_frame, model) for f in robot.feet.values()]
    frames.append(plant.GetBodyByName(robot.base_body, model).body_frame())
    for frame in frames:
        pose = frame.CalcPoseInWorld(context)
        if frame is not frames[-1]:
            p = pose.translation()
            ik.AddPositionConstraint(frame, np.zeros(3), world, p, p)
        ik.AddOrientationConstraint(world, pose.rotation(), frame, RotationMatrix(), 0.0)
    prog, q = ik.get_mutable_prog(), ik.q()
    for name in robot.knee_joints:
        joint = plant.GetJointByName(name, model)
        prog.AddBoundingBoxConstraint(knee_min_rad, joint.position_upper_limits()[0], q[joint.position_start()])
    com = prog.NewContinuousVariables(3, "com")
    prog.AddConstraint(ComPositionConstraint(plant, None, world, ik.context()), np.concatenate([q, com]))
    prog.AddLinearCost(-com[2])
    prog.SetInitialGuess(q, q0)
    prog.SetInitialGuess(com, plant.CalcCenterOfMassPositionInWorld(context))
    result = Solve(prog)
    if not result.is_success():
        return float(plant.CalcCenterOfMassPositionInWorld(context)[2])  # at least the nominal posture stands
    return float(result.GetSolution(com)[2])
