"""The placement planner: footsteps by Kajita's law, the LIPM walking pattern, touchdown from contact.

Ports (:mod:`drake_lipm.planners.base`): input ``state``; outputs ``references`` and ``footsteps``. It
runs at the control period and owns a model plant of its own (:mod:`drake_lipm.planners.model_queries`).

The walk is planned once (:func:`drake_lipm.planners.walk_plan.plan_walk`) and followed with the shared
contact logic of :mod:`drake_lipm.planners.timed_walk` (touchdown detection, swing from the real foot). At
each lift-off, with ``planner.replan_footsteps``, the next foothold is corrected by the placement law
(Kajita 2001 eq. 42) applied to the measured CoM state at the exchange: the foothold moves by the
difference between eq. 42 on the predicted end-of-support state of the measured CoM and on that of the
reference CoM (eqs. 41, 43), so a robot that tracks its plan keeps it and errors do not accumulate. The CoM
reference is then recomputed from that instant (continuous in position).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_lipm.config import PlanningConfig
from drake_lipm.lipm.dynamics import lipm_transition
from drake_lipm.lipm.footsteps import place_next_foot
from drake_lipm.planners.base import Planner
from drake_lipm.planners.model_queries import ModelQueries
from drake_lipm.planners.pattern import moved_footstep
from drake_lipm.planners.timed_walk import PatternReadouts, TimedWalk
from drake_lipm.planners.walk_plan import knee_height_margin_m, plan_walk
from drake_lipm.robot.description import RobotDescription
from drake_lipm.robot.reach import leg_geometry

MAX_CORRECTION_PER_COM_HEIGHT = 0.1 / 0.542
"""The eq. 42 correction of a foothold is at most this long per metre of nominal CoM height (the legs' scale;
0.1 m on Kajita's humanoid)."""


def command_config(config: PlanningConfig) -> PlanningConfig:
    """With a velocity command, the initial stand lasts until the command starts (``command.start_s``)."""
    if not config.command.enabled:
        return config
    return dataclasses.replace(
        config, planner=dataclasses.replace(config.planner, initial_stand_s=config.command.start_s)
    )


class PlacementPlanner(PatternReadouts, Planner):
    """Kajita's foot-placement law and LIPM pattern, corrected from the measured state (see the module text).

    Args:
        robot: The robot description.
        config: The run's configuration.
        initial_positions: The robot's generalized positions at the start (default: the nominal posture).
    """

    kind = "placement"

    def __init__(self, robot: RobotDescription, config: PlanningConfig, initial_positions: np.ndarray | None = None):
        super().__init__(robot, command_config(config))
        self.queries = ModelQueries(robot, initial_positions)
        """The planner's own model (sole poses, corner heights, CoM)."""
        plan = plan_walk(robot, self.config, self.queries)
        self.gait = plan.gait
        """The gait walked: the LIPM plane chosen, and under a velocity command its steps."""
        self.trunk_pitch_share = plan.trunk_pitch_share
        """The share of the legs' pitch moment the planned pelvis pitch takes up."""
        self.momentum_model = plan.momentum.name
        """The legs' momentum model of the plan (``planner.momentum_model`` resolved; none when not compensated)."""
        self.planned_final_yaw_rad = plan.planned_final_yaw_rad
        self.planned_max_com_acc_mps2 = plan.planned_max_com_acc_mps2
        self.command = plan.command
        """The :class:`~drake_lipm.planners.velocity_command.VelocityCommand` of the run, or None."""
        self.com_height_m = plan.com_start_z_m
        """The CoM's height at the start: its reference goes from here to the LIPM plane in the initial stand."""
        walk = TimedWalk.start(
            plan.pattern, plan.com_start_z_m, self.gait.com_height_m, self.config.planner.initial_stand_s
        )
        self.declare_run_state(walk)
        q = self.queries
        self.declare_ports(
            q.nq + q.nv, walk.table.row(walk.pattern, 0, {}), self.config.controller.period_s, self._update
        )

    # ---------------------------------------------------------------- the run pipeline's read-outs
    @property
    def timed_walk(self) -> TimedWalk:
        """The run state of the context last simulated (the pattern as replanned, the swings, the events)."""
        return self.last_run_state

    def report(self) -> dict:
        """The plan's pelvis pitch share, LIPM plane and momentum model (docs/outputs.md)."""
        return self.plan_report()

    def knee_height_margin_m(self, geometry=None) -> np.ndarray:
        """(n,) :func:`drake_lipm.robot.reach.hip_height_margin_m` of the plan at ``controller.knee_min_rad``."""
        geometry = geometry if geometry is not None else leg_geometry(self.robot)
        return knee_height_margin_m(self.pattern, self.gait, geometry, self.config)

    # ---------------------------------------------------------------- the tick
    def _update(self, context, discrete_state):
        walk = self.run_state(context)
        t = context.get_time()
        self.queries.set_state(self.state_input.Eval(context))
        # the bound method is made per tick: kept on the system it would hold the system alive (drake_lipm.lifetime)
        correct = self._correct_foothold if self.config.planner.replan_footsteps else None
        follow = self.config.planner.follow_measured_feet
        follow = self.config.controller.kind != "ikpd" if follow is None else follow
        _, row = walk.tick(t, self.queries, self.gait, self.config.planner.touchdown_height_m, correct, follow)
        discrete_state.get_mutable_vector(0).SetFromVector(row)

    def _correct_foothold(self, fs: list, j: int, ps: np.ndarray, k: int):
        """Footstep j + 1 moved by eq. 42 from the measured CoM state at the start of support j."""
        gait, pat = self.gait, self.timed_walk.pattern
        com, vel = self.queries.com_m()[:2], self.queries.com_velocity_mps()[:2]
        target = fs[j + 1]
        sigma = 1.0 if target.side == "left" else -1.0

        def foothold(c, v):
            x_end, v_end = lipm_transition(c - ps[:2], v, gait.single_support_s, gait.tc_s)
            c_next = ps[:2] + x_end + v_end * gait.double_support_s
            return place_next_foot(gait, c_next, v_end, target.yaw_rad, sigma)

        delta = foothold(com, vel) - foothold(pat.com[k], pat.com_vel[k])
        norm = float(np.hypot(*delta))
        limit = MAX_CORRECTION_PER_COM_HEIGHT * self.robot.nominal_com_height_m
        if norm > limit:
            delta *= limit / norm
        return moved_footstep(target, target.x_m + delta[0], target.y_m + delta[1])
