"""The LIPM MPC as the walking-pattern generator (``planner.kind=mpc``), a peer of the placement planner.

:class:`MpcPlanner` shares with the placement planner everything that is not the CoM plan: the walk's
initial plan (:mod:`drake_lipm.planners.walk_plan`: footstep sequence and timing, swing trajectories, the
legs' momentum model) and the timed-walk logic (:mod:`drake_lipm.planners.timed_walk`: touchdown detection
from the sole corners, the lift-off from the measured foot pose, the closing step). Its own parts:

* **CoM and ZMP references** come from the receding-horizon LIPM MPC (:mod:`drake_lipm.lipm.mpc`,
  :mod:`drake_lipm.planners.mpc_walk`), re-solved every sample (0.1 s, aligned with the phase boundaries) and
  at every lift-off and touchdown. It starts from its own plan while the measured divergent component
  of motion (xi = c + c_dot / omega) stays within ``DCM_DEADBAND_PER_SOLE_WIDTH`` sole widths of the planned
  one, and moves its start toward the measured CoM state by the part of the error beyond that band (a push). Restarting
  from the measured state at every solve resets the references by the WBC's few-mm tracking error
  each 0.1 s; measured on the humanoid, that jolted the swing foot into heel strikes after lift-off
  (friction ratio 1.6-2.0 against 0.6 with the deadband). Between solves the references follow the
  plan's first sample exactly (constant jerk). The ZMP reference is the pendulum's ZMP plus the shift of the legs'
  planned angular momentum (the MPC keeps that sum, the multibody ZMP, in the soles).
* **Footholds** of the steps not yet landed are the MPC's decision variables. When the MPC moves one
  by more than ``MOVE_TOLERANCE_M`` the pattern's footsteps are replaced; a swing already under way
  is retargeted smoothly: its horizontal path gets the correction delta * s(v), with s the
  rest-to-rest quintic from now to the end of its horizontal motion, so position, velocity and
  acceleration stay continuous. A swing past ``FREEZE_FRACTION`` keeps its target.
* the eq. 42 correction of the placement planner is off (the MPC places the feet).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from drake_lipm.config import PlanningConfig
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.mpc import LipmMpc, MpcInfeasible
from drake_lipm.lipm.mpc_problem import robot_mpc_settings, step_state
from drake_lipm.lipm.swing import quintic_blend
from drake_lipm.planners import references as refs
from drake_lipm.planners.base import Planner, RunState
from drake_lipm.planners.model_queries import ModelQueries
from drake_lipm.planners.mpc_walk import MpcWalk, WalkTiming
from drake_lipm.planners.pattern import SIDES, moved_footstep
from drake_lipm.planners.placement import command_config
from drake_lipm.planners.timed_walk import PatternReadouts, TimedWalk
from drake_lipm.planners.walk_plan import plan_walk
from drake_lipm.robot.description import RobotDescription
from drake_lipm.robot.point_stand import point_stand_positions

MOVE_TOLERANCE_M = 0.002
"""A foothold the MPC moves by more than this replaces the pattern's, m."""
FREEZE_FRACTION = 0.6
"""A swing past this share of its duration keeps its target."""
DCM_DEADBAND_PER_SOLE_WIDTH = 0.2
"""Measured divergent-component error the MPC's start ignores, per sole width (0.02 m on a 0.1 m sole)."""
MAX_FAILED_SOLVES = 2
"""Consecutive failed MPC solves after which the run fails."""


@dataclasses.dataclass
class MpcRunState(RunState):
    """What changes while the MPC walks (kept in the planner's Context)."""

    timed: TimedWalk
    walk: MpcWalk
    plan: tuple | None = None
    """(t_solve, state (3, 2), jerk (2,)) of the last successful solve."""
    next_solve_s: float = 0.0
    events_seen: int = 0
    solve_us: list = dataclasses.field(default_factory=list)
    """Wall time of every MPC update (assembly + solve), us."""
    solve_times_s: list = dataclasses.field(default_factory=list)
    """The simulated time of each of ``solve_us``'s updates, s."""
    failures: int = 0
    consecutive_failures: int = 0
    dcm_error_m: float = 0.0
    """The measured divergent component of motion's distance from the plan at the last solve."""


class MpcPlanner(PatternReadouts, Planner):
    """The receding-horizon LIPM MPC with footstep adaptation (see the module text).

    Args:
        robot: The robot description.
        config: The run's configuration (``planner.replan_footsteps`` is off: the MPC places the feet).
        initial_positions: The robot's generalized positions at the start (default: the nominal posture).
    """

    kind = "mpc"
    foot_types = ("sole", "point")

    def __init__(self, robot: RobotDescription, config: PlanningConfig, initial_positions: np.ndarray | None = None):
        planner = dataclasses.replace(config.planner, replan_footsteps=False)  # the MPC places the feet
        super().__init__(robot, command_config(dataclasses.replace(config, planner=planner)))
        if initial_positions is None and robot.point_feet:  # on two points only a CoM above them stands
            initial_positions = point_stand_positions(robot)
        self._initial_positions = initial_positions
        self.queries = ModelQueries(robot, initial_positions)
        plan = plan_walk(robot, self.config, self.queries)
        self.gait, self.command = plan.gait, plan.command
        self.trunk_pitch_share, self.momentum_model = plan.trunk_pitch_share, plan.momentum.name
        self.planned_final_yaw_rad = plan.planned_final_yaw_rad
        self.planned_max_com_acc_mps2 = plan.planned_max_com_acc_mps2
        gait, p = self.gait, self.config.planner
        timed = TimedWalk.start(plan.pattern, plan.com_start_z_m, gait.com_height_m, p.initial_stand_s)
        settings = robot_mpc_settings(
            gait.com_height_m, robot.sole_length_m, robot.sole_width_m, robot.nominal_com_height_m, gait.step_width_m
        )
        self.settings = settings
        self._dcm_deadband_m = DCM_DEADBAND_PER_SOLE_WIDTH * robot.sole_width_m
        timing = WalkTiming(gait.single_support_s, gait.double_support_s, p.initial_stand_s, p.final_stand_s)
        walk = MpcWalk(LipmMpc(settings), plan.pattern.footsteps, timing, adapt=True, solver=p.solver)
        walk.adapt_closing_step = False
        if self.command is not None:
            walk.velocity_command = self.command.velocity
        # the schedule's share of the load on the left foot at every sample (NaN in single support)
        fa, fb, frac = walk.scheduled_supports(plan.pattern.t)
        left_is_b = np.array([f.side == "left" for f in walk.nominal])[fb]
        share = np.where(left_is_b, frac, 1.0 - frac)
        self._left_share = np.where(fa != fb, share, np.nan).tolist()
        self._omega2 = GRAVITY_MPS2 / gait.com_height_m
        self.declare_run_state(MpcRunState(timed, walk))
        q = self.queries
        self.declare_ports(
            q.nq + q.nv, timed.table.row(timed.pattern, 0, {}), self.config.controller.period_s, self._update
        )

    # ---------------------------------------------------------------- the run pipeline's read-outs
    @property
    def walk(self) -> MpcWalk:
        """The MPC's receding-horizon walk of the context last simulated."""
        return self.last_run_state.walk

    @property
    def timed_walk(self) -> TimedWalk:
        """The timed walk of the context last simulated (the pattern, its feet at the MPC's footholds)."""
        return self.last_run_state.timed

    @property
    def solve_us(self) -> list:
        """Wall time of every MPC update of the last run, us."""
        return self.last_run_state.solve_us

    @property
    def mpc_failures(self) -> int:
        """MPC solves that failed (the previous plan was kept)."""
        return self.last_run_state.failures

    @property
    def mpc_solve_us_median(self) -> float | None:
        """Median wall time of an MPC update in this run."""
        return float(np.median(self.solve_us)) if self.solve_us else None

    @property
    def finished(self) -> bool:
        """On point feet the run ends when the closing step lands: no ZMP on two points holds a robot standing."""
        if not self.robot.point_feet:
            return False
        state = self.last_run_state
        last = len(state.timed.pattern.footsteps) - 1
        return any(kind == "touchdown" and index == last for _, kind, _, index in state.timed.swings.events)

    def initial_positions(self):
        """The start posture: the CoM above the feet on point feet (:mod:`drake_lipm.robot.point_stand`)."""
        return self._initial_positions

    def report(self) -> dict:
        """The plan's figures and the MPC's own: failed solves and the update's median time."""
        return {
            **self.plan_report(),
            "mpc_failures": self.mpc_failures,
            "mpc_update_us_median": self.mpc_solve_us_median,
        }

    # ---------------------------------------------------------------- the tick
    def _update(self, context, discrete_state):
        st = self.run_state(context)
        t = context.get_time()
        self.queries.set_state(self.state_input.Eval(context))
        k, row = st.timed.tick(t, self.queries, self.gait, self.config.planner.touchdown_height_m)
        discrete_state.get_mutable_vector(0).SetFromVector(self._references(st, t, k, row))

    def _references(self, st: MpcRunState, t: float, k: int, row: np.ndarray) -> np.ndarray:
        out = row.copy()  # it may be the pattern table's row
        events = st.timed.events
        if len(events) != st.events_seen or t + 1e-9 >= st.next_solve_s or st.plan is None:
            st.events_seen = len(events)
            self._solve(st, t)
            if t + 1e-9 >= st.next_solve_s:
                dt = st.walk.mpc.settings.sample_s
                st.next_solve_s = (math.floor(t / dt + 1e-6) + 1) * dt
        c, v, a = step_state(st.plan[1], st.plan[2], t - st.plan[0])
        s, pat = refs.SLICES, st.timed.pattern
        out[s["com"].start : s["com"].start + 2] = c
        out[s["com_vel"].start : s["com_vel"].start + 2] = v
        out[s["com_acc"].start : s["com_acc"].start + 2] = a
        out[s["zmp"]] = c - a / self._omega2 + (pat.zmp_ref[k] - pat.zmp_lipm[k])
        out[s["command_vel"]] = st.walk.commanded_velocity(t)
        if self.robot.point_feet:  # on points the load is where the MPC puts the ZMP between the two contacts
            if out[s["left_stance"]][0] and out[s["right_stance"]][0]:
                refs.write_support(out, out[s["zmp"]], out[s["left_pos"]][:2], out[s["right_pos"]][:2], True, True)
            return out
        # the load moves with the schedule, wherever in the soles the MPC puts the ZMP
        share = self._left_share[min(k, len(self._left_share) - 1)]
        if not math.isnan(share):
            out[s["left_load_share"]] = share
        return out

    # ---------------------------------------------------------------- the MPC
    def _measured_state(self, st: MpcRunState, t: float) -> np.ndarray:
        com, vel = self.queries.com_m()[:2], self.queries.com_velocity_mps()[:2]
        if st.plan is None:
            return np.array([com, vel, np.zeros(2)])
        planned = step_state(st.plan[1], st.plan[2], t - st.plan[0])
        # the divergent component of motion xi = c + c_dot / omega: how far the robot is from the plan
        omega = math.sqrt(self._omega2)
        error = (com - planned[0]) + (vel - planned[1]) / omega
        size = float(np.hypot(*error))
        gain = max(0.0, 1.0 - self._dcm_deadband_m / size) if size > 0.0 else 0.0
        st.dcm_error_m = size
        return np.array([planned[0] + gain * (com - planned[0]), planned[1] + gain * (vel - planned[1]), planned[2]])

    def _freeze(self, st: MpcRunState, t: float) -> None:
        """Footholds on the ground, landed early, late in their swing, and the closing step keep their place."""
        walk, pat, swings = st.walk, st.timed.pattern, st.timed.swings
        fs = pat.footsteps
        for i in list(range(walk.landed(t) + 1)) + [len(fs) - 1]:
            walk.footholds[i] = (fs[i].x_m, fs[i].y_m)
        walk.frozen = {e[3] for e in swings.events if e[1] == "touchdown" and e[3] >= 0}
        for i in walk.frozen:
            walk.footholds[i] = (fs[i].x_m, fs[i].y_m)
        for side in SIDES:
            target = swings.target.get(side)
            if swings.swinging[side] and target is not None:
                u = swings.swing_fraction(side, t, self.gait.single_support_s)
                if u >= FREEZE_FRACTION or swings.touch_s[side] is not None:
                    walk.frozen.add(target)

    def _solve(self, st: MpcRunState, t: float) -> None:
        start = time.perf_counter()
        pat = st.timed.pattern
        self._freeze(st, t)
        n, dt = st.walk.mpc.settings.horizon, st.walk.mpc.settings.sample_s
        idx = [pat.index(t + dt * (k + 1)) for k in range(n)]
        offset = pat.zmp_ref[idx] - pat.zmp_lipm[idx]  # the momentum shift of the multibody ZMP
        state = self._measured_state(st, t)
        try:
            solution, _, _ = st.walk.plan(t, state, offset)
        except MpcInfeasible as err:
            # keep following the previous plan (constant jerk) and count; past the limit the run fails
            st.failures += 1
            st.consecutive_failures += 1
            if st.consecutive_failures > MAX_FAILED_SOLVES and not st.failed_reason:
                st.failed_reason = f"{st.consecutive_failures} consecutive MPC failures at t = {t:.3f} s: {err}"
            if st.plan is None:
                raise
            return
        st.consecutive_failures = 0
        st.plan = (t, state, solution.jerk[0])
        self._move_footholds(st, t)
        st.solve_us.append((time.perf_counter() - start) * 1e6)
        st.solve_times_s.append(t)

    def _move_footholds(self, st: MpcRunState, t: float) -> None:
        walk, pat, swings = st.walk, st.timed.pattern, st.timed.swings
        fs = list(pat.footsteps)
        moved = [
            i
            for i in range(len(fs))
            if math.hypot(walk.footholds[i][0] - fs[i].x_m, walk.footholds[i][1] - fs[i].y_m) > MOVE_TOLERANCE_M
        ]
        if not moved:
            return
        # the swing under way (if its target moved): keep its path so far, retarget it smoothly
        current = None
        for side in SIDES:
            target = swings.target.get(side)
            if swings.swinging[side] and target in moved and swings.touch_s[side] is None:
                current = (side, target)
        saved = None
        if current is not None:
            side, target = current
            d = pat.feet[side]
            saved = (d["pos"].copy(), d["vel"].copy(), d["acc"].copy(), (fs[target].x_m, fs[target].y_m))
        for i in moved:
            fs[i] = moved_footstep(fs[i], *walk.footholds[i])
        pat.move_feet(t, fs)
        if saved is not None:
            self._retarget_swing(st, t, current, saved)
        st.timed.table.build(pat, pat.index(t))

    def _retarget_swing(self, st: MpcRunState, t: float, current: tuple, saved: tuple) -> None:
        """The swing under way keeps its path so far and reaches its moved target along a quintic."""
        pat, (side, target), (pos, vel, acc, old_xy) = st.timed.pattern, current, saved
        delta = st.walk.footholds[target] - np.array(old_xy)
        start = st.timed.swings.start_s[side]
        t_h = start + self.gait.single_support_s * self.config.gait.swing_horizontal_fraction
        t_land = start + self.gait.single_support_s
        k0, k1 = pat.index(t), pat.index(t_land)
        tt = pat.t[k0 : k1 + 1]
        span = max(t_h - t, pat.settings.dt_s)
        s, ds, dds = quintic_blend((tt - t) / span)
        d = pat.feet[side]
        d["pos"][k0 : k1 + 1, :2] = pos[k0 : k1 + 1, :2] + s[:, None] * delta
        d["vel"][k0 : k1 + 1, :2] = vel[k0 : k1 + 1, :2] + (ds / span)[:, None] * delta
        d["acc"][k0 : k1 + 1, :2] = acc[k0 : k1 + 1, :2] + (dds / span**2)[:, None] * delta
        pat.refresh_momentum(t)
