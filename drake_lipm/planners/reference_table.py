"""The references of every sample of a walking pattern, one row each, and the rows' contact overrides.

A pattern-following planner writes the table once per plan (and from the replanned sample on at a
replan); a tick reads its row, overriding a foot's schedule where touchdown detection says otherwise
(:mod:`drake_lipm.planners.touchdown`). Row layout: :mod:`drake_lipm.planners.references`.
"""

from __future__ import annotations

import numpy as np

from drake_lipm.lipm.swing import quintic_blend
from drake_lipm.planners import references as refs
from drake_lipm.planners.touchdown import descend_late

SIDES = ("left", "right")


def height_transfer(z_start: float, z_plane: float, t: np.ndarray, stand_s: float) -> np.ndarray:
    """(n, 3) height, rate, acceleration: a rest-to-rest quintic from z_start to z_plane in 80 % of the stand."""
    out = np.zeros((len(t), 3))
    out[:, 0] = z_plane
    duration = 0.8 * stand_s
    if duration <= 0.0 or abs(z_plane - z_start) < 1e-9:
        return out
    s, ds, dds = quintic_blend(t / duration)
    d = z_plane - z_start
    out[:, 0] = z_start + d * s
    out[:, 1] = d * ds / duration
    out[:, 2] = d * dds / duration**2
    return out


class ReferenceTable:
    """(n, refs.SIZE) references of a pattern's samples.

    Args:
        com_start_z_m: The CoM's height at the start; its reference moves to the plane during the initial stand.
        com_plane_z_m: The LIPM plane's height.
        initial_stand_s: Length of the initial stand in [s].
    """

    def __init__(self, com_start_z_m: float, com_plane_z_m: float, initial_stand_s: float):
        self.com_start_z_m, self.com_plane_z_m, self.initial_stand_s = com_start_z_m, com_plane_z_m, initial_stand_s
        self.rows = None
        self.landing = {}
        """side -> index of the first support sample at or after each sample (where a swing lands)."""

    def build(self, pat, k_from: int = 0) -> None:
        """Write the rows of ``pat`` from sample ``k_from`` to the pattern's last build's end (``pat.end``).

        All rows when the length changed or ``k_from`` is 0 (the pattern's first build covers every sample).
        """
        s = refs.SLICES
        n = len(pat.t)
        if k_from <= 0 or self.rows is None or len(self.rows) != n:
            self.rows, k_from = np.zeros((n, refs.SIZE)), 0
        r = slice(k_from, n if k_from == 0 else pat.end)
        table = self.rows[r]
        com_z = height_transfer(self.com_start_z_m, self.com_plane_z_m, pat.t[r], self.initial_stand_s)
        table[:, s["com"]] = np.column_stack([pat.com[r], com_z[:, 0]])
        table[:, s["com_vel"]] = np.column_stack([pat.com_vel[r], com_z[:, 1]])
        table[:, s["com_acc"]] = np.column_stack([pat.com_acc[r], com_z[:, 2]])
        table[:, s["zmp"]] = pat.zmp_ref[r]
        table[:, s["momentum"]] = pat.momentum[r]
        table[:, s["momentum_rate"]] = pat.momentum_rate[r]
        table[:, s["base_yaw"]] = np.column_stack([pat.base_yaw[r], pat.base_yaw_rate[r], pat.base_yaw_acc[r]])
        table[:, s["base_pitch"]] = pat.base_pitch[r]
        self.landing = {}
        for side in SIDES:
            f = pat.feet[side]
            table[:, s[f"{side}_stance"].start] = f["stance"][r]
            for name in ("pos", "vel", "acc"):
                table[:, s[f"{side}_{name}"]] = f[name][r]
            table[:, s[f"{side}_yaw"]] = np.column_stack([f["yaw"][r], f["yaw_rate"][r], f["yaw_acc"][r]])
            idx = np.where(np.asarray(f["stance"], dtype=bool), np.arange(n), n - 1)
            self.landing[side] = np.minimum.accumulate(idx[::-1])[::-1]
        left = table[:, s["left_stance"].start] > 0.5
        right = table[:, s["right_stance"].start] > 0.5
        table[:, s["phase"].start] = np.where(left & right, 0, np.where(left, 1, 2))
        # the planned ZMP's place on the line between the sole centres: the left foot's share of the load
        pl, pr = pat.feet["left"]["pos"][r, :2], pat.feet["right"]["pos"][r, :2]
        d = pl - pr
        share = np.einsum("ij,ij->i", pat.zmp_ref[r] - pr, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        table[:, s["left_load_share"].start] = np.clip(share, 0.0, 1.0)
        table[:, s["command_vel"]] = pat.com_vel[r]

    def row(self, pat, k: int, override: dict) -> np.ndarray:
        """Row ``k`` with each overridden foot (side -> ("landed", 0) or ("late", seconds late)) changed.

        A landed foot is a support at its foothold; a late one keeps descending at LATE_DESCENT_MPS. The
        returned array is the table's own row when nothing is overridden: do not write into it.
        """
        if not override:
            return self.rows[k]
        out = self.rows[k].copy()
        s = refs.SLICES
        for side, (kind, value) in override.items():
            f = pat.feet[side]
            landing = self.landing[side][k]
            pos = f["pos"][landing].copy()
            vel = np.zeros(3)
            stance = 1.0 if kind == "landed" else 0.0
            if kind == "late":
                descend_late(pos, vel, value)
            out[s[f"{side}_stance"]] = stance
            out[s[f"{side}_pos"]], out[s[f"{side}_vel"]], out[s[f"{side}_acc"]] = pos, vel, 0.0
            out[s[f"{side}_yaw"]] = (f["yaw"][landing], 0.0, 0.0)
        left, right = out[s["left_stance"]][0] > 0.5, out[s["right_stance"]][0] > 0.5
        out[s["phase"]] = 0 if (left and right) else (1 if left else 2)
        return out
