"""The legs' roll and pitch momentum of a walking pattern from the robot's solved postures (kinematic model).

The map (:class:`drake_lipm.robot.centroidal.MomentumMap`) solves the robot's posture on a grid along the plan
and gives the momentum matrix there; :func:`mapped_momentum` interpolates its entries to every sample and
applies them to the plan's task velocities. ``pat`` is a :class:`~drake_lipm.planners.pattern.WalkingPattern`
(which keeps the grid and the caches between passes and replans).
"""

from __future__ import annotations

import numpy as np

SIDES = ("left", "right")
MOMENTUM_GRID_S = 0.02
"""Spacing of the solved postures of the momentum map (a cubic spline between them)."""
MAP_COLUMNS = [2, 5, 6, 7, 8, 11, 12, 13, 14, 15, 16]
"""Task velocities a plan makes nonzero (drake_lipm.robot.centroidal.TASK_SIZE): the pelvis's and the soles' yaw
rates, the soles' velocities, the CoM's horizontal velocity."""


def mapped_momentum(pat, com_xy, vel3, k_from: int, postures_until: int | None) -> np.ndarray:
    """(n, 2) the legs' roll and pitch momentum on samples k_from to ``pat.end`` by :mod:`drake_lipm.robot.centroidal`.

    The postures put the pelvis on the heading turned by the planned counter-yaw (from the previous
    pass) and upright; the counter-yaw's rate enters through the solved postures too. Only the
    matrix entries that meet a nonzero planned velocity are kept and interpolated (MAP_COLUMNS).
    """
    from scipy.interpolate import CubicSpline

    from drake_lipm.robot.centroidal import task_velocities

    n_all, dt, end = len(pat.t), pat.settings.dt_s, pat.end
    psi = pat.counter_yaw if pat.counter_yaw is not None and len(pat.counter_yaw) == n_all else np.zeros((n_all, 3))
    com = np.column_stack([com_xy, np.full(len(com_xy), pat.gait.com_height_m)])
    if pat._matrix_grid is None:
        step = max(1, int(round(MOMENTUM_GRID_S / dt)))
        grid = np.unique(np.append(np.arange(0, n_all, step), n_all - 1))
        pat._matrix_grid = (grid, np.zeros((len(grid), 2, len(MAP_COLUMNS))))
        solve = np.ones(len(grid), dtype=bool)
    else:
        grid = pat._matrix_grid[0]
        solve = (grid >= k_from) & (grid < end)
        if postures_until is not None:
            solve &= grid <= postures_until
    grid, mats = pat._matrix_grid
    sel = np.flatnonzero(solve)
    if len(sel):
        j = grid[sel]
        full = pat.momentum_map.matrices(
            com[j - k_from],
            pat.heading[0][j] + psi[j, 0],
            [pat.feet[side]["yaw"][j] for side in SIDES],
            [pat.feet[side]["pos"][j] for side in SIDES],
        )
        mats[sel] = full[:, :2, MAP_COLUMNS]
    cached = pat._matrix_cache
    if len(sel) or cached is None or cached[0] != (k_from, end):
        first = max(0, int(np.searchsorted(grid, k_from, side="right")) - 2)
        last = min(len(grid), int(np.searchsorted(grid, end)) + 2)  # the grid a little past the window's end
        spline = CubicSpline(pat.t[grid[first:last]], mats[first:last].reshape(last - first, -1), axis=0)
        cached = pat._matrix_cache = ((k_from, end), spline(pat.t[k_from:end]).reshape(-1, 2, len(MAP_COLUMNS)))
    if pat._feet_velocity_cache is None or pat._feet_velocity_cache[0] != (k_from, end):
        feet = [pat.feet[side] for side in SIDES]
        vel = task_velocities(
            np.zeros(len(vel3)),
            [f["yaw_rate"][k_from:end] for f in feet],
            [f["vel"][k_from:end] for f in feet],
            np.zeros_like(vel3),
        )[:, MAP_COLUMNS]
        pat._feet_velocity_cache = ((k_from, end), vel)  # the soles' part: the same in every pass
    vel = pat._feet_velocity_cache[1].copy()
    vel[:, 0] = pat.heading[1][k_from:end] + psi[k_from:end, 1]  # the pelvis: the heading and its counter-yaw
    vel[:, 9:11] = vel3[:, :2]
    return np.einsum("nij,nj->ni", cached[1], vel)
