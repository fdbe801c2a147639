"""The whole-body QP controller as a LeafSystem (standing balance in double support).

Ports: input ``state`` (plant state); outputs ``torque`` (actuator order) and ``diagnostics``
(qp_status: 0 solved / 1 failed, qp_solve_us, tick_us). It owns its plant model and context
(:class:`~controllers.model.RobotModel`) and never reads the simulator's. A failed solve holds the
previous torque for at most ``max_failed_ticks`` consecutive ticks; past that ``failed_reason`` is
set, and the runner ends the run with status ``failed``. Every failure is counted in ``qp_failures``.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.systems.framework import LeafSystem

from controllers.model import RobotModel
from controllers.wbc_qp import QpFailure, Task, build_wbc_qp, solve_wbc_qp
from drake_lipm.config import ControllerConfig
from drake_lipm.robot import RobotDescription

SIDES = ("left", "right")


class WholeBodyController(LeafSystem):
    """Holds the CoM over its initial place, the pelvis upright and the joints near the nominal posture."""

    def __init__(
        self,
        robot: RobotDescription,
        config: ControllerConfig,
        com_gains=(100.0, 20.0),
        orientation_gains=(200.0, 30.0),
        posture_gains=(100.0, 20.0),
        f_min_N: float = 2.0,
    ):
        super().__init__()
        self._model = RobotModel(robot)
        self._config = config
        m = self._model
        self._com_gains, self._orientation_gains, self._posture_gains = com_gains, orientation_gains, posture_gains
        self._f_min = f_min_N
        m.set_state(np.concatenate([m.q_nominal, np.zeros(m.nv)]))
        self._com_target = m.com_terms()[0].copy()
        self._q_target = m.q_nominal[m.actuated_q]
        self._posture_a = np.zeros((len(m.actuated_rows), m.nv))
        self._posture_a[np.arange(len(m.actuated_rows)), m.actuated_rows] = 1.0
        self._base_a = np.eye(m.nv)[:3]
        self._state = self.DeclareVectorInputPort("state", m.nq + m.nv)
        n_u = len(m.actuated_rows)
        self._out = self.DeclareDiscreteState(n_u + 3)  # torque, then diagnostics
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "torque",
            n_u,
            lambda c, o: o.SetFromVector(c.get_discrete_state(0).value()[:n_u]),
            {self.discrete_state_ticket(self._out)},
        )
        self.DeclareVectorOutputPort(
            "diagnostics",
            3,
            lambda c, o: o.SetFromVector(c.get_discrete_state(0).value()[n_u:]),
            {self.discrete_state_ticket(self._out)},
        )
        self.qp_failures = 0
        self._consecutive_failures = 0
        self.failed_reason = ""
        self.last_problem = None

    @property
    def model(self) -> RobotModel:
        """The controller's own robot model."""
        return self._model

    def get_state_input_port(self):
        """Plant state input."""
        return self._state

    def get_torque_output_port(self):
        """Actuator torques."""
        return self.GetOutputPort("torque")

    def get_diagnostics_output_port(self):
        """qp_status, qp_solve_us, tick_us."""
        return self.GetOutputPort("diagnostics")

    def compute(self, x: np.ndarray):
        """One control tick from the state: (torque, qp_status, solve_us). Raises QpFailure."""
        m = self._model
        m.set_state(x)
        mass, bias = m.dynamics()
        jc = np.vstack([m.corner_jacobian(s) for s in SIDES])
        soles = [m.sole_terms(s) for s in SIDES]
        com, j_com, com_bias, v_com = m.com_terms()
        kp, kd = self._com_gains
        com_acc = kp * (self._com_target - com) - kd * v_com
        q, v = x[: m.nq], x[m.nq :]
        qw, qx, qy, qz = q[:4]
        # small-angle orientation error of the base about world axes (upright, heading 0)
        roll_pitch = 2.0 * np.array([qw * qx + qy * qz, qw * qy - qx * qz]) / max(qw * qw + qz * qz, 1e-9) ** 0.5
        yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        ko, do = self._orientation_gains
        base_acc = -ko * np.array([roll_pitch[0], roll_pitch[1], yaw]) - do * v[:3]
        kq, dq = self._posture_gains
        joint_acc = kq * (self._q_target - q[m.actuated_q]) - dq * v[m.actuated_rows]
        tasks = [
            Task("com", j_com, com_acc - com_bias, 100.0),
            Task("base_orientation", self._base_a, base_acc, 10.0),
            Task("posture", self._posture_a, joint_acc, 0.1),
        ]
        problem = build_wbc_qp(
            mass,
            bias,
            m.actuated_rows,
            jc,
            np.vstack([s[0] for s in soles]),
            np.concatenate([s[1] for s in soles]),
            np.concatenate([s[2] for s in soles]),
            tasks,
            self._config.mu,
            self._f_min,
            m.tau_limit,
        )
        self.last_problem = problem
        t0 = time.perf_counter()
        solution = solve_wbc_qp(problem, self._config.solver)
        return solution.tau, (time.perf_counter() - t0) * 1e6

    def _update(self, context, discrete_state):
        t_start = time.perf_counter()
        x = self._state.Eval(context)
        n_u = len(self._model.actuated_rows)
        previous = context.get_discrete_state(0).value()[:n_u]
        try:
            tau, solve_us = self.compute(x)
            status = 0
            self._consecutive_failures = 0
        except QpFailure as err:
            tau, solve_us, status = previous, float("nan"), 1
            self.qp_failures += 1
            self._consecutive_failures += 1
            if self._consecutive_failures > self._config.max_failed_ticks and not self.failed_reason:
                self.failed_reason = (
                    f"{self._consecutive_failures} consecutive QP failures at t = {context.get_time():.3f} s: {err}"
                )
        tick_us = (time.perf_counter() - t_start) * 1e6
        discrete_state.get_mutable_vector(0).SetFromVector(np.concatenate([tau, [status, solve_us, tick_us]]))
