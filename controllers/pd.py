"""Joint PD about the nominal posture with a static feed-forward: a simple standing controller.

tau = tau_static + K_p (q_nom - q) - K_d v on every actuated joint, where tau_static is the
least-squares joint torque that holds the nominal posture with the weight shared equally by the
sole contact points (one solve at construction, from the controller's own plant).
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from controllers.model import RobotModel
from drake_lipm.busy import BusyTime
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.robot.description import RobotDescription


def static_standing_torque(model: RobotModel) -> np.ndarray:
    """Actuator torques (actuator order) of the nominal posture with equal vertical corner forces."""
    model.set_state(np.concatenate([model.q_nominal, np.zeros(model.nv)]))
    plant, context = model.plant, model.context
    tau_g = plant.CalcGravityGeneralizedForces(context)  # generalized force of gravity
    jc = np.vstack([model.corner_jacobian(side) for side in model.soles])  # (3 n_c, nv)
    n_c = jc.shape[0] // 3
    f = np.zeros(3 * n_c)
    f[2::3] = model.mass_kg * GRAVITY_MPS2 / n_c
    # B tau = -tau_g - Jc^T f on the joint rows; the base rows balance by construction of f.
    tau, *_ = np.linalg.lstsq(plant.MakeActuationMatrix(), -tau_g - jc.T @ f, rcond=None)
    return tau


class JointPdController(LeafSystem):
    """Standing controller. Input port ``state`` (plant state); output port ``torque`` (actuators)."""

    def __init__(self, robot: RobotDescription, kp: float, kd: float, period_s: float):
        super().__init__()
        model = RobotModel(robot)
        self._tau_static = static_standing_torque(model)
        self._q_index = model.actuated_q  # state index of each actuator's joint
        self._v_index = model.nq + model.actuated_rows
        self._q_target = model.q_nominal[self._q_index]
        self._kp, self._kd = kp, kd
        self.failed_reason = ""
        """Always empty: joint PD cannot fail."""
        self._limits = model.tau_limit
        self._state = self.DeclareVectorInputPort("state", model.nq + model.nv)
        self._tau_state = self.DeclareDiscreteState(len(model.actuated_rows))
        self.busy = BusyTime()
        """Wall time spent in the control update (the loop's breakdown)."""
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self.busy.timed(self._update))
        self.DeclareStateOutputPort("torque", self._tau_state)

    def get_state_input_port(self):
        """The plant state input."""
        return self._state

    def report(self) -> dict:
        """Nothing to add to ``summary.json``."""
        return {}

    def get_torque_output_port(self):
        """The actuation output, in the plant's actuator order."""
        return self.GetOutputPort("torque")

    def _update(self, context, discrete_state):
        x = self._state.Eval(context)
        tau = self._tau_static + self._kp * (self._q_target - x[self._q_index]) - self._kd * x[self._v_index]
        discrete_state.get_mutable_vector().SetFromVector(np.clip(tau, -self._limits, self._limits))
