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
set of support feet is allocated once (:class:`controllers.wbc_qp.WbcQpBuffers`); a tick asks the model for M,
C v and each foot's pose, Jacobian and bias, and one compiled call (:func:`controllers.wbc_tick.control_tick`)
writes the changing blocks.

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
from controllers.wbc_configuration import SupportConfiguration
from controllers.wbc_qp import QpFailure, solution_from_x
from controllers.wbc_tick import TICK_REFERENCES, ControllerArrays, control_tick, parameters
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
        w = {name: math.sqrt(getattr(config, f"weight_{name}")) for name in tasks}
        self._i_stance = (R.left_stance, R.right_stance)
        no_cop = 0.0 if m.point_feet else 1.0  # a point foot has no CoP and no moment to place
        # one row per task_mode: the centroidal gait's, the posture gait's, the posture gait's with the height
        swing_weights = np.full((3, 6), w["swing"])
        if m.point_feet:
            swing_weights[:, :3] = 0.0  # a point has no orientation
        swing_weights[1, 5] = 0.0  # in a posture gait the knee sets the swing foot's height
        self._knee = self._knee_rows(robot)
        self._configurations = {
            stance: SupportConfiguration(stance, m, config, self._n_corner)
            for stance in (("left",), ("right",), ("left", "right"))
        }
        params = parameters(
            mass_kg=m.mass_kg,
            gravity_z=m.gravity_z,
            gravity_mps2=GRAVITY_MPS2,
            w_com=w["com"],
            com_kp=config.com_kp,
            com_kd=config.com_kd,
            k_zmp=no_cop * w["zmp"] / (m.mass_kg * GRAVITY_MPS2),
            k_momentum=no_cop * w["momentum"] / (m.mass_kg * GRAVITY_MPS2),
            momentum_kd=config.momentum_kd,
            base_kp=config.base_kp,
            base_kd=config.base_kd,
            w_base=w["base"],
            w_base_tilt=w["base_tilt"],
            swing_kp=config.swing_kp,
            swing_kd=config.swing_kd,
            posture_kp=w["posture"] * config.posture_kp,
            posture_kd=w["posture"] * config.posture_kd,
            w_posture=w["posture"],
            w_knee=math.sqrt(config.weight_knee),
            knee_kp=config.knee_kp,
            knee_kd=config.knee_kd,
            mu=config.mu,
            load_cap_floor_N=config.f_min_N * self._n_corner + 1.0,
            load_cap_factor=LOAD_CAP_FACTOR,
            mu_floor_fraction=MU_FLOOR_FRACTION,
            full_load_share=FULL_LOAD_SHARE,
            contact_gain=config.contact_gain,
            foot_radius_m=robot.foot_radius_m,
            joint_limit_s=JOINT_LIMIT_S,
            joint_limit_acc=JOINT_LIMIT_ACC,
        )
        self._arrays = tuple(
            ControllerArrays(
                np.array([getattr(R, name) for name in TICK_REFERENCES], dtype=np.int64),
                params,
                self._points,
                self._q_target,
                self._q_lower,
                self._q_upper,
                m.actuated_q.astype(np.int64),
                np.array([self._knee.get(side, -1) for side in SIDES], dtype=np.int64),
                swing_weights,
            )
        )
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
        return {
            "joint_limit_relaxations": self.joint_limit_relaxations,
            "underactuated_dofs": self.underactuated_dofs,
            "qp_equality_solves": getattr(self._solver, "equality_solves", None),
        }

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

    def compute(self, x: np.ndarray, r: np.ndarray, t_s: float = 0.0):
        """One control tick from state and references: (torque, solve_us, forces (2 n_c, 3)). Raises QpFailure.

        Nine model quantities (M, C v, each foot's pose, Jacobian and bias) from one call of the compiled kinematic
        tree (:meth:`controllers.model.RobotModel.tick_queries`), then one compiled call writes the
        configuration's QP (:func:`controllers.wbc_tick.control_tick`), the solver solves it, and the torques are
        recovered. The returned forces array is the configuration's buffer, rewritten by the next tick.
        """
        m = self._model
        m.set_state(x)
        mass_matrix, cv, pose_l, jac_l, acc_l, pose_r, jac_r, acc_r = m.tick_queries()
        left, right = r[self._i_stance[0]] > 0.5, r[self._i_stance[1]] > 0.5
        stance = ("left",) if left and not right else ("right",) if right and not left else SIDES
        conf = self._configurations[stance]
        buf = conf.buffers
        control_tick(
            x, r, mass_matrix, cv, pose_l, jac_l, acc_l, pose_r, jac_r, acc_r, self._arrays, conf.arrays, buf.arrays
        )
        problem = buf.problem
        self.last_problem = problem
        t0 = time.perf_counter()
        x_qp = self._solver.solve(problem)
        solve_us = (time.perf_counter() - t0) * 1e6
        solution = self.last_solution = solution_from_x(problem, x_qp)
        nc = self._n_corner
        forces = conf.forces  # zero rows on a foot that is not a support
        for j, i in conf.stance_slots:
            forces[j * nc : (j + 1) * nc] = solution.forces[i * nc : (i + 1) * nc]
        return solution.tau, solve_us, forces

    def warm_up(self, context) -> None:
        """Run one tick on ``context``'s inputs and forget it, before a timed loop.

        A new process loads the compiled tick from numba's cache on its first call (about 0.5 s, and the LLVM
        runtime's memory); this makes that happen here rather than inside the loop's first tick. The solver's
        counters are left as they were.
        """
        counters = {key: value for key, value in vars(self._solver).items() if isinstance(value, int)}
        try:
            self.compute(self._state.Eval(context), self._refs.Eval(context), context.get_time())
        except QpFailure:
            pass  # the loop's first tick will meet it too, and count it
        vars(self._solver).update(counters)
        self.last_problem = self.last_solution = None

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
