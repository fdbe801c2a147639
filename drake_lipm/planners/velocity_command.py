"""A commanded walking velocity that changes during a run, and the footsteps that walk it.

:class:`VelocityCommand` is the profile of the ``command.*`` keys: stand until ``start_s``, ramp the
forward speed (along the heading) to ``speed_mps`` over ``ramp_s``, turn at ``turn_rate_radps``
during [``turn_start_s``, ``turn_start_s`` + ``turn_duration_s``), ramp back to 0 from ``stop_s``, then
stand. The heading is the integral of the turn rate; the commanded CoM velocity in the world is the
speed along the heading.

:func:`command_footsteps` lays the footsteps of that profile: the two initial stances side by side,
then one step per period (single + double support) whose midline advances by the mean commanded
speed over that period times the period, along the heading at its end, each foot half the step width
to its side of the midline; a closing step sets the feet side by side. The LIPM MPC then tracks the
commanded velocity and adapts these footholds (they are its nominal places).
"""

from __future__ import annotations

import math

import numpy as np

from drake_lipm.config import CommandConfig
from drake_lipm.errors import FootstepPlanError
from drake_lipm.lipm.footsteps import Footstep, closing_footstep

SAMPLES_PER_S = 1000


class VelocityCommand:
    """The ``command.*`` profile: speed(t), turn rate(t), heading(t), world velocity(t)."""

    def __init__(self, config: CommandConfig, heading0_rad: float = 0.0):
        self.config = config
        self.heading0_rad = heading0_rad
        c = config
        self.end_s = c.stop_s + c.ramp_s
        n = int(math.ceil((self.end_s + 5.0) * SAMPLES_PER_S)) + 1
        self._t = np.arange(n) / SAMPLES_PER_S
        rate = np.where(
            (self._t >= c.turn_start_s) & (self._t < c.turn_start_s + c.turn_duration_s), c.turn_rate_radps, 0.0
        )
        self._heading = heading0_rad + np.concatenate([[0.0], np.cumsum(rate[:-1]) / SAMPLES_PER_S])

    def speed(self, t: float) -> float:
        """Commanded forward speed, m/s."""
        c = self.config
        if t < c.start_s or t >= c.stop_s + c.ramp_s:
            return 0.0
        up = min(1.0, (t - c.start_s) / c.ramp_s) if c.ramp_s > 0 else 1.0
        down = min(1.0, max(0.0, (c.stop_s + c.ramp_s - t) / c.ramp_s)) if c.ramp_s > 0 else 1.0
        return c.speed_mps * min(up, down)

    def heading(self, t: float) -> float:
        """Commanded heading, rad."""
        i = min(len(self._t) - 1, max(0, int(round(t * SAMPLES_PER_S))))
        return float(self._heading[i])

    def velocity(self, t: float) -> np.ndarray:
        """Commanded CoM velocity in the world, (2,) m/s."""
        h = self.heading(t)
        return self.speed(t) * np.array([math.cos(h), math.sin(h)])

    def mean_speed(self, t0: float, t1: float) -> float:
        """Mean commanded speed over [t0, t1]."""
        ts = np.linspace(t0, t1, 21)
        return float(np.mean([self.speed(t) for t in ts]))


def command_footsteps(
    command: VelocityCommand, start_xy_yaw, step_width_m: float, single_support_s: float, double_support_s: float
) -> list:
    """Footsteps of the commanded walk (module text): initial stances, steps, closing step.

    The first single support starts at ``command.config.start_s``. Raises FootstepPlanError when
    the profile asks for no step at all.
    """
    period = single_support_s + double_support_s
    t0 = command.config.start_s
    steps = int(math.ceil((command.end_s - t0) / period))
    if steps < 1 or command.config.speed_mps <= 0.0:
        raise FootstepPlanError("the velocity command asks for no step (command.speed_mps and stop_s)")
    x0, y0, yaw0 = start_xy_yaw
    half = 0.5 * step_width_m
    mid = np.array([x0, y0], dtype=float)

    def beside(point, yaw, side):
        sign = 1.0 if side == "left" else -1.0
        return point + sign * half * np.array([-math.sin(yaw), math.cos(yaw)])

    feet = [
        Footstep(0, "left", *beside(mid, yaw0, "left"), yaw0, None, t0),
        Footstep(1, "right", *beside(mid, yaw0, "right"), yaw0, None, t0 + period),
    ]
    for k in range(1, steps + 1):
        t_lift = t0 + (k - 1) * period
        yaw = command.heading(t_lift + period)
        advance = command.mean_speed(t_lift, t_lift + period) * period
        mid = mid + advance * np.array([math.cos(yaw), math.sin(yaw)])
        side = "left" if k % 2 == 1 else "right"
        x, y = beside(mid, yaw, side)
        t_down = t_lift + single_support_s
        feet.append(
            Footstep(k + 1, side, float(x), float(y), float(yaw), t_down, t_down + period if k < steps else None)
        )
    return closing_footstep(feet, step_width_m, period, single_support_s)
