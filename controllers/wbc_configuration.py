"""One set of support feet of the whole-body QP: its preallocated buffers, and the orientation-error helper.

The controller (:mod:`controllers.wbc_system`) keeps one :class:`SupportConfiguration` per set of support feet
(left, right, both) and writes only the changing blocks into it each tick.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.model import RobotModel
from controllers.wbc_qp import WbcQpBuffers
from drake_lipm.config import ControllerConfig

SIDES = ("left", "right")
# rows of the stacked task matrix: CoM 3, ZMP 2, momentum 3, pelvis 3, then 6 per swing sole, then posture
ROW_COM, ROW_ZMP, ROW_MOMENTUM, ROW_BASE, ROW_SWING = 0, 3, 5, 8, 11


def yaw_orientation_error(yaw: float, rot) -> tuple:
    """World-frame small-angle rotation vector turning ``rot`` (3 x 3 or 3 x 4, nested rows) toward Rz(``yaw``).

    It is the axial part of E = Rz(yaw) rot^T, (E_21 - E_12, E_02 - E_20, E_10 - E_01) / 2, written
    out in floats (a control tick cannot afford numpy on 3 x 3 matrices).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    row0, row1, row2 = rot  # rows may carry more columns (a 3 x 4 pose): only the first three are read
    r00, r01, r02 = row0[0], row0[1], row0[2]
    r10, r11, r12 = row1[0], row1[1], row1[2]
    r20, r21 = row2[0], row2[1]
    return (
        0.5 * (r12 - s * r20 - c * r21),
        0.5 * (c * r20 - s * r21 - r02),
        0.5 * (s * r00 + c * r01 - c * r10 + s * r11),
    )


class SupportConfiguration:
    """The preallocated QP and Jacobian buffers of one set of support feet."""

    def __init__(self, stance: tuple, model: RobotModel, config: ControllerConfig, n_corner: int, kz: float, km: float):
        """``kz`` and ``km`` scale the ZMP and momentum rows (sqrt of their weights over m g)."""
        nv, n_u = model.nv, len(model.actuated_rows)
        self.stance = stance
        self.swing = tuple(side for side in SIDES if side not in stance)
        n_c = n_corner * len(stance)
        self.posture_row = ROW_SWING + 6 * len(self.swing)
        self.buffers = WbcQpBuffers(
            nv,
            model.actuated_rows,
            n_c,
            model.stance_rows * len(stance),
            self.posture_row + n_u,
            config.mu,
            config.f_min_N,
            model.tau_limit,
            config.weight_force,
            rows_per_foot=model.stance_rows,
        )
        a = self.buffers.task_a
        # a point foot cannot hold a moment about the vertical: the torso's yaw is left free (Razavi et al. Lemma 15)
        weight_yaw = 0.0 if model.point_feet else config.weight_base
        a[ROW_BASE : ROW_BASE + 3, :3] = np.diag(np.sqrt([config.weight_base_tilt] * 2 + [weight_yaw]))
        a[self.posture_row + np.arange(n_u), model.actuated_rows] = math.sqrt(config.weight_posture)
        self.contact_jacobian = np.zeros((3 * n_c, nv))
        rows = model.stance_rows * len(stance)
        self.stance_jacobian = np.zeros((rows, nv))
        self.stance_bias = np.zeros(rows)
        self.stance_velocity = np.zeros(rows)
        self.mu = None
        # the ZMP and momentum rows' force entries, written by one flat assignment per tick: entry
        # (row r, corner i) of ``force_block`` goes to task_a[ROW_ZMP + r, nv + 3 i + axis]
        rows = (ROW_ZMP, ROW_ZMP + 1, ROW_MOMENTUM, ROW_MOMENTUM, ROW_MOMENTUM + 1, ROW_MOMENTUM + 1)
        rows += (ROW_MOMENTUM + 2, ROW_MOMENTUM + 2)
        axes = (2, 2, 1, 2, 0, 2, 0, 1)
        n = a.shape[1]
        self.force_index = np.array(
            [[row * n + nv + 3 * i + axis for i in range(n_c)] for row, axis in zip(rows, axes)]
        ).ravel()
        self.task_a_flat = a.reshape(-1)  # a view
        # the block is force_map @ [corners; 1]: its first three columns are constant, the fourth
        # (the ZMP target and the CoM) is written per tick
        self.force_map = np.zeros((8, 4))
        for row, (col, value) in enumerate(((0, kz), (1, kz), (2, -km), (1, km), (2, km), (0, -km), (1, -km), (0, km))):
            self.force_map[row, col] = value
        self.corners_h = np.ones((4, n_c))  # rows x, y, z of each corner, then 1
        self.force_block = np.zeros((8, n_c))
        self.forces = np.zeros((2 * n_corner, 3))
        self.stance_slots = [(SIDES.index(side), i) for i, side in enumerate(stance)]
