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
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import ComPositionConstraint, InverseKinematics
    from pydrake.solvers import Solve

    plant, model, context = nominal_model(robot)
    q0 = plant.GetPositions(context)
    world = plant.world_frame()
    base = plant.GetBodyByName(robot.base_body, model)
    frames = [plant.GetFrameByName(f.sole_frame, model) for f in robot.feet.values()]
    feet = [frame.CalcPoseInWorld(context).translation() for frame in frames]
    ik = InverseKinematics(plant, with_joint_limits=True)
    for frame, p in zip(frames, feet):
        ik.AddPositionConstraint(frame, np.zeros(3), world, p, p)
    ik.AddOrientationConstraint(
        world, base.EvalPoseInWorld(context).rotation(), base.body_frame(), RotationMatrix(), 0.0
    )
    prog, q = ik.get_mutable_prog(), ik.q()
    com = prog.NewContinuousVariables(3, "com")
    prog.AddConstraint(ComPositionConstraint(plant, None, world, ik.context()), np.concatenate([q, com]))
    middle = 0.5 * (feet[0] + feet[1])
    band = np.array([TOLERANCE_M, TOLERANCE_M, np.inf])
    prog.AddBoundingBoxConstraint(middle - band, middle + band, com)
    prog.AddQuadraticErrorCost(np.eye(len(q0)), q0, q)
    prog.SetInitialGuess(q, q0)
    prog.SetInitialGuess(com, plant.CalcCenterOfMassPositionInWorld(context))
    result = Solve(prog)
    if not result.is_success():
        raise RobotModelError(f"{robot.name}: no posture on its two point feet puts its CoM above them")
    return result.GetSolution(q)
