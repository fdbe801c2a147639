"""The placement planner as a LeafSystem: footsteps by Kajita's law, the LIPM pattern, touchdown from contact.

Ports: input ``state`` (plant state); outputs ``references`` (:mod:`drake_lipm.planners.references`) and
``footsteps`` (abstract: the current list of :class:`~drake_lipm.lipm.footsteps.Footstep`). It runs at
the control period and owns a model plant of its own (sole-corner heights, CoM).

Per tick it reads the :class:`~drake_lipm.planners.pattern.WalkingPattern` at the current time, then
overrides the contact schedule from the measured state:

* touchdown: a swinging foot becomes a support as soon as one of its sole corners is within
  ``planner.touchdown_height_m`` of the ground after 60 % of its swing (early touchdown: the
  swing ends there instead of pushing the foot down); at the planned touchdown a foot that has
  not arrived keeps descending at ``LATE_DESCENT_MPS`` until a corner is down (late touchdown),
  for at most ``LATE_LIMIT_S``;
* lift-off (the start of single support k): the swing starts from where the foot really is, and
  with ``planner.replan_footsteps`` the next foothold is corrected by the placement law (Kajita
  2001 eq. 42) applied to the measured CoM state at the exchange: the foothold moves by the
  difference between eq. 42 on the predicted end-of-support state of the measured CoM and on that
  of the reference CoM (eqs. 41, 43), so a robot that tracks its plan keeps it and errors do not
  accumulate. The CoM reference is then recomputed from that instant (continuous in position).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.config import RunConfig, momentum_model
from drake_lipm.errors import ConfigError
from drake_lipm.lipm.dynamics import lipm_transition
from drake_lipm.lipm.footsteps import (
    Footstep,
    GaitParameters,
    beside,
    closing_footstep,
    place_next_foot,
    plan_footsteps,
)
from drake_lipm.lipm.planar import yaw_of
from drake_lipm.lipm.swing import quintic_blend
from drake_lipm.planners import references as refs
from drake_lipm.planners.base import Planner
from drake_lipm.planners.pattern import (
    SIDES,
    PatternSettings,
    WalkingPattern,
    max_horizontal_acc_mps2,
    moved_footstep,
    plan_with_pitch_share,
)
from drake_lipm.planners.velocity_command import VelocityCommand, command_footsteps
from drake_lipm.robot.centroidal import MomentumMap
from drake_lipm.robot.description import RobotDescription, make_model_plant, nominal_positions
from drake_lipm.robot.momentum import foot_momentum_gains, pitch_inertia_kgm2, yaw_inertia_kgm2
from drake_lipm.robot.reach import hip_height_margin_m, leg_geometry

LATE_DESCENT_MPS = 0.02
LATE_LIMIT_S = 0.1
EARLY_FRACTION = 0.6
MAX_CORRECTION_M = 0.1
KNEE_HEIGHT_SAFETY_M = 0.003
"""How far below the knee-limited height the automatic CoM plane goes (tracking errors, the linear leg model)."""
KNEE_HEIGHT_ITERATIONS = 3
"""Plans made at most to find that plane (a lower plane changes the footsteps a little)."""
LANDING_HEIGHT_M = 0.002


def gait_parameters(robot: RobotDescription, config: RunConfig) -> GaitParameters:
    """The gait of the configuration, with the robot's defaults filled in."""
    g, p = config.gait, config.planner
    return GaitParameters(
        steps=g.steps,
        step_length_m=g.step_length_m,
        step_width_m=g.step_width_m if g.step_width_m is not None else robot.nominal_step_width_m,
        turn_per_step_rad=g.turn_per_step_rad,
        single_support_s=g.single_support_s,
        double_support_s=g.double_support_s,
        com_height_m=g.com_height_m if g.com_height_m is not None else robot.nominal_com_height_m,
        weight_position=p.placement_weight_position,
        weight_velocity=p.placement_weight_velocity,
    )


class PlacementPlanner(Planner):
    """Kajita's foot-placement law and LIPM pattern, corrected from the measured state (see the module text)."""

    kind = "placement"

    command = None
    """The :class:`~drake_lipm.planners.velocity_command.VelocityCommand` of the run (``command.enabled``), or None."""

    def __init__(self, robot: RobotDescription, config: RunConfig, initial_positions: np.ndarray | None = None):
        if config.command.enabled:  # a velocity command: its footsteps, and its start ends the initial stand
            config = dataclasses.replace(
                config, planner=dataclasses.replace(config.planner, initial_stand_s=config.command.start_s)
            )
        super().__init__(robot, config)
        self._robot = robot
        self._config = config
        self._plant, self._model = make_model_plant(robot)
        plant = self._plant
        self._ctx = plant.CreateDefaultContext()
        self._positions_stale = False  # True from a tick's start until its first kinematics query
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        q0 = nominal_positions(plant, self._model, robot) if initial_positions is None else initial_positions
        plant.SetPositions(self._ctx, q0)
        self._soles = {s: plant.GetFrameByName(f.sole_frame, self._model) for s, f in robot.feet.items()}
        self._points = robot.contact_points_m.T.copy()
        self.gait = gait_parameters(robot, config)
        com0 = plant.CalcCenterOfMassPositionInWorld(self._ctx)
        compensate = config.planner.compensate_momentum
        self._mass_kg = plant.CalcTotalMass(self._ctx)
        self._gains = foot_momentum_gains(robot) if compensate else None
        self._yaw_inertia = yaw_inertia_kgm2(robot) if compensate else None
        self._pitch_inertia = None  # computed when a pitch share first needs it
        self.momentum_model = momentum_model(config) if compensate else "none"
        """The legs' momentum model of the plan (``planner.momentum_model`` resolved; none when not compensated)."""
        self._momentum_map = MomentumMap(robot) if self.momentum_model == "kinematic" else None
        self._plan_walk(com0)
        auto_height = config.gait.com_height_m is None and self.gait.steps > 0
        geometry = leg_geometry(robot, self._gains) if auto_height else None
        for _ in range(KNEE_HEIGHT_ITERATIONS if geometry is not None else 0):
            # lower the CoM plane where the plan would straighten a stance knee beyond controller.knee_min_rad
            margin = float(np.min(self.knee_height_margin_m(geometry)))
            if margin >= 0.0:
                break
            lower = self.gait.com_height_m + margin - KNEE_HEIGHT_SAFETY_M
            self.gait = dataclasses.replace(self.gait, com_height_m=lower)
            self._plan_walk(com0)
        if config.gait.com_height_m is not None:
            self._check_reach(leg_geometry(robot, self._gains))
        self.com_height_m = float(com0[2])
        """The CoM's height at the start: its reference goes from here to the LIPM plane in the initial stand."""
        self._touch = {s: None for s in SIDES}  # time of the detected touchdown of the current swing
        self._swinging = {s: False for s in SIDES}
        self._next_support = 1
        self._swing_start_s = {}
        self._swing_target = {}
        self.events = []
        """(t_s, kind, side, footstep index) for every lift-off and touchdown the planner saw."""
        self._build_table()
        self.declare_ports(self._nq + self._nv, self._reference_at(0, {}), config.controller.period_s, self._update)
        self._state = self.state_input

    def _plan_walk(self, com0: np.ndarray) -> None:
        """Footsteps and pattern for ``self.gait`` from the measured start (with the automatic pelvis pitch)."""
        robot, config, p = self._robot, self._config, self._config.planner
        poses = {s: self._sole_pose(s) for s in SIDES}
        mid = 0.5 * (poses["left"][:2] + poses["right"][:2])
        footsteps, self.planned_final_yaw_rad = self._initial_footsteps(mid, poses["right"][2])
        for i, side in enumerate(SIDES):
            x, y, yaw = poses[side]
            footsteps[i] = moved_footstep(footsteps[i], x, y, yaw)
        settings = PatternSettings(
            dt_s=config.controller.period_s,
            swing_height_m=config.gait.swing_height_m,
            initial_stand_s=p.initial_stand_s,
            final_stand_s=p.final_stand_s,
            ground_z_m=0.0,
            compensate_momentum=p.compensate_momentum,
            swing_horizontal_fraction=config.gait.swing_horizontal_fraction,
        )

        def build(share: float) -> WalkingPattern:
            if share > 0.0 and self._pitch_inertia is None:
                self._pitch_inertia = pitch_inertia_kgm2(robot)
            pitch = self._pitch_inertia if share > 0.0 else None
            shared = dataclasses.replace(settings, trunk_pitch_share=share)
            gains, mass, yaw = self._gains, self._mass_kg, self._yaw_inertia
            return WalkingPattern(self.gait, footsteps, com0[:2], shared, mass, gains, yaw, pitch, self._momentum_map)

        if p.trunk_pitch_share is not None:
            self.pattern, self.trunk_pitch_share = build(p.trunk_pitch_share), p.trunk_pitch_share
        elif not p.compensate_momentum:  # the pitch takes up a share of the legs' momentum the plan models
            self.pattern, self.trunk_pitch_share = build(0.0), 0.0
        else:
            self.pattern, self.trunk_pitch_share = plan_with_pitch_share(
                build, config.controller.mu, p.friction_demand_target
            )
        """The share of the legs' pitch moment the planned pelvis pitch takes up (``planner.trunk_pitch_share``,
        chosen by :func:`drake_lipm.planners.pattern.plan_with_pitch_share` when that is null)."""
        self.planned_max_com_acc_mps2 = max_horizontal_acc_mps2(self.pattern)
        """Largest horizontal CoM acceleration of the initial plan: the total horizontal contact force it
        needs is the mass times this (Newton), so beyond mu g the plan asks for more than friction gives."""

    def _check_reach(self, geometry) -> None:
        """ConfigError when the legs cannot hold the CoM at ``gait.com_height_m`` even standing.

        Standing on the initial stances with the knees bent by ``controller.knee_min_rad`` the hips reach a
        highest point (:func:`drake_lipm.robot.reach.hip_height_margin_m`); a plane above it is out of reach.
        Robots without ``knee_joints`` are not checked.
        """
        if geometry is None:
            return
        margin = float(self.knee_height_margin_m(geometry)[0])
        if margin < 0.0:
            height, bend = self._config.gait.com_height_m, self._config.controller.knee_min_rad
            raise ConfigError(
                f"invalid value {height!r} for gait.com_height_m: beyond {self._robot.name}'s reach (standing, the "
                f"hips would be {-margin:.3f} m above where knees bent by controller.knee_min_rad = {bend} rad reach)",
                key="gait.com_height_m",
            )

    def knee_height_margin_m(self, geometry=None) -> np.ndarray:
        """(n,) :func:`drake_lipm.robot.reach.hip_height_margin_m` of the plan at ``controller.knee_min_rad``."""
        geometry = geometry if geometry is not None else leg_geometry(self._robot)
        bend = self._config.controller.knee_min_rad
        return hip_height_margin_m(self.pattern, geometry, self.gait.com_height_m, bend)

    def _initial_footsteps(self, mid: np.ndarray, heading: float):
        """(footsteps with the closing step, planned final yaw) of the walk from the feet's midpoint and heading."""
        gait = self.gait
        if self._config.command.enabled:  # the footsteps of the velocity profile (drake_lipm.planners.velocity_command)
            self.command = VelocityCommand(self._config.command, heading)
            footsteps = command_footsteps(
                self.command, (mid[0], mid[1], heading), gait.step_width_m, gait.single_support_s, gait.double_support_s
            )
            self.gait = dataclasses.replace(gait, steps=len(footsteps) - 3)
            return footsteps, footsteps[-1].yaw_rad
        if self.gait.steps <= 0:
            stand = [Footstep(0, "left", 0, 0, 0, None, None), Footstep(1, "right", 0, 0, 0, None, None)]
            return stand, heading
        gait = self.gait
        plan = plan_footsteps(gait, (mid[0], mid[1], heading), self._config.planner.initial_stand_s)
        period = gait.single_support_s + gait.double_support_s
        footsteps = closing_footstep(plan.footsteps, gait.step_width_m, period, gait.single_support_s)
        return footsteps, heading + plan.final_yaw_rad

    # ---------------------------------------------------------------- the run pipeline's read-outs
    @property
    def footsteps(self) -> list:
        """Footsteps as currently planned (the two initial stances first)."""
        return self.pattern.footsteps

    @property
    def steps_planned(self) -> int:
        """Steps the robot will take: the gait's steps plus the closing step."""
        return self.pattern.n_steps

    @property
    def duration_s(self) -> float:
        """Length of the whole pattern, standing phases included."""
        return self.pattern.duration_s

    def report(self) -> dict:
        """The plan's pelvis pitch share, LIPM plane and momentum model (docs/outputs.md)."""
        return {
            "trunk_pitch_share": self.trunk_pitch_share,
            "planned_com_height_m": self.gait.com_height_m,
            "momentum_model": self.momentum_model,
        }

    # ---------------------------------------------------------------- model queries
    def _set_positions(self) -> None:
        """Set the model's positions from this tick's state, once, where a tick first needs kinematics."""
        if self._positions_stale:
            self._plant.SetPositions(self._ctx, self._x[: self._nq])
            self._positions_stale = False

    def _sole_pose(self, side: str) -> np.ndarray:
        self._set_positions()
        pose = self._soles[side].CalcPoseInWorld(self._ctx)
        p = pose.translation()
        return np.array([p[0], p[1], yaw_of(pose.rotation().matrix())])

    def _set_velocities(self) -> None:
        """Set the model's positions and velocities from this tick's state (a tick sets them where it reads them)."""
        self._set_positions()
        self._plant.SetVelocities(self._ctx, self._x[self._nq :])

    def _lowest_corner_m(self, side: str) -> float:
        """Height of the lowest sole corner, or +inf while the sole centre is above LANDING_HEIGHT_M (a scuff)."""
        self._set_positions()
        pose = self._soles[side].CalcPoseInWorld(self._ctx).GetAsMatrix34()
        if pose[2, 3] > LANDING_HEIGHT_M:
            return math.inf
        return float((pose[2, :3] @ self._points).min()) + float(pose[2, 3])

    # ---------------------------------------------------------------- the tick
    def _build_table(self, k_from: int = 0) -> None:
        """The references of every sample of the current pattern, one row each (rebuilt at every replan).

        With ``k_from`` only the rows from that sample on are rewritten (the pattern changed from there).
        """
        pat, s = self.pattern, refs.SLICES
        n = len(pat.t)
        if k_from <= 0 or getattr(self, "_table", None) is None or len(self._table) != n:
            self._table, k_from = np.zeros((n, refs.SIZE)), 0
        table, r = self._table[k_from:], slice(k_from, None)
        com_z = _height_transfer(self.com_height_m, self.gait.com_height_m, pat.t, self._config.planner.initial_stand_s)
        table[:, s["com"]] = np.column_stack([pat.com[r], com_z[r, 0]])
        table[:, s["com_vel"]] = np.column_stack([pat.com_vel[r], com_z[r, 1]])
        table[:, s["com_acc"]] = np.column_stack([pat.com_acc[r], com_z[r, 2]])
        table[:, s["zmp"]] = pat.zmp_ref[r]
        table[:, s["momentum"]] = pat.momentum[r]
        table[:, s["momentum_rate"]] = pat.momentum_rate[r]
        table[:, s["base_yaw"]] = np.column_stack([pat.base_yaw[r], pat.base_yaw_rate[r], pat.base_yaw_acc[r]])
        table[:, s["base_pitch"]] = pat.base_pitch[r]
        self._landing = {}
        for side in SIDES:
            f = pat.feet[side]
            table[:, s[f"{side}_stance"].start] = f["stance"][r]
            for name in ("pos", "vel", "acc"):
                table[:, s[f"{side}_{name}"]] = f[name][r]
            table[:, s[f"{side}_yaw"]] = np.column_stack([f["yaw"][r], f["yaw_rate"][r], f["yaw_acc"][r]])
            # index of the first support sample at or after each sample: where a swing lands
            idx = np.where(np.asarray(f["stance"], dtype=bool), np.arange(n), n - 1)
            self._landing[side] = np.minimum.accumulate(idx[::-1])[::-1]
        left = table[:, s["left_stance"].start] > 0.5
        right = table[:, s["right_stance"].start] > 0.5
        table[:, s["phase"].start] = np.where(left & right, 0, np.where(left, 1, 2))
        # the planned ZMP's place on the line between the sole centres: the left foot's share of the load
        pl, pr = pat.feet["left"]["pos"][r, :2], pat.feet["right"]["pos"][r, :2]
        d = pl - pr
        share = np.einsum("ij,ij->i", pat.zmp_ref[r] - pr, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        table[:, s["left_load_share"].start] = np.clip(share, 0.0, 1.0)
        table[:, s["command_vel"]] = pat.com_vel[r]

    def _reference_at(self, k: int, override: dict) -> np.ndarray:
        if not override:
            return self._table[k]
        out = self._table[k].copy()
        s, pat = refs.SLICES, self.pattern
        for side, (kind, value) in override.items():
            f = pat.feet[side]
            landing = self._landing[side][k]
            pos = f["pos"][landing].copy()
            vel = np.zeros(3)
            if kind == "landed":
                stance = 1.0
            else:  # late: keep descending
                stance = 0.0
                pos[2] -= LATE_DESCENT_MPS * value
                vel[2] = -LATE_DESCENT_MPS
            out[s[f"{side}_stance"]] = stance
            out[s[f"{side}_pos"]], out[s[f"{side}_vel"]], out[s[f"{side}_acc"]] = pos, vel, 0.0
            out[s[f"{side}_yaw"]] = (f["yaw"][landing], 0.0, 0.0)
        left, right = out[s["left_stance"]][0] > 0.5, out[s["right_stance"]][0] > 0.5
        out[s["phase"]] = 0 if (left and right) else (1 if left else 2)
        return out

    def _update(self, context, discrete_state):
        t = context.get_time()
        x = self._state.Eval(context)
        self._x, self._positions_stale = x, True  # the model is set only where it is read (:meth:`_set_positions`)
        pat = self.pattern
        k = pat.index(t)
        if self._next_support <= pat.n_steps and t + 1e-9 >= pat.support_start_s(self._next_support):
            self._lift_off(t, k, x)
            k = pat.index(t)
        override = {}
        threshold = self._config.planner.touchdown_height_m
        for side in SIDES:
            planned_stance = bool(pat.feet[side]["stance"][k])
            if not planned_stance:
                self._swinging[side] = True
            if self._swinging[side]:
                start = self._swing_start_s.get(side, t)
                u = (t - start) / self.gait.single_support_s
                if self._touch[side] is None and (planned_stance or u >= EARLY_FRACTION):
                    low = self._lowest_corner_m(side)
                    if (not planned_stance and low <= threshold) or (
                        planned_stance
                        and (low <= 3.0 * threshold or u >= 1.0 + LATE_LIMIT_S / self.gait.single_support_s)
                    ):
                        self._touch[side] = t
                        self.events.append((t, "touchdown", side, self._swing_target.get(side, -1)))
                if self._touch[side] is not None:
                    if planned_stance:
                        self._swinging[side] = False
                        self._touch[side] = None
                    else:
                        override[side] = ("landed", 0.0)
                elif planned_stance:
                    late = t - (start + self.gait.single_support_s)
                    override[side] = ("late", max(0.0, late))
        out = self._finish_references(t, k, self._reference_at(k, override))
        discrete_state.get_mutable_vector(0).SetFromVector(out)

    def _finish_references(self, t: float, k: int, out: np.ndarray) -> np.ndarray:
        """A hook for a planner that makes its CoM and ZMP references differently (the MPC)."""
        return out

    def _lift_off(self, t: float, k: int, x: np.ndarray) -> None:
        """Start of single support j: swing from the real foot pose, correct the foothold by eq. 42."""
        self._set_velocities()
        j = self._next_support
        self._next_support += 1
        pat, gait = self.pattern, self.gait
        fs = list(pat.footsteps)
        stance, swing = fs[j], fs[j - 1]
        ps, pw = self._sole_pose(stance.side), self._sole_pose(swing.side)
        fs[j] = moved_footstep(stance, *ps)
        fs[j - 1] = moved_footstep(swing, *pw)
        self._swing_start_s[swing.side] = t
        self._swing_target[swing.side] = j + 1
        self._touch[swing.side] = None
        self.events.append((t, "liftoff", swing.side, j - 1))
        if j + 1 == len(fs) - 1 and self.gait.steps > 0:  # the closing step: beside the real last foot
            x, y = beside(ps[0], ps[1], ps[2], fs[j + 1].side, self.gait.step_width_m)
            fs[j + 1] = moved_footstep(fs[j + 1], x, y, ps[2])
        elif self._config.planner.replan_footsteps:
            plant, ctx = self._plant, self._ctx
            com = plant.CalcCenterOfMassPositionInWorld(ctx)[:2]
            vel = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)[:2]
            target = fs[j + 1]
            sigma = 1.0 if target.side == "left" else -1.0

            def foothold(c, v):
                x_end, v_end = lipm_transition(c - ps[:2], v, gait.single_support_s, gait.tc_s)
                c_next = ps[:2] + x_end + v_end * gait.double_support_s
                return place_next_foot(gait, c_next, v_end, target.yaw_rad, sigma)

            delta = foothold(com, vel) - foothold(pat.com[k], pat.com_vel[k])
            norm = float(np.hypot(*delta))
            if norm > MAX_CORRECTION_M:
                delta *= MAX_CORRECTION_M / norm
            fs[j + 1] = moved_footstep(target, target.x_m + delta[0], target.y_m + delta[1])
        pat.replan(t, fs, pat.com[k])
        self._build_table(k)


def _height_transfer(z_start: float, z_plane: float, t: np.ndarray, stand_s: float) -> np.ndarray:
    """(n, 3) height, rate, acceleration: a rest-to-rest quintic from z_start to z_plane in 80 % of the stand."""
    out = np.zeros((len(t), 3))
    out[:, 0] = z_plane
    duration = 0.8 * stand_s
    if duration <= 0.0 or abs(z_plane - z_start) < 1e-9:
        return out
    s, ds, dds = quintic_blend(t / duration)
    d = z_plane - z_start
    out[:, 0] = z_start + d * s
    out[:, 1] = d * ds / duration
    out[:, 2] = d * dds / duration**2
    return out
