"""The whole-body QP controller as a LeafSystem: it tracks the planner's references at the control rate.

Ports: inputs ``state`` (plant state) and ``references`` (:mod:`drake_lipm.references`); outputs
``torque`` (actuator order) and ``diagnostics`` (qp_status 0 solved / 1 failed, qp_solve_us,
tick_us, then the QP's desired corner forces, 3 per corner of the left then the right sole, world
frame, zero on a foot that is not a support). It owns its plant model and context
(:class:`~controllers.model.RobotModel`) and never reads the simulator's.

Tasks (weights and gains are ``controller.*`` keys):
  * CoM: c_dd = the LIPM reference + PD on CoM position and velocity; z held at the plan's height;
  * ZMP: the CoP of the corner forces near the planned multibody ZMP, shifted by the CoM feedback
    (the PD term changes the ZMP the LIPM implies by -feedback / w^2);
  * angular momentum about the CoM: its rate (the moment of the corner forces) = the planned rate
    + ``momentum_kd`` (planned - measured);
  * pelvis orientation: roll and pitch 0, yaw following the walking direction;
  * swing sole: position and yaw along the planned trajectory, sole kept flat;
  * posture regularization toward the nominal joint positions; force regularization.
A support foot is held by the 6-row no-slip equality of :func:`controllers.wbc_qp.build_wbc_qp`.

A failed solve holds the previous torque for at most ``max_failed_ticks`` consecutive ticks; past
that ``failed_reason`` is set and the runner ends the run ``failed``. Every failure is counted in
``qp_failures``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.framework import LeafSystem

from controllers.model import RobotModel
from controllers.wbc_qp import QpFailure, Task, build_wbc_qp, solve_wbc_qp
from drake_lipm import references as refs
from drake_lipm.config import ControllerConfig
from drake_lipm.robot import RobotDescription

SIDES = ("left", "right")
GRAVITY = 9.81
N_DIAG = 3
LANDING_S = 0.03
LANDING_MU_FRACTION = 0.2


def _rotation_error(r_desired: np.ndarray, r: np.ndarray) -> np.ndarray:
    """World-frame rotation vector (small-angle) that turns ``r`` toward ``r_desired``."""
    e = r_desired @ r.T
    return 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class WholeBodyController(LeafSystem):
    """Whole-body QP tracking of the planner's references (see the module text)."""

    def __init__(self, robot: RobotDescription, config: ControllerConfig):
        super().__init__()
        self._model = RobotModel(robot)
        self._config = config
        m = self._model
        self._n_corner = robot.contact_points_m.shape[0]
        self._q_target = m.q_nominal[m.actuated_q]
        self._posture_a = np.zeros((len(m.actuated_rows), m.nv))
        self._posture_a[np.arange(len(m.actuated_rows)), m.actuated_rows] = 1.0
        self._base_a = np.eye(m.nv)[:3]
        self._base_body = m.plant.GetBodyByName(robot.base_body, m.model)
        self._state = self.DeclareVectorInputPort("state", m.nq + m.nv)
        self._refs = self.DeclareVectorInputPort("references", refs.SIZE)
        n_u = len(m.actuated_rows)
        self._n_u = n_u
        self._n_diag = N_DIAG + 3 * self._n_corner * 2
        self._out = self.DeclareDiscreteState(n_u + self._n_diag)  # torque, then diagnostics
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "torque",
            n_u,
            lambda c, o: o.SetFromVector(c.get_discrete_state(0).value()[:n_u]),
            {self.discrete_state_ticket(self._out)},
        )
        self.DeclareVectorOutputPort(
            "diagnostics",
            self._n_diag,
            lambda c, o: o.SetFromVector(c.get_discrete_state(0).value()[n_u:]),
            {self.discrete_state_ticket(self._out)},
        )
        self.qp_failures = 0
        self._consecutive_failures = 0
        self.failed_reason = ""
        self.last_problem = None
        self.last_solution = None
        self._touchdown_s = {}
        self._stance_before = set(SIDES)

    @property
    def model(self) -> RobotModel:
        """The controller's own robot model."""
        return self._model

    def get_state_input_port(self):
        """Plant state input."""
        return self._state

    def get_references_input_port(self):
        """Planner references input."""
        return self._refs

    def get_torque_output_port(self):
        """Actuator torques."""
        return self.GetOutputPort("torque")

    def get_diagnostics_output_port(self):
        """qp_status, qp_solve_us, tick_us, desired corner forces."""
        return self.GetOutputPort("diagnostics")

    def _landing_mu(self, side: str, t_s: float, mu: float) -> float:
        """The friction the QP may use on a support foot: ramped up over LANDING_S after its touchdown."""
        t_down = self._touchdown_s.get(side)
        if t_down is None or LANDING_S <= 0.0:
            return mu
        return mu * min(1.0, LANDING_MU_FRACTION + (1.0 - LANDING_MU_FRACTION) * (t_s - t_down) / LANDING_S)

    def compute(self, x: np.ndarray, r: np.ndarray, t_s: float = 0.0):
        """One control tick from state and references: (torque, solve_us, forces (2 n_c, 3)). Raises QpFailure."""
        m, cfg, s = self._model, self._config, refs.SLICES
        m.set_state(x)
        mass_matrix, bias = m.dynamics()
        nv = m.nv
        stance = [side for side in SIDES if r[s[f"{side}_stance"]][0] > 0.5] or list(SIDES)
        for side in SIDES:
            if side in stance and side not in self._stance_before:
                self._touchdown_s[side] = t_s
        self._stance_before = set(stance)
        soles = {side: m.sole_terms(side) for side in SIDES}
        poses = {side: m.soles[side].CalcPoseInWorld(m.context) for side in SIDES}
        jc = np.vstack([m.corner_jacobian(side) for side in stance])
        n_f = jc.shape[0]
        n = nv + n_f
        com, j_com, com_bias, v_com = m.com_terms()
        mg = m.mass_kg * GRAVITY
        # CoM: LIPM acceleration + PD; height held
        c_ref, cd_ref, cdd_ref = r[s["com"]], r[s["com_vel"]], r[s["com_acc"]]
        feedback = cfg.com_kp * (c_ref - com) + cfg.com_kd * (cd_ref - v_com)
        com_acc = cdd_ref + feedback
        tasks = [Task("com", j_com, com_acc - com_bias, cfg.weight_com)]
        # ZMP of the corner forces, and the moment of the forces about the CoM (angular-momentum rate)
        zc = max(c_ref[2], 1e-3)
        zmp_des = r[s["zmp"]] - feedback[:2] * zc / GRAVITY
        corners = np.vstack(
            [
                (poses[side].rotation().matrix() @ m.robot.contact_points_m.T).T + poses[side].translation()
                for side in stance
            ]
        )
        a_zmp = np.zeros((2, n))
        a_zmp[0, nv + 2 :: 3] = (corners[:, 0] - zmp_des[0]) / mg
        a_zmp[1, nv + 2 :: 3] = (corners[:, 1] - zmp_des[1]) / mg
        if cfg.weight_zmp > 0.0:
            tasks.append(Task("zmp", a_zmp, np.zeros(2), cfg.weight_zmp))
        if cfg.weight_momentum > 0.0:
            h = m.plant.CalcSpatialMomentumInWorldAboutPoint(m.context, [m.model], com).rotational()
            l_dot = r[s["momentum_rate"]] + cfg.momentum_kd * (r[s["momentum"]] - h)
            a_l = np.zeros((3, n))
            arm = corners - com
            for i in range(arm.shape[0]):
                ax, ay, az = arm[i]
                a_l[:, nv + 3 * i : nv + 3 * i + 3] = np.array([[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]]) / mg
            tasks.append(Task("momentum", a_l, l_dot / mg, cfg.weight_momentum))
        # pelvis orientation
        yaw, yaw_rate, yaw_acc = r[s["base_yaw"]]
        base_r = self._base_body.EvalPoseInWorld(m.context).rotation().matrix()
        v = x[m.nq :]
        err = _rotation_error(_yaw_rotation(yaw), base_r)
        base_acc = cfg.base_kp * err + cfg.base_kd * (np.array([0.0, 0.0, yaw_rate]) - v[:3]) + [0.0, 0.0, yaw_acc]
        tasks.append(Task("base_orientation", self._base_a, base_acc, cfg.weight_base))
        # swing soles
        for side in SIDES:
            if side in stance:
                continue
            jac, jdot_v, jv = soles[side]
            pose = poses[side]
            yaw_ref = r[s[f"{side}_yaw"]]
            rot_err = _rotation_error(_yaw_rotation(yaw_ref[0]), pose.rotation().matrix())
            w_ref = np.array([0.0, 0.0, yaw_ref[1]])
            ang = cfg.swing_kp * rot_err + cfg.swing_kd * (w_ref - jv[:3]) + [0.0, 0.0, yaw_ref[2]]
            lin = (
                r[s[f"{side}_acc"]]
                + cfg.swing_kp * (r[s[f"{side}_pos"]] - pose.translation())
                + cfg.swing_kd * (r[s[f"{side}_vel"]] - jv[3:])
            )
            tasks.append(Task(f"swing_{side}", jac, np.concatenate([ang, lin]) - jdot_v, cfg.weight_swing))
        # posture
        joint_acc = cfg.posture_kp * (self._q_target - x[m.actuated_q]) - cfg.posture_kd * v[m.actuated_rows]
        tasks.append(Task("posture", self._posture_a, joint_acc, cfg.weight_posture))
        mu = np.concatenate([np.full(self._n_corner, self._landing_mu(side, t_s, cfg.mu)) for side in stance])
        problem = build_wbc_qp(
            mass_matrix,
            bias,
            m.actuated_rows,
            jc,
            np.vstack([soles[side][0] for side in stance]),
            np.concatenate([soles[side][1] for side in stance]),
            np.concatenate([soles[side][2] for side in stance]),
            tasks,
            mu,
            cfg.f_min_N,
            m.tau_limit,
            contact_gain=cfg.contact_gain,
            force_weight=cfg.weight_force,
        )
        self.last_problem = problem
        t0 = time.perf_counter()
        solution = solve_wbc_qp(problem, cfg.solver)
        solve_us = (time.perf_counter() - t0) * 1e6
        self.last_solution = solution
        forces = np.zeros((2 * self._n_corner, 3))
        for i, side in enumerate(stance):
            j = SIDES.index(side)
            forces[j * self._n_corner : (j + 1) * self._n_corner] = solution.forces[
                i * self._n_corner : (i + 1) * self._n_corner
            ]
        return solution.tau, solve_us, forces

    def _update(self, context, discrete_state):
        t_start = time.perf_counter()
        x = self._state.Eval(context)
        r = self._refs.Eval(context)
        n_u = self._n_u
        previous = context.get_discrete_state(0).value()
        try:
            tau, solve_us, forces = self.compute(x, r, context.get_time())
            status = 0
            self._consecutive_failures = 0
        except QpFailure as err:
            tau, solve_us, status = previous[:n_u], float("nan"), 1
            forces = previous[n_u + N_DIAG :]
            self.qp_failures += 1
            self._consecutive_failures += 1
            if self._consecutive_failures > self._config.max_failed_ticks and not self.failed_reason:
                self.failed_reason = (
                    f"{self._consecutive_failures} consecutive QP failures at t = {context.get_time():.3f} s: {err}"
                )
        tick_us = (time.perf_counter() - t_start) * 1e6
        out = np.concatenate([tau, [status, solve_us, tick_us], np.ravel(forces)])
        discrete_state.get_mutable_vector(0).SetFromVector(out)
