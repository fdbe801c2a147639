"""The layout of the planner's ``references`` vector, shared by the planners and the controller.

All quantities in the world frame, SI units. Per foot: ``stance`` (1 when the foot is a support,
after touchdown detection), sole-centre position, velocity, acceleration, yaw, yaw rate, yaw
acceleration. ``zmp`` is the multibody ZMP the controller should produce; ``momentum`` and
``momentum_rate`` the planned angular momentum of the legs about the CoM (N m s, N m).
``left_load_share`` is the share of the weight the plan puts on the left foot in double support
(0..1; the right foot carries the rest): the controller scales each foot's friction and caps the
unloading foot's normal force with it. ``command_vel`` is the CoM velocity the planner is asked for
(the MPC's command; the placement planner's planned CoM velocity), logged as ``cmd_vx_mps``/``cmd_vy_mps``.
``task_mode`` picks the controller's tasks (:data:`TASK_CENTROIDAL` or :data:`TASK_POSTURE`); per foot ``knee``
is the knee angle, rate and acceleration a posture gait asks for (read only in that mode).
"""

from __future__ import annotations

import types

import numpy as np

_FIELDS = [
    ("com", 3),
    ("com_vel", 3),
    ("com_acc", 3),
    ("zmp", 2),
    ("momentum", 3),
    ("momentum_rate", 3),
    ("base_yaw", 3),
    ("base_pitch", 3),
    ("phase", 1),
    ("left_load_share", 1),
    ("command_vel", 2),
    ("task_mode", 1),
]
_FOOT_FIELDS = [("stance", 1), ("pos", 3), ("vel", 3), ("acc", 3), ("yaw", 3), ("knee", 3)]
_XYZ = ("x", "y", "z")
_ANGLE = ("", "rate", "acc")
_COMPONENTS = {"base_yaw": _ANGLE, "base_pitch": _ANGLE, "yaw": _ANGLE, "knee": _ANGLE}
TASK_CENTROIDAL, TASK_POSTURE, TASK_POSTURE_HEIGHT = 0.0, 1.0, 2.0
"""``task_mode``: 0 the controller tracks the CoM, the ZMP and the legs' momentum (the LIPM planners); 1 a posture
gait (Razavi's invariant gait): no CoM, ZMP or momentum task, each leg's knee tracks ``<side>_knee`` and the swing
foot only horizontally (its height follows from the knee); 2 the posture gait with the swing foot's height tracked
too (its knee then free: the ALIP gait's timed steps)."""


def _layout():
    slices, start = {}, 0
    for name, size in _FIELDS:
        slices[name] = slice(start, start + size)
        start += size
    for prefix in ("left", "right"):
        for name, size in _FOOT_FIELDS:
            slices[f"{prefix}_{name}"] = slice(start, start + size)
            start += size
    return slices, start


SLICES, SIZE = _layout()
"""Name -> slice into the references vector; ``base_yaw``, ``base_pitch`` and ``<side>_yaw`` hold (angle, rate,
acceleration). ``base_pitch`` is the pelvis pitch about the heading's lateral axis (positive leans forward)."""


def _scalar_names() -> list:
    names = []
    for field, part in SLICES.items():
        size = part.stop - part.start
        if size == 1:
            names.append(field)
            continue
        suffixes = _COMPONENTS.get(field, _COMPONENTS.get(field.split("_", 1)[-1], _XYZ))
        names += [field if not s else f"{field}_{s}" for s in suffixes[:size]]
    return names


NAMES = tuple(_scalar_names())
"""One name per entry of the vector, in order: ``com_x``, ``com_vel_y``, ``zmp_x``, ``base_yaw``, ``base_yaw_rate``,
``base_yaw_acc``, ``phase``, ``left_pos_z``, ``right_yaw_rate``, ..."""
INDEX = types.SimpleNamespace(**{name: i for i, name in enumerate(NAMES)})
"""Name -> index into the references vector (``INDEX.com_acc_x``): what a 1 kHz loop reads by name."""


def empty() -> np.ndarray:
    """A zero references vector."""
    return np.zeros(SIZE)


def write_foot(
    out: np.ndarray, side: str, stance: bool, pos, vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), yaw=(0.0, 0.0, 0.0)
):
    """One foot's entries: support or not, sole-centre position, velocity, acceleration, (yaw, rate, acc)."""
    out[SLICES[f"{side}_stance"]] = 1.0 if stance else 0.0
    out[SLICES[f"{side}_pos"]], out[SLICES[f"{side}_vel"]], out[SLICES[f"{side}_acc"]] = pos, vel, acc
    out[SLICES[f"{side}_yaw"]] = yaw


def write_support(out: np.ndarray, zmp_xy, left_xy, right_xy, left_down: bool, right_down: bool) -> None:
    """``phase`` and ``left_load_share`` from the feet down and the ZMP's place between the sole centres."""
    out[SLICES["phase"]] = 0 if (left_down and right_down) else (1 if left_down else 2)
    if left_down and right_down:
        d = np.asarray(left_xy) - np.asarray(right_xy)
        share = float(np.dot(np.asarray(zmp_xy) - right_xy, d) / max(float(np.dot(d, d)), 1e-12))
    else:
        share = float(left_down)
    out[SLICES["left_load_share"]] = min(1.0, max(0.0, share))
