"""The whole-body QP controller as a LeafSystem: it tracks the planner's references at the control rate.

Ports: inputs ``state`` (plant state) and ``references`` (:mod:`drake_lipm.planners.references`); outputs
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
  * pelvis orientation: roll and pitch 0 (``weight_base_tilt``), yaw following the walking direction
    (``weight_base``);
  * swing sole: position and yaw along the planned trajectory, sole kept flat;
  * posture regularization toward the nominal joint positions; force regularization.
A support foot is held by the 6-row no-slip equality of :mod:`controllers.wbc_qp`.

Point feet (sidecar ``feet.type: point``): one 3-D force per stance foot in its friction pyramid, a 3-row no-slip
equality on the contact point (a pivot), no ZMP or momentum rows (a point has no CoP to place, and no ankle
torque moves it) and no torso-yaw task (a point cannot resist a moment about the vertical); the swing foot is a
point (position rows only). The robot is then underactuated: :meth:`WholeBodyController.report` gives the degree
(``underactuated_dofs``), and the QP, whose tasks are all weighted costs, still has a solution.

In the posture mode of the references (``task_mode`` 1, Razavi's invariant gait) the CoM, ZMP and momentum rows
are off; each knee tracks its reference (``weight_knee``, ``knee_kp``, ``knee_kd``) and the swing foot is tracked
horizontally only (its height follows from its knee). The QP of each
set of support feet is allocated once (:class:`controllers.wbc_qp.WbcQpBuffers`); a tick writes
only the changing blocks.

A failed solve holds the previous torque for at most ``max_failed_ticks`` consecutive ticks; past
that ``failed_reason`` is set and the runner ends the run ``failed``. Every failure is counted in
``qp_failures``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.framework import LeafSystem

from controllers.input_recorder import InputRecorder
from controllers.model import RobotModel
from controllers.qp_solvers import make_solver
from controllers.wbc_configuration import ROW_COM, ROW_SWING, SupportConfiguration, yaw_orientation_error
from controllers.wbc_qp import NO_BOUND, QpFailure, index_slice, solution_from_x
from drake_lipm.busy import BusyTime
from drake_lipm.config import ControllerConfig
from drake_lipm.errors import ConfigError
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.planners import references as refs
from drake_lipm.planners.references import INDEX as R
from drake_lipm.robot.description import RobotDescription, knee_of_each_leg

SIDES = ("left", "right")
N_DIAG = 3
MU_FLOOR_FRACTION = 0.2
FULL_LOAD_SHARE = 0.3
LOAD_CAP_FACTOR = 1.5
JOINT_LIMIT_S = 0.05
JOINT_LIMIT_ACC = 100.0  # rad/s^2: a joint already past its limit is pulled back at most this hard
FOOT_REFERENCES = (
    "yaw",
    "yaw_rate",
    "yaw_acc",
    "pos_x",
    "pos_y",
    "pos_z",
    "vel_x",
    "vel_y",
    "vel_z",
    "acc_x",
    "acc_y",
    "acc_z",
)


class WholeBodyController(LeafSystem):
    """Whole-body QP tracking of the planner's references (see the module text)."""

    def __init__(self, robot: RobotDescription, config: ControllerConfig):
        super().__init__()
        self._model = RobotModel(robot)
        self._config = config
        m = self._model
        self._n_corner = robot.contact_points_m.shape[0]
        self._points = robot.contact_points_m.T.copy()
        self._q_target = m.q_nominal[m.actuated_q]
        # a joint without a limit gets a far one (1000 rad or m), so the rows stay finite
        self._q_lower = np.maximum(m.plant.GetPositionLowerLimits()[m.actuated_q], -1e3)
        self._q_upper = np.minimum(m.plant.GetPositionUpperLimits()[m.actuated_q], 1e3)
        self._keep_knees_bent(robot)
        self._state = self.DeclareVectorInputPort("state", m.nq + m.nv)
        self._refs = self.DeclareVectorInputPort("references", refs.SIZE)
        n_u = len(m.actuated_rows)
        self._n_u = n_u
        self._n_diag = N_DIAG + 3 * self._n_corner * 2
        # two state groups exposed as state output ports: no Python callback when the plant reads the torque
        self._torque_state = self.DeclareDiscreteState(n_u)
        self._diag_state = self.DeclareDiscreteState(self._n_diag)
        self.busy = BusyTime()
        """Wall time spent in the control update (the loop's breakdown)."""
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self.busy.timed(self._update))
        self.DeclareStateOutputPort("torque", self._torque_state)
        self.DeclareStateOutputPort("diagnostics", self._diag_state)
        self._solver = make_solver(config.solver)
        tasks = ("com", "zmp", "momentum", "base", "base_tilt", "swing", "posture")
        self._sqrt_w = {name: math.sqrt(getattr(config, f"weight_{name}")) for name in tasks}
        self._i_stance = (R.left_stance, R.right_stance)
        # each side's references: yaw, yaw rate, yaw acceleration, then position, velocity, acceleration (x, y, z)
        self._foot_index = {side: tuple(getattr(R, f"{side}_{name}") for name in FOOT_REFERENCES) for side in SIDES}
        self._knee_index = {side: getattr(R, f"{side}_knee") for side in SIDES}
        no_cop = 0.0 if m.point_feet else 1.0  # a point foot has no CoP and no moment to place
        self._k_zmp = no_cop * self._sqrt_w["zmp"] / (m.mass_kg * GRAVITY_MPS2)
        self._k_momentum = no_cop * self._sqrt_w["momentum"] / (m.mass_kg * GRAVITY_MPS2)
        self._swing_weights = np.full(6, self._sqrt_w["swing"])
        if m.point_feet:
            self._swing_weights[:3] = 0.0  # a point has no orientation
        self._swing_weights_posture = self._swing_weights.copy()
        self._swing_weights_posture[5] = 0.0  # in a posture gait the knee sets the swing foot's height
        self._knee = self._knee_rows(robot)
        self._sqrt_w_knee = math.sqrt(config.weight_knee)
        self._configurations = {
            stance: SupportConfiguration(stance, m, config, self._n_corner, self._k_zmp, self._k_momentum)
            for stance in (("left",), ("right",), ("left", "right"))
        }
        self._posture_kp = self._sqrt_w["posture"] * config.posture_kp
        self._posture_kd = self._sqrt_w["posture"] * config.posture_kd
        self._q_act, self._v_act = index_slice(m.actuated_q), index_slice(m.actuated_rows)
        self.qp_failures = 0
        self._consecutive_failures = 0
        self.failed_reason = ""
        self.last_problem = None
        self.last_solution = None
        self.input_log = None
        """None, or an :class:`InputRecorder` of every tick's (state, references, t_s) (:meth:`record_inputs`)."""

    def _keep_knees_bent(self, robot: RobotDescription) -> None:
        """Raise the knees' lower limits to ``knee_min_rad`` (a straight leg is singular; ControllerConfig)."""
        m, bend = self._model, self._config.knee_min_rad
        plant = m.plant
        for name in robot.knee_joints:
            joint = plant.GetJointByName(name, m.model)
            (i,) = np.nonzero(m.actuated_q == joint.position_start())[0]
            nominal = robot.nominal_posture[name]
            if bend >= nominal:
                raise ConfigError(
                    f"invalid value {bend!r} for controller.knee_min_rad: must be below {robot.name}'s nominal knee "
                    f"angle ({nominal:.3f} rad)",
                    key="controller.knee_min_rad",
                )
            self._q_lower[i] = max(self._q_lower[i], bend)

    def _knee_rows(self, robot: RobotDescription) -> dict:
        """Side -> index among the actuated joints of that leg's knee (sidecar ``knee_joints``), where a leg has one."""
        m = self._model
        return {
            side: int(np.nonzero(m.actuated_rows == joint.velocity_start())[0][0])
            for side, joint in knee_of_each_leg(m.plant, m.model, robot).items()
        }

    @property
    def underactuated_dofs(self) -> int:
        """Degrees of freedom in single support that no actuator drives: nv - actuators - the stance's no-slip rows."""
        m = self._model
        return max(0, m.nv - len(m.actuated_rows) - m.stance_rows)

    def record_inputs(self) -> InputRecorder:
        """From now on record every tick's inputs in :attr:`input_log` (the benchmark replays them)."""
        self.input_log = InputRecorder(self._state.size(), self._refs.size())
        return self.input_log

    @property
    def joint_limit_relaxations(self) -> int:
        """Ticks solved without the joint-limit rows because with them the QP was infeasible."""
        return self._solver.joint_limit_relaxations

    def report(self) -> dict:
        """What the controller adds to ``summary.json``."""
        return {"joint_limit_relaxations": self.joint_limit_relaxations, "underactuated_dofs": self.underactuated_dofs}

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

    @staticmethod
    def load_share_mu(mu: float, share: float) -> float:
        """The friction the QP may use on a support foot carrying ``share`` of the planned load.

        A foot about to lift off or just landed carries little weight; letting the QP use the
        whole cone there puts its tangential force at the edge of sliding while its normal force
        changes fastest. So the pyramid is scaled from MU_FLOOR_FRACTION of ``mu`` at no load
        up to the full ``mu`` at FULL_LOAD_SHARE of the load.
        """
        return mu * min(1.0, MU_FLOOR_FRACTION + (1.0 - MU_FLOOR_FRACTION) * max(0.0, share) / FULL_LOAD_SHARE)

    def _load_caps(self, share_left: float, weight_N: float) -> tuple:
        """Caps on the feet's normal forces: the lighter foot may carry at most LOAD_CAP_FACTOR x its planned share."""
        floor = 4.0 * self._config.f_min_N * self._n_corner / 4.0 + 1.0
        light = max(floor, LOAD_CAP_FACTOR * min(share_left, 1.0 - share_left) * weight_N)
        return (light, NO_BOUND) if share_left < 0.5 else (NO_BOUND, light)

    def compute(self, x: np.ndarray, r: np.ndarray, t_s: float = 0.0):
        """One control tick from state and references: (torque, solve_us, forces (2 n_c, 3)). Raises QpFailure.

        The returned forces array is the configuration's buffer, rewritten by the next tick.
        """
        m, cfg, w = self._model, self._config, self._sqrt_w
        m.set_state(x)
        mass_matrix, bias, cv = m.dynamics()
        nv, nc = m.nv, self._n_corner
        rl = r.tolist()
        left, right = rl[self._i_stance[0]] > 0.5, rl[self._i_stance[1]] > 0.5
        stance = ("left",) if left and not right else ("right",) if right and not left else SIDES
        conf = self._configurations[stance]
        buf = conf.buffers
        ta, tb = buf.task_a, buf.task_b
        v = x[m.nq :]
        corners = conf.corners_h
        k = m.stance_rows
        for i, side in enumerate(stance):
            corners[:3, i * nc : (i + 1) * nc] = m.corner_positions(side)
            conf.contact_jacobian[3 * i * nc : 3 * (i + 1) * nc] = m.corner_jacobian(side)
            conf.stance_jacobian[k * i : k * i + k], conf.stance_bias[k * i : k * i + k] = m.stance_jacobian(side)
        np.matmul(conf.stance_jacobian, v, out=conf.stance_velocity)
        com, (bx, by, bz), (vx, vy, vz), (lx, ly, lz) = m.com_terms(mass_matrix, cv)
        # CoM: LIPM acceleration + PD; height held (J_com = M[3:6] / m)
        cx, cy, cz = com.tolist()
        kp, kd = cfg.com_kp, cfg.com_kd
        fx = kp * (rl[R.com_x] - cx) + kd * (rl[R.com_vel_x] - vx)
        fy = kp * (rl[R.com_y] - cy) + kd * (rl[R.com_vel_y] - vy)
        fz = kp * (rl[R.com_z] - cz) + kd * (rl[R.com_vel_z] - vz)
        posture_gait = rl[R.task_mode] > 0.5
        wc = 0.0 if posture_gait else w["com"]
        np.multiply(mass_matrix[3:6], wc / m.mass_kg, out=ta[ROW_COM : ROW_COM + 3, :nv])
        # ZMP of the corner forces: sum_i f_zi (p_i - zmp) = 0, scaled by 1 / (m g); the CoM feedback
        # shifts the ZMP the LIPM implies by -feedback z / g. Angular-momentum rate about the CoM =
        # moment of the corner forces. Both rows' force entries are one block (SupportConfiguration.force_map).
        h_over_g = max(rl[R.com_z], 1e-3) / GRAVITY_MPS2
        zx, zy = rl[R.zmp_x] - fx * h_over_g, rl[R.zmp_y] - fy * h_over_g
        kz, km = self._k_zmp, self._k_momentum
        if posture_gait:  # no ZMP and momentum rows
            conf.task_a_flat[conf.force_index] = 0.0
            kz = km = 0.0
        else:
            conf.force_map[:, 3] = (-kz * zx, -kz * zy, km * cz, -km * cy, -km * cz, km * cx, km * cy, -km * cx)
            np.matmul(conf.force_map, corners, out=conf.force_block)
            conf.task_a_flat[conf.force_index] = conf.force_block.reshape(-1)
        kl = cfg.momentum_kd
        # pelvis orientation (its angular Jacobian is [I 0] with zero bias)
        # (roll 0, pitch theta about the heading's lateral axis a = (-sin yaw, cos yaw, 0): the error is the
        # yaw-only one plus theta a, the target rate and acceleration theta_d a and theta_dd a)
        yaw = rl[R.base_yaw]
        ex, ey, ez = yaw_orientation_error(yaw, m.base_rotation())
        wx, wy, wz = x[m.nq : m.nq + 3].tolist()
        kpb, kdb, wb, wt = cfg.base_kp, cfg.base_kd, w["base"], w["base_tilt"]
        ax, ay = -math.sin(yaw), math.cos(yaw)
        pitch = kpb * rl[R.base_pitch] + kdb * rl[R.base_pitch_rate] + rl[R.base_pitch_acc]
        tb[:ROW_SWING] = (
            wc * (rl[R.com_acc_x] + fx - bx),
            wc * (rl[R.com_acc_y] + fy - by),
            wc * (rl[R.com_acc_z] + fz - bz),
            0.0,
            0.0,
            km * (rl[R.momentum_rate_x] + kl * (rl[R.momentum_x] - lx)),
            km * (rl[R.momentum_rate_y] + kl * (rl[R.momentum_y] - ly)),
            km * (rl[R.momentum_rate_z] + kl * (rl[R.momentum_z] - lz)),
            wt * (kpb * ex - kdb * wx + pitch * ax),
            wt * (kpb * ey - kdb * wy + pitch * ay),
            wb * (kpb * ez + kdb * (rl[R.base_yaw_rate] - wz) + rl[R.base_yaw_acc]),
        )
        self._swing_rows(conf, v, rl, ta, tb, self._swing_weights_posture if posture_gait else self._swing_weights)
        mu = self._posture_and_bounds(conf, stance, x, v, rl, ta, tb, buf, posture_gait)
        return self._solve(conf, mu, mass_matrix, bias)

    def _solve(self, conf, mu: tuple, mass_matrix: np.ndarray, bias: np.ndarray):
        """Assemble the configuration's QP and solve it: (torque, solve_us, forces). Raises QpFailure."""
        buf, nc = conf.buffers, self._n_corner
        if mu != conf.mu:
            buf.set_foot_mu(mu)
            conf.mu = mu
        problem = buf.assemble(
            mass_matrix,
            bias,
            conf.contact_jacobian,
            conf.stance_jacobian,
            conf.stance_bias,
            conf.stance_velocity,
            self._config.contact_gain,
        )
        self.last_problem = problem
        t0 = time.perf_counter()
        x_qp = self._solver.solve(problem)
        solve_us = (time.perf_counter() - t0) * 1e6
        solution = solution_from_x(problem, x_qp)
        self.last_solution = solution
        forces = conf.forces  # zero rows on a foot that is not a support
        for j, i in conf.stance_slots:
            forces[j * nc : (j + 1) * nc] = solution.forces[i * nc : (i + 1) * nc]
        return solution.tau, solve_us, forces

    def _swing_rows(self, conf, v, rl: list, ta: np.ndarray, tb: np.ndarray, weights: np.ndarray) -> None:
        """Each swing sole's rows (weighted by ``weights``): position and yaw along the plan, kept flat."""
        m, cfg, nv = self._model, self._config, self._model.nv
        kp, kd = cfg.swing_kp, cfg.swing_kd
        w0, w1, w2, w3, w4, w5 = weights.tolist()
        for n_swing, side in enumerate(conf.swing):
            jac, jdot_v = m.sole_jacobian(side)
            jl = (jac @ v).tolist()
            pose = m.sole_pose(side).tolist()
            i_yaw, i_yaw_rate, i_yaw_acc, i_px, i_py, i_pz, i_vx, i_vy, i_vz, i_ax, i_ay, i_az = self._foot_index[side]
            ex, ey, ez = yaw_orientation_error(rl[i_yaw], pose)
            px, py, pz = pose[0][3], pose[1][3], pose[2][3]
            bl = jdot_v.tolist()
            row = ROW_SWING + 6 * n_swing
            np.multiply(jac, weights[:, None], out=ta[row : row + 6, :nv])
            tb[row : row + 6] = (
                w0 * (kp * ex - kd * jl[0] - bl[0]),
                w1 * (kp * ey - kd * jl[1] - bl[1]),
                w2 * (kp * ez + kd * (rl[i_yaw_rate] - jl[2]) + rl[i_yaw_acc] - bl[2]),
                w3 * (rl[i_ax] + kp * (rl[i_px] - px) + kd * (rl[i_vx] - jl[3]) - bl[3]),
                w4 * (rl[i_ay] + kp * (rl[i_py] - py) + kd * (rl[i_vy] - jl[4]) - bl[4]),
                w5 * (rl[i_az] + kp * (rl[i_pz] - pz) + kd * (rl[i_vz] - jl[5]) - bl[5]),
            )

    def _posture_and_bounds(self, conf, stance: tuple, x, v, rl: list, ta, tb, buf, posture_gait: bool) -> tuple:
        """The posture (and a posture gait's knee) rows, the load caps and joint bounds; returns the feet's friction."""
        m, cfg = self._model, self._config
        # posture: w (kp (q_target - q) - kd q_dot) on the actuated joints
        q_act, v_act = x[self._q_act], v[self._v_act]
        posture = tb[conf.posture_row :]
        np.subtract(self._q_target, q_act, out=posture)
        posture *= self._posture_kp
        posture -= self._posture_kd * v_act
        w_knee = self._sqrt_w_knee if posture_gait else self._sqrt_w["posture"]
        for side, i in self._knee.items():
            ta[conf.posture_row + i, m.actuated_rows[i]] = w_knee
            if posture_gait:
                k = self._knee_index[side]
                angle, rate, acc = rl[k], rl[k + 1], rl[k + 2]
                tb[conf.posture_row + i] = w_knee * (
                    acc + cfg.knee_kp * (angle - float(q_act[i])) + cfg.knee_kd * (rate - float(v_act[i]))
                )
        if len(stance) == 2:  # each foot's planned share of the load (references: left_load_share)
            share = min(1.0, max(0.0, rl[R.left_load_share]))
            mu = (self.load_share_mu(cfg.mu, share), self.load_share_mu(cfg.mu, 1.0 - share))
            buf.set_load_caps(self._load_caps(share, m.mass_kg * GRAVITY_MPS2))
        else:
            mu = (cfg.mu,)
        # joint position limits: accelerations that stop each joint at its limit within JOINT_LIMIT_S
        ahead = q_act + JOINT_LIMIT_S * v_act  # where the joint gets at its speed
        buf.set_joint_acceleration_bounds(ahead, self._q_lower, self._q_upper, JOINT_LIMIT_S, JOINT_LIMIT_ACC)
        return mu

    def _update(self, context, discrete_state):
        t_start = time.perf_counter()
        x = self._state.Eval(context)
        r = self._refs.Eval(context)
        if self.input_log is not None:
            self.input_log.append(x, r, context.get_time())
        try:
            tau, solve_us, forces = self.compute(x, r, context.get_time())
            status = 0
            self._consecutive_failures = 0
        except QpFailure as err:
            tau = context.get_discrete_state(self._torque_state).value()
            forces = context.get_discrete_state(self._diag_state).value()[N_DIAG:]
            solve_us, status = float("nan"), 1
            self.qp_failures += 1
            self._consecutive_failures += 1
            if self._consecutive_failures > self._config.max_failed_ticks and not self.failed_reason:
                self.failed_reason = (
                    f"{self._consecutive_failures} consecutive QP failures at t = {context.get_time():.3f} s: {err}"
                )
        discrete_state.get_mutable_vector(self._torque_state).SetFromVector(tau)
        diag = discrete_state.get_mutable_vector(self._diag_state)
        tick_us = (time.perf_counter() - t_start) * 1e6
        diag.SetFromVector(np.concatenate([(status, solve_us, tick_us), np.ravel(forces)]))
