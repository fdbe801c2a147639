"""The planned feet of a walking pattern: where each sole stands, and its swing from footstep to footstep.

``pat`` is a :class:`~drake_lipm.planners.pattern.WalkingPattern` (its gait, settings, footsteps and time grid).
"""

from __future__ import annotations

import numpy as np

from drake_lipm.lipm.swing import swing_trajectory

SIDES = ("left", "right")


def feet_trajectories(pat, k_from: int = 0, k_end: int | None = None, feet: dict | None = None) -> dict:
    """Each foot's planned sole trajectory on ``pat``'s grid, side -> dict of arrays.

    ``pos``/``vel``/``acc`` (n, 3), ``yaw``/``yaw_rate``/``yaw_acc`` (n,), ``stance`` (n,) bool; the foot of
    footstep j - 2 swings to footstep j in single support j - 1.

    Given ``feet`` (the arrays of an earlier plan of the same grid), only samples ``k_from`` to ``k_end``
    (exclusive) are written, in place, with the values a whole new computation gives there: a replan's window
    costs the swings that touch it, not the whole walk's. Without ``feet`` every sample is computed.
    """
    g, s, fs = pat.gait, pat.settings, pat.footsteps
    n = len(pat.t)
    if feet is None:
        feet, k_from, k_end = {}, 0, None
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
    k_from, k_end = max(0, k_from), (n if k_end is None else min(n, k_end))
    for side, idx in (("left", 0), ("right", 1)):
        f, d = fs[idx], feet[side]
        d["pos"][k_from:k_end] = [f.x_m, f.y_m, s.ground_z_m]
        d["yaw"][k_from:k_end] = f.yaw_rad
        for name in ("vel", "acc"):
            d[name][k_from:k_end] = 0.0
        d["yaw_rate"][k_from:k_end] = d["yaw_acc"][k_from:k_end] = 0.0
        d["stance"][k_from:k_end] = True
    next_same, seen = [None] * len(fs), {}
    for j in range(len(fs) - 1, 1, -1):  # the next footstep of the same foot, for each
        next_same[j] = seen.get(fs[j].side)
        seen[fs[j].side] = j
    for j in range(2, len(fs)):
        prev, land = fs[j - 2], fs[j]
        side = land.side
        t_lo = pat.support_start_s(j - 1)
        i0 = pat.index(t_lo)
        i1 = pat.index(t_lo + g.single_support_s)
        if i0 >= k_end:  # this swing and every later one start beyond the window
            break
        later = next_same[j]
        if i1 < k_from and later is not None and pat.index(pat.support_start_s(later - 1)) < k_from:
            continue  # this foot swings again before the window: its landing here is not seen there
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
        lo, hi = max(i0, k_from), min(i1 + 1, k_end)  # the swing's samples inside the window
        if lo < hi:
            part = slice(lo - i0, hi - i0)
            d["pos"][lo:hi], d["vel"][lo:hi], d["acc"][lo:hi] = pos[part], vel[part], acc[part]
            d["yaw"][lo:hi], d["yaw_rate"][lo:hi], d["yaw_acc"][lo:hi] = yaw[part], yaw_rate[part], yaw_acc[part]
            d["stance"][max(i0 + 1, k_from) : min(i1, k_end)] = False
        hold = max(i1 + 1, k_from)  # after the landing: standing on footstep j
        if hold < k_end:
            d["pos"][hold:k_end] = [land.x_m, land.y_m, s.ground_z_m]
            d["yaw"][hold:k_end] = yaw[-1]
            for name in ("vel", "acc"):
                d[name][hold:k_end] = 0.0
            d["yaw_rate"][hold:k_end] = d["yaw_acc"][hold:k_end] = 0.0
    return feet
