"""Touchdown and lift-off from the measured state, against a timed contact schedule.

* touchdown: a swinging foot becomes a support as soon as one of its sole corners is within
  ``planner.touchdown_height_m`` of the ground after ``EARLY_FRACTION`` of its swing (early touchdown: the
  swing ends there instead of pushing the foot down); at the planned touchdown a foot that has not arrived
  keeps descending at ``LATE_DESCENT_MPS`` until a corner is down (late touchdown), for at most ``LATE_LIMIT_S``;
* lift-off is the planned start of a single support; the swing then starts from where the foot really is.
"""

from __future__ import annotations

import dataclasses

LATE_DESCENT_MPS = 0.02
"""Descent speed of a swing foot past its planned touchdown, m/s."""
LATE_LIMIT_S = 0.1
"""How long past its planned touchdown a foot may still be descending before it counts as landed, s."""
EARLY_FRACTION = 0.6
"""Share of the swing after which a corner on the ground is a touchdown."""

SIDES = ("left", "right")


def landed(u: float, lowest_corner_m: float, threshold_m: float, single_support_s: float, planned_down: bool) -> bool:
    """Whether a swinging foot has touched down, ``u`` into its swing with its lowest corner that high.

    Before the planned touchdown: a corner within ``threshold_m`` after EARLY_FRACTION of the swing. After it:
    within three times that, or LATE_LIMIT_S past the planned touchdown whatever the height.
    """
    late = u >= 1.0 + LATE_LIMIT_S / single_support_s
    if not planned_down:
        return u >= EARLY_FRACTION and lowest_corner_m <= threshold_m
    return lowest_corner_m <= 3.0 * threshold_m or late


def descend_late(pos, vel, late_s: float) -> None:
    """A swing foot ``late_s`` >= 0 past its planned touchdown keeps descending at LATE_DESCENT_MPS (in place)."""
    if late_s >= 0.0:
        pos[2] -= LATE_DESCENT_MPS * late_s
        vel[2] = -LATE_DESCENT_MPS


@dataclasses.dataclass
class SwingTracker:
    """Per foot: swinging or not, when it lifted off, which footstep it swings to, when it touched down."""

    swinging: dict = dataclasses.field(default_factory=lambda: {s: False for s in SIDES})
    touch_s: dict = dataclasses.field(default_factory=lambda: {s: None for s in SIDES})
    """Time of the detected touchdown of the current swing (None before it)."""
    start_s: dict = dataclasses.field(default_factory=dict)
    target: dict = dataclasses.field(default_factory=dict)
    """side -> index of the footstep the swing lands on."""
    events: list = dataclasses.field(default_factory=list)
    """(t_s, kind, side, footstep index) for every lift-off and touchdown seen."""

    def lift_off(self, t: float, side: str, footstep: int, target: int) -> None:
        """The foot on ``footstep`` leaves the ground at ``t`` toward footstep ``target``."""
        self.start_s[side], self.target[side], self.touch_s[side] = t, target, None
        self.events.append((t, "liftoff", side, footstep))

    def swing_fraction(self, side: str, t: float, single_support_s: float) -> float:
        """How far into its swing a foot is (0 at lift-off, 1 at the planned touchdown)."""
        return (t - self.start_s.get(side, t)) / single_support_s

    def landed_early(self, side: str) -> bool:
        """True while a swinging foot has touched down before its planned touchdown."""
        return self.swinging[side] and self.touch_s[side] is not None

    def overrides(self, t: float, planned_stance: dict, lowest_corner_m, threshold_m: float, single_support_s: float):
        """Side -> ("landed", 0) or ("late", s) where the measured contact departs from the schedule.

        ``planned_stance``: side -> whether the schedule has the foot down now; ``lowest_corner_m(side)`` the
        height of the foot's lowest sole corner (read only where needed).
        """
        override = {}
        for side in SIDES:
            planned = planned_stance[side]
            if not planned:
                self.swinging[side] = True
            if not self.swinging[side]:
                continue
            u = self.swing_fraction(side, t, single_support_s)
            if self.touch_s[side] is None and (planned or u >= EARLY_FRACTION):
                if landed(u, lowest_corner_m(side), threshold_m, single_support_s, planned):
                    self.touch_s[side] = t
                    self.events.append((t, "touchdown", side, self.target.get(side, -1)))
            if self.touch_s[side] is not None:
                if planned:
                    self.swinging[side], self.touch_s[side] = False, None
                else:
                    override[side] = ("landed", 0.0)
            elif planned:
                override[side] = ("late", max(0.0, t - (self.start_s.get(side, t) + single_support_s)))
        return override
