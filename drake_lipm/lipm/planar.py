"""Planar rotations: the 2 x 2 rotation of a yaw, the heading of a 3-D rotation, angle wrapping."""

from __future__ import annotations

import math

import numpy as np


def rotation(yaw_rad: float) -> np.ndarray:
    """The 2 x 2 rotation by ``yaw_rad`` (its columns are the rotated x and y axes)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s], [s, c]])


def yaw_of(rotation_matrix) -> float:
    """Heading (rad) of a 3-D rotation (or a [R | p] pose): the angle of its x axis in the world xy plane."""
    return math.atan2(rotation_matrix[1, 0], rotation_matrix[0, 0])


def wrap_angle(angle_rad):
    """The angle (or array of angles) wrapped into (-pi, pi]."""
    return np.angle(np.exp(1j * np.asarray(angle_rad)))
