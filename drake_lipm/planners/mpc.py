"""The LIPM MPC as the walking-pattern generator: a LeafSystem with the placement planner's ports.

:class:`MpcPlanner` keeps everything of :class:`~drake_lipm.planners.placement.PlacementPlanner` that
is not the CoM plan: the footstep sequence and timing, the swing trajectories, the legs' momentum
model, touchdown detection from the sole corners, the lift-off from the measured foot pose and the
closing step. What it replaces:

* **CoM and ZMP references** come from the receding-horizon LIPM MPC (:mod:`drake_lipm.lipm.mpc`,
  :mod:`drake_lipm.planners.mpc_walk`), re-solved every sample (0.1 s, aligned with the phase boundaries) and
  at every lift-off and touchdown. It starts from its own plan while the measured divergent component
  of motion (xi = c + c_dot / omega) stays within ``DCM_DEADBAND_M`` of the planned one, and moves its
  start toward the measured CoM state by the part of the error beyond that band (a push). Restarting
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

from drake_lipm.config import RunConfig
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.mpc import LipmMpc, MpcInfeasible, MpcSettings, step_state
from drake_lipm.lipm.swing import quintic_blend
from drake_lipm.planners import references as refs
from drake_lipm.planners.mpc_walk import MpcWalk, WalkTiming
from drake_lipm.planners.pattern import SIDES, moved_footstep
from drake_lipm.planners.placement import PlacementPlanner
from drake_lipm.robot.description import RobotDescription

MOVE_TOLERANCE_M = 0.002
FREEZE_FRACTION = 0.6
DCM_DEADBAND_M = 0.02
MAX_FAILED_SOLVES = 2


class MpcPlanner(PlacementPlanner):
    """The receding-horizon LIPM MPC with footstep adaptation (see the module text)."""

    kind = "mpc"

    def __init__(self, robot: RobotDescription, config: RunConfig, initial_positions: np.ndarray | None = None):
        planner = dataclasses.replace(config.planner, replan_footsteps=False)  # the MPC places the feet
        config = dataclasses.replace(config, planner=planner)
        super().__init__(robot, config, initial_positions)
        gait, p = self.gait, config.planner
        settings = MpcSettings(
            com_height_m=gait.com_height_m, sole_length_m=robot.sole_length_m, sole_width_m=robot.sole_width_m
        )
        timing = WalkTiming(gait.single_support_s, gait.double_support_s, p.initial_stand_s, p.final_stand_s)
        self.walk = MpcWalk(LipmMpc(settings), self.pattern.footsteps, timing, adapt=True, solver=p.solver)
        self.walk.adapt_closing_step = False
        # the schedule's share of the load on the left foot at every sample (NaN in single support)
        fa, fb, frac = self.walk.scheduled_supports(self.pattern.t)
        left_is_b = np.array([f.side == "left" for f in self.walk.nominal])[fb]
        share = np.where(left_is_b, frac, 1.0 - frac)
        self._left_share = np.where(fa != fb, share, np.nan).tolist()
        if self.command is not None:
            self.walk.velocity_command = self.command.velocity
        self._omega2 = GRAVITY_MPS2 / gait.com_height_m
        self._plan = None  # (t_solve, state (3, 2), jerk (2,))
        self._next_solve_s = 0.0
        self._events_seen = 0
        self.solve_us = []
        """Wall time of every MPC update (assembly + solve), us."""
        self.mpc_failures = 0
        """MPC solves that failed (the previous plan was kept)."""
        self.failed_reason = ""
        self._consecutive_failures = 0
        self.dcm_error_m = 0.0
        """The measured divergent component of motion's distance from the plan at the last solve."""

    # ---------------------------------------------------------------- the MPC
    def _measured_state(self, t: float) -> np.ndarray:
        self._set_velocities()
        plant, ctx = self._plant, self._ctx
        com = plant.CalcCenterOfMassPositionInWorld(ctx)[:2]
        vel = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)[:2]
        if self._plan is None:
            return np.array([com, vel, np.zeros(2)])
        planned = self._planned(t)
        # the divergent component of motion xi = c + c_dot / omega: how far the robot is from the plan
        omega = math.sqrt(self._omega2)
        error = (com - planned[0]) + (vel - planned[1]) / omega
        size = float(np.hypot(*error))
        gain = max(0.0, 1.0 - DCM_DEADBAND_M / size) if size > 0.0 else 0.0
        self.dcm_error_m = size
        return np.array([planned[0] + gain * (com - planned[0]), planned[1] + gain * (vel - planned[1]), planned[2]])

    def _planned(self, t: float) -> np.ndarray:
        t0, state, jerk = self._plan
        return step_state(state, jerk, t - t0)

    def _sync_landed(self, t: float) -> None:
        """Footholds on the ground (and the closing step) are where the pattern has them."""
        landed = self.walk.landed(t)
        fs = self.pattern.footsteps
        for i in list(range(landed + 1)) + [len(fs) - 1]:
            self.walk.footholds[i] = (fs[i].x_m, fs[i].y_m)

    def _solve(self, t: float) -> None:
        start = time.perf_counter()
        pat = self.pattern
        self._sync_landed(t)
        # a foot that has touched down keeps its foothold, even before its planned touchdown time
        self.walk.frozen = {e[3] for e in self.events if e[1] == "touchdown" and e[3] >= 0}
        for i in self.walk.frozen:
            self.walk.footholds[i] = (pat.footsteps[i].x_m, pat.footsteps[i].y_m)
        for side in SIDES:
            target = self._swing_target.get(side)
            if self._swinging[side] and target is not None:
                u = (t - self._swing_start_s.get(side, t)) / self.gait.single_support_s
                if u >= FREEZE_FRACTION or self._touch[side] is not None:  # late in the swing, or landed early
                    self.walk.frozen.add(target)
        n, dt = self.walk.mpc.settings.horizon, self.walk.mpc.settings.sample_s
        idx = [pat.index(t + dt * (k + 1)) for k in range(n)]
        offset = pat.zmp_ref[idx] - pat.zmp_lipm[idx]  # the momentum shift of the multibody ZMP
        state = self._measured_state(t)
        try:
            solution, _, _ = self.walk.plan(t, state, offset)
        except MpcInfeasible as err:
            # keep following the previous plan (constant jerk) and count; past the limit the run fails
            self.mpc_failures += 1
            self._consecutive_failures += 1
            if self._consecutive_failures > MAX_FAILED_SOLVES and not self.failed_reason:
                self.failed_reason = f"{self._consecutive_failures} consecutive MPC failures at t = {t:.3f} s: {err}"
            if self._plan is None:
                raise
            return
        self._consecutive_failures = 0
        self._plan = (t, state, solution.jerk[0])
        self._move_footholds(t)
        self.solve_us.append((time.perf_counter() - start) * 1e6)

    def _move_footholds(self, t: float) -> None:
        pat = self.pattern
        fs = list(pat.footsteps)
        moved = [
            i
            for i in range(len(fs))
            if math.hypot(self.walk.footholds[i][0] - fs[i].x_m, self.walk.footholds[i][1] - fs[i].y_m)
            > MOVE_TOLERANCE_M
        ]
        if not moved:
            return
        # the swing under way (if its target moved): keep its path so far, retarget it smoothly
        current = None
        for side in SIDES:
            target = self._swing_target.get(side)
            if self._swinging[side] and target in moved and self._touch[side] is None:
                current = (side, target)
        saved = None
        if current is not None:
            side, target = current
            d = pat.feet[side]
            saved = (d["pos"].copy(), d["vel"].copy(), d["acc"].copy(), (fs[target].x_m, fs[target].y_m))
        for i in moved:
            fs[i] = moved_footstep(fs[i], *self.walk.footholds[i])
        pat.move_feet(t, fs)
        if saved is not None:
            side, target = current
            pos, vel, acc, old_xy = saved
            delta = self.walk.footholds[target] - np.array(old_xy)
            start = self._swing_start_s[side]
            t_h = start + self.gait.single_support_s * self._config.gait.swing_horizontal_fraction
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
        self._build_table(pat.index(t))

    # ---------------------------------------------------------------- references
    def _finish_references(self, t: float, k: int, out: np.ndarray) -> np.ndarray:
        out = out.copy()  # it may be the pattern table's row
        if len(self.events) != self._events_seen or t + 1e-9 >= self._next_solve_s or self._plan is None:
            self._events_seen = len(self.events)
            self._solve(t)
            if t + 1e-9 >= self._next_solve_s:
                dt = self.walk.mpc.settings.sample_s
                self._next_solve_s = (math.floor(t / dt + 1e-6) + 1) * dt
        c, v, a = self._planned(t)
        s = refs.SLICES
        out[s["com"].start : s["com"].start + 2] = c
        out[s["com_vel"].start : s["com_vel"].start + 2] = v
        out[s["com_acc"].start : s["com_acc"].start + 2] = a
        shift = self.pattern.zmp_ref[k] - self.pattern.zmp_lipm[k]
        out[s["zmp"]] = c - a / self._omega2 + shift
        out[s["command_vel"]] = self.walk.commanded_velocity(t)
        # the load moves with the schedule, wherever in the soles the MPC puts the ZMP
        share = self._left_share[min(k, len(self._left_share) - 1)]
        if not math.isnan(share):
            out[s["left_load_share"]] = share
        return out

    def report(self) -> dict:
        """The placement planner's figures and the MPC's own: failed solves and the update's median time."""
        return {**super().report(), "mpc_failures": self.mpc_failures, "mpc_update_us_median": self.mpc_solve_us_median}

    @property
    def mpc_solve_us_median(self) -> float | None:
        """Median wall time of an MPC update in this run."""
        return float(np.median(self.solve_us)) if self.solve_us else None
