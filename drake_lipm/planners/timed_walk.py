"""The run state of a planner that follows a timed walking pattern, and its per-tick contact logic.

The placement planner and the MPC share it: the pattern, its reference table, the feet's swing state and
the next single support. Per tick (:meth:`TimedWalk.tick`) the pattern is read at the current time and
its contact schedule overridden from the measured state (:mod:`drake_lipm.planners.touchdown`); at each
planned lift-off (:meth:`TimedWalk.lift_off`) the swing starts from where the foot really is, the stance
footstep moves to where the stance foot really is, the closing step goes beside the real last foot, and a
planner may correct the next foothold (the placement law) before the pattern is replanned from that instant.
"""

from __future__ import annotations

import dataclasses

from drake_lipm.lipm.footsteps import GaitParameters, beside
from drake_lipm.planners.base import RunState
from drake_lipm.planners.model_queries import ModelQueries
from drake_lipm.planners.pattern import SIDES, WalkingPattern, moved_footstep
from drake_lipm.planners.reference_table import ReferenceTable
from drake_lipm.planners.touchdown import SwingTracker


@dataclasses.dataclass
class TimedWalk(RunState):
    """What changes while a pattern is walked (kept in the planner's Context)."""

    pattern: WalkingPattern
    table: ReferenceTable
    swings: SwingTracker = dataclasses.field(default_factory=SwingTracker)
    next_support: int = 1
    """Index of the footstep whose single support starts next."""

    @classmethod
    def start(cls, pattern: WalkingPattern, com_start_z_m: float, plane_z_m: float, initial_stand_s: float):
        """The state before the first tick: the pattern and its table."""
        table = ReferenceTable(com_start_z_m, plane_z_m, initial_stand_s)
        table.build(pattern)
        return cls(pattern, table)

    @property
    def events(self) -> list:
        """(t_s, kind, side, footstep index) for every lift-off and touchdown seen."""
        return self.swings.events

    def tick(
        self, t: float, queries: ModelQueries, gait: GaitParameters, threshold_m: float, correct=None, follow=True
    ):
        """(sample index, references row) at ``t``; a planned lift-off first calls :meth:`lift_off`."""
        pat = self.pattern
        k = pat.index(t)
        if self.next_support <= pat.n_steps and t + 1e-9 >= pat.support_start_s(self.next_support):
            self.lift_off(t, k, queries, gait, correct, follow)
            k = pat.index(t)
        planned = {side: bool(pat.feet[side]["stance"][k]) for side in SIDES}
        override = self.swings.overrides(t, planned, queries.lowest_corner_m, threshold_m, gait.single_support_s)
        return k, self.table.row(pat, k, override)

    def lift_off(self, t: float, k: int, queries: ModelQueries, gait: GaitParameters, correct=None, follow=True):
        """Start of single support j (see the module text).

        ``correct(footsteps, j, stance_pose, k)``, when given, returns the next footstep (index j + 1) corrected
        from the measured state; it is not called for the closing step. With ``follow`` False the footsteps stay
        as planned (an open-loop pattern): only the swing's contact tracking starts.
        """
        if not follow:
            self.next_support += 1
            self.swings.lift_off(t, self.pattern.footsteps[self.next_support - 2].side, self.next_support - 2,
                                 self.next_support)  # fmt: skip
            return
        queries.set_velocities()
        j = self.next_support
        self.next_support += 1
        pat = self.pattern
        fs = list(pat.footsteps)
        stance, swing = fs[j], fs[j - 1]
        ps, pw = queries.sole_pose(stance.side), queries.sole_pose(swing.side)
        fs[j] = moved_footstep(stance, *ps)
        fs[j - 1] = moved_footstep(swing, *pw)
        self.swings.lift_off(t, swing.side, j - 1, j + 1)
        if j + 1 == len(fs) - 1 and gait.steps > 0:  # the closing step: beside the real last foot
            x, y = beside(ps[0], ps[1], ps[2], fs[j + 1].side, gait.step_width_m)
            fs[j + 1] = moved_footstep(fs[j + 1], x, y, ps[2])
        elif correct is not None:
            fs[j + 1] = correct(fs, j, ps, k)
        pat.replan(t, fs, pat.com[k])
        self.table.build(pat, k)


class PatternReadouts:
    """The run pipeline's read-outs of a planner that follows a :class:`TimedWalk` (placement, MPC).

    The planner provides ``timed_walk`` (its run state's timed walk), ``gait``, ``trunk_pitch_share`` and
    ``momentum_model``.
    """

    @property
    def pattern(self) -> WalkingPattern:
        """The walking pattern as currently planned."""
        return self.timed_walk.pattern

    @property
    def events(self) -> list:
        """(t_s, kind, side, footstep index) for every lift-off and touchdown the planner saw."""
        return self.timed_walk.events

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

    def plan_report(self) -> dict:
        """The plan's pelvis pitch share, LIPM plane and momentum model (docs/outputs.md)."""
        return {
            "trunk_pitch_share": self.trunk_pitch_share,
            "planned_com_height_m": self.gait.com_height_m,
            "momentum_model": self.momentum_model,
        }
