"""Per-footstep analysis for ``steps.csv``: stances found in the simulated contacts, slip measured on the feet.

A stance is a run of ticks in which the plant reports contact on that foot (gaps shorter than
``GAP_S`` are bridged: a corner that bounces for a tick does not end a stance). The k-th stance of
a foot is matched to that foot's k-th footstep of the plan. Slip is the horizontal drift of the
sole centre and the change of its yaw between touchdown and lift-off; ``max_slip_mps`` is the
largest contact-point slip speed and ``max_friction_ratio`` the largest foot-level friction ratio
(outputs.md) within the stance.
"""

from __future__ import annotations

import math

import numpy as np

from drake_lipm.lipm.planar import wrap_angle
from sims.metrics import FOOT_PREFIX

GAP_S = 0.03


def _segments(t: np.ndarray, contact: np.ndarray):
    """(start index, end index inclusive) of contact runs with short gaps bridged."""
    on = np.flatnonzero(contact > 0.5)
    if len(on) == 0:
        return []
    segments = []
    start = prev = on[0]
    for i in on[1:]:
        if t[i] - t[prev] > GAP_S + 1e-9:
            segments.append((start, prev))
            start = i
        prev = i
    segments.append((start, prev))
    return segments


def step_rows(series, footsteps) -> list:
    """One dict per footstep (keys of :data:`sims.outputs.STEPS_COLUMNS`), in footstep order.

    ``series.column(name)`` gives a timeseries column (:mod:`sims.timeseries`); one foot's columns are read at a time.
    """
    t = series.column("t_s")
    col = series.column
    out = []
    by_side = {}
    for step in footsteps:
        by_side.setdefault(step.side, []).append(step)
    for side, steps in by_side.items():
        p = FOOT_PREFIX[side]
        x, y, yaw = col(p + "x_m"), col(p + "y_m"), col(p + "yaw_rad")
        slip, ratio = col(p + "slip_mps"), col(p + "friction_ratio")
        segments = _segments(t, col(p + "contact"))
        for step, segment in zip(steps, segments):
            i0, i1 = segment
            at_end = i1 == len(t) - 1
            d_yaw = float(wrap_angle(yaw[i1] - yaw[i0]))
            out.append(
                {
                    "step": step.index,
                    "foot": side,
                    "t_touchdown_s": float(t[i0]),
                    "t_liftoff_s": "" if at_end else float(t[i1]),
                    "planned_x_m": step.x_m,
                    "planned_y_m": step.y_m,
                    "planned_yaw_rad": step.yaw_rad,
                    "touchdown_x_m": float(x[i0]),
                    "touchdown_y_m": float(y[i0]),
                    "touchdown_yaw_rad": float(yaw[i0]),
                    "slip_m": float(math.hypot(x[i1] - x[i0], y[i1] - y[i0])),
                    "slip_yaw_rad": float(d_yaw),
                    "max_slip_mps": float(np.max(slip[i0 : i1 + 1])),
                    "max_friction_ratio": float(np.max(ratio[i0 : i1 + 1])),
                }
            )
    out.sort(key=lambda r: r["step"])
    return out


def walking_interval(step_rows_: list, initial_stances: int = 2):
    """(t_first_liftoff, t_last_touchdown) of the walk, or None when no step was taken.

    ``initial_stances``: the footsteps that are stances at the start (the planner's ``initial_stances``).
    """
    liftoffs = [r["t_liftoff_s"] for r in step_rows_ if r["step"] < initial_stances and r["t_liftoff_s"] != ""]
    touchdowns = [r["t_touchdown_s"] for r in step_rows_ if r["step"] >= initial_stances]
    if not liftoffs or not touchdowns:
        return None
    return min(liftoffs), max(touchdowns)
