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
  stance foot) and within ``MAX_REACH_SHARE`` of the leg's length of the hip.

Footsteps, events and the impacts' section coordinates are kept as by the invariant gait (a return map reads them).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.errors import ConfigError
from drake_lipm.lipm import alip
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.footsteps import Footstep
from drake_lipm.lipm.invariance import restricted_coordinates
from drake_lipm.planners import references as refs
from drake_lipm.planners.invariant import InvariantPlanner, InvariantRunState, Section, _knee_legs, _smooth

EARLY_SHARE = 0.5
"""Share of T after which a swing foot on the ground is a touchdown."""
HORIZONTAL_SHARE = 0.85
"""Share of T by which the swing foot has reached the foothold horizontally (then held there)."""
LATE_FACTOR = 3.0
"""A step not landed this many LIP time constants after T fails the run."""
PUSH_DOWN_M = 0.01
"""How far below the ground the swing foot is asked to go after T (at ``PUSH_DOWN_S``), until it lands."""
PUSH_DOWN_S = 0.05
MIN_WIDTH_SHARE = 0.5
"""The foothold stays at least this share of the step width beside the stance foot (legs do not cross)."""
MAX_REACH_SHARE = 0.6
"""The foothold stays within this share of the leg's length of the hip, horizontally."""
AIRBORNE_SHARE = 0.25
"""The swing foot must have risen this share of ``gait.swing_height_m`` before its contact is a touchdown."""


@dataclasses.dataclass
class AlipRunState(InvariantRunState):
    """The invariant gait's run state plus the step's swing: where it lifted off, where it goes."""

    lift_position: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    target: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    """The foothold (world x, y) last planned."""
    heading_rad: float = 0.0
    """The walk's direction in the world (its sagittal axis), rad."""


class AlipPlanner(InvariantPlanner):
    """Timed point-foot steps placed by the ALIP (see the module text)."""

    kind = "alip"
    foot_types = ("point",)
    RUN_STATE = AlipRunState

    def __init__(self, robot, config):
        gait = config.gait
        self.step_s = float(gait.single_support_s)
        self.step_m = float(gait.step_length_m)
        self.width_m = float(gait.step_width_m if gait.step_width_m is not None else robot.nominal_step_width_m)
        _, thigh, shank, _ = _knee_legs(robot)
        self.leg_m = thigh + shank
        self._mass_kg = None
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
        if config.gait.turn_per_step_rad != 0.0:
            raise ConfigError(
                f"invalid value {config.gait.turn_per_step_rad!r} for gait.turn_per_step_rad: planner.kind=alip "
                "walks straight ahead (on point feet it has nothing to turn the body with)",
                key="gait.turn_per_step_rad",
            )
        if config.command.enabled:
            raise ConfigError("invalid value True for command.enabled: planner.kind=alip takes no velocity command")
        if config.gait.single_support_s < 0.1:
            raise ConfigError(
                f"invalid value {config.gait.single_support_s!r} for gait.single_support_s: planner.kind=alip "
                "swings the leg in one single support, which must be at least 0.1 s",
                key="gait.single_support_s",
            )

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
        return out

    MEMORY = ("heading_rad",)
    """What is carried from one step to the next: the walk's direction, relative to the torso's yaw (at an impact
    the new step's swing starts where the foot is and its foothold follows from the state and the direction)."""

    def section_memory(self, context, yaw_rad: float) -> np.ndarray:
        """The walk's direction relative to ``yaw_rad`` (:data:`MEMORY`)."""
        st = self.run_state(context)
        return np.array([math.remainder(st.heading_rad - yaw_rad, 2.0 * math.pi)])

    def set_section_memory(self, context, values, yaw_rad: float) -> None:
        """Set the walk's direction to ``yaw_rad`` plus the one value of :data:`MEMORY`."""
        if len(values) != len(self.MEMORY):
            raise ValueError(f"section memory has {len(self.MEMORY)} entries, not {len(values)}")
        self.run_state(context).heading_rad = yaw_rad + float(values[0])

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
        st.sections.append(Section(t, st.steps_taken + 1, st.stance, *coordinates, st.energy_jpkg, st.pitch_rad))
        index = len(st.footsteps)
        last = max(i for i, f in enumerate(st.footsteps) if f.side == st.stance)
        st.footsteps[last] = dataclasses.replace(st.footsteps[last], t_liftoff_s=t)
        st.footsteps.append(Footstep(index, swing, float(st.target[0]), float(st.target[1]), yaw, t, None))
        st.events.append((t, "touchdown", swing, index))
        st.events.append((t, "liftoff", st.stance, index - 1))
        st.steps_taken += 1
        if st.steps_taken >= self._steps_wanted:
            st.mode = "done"
            return
        self._begin_step(st, t, swing)

    def _begin_step(self, st: AlipRunState, t: float, stance: str) -> None:
        """The support exchange: ``stance`` supports, the other foot swings from where it is.

        The walk's direction is the torso's yaw at rest.
        """
        if not st.events:
            st.heading_rad = self._hip()[2]
        st.stance, st.step_start_s, st.airborne = stance, t, False
        swing = "left" if stance == "right" else "right"
        st.lift_position = self._contact_point(swing)
        st.target = st.lift_position[:2].copy()
        st.pitch_rad = st.pitch_from_rad = self.settings.pitch_rad

    def _foothold(self, st: AlipRunState, t: float) -> np.ndarray:
        """The ALIP's foothold for the swing foot (world x, y), from the state now (module text)."""
        p = self._contact_point(st.stance)
        com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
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
        hip = self._hip()[0]
        reach = MAX_REACH_SHARE * self.leg_m
        offset = target - hip[:2]
        distance = float(np.hypot(*offset))
        if distance > reach:
            target = hip[:2] + offset * (reach / distance)
        return target

    def _references(self, st: AlipRunState, t: float) -> np.ndarray:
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
        st.target = self._foothold(st, t)
        sigma, dsigma = _smooth(u / HORIZONTAL_SHARE)
        du_dt = 1.0 / (HORIZONTAL_SHARE * self.step_s) if u < HORIZONTAL_SHARE else 0.0
        start = st.lift_position
        xy = start[:2] + sigma * (st.target - start[:2])
        vxy = dsigma * du_dt * (st.target - start[:2])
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
