"""The walk a pattern-following planner starts with: footsteps, the LIPM plane and the walking pattern.

From the configuration and the robot's measured start (its soles and CoM in the planner's model):

* the footsteps: Kajita's placement law with direction control (:func:`~drake_lipm.lipm.footsteps.plan_footsteps`)
  and a closing step, or those of a velocity command (:mod:`drake_lipm.planners.velocity_command`), the two
  initial stances where the feet really are;
* the legs' momentum model (``planner.momentum_model``) and the pelvis pitch share (``planner.trunk_pitch_share``,
  automatic by :func:`~drake_lipm.planners.pattern.plan_with_pitch_share` when null);
* the LIPM plane: the robot's nominal CoM height, lowered (``gait.com_height_m`` null) until no stance knee must
  bend less than ``controller.knee_min_rad`` (:mod:`drake_lipm.robot.reach`); a plane set by hand that the legs
  cannot reach even standing is a :class:`~drake_lipm.errors.ConfigError`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_lipm.config import PlanningConfig, momentum_model
from drake_lipm.errors import ConfigError
from drake_lipm.lipm.footsteps import Footstep, GaitParameters, closing_footstep, plan_footsteps
from drake_lipm.planners.model_queries import ModelQueries
from drake_lipm.planners.pattern import SIDES, PatternSettings, WalkingPattern, moved_footstep
from drake_lipm.planners.trunk_pitch import max_horizontal_acc_mps2, plan_with_pitch_share
from drake_lipm.planners.velocity_command import VelocityCommand, command_footsteps
from drake_lipm.robot.centroidal import MomentumMap
from drake_lipm.robot.description import RobotDescription
from drake_lipm.robot.momentum import foot_momentum_gains, pitch_inertia_kgm2, yaw_inertia_kgm2
from drake_lipm.robot.reach import highest_standing_com_m, hip_height_margin_m, leg_geometry

KNEE_HEIGHT_SAFETY_M = 0.003
"""How far below the knee-limited height the automatic CoM plane goes (tracking errors, the linear leg model)."""
REACH_TOLERANCE_M = 0.001
"""How far above the highest standing CoM a plane set by hand may be (the solver's accuracy)."""
KNEE_HEIGHT_ITERATIONS = 3
"""Plans made at most to find that plane (a lower plane changes the footsteps a little)."""


def gait_parameters(robot: RobotDescription, config: PlanningConfig) -> GaitParameters:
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


@dataclasses.dataclass
class LegsMomentum:
    """The legs' momentum model the pattern compensates (all None when ``planner.compensate_momentum`` is off)."""

    name: str
    """``kinematic``, ``nominal`` or ``none``."""
    gains: dict | None
    yaw_inertia_kgm2: float | None
    momentum_map: MomentumMap | None
    pitch_inertia_kgm2: float | None = None
    """Computed when a pitch share first needs it."""

    @classmethod
    def of(cls, robot: RobotDescription, config: PlanningConfig) -> LegsMomentum:
        """The model ``planner.momentum_model`` resolves to for this planner."""
        if not config.planner.compensate_momentum:
            return cls("none", None, None, None)
        name = momentum_model(config)
        kinematic = MomentumMap(robot) if name == "kinematic" else None
        return cls(name, foot_momentum_gains(robot), yaw_inertia_kgm2(robot), kinematic)


@dataclasses.dataclass
class WalkPlan:
    """The initial walk (see the module text)."""

    gait: GaitParameters
    """The gait, with the LIPM plane chosen and, under a velocity command, its steps."""
    pattern: WalkingPattern
    trunk_pitch_share: float
    momentum: LegsMomentum
    planned_final_yaw_rad: float
    planned_max_com_acc_mps2: float
    """Largest horizontal CoM acceleration of the plan: beyond mu g it asks for more than friction gives."""
    com_start_z_m: float
    """The CoM's height at the start: its reference goes from here to the LIPM plane in the initial stand."""
    command: VelocityCommand | None


def initial_footsteps(gait: GaitParameters, config: PlanningConfig, mid: np.ndarray, heading: float):
    """(footsteps with the closing step, planned final yaw, gait, command) from the feet's midpoint and heading."""
    if config.command.enabled:
        command = VelocityCommand(config.command, heading)
        start = (mid[0], mid[1], heading)
        footsteps = command_footsteps(command, start, gait.step_width_m, gait.single_support_s, gait.double_support_s)
        return footsteps, footsteps[-1].yaw_rad, dataclasses.replace(gait, steps=len(footsteps) - 3), command
    if gait.steps <= 0:
        stand = [Footstep(0, "left", 0, 0, 0, None, None), Footstep(1, "right", 0, 0, 0, None, None)]
        return stand, heading, gait, None
    plan = plan_footsteps(gait, (mid[0], mid[1], heading), config.planner.initial_stand_s)
    period = gait.single_support_s + gait.double_support_s
    footsteps = closing_footstep(plan.footsteps, gait.step_width_m, period, gait.single_support_s)
    return footsteps, heading + plan.final_yaw_rad, gait, None


def _pattern(robot, config, gait, footsteps, com0, mass_kg, momentum: LegsMomentum):
    """(pattern, pitch share) of the footsteps, with the automatic pelvis pitch when the share is null."""
    p = config.planner
    settings = PatternSettings(
        dt_s=config.controller.period_s,
        swing_height_m=config.gait.swing_height_m,
        initial_stand_s=p.initial_stand_s,
        final_stand_s=p.final_stand_s,
        ground_z_m=robot.foot_radius_m,
        compensate_momentum=p.compensate_momentum,
        swing_horizontal_fraction=config.gait.swing_horizontal_fraction,
    )

    def build(share: float) -> WalkingPattern:
        if share > 0.0 and momentum.pitch_inertia_kgm2 is None:
            momentum.pitch_inertia_kgm2 = pitch_inertia_kgm2(robot)
        pitch = momentum.pitch_inertia_kgm2 if share > 0.0 else None
        shared = dataclasses.replace(settings, trunk_pitch_share=share)
        m = momentum
        return WalkingPattern(
            gait, footsteps, com0[:2], shared, mass_kg, m.gains, m.yaw_inertia_kgm2, pitch, m.momentum_map
        )

    if p.trunk_pitch_share is not None:
        return build(p.trunk_pitch_share), p.trunk_pitch_share
    if not p.compensate_momentum:  # the pitch takes up a share of the legs' momentum the plan models
        return build(0.0), 0.0
    return plan_with_pitch_share(build, config.controller.mu, p.friction_demand_target)


def _walk(robot, config, gait, queries: ModelQueries, momentum: LegsMomentum):
    """(pattern, share, final yaw, gait, command) from the measured soles and CoM."""
    poses = {s: queries.sole_pose(s) for s in SIDES}
    mid = 0.5 * (poses["left"][:2] + poses["right"][:2])
    footsteps, final_yaw, gait, command = initial_footsteps(gait, config, mid, poses["right"][2])
    for i, side in enumerate(SIDES):
        footsteps[i] = moved_footstep(footsteps[i], *poses[side])
    pattern, share = _pattern(robot, config, gait, footsteps, queries.com_m(), queries.mass_kg, momentum)
    return pattern, share, final_yaw, gait, command


def knee_height_margin_m(pattern, gait, geometry, config: PlanningConfig) -> np.ndarray:
    """(n,) :func:`drake_lipm.robot.reach.hip_height_margin_m` of a plan at ``controller.knee_min_rad``."""
    return hip_height_margin_m(pattern, geometry, gait.com_height_m, config.controller.knee_min_rad)


def _standing_pattern(robot, config: PlanningConfig, gait, queries: ModelQueries):
    """The pattern of standing on the measured soles at ``gait``'s plane: the first sample of every walk's plan."""
    planner = dataclasses.replace(config.planner, compensate_momentum=False, trunk_pitch_share=0.0)
    standing = dataclasses.replace(config, planner=planner, command=dataclasses.replace(config.command, enabled=False))
    plain = LegsMomentum("none", None, None, None)
    return _walk(robot, standing, dataclasses.replace(gait, steps=0), queries, plain)[0]


def check_reach(robot, config: PlanningConfig, pattern, gait, geometry) -> None:
    """ConfigError when the legs cannot hold the CoM at ``gait.com_height_m`` even standing.

    Standing on the initial stances with the knees bent by ``controller.knee_min_rad`` the hips reach a
    highest point; a plane above it is out of reach. A robot without ``knee_joints`` (telescopic legs) is
    checked by inverse kinematics: :func:`drake_lipm.robot.reach.highest_standing_com_m`.
    """
    height = config.gait.com_height_m
    if geometry is None:
        highest = highest_standing_com_m(robot)
        if height > highest + REACH_TOLERANCE_M:
            raise ConfigError(
                f"invalid value {height!r} for gait.com_height_m: beyond {robot.name}'s reach (standing, its CoM "
                f"reaches at most {highest:.3f} m within the joint limits)",
                key="gait.com_height_m",
            )
        return
    margin = float(knee_height_margin_m(pattern, gait, geometry, config)[0])
    if margin < 0.0:
        bend = config.controller.knee_min_rad
        raise ConfigError(
            f"invalid value {height!r} for gait.com_height_m: beyond {robot.name}'s reach (standing, the "
            f"hips would be {-margin:.3f} m above where knees bent by controller.knee_min_rad = {bend} rad reach)",
            key="gait.com_height_m",
        )


def plan_walk(robot: RobotDescription, config: PlanningConfig, queries: ModelQueries) -> WalkPlan:
    """The initial walk of ``config`` for ``robot`` standing as ``queries`` has it (see the module text)."""
    gait = gait_parameters(robot, config)
    momentum = LegsMomentum.of(robot, config)
    if config.gait.com_height_m is not None:  # before the walk's plan, whose postures beyond reach cost a minute
        check_reach(
            robot, config, _standing_pattern(robot, config, gait, queries), gait, leg_geometry(robot, momentum.gains)
        )
    pattern, share, final_yaw, gait, command = _walk(robot, config, gait, queries, momentum)
    auto_height = config.gait.com_height_m is None and gait.steps > 0
    geometry = leg_geometry(robot, momentum.gains) if auto_height else None
    for _ in range(KNEE_HEIGHT_ITERATIONS if geometry is not None else 0):
        # lower the CoM plane where the plan would straighten a stance knee beyond controller.knee_min_rad
        margin = float(np.min(knee_height_margin_m(pattern, gait, geometry, config)))
        if margin >= 0.0:
            break
        lowered = dataclasses.replace(gait, com_height_m=gait.com_height_m + margin - KNEE_HEIGHT_SAFETY_M)
        pattern = None  # freed before the lowered plan's build (one plan at a time)
        pattern, share, final_yaw, gait, command = _walk(robot, config, lowered, queries, momentum)
    return WalkPlan(
        gait,
        pattern,
        share,
        momentum,
        final_yaw,
        max_horizontal_acc_mps2(pattern),
        float(queries.com_m()[2]),
        command,
    )
