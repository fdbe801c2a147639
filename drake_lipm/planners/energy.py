"""Meltran V's stepping controller as a planner LeafSystem (``planner.kind=energy``; Kajita, Matsumoto and Saigo).

References are made online from the measured state, in the initial heading's frame (x forward, y left);
``s`` is half the step width, ``y`` the CoM's lateral position relative to a foot. The mathematics of each
phase is in :mod:`drake_lipm.lipm.stepping`; this module is the state machine and the references.

* **Single support** on foot S (section 4.2). Lateral: the pendulum runs free (eq. 20) except
  for the orbital-energy feedback u_r = sign(y_dot) k_E (E_ref - E) (eqs. 25-27), realized as a
  CoP offset -u_r / (m g) from the sole centre (:mod:`drake_lipm.lipm.lateral`, which explains the sign),
  clipped to the sole less ``COP_MARGIN_M``. The lateral CoM references are the measured state
  and its LIPM acceleration about that CoP, so the controller tracks the CoP and adds no position
  feedback of its own. Sagittal (section 5): the ideal LIPM trajectory from the state at lift-off
  (eq. 31), tracked by the controller's PD (the paper's u_p), the ZMP at the sole centre.
* **Swing**: lift-off of the other foot at the start of the single support; it lands on the
  foothold at the predicted end of the support: when the free pendulum, from the measured state,
  is back out at y = (1 - 2 beta) s (so that the double support's travel of 2 beta s ends at the
  midpoint between the feet, where the exchange of the ideal stepping happens, Fig. 4).
  The foothold: beside the support foot at the step width laterally, and sagittally by the
  placement law (eqs. 32-33) for the steady walk of ``gait.step_length_m`` with the double
  support's travel d = v_f 2 beta s / v_ex (eq. 34). Touchdown: :func:`drake_lipm.planners.touchdown.landed`.
* **Double support** after the touchdown: the body is driven toward the foot that just landed at
  the exchange speed v_ex (eq. 30) by a speed feedback through the ZMP (the paper's "simple
  torque control"); sagittally at constant speed. The next single support starts when the
  orbital energy about that foot reaches E_ref (:func:`drake_lipm.lipm.lateral.exchange_due`): the
  state-triggered exchange. If it has not come after ``MAX_DOUBLE_SUPPORT_FACTOR`` times the
  nominal double support, the run fails with that reason.
* Start and end: a stand of ``planner.initial_stand_s``; the first double support launches the
  body toward the left foot (or toward the side it already moves to faster than 2 cm/s). After
  ``gait.steps`` steps, the last landing beside the support foot, the body is brought to rest
  over the feet's midpoint by divergent-component feedback through the ZMP.

The angular momentum of the legs is not compensated (Meltran V's legs are light, section 4.2).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.config import PlanningConfig
from drake_lipm.errors import ConfigError
from drake_lipm.lipm.dynamics import GRAVITY_MPS2, time_constant_s
from drake_lipm.lipm.footsteps import Footstep
from drake_lipm.lipm.lateral import (
    exchange_due,
)
from drake_lipm.lipm.placement import (
    periodic_sagittal_state,
)
from drake_lipm.lipm.planar import rotation
from drake_lipm.lipm.stepping import (
    COP_MARGIN_M,
    MAX_DOUBLE_SUPPORT_FACTOR,
    MAX_STEP_PER_COM_HEIGHT,
    MIN_DOUBLE_SUPPORT_S,
    SteppingTiming,
    double_support_targets,
    predicted_double_support_s,
    sagittal_step_m,
    single_support_targets,
    stop_targets,
    support_duration_s,
)
from drake_lipm.lipm.swing import swing_sample
from drake_lipm.planners import references as refs
from drake_lipm.planners.base import Planner, RunState
from drake_lipm.planners.model_queries import ModelQueries
from drake_lipm.planners.reference_table import ReferenceTable
from drake_lipm.planners.touchdown import EARLY_FRACTION, LATE_LIMIT_S, descend_late, landed
from drake_lipm.planners.walk_plan import plan_walk
from drake_lipm.robot.description import RobotDescription


def stepping_timing(robot: RobotDescription, config: PlanningConfig) -> SteppingTiming:
    """The ideal stepping of the configuration; ConfigError if the swing would land inside the turning point."""
    EnergyStepPlanner.check_config(config)
    g = config.gait
    zc = g.com_height_m if g.com_height_m is not None else robot.nominal_com_height_m
    width = g.step_width_m if g.step_width_m is not None else robot.nominal_step_width_m
    return SteppingTiming(g.lateral_alpha, g.lateral_beta, 0.5 * width, time_constant_s(zc), zc)


@dataclasses.dataclass
class EnergyRunState(RunState):
    """What changes while Meltran V steps (kept in the planner's Context)."""

    feet: dict
    """side -> (2,) where each foot is (the real foot at lift-off and touchdown)."""
    foot_yaw: dict
    footsteps: list
    """The two initial stances, then one per step at its lift-off."""
    mode: str = "stand"
    """``stand``, ``ds`` (double support), ``ss`` (single support) or ``final``."""
    support: str | None = None
    """The support foot in single support; the next support in double support."""
    mode_start_s: float = 0.0
    ss: dict = dataclasses.field(default_factory=dict)
    """The current single support: start time, duration, sagittal start state, swing foot and its path."""
    sagittal_speed: float = 0.0
    steps_taken: int = 0
    events: list = dataclasses.field(default_factory=list)
    """(t_s, kind, side, footstep index) for every lift-off and touchdown."""
    exchanges: list = dataclasses.field(default_factory=list)
    """(t_s, new support side, energy about it in J/kg) at every state-triggered exchange."""
    placements: list = dataclasses.field(default_factory=list)
    """(t_s, x0, v0, predicted x_f, v_f, step) in the heading frame at every lift-off (eqs. 32-34)."""
    lateral_state_at_launch: tuple | None = None
    """(y about the first support foot, y_dot) at the first exchange."""


class EnergyStepPlanner(Planner):
    """Meltran V's stepping: energy feedback, state-triggered exchange, placement law (see the module text)."""

    kind = "energy"

    @classmethod
    def check_config(cls, config: PlanningConfig) -> None:
        """Meltran V's stepping needs 1 - 2 beta > alpha and a straight walk (ConfigError otherwise)."""
        g = config.gait
        if not 1.0 - 2.0 * g.lateral_beta > g.lateral_alpha:
            raise ConfigError(
                f"invalid value {g.lateral_beta!r} for gait.lateral_beta: planner.kind=energy needs 1 - 2 beta > alpha "
                "(the swing lands after the turning point at alpha s)",
                key="gait.lateral_beta",
            )
        if g.turn_per_step_rad != 0.0:
            raise ConfigError(
                f"invalid value {g.turn_per_step_rad!r} for gait.turn_per_step_rad: planner.kind=energy walks straight "
                "(Meltran V's stepping controller has no direction control)",
                key="gait.turn_per_step_rad",
            )

    def __init__(self, robot: RobotDescription, config: PlanningConfig, initial_positions: np.ndarray | None = None):
        super().__init__(robot, config)
        self.timing = self.settings = stepping_timing(robot, config)
        self._steps_wanted = config.gait.steps
        self.queries = ModelQueries(robot, initial_positions)
        # the initial stand's references: the walk's plan with no steps (the steps are made online)
        # (Meltran V's light legs: their momentum is not compensated, section 4.2)
        no_steps = dataclasses.replace(config.gait, steps=0)
        still = dataclasses.replace(config.planner, compensate_momentum=False)
        stand = plan_walk(robot, dataclasses.replace(config, gait=no_steps, planner=still), self.queries)
        self.gait, self.com_height_m = stand.gait, stand.com_start_z_m
        self.trunk_pitch_share, self.momentum_model = stand.trunk_pitch_share, stand.momentum.name
        self.planned_final_yaw_rad = stand.planned_final_yaw_rad
        table = ReferenceTable(stand.com_start_z_m, stand.gait.com_height_m, config.planner.initial_stand_s)
        table.build(stand.pattern)
        self._stand_row = table.row(stand.pattern, 0, {}).copy()
        timing = self.timing
        self._mass = self.queries.mass_kg
        self._zc = timing.zc_m
        self._omega2 = GRAVITY_MPS2 / self._zc
        poses = {s: self.queries.sole_pose(s) for s in ("left", "right")}
        self._heading = float(poses["right"][2])
        self._rot = rotation(self._heading)
        g = config.gait
        self._sagittal_end = periodic_sagittal_state(
            g.step_length_m, timing.single_support_s, self._ideal_double_support_s(), timing.tc_s
        )
        self.declare_run_state(
            EnergyRunState(
                feet={s: np.array([p[0], p[1]]) for s, p in poses.items()},
                foot_yaw={s: float(p[2]) for s, p in poses.items()},
                footsteps=list(stand.pattern.footsteps[:2]),
            )
        )
        q = self.queries
        self.declare_ports(q.nq + q.nv, self._stand_row, config.controller.period_s, self._update)

    def _ideal_double_support_s(self) -> float:
        """The double support's predicted duration after a touchdown on the E_ref orbit at (1 - 2 beta) s."""
        t = self.timing
        y = t.touchdown_y_m
        speed = math.sqrt(max(0.0, 2.0 * t.energy_ref + GRAVITY_MPS2 / t.zc_m * y * y))
        return predicted_double_support_s(t, y, speed)

    # ---------------------------------------------------------------- the run pipeline's read-outs
    @property
    def events(self) -> list:
        """(t_s, kind, side, footstep index) for every lift-off and touchdown of the last run."""
        return self.last_run_state.events

    @property
    def _st(self) -> EnergyRunState:
        """The stepping state the current tick updates (the context's, :meth:`Planner.run_state`)."""
        return self.last_run_state

    @property
    def stepping(self) -> EnergyRunState:
        """The last run's stepping: its exchanges, placements and lateral state at launch (EnergyRunState)."""
        return self.last_run_state

    def report(self) -> dict:
        """The stand plan's figures (the steps are made online)."""
        return {
            "trunk_pitch_share": self.trunk_pitch_share,
            "planned_com_height_m": self.gait.com_height_m,
            "momentum_model": self.momentum_model,
        }

    @property
    def footsteps(self) -> list:
        """The footsteps so far: the two initial stances, then one per step at its lift-off."""
        return self.last_run_state.footsteps

    @property
    def steps_planned(self) -> int:
        """Steps to take (``gait.steps``)."""
        return self._steps_wanted

    @property
    def duration_s(self) -> float:
        """The nominal length of the run: stand, the steps at the ideal half period, a margin, the final stand."""
        p, t = self.config.planner, self.timing
        half = t.single_support_s + t.double_support_s
        return p.initial_stand_s + 1.2 * self._steps_wanted * half + 0.5 + p.final_stand_s

    # ---------------------------------------------------------------- frames
    def _local(self, xy) -> np.ndarray:
        """World (x, y) -> heading frame."""
        return self._rot.T @ np.asarray(xy, dtype=float)

    def _lateral_about(self, side: str, com, vel):
        """(y, y_dot) of the CoM about a foot, sideways to the heading."""
        return float(self._local(com - self._st.feet[side])[1]), float(self._local(vel)[1])

    # ---------------------------------------------------------------- the tick
    def _update(self, context, discrete_state):
        self.run_state(context)  # the context's stepping state: self._st from here on
        t = context.get_time()
        self.queries.set_state(self.state_input.Eval(context))
        com, vel = self.queries.com_m()[:2], self.queries.com_velocity_mps()[:2]
        if self._st.mode == "stand" and t + 1e-9 >= self.config.planner.initial_stand_s:
            moving = self._lateral_about("left", com, vel)[1]
            self._start_double_support(t, "right" if moving < -0.02 else "left", vel)
        elif self._st.mode == "ds":
            self._check_exchange(t, com, vel)
        elif self._st.mode == "ss":
            self._check_touchdown(t)
        if self._st.failed_reason:
            self._st.mode = "final"
        out = self._references(t, com, vel)
        discrete_state.get_mutable_vector(0).SetFromVector(out)

    def _start_double_support(self, t: float, toward: str, vel) -> None:
        self._st.mode, self._st.support, self._st.mode_start_s = "ds", toward, t
        self._st.sagittal_speed = float(self._local(vel)[0])

    def _check_exchange(self, t: float, com, vel) -> None:
        if t - self._st.mode_start_s < MIN_DOUBLE_SUPPORT_S:
            return
        y, ydot = self._lateral_about(self._st.support, com, vel)
        if exchange_due(y, ydot, self.timing.energy_ref, self._zc):
            energy = 0.5 * ydot * ydot - 0.5 * self._omega2 * y * y
            self._st.exchanges.append((t, self._st.support, energy))
            if self._st.lateral_state_at_launch is None:
                self._st.lateral_state_at_launch = (y, ydot)
            self._lift_off_energy(t, com, vel, y, ydot)
        elif t - self._st.mode_start_s > MAX_DOUBLE_SUPPORT_FACTOR * self.timing.double_support_s + 0.5:
            self._st.failed_reason = (
                f"no support exchange at t = {t:.3f} s: the orbital energy about the {self._st.support} foot "
                f"({0.5 * ydot * ydot - 0.5 * self._omega2 * y * y:.4f} J/kg) did not reach E_ref "
                f"({self.timing.energy_ref:.4f} J/kg)"
            )

    def _lift_off_energy(self, t: float, com, vel, y: float, ydot: float) -> None:
        """The exchange: single support on the next foot starts, the other foot swings to its foothold."""
        timing, support = self.timing, self._st.support
        swing = "right" if support == "left" else "left"
        duration = support_duration_s(y, ydot, timing)
        rel, v = self._local(com - self._st.feet[support]), self._local(vel)
        x0, v0 = float(rel[0]), float(v[0])
        # the next support should end in the steady walk's state; the last one at rest (it is
        # never run: the body stops in the final double support over the capture point)
        last = self._st.steps_taken + 1 >= self._steps_wanted
        end = (0.0, 0.0) if last else self._sagittal_end
        p = self.config.planner
        weights = (p.placement_weight_position, p.placement_weight_velocity)
        limit = MAX_STEP_PER_COM_HEIGHT * self.robot.nominal_com_height_m
        step_x, x_f, v_f = sagittal_step_m(x0, v0, y, ydot, duration, timing, end, weights, limit)
        self._st.placements.append((t, x0, v0, x_f, v_f, step_x))
        sign = 1.0 if swing == "left" else -1.0
        target = self._st.feet[support] + self._rot @ np.array([step_x, sign * 2.0 * timing.s_m])
        start_pose = self.queries.sole_pose(swing)
        self._st.feet[swing] = np.array(start_pose[:2])  # the real foot, until it lands
        index = len(self._st.footsteps)
        self._st.footsteps.append(
            Footstep(index, swing, float(target[0]), float(target[1]), self._heading, t + duration, None)
        )
        self._st.ss = {
            "t0": t,
            "duration": duration,
            "x0": x0,
            "v0": v0,
            "swing": swing,
            "start": np.array([start_pose[0], start_pose[1], 0.0]),
            "start_yaw": float(start_pose[2]),
            "target": np.array([target[0], target[1], 0.0]),
        }
        self._st.mode, self._st.mode_start_s = "ss", t
        self._st.events.append((t, "liftoff", swing, index - 2))

    def _check_touchdown(self, t: float) -> None:
        ss = self._st.ss
        u = (t - ss["t0"]) / ss["duration"]
        low = self.queries.lowest_corner_m(ss["swing"]) if u >= EARLY_FRACTION else math.inf
        if landed(
            u, low, self.config.planner.touchdown_height_m, ss["duration"], u >= 1.0 + LATE_LIMIT_S / ss["duration"]
        ):
            swing = ss["swing"]
            self._st.events.append((t, "touchdown", swing, len(self._st.footsteps) - 1))
            pose = self.queries.sole_pose(swing)
            self._st.feet[swing] = np.array(pose[:2])
            self._st.steps_taken += 1
            if self._st.steps_taken >= self._steps_wanted:
                self._st.mode, self._st.support, self._st.mode_start_s = "final", None, t
            else:
                vel = self.queries.com_velocity_mps()[:2]
                self._start_double_support(t, swing, vel)

    # ---------------------------------------------------------------- references
    def _references(self, t: float, com, vel) -> np.ndarray:
        s, timing = refs.SLICES, self.timing
        out = self._stand_row.copy()  # the stand: CoM and ZMP at the start, both feet down
        rel_com = self._local(com)
        v = self._local(vel)
        stance = {"left": True, "right": True}
        if self._st.mode == "stand":
            return out
        if self._st.mode == "ss":
            ss, support = self._st.ss, self._st.support
            foot = self._local(self._st.feet[support])
            half = 0.5 * self.robot.sole_width_m - COP_MARGIN_M
            gain = self.config.gait.energy_gain
            local_com, local_acc, local_zmp = single_support_targets(
                rel_com, v, foot, ss, t, timing, gain, self._mass, half
            )
            stance[ss["swing"]] = False
            swing_refs = self._swing_refs(t - ss["t0"])
        elif self._st.mode == "ds":
            toward = self._local(self._st.feet[self._st.support])
            other = self._local(self._st.feet["right" if self._st.support == "left" else "left"])
            local_com, local_acc, local_zmp = double_support_targets(
                rel_com, v, toward, other, timing, self._st.sagittal_speed
            )
            swing_refs = None
        else:  # final: bring the divergent component of motion to the feet's midpoint
            feet = np.array([self._local(self._st.feet["left"]), self._local(self._st.feet["right"])])
            reach = 0.5 * self.robot.sole_length_m - COP_MARGIN_M
            local_com, local_acc, local_zmp = stop_targets(rel_com, v, feet, timing, reach)
            swing_refs = None
        rot = self._rot
        out[s["com"].start : s["com"].start + 2] = rot @ np.array(local_com[0])
        out[s["com"].start + 2] = self.com_height_m
        out[s["com_vel"].start : s["com_vel"].start + 2] = rot @ np.array(local_com[1])
        out[s["com_acc"].start : s["com_acc"].start + 2] = rot @ np.array(local_acc)
        zmp = rot @ np.array(local_zmp)
        out[s["zmp"]] = zmp
        out[s["momentum"]] = 0.0
        out[s["momentum_rate"]] = 0.0
        out[s["base_yaw"]] = (self._heading, 0.0, 0.0)
        out[s["command_vel"]] = rot @ np.array([self._sagittal_end[1], 0.0])
        for side in ("left", "right"):
            refs.write_foot(
                out, side, stance[side], (*self._st.feet[side], 0.0), yaw=(self._st.foot_yaw[side], 0.0, 0.0)
            )
        if swing_refs is not None:
            pos, vel_, acc, yaw, yaw_rate, yaw_acc = swing_refs
            refs.write_foot(out, self._st.ss["swing"], False, pos, vel_, acc, (yaw, yaw_rate, yaw_acc))
        feet = self._st.feet
        refs.write_support(out, zmp, feet["left"], feet["right"], stance["left"], stance["right"])
        return out

    def _swing_refs(self, tau: float):
        """The swing sole's references ``tau`` after lift-off; past the planned touchdown it keeps descending."""
        ss = self._st.ss
        pos, vel, acc, yaw, yaw_rate, yaw_acc = swing_sample(
            ss["start"],
            ss["target"],
            ss["start_yaw"],
            self._heading,
            ss["duration"],
            self.config.gait.swing_height_m,
            min(tau, ss["duration"]),
            self.config.gait.swing_horizontal_fraction,
        )
        descend_late(pos, vel, tau - ss["duration"])  # not down yet: keep descending
        return pos, vel, acc, float(yaw), float(yaw_rate), float(yaw_acc)
