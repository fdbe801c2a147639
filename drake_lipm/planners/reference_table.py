"""The references of a walking pattern's samples, one row each, and the rows' contact overrides.

A tick reads its sample's row, overriding a foot's schedule where touchdown detection says otherwise
(:mod:`drake_lipm.planners.touchdown`). The table holds a window of rows ahead of the tick, filled from the
pattern when a read leaves it and rewritten from the replanned sample on at a replan. Row layout:
:mod:`drake_lipm.planners.references`.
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


WINDOW_SAMPLES = 2000
"""Rows a :class:`ReferenceTable` holds: from the sample last read outside them, this many ahead (2 s at 1 kHz)."""


def landing_index(stance, k: int) -> int:
    """The first support sample at or after sample ``k`` of a foot's ``stance`` flags (the last sample if none)."""
    for lo in range(k, len(stance), WINDOW_SAMPLES):
        ahead = np.asarray(stance[lo : lo + WINDOW_SAMPLES], dtype=bool)
        if ahead.any():
            return lo + int(np.argmax(ahead))
    return len(stance) - 1


class ReferenceTable:
    """(n, refs.SIZE) references of a pattern's samples, held for a window ahead of the sample being read.

    A row depends on its own sample of the pattern only, so the table keeps :data:`WINDOW_SAMPLES` rows from the
    first sample read outside them, filled from the pattern, instead of the whole walk's (480 bytes a sample,
    twice: the planner's initial run state and the context's; docs/performance.md). :meth:`all_rows` gives the
    whole table, for analysis.

    Args:
        com_start_z_m: The CoM's height at the start; its reference moves to the plane during the initial stand.
        com_plane_z_m: The LIPM plane's height.
        initial_stand_s: Length of the initial stand in [s].
    """

    def __init__(self, com_start_z_m: float, com_plane_z_m: float, initial_stand_s: float):
        self.com_start_z_m, self.com_plane_z_m, self.initial_stand_s = com_start_z_m, com_plane_z_m, initial_stand_s
        self._rows = np.zeros((0, refs.SIZE))
        self._start = 0  # the sample of self._rows[0]
        self._n = 0  # the pattern's samples when the rows were filled

    def build(self, pat, k_from: int = 0) -> None:
        """The pattern ``pat`` was (re)planned from sample ``k_from`` on: rewrite the rows held from there."""
        stop = self._start + len(self._rows)
        if k_from <= self._start or len(pat.t) != self._n:
            self._rows = self._rows[:0]  # nothing held is kept: the next read fills a window
        elif k_from < stop:
            self._write(pat, k_from, stop)

    def all_rows(self, pat) -> np.ndarray:
        """Every sample's row of ``pat`` (a new array)."""
        table = ReferenceTable(self.com_start_z_m, self.com_plane_z_m, self.initial_stand_s)
        table._rows = np.zeros((len(pat.t), refs.SIZE))
        table._write(pat, 0, len(pat.t))
        return table._rows

    def _fill(self, pat, k: int) -> None:
        """Hold the rows from sample ``k`` (a fresh array: rows returned earlier stay as they were)."""
        stop = min(len(pat.t), k + WINDOW_SAMPLES)
        self._rows, self._start, self._n = np.zeros((stop - k, refs.SIZE)), k, len(pat.t)
        self._write(pat, k, stop)

    def _write(self, pat, k0: int, k1: int) -> None:
        """Write samples k0 to k1 (exclusive) of ``pat`` into the rows held."""
        s = refs.SLICES
        r = slice(k0, k1)
        table = self._rows[k0 - self._start : k1 - self._start]
        com_z = height_transfer(self.com_start_z_m, self.com_plane_z_m, pat.t[r], self.initial_stand_s)
        table[:, s["com"]] = np.column_stack([pat.com[r], com_z[:, 0]])
        table[:, s["com_vel"]] = np.column_stack([pat.com_vel[r], com_z[:, 1]])
        table[:, s["com_acc"]] = np.column_stack([pat.com_acc[r], com_z[:, 2]])
        table[:, s["zmp"]] = pat.zmp_ref[r]
        table[:, s["momentum"]] = pat.momentum[r]
        table[:, s["momentum_rate"]] = pat.momentum_rate[r]
        table[:, s["base_yaw"]] = np.column_stack([pat.base_yaw[r], pat.base_yaw_rate[r], pat.base_yaw_acc[r]])
        table[:, s["base_pitch"]] = pat.base_pitch[r]
        for side in SIDES:
            f = pat.feet[side]
            table[:, s[f"{side}_stance"].start] = f["stance"][r]
            for name in ("pos", "vel", "acc"):
                table[:, s[f"{side}_{name}"]] = f[name][r]
            table[:, s[f"{side}_yaw"]] = np.column_stack([f["yaw"][r], f["yaw_rate"][r], f["yaw_acc"][r]])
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
        if not self._start <= k < self._start + len(self._rows):
            self._fill(pat, k)
        if not override:
            return self._rows[k - self._start]
        out = self._rows[k - self._start].copy()
        s = refs.SLICES
        for side, (kind, value) in override.items():
            f = pat.feet[side]
            landing = landing_index(f["stance"], k)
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
