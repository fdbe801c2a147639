"""Razavi et al.'s M_P-invariant gait as a planner (``planner.kind=invariant``; §III-C and §III-D).

The gait's parameters P = (theta_p^d, x0, y0, q_k^d) (Proposition 18) are ``planner.invariant_*`` keys. Each tick
works in the paper's frame Y: centred at the stance foot's contact point, rotated by the torso's yaw, right-handed
for a right stance foot and mirrored (y -> -y) for a left one (Remark 22), so that in both the robot's midline is
at +y. H is the hip point, the base body's origin. The references ask the whole-body controller, in its posture
mode (:data:`drake_lipm.planners.references.TASK_POSTURE`), for:

* posture control by the stance leg (y1 of §III-D): torso roll 0, pitch theta_p^d, stance knee q_k^d;
* foot placement by the swing leg (y2): the swing foot driven from where it lifted off to (x0, y0) beyond where
  H will be at impact (so r_FH = (-x0, -y0) then, Proposition 18 (ii)): H's x at impact is x0 by the definition
  of the step's end, its y is predicted by the 3D LIP from the present state and re-predicted every tick. The
  foot arrives at rest on the ground rather than moving with H (the paper's x_FH_dot = 0): a point foot landing
  at the hip's speed slid 9 mm in every stance. The landing velocity is still a function of H's, so the step
  still ends on a manifold parametrized by (alpha, gamma, theta_y_dot, v). The swing knee at q_k^d plus a
  clearance bend b sin^2 that is largest mid-way and gone before impact (the paper bends it in the first half
  only; a smooth bump keeps the knee's acceleration bounded). Both settle by ``SETTLE_SHARE`` of the step: a knee
  still bending at impact lands off M_P, and the stance knee straightening under load then pumps energy into the
  walk (measured: +1.4 to +2.2 J a step, and a period-2 divergence). The step's progress is the hip's,
  s = (x + x0) / (2 x0) of H's x in Y from lift-off: the controllers depend on neither time nor theta_y (Cor. 19);
* the energy (not in the paper, whose P is fixed; ``planner.invariant_energy_gain``): at each impact the torso's
  pitch for the next step is theta_p^d plus the lean that removes a share of the error of the CoM's sagittal
  orbital energy E_x (:func:`drake_lipm.lipm.invariance.energy_feedback_offset`, the target the synchronized LIP
  step of ``gait.single_support_s``), reached by ``LEAN_SHARE`` of the step; on the target orbit the lean is 0;
* the heading (not in the paper, whose theta_y is neutral, Proposition 23; ``planner.invariant_turn_gain``): at each
  impact the step's placement offset (x0, y0) is turned about H by the gain times the walk's heading change over
  the last stride, plus ``planner.invariant_turn_rate_gain_s`` times the sum of the last two impacts' yaw rates
  (:meth:`InvariantPlanner._step_turn`); on a straight walk the turn is 0;
* the support exchange when the swing foot's contact point reaches the ground (the switching surface z_F = 0,
  ``planner.touchdown_height_m``) after half the step, not at a time: the stance and swing legs swap there.

The walk starts at rest (scenario ``invariant``) on one foot, the other lifted, H offset from the stance foot by
``planner.invariant_start_lean`` (x0, y0), the torso at theta_p^d (:func:`start_positions`, inverse kinematics). After
``gait.steps`` steps the run ends (walking; this gait has no stop). A step that has not landed after
``MAX_STEP_FACTOR`` times the LIP's time constant fails the run.

Every impact's restricted section coordinates (alpha, gamma, theta_y_dot, v) of Proposition 14 are recorded
(:attr:`InvariantPlanner.sections`), just before the impact, in the frame Y of the stance foot that is ending.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.config import PlanningConfig
from drake_lipm.errors import ConfigError, StateNotFinite
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.footsteps import Footstep
from drake_lipm.lipm.invariance import (
    energy_feedback_offset,
    from_frame_y,
    restricted_coordinates,
    synchronized_sagittal_energy,
    to_frame_y,
)
from drake_lipm.planners import references as refs
from drake_lipm.planners.base import Planner, RunState
from drake_lipm.robot.description import RobotDescription, knee_of_each_leg, make_model_plant, nominal_positions

SIDES = ("left", "right")
X0_PER_Y0 = 0.87
"""Default x0 over y0: below 1, as the 3D LIP's self-synchronization needs (eq. 9: |lambda| < 1 iff y0 > x0, which
:mod:`drake_lipm.lipm.invariance` tests), close to it for the longest steps (0.087 m on the 9-DOF biped)."""
MAX_STEP_FACTOR = 6.0
"""A step that has not landed after this many LIP time constants sqrt(z0 / g) fails the run."""
SETTLE_SHARE = 0.8
"""Share of the step by which the swing foot's offset and knee have reached their impact values (then held)."""
EARLY_SHARE = 0.5
"""Share of the step after which a swing foot on the ground is an impact (the paper's switching surface)."""
AIRBORNE_SHARE = 0.25
"""A swing foot must have risen this share of ``gait.swing_height_m`` before its contact is an impact (a robot
on the ground with both feet took a "step" every tick without it)."""
MAX_LEAN_STEP_RAD = 0.05
"""The energy feedback moves the torso's pitch at most this far from one step to the next (from rest, the first
lean of 0.14 rad in half a step made the stance foot slide: friction ratio 3.3)."""
LEAN_SHARE = 0.5
"""Share of the step over which the torso moves (smoothly) to the step's pitch."""
MAX_LEAN_CHANGE_RAD = 0.2
"""The energy feedback moves the torso's pitch at most this far from theta_p^d."""
MAX_TURN_RAD = 0.1
"""The turn feedback turns a step's placement at most this far about the hip point."""
MIN_LEAN_LEVER_M = 0.005
"""A robot whose torso's lean moves its CoM less than this per rad cannot regulate its energy by leaning."""


@dataclasses.dataclass(frozen=True)
class InvariantSettings:
    """The gait's parameters P and what follows from them for this robot (lengths in m, angles in rad)."""

    pitch_rad: float
    """theta_p^d: the torso's pitch (positive leans forward)."""
    x0_m: float
    y0_m: float
    knee_rad: float
    """q_k^d: the knee angle of both legs at impact."""
    swing_bend_rad: float
    """Extra swing-knee bend at mid-step, for clearance."""
    swing_height_m: float
    """The swing foot's height above the ground at rest (``gait.swing_height_m``)."""
    start_lean_m: float
    """H ahead of the feet at rest."""
    z0_m: float
    """H's height at impact (Proposition 18, z0 = sqrt(r1^2 - x0^2 - y0^2))."""
    max_step_s: float
    energy_gain: float = 0.0
    """Share of the sagittal energy error removed per step (``planner.invariant_energy_gain``)."""
    energy_target_jpkg: float = 0.0
    """E_x* of the synchronized 3D LIP step of duration gait.single_support_s, J/kg."""
    lean_m_per_rad: float = 0.0
    """How far the CoM moves forward per rad of torso pitch (the base and what is welded to it), m/rad."""
    turn_gain: float = 0.0
    """The placement's turn per rad of the heading change over the last stride (``planner.invariant_turn_gain``)."""
    turn_rate_gain_s: float = 0.0
    """The placement's turn per rad/s of the sum of the last two impacts' yaw rates (``invariant_turn_rate_gain_s``)."""

    @property
    def omega(self) -> float:
        """The 3D LIP's omega = sqrt(g / z0), 1/s."""
        return math.sqrt(GRAVITY_MPS2 / self.z0_m)


def _knee_legs(robot: RobotDescription):
    """(mean nominal knee angle, thigh, shank) from the model at the nominal posture; ConfigError without knees."""
    if not robot.knee_joints:
        raise ConfigError(
            f"planner.kind=invariant needs knee joints (sidecar knee_joints), and {robot.name} lists none",
            key="planner.kind",
        )
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_positions(plant, model, robot))
    thighs, shanks = [], []
    for side, knee in knee_of_each_leg(plant, model, robot).items():
        p_knee = knee.frame_on_child().CalcPoseInWorld(context).translation()
        joints = [plant.get_joint(i) for i in plant.GetJointIndices(model)]
        hip = next(j for j in joints if j.child_body() == knee.parent_body())
        p_hip = hip.frame_on_child().CalcPoseInWorld(context).translation()
        p_foot = plant.GetFrameByName(robot.feet[side].sole_frame, model).CalcPoseInWorld(context).translation()
        thighs.append(float(np.linalg.norm(p_knee - p_hip)))
        shanks.append(float(np.linalg.norm(p_foot - p_knee)))
    knee = float(np.mean([robot.nominal_posture[n] for n in robot.knee_joints]))
    base = plant.GetBodyByName(robot.base_body, model).EvalPoseInWorld(context).translation()
    return knee, float(np.mean(thighs)), float(np.mean(shanks)), float(base[2])


def _lean_lever_m(robot: RobotDescription) -> float:
    """CoM displacement per rad of the torso's pitch about H, the legs held, m/rad.

    The base and the bodies welded to it move: their mass share times their CoM's height above H.
    """
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName(robot.base_body, model)
    mass, moment = 0.0, 0.0
    for body in plant.GetBodiesWeldedTo(base):
        if body.model_instance() != model:
            continue
        m = body.default_mass()
        com_in_base = base.body_frame().CalcPose(context, body.body_frame()).multiply(body.default_com())
        mass, moment = mass + m, moment + m * float(com_in_base[2])
    total = plant.CalcTotalMass(context, [model])
    return moment / total if total > 0.0 else 0.0


def invariant_settings(robot: RobotDescription, config: PlanningConfig) -> InvariantSettings:
    """P for this robot: the ``planner.invariant_*`` keys, nulls derived from the robot; ConfigError if out of reach."""
    p = config.planner
    nominal_knee, thigh, shank, hip_height = _knee_legs(robot)
    knee = p.invariant_knee_rad if p.invariant_knee_rad is not None else nominal_knee
    y0 = p.invariant_y0_m if p.invariant_y0_m is not None else 0.5 * robot.nominal_step_width_m
    x0 = p.invariant_x0_m if p.invariant_x0_m is not None else X0_PER_Y0 * y0

    def leg(q):
        return math.sqrt(thigh * thigh + shank * shank + 2.0 * thigh * shank * math.cos(q))

    length = leg(knee)
    z0_sq = length * length - x0 * x0 - y0 * y0 + (hip_height - leg(nominal_knee)) ** 2
    if z0_sq <= (0.5 * length) ** 2:
        raise ConfigError(
            f"invalid value {x0!r} for planner.invariant_x0_m: with y0 = {y0:.3f} m and the knee at {knee:.3f} rad "
            f"the {robot.name}'s leg ({length:.3f} m) cannot reach the foot placement (x0, y0)",
            key="planner.invariant_x0_m",
        )
    if p.invariant_swing_bend_rad is not None:
        bend = p.invariant_swing_bend_rad
    else:  # the bend that shortens the leg by gait.swing_height_m (law of cosines, eq. 20)
        target = max(length - config.gait.swing_height_m, 0.3 * length)
        cos_q = (target * target - thigh * thigh - shank * shank) / (2.0 * thigh * shank)
        bend = math.acos(max(-1.0, min(1.0, cos_q))) - knee
    z0 = math.sqrt(z0_sq)
    lever = _lean_lever_m(robot) if p.invariant_energy_gain > 0.0 else 0.0
    if p.invariant_energy_gain > 0.0 and abs(lever) < MIN_LEAN_LEVER_M:
        raise ConfigError(
            f"invalid value {p.invariant_energy_gain!r} for planner.invariant_energy_gain: leaning {robot.name}'s "
            f"torso moves its CoM {lever * 1000:.1f} mm per rad, too little to regulate the walk's energy (set 0)",
            key="planner.invariant_energy_gain",
        )
    omega = math.sqrt(GRAVITY_MPS2 / z0)
    return InvariantSettings(
        pitch_rad=p.invariant_pitch_rad,
        x0_m=x0,
        y0_m=y0,
        knee_rad=knee,
        swing_bend_rad=bend,
        swing_height_m=config.gait.swing_height_m,
        start_lean_m=p.invariant_start_lean * x0,
        z0_m=z0,
        max_step_s=MAX_STEP_FACTOR * math.sqrt(z0 / GRAVITY_MPS2),
        energy_gain=p.invariant_energy_gain,
        energy_target_jpkg=synchronized_sagittal_energy(x0, omega, config.gait.single_support_s),
        lean_m_per_rad=lever,
        turn_gain=p.invariant_turn_gain,
        turn_rate_gain_s=p.invariant_turn_rate_gain_s,
    )


def start_positions(robot: RobotDescription, settings: InvariantSettings, stance: str = "right") -> np.ndarray:
    """Generalized positions at rest: on the ``stance`` foot, H just ahead of it, the other foot lifted behind.

    From rest the 3D LIP falls away from the stance foot along the hip's offset from it (x and y both grow as
    cosh(omega t)), so the offset is along (x0, y0): ``start_lean`` x0 ahead and ``start_lean`` y0 toward the
    midline. Falling from near the top, the pendulum reaches the switching surface with x_dot y_dot close to
    omega^2 x0 y0, the synchronized gait's (L of Definition 7 near 0, Proposition 8), and with the energy
    omega^2 r0^2 / 2 > omega^2 x0 y0 that eq. 9 needs.
    Inverse kinematics (pydrake): the stance foot where the nominal posture puts it (a sole flat), the base at the
    pitch theta_p^d, the knees at q_k^d, the swing foot ``gait.swing_height_m`` up, start_lean_m behind H and y0 to
    its side.
    """
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    from drake_lipm.robot.momentum import nominal_model

    plant, model, context = nominal_model(robot)
    world = plant.world_frame()
    base = plant.GetBodyByName(robot.base_body, model)
    swing = "left" if stance == "right" else "right"
    frames = {side: plant.GetFrameByName(f.sole_frame, model) for side, f in robot.feet.items()}
    poses = {side: frame.CalcPoseInWorld(context) for side, frame in frames.items()}
    p_stance = poses[stance].translation()
    inward = 1.0 if stance == "right" else -1.0  # the midline is +y of a right foot
    share = settings.start_lean_m / settings.x0_m
    hip = p_stance + np.array([settings.start_lean_m, inward * share * settings.y0_m, 0.0])
    p_swing = hip + np.array([-settings.start_lean_m, inward * settings.y0_m, 0.0])
    p_swing[2] = p_stance[2] + settings.swing_height_m
    ik = InverseKinematics(plant, with_joint_limits=True)
    ik.AddPositionConstraint(frames[stance], np.zeros(3), world, p_stance, p_stance)
    ik.AddPositionConstraint(frames[swing], np.zeros(3), world, p_swing, p_swing)
    if not robot.point_feet or plant.num_velocities() == 18:  # soles, or feet on ankles: flat
        for side in (stance, swing):
            ik.AddOrientationConstraint(world, poses[side].rotation(), frames[side], RotationMatrix(), 0.0)
    tilt = RotationMatrix(RollPitchYaw(0.0, settings.pitch_rad, 0.0))
    ik.AddOrientationConstraint(world, tilt, base.body_frame(), RotationMatrix(), 0.0)
    ik.AddPositionConstraint(base.body_frame(), np.zeros(3), world, hip, hip + np.array([0.0, 0.0, 10.0]))
    prog, q = ik.get_mutable_prog(), ik.q()
    knee = knee_of_each_leg(plant, model, robot).get(stance)
    if knee is not None:
        prog.AddBoundingBoxConstraint(settings.knee_rad, settings.knee_rad, q[knee.position_start()])
    plant.SetFreeBodyPose(
        context, base, RigidTransform(tilt, base.EvalPoseInWorld(context).translation() + hip - p_stance * [1, 1, 0])
    )
    prog.SetInitialGuess(q, plant.GetPositions(context))
    result = Solve(prog)
    if not result.is_success():
        raise ConfigError(
            f"invalid value {settings.start_lean_m / settings.x0_m!r} for planner.invariant_start_lean: {robot.name} "
            "cannot stand on one foot with its hip that far ahead of it",
            key="planner.invariant_start_lean",
        )
    return result.GetSolution(q)


@dataclasses.dataclass
class Section:
    """One impact: the restricted section coordinates (Proposition 14) just before it, and the full state."""

    t_s: float
    step: int
    stance: str
    """The stance foot whose step ends here."""
    alpha: float
    gamma: float
    yaw_rate: float
    v: float
    energy_jpkg: float = float("nan")
    """E_x of the CoM about the stance foot at the step's start (J/kg; the energy feedback's input)."""
    pitch_rad: float = float("nan")
    """The torso pitch the step asked for (theta_p^d plus the energy feedback's lean)."""


@dataclasses.dataclass
class InvariantRunState(RunState):
    """What changes while the robot walks (kept in the planner's Context)."""

    stance: str
    footsteps: list
    mode: str = "walk"
    """``walk`` or ``done`` (gait.steps steps taken)."""
    step_start_s: float = 0.0
    s_lift: float = 0.0
    """The step's progress s at lift-off (0 on the invariant gait; more at the start from rest)."""
    lift_offset: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    """The swing foot's horizontal offset from the stance foot in Y at lift-off."""
    steps_taken: int = 0
    pitch_rad: float = 0.0
    """This step's torso pitch: theta_p^d plus the energy feedback's lean, reached by LEAN_SHARE of the step."""
    pitch_from_rad: float = float("nan")
    """The torso pitch the step began from (the last step's)."""
    energy_jpkg: float = float("nan")
    """E_x of the CoM about the stance foot at this step's start (in Y, J/kg)."""
    airborne: bool = False
    """Whether the swing foot has been off the ground (AIRBORNE_SHARE of the swing height) in this step."""
    last_tick: tuple | None = None
    """(t, swing foot's height, H from the stance foot, H's velocity, yaw, yaw rate) at the last tick of the step."""
    turn_rad: float = 0.0
    """This step's turn of the placement about the hip point (world, positive counter-clockwise): the turn feedback."""
    impact_yaws: list = dataclasses.field(default_factory=list)
    """The torso's yaw at every impact (interpolated to the switching surface; the turn feedback's input), rad."""
    impact_yaw_rates: list = dataclasses.field(default_factory=list)
    """The torso's yaw rate at every impact (world, interpolated like the yaws; the turn feedback's), rad/s."""
    sections: list = dataclasses.field(default_factory=list)
    events: list = dataclasses.field(default_factory=list)
    """(t_s, kind, side, footstep index) of every lift-off and touchdown."""


SECTION_COORDINATES = ("alpha", "gamma", "yaw_rate", "v")
SETTLED_CHANGE = 1e-3
"""A section coordinate has settled from the impact on which its change from the same foot's last impact stays below
this (rad, m^2/s^2, rad/s, m/s)."""


def section_change(before: Section, after: Section) -> float:
    """The largest change of (alpha, gamma, theta_y_dot, v) from one section to another (rad, m^2/s^2, rad/s, m/s)."""
    return max(abs(getattr(after, k) - getattr(before, k)) for k in SECTION_COORDINATES)


def settled_steps(sections: list, tolerance: float = SETTLED_CHANGE) -> dict:
    """Per coordinate, the step from which its change from the same foot's last impact stays below ``tolerance``.

    To the walk's end; None if the last change is not below it, or with fewer than three sections.
    """
    out = {}
    for k in SECTION_COORDINATES:
        settled = None
        for i in range(len(sections) - 1, 1, -1):
            if abs(getattr(sections[i], k) - getattr(sections[i - 2], k)) >= tolerance:
                break
            settled = sections[i].step
        out[k] = settled
    return out


def _smooth(u: float) -> tuple:
    """(sigma, d sigma / du) of the smoothstep 3 u^2 - 2 u^3 on [0, 1]."""
    u = min(1.0, max(0.0, u))
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u)


class InvariantPlanner(Planner):
    """Razavi et al.'s M_P-invariant gait (see the module text)."""

    kind = "invariant"
    foot_types = ("sole", "point")
    initial_stances = 1
    """The walk starts on one foot: footstep 0 is its stance, every later one a step."""
    RUN_STATE = InvariantRunState
    """The run state's class (a subclass's gait may keep more)."""
    NO_TURN = "has no direction control (its heading is neutrally stable, Proposition 23)"
    """Why the gait refuses ``gait.turn_per_step_rad``."""

    @classmethod
    def check_config(cls, config: PlanningConfig) -> None:
        """The gait walks straight ahead in its own frame and takes no velocity command (ConfigError otherwise)."""
        if config.gait.turn_per_step_rad != 0.0:
            raise ConfigError(
                f"invalid value {config.gait.turn_per_step_rad!r} for gait.turn_per_step_rad: planner.kind={cls.kind} "
                f"{cls.NO_TURN}",
                key="gait.turn_per_step_rad",
            )
        if config.command.enabled:
            raise ConfigError(
                f"invalid value True for command.enabled: planner.kind={cls.kind} takes no velocity command"
            )

    def __init__(self, robot: RobotDescription, config: PlanningConfig):
        super().__init__(robot, config)
        self.settings = invariant_settings(robot, config)
        self.plant, self.model = make_model_plant(robot)
        self.context = self.plant.CreateDefaultContext()
        self.nq = self.plant.num_positions()
        self._base = self.plant.GetBodyByName(robot.base_body, self.model)
        self._soles = {s: self.plant.GetFrameByName(f.sole_frame, self.model) for s, f in robot.feet.items()}
        first = "right"  # the first stance foot: the left lifts off first, as in the paper's Fig. 5
        self.start_q = self._start_positions(first)
        self.plant.SetPositions(self.context, self.start_q)
        feet = {s: self._contact_point(s) for s in SIDES}
        footsteps = [self._footstep(0, first, feet[first], None)]
        self.declare_run_state(self.RUN_STATE(stance=first, footsteps=footsteps))
        self._steps_wanted = config.gait.steps
        # the first tick's references, from the state at rest (the controller's first tick reads these)
        self.plant.SetVelocities(self.context, np.zeros(self.plant.num_velocities()))
        start = self.RUN_STATE(stance=first, footsteps=list(footsteps))
        self._begin_step(start, 0.0, first)
        out = self._references(start, 0.0)
        self.declare_ports(self.nq + self.plant.num_velocities(), out, config.controller.period_s, self._update)

    def _start_positions(self, stance: str) -> np.ndarray:
        """The start at rest on ``stance`` (:func:`start_positions`)."""
        return start_positions(self.robot, self.settings, stance)

    # ---------------------------------------------------------------- the run pipeline's read-outs
    def initial_positions(self) -> np.ndarray:
        """The start at rest (:func:`start_positions`)."""
        return self.start_q

    @property
    def footsteps(self) -> list:
        """The stance foot at rest, then one per impact (the swing foot's target (x0, y0) from H when it landed)."""
        return self.last_run_state.footsteps

    @property
    def sections(self) -> list:
        """The :class:`Section` of every impact of the last run."""
        return self.last_run_state.sections

    @property
    def events(self) -> list:
        """(t_s, kind, side, footstep index) of every lift-off and touchdown of the last run."""
        return self.last_run_state.events

    @property
    def steps_planned(self) -> int:
        """Steps to take (``gait.steps``)."""
        return self._steps_wanted

    @property
    def finished(self) -> bool:
        """True once the steps are taken: the run ends there."""
        return self.last_run_state.mode == "done"

    @property
    def duration_s(self) -> float:
        """The longest the run may take: every step at MAX_STEP_FACTOR LIP time constants (it ends at the last step)."""
        return self._steps_wanted * self.settings.max_step_s + 0.5

    def report(self) -> dict:
        """P as used, and the last impacts' section coordinates."""
        s = self.settings
        out = {
            "invariant_pitch_rad": s.pitch_rad,
            "invariant_x0_m": s.x0_m,
            "invariant_y0_m": s.y0_m,
            "invariant_knee_rad": s.knee_rad,
            "invariant_swing_bend_rad": s.swing_bend_rad,
            "invariant_z0_m": s.z0_m,
        }
        sections = self.sections
        out["energy_gain"] = s.energy_gain
        out["energy_target_jpkg"] = s.energy_target_jpkg
        out["lean_m_per_rad"] = s.lean_m_per_rad
        out["turn_gain"] = s.turn_gain
        out["turn_rate_gain_s"] = s.turn_rate_gain_s
        if len(sections) >= 2:
            out["section_last"] = dataclasses.asdict(sections[-1])
            out["section_change_last"] = section_change(sections[-2], sections[-1])
        if len(sections) >= 3:  # from the last impact of the same foot (the paper's Fig. 5 shows one foot's)
            out["section_change_same_foot_last"] = section_change(sections[-3], sections[-1])
        by_coordinate = settled_steps(sections)
        out["section_settled_step_by_coordinate"] = by_coordinate
        out["section_settled_step"] = None if None in by_coordinate.values() else max(by_coordinate.values())
        return out

    MEMORY = ("pitch_rad", "pitch_from_rad", "turn_rad", "lift_offset_x_m", "lift_offset_y_m", "s_lift",
              "previous_impact_yaw_rad", "last_impact_yaw_rad", "last_impact_yaw_rate_radps")  # fmt: skip
    """What :meth:`section_memory` reports, in order: the step's torso pitch and the one it ramps from, the
    placement's turn, the swing foot's lift-off offset and progress (decided at the impact, used until
    SETTLE_SHARE), the torso's yaw at the last two impacts relative to now and its yaw rate at the last one (the
    turn feedback's inputs)."""

    def section_memory(self, context, yaw_rad: float) -> np.ndarray:
        """The step's decisions and the stored headings (:data:`MEMORY`) in ``context``'s run state."""
        st = self.run_state(context)
        yaws = [math.remainder(y - yaw_rad, 2.0 * math.pi) for y in st.impact_yaws[-2:]]
        yaws = [0.0] * (2 - len(yaws)) + yaws
        rate = st.impact_yaw_rates[-1] if st.impact_yaw_rates else 0.0
        lift = st.lift_offset
        return np.array([st.pitch_rad, st.pitch_from_rad, st.turn_rad, lift[0], lift[1], st.s_lift, *yaws, rate])

    def set_section_memory(self, context, values, yaw_rad: float) -> None:
        """Write :data:`MEMORY` into ``context``'s run state (the stored headings relative to ``yaw_rad``)."""
        st = self.run_state(context)
        v = [float(x) for x in values]
        if len(v) != len(self.MEMORY):
            raise ValueError(f"section memory has {len(self.MEMORY)} entries, not {len(v)}")
        st.pitch_rad, st.pitch_from_rad, st.turn_rad = v[0], v[1], v[2]
        st.lift_offset = np.array(v[3:5])
        st.s_lift = v[5]
        if len(st.impact_yaws) >= 2:
            st.impact_yaws[-2:] = [yaw_rad + y for y in v[6:8]]
        if st.impact_yaw_rates:
            st.impact_yaw_rates[-1] = v[8]

    # ---------------------------------------------------------------- kinematics
    def _yaw(self) -> float:
        r = self._base.EvalPoseInWorld(self.context).rotation().matrix()
        return math.atan2(r[1, 0], r[0, 0])

    def _contact_point(self, side: str) -> np.ndarray:
        p = self._soles[side].CalcPoseInWorld(self.context).translation().copy()
        p[2] -= self.robot.foot_radius_m
        return p

    def _footstep(self, index: int, side: str, p, t) -> Footstep:
        pose = self._soles[side].CalcPoseInWorld(self.context).rotation().matrix()
        return Footstep(index, side, float(p[0]), float(p[1]), math.atan2(pose[1, 0], pose[0, 0]), t, None)

    # ---------------------------------------------------------------- the tick
    def _update(self, context, discrete_state):
        st = self.run_state(context)
        t = context.get_time()
        x = self.state_input.Eval(context)
        if not np.isfinite(x).all():  # Drake would stop the process on it
            raise StateNotFinite("the plant state is not finite (the simulation diverged)")
        self.plant.SetPositionsAndVelocities(self.context, x)
        if st.mode == "walk" and not st.events:  # the first tick: the other foot lifts off from rest
            self._begin_step(st, t, st.stance)
            st.events.append((t, "start", st.stance, 0))
        elif st.mode == "walk":
            self._check_impact(st, t, x)
            if t - st.step_start_s > self.settings.max_step_s and not st.failed_reason:
                late = self.settings.max_step_s
                st.failed_reason = (
                    f"step {st.steps_taken + 1} has not landed {late:.2f} s after it began (t = {t:.3f} s)"
                )
        discrete_state.get_mutable_vector(0).SetFromVector(self._references(st, t))

    def _hip(self):
        """(H's position, H's velocity, yaw, yaw rate) in the world."""
        pose = self._base.EvalPoseInWorld(self.context)
        velocity = self._base.EvalSpatialVelocityInWorld(self.context)
        r = pose.rotation().matrix()
        return pose.translation(), velocity.translational(), math.atan2(r[1, 0], r[0, 0]), velocity.rotational()[2]

    def _progress(self, st, hip, yaw: float) -> float:
        x, _ = to_frame_y(hip - self._contact_point(st.stance), yaw, st.stance)
        return (x + self.settings.x0_m) / (2.0 * self.settings.x0_m)

    def _check_impact(self, st: InvariantRunState, t: float, x) -> None:
        swing = "left" if st.stance == "right" else "right"
        hip, vel, yaw, yaw_rate = self._hip()
        s = self._progress(st, hip, yaw)
        u = (s - st.s_lift) / max(1e-6, 1.0 - st.s_lift)
        foot = self._contact_point(swing)
        now = (t, float(foot[2]), hip - self._contact_point(st.stance), vel, yaw, yaw_rate)
        before, st.last_tick = st.last_tick, now
        height = self.config.planner.touchdown_height_m
        st.airborne = st.airborne or foot[2] > height + AIRBORNE_SHARE * self.settings.swing_height_m
        if u < EARLY_SHARE or foot[2] > height or not st.airborne:
            return
        # the crossing of z_F = height between the last tick and this one, by linear interpolation: the section
        # is the surface's, not the tick's (at 0.5 m/s a tick moves H by 0.5 mm, alpha by about 4e-3 rad)
        f = 1.0
        if before is not None and before[1] > height:
            f = (before[1] - height) / (before[1] - float(foot[2]))
        at = [b + f * (n - b) for b, n in zip(before, now)] if before is not None else list(now)
        coordinates = restricted_coordinates(at[2], at[3], at[4], at[5], st.stance)
        st.impact_yaws.append(float(at[4]))
        st.impact_yaw_rates.append(float(at[5]))
        section = Section(float(at[0]), st.steps_taken + 1, st.stance, *coordinates, st.energy_jpkg, st.pitch_rad)
        target = np.array(from_frame_y((self.settings.x0_m, self.settings.y0_m), yaw, st.stance)) + hip[:2]
        self._land(st, t, swing, target, yaw, section)

    def _land(self, st: InvariantRunState, t: float, swing: str, target, yaw: float, section: Section) -> None:
        """An impact's bookkeeping, and the next step begins (or, after ``gait.steps``, the walk ends).

        The impact's section is kept, the stance footstep lifts off, the swing one lands on ``target``, and the
        events record both.
        """
        st.sections.append(section)
        index = len(st.footsteps)
        last = max(i for i, f in enumerate(st.footsteps) if f.side == st.stance)
        st.footsteps[last] = dataclasses.replace(st.footsteps[last], t_liftoff_s=t)
        st.footsteps.append(Footstep(index, swing, float(target[0]), float(target[1]), yaw, t, None))
        st.events.append((t, "touchdown", swing, index))
        st.events.append((t, "liftoff", st.stance, index - 1))
        st.steps_taken += 1
        if st.steps_taken >= self._steps_wanted:
            st.mode = "done"
            return
        self._begin_step(st, t, swing)

    def _begin_step(self, st: InvariantRunState, t: float, stance: str) -> None:
        """The support exchange: ``stance`` is the new stance foot, the other leg swings from where it is."""
        hip, _, yaw, _ = self._hip()
        st.stance, st.step_start_s, st.last_tick, st.airborne = stance, t, None, False
        st.s_lift = min(0.9, max(0.0, self._progress(st, hip, yaw)))
        swing = "left" if stance == "right" else "right"
        st.lift_offset = np.array(to_frame_y(self._contact_point(swing) - self._contact_point(stance), yaw, stance))
        before = st.pitch_rad if st.steps_taken > 0 else self.settings.pitch_rad
        st.pitch_rad, st.energy_jpkg = self._step_pitch(st, yaw)
        st.pitch_from_rad = before
        st.turn_rad = self._step_turn(st)

    def _step_turn(self, st: InvariantRunState) -> float:
        """The placement's turn about H for the step that begins (world, rad, counter-clockwise): the turn feedback.

        Not in the paper, whose heading theta_y is neutral (Proposition 23) and whose theta_y_dot settles only through
        the legs' coupling. With point feet nothing takes a moment about the vertical within a step: the walk's
        yaw momentum changes only at impacts, by where the new contact point is. The walk's heading change over the
        last stride is the torso's yaw from the impact two before to this one (over a stride the step's own yaw
        swing cancels), and the placement turns by ``turn_gain`` times it, toward the turn (measured on
        razavi_biped: turned against it, the turn decays more slowly than with none). To it comes
        ``turn_rate_gain_s`` times the sum of the torso's yaw rates at the last two impacts: the step's own yaw swing
        alternates in sign from foot to foot and cancels in the sum, which is twice the walk's turning rate there
        (measured on razavi_biped: with 0.2 s the rates' left-right asymmetry decays from step 24 instead of 29;
        with -0.2 s, from 32). 0 until three impacts exist.
        """
        cfg = self.settings
        if (cfg.turn_gain <= 0.0 and cfg.turn_rate_gain_s <= 0.0) or len(st.impact_yaws) < 3:
            return 0.0
        heading_change = math.remainder(st.impact_yaws[-1] - st.impact_yaws[-3], 2.0 * math.pi)
        turning = st.impact_yaw_rates[-1] + st.impact_yaw_rates[-2]
        turn = cfg.turn_gain * heading_change + cfg.turn_rate_gain_s * turning
        return min(MAX_TURN_RAD, max(-MAX_TURN_RAD, turn))

    def _step_pitch(self, st: InvariantRunState, yaw: float) -> tuple:
        """(torso pitch, E_x) for the step that begins.

        theta_p^d, plus from the first impact on the lean that removes ``energy_gain`` of E_x's error by the
        step's end (:func:`energy_feedback_offset`).
        """
        cfg = self.settings
        com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
        com_vel = self.plant.CalcCenterOfMassTranslationalVelocityInWorld(self.context)
        x, _ = to_frame_y(com - self._contact_point(st.stance), yaw, st.stance)
        xdot, _ = to_frame_y(com_vel, yaw, st.stance)
        w = cfg.omega
        energy = 0.5 * xdot * xdot - 0.5 * w * w * x * x
        if cfg.energy_gain <= 0.0 or st.steps_taken == 0:
            return cfg.pitch_rad, energy
        offset = energy_feedback_offset(energy, cfg.energy_target_jpkg, cfg.x0_m, w, cfg.energy_gain)
        change = min(MAX_LEAN_CHANGE_RAD, max(-MAX_LEAN_CHANGE_RAD, offset / cfg.lean_m_per_rad))
        last = st.pitch_rad
        pitch = min(last + MAX_LEAN_STEP_RAD, max(last - MAX_LEAN_STEP_RAD, cfg.pitch_rad + change))
        return pitch, energy

    def _predicted_y(self, x: float, y: float, xdot: float, ydot: float) -> float:
        """H's y in Y when its x reaches x0 (the impact), by the 3D LIP at z0 from the present state (eq. 1's flow).

        x(t) = a e^{wt} + b e^{-wt} = x0 is a quadratic in e^{wt}; without a root (the hip would not get there) the
        present y.
        """
        w = math.sqrt(GRAVITY_MPS2 / self.settings.z0_m)
        a, b = 0.5 * (x + xdot / w), 0.5 * (x - xdot / w)
        x0 = self.settings.x0_m
        disc = x0 * x0 - 4.0 * a * b
        if a <= 1e-9 or disc < 0.0:
            return y
        z = (x0 + math.sqrt(disc)) / (2.0 * a)
        if z < 1.0:
            return y
        t = math.log(z) / w
        return y * math.cosh(w * t) + ydot / w * math.sinh(w * t)

    def _pitch_reference(self, st: InvariantRunState, hip, vel, yaw: float) -> tuple:
        """(angle, rate, acceleration) of the torso's pitch: from the last step's to this one's by LEAN_SHARE."""
        span = max(1e-6, 1.0 - st.s_lift)
        u = (self._progress(st, hip, yaw) - st.s_lift) / span
        sigma, dsigma = _smooth(u / LEAN_SHARE)
        vx, _ = to_frame_y(vel, yaw, st.stance)
        du_dt = vx / (2.0 * self.settings.x0_m * span * LEAN_SHARE) if 0.0 <= u <= LEAN_SHARE else 0.0
        change = st.pitch_rad - st.pitch_from_rad
        return st.pitch_from_rad + sigma * change, dsigma * du_dt * change, 0.0

    def _references_at_rest(self, stance: str, pitch_rad: float) -> np.ndarray:
        out = refs.empty()
        out[refs.SLICES["task_mode"]] = refs.TASK_POSTURE
        out[refs.SLICES["base_pitch"]] = (pitch_rad, 0.0, 0.0)
        for side in SIDES:
            out[refs.SLICES[f"{side}_knee"]] = (self.settings.knee_rad, 0.0, 0.0)
        out[refs.SLICES[f"{stance}_stance"]] = 1.0
        return out

    def _references(self, st: InvariantRunState, t: float) -> np.ndarray:
        cfg = self.settings
        stance = st.stance
        swing = "left" if stance == "right" else "right"
        hip, vel, yaw, yaw_rate = self._hip()
        out = self._references_at_rest(stance, st.pitch_rad)
        out[refs.SLICES["base_pitch"]] = self._pitch_reference(st, hip, vel, yaw)
        com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
        out[refs.SLICES["com"]] = com  # not tracked in the posture mode: logged
        out[refs.SLICES["com_vel"]] = self.plant.CalcCenterOfMassTranslationalVelocityInWorld(self.context)
        out[refs.SLICES["base_yaw"]] = (yaw, yaw_rate, 0.0)  # theta_y free (Lemma 15): no yaw feedback
        out[refs.SLICES["phase"]] = 1 if stance == "left" else 2
        out[refs.SLICES["left_load_share"]] = 1.0 if stance == "left" else 0.0
        stance_point = self._contact_point(stance)
        out[refs.SLICES[f"{stance}_pos"]] = stance_point
        # the swing foot: from where it lifted off to (x0, y0) beyond where H will be at impact, reached by
        # SETTLE_SHARE of the step and then held, at rest on the ground's frame (module text)
        s = self._progress(st, hip, yaw)
        span = max(1e-6, 1.0 - st.s_lift)
        u = (s - st.s_lift) / span
        w = u / SETTLE_SHARE
        sigma, dsigma = _smooth(w)
        px, py = to_frame_y(hip - stance_point, yaw, stance)
        vx, vy = to_frame_y(vel, yaw, stance)
        dw_dt = vx / (2.0 * cfg.x0_m * span * SETTLE_SHARE) if 0.0 <= w <= 1.0 else 0.0
        turn = (1.0 if stance == "right" else -1.0) * st.turn_rad  # mirrored with Y
        c, s_ = math.cos(turn), math.sin(turn)
        reach = np.array([c * cfg.x0_m - s_ * cfg.y0_m, s_ * cfg.x0_m + c * cfg.y0_m])
        target = np.array([cfg.x0_m, self._predicted_y(px, py, vx, vy)]) + reach
        place = st.lift_offset + sigma * (target - st.lift_offset)
        rate = dsigma * dw_dt * (target - st.lift_offset)
        ox, oy = from_frame_y(place, yaw, stance)
        rx, ry = from_frame_y(rate, yaw, stance)
        foot = self._contact_point(swing)
        out[refs.SLICES[f"{swing}_pos"]] = (stance_point[0] + ox, stance_point[1] + oy, foot[2])
        out[refs.SLICES[f"{swing}_vel"]] = (rx, ry, 0.0)
        if st.mode == "walk":  # q_k^d + b sin^2(pi w): zero rate at both ends
            wc = min(1.0, max(0.0, w))
            b = cfg.swing_bend_rad
            out[refs.SLICES[f"{swing}_knee"]] = (
                cfg.knee_rad + b * math.sin(math.pi * wc) ** 2,
                b * math.pi * math.sin(2.0 * math.pi * wc) * dw_dt,
                2.0 * b * math.pi**2 * math.cos(2.0 * math.pi * wc) * dw_dt * dw_dt,
            )
        out[refs.SLICES[f"{swing}_yaw"]] = (yaw, yaw_rate, 0.0)
        out[refs.SLICES["zmp"]] = stance_point[:2]
        return out
