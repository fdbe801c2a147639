"""A standing posture for point feet: the CoM straight above the midpoint of the two contact points.

On two point contacts the support is the segment between them: a CoM ahead of or behind it has no ZMP that holds it
(the robot falls at the LIP's rate, e-fold every sqrt(z / g)). The nominal posture of a point-foot sidecar need not
put the CoM there (Duong & Tran's knees bend forward, carrying the thighs' masses 0.015 m ahead of the tips), so a
walk that starts standing on both feet starts from this posture: the feet where the nominal posture has them, the
base upright and at its nominal height and yaw, the CoM over their midpoint (pydrake InverseKinematics).
"""

from __future__ import annotations

import numpy as np

from drake_lipm.errors import RobotModelError
from drake_lipm.robot.description import RobotDescription
from drake_lipm.robot.momentum import nominal_model

TOLERANCE_M = 1e-6
"""How far the solved CoM may be from above the feet's midpoint, m."""


def point_stand_positions(robot: RobotDescription) -> np.ndarray:
    """Generalized positions standing on both point feet with the CoM above their midpoint (module text)."""
    nominal = nominal_model(robot)
    plant, _, context = nominal
    feet = [plant.GetFrameByName(f.sole_frame).CalcPoseInWorld(context).translation() for f in robot.feet.values()]
    solved = _solve(robot, nominal, {side: None for side in robot.feet}, 0.5 * (feet[0] + feet[1]), None)
    if solved is None:
        raise RobotModelError(f"{robot.name}: no posture on its two point feet puts its CoM above them")
    return solved


def one_foot_positions(robot: RobotDescription, stance: str, com_offset_m, swing_offset_m, pitch_rad: float):
    """Generalized positions at rest on the ``stance`` point foot, the other lifted (a one-foot start).

    The stance foot where the nominal posture has it; the CoM ``com_offset_m`` (x, y) from its contact point; the
    swing foot's centre ``swing_offset_m`` (x, y, z) from the stance foot's; the base at roll 0, ``pitch_rad``
    and its nominal yaw. None if no posture does it (pydrake InverseKinematics).
    """
    nominal = nominal_model(robot)
    plant, _, context = nominal
    p = plant.GetFrameByName(robot.feet[stance].sole_frame).CalcPoseInWorld(context).translation()
    swing = "left" if stance == "right" else "right"
    targets = {stance: None, swing: p + np.asarray(swing_offset_m, dtype=float)}
    com = p + np.array([com_offset_m[0], com_offset_m[1], 0.0])
    return _solve(robot, nominal, targets, com, pitch_rad)


def _solve(robot: RobotDescription, nominal, feet: dict, com_xy, pitch_rad):
    """IK: each foot at its nominal place (None) or the given point, the CoM above ``com_xy``, the base upright.

    Upright, or at ``pitch_rad``; the posture nearest the nominal one. ``nominal`` is the robot's
    :func:`nominal_model` (plant, model, context at the nominal posture). None without a solution.
    """
    from pydrake.math import RollPitchYaw, RotationMatrix
    from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
    from pydrake.solvers import Solve

    plant, model, context = nominal
    q0 = plant.GetPositions(context)
    world = plant.world_frame()
    base = plant.GetBodyByName(robot.base_body, model)
    ik = InverseKinematics(plant, with_joint_limits=True)
    for side, target in feet.items():
        frame = plant.GetFrameByName(robot.feet[side].sole_frame, model)
        p = frame.CalcPoseInWorld(context).translation() if target is None else target
        ik.AddPositionConstraint(frame, np.zeros(3), world, p, p)
    rotation = base.EvalPoseInWorld(context).rotation()
    if pitch_rad is not None:
        yaw = RollPitchYaw(rotation).yaw_angle()
        rotation = RotationMatrix(RollPitchYaw(0.0, pitch_rad, yaw))
    ik.AddOrientationConstraint(world, rotation, base.body_frame(), RotationMatrix(), 0.0)
    prog, q = ik.get_mutable_prog(), ik.q()
    com = prog.NewContinuousVariables(3, "com")
    prog.AddConstraint(ComPositionConstraint(plant, None, world, ik.context()), np.concatenate([q, com]))
    band = np.array([TOLERANCE_M, TOLERANCE_M, np.inf])
    prog.AddBoundingBoxConstraint(np.asarray(com_xy) - band, np.asarray(com_xy) + band, com)
    prog.AddQuadraticErrorCost(np.eye(len(q0)), q0, q)
    prog.SetInitialGuess(q, q0)
    prog.SetInitialGuess(com, plant.CalcCenterOfMassPositionInWorld(context))
    result = Solve(prog)
    return result.GetSolution(q) if result.is_success() else None
