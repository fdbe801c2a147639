"""Kajita 2001 §5's own controller as a baseline (``controller.kind=ikpd``).

The paper walked its humanoid with the 3D-LIPM pattern turned into joint angles by inverse kinematics and
tracked by the joints' servos: no force control, no ZMP or slip control, no feedback from the measured CoM.
Each tick this system does the same with the planner's references:

* inverse kinematics on the controller's own model (:class:`LegIk`): the CoM at ``com``, the base at roll 0,
  pitch ``base_pitch`` and yaw ``base_yaw``, each sole at its ``{side}_pos`` with its yaw ``{side}_yaw`` and flat
  (18 equations for the 18 velocities of a floating robot with two 6-DOF legs), by damped Newton steps from
  the last tick's solution (at most :data:`NEWTON_STEPS` a tick; one is usually enough, the pattern moving
  little in a tick);
* stiff joint servos on the actuated joints toward the solution: tau = K_p (q_ik - q) + K_d (q_ik_dot - q_dot),
  q_ik_dot the solution's rate over the tick, clipped to the torque limits (``controller.servo_kp``,
  ``controller.servo_kd``). The servos are the plant's own PD actuators (``desired_state`` output port to the
  plant's desired-state input), which the discrete solver integrates implicitly: a geared position servo's
  stiffness stays stable at the plant's step, where an explicit PD of the same gains would not. The
  ``torque`` output (a feed-forward) is zero.

The solution never sees the measured state: the pattern alone sets it, as in the paper.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from controllers.model import RobotModel
from drake_lipm.busy import BusyTime
from drake_lipm.errors import ConfigError
from drake_lipm.planners import references as refs
from drake_lipm.robot.description import RobotDescription

NEWTON_STEPS = 8
NEWTON_TOLERANCE = 1e-6
"""Newton stops once every error is below this (m or rad): usually after one step, the pattern moving little."""
DAMPING = 1e-6
"""Levenberg damping of the Newton steps, (m or rad)^2: near a straight knee the step stays bounded."""
IK_FAIL_M = 0.05
"""A tick whose IK leaves more than this residual fails the run (the pattern out of the legs' reach)."""


def _rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rotation vector (world frame, rad) that turns ``current`` into ``target`` (3x3 rotation matrices)."""
    from pydrake.math import RotationMatrix

    aa = (RotationMatrix(target) @ RotationMatrix(current).inverse()).ToAngleAxis()
    return aa.axis() * aa.angle()


class LegIk:
    """Whole-body inverse kinematics of a two-legged robot on its model plant (module text)."""

    def __init__(self, model: RobotModel, knee_min_rad: float = 0.0):
        from pydrake.multibody.tree import JacobianWrtVariable

        if model.robot.point_feet or model.nv != 18:
            raise ConfigError(
                f"invalid value 'ikpd' for controller.kind: it needs two 6-DOF legs on soles (18 velocities), and "
                f"{model.robot.name} has {model.nv} velocities on {model.robot.foot_type} feet",
                key="controller.kind",
            )
        self.model = model
        self.plant, self.context = model.plant, model.plant.CreateDefaultContext()
        self._base = self.plant.GetBodyByName(model.robot.base_body, model.model)
        self._wrt = JacobianWrtVariable.kV
        self.q = model.q_nominal.copy()
        self.residual_m = 0.0
        self._lower = self.plant.GetPositionLowerLimits()
        self._upper = self.plant.GetPositionUpperLimits()
        for name in model.robot.knee_joints:  # a straight knee is singular: kept bent, as the QP keeps it
            i = self.plant.GetJointByName(name, model.model).position_start()
            if self._upper[i] > 0.0:
                self._lower[i] = max(self._lower[i], knee_min_rad)
            else:
                self._upper[i] = min(self._upper[i], -knee_min_rad)

    def solve(self, com: np.ndarray, base_rotation: np.ndarray, soles: dict) -> np.ndarray:
        """Generalized positions that put the CoM, the base's orientation and the soles' poses where asked.

        ``soles``: side -> (position (3,), rotation (3, 3)). Returns the positions (the model's order).
        """
        plant, context, world = self.plant, self.context, self.plant.world_frame()
        for _ in range(NEWTON_STEPS):
            plant.SetPositions(context, self.q)
            rows, errors = [], []
            rows.append(plant.CalcJacobianCenterOfMassTranslationalVelocity(context, self._wrt, world, world))
            errors.append(com - plant.CalcCenterOfMassPositionInWorld(context))
            base_pose = self._base.EvalPoseInWorld(context)
            rows.append(
                plant.CalcJacobianSpatialVelocity(
                    context, self._wrt, self._base.body_frame(), np.zeros(3), world, world
                )[:3]
            )
            errors.append(_rotation_error(base_pose.rotation().matrix(), base_rotation))
            for side, (position, rotation) in soles.items():
                frame = self.model.soles[side]
                pose = frame.CalcPoseInWorld(context)
                rows.append(plant.CalcJacobianSpatialVelocity(context, self._wrt, frame, np.zeros(3), world, world))
                errors.append(_rotation_error(pose.rotation().matrix(), rotation))
                errors.append(position - pose.translation())
            jac, err = np.vstack(rows), np.concatenate(errors)
            if np.max(np.abs(err)) < NEWTON_TOLERANCE:
                break
            dv = np.linalg.solve(jac.T @ jac + DAMPING * np.eye(jac.shape[1]), jac.T @ err)
            q = np.clip(self.q + plant.MapVelocityToQDot(context, dv), self._lower, self._upper)
            q[:4] /= np.linalg.norm(q[:4])
            self.q = q
        plant.SetPositions(context, self.q)
        com_now = plant.CalcCenterOfMassPositionInWorld(context)
        foot_errors = [
            np.linalg.norm(p - self.model.soles[s].CalcPoseInWorld(context).translation())
            for s, (p, _) in soles.items()
        ]
        self.residual_m = float(max([np.linalg.norm(com - com_now)] + foot_errors))
        return self.q


class IkPdController(LeafSystem):
    """Ports: ``state`` and ``references`` in, ``torque`` out (the plant's actuator order)."""

    def __init__(self, robot: RobotDescription, config):
        super().__init__()
        self.model = RobotModel(robot)
        self.ik = LegIk(self.model, config.knee_min_rad)
        self._config = config
        m = self.model
        self._q_index = m.actuated_q
        self._kp, self._kd = config.servo_kp, config.servo_kd
        self._dt = config.period_s
        self.failed_reason = ""
        self.ik_residual_max_m = 0.0
        self._state = self.DeclareVectorInputPort("state", m.nq + m.nv)
        self._refs = self.DeclareVectorInputPort("references", refs.SIZE)
        self._tau = self.DeclareDiscreteState(len(m.actuated_rows))
        self._last_q = self.DeclareDiscreteState(m.q_nominal[self._q_index].copy())
        start = np.concatenate([m.q_nominal[self._q_index], np.zeros(len(m.actuated_rows))])
        self._desired = self.DeclareDiscreteState(start)
        self.busy = BusyTime()
        """Wall time spent in the control update (the loop's breakdown)."""
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self.busy.timed(self._update))
        self.DeclareStateOutputPort("torque", self._tau)
        self.DeclareStateOutputPort("desired_state", self._desired)

    def get_state_input_port(self):
        """The plant state input."""
        return self._state

    def get_torque_output_port(self):
        """The actuation output, in the plant's actuator order."""
        return self.GetOutputPort("torque")

    def report(self) -> dict:
        """The IK's largest residual and the PD gains, for ``summary.json``."""
        return {"ik_residual_max_m": self.ik_residual_max_m, "ikpd_kp": self._kp, "ikpd_kd": self._kd}

    def _update(self, context, discrete_state):
        from pydrake.math import RollPitchYaw, RotationMatrix

        r = self._refs.Eval(context)
        s = refs.SLICES
        base = RollPitchYaw(0.0, float(r[s["base_pitch"]][0]), float(r[s["base_yaw"]][0])).ToRotationMatrix()
        soles = {}
        for side in ("left", "right"):
            yaw = float(r[s[f"{side}_yaw"]][0])
            soles[side] = (np.array(r[s[f"{side}_pos"]]), RotationMatrix.MakeZRotation(yaw).matrix())
        q = self.ik.solve(np.array(r[s["com"]]), base.matrix(), soles)
        self.ik_residual_max_m = max(self.ik_residual_max_m, self.ik.residual_m)
        if self.ik.residual_m > IK_FAIL_M and not self.failed_reason:
            self.failed_reason = (
                f"inverse kinematics left {1000 * self.ik.residual_m:.0f} mm at t = {context.get_time():.3f} s "
                "(the pattern is out of the legs' reach)"
            )
        target = q[self._q_index]
        last = discrete_state.get_mutable_vector(1)
        rate = (target - last.get_value()) / self._dt
        last.SetFromVector(target)
        discrete_state.get_mutable_vector(2).SetFromVector(np.concatenate([target, rate]))
