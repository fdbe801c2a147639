"""The controller's own model of the robot: plant queries a whole-body controller needs, in numpy."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from drake_lipm.robot import RobotDescription, make_model_plant, nominal_positions


class RobotModel:
    """A second MultibodyPlant of the robot with its own context (never the simulator's)."""

    def __init__(self, robot: RobotDescription):
        self.robot = robot
        self.plant, self.model = make_model_plant(robot)
        plant = self.plant
        self.context = plant.CreateDefaultContext()
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self.mass_kg = plant.CalcTotalMass(self.context)
        joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(self.model)]
        self.actuated_rows = np.array([j.velocity_start() for j in joints])
        self.actuated_q = np.array([j.position_start() for j in joints])
        self.tau_limit = plant.GetEffortUpperLimits()
        self.q_nominal = nominal_positions(plant, self.model, robot)
        self.soles = {s: plant.GetFrameByName(f.sole_frame, self.model) for s, f in robot.feet.items()}
        self._points = robot.contact_points_m.T.copy()
        self._world = plant.world_frame()

    def set_state(self, x: np.ndarray) -> None:
        """Set q and v (the plant's state vector layout)."""
        self.plant.SetPositionsAndVelocities(self.context, x)

    def dynamics(self):
        """(M, C v - tau_g)."""
        plant, ctx = self.plant, self.context
        return plant.CalcMassMatrix(ctx), plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)

    def corner_jacobian(self, side: str):
        """Stacked translational Jacobian of one foot's sole corners, world frame, (3 n_c, nv)."""
        plant, ctx, frame = self.plant, self.context, self.soles[side]
        return plant.CalcJacobianTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, frame, self._points, self._world, self._world
        )

    def sole_terms(self, side: str):
        """(J, Jdot v, J v) of one sole frame's spatial velocity [w; v] in the world frame."""
        plant, ctx, frame = self.plant, self.context, self.soles[side]
        origin = np.zeros(3)
        jac = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, origin, self._world, self._world)
        acc = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, frame, origin, self._world, self._world)
        bias = np.concatenate([acc.rotational(), acc.translational()])
        return jac, bias, jac @ plant.GetVelocities(ctx)

    def com_terms(self):
        """(p_WCcm, J_com, Jdot_com v, v_com)."""
        plant, ctx = self.plant, self.context
        jac = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, JacobianWrtVariable.kV, self._world, self._world)
        bias = plant.CalcBiasCenterOfMassTranslationalAcceleration(
            ctx, JacobianWrtVariable.kV, self._world, self._world
        )
        return plant.CalcCenterOfMassPositionInWorld(ctx), jac, np.asarray(bias), jac @ plant.GetVelocities(ctx)
