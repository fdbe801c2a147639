"""The controller's own model of the robot: plant queries a whole-body controller needs, in numpy.

The floating base is Drake's quaternion floating joint, whose velocities are v = [w_W, v_W, joints]
(the base's angular and translational velocity in the world frame). That makes a few quantities
free once M(q) and C(q, v) v are known (docs/drake-notes.md; checked against Drake's own queries in
``tests/test_wbc_qp.py``):

* the CoM Jacobian is rows 3-5 of M divided by the total mass m, and the CoM bias acceleration
  Jdot_com v is rows 3-5 of C v over m (the translational base rows of the dynamics are Newton's
  law for the whole robot: m c_dd = sum of external forces);
* the generalized gravity force is tau_g = J_com^T m g = g_z M[5, :];
* rows 0-5 of M v are the robot's spatial momentum about the base origin in the world frame, so the
  angular momentum about the CoM is L_Bo - (c - p_Bo) x P;
* the block M[0:3, 3:6] is m [c - p_Bo]x (the whole robot's spatial inertia about Bo), so the CoM is
  p_Bo + (M[2, 4], M[0, 5], M[1, 3]) / m;
* the base's rotation is that of its (normalized) quaternion q[0:4].

A point foot (sidecar ``feet.type: point``) touches the ground at the lowest point of its sphere, ``radius_m``
straight below the sole frame (the sphere's centre) whatever the foot's orientation: :meth:`corner_positions`
and :meth:`corner_jacobian` are of the foot's material point there at this instant, so a stance foot's no-slip
condition J v = 0 is the rolling sphere's (its contact point does not slide) and not a weld.

The tick's nine quantities (M, C v, each sole frame's pose, Jacobian and bias) come from the compiled kinematic
tree (:meth:`RobotModel.tick_queries`, :mod:`drake_lipm.robot.rigid_body`), not through Drake's bindings; the Drake
context is brought up to the state set last only when one of its own queries is asked for.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from controllers.wbc_tick import com_terms, quaternion_rotation
from drake_lipm.errors import StateNotFinite
from drake_lipm.robot.description import RobotDescription, make_model_plant, nominal_positions
from drake_lipm.robot.rigid_body import tree_dynamics, tree_from_plant, tree_work


class RobotModel:
    """A second MultibodyPlant of the robot with its own context (never the simulator's)."""

    def __init__(self, robot: RobotDescription):
        self.robot = robot
        self.plant, self.model = make_model_plant(robot)
        plant = self.plant
        self._context = plant.CreateDefaultContext()
        self._synced = True
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        self.mass_kg = plant.CalcTotalMass(self._context)
        joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(self.model)]
        self.actuated_rows = np.array([j.velocity_start() for j in joints])
        self.actuated_q = np.array([j.position_start() for j in joints])
        self.tau_limit = plant.GetEffortUpperLimits()
        self.q_nominal = nominal_positions(plant, self.model, robot)
        self.soles = {s: plant.GetFrameByName(f.sole_frame, self.model) for s, f in robot.feet.items()}
        self._points = robot.contact_points_m.T.copy()
        self._world = plant.world_frame()
        self.gravity_z = float(plant.gravity_field().gravity_vector()[2])
        base = plant.GetBodyByName(robot.base_body, self.model)
        if (
            not base.is_floating_base_body()
            or not base.has_quaternion_dofs()
            or base.floating_velocities_start_in_v() != 0
        ):
            raise ValueError(f"{robot.name}: the base must be a quaternion floating body first in v")
        self._origin = np.zeros(3)
        self.point_feet = robot.point_feet
        self._down = np.array([0.0, 0.0, -robot.foot_radius_m])
        self.stance_rows = 3 if robot.point_feet else 6
        """Rows of one stance foot's no-slip condition: the contact point's (point) or the sole's spatial velocity."""
        self._x = np.concatenate([self.q_nominal, np.zeros(self.nv)])
        self._v = self._x[self.nq :]
        self.tree = tree_from_plant(plant, self.model, (self.soles["left"], self.soles["right"]))
        """The kinematic tree, compiled (:mod:`drake_lipm.robot.rigid_body`)."""
        self._tree = tuple(self.tree)
        self._work = tuple(tree_work(self.tree))
        nv = self.nv
        self._tick_out = (np.zeros((nv, nv)), np.zeros(nv), np.zeros((2, 3, 4)), np.zeros((2, 6, nv)), np.zeros((2, 6)))

    @property
    def context(self):
        """The Drake model's context, at the state set last."""
        if not self._synced:
            self.plant.SetPositionsAndVelocities(self._context, self._x)
            self._synced = True
        return self._context

    def set_state(self, x: np.ndarray) -> None:
        """Set q and v (the plant's state vector layout); raise :class:`StateNotFinite` for a diverged state."""
        if not np.isfinite(x).all():
            raise StateNotFinite("the plant state is not finite (the simulation diverged)")
        self._x = x
        self._v = x[self.nq :]
        self._synced = False

    def tick_queries(self) -> tuple:
        """(M, C v, pose_l, J_l, bias_l, pose_r, J_r, bias_r) at the state set last, from the compiled tree.

        The sole frames' pose [R | p] (3 x 4), spatial Jacobian [w; v] (6 x nv) and bias acceleration J_dot v (6),
        as :meth:`foot_kinematics` gives them through Drake. The arrays are buffers, rewritten by the next call.
        """
        mass_matrix, cv, poses, jacobians, biases = self._tick_out
        tree_dynamics(self._x, self._tree, self._work, mass_matrix, cv, poses, jacobians, biases)
        return mass_matrix, cv, poses[0], jacobians[0], biases[0], poses[1], jacobians[1], biases[1]

    def mass_and_bias(self):
        """(M, C v) at the state set last."""
        return self.plant.CalcMassMatrix(self.context), self.plant.CalcBiasTerm(self.context)

    def dynamics(self):
        """(M, C v - tau_g, C v), with tau_g from the floating-base identity (module text)."""
        mass_matrix, cv = self.mass_and_bias()
        return mass_matrix, cv - self.gravity_z * mass_matrix[5], cv

    def com_terms(self, mass_matrix: np.ndarray, cv: np.ndarray):
        """(p_WCcm, Jdot_com v, v_com, L about the CoM) from M and C v; J_com is M[3:6] / m (module text).

        The first is an array, the other three are tuples of floats (:func:`controllers.wbc_tick.com_terms`).
        """
        t = com_terms(mass_matrix, cv, self._x, self.mass_kg)
        return np.array(t[:3]), t[3:6], t[6:9], t[9:12]

    def base_rotation(self) -> np.ndarray:
        """The base's rotation matrix (3 x 3) from the state's quaternion (module text)."""
        rotation = np.empty((3, 3))
        quaternion_rotation(self._x[:4], rotation)
        return rotation

    def foot_kinematics(self, side: str) -> tuple:
        """(pose [R | p] (3 x 4), spatial Jacobian [w; v] (6 x nv), bias acceleration Jdot v (6)) of a sole frame.

        Everything the tick needs of a foot, in three queries (:mod:`controllers.wbc_tick` derives the contact
        points' positions, Jacobians and biases from them).
        """
        plant, ctx, frame, world = self.plant, self.context, self.soles[side], self._world
        jac = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, self._origin, world, world)
        acc = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, frame, self._origin, world, world)
        return frame.CalcPoseInWorld(ctx).GetAsMatrix34(), jac, acc.get_coeffs()

    def _contact_points(self, side: str) -> np.ndarray:
        """(3, n_c) the foot's contact points in its sole frame: the corners, or a point foot's lowest point."""
        if not self.point_feet:
            return self._points
        rotation = self.soles[side].CalcPoseInWorld(self.context).rotation().matrix()
        return (rotation.T @ self._down).reshape(3, 1)

    def corner_jacobian(self, side: str):
        """Stacked translational Jacobian of one foot's sole corners (or contact point), world frame, (3 n_c, nv)."""
        plant, ctx, frame = self.plant, self.context, self.soles[side]
        return plant.CalcJacobianTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, frame, self._contact_points(side), self._world, self._world
        )

    def stance_jacobian(self, side: str):
        """(J, Jdot v) of a stance foot's no-slip condition: the sole's spatial velocity, or the contact point's."""
        if not self.point_feet:
            return self.sole_jacobian(side)
        plant, ctx, frame, world = self.plant, self.context, self.soles[side], self._world
        point = self._contact_points(side)[:, 0]
        jac = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame, point, world, world)
        acc = plant.CalcBiasTranslationalAcceleration(ctx, JacobianWrtVariable.kV, frame, point, world, world)
        return jac, acc[:, 0]

    def sole_jacobian(self, side: str):
        """(J, Jdot v) of one sole frame's spatial velocity [w; v] in the world frame."""
        plant, ctx, frame, world = self.plant, self.context, self.soles[side], self._world
        jac = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, self._origin, world, world)
        acc = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, frame, self._origin, world, world)
        return jac, acc.get_coeffs()

    def sole_terms(self, side: str):
        """(J, Jdot v, J v) of one sole frame's spatial velocity [w; v] in the world frame."""
        jac, bias = self.sole_jacobian(side)
        return jac, bias, jac @ self._v

    def corner_positions(self, side: str) -> np.ndarray:
        """World positions of one foot's sole corners (or contact point), (3, n_c)."""
        return self.plant.CalcPointsPositions(self.context, self.soles[side], self._contact_points(side), self._world)

    def sole_pose(self, side: str) -> np.ndarray:
        """[R | p] (3 x 4) of a sole frame in the world."""
        return self.soles[side].CalcPoseInWorld(self.context).GetAsMatrix34()
