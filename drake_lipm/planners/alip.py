"""Timed point-foot steps placed by the angular-momentum LIP (``planner.kind=alip``).

A point-foot walk for robots whose legs carry much of their mass. On a point the CoM cannot be steered within a
step (the ground force passes through the contact), so the whole-body controller holds a posture, as in Razavi's
invariant gait (:mod:`drake_lipm.planners.invariant`, whose start, posture targets and read-outs this planner
shares): the torso at roll 0 and pitch ``planner.invariant_pitch_rad``, its yaw free (a point takes no moment about
the vertical), the stance knee at q_k^d. What differs is the swing foot and the step's end:

* each step lasts ``gait.single_support_s`` (T); the support exchange is the swing foot's touchdown, expected at T
  (from half the step on; a foot not down by T is lowered further, and a step not landed by ``LATE_FACTOR``
  LIP time constants after T fails the run);
* the swing foot is tracked in 3D (``references.TASK_POSTURE_HEIGHT``): up ``gait.swing_height_m`` and down by T,
  and horizontally from where it lifted off to the foothold;
* the foothold is re-planned every tick by the ALIP (:mod:`drake_lipm.lipm.alip`): the robot's angular momentum
  about the stance contact, measured on the multibody model, and the CoM's offset from it are predicted to T, and
  the foothold is where the next step, of the same T, ends on the periodic walk of ``gait.step_length_m`` steps
  ``gait.step_width_m`` apart (one-step-ahead deadbeat in L, per horizontal axis of the walk's heading). The
  momentum about the contact, unlike the CoM's velocity, is moved by the legs' swing only through the CoM's
  place, so the prediction holds on robots with heavy legs;
* the foothold keeps the swing foot on its own side (at least ``MIN_WIDTH_SHARE`` of the step width from the
  stance foot) and within ``MAX_REACH_SHARE`` of the leg's length of the hip;
* the heading (``planner.alip_heading_gain``): the swing's path bulges sideways by b sin^2(pi u), which turns the
  robot by b / :func:`bump_per_turn_m` (the legs' geometric phase: on a point nothing else turns it), b chosen at
  each exchange to turn back a share of the torso's mean yaw error over the last two touchdowns.

Footsteps, events and the impacts' section coordinates are kept as by the invariant gait (a return map reads them).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.errors import ConfigError
from drake_lipm.lipm import alip
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.invariance import restricted_coordinates
from drake_lipm.planners import references as refs
from drake_lipm.planners.invariant import InvariantPlanner, InvariantRunState, Section, _knee_legs, _smooth

EARLY_SHARE = 0.5
"""Share of T after which a swing foot on the ground is a touchdown."""
HORIZONTAL_SHARE = 0.85
"""Share of T by which the swing foot has reached the foothold horizontally (then it follows its re-plans)."""
LATE_FACTOR = 3.0
"""A step not landed this many LIP time constants after T fails the run."""
PUSH_DOWN_M = 0.01
"""How far below the ground the swing foot is asked to go after T (at ``PUSH_DOWN_S``), until it lands."""
PUSH_DOWN_S = 0.05
"""Time over which a late swing foot is lowered by ``PUSH_DOWN_M``, s."""
MIN_WIDTH_SHARE = 0.5
"""The foothold stays at least this share of the step width beside the stance foot (legs do not cross)."""
MAX_REACH_SHARE = 0.6
"""The foothold stays within this share of the leg's length of the hip, horizontally."""
MAX_BUMP_SHARE = 0.25
"""The swing foot's sideways bump for the heading stays within this share of the step width."""
BUMP_AREA = 0.5 + 3.0 / (2.0 * math.pi**2)
"""The integral of sin^2(pi u) d sigma(u) over the swing, sigma the smoothstep: the bump's area per (m of bump times
m of forward swing)."""
FINAL_HOLD_S = 0.02
"""The run ends this long after the last step's touchdown (its stance then shows in the logged contact)."""
AIRBORNE_SHARE = 0.25
"""The swing foot must have risen this share of ``gait.swing_height_m`` before its contact is a touchdown."""


def bump_per_turn_m(robot, step_m: float) -> float:
    """The swing foot's sideways bump that turns the robot by 1 rad over a step of ``step_m``, m/rad.

    With no moment about the vertical, the torso turns against the legs' yaw momentum, L_z = m_eff (x y_dot -
    y x_dot) for a foot at (x, y) from the CoM: a swing turns the robot by (m_eff / I_z) times twice the area it
    sweeps about the CoM, and a bump b sin^2(pi u) adds the area b step BUMP_AREA. m_eff (the yaw momentum per
    m/s of the foot's forward velocity over its lateral offset) and I_z (the robot's yaw inertia about its CoM) at
    the nominal posture, from Drake (``foot_momentum_gains``, ``CalcSpatialInertia``). On duong_biped 0.11 m/rad;
    Drake's free flight at zero momentum gives 0.14 (``tests/test_alip.py``).
    """
    from drake_lipm.robot.momentum import foot_momentum_gains, nominal_model

    plant, model, context = nominal_model(robot)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    bodies = list(plant.GetBodyIndices(model))
    inertia = plant.CalcSpatialInertia(context, plant.world_frame(), bodies).Shift(com)
    yaw_inertia = float(inertia.CalcRotationalInertia().CopyToFullMatrix3()[2, 2])
    masses = []
    for side, (k, _) in foot_momentum_gains(robot).items():
        offset = plant.GetFrameByName(robot.feet[side].sole_frame, model).CalcPoseInWorld(context).translation()
        lateral = float(offset[1] - com[1])
        if abs(lateral) > 1e-6:
            masses.append(-float(k[2, 0]) / lateral)
    m_eff = max(float(np.mean(masses)) if masses else 0.0, 1e-6)
    return yaw_inertia / (2.0 * m_eff * max(step_m, 1e-3) * BUMP_AREA)


@dataclasses.dataclass
class AlipRunState(InvariantRunState):
    """The invariant gait's run state plus the step's swing: where it lifted off, where it goes."""

    lift_position: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    target: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    """The foothold (world x, y) last planned."""
    heading_rad: float = 0.0
    """The walk's direction in the world (its sagittal axis), rad."""
    bump_m: float = 0.0
    """This step's sideways bump of the swing foot (toward the walk frame's +y), for the heading, m."""
    t_s: float = 0.0
    """The time of the last tick."""


class AlipPlanner(InvariantPlanner):
    """Timed point-foot steps placed by the ALIP (see the module text)."""

    kind = "alip"
    foot_types = ("point",)
    RUN_STATE = AlipRunState
    NO_TURN = "walks straight ahead (on point feet it has nothing to turn the body with)"

    def __init__(self, robot, config):
        gait = config.gait
        self.step_s = float(gait.single_support_s)
        self.step_m = float(gait.step_length_m)
        self.width_m = float(gait.step_width_m if gait.step_width_m is not None else robot.nominal_step_width_m)
        _, thigh, shank, _ = _knee_legs(robot)
        self.leg_m = thigh + shank
        self._mass_kg = None
        self.heading_gain = float(config.planner.alip_heading_gain)
        self.bump_per_rad_m = bump_per_turn_m(robot, self.step_m)
        super().__init__(robot, config)
        self.late_s = LATE_FACTOR * math.sqrt(self.settings.z0_m / GRAVITY_MPS2)

    def _start_positions(self, stance: str) -> np.ndarray:
        """At rest on ``stance``, the CoM where the ALIP from rest reaches the periodic walk's momentum by T.

        From rest at x the ALIP ends the step with L = m H w sinh(w T) x, so the CoM starts at the periodic
        exchange's L over m H w sinh(w T) ahead and toward the midline; the swing foot beside, half its swing
        height up, ConfigError if the robot cannot stand so.
        """
        from drake_lipm.robot.momentum import nominal_model
        from drake_lipm.robot.point_stand import one_foot_positions

        plant, model, context = nominal_model(self.robot)
        mass = float(plant.CalcTotalMass(context, [model]))
        height = float(plant.CalcCenterOfMassPositionInWorld(context)[2])
        T = self.step_s
        gain = mass * height * alip.omega(height) * math.sinh(alip.omega(height) * T)
        x = alip.periodic_sagittal_momentum(self.step_m, T, mass, height) / gain
        y = alip.periodic_lateral_momentum(self.width_m, T, mass, height, stance) / gain
        inward = 1.0 if stance == "right" else -1.0
        swing = (0.0, inward * self.width_m, 0.5 * self.config.gait.swing_height_m)
        q = one_foot_positions(self.robot, stance, (x, y), swing, self.settings.pitch_rad)
        if q is None:
            raise ConfigError(
                f"invalid value {self.width_m!r} for gait.step_width_m: {self.robot.name} cannot stand on its "
                f"{stance} foot with the other lifted that far beside it",
                key="gait.step_width_m",
            )
        return q

    @property
    def mass_kg(self) -> float:
        """The robot's mass, kg."""
        if self._mass_kg is None:
            self._mass_kg = float(self.plant.CalcTotalMass(self.context, [self.model]))
        return self._mass_kg

    @classmethod
    def check_config(cls, config) -> None:
        """Straight ahead, no velocity command; T must leave time to swing (ConfigError otherwise).

        A turn is refused: the footholds could follow a turned path, but on points nothing turns the body with it
        (measured on razavi_biped's circle: the feet closed to 0.10 m, the torso kept its yaw and ended 1.6 rad
        off the walk's heading).
        """
        super().check_config(config)
        if config.gait.single_support_s < 0.1:
            raise ConfigError(
                f"invalid value {config.gait.single_support_s!r} for gait.single_support_s: planner.kind=alip "
                "swings the leg in one single support, which must be at least 0.1 s",
                key="gait.single_support_s",
            )

    @property
    def finished(self) -> bool:
        """True ``FINAL_HOLD_S`` after the last step's touchdown: the run ends there."""
        st = self.last_run_state
        return st.mode == "done" and st.t_s - st.events[-2][0] >= FINAL_HOLD_S - 1e-9

    @property
    def duration_s(self) -> float:
        """Every step at T plus its late limit, and half a second."""
        return self._steps_wanted * (self.step_s + self.late_s) + 0.5

    UNUSED = ("invariant_x0_m", "invariant_y0_m", "invariant_swing_bend_rad", "invariant_z0_m", "energy_gain",
              "energy_target_jpkg", "lean_m_per_rad", "turn_gain", "turn_rate_gain_s")  # fmt: skip
    """The invariant gait's read-outs this gait does not use (left out of its report)."""

    def report(self) -> dict:
        """The posture it holds, the impacts' section read-outs, and the ALIP walk's targets."""
        out = {k: v for k, v in super().report().items() if k not in self.UNUSED}
        out["alip_step_s"] = self.step_s
        out["alip_step_length_m"] = self.step_m
        out["alip_step_width_m"] = self.width_m
        out["alip_heading_gain"] = self.heading_gain
        out["alip_bump_per_rad_m"] = self.bump_per_rad_m
        return out

    MEMORY = ("heading_rad", "bump_m", "last_impact_yaw_rad")
    """What is carried from one step to the next: the walk's direction and the torso's yaw at the last impact,
    both relative to the torso's yaw now, and the step's bump (at an impact the new step's swing starts where the
    foot is; its foothold follows from the state and the direction, its bump from the last two impacts' yaws)."""

    def section_memory(self, context, yaw_rad: float) -> np.ndarray:
        """:data:`MEMORY` in ``context``'s run state (the angles relative to ``yaw_rad``)."""
        st = self.run_state(context)
        last = math.remainder(st.impact_yaws[-1] - yaw_rad, 2.0 * math.pi) if st.impact_yaws else 0.0
        return np.array([math.remainder(st.heading_rad - yaw_rad, 2.0 * math.pi), st.bump_m, last])

    def set_section_memory(self, context, values, yaw_rad: float) -> None:
        """Write :data:`MEMORY` into ``context``'s run state (the angles relative to ``yaw_rad``)."""
        if len(values) != len(self.MEMORY):
            raise ValueError(f"section memory has {len(self.MEMORY)} entries, not {len(values)}")
        st = self.run_state(context)
        st.heading_rad, st.bump_m = yaw_rad + float(values[0]), float(values[1])
        if st.impact_yaws:
            st.impact_yaws[-1] = yaw_rad + float(values[2])

    # ---------------------------------------------------------------- the step
    def _check_impact(self, st: AlipRunState, t: float, x) -> None:
        swing = "left" if st.stance == "right" else "right"
        elapsed = t - st.step_start_s
        foot = self._contact_point(swing)
        height = self.config.planner.touchdown_height_m
        st.airborne = st.airborne or foot[2] > height + AIRBORNE_SHARE * self.settings.swing_height_m
        if elapsed > self.step_s + self.late_s and not st.failed_reason:
            late = f"{elapsed:.2f} s after it began (t = {t:.3f} s)"
            st.failed_reason = f"step {st.steps_taken + 1} has not landed {late}"
        if elapsed < EARLY_SHARE * self.step_s or foot[2] > height or not st.airborne:
            return
        hip, vel, yaw, yaw_rate = self._hip()
        coordinates = restricted_coordinates(hip - self._contact_point(st.stance), vel, yaw, yaw_rate, st.stance)
        st.impact_yaws.append(yaw)
        st.impact_yaw_rates.append(yaw_rate)
        section = Section(t, st.steps_taken + 1, st.stance, *coordinates, st.energy_jpkg, st.pitch_rad)
        self._land(st, t, swing, st.target, yaw, section)

    def _begin_step(self, st: AlipRunState, t: float, stance: str) -> None:
        """The support exchange: ``stance`` supports, the other foot swings from where it is.

        The walk's direction is the torso's yaw at rest.
        """
        if not st.events:
            st.heading_rad = self._hip()[2]
        st.bump_m = self._heading_bump(st)
        st.stance, st.step_start_s, st.airborne = stance, t, False
        swing = "left" if stance == "right" else "right"
        st.lift_position = self._contact_point(swing)
        st.target = st.lift_position[:2].copy()
        st.pitch_rad = st.pitch_from_rad = self.settings.pitch_rad

    def _heading_bump(self, st: AlipRunState) -> float:
        """The step's sideways bump: ``alip_heading_gain`` of the heading error turned back (0 before 2 impacts).

        The error is the torso's mean yaw over the last two impacts (the step's own swing of the yaw, alternating
        from foot to foot, cancels in it) against the walk's direction.
        """
        if self.heading_gain <= 0.0 or len(st.impact_yaws) < 2:
            return 0.0
        a, b = st.impact_yaws[-2], st.impact_yaws[-1]
        mean = a + 0.5 * math.remainder(b - a, 2.0 * math.pi)
        error = math.remainder(mean - st.heading_rad, 2.0 * math.pi)
        limit = MAX_BUMP_SHARE * self.width_m
        return min(limit, max(-limit, -self.heading_gain * error * self.bump_per_rad_m))

    def _foothold(self, st: AlipRunState, t: float, p, com, hip) -> np.ndarray:
        """The ALIP's foothold for the swing foot (world x, y), from the state now (module text).

        ``p`` is the stance contact point, ``com`` the CoM and ``hip`` H, in the world (the tick's own).
        """
        momentum = self.plant.CalcSpatialMomentumInWorldAboutPoint(self.context, [self.model], p).rotational()
        height = max(float(com[2] - p[2]), 1e-3)
        remaining = max(0.0, self.step_s - (t - st.step_start_s))
        m, T = self.mass_kg, self.step_s
        c, s = math.cos(st.heading_rad), math.sin(st.heading_rad)
        dx, dy = float(com[0] - p[0]), float(com[1] - p[1])
        forward, left = c * dx + s * dy, -s * dx + c * dy  # the walk's frame: x along its direction
        l_forward, l_left = c * momentum[0] + s * momentum[1], -s * momentum[0] + c * momentum[1]
        x_end, lx_end = alip.flow(forward, float(l_left), remaining, m, height)
        y_end, ly_end = alip.flow(left, -float(l_forward), remaining, m, height)
        swing = "left" if st.stance == "right" else "right"
        lx_target = alip.periodic_sagittal_momentum(self.step_m, T, m, height)
        ly_target = alip.periodic_lateral_momentum(self.width_m, T, m, height, swing)
        # the CoM's vertical velocity at the exchange, the stance leg's length held: z z_dot = -(x x_dot + y y_dot)
        zdot = -(x_end * lx_end + y_end * ly_end) / (m * height * height)
        ux = alip.placement(x_end, lx_end, lx_target, T, m, height, zdot)
        uy = alip.placement(y_end, ly_end, ly_target, T, m, height, zdot)
        side = 1.0 if swing == "left" else -1.0
        uy = side * max(MIN_WIDTH_SHARE * self.width_m, side * uy)
        target = p[:2] + np.array([c * ux - s * uy, s * ux + c * uy])
        reach = MAX_REACH_SHARE * self.leg_m
        offset = target - hip[:2]
        distance = float(np.hypot(*offset))
        if distance > reach:
            target = hip[:2] + offset * (reach / distance)
        return target

    def _references(self, st: AlipRunState, t: float) -> np.ndarray:
        st.t_s = t
        stance = st.stance
        swing = "left" if stance == "right" else "right"
        hip, vel, yaw, yaw_rate = self._hip()
        out = self._references_at_rest(stance, st.pitch_rad)
        out[refs.SLICES["task_mode"]] = refs.TASK_POSTURE_HEIGHT
        com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
        out[refs.SLICES["com"]] = com  # not tracked in the posture mode: logged
        out[refs.SLICES["com_vel"]] = self.plant.CalcCenterOfMassTranslationalVelocityInWorld(self.context)
        out[refs.SLICES["base_yaw"]] = (yaw, yaw_rate, 0.0)  # free on a point
        out[refs.SLICES["phase"]] = 1 if stance == "left" else 2
        out[refs.SLICES["left_load_share"]] = 1.0 if stance == "left" else 0.0
        stance_point = self._contact_point(stance)
        out[refs.SLICES[f"{stance}_pos"]] = stance_point
        out[refs.SLICES["zmp"]] = stance_point[:2]
        out[refs.SLICES[f"{swing}_yaw"]] = (yaw, yaw_rate, 0.0)
        if st.mode != "walk":
            out[refs.SLICES[f"{swing}_pos"]] = self._contact_point(swing)
            return out
        elapsed = t - st.step_start_s
        u = elapsed / self.step_s
        st.target = self._foothold(st, t, stance_point, com, hip)
        sigma, dsigma = _smooth(u / HORIZONTAL_SHARE)
        du_dt = 1.0 / (HORIZONTAL_SHARE * self.step_s) if u < HORIZONTAL_SHARE else 0.0
        start = st.lift_position
        xy = start[:2] + sigma * (st.target - start[:2])
        vxy = dsigma * du_dt * (st.target - start[:2])
        if st.bump_m != 0.0 and u < HORIZONTAL_SHARE:  # b sin^2(pi w) toward the walk frame's +y
            w = u / HORIZONTAL_SHARE
            side = np.array([-math.sin(st.heading_rad), math.cos(st.heading_rad)])
            xy = xy + st.bump_m * math.sin(math.pi * w) ** 2 * side
            vxy = vxy + st.bump_m * math.pi * math.sin(2.0 * math.pi * w) * du_dt * side
        ground = float(stance_point[2])
        rise = self.settings.swing_height_m
        if u <= 1.0:  # h sin^2(pi u) over the lift-off height's fade
            z = ground + (start[2] - ground) * (1.0 - sigma) + rise * math.sin(math.pi * u) ** 2
            vz = -(start[2] - ground) * dsigma * du_dt + rise * math.pi * math.sin(2.0 * math.pi * u) / self.step_s
            az = 2.0 * rise * (math.pi / self.step_s) ** 2 * math.cos(2.0 * math.pi * u)
        else:  # late: lowered further until it lands
            share = min(1.0, (elapsed - self.step_s) / PUSH_DOWN_S)
            z, vz, az = ground - PUSH_DOWN_M * share, -PUSH_DOWN_M / PUSH_DOWN_S if share < 1.0 else 0.0, 0.0
        out[refs.SLICES[f"{swing}_pos"]] = (xy[0], xy[1], z + self.robot.foot_radius_m)
        out[refs.SLICES[f"{swing}_vel"]] = (vxy[0], vxy[1], vz)
        out[refs.SLICES[f"{swing}_acc"]] = (0.0, 0.0, az)
        return out
