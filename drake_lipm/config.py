"""The planning part of a run's one configuration tree, as dataclasses (the schema for ``yaml_load_typed``).

Units are in the field names. :class:`PlanningConfig` (gait, planner, controller, command) is what planners
and controllers read; :class:`sims.settings.RunConfig` extends it with the ground, the simulation and a push.
Scenario YAML files fill the tree; ``--set`` overrides one field by its dotted name (for example
``gait.step_length_m=0.15``). :func:`validate_planning` raises :class:`~drake_lipm.errors.ConfigError` for an
out-of-range value.
"""

import dataclasses
import math
import typing
import warnings

from drake_lipm.errors import ConfigError, DeprecatedKeyWarning


@dataclasses.dataclass
class GaitConfig:
    """The commanded walk. Lengths in m, angles in rad, durations in s."""

    steps: int = 0
    """Number of steps to take (0: stand)."""
    step_length_m: float = 0.2
    """Forward step length along the walking direction."""
    step_width_m: typing.Optional[float] = None
    """Lateral distance between the feet centres; None takes the robot's ``nominal_step_width_m``."""
    turn_per_step_rad: float = 0.0
    """Heading change per step (Kajita 2001 section 4.3; a circle in N steps: 2*pi/N)."""
    single_support_s: float = 0.4
    """Single-support duration T_s."""
    double_support_s: float = 0.1
    """Double-support duration T_dbl."""
    swing_height_m: float = 0.04
    """Apex height of the swing foot above the ground."""
    swing_horizontal_fraction: float = 0.9
    """Fraction of the swing by which the foot has reached the foothold horizontally (the rest is descent).

    1.0 spreads the horizontal motion over the whole swing: the swing leg's peak acceleration, and so
    the friction the plan needs, is lowest (with ``controller.weight_base_tilt`` 0.5 it lets 20 steps of
    0.25 m in 0.3 s walk; docs/limits.md).
    """
    com_height_m: typing.Optional[float] = None
    """Height z_c of the LIPM constraint plane. None (the default): the robot's ``nominal_com_height_m``, lowered
    as far as the plan needs to keep every stance knee bent by ``controller.knee_min_rad`` (drake_lipm.robot.reach)."""
    exchange: typing.Optional[str] = None
    """Deprecated (one release): ``energy`` is ``planner.kind=energy``, ``timed`` (or null) the other planners.

    :func:`normalize_config` turns it into ``planner.kind`` with a :class:`~drake_lipm.errors.DeprecatedKeyWarning`."""
    lateral_alpha: float = 0.6
    """Meltran V's alpha in (0, 1): the lateral velocity changes sign at y = alpha s (eqs. 23-27)."""
    lateral_beta: float = 0.1
    """Meltran V's beta: the body travels 2 beta s in each double support (eq. 34, Fig. 7)."""
    energy_gain: float = 2000.0
    """Meltran V's k_E of the lateral energy feedback (eq. 25), N m per J/kg.

    By eq. 29 an energy error decays at the rate |y_dot| k_E / (m z_c): on Meltran V (46 kg, z_c 0.8 m,
    |y_dot| about 0.1 m/s) 2000 gives 5.4 /s, a time constant of about a third of a support."""


@dataclasses.dataclass
class PlannerConfig:
    """The walking-pattern generator."""

    kind: str = "placement"
    """The planner (:mod:`drake_lipm.planners.registry`): ``placement`` (the papers' foot-placement law, closed-form
    LIPM phases), ``mpc`` (the LIPM MPC that also moves footsteps), ``energy`` (Meltran V's lateral energy control
    and state-triggered exchange), ``invariant`` (Razavi et al.'s M_P-invariant gait) or ``alip`` (timed point-foot
    steps placed by the angular momentum about the stance contact), or a kind registered with ``register_planner``."""
    solver: str = "daqp"
    """The MPC's QP backend: ``daqp`` or ``quadprog`` (condensed, dense) or ``osqp`` (lifted, sparse, persistent)."""
    placement_weight_position: float = 1.0
    """Weight a of the error norm N (Kajita 2001 eq. 42), 1/m^2."""
    placement_weight_velocity: float = 1.0
    """Weight b of the error norm N (Kajita 2001 eq. 42), s^2/m^2."""
    initial_stand_s: float = 0.5
    """Standing time in double support before the first step."""
    final_stand_s: float = 1.0
    """Standing time in double support after the last step."""
    replan_footsteps: bool = True
    """Correct each next foothold by eq. 42 from the measured CoM state at lift-off."""
    follow_measured_feet: typing.Optional[bool] = None
    """At each lift-off move the pattern's stance and swing footsteps to where the feet really are (placement and
    MPC). None: yes, except under ``controller.kind=ikpd``, whose pattern is open loop as in Kajita 2001 §5."""
    compensate_momentum: bool = True
    """Shift the LIPM's ZMP by the legs' model-predicted angular-momentum rate (drake_lipm.robot.momentum)."""
    momentum_model: typing.Optional[str] = None
    """The legs' roll and pitch momentum the plan compensates: ``kinematic`` (the robot's postures solved along
    the plan, drake_lipm.robot.centroidal) or ``nominal`` (linear gains at the nominal posture,
    drake_lipm.robot.momentum).
    None (the default): kinematic with the placement planner, nominal with the MPC (see
    :func:`momentum_model`)."""
    trunk_pitch_share: typing.Optional[float] = None
    """Share in [0, 1) of the legs' pitch-momentum rate that a planned pelvis pitch takes up
    (drake_lipm.planners.pattern).

    The rest moves the ZMP plan and so asks the CoM to accelerate, which the feet pay for in friction.
    None (the default): automatic, 0 (an upright pelvis) when the upright plan's friction demand is at
    most ``friction_demand_target``, else the least share up to 0.6 that brings it there."""
    friction_demand_target: float = 0.75
    """Friction demand (largest planned horizontal CoM acceleration over controller.mu g) above which the
    automatic ``trunk_pitch_share`` pitches the pelvis, and which it aims for."""
    invariant_pitch_rad: float = 0.01
    """Razavi's theta_p^d (``planner.kind=invariant``): the torso's pitch, positive leaning forward, in (0, 0.5] rad."""
    invariant_x0_m: typing.Optional[float] = None
    """Razavi's x0: the swing foot lands x0 ahead of the hip point (in the yaw frame). None: 0.87 y0 (below y0, as
    the 3D LIP's self-synchronization needs, eq. 9)."""
    invariant_y0_m: typing.Optional[float] = None
    """Razavi's y0: the swing foot lands y0 to the side of the hip point. None: half the robot's nominal step width."""
    invariant_knee_rad: typing.Optional[float] = None
    """Razavi's q_k^d: both knees' angle at impact. None: the robot's nominal knee angle."""
    invariant_swing_bend_rad: typing.Optional[float] = None
    """Extra swing-knee bend at mid-step, for clearance. None: the bend that shortens the leg by gait.swing_height_m."""
    invariant_energy_gain: float = 0.5
    """Share of the sagittal orbital energy's error the invariant gait removes each step, by leaning the torso
    (in [0, 1]; 0 is the paper's fixed P, neutrally stable in the energy). The target is the energy of the 3D LIP's
    synchronized step of duration gait.single_support_s."""
    invariant_turn_gain: float = 2.0
    """The invariant gait turns each step's foot placement about the hip point by this times the walk's heading
    change over the last stride (the torso's yaw between impacts of the same foot), toward the turn (in [0, 5]; 0 is
    the paper's placement, whose heading rate decays only through the legs' coupling, 0.955 per stride)."""
    invariant_turn_rate_gain_s: float = 0.2
    """The invariant gait's turn adds this times the sum of the torso's yaw rates at the last two impacts, s (twice
    the walk's turning rate there: the step's own yaw swing, alternating from foot to foot, cancels in the sum);
    in [0, 1]; 0: the heading change alone."""
    invariant_start_lean: float = 0.25
    """At rest the hip point stands this times (x0, y0) off the stance foot: how hard the walk from rest begins."""
    alip_heading_gain: float = 0.5
    """Share of the walk's heading error the ALIP gait (``planner.kind=alip``) removes per step, in [0, 1]: the
    torso's mean yaw over the last two touchdowns against the walk's direction, turned back by a sideways bump of
    the swing foot (the legs' geometric phase on a point, docs/design.md); 0: the heading left free."""
    touchdown_height_m: float = 0.0
    """A swinging foot lands when a sole corner is this close to (or, negative, this deep into) the ground.

    Checked after 60 % of the swing. 0 is the moment the contact begins: a positive margin declares a
    support a few ms before it exists, and the QP then pushes on air (measured: the foot lands rotating)."""


@dataclasses.dataclass
class ControllerConfig:
    """The controller that turns references into joint torques."""

    kind: str = "wbc"
    """``wbc`` (the whole-body QP) or ``pd`` (joint PD about the nominal posture, standing only)."""
    period_s: float = 0.001
    """Control period (1 kHz by default)."""
    mu: float = 0.5
    """Friction coefficient the controller assumes."""
    solver: str = "daqp"
    """The whole-body QP backend: ``daqp``, ``proxqp``, ``quadprog`` (dense) or ``osqp`` (persistent)."""
    max_failed_ticks: int = 5
    """Consecutive failed QP solves tolerated (the previous torque is held) before the run fails."""
    joint_kp: float = 2000.0
    """PD controller: stiffness per joint, N m/rad (or N/m for a prismatic joint)."""
    joint_kd: float = 8.0
    """PD controller: damping per joint, N m s/rad (or N s/m)."""
    servo_kp: float = 20000.0
    """``ikpd``: the joint servos' stiffness, N m/rad (the humanoid's stance knee, about 150 N m, deflects 7.5 mrad,
    its CoM about 2 mm)."""
    servo_kd: float = 200.0
    """``ikpd``: the joint servos' damping, N m s/rad (about critical on a leg's 1 kg m^2)."""
    com_kp: float = 100.0
    """WBC: CoM position feedback added to the LIPM acceleration, 1/s^2."""
    com_kd: float = 20.0
    """WBC: CoM velocity feedback, 1/s."""
    base_kp: float = 200.0
    """WBC: pelvis orientation feedback (roll, pitch, yaw to the walking direction), 1/s^2."""
    base_kd: float = 30.0
    """WBC: pelvis angular-velocity feedback, 1/s."""
    swing_kp: float = 4000.0
    """WBC: swing-sole position and orientation feedback, 1/s^2."""
    swing_kd: float = 126.0
    """WBC: swing-sole velocity feedback, 1/s."""
    posture_kp: float = 50.0
    """WBC: joint posture regularization toward the nominal posture, 1/s^2."""
    posture_kd: float = 10.0
    """WBC: joint velocity damping of the posture task, 1/s."""
    momentum_kd: float = 10.0
    """WBC: angular-momentum damping about the CoM toward the planned momentum, 1/s."""
    knee_min_rad: float = 0.4
    """WBC: the least bend of the robot's knee joints (sidecar ``knee_joints``), rad: a lower joint limit the
    QP's joint-limit rows hold. A straight leg is singular: on 0.25 m steps in 0.3 s the knees straightened,
    the QP lost the CoM height (it bounced by 5 cm) and, with both legs straight in a double support, its
    no-slip rows had no solution. Must be below the nominal posture's knee angle."""
    contact_gain: float = 20.0
    """WBC: K of the stabilized no-slip condition J v_dot + Jdot v = -K J v, 1/s."""
    f_min_N: float = 2.0
    """WBC: least normal force on each stance corner."""
    weight_com: float = 100.0
    """WBC cost weight of the CoM acceleration task, per (m/s^2)^2."""
    weight_zmp: float = 1000.0
    """WBC cost weight of the ZMP (from the corner forces) to its reference, per m^2."""
    weight_momentum: float = 100.0
    """WBC cost weight of the angular-momentum rate task, per (N m / (m g))^2."""
    weight_base: float = 10.0
    """WBC cost weight of the pelvis yaw task (toward the walking direction), per (rad/s^2)^2."""
    weight_base_tilt: float = 10.0
    """WBC cost weight of the pelvis roll and pitch task (upright), per (rad/s^2)^2.

    Lowered (0.5) the torso may tilt a little to take up the swing leg's pitch and roll reaction, which
    otherwise the stance foot must supply by friction: it helps the fastest gaits and hurts a pushed MPC
    walk and 0.25 m turning steps on mu 0.4, so the default keeps the pelvis as stiff as in yaw (docs/design.md).
    """
    weight_swing: float = 100.0
    """WBC cost weight of the swing-sole task, per (m/s^2)^2."""
    weight_posture: float = 0.001
    """WBC cost weight of the posture task, per (rad/s^2)^2."""
    weight_force: float = 1e-5
    """WBC cost weight of the corner-force regularization, per N^2."""
    weight_knee: float = 100.0
    """WBC cost weight of the knee task of a posture gait (``planner.kind=invariant``), per (rad/s^2)^2."""
    knee_kp: float = 1600.0
    """WBC: knee-angle feedback of a posture gait, 1/s^2."""
    knee_kd: float = 80.0
    """WBC: knee-rate feedback of a posture gait, 1/s."""


@dataclasses.dataclass
class CommandConfig:
    """A walking-velocity command that changes during the run (drake_lipm.planners.velocity_command; MPC planner)."""

    enabled: bool = False
    """Walk the profile below instead of ``gait.steps`` steps of ``gait.step_length_m``."""
    speed_mps: float = 0.3
    """Forward speed along the heading, m/s."""
    start_s: float = 1.0
    """Stand until this time (the first lift-off)."""
    ramp_s: float = 1.0
    """Time to reach the speed, and to come back to 0."""
    turn_start_s: float = 4.0
    """When the turn starts."""
    turn_duration_s: float = 2.0
    """How long it turns."""
    turn_rate_radps: float = 0.4
    """Heading rate while turning, rad/s."""
    stop_s: float = 7.0
    """When the speed starts ramping back to 0."""


@dataclasses.dataclass
class PlanningConfig:
    """What a planner and a controller read: the gait, the planner, the controller and a velocity command.

    The run settings that are not planning (the ground, the simulation, a push) extend it in
    :class:`sims.settings.RunConfig`.
    """

    gait: GaitConfig = dataclasses.field(default_factory=GaitConfig)
    planner: PlannerConfig = dataclasses.field(default_factory=PlannerConfig)
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    command: CommandConfig = dataclasses.field(default_factory=CommandConfig)


MAX_STEPS = 2000
"""The most steps one run plans (about 1000 s of walking at Kajita's 0.5 s per step)."""

CHOICES = {
    "gait.exchange": (None, "timed", "energy"),
    "planner.solver": ("daqp", "quadprog", "osqp"),
    "planner.momentum_model": (None, "kinematic", "nominal"),
    "controller.kind": ("wbc", "pd", "ikpd"),
    "controller.solver": ("daqp", "proxqp", "quadprog", "osqp"),
}


def field_names(schema: type = PlanningConfig, prefix: str = "") -> list[str]:
    """All dotted key names of a configuration dataclass, for example ``gait.steps``."""
    names = []
    for name, kind in typing.get_type_hints(schema).items():
        if dataclasses.is_dataclass(kind):
            names += field_names(kind, prefix + name + ".")
        else:
            names.append(prefix + name)
    return names


def get_value(config: PlanningConfig, key: str):
    """The value of a dotted key."""
    section, name = key.split(".", 1)
    return getattr(getattr(config, section), name)


def momentum_model(config: PlanningConfig) -> str:
    """The legs' momentum model a run uses: ``planner.momentum_model``, or by planner when that is null.

    Kinematic with the placement planner (its ZMP tracks the reference within 3 mm p95 on the default walks,
    46 mm with the nominal gains); nominal with the MPC, whose replans every 0.1 s it made slower and,
    under a push, worse (docs/design.md).
    """
    p = config.planner
    if p.momentum_model is not None:
        return p.momentum_model
    return "kinematic" if p.kind == "placement" else "nominal"


def requirer(config):
    """``require(key, ok, what)``: raise :class:`ConfigError` naming ``key`` and its value unless ``ok``."""

    def require(key: str, ok: bool, what: str) -> None:
        if not ok:
            raise ConfigError(f"invalid value {get_value(config, key)!r} for {key}: {what}", key=key)

    return require


def validate_common(config, keys: list, choices: dict) -> None:
    """Every float among ``keys`` finite, every key of ``choices`` one of its allowed values."""
    require = requirer(config)
    for key in keys:
        value = get_value(config, key)
        if isinstance(value, float):
            require(key, math.isfinite(value), "must be a finite number")
    for key, allowed in choices.items():
        named = ", ".join(str(a) for a in allowed if a is not None) + (", or null" if None in allowed else "")
        require(key, get_value(config, key) in allowed, "must be one of " + named)


def _validate_gait(config: PlanningConfig, require) -> None:
    g = config.gait
    require("gait.steps", 0 <= g.steps <= MAX_STEPS, f"must be in [0, {MAX_STEPS}]")
    require("gait.step_length_m", abs(g.step_length_m) <= 1.0, "must be within [-1, 1] m")
    require("gait.step_width_m", g.step_width_m is None or 0.0 < g.step_width_m <= 1.0, "must be in (0, 1] m")
    require("gait.turn_per_step_rad", abs(g.turn_per_step_rad) <= math.pi / 2, "must be within [-pi/2, pi/2]")
    require("gait.single_support_s", 0.05 <= g.single_support_s <= 5.0, "must be in [0.05, 5] s")
    require("gait.double_support_s", 0.0 <= g.double_support_s <= 5.0, "must be in [0, 5] s")
    require("gait.swing_horizontal_fraction", 0.5 <= g.swing_horizontal_fraction <= 1.0, "must be in [0.5, 1]")
    require("gait.swing_height_m", 0.0 < g.swing_height_m <= 0.3, "must be in (0, 0.3] m")
    require("gait.lateral_alpha", 0.0 < g.lateral_alpha < 1.0, "alpha must be in (0, 1)")
    require("gait.lateral_beta", 0.0 <= g.lateral_beta < 1.0, "beta must be in [0, 1)")
    require("gait.energy_gain", g.energy_gain >= 0.0, "k_E must be >= 0")
    require("gait.com_height_m", g.com_height_m is None or g.com_height_m > 0.0, "zc must be > 0 m")


def _validate_planner(config: PlanningConfig, require) -> None:
    p = config.planner
    require("planner.placement_weight_position", p.placement_weight_position >= 0.0, "must be >= 0")
    require("planner.placement_weight_velocity", p.placement_weight_velocity >= 0.0, "must be >= 0")
    require(
        "planner.placement_weight_velocity",
        p.placement_weight_position + p.placement_weight_velocity > 0.0,
        "the weights a and b of eq. 42 must not both be 0",
    )
    require("planner.initial_stand_s", p.initial_stand_s >= 0.0, "must be >= 0 s")
    require("planner.final_stand_s", p.final_stand_s >= 0.0, "must be >= 0 s")
    require(
        "planner.trunk_pitch_share",
        p.trunk_pitch_share is None or 0.0 <= p.trunk_pitch_share < 1.0,
        "must be in [0, 1), or null (automatic)",
    )
    require("planner.friction_demand_target", 0.0 < p.friction_demand_target <= 1.0, "must be in (0, 1]")
    require("planner.touchdown_height_m", -0.001 <= p.touchdown_height_m <= 0.05, "must be in [-0.001, 0.05] m")
    require("planner.invariant_pitch_rad", 0.0 < p.invariant_pitch_rad <= 0.5, "theta_p^d must be in (0, 0.5] rad")
    require(
        "planner.invariant_x0_m", p.invariant_x0_m is None or 0.0 < p.invariant_x0_m <= 1.0, "x0 must be in (0, 1] m"
    )
    require(
        "planner.invariant_y0_m", p.invariant_y0_m is None or 0.0 < p.invariant_y0_m <= 1.0, "y0 must be in (0, 1] m"
    )
    require(
        "planner.invariant_knee_rad",
        p.invariant_knee_rad is None or 0.0 < p.invariant_knee_rad < math.pi / 2,
        "q_k^d must be in (0, pi/2) rad",
    )
    require(
        "planner.invariant_swing_bend_rad",
        p.invariant_swing_bend_rad is None or 0.0 <= p.invariant_swing_bend_rad <= 1.5,
        "must be in [0, 1.5] rad",
    )
    require("planner.invariant_energy_gain", 0.0 <= p.invariant_energy_gain <= 1.0, "must be in [0, 1]")
    require("planner.invariant_turn_gain", 0.0 <= p.invariant_turn_gain <= 5.0, "must be in [0, 5]")
    require("planner.invariant_turn_rate_gain_s", 0.0 <= p.invariant_turn_rate_gain_s <= 1.0, "must be in [0, 1] s")
    require("planner.invariant_start_lean", 0.0 <= p.invariant_start_lean <= 1.0, "must be in [0, 1] (times x0)")
    require("planner.alip_heading_gain", 0.0 <= p.alip_heading_gain <= 1.0, "must be in [0, 1]")
    require(
        "planner.momentum_model",
        p.momentum_model != "kinematic" or p.kind == "placement",
        "kinematic needs planner.kind=placement (with the MPC's replans it was measured worse: docs/design.md)",
    )


def _validate_controller(config: PlanningConfig, require) -> None:
    c = config.controller
    require("controller.period_s", 2e-5 <= c.period_s <= 0.05, "must be in [2e-5, 0.05] s")
    require("controller.mu", c.mu > 0.0, "mu must be > 0")
    require("controller.max_failed_ticks", c.max_failed_ticks >= 0, "must be >= 0")
    require("controller.joint_kp", c.joint_kp >= 0.0, "must be >= 0")
    require("controller.joint_kd", c.joint_kd >= 0.0, "must be >= 0")
    require("controller.servo_kp", c.servo_kp >= 0.0, "must be >= 0")
    require("controller.servo_kd", c.servo_kd >= 0.0, "must be >= 0")
    require("controller.knee_min_rad", c.knee_min_rad >= 0.0, "must be >= 0 rad")
    for name in ("com_kp", "com_kd", "base_kp", "base_kd", "swing_kp", "swing_kd", "posture_kp", "posture_kd"):
        require("controller." + name, getattr(c, name) >= 0.0, "must be >= 0")
    for name in ("momentum_kd", "contact_gain", "f_min_N", "weight_zmp", "weight_momentum", "weight_posture"):
        require("controller." + name, getattr(c, name) >= 0.0, "must be >= 0")
    for name in ("knee_kp", "knee_kd"):
        require("controller." + name, getattr(c, name) >= 0.0, "must be >= 0")
    for name in ("weight_com", "weight_base", "weight_base_tilt", "weight_swing", "weight_force", "weight_knee"):
        require("controller." + name, getattr(c, name) > 0.0, "must be > 0")


def _validate_command(config: PlanningConfig, require) -> None:
    c = config.command
    require("command.speed_mps", 0.0 <= c.speed_mps <= 1.0, "must be in [0, 1] m/s")
    require("command.start_s", c.start_s >= 0.2, "must be >= 0.2 s (the initial weight shift)")
    require("command.ramp_s", c.ramp_s >= 0.0, "must be >= 0 s")
    require("command.turn_duration_s", c.turn_duration_s >= 0.0, "must be >= 0 s")
    require("command.turn_rate_radps", abs(c.turn_rate_radps) <= 1.0, "must be within +-1 rad/s")
    require("command.stop_s", c.stop_s >= c.start_s + c.ramp_s, "must be >= command.start_s + command.ramp_s")
    kind = config.planner.kind
    require("command.enabled", not c.enabled or kind in ("placement", "mpc"), "needs planner.kind placement or mpc")


def validate_planning(config: PlanningConfig) -> None:
    """Raise :class:`ConfigError` naming the first planning key whose value is out of range.

    The planner of ``planner.kind`` then checks what it alone needs (:meth:`Planner.check_config`).
    """
    validate_common(config, field_names(), CHOICES)
    require = requirer(config)
    for check in (_validate_gait, _validate_planner, _validate_controller, _validate_command):
        check(config, require)
    from drake_lipm.planners.registry import planner_class

    planner_class(config.planner.kind).check_config(config)  # an unknown kind is a ConfigError naming the known


def normalize_config(config: PlanningConfig) -> PlanningConfig:
    """The configuration with deprecated keys turned into their replacements (a warning for each).

    ``gait.exchange=energy`` becomes ``planner.kind=energy``, and ``gait.exchange=timed`` turns an energy planner
    back into ``placement`` (the old meaning of ``timed``); ``gait.exchange`` is then null.
    """
    exchange = config.gait.exchange
    if exchange is None:
        return config
    warnings.warn(
        DeprecatedKeyWarning(
            f"gait.exchange={exchange} is deprecated and will be removed in the next release: "
            + ("use planner.kind=energy" if exchange == "energy" else "use planner.kind=placement (or mpc)")
        ),
        stacklevel=2,
    )
    gait = dataclasses.replace(config.gait, exchange=None)
    kind = "energy" if exchange == "energy" else ("placement" if config.planner.kind == "energy" else None)
    planner = dataclasses.replace(config.planner, kind=kind) if kind else config.planner
    return dataclasses.replace(config, gait=gait, planner=planner)
