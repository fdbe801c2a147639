"""One set of support feet of the whole-body QP: its preallocated buffers.

The controller (:mod:`controllers.wbc_system`) keeps one :class:`SupportConfiguration` per set of support feet
(left, right, both); each tick :func:`controllers.wbc_tick.control_tick` writes only the changing blocks into it.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.model import RobotModel
from controllers.wbc_qp import WbcQpBuffers
from controllers.wbc_tick import ROW_BASE, ROW_SWING, SupportArrays, layout
from drake_lipm.config import ControllerConfig

SIDES = ("left", "right")


class SupportConfiguration:
    """The preallocated QP and Jacobian buffers of one set of support feet."""

    def __init__(self, stance: tuple, model: RobotModel, config: ControllerConfig, n_corner: int):
        nv, n_u = model.nv, len(model.actuated_rows)
        self.stance = stance
        self.swing = tuple(side for side in SIDES if side not in stance)
        n_c = n_corner * len(stance)
        self.posture_row = ROW_SWING + 6 * len(self.swing)
        self.buffers = buf = WbcQpBuffers(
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
        a = buf.task_a
        # a point foot cannot hold a moment about the vertical: on one, the torso's yaw is left free (Razavi et al.
        # Lemma 15); two apart hold one by their friction forces, so a double support on point feet tracks the yaw
        weight_yaw = 0.0 if model.point_feet and len(stance) < 2 else config.weight_base
        a[ROW_BASE : ROW_BASE + 3, :3] = np.diag(np.sqrt([config.weight_base_tilt] * 2 + [weight_yaw]))
        a[self.posture_row + np.arange(n_u), model.actuated_rows] = math.sqrt(config.weight_posture)
        self.contact_jacobian = np.zeros((3 * n_c, nv))
        rows = model.stance_rows * len(stance)
        self.stance_jacobian = np.zeros((rows, nv))
        self.stance_bias = np.zeros(rows)
        self.stance_velocity = np.zeros(rows)
        self.corners = np.zeros((3, n_c))
        """World positions of the support feet's contact points (3, n_c), written each tick."""
        self.stance_sides = np.array([SIDES.index(side) for side in stance], dtype=np.int64)
        self.swing_sides = np.array([SIDES.index(side) for side in self.swing], dtype=np.int64)
        self.layout = layout(
            posture_row=self.posture_row,
            n_eq=buf.problem.n_eq,
            friction_row=buf.friction_row,
            caps_row=buf.caps_row,
            torque_row=buf.torque_row,
            joint_row=buf.joint_row,
            point_feet=model.point_feet,
        )
        self.arrays = tuple(
            SupportArrays(
                self.stance_sides,
                self.swing_sides,
                self.layout,
                self.contact_jacobian,
                self.stance_jacobian,
                self.stance_bias,
                self.stance_velocity,
                self.corners,
            )
        )
        """The same as one tuple, what the compiled tick takes (controllers.wbc_tick.SupportArrays)."""
        self.forces = np.zeros((2 * n_corner, 3))
        self.stance_slots = [(SIDES.index(side), i) for i, side in enumerate(stance)]
