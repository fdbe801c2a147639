"""Footstep sequences of the ideal 3D-LIPM walk with direction control (Kajita 2001 sections 4.2-4.3).

The pendulum walks in single supports of duration T_s (zero-input LIPM about the support foot,
eq. 41) joined by double supports of duration T_dbl crossed at constant velocity (eq. 43). Before
each step the reference XY frame is rotated by the turn per step (section 4.3) and the foothold is
chosen by the placement law (eq. 42) on both axes of that frame, aiming at the end-of-support state
of the periodic walk of the commanded step length and width. The left foot swings first.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.errors import FootstepPlanError
from drake_lipm.lipm.dynamics import lipm_transition, time_constant_s
from drake_lipm.lipm.placement import (
    periodic_lateral_amplitude_m,
    periodic_sagittal_state,
    placement_initial_position_m,
)
from drake_lipm.lipm.planar import rotation


@dataclasses.dataclass(frozen=True)
class GaitParameters:
    """The commanded gait: lengths in m, angles in rad, durations in s."""

    steps: int
    step_length_m: float
    step_width_m: float
    turn_per_step_rad: float
    single_support_s: float
    double_support_s: float
    com_height_m: float
    weight_position: float = 1.0
    weight_velocity: float = 1.0

    @property
    def tc_s(self) -> float:
        """T_c = sqrt(z_c / g)."""
        return time_constant_s(self.com_height_m)


@dataclasses.dataclass(frozen=True)
class Footstep:
    """One stance of one foot: where the sole centre is and when the foot is on the ground."""

    index: int
    side: str
    """``left`` or ``right``."""
    x_m: float
    y_m: float
    yaw_rad: float
    t_touchdown_s: float | None
    """None for a foot standing there at the start."""
    t_liftoff_s: float | None
    """None for a foot still standing there at the end."""


@dataclasses.dataclass(frozen=True)
class SupportPhase:
    """A single support on ``footstep``: CoM state relative to the world at its start and end."""

    footstep: int
    t_start_s: float
    t_end_s: float
    com_start_m: np.ndarray
    vel_start_mps: np.ndarray
    com_end_m: np.ndarray
    vel_end_mps: np.ndarray
    frame_yaw_rad: float


@dataclasses.dataclass(frozen=True)
class FootstepPlan:
    """Footsteps (the two initial stances first) and the ideal pendulum's single supports."""

    gait: GaitParameters
    footsteps: list
    supports: list

    @property
    def final_yaw_rad(self) -> float:
        """Heading of the last frame, the planned final heading."""
        return self.gait.steps * self.gait.turn_per_step_rad


def periodic_start_state(gait: GaitParameters, sigma: float):
    """Local-frame CoM state (position, velocity) relative to the support foot at the start of a periodic support.

    ``sigma`` is +1 for a left support foot and -1 for a right one.
    """
    tc = gait.tc_s
    x_bar, v_bar = periodic_sagittal_state(gait.step_length_m, gait.single_support_s, gait.double_support_s, tc)
    b = periodic_lateral_amplitude_m(gait.step_width_m, gait.single_support_s, gait.double_support_s, tc)
    h = gait.single_support_s / (2.0 * tc)
    return np.array([-x_bar, -sigma * b * math.cosh(h)]), np.array([v_bar, sigma * b / tc * math.sinh(h)])


def periodic_end_state(gait: GaitParameters, sigma: float):
    """Local-frame CoM state relative to the support foot at the end of a periodic support (the target of eq. 42)."""
    pos, vel = periodic_start_state(gait, sigma)
    return np.array([-pos[0], pos[1]]), np.array([vel[0], -vel[1]])


def place_next_foot(
    gait: GaitParameters, com_m: np.ndarray, vel_mps: np.ndarray, frame_yaw_rad: float, sigma_next: float
) -> np.ndarray:
    """World xy of the next foothold from the CoM state at the start of its support (eq. 42 on both frame axes)."""
    rot = rotation(frame_yaw_rad)
    v_local = rot.T @ vel_mps
    target_pos, target_vel = periodic_end_state(gait, sigma_next)
    x_i = np.array(
        [
            placement_initial_position_m(
                target_pos[k],
                target_vel[k],
                v_local[k],
                gait.single_support_s,
                gait.tc_s,
                gait.weight_position,
                gait.weight_velocity,
            )
            for k in range(2)
        ]
    )
    return com_m - rot @ x_i


def _next_start_state(gait: GaitParameters, rel_m: np.ndarray, vel_mps: np.ndarray, sigma_next: float):
    """One step of the ideal walk in the support frame: local start state -> next support's local start state."""
    x_end, v_end = lipm_transition(rel_m, vel_mps, gait.single_support_s, gait.tc_s)
    com = x_end + v_end * gait.double_support_s
    foot = place_next_foot(gait, com, v_end, gait.turn_per_step_rad, sigma_next)
    rot = rotation(gait.turn_per_step_rad)
    return rot.T @ (com - foot), rot.T @ v_end


def steady_start_state(gait: GaitParameters, tolerance_m: float = 1e-12, max_iterations: int = 500):
    """Local start state (relative to a right support foot, in its frame) of the steady turning walk.

    On a straight walk this is the periodic state; with a turn per step the fixed point of two steps of
    the placement law differs slightly from it. Starting there makes a circle of 2*pi/turn steps close
    on itself (Kajita 2001 Fig. 7). Raises :class:`FootstepPlanError` when the iteration does not settle.
    """
    rel, vel = periodic_start_state(gait, -1.0)
    for _ in range(max_iterations):
        mid_rel, mid_vel = _next_start_state(gait, rel, vel, +1.0)
        new_rel, new_vel = _next_start_state(gait, mid_rel, mid_vel, -1.0)
        change = max(np.max(np.abs(new_rel - rel)), gait.tc_s * np.max(np.abs(new_vel - vel)))
        rel, vel = new_rel, new_vel
        if not np.all(np.isfinite(rel)):
            break
        if change < tolerance_m:
            return rel, vel
    raise FootstepPlanError(
        "the turning gait has no steady state the placement law settles on; reduce the turn per step"
    )


def plan_footsteps(gait: GaitParameters, start_xy_yaw=(0.0, 0.0, 0.0), t_first_support_s: float = 0.0) -> FootstepPlan:
    """Footsteps and supports of the ideal walk starting in its steady state (:func:`steady_start_state`).

    The feet start side by side ``step_width_m`` apart about ``start_xy_yaw``; the right foot is
    the first support, the left foot swings first. Step ``k`` (k = 1..steps) lands at the end of
    the k-th single support, with yaw k * turn_per_step. Raises :class:`FootstepPlanError` for a
    gait the pendulum cannot walk.
    """
    if gait.steps < 1:
        raise FootstepPlanError("a footstep plan needs at least 1 step")
    if gait.step_width_m <= 0.0 or gait.com_height_m <= 0.0:
        raise FootstepPlanError("step width and CoM height must be positive")
    x0, y0, yaw0 = start_xy_yaw
    rot0 = rotation(yaw0)
    half = 0.5 * gait.step_width_m
    left0 = np.array([x0, y0]) + rot0 @ [0.0, half]
    right0 = np.array([x0, y0]) + rot0 @ [0.0, -half]
    period = gait.single_support_s + gait.double_support_s
    feet = [("left", left0, yaw0), ("right", right0, yaw0)]
    pos_l, vel_l = steady_start_state(gait)
    com = right0 + rot0 @ pos_l
    vel = rot0 @ vel_l
    supports = []
    for k in range(gait.steps):
        support = feet[k + 1]
        t0 = t_first_support_s + k * period
        rel = com - support[1]
        x_end, v_end = lipm_transition(rel, vel, gait.single_support_s, gait.tc_s)
        com_end = support[1] + x_end
        supports.append(SupportPhase(k + 1, t0, t0 + gait.single_support_s, com, vel, com_end, v_end, support[2]))
        com = com_end + v_end * gait.double_support_s
        vel = v_end
        next_yaw = yaw0 + (k + 1) * gait.turn_per_step_rad
        side = "left" if k % 2 == 0 else "right"
        sigma_next = 1.0 if side == "left" else -1.0
        foot = place_next_foot(gait, com, vel, next_yaw, sigma_next)
        if not np.all(np.isfinite(foot)):
            raise FootstepPlanError(f"step {k + 1}: the placement law gave a non-finite foothold")
        feet.append((side, foot, next_yaw))
    footsteps = []
    for i, (side, xy, yaw) in enumerate(feet):
        t_down = None if i < 2 else t_first_support_s + (i - 2) * period + gait.single_support_s
        # foot i swings during single support i (which stands on foot i + 1), if that support exists
        t_lift = t_first_support_s + i * period if i < gait.steps else None
        footsteps.append(Footstep(i, side, float(xy[0]), float(xy[1]), float(yaw), t_down, t_lift))
    return FootstepPlan(gait, footsteps, supports)


def beside(x_m: float, y_m: float, yaw_rad: float, side: str, step_width_m: float):
    """World (x, y) of a ``side`` foot standing ``step_width_m`` beside a foot at (x, y) with heading ``yaw_rad``."""
    sign = 1.0 if side == "left" else -1.0
    return x_m - math.sin(yaw_rad) * sign * step_width_m, y_m + math.cos(yaw_rad) * sign * step_width_m


def closing_footstep(footsteps: list, step_width_m: float, period_s: float, single_support_s: float) -> list:
    """The footsteps with one closing step added: the trailing foot set down beside the last one.

    A walk planned by the placement law ends mid-stride, with the last foothold placed for a walk
    that goes on; stopping there would need a CoM far behind the front foot. The closing step puts
    the feet side by side, ``step_width_m`` apart, with the last heading, so the robot stands over
    both feet (and a circle of 2 pi / turn steps ends where it started). Times follow the walk's
    period.
    """
    last, trailing = footsteps[-1], footsteps[-2]
    side = trailing.side
    x, y = beside(last.x_m, last.y_m, last.yaw_rad, side, step_width_m)
    t_lift = None if last.t_touchdown_s is None else last.t_touchdown_s + period_s - single_support_s
    out = list(footsteps)
    out[-2] = dataclasses.replace(trailing, t_liftoff_s=t_lift)
    t_down = None if t_lift is None else t_lift + single_support_s
    out.append(Footstep(len(footsteps), side, x, y, last.yaw_rad, t_down, None))
    return out
