"""Joint PD about the nominal posture with a static feed-forward: a simple standing controller.

tau = tau_static + K_p (q_nom - q) - K_d v on every actuated joint, where tau_static is the
least-squares joint torque that holds the nominal posture with the weight shared equally by the
sole contact points (one solve at construction, from the controller's own plant).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_lipm.robot import RobotDescription, make_model_plant, nominal_positions


def static_standing_torque(plant, model, robot: RobotDescription, q_nominal: np.ndarray) -> np.ndarray:
    """Actuator torques (actuator order) of the nominal posture with equal vertical corner forces."""
    from pydrake.multibody.tree import JacobianWrtVariable

    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q_nominal)
    tau_g = plant.CalcGravityGeneralizedForces(context)  # generalized force of gravity
    world = plant.world_frame()
    jacobians = []
    for foot in robot.feet.values():
        frame = plant.GetFrameByName(foot.sole_frame, model)
        jacobians.append(
            plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, frame, robot.contact_points_m.T, world, world
            )
        )
    jc = np.vstack(jacobians)  # (3 n_c, nv)
    n_c = jc.shape[0] // 3
    weight = plant.CalcTotalMass(context) * 9.81
    f = np.zeros(3 * n_c)
    f[2::3] = weight / n_c
    b = plant.MakeActuationMatrix()
    # B tau = -tau_g - Jc^T f on the joint rows; the base rows balance by construction of f.
    tau, *_ = np.linalg.lstsq(b, -tau_g - jc.T @ f, rcond=None)
    return tau


class JointPdController(LeafSystem):
    """Standing controller. Input port ``state`` (plant state); output port ``torque`` (actuators)."""

    def __init__(self, robot: RobotDescription, kp: float, kd: float, period_s: float):
        super().__init__()
        self._plant, self._model = make_model_plant(robot)
        plant = self._plant
        q_nom = nominal_positions(plant, self._model, robot)
        self._tau_static = static_standing_torque(plant, self._model, robot, q_nom)
        joints = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices(self._model)]
        self._q_index = np.array([j.position_start() for j in joints])  # state index of each actuator's joint
        self._v_index = np.array([plant.num_positions() + j.velocity_start() for j in joints])
        self._q_target = q_nom[self._q_index]
        self._kp, self._kd = kp, kd
        self._limits = plant.GetEffortUpperLimits()
        n_x = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", n_x)
        self._tau_state = self.DeclareDiscreteState(plant.num_actuators())
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareStateOutputPort("torque", self._tau_state)

    def get_state_input_port(self):
        """The plant state input."""
        return self._state

    def get_torque_output_port(self):
        """The actuation output, in the plant's actuator order."""
        return self.GetOutputPort("torque")

    def _update(self, context, discrete_state):
        x = self._state.Eval(context)
        tau = self._tau_static + self._kp * (self._q_target - x[self._q_index]) - self._kd * x[self._v_index]
        discrete_state.get_mutable_vector().SetFromVector(np.clip(tau, -self._limits, self._limits))
