"""The planned feet of a walking pattern: where each sole stands, and its swing from footstep to footstep.

``pat`` is a :class:`~drake_lipm.planners.pattern.WalkingPattern` (its gait, settings, footsteps and time grid).
"""

from __future__ import annotations

import numpy as np

from drake_lipm.lipm.swing import swing_trajectory

SIDES = ("left", "right")


def feet_trajectories(pat) -> dict:
    """Each foot's planned sole trajectory on ``pat``'s grid, side -> dict of arrays.

    ``pos``/``vel``/``acc`` (n, 3), ``yaw``/``yaw_rate``/``yaw_acc`` (n,), ``stance`` (n,) bool; the foot of
    footstep j - 2 swings to footstep j in single support j - 1.
    """
    g, s, fs = pat.gait, pat.settings, pat.footsteps
    n = len(pat.t)
    feet = {}
    for side in SIDES:
        feet[side] = {
            "pos": np.zeros((n, 3)),
            "vel": np.zeros((n, 3)),
            "acc": np.zeros((n, 3)),
            "yaw": np.zeros(n),
            "yaw_rate": np.zeros(n),
            "yaw_acc": np.zeros(n),
            "stance": np.ones(n, dtype=bool),
        }
    for side, idx in (("left", 0), ("right", 1)):
        f = fs[idx]
        feet[side]["pos"][:] = [f.x_m, f.y_m, s.ground_z_m]
        feet[side]["yaw"][:] = f.yaw_rad
    for j in range(2, len(fs)):
        prev, land = fs[j - 2], fs[j]
        side = land.side
        t_lo = pat.support_start_s(j - 1)
        i0 = pat.index(t_lo)
        i1 = pat.index(t_lo + g.single_support_s)
        tt = pat.t[i0 : i1 + 1] - t_lo
        pos, vel, acc, yaw, yaw_rate, yaw_acc = swing_trajectory(
            (prev.x_m, prev.y_m, s.ground_z_m),
            (land.x_m, land.y_m, s.ground_z_m),
            prev.yaw_rad,
            land.yaw_rad,
            g.single_support_s,
            s.swing_height_m,
            tt,
            s.swing_horizontal_fraction,
        )
        d = feet[side]
        d["pos"][i0 : i1 + 1], d["vel"][i0 : i1 + 1], d["acc"][i0 : i1 + 1] = pos, vel, acc
        d["yaw"][i0 : i1 + 1], d["yaw_rate"][i0 : i1 + 1], d["yaw_acc"][i0 : i1 + 1] = yaw, yaw_rate, yaw_acc
        d["stance"][i0 + 1 : i1] = False
        d["pos"][i1 + 1 :] = [land.x_m, land.y_m, s.ground_z_m]
        d["yaw"][i1 + 1 :] = yaw[-1]
    return feet
