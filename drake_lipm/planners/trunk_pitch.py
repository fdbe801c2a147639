"""The planned pelvis pitch that takes up a share of the legs' pitch moment, and its automatic share (pure numpy).

``pat`` is a :class:`~drake_lipm.planners.pattern.WalkingPattern`.
"""

from __future__ import annotations

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.planar import wrap_angle
from drake_lipm.planners.heading import counter_rotation

TRUNK_PITCH_SHARE_MAX = 0.6
"""Largest share an automatic pelvis pitch takes (:func:`plan_with_pitch_share`). Measured over the ss 0.3 s
corners of the parameter box (docs/design.md): with the knees kept bent and the CoM plane lowered for them, a cap
of 0.5 let 20 steps of 0.25 m in 0.3 s on mu 0.4 fall, 0.6 walked every run, 0.7 failed one."""


def trunk_pitch(pat, k: int, h: np.ndarray, hdot: np.ndarray):
    """Plan the pelvis pitch on samples k to ``pat.end`` and add its momentum to the legs' (h, hdot), returned.

    The CoM plan pays for the legs' pitch-momentum rate dh_p/dt (h_p = h . a, a the heading's lateral
    axis) with a ZMP shift of dh_p/dt / (m g) (:func:`drake_lipm.robot.momentum.zmp_shift_m`): the CoM then
    accelerates by omega^2 times that shift, and the feet supply the force by friction. On a fast
    gait that is most of the plan's horizontal acceleration (0.25 m steps in 0.3 s: 6 of 4.9 m/s^2
    at its peak, the LIPM's own part -1.1). A pelvis pitching the other way takes up a share ``s``
    of it: theta_dd = -s (dh_p/dt) / I_p - 2 w theta_d - w^2 theta, the same filter as the base's
    counter-yaw (:func:`counter_rotation`), with I_p the robot's pitch inertia for a pitching
    pelvis (:func:`drake_lipm.robot.momentum.pitch_inertia_kgm2`) and a critically damped return to upright
    (time constant ``settings.trunk_pitch_decay_s``). The planned momentum is then
    h + I_p theta_d a, and its rate, which moves the ZMP plan, h_dot + I_p theta_dd a: the share
    leaves the CoM plan (and the friction) and goes into the pelvis, at the price of a tilt.
    """
    n = len(pat.t)
    if pat.base_pitch is None or len(pat.base_pitch) != n:
        pat.base_pitch = np.zeros((n, 3))
    share, inertia = pat.settings.trunk_pitch_share, pat.pitch_inertia_kgm2
    if share <= 0.0 or not inertia:
        pat.base_pitch[k : pat.end] = 0.0
        return h, hdot
    left, right = pat.feet["left"]["yaw"][k : pat.end], pat.feet["right"]["yaw"][k : pat.end]
    heading = left + 0.5 * wrap_angle(right - left)
    axis = np.column_stack([-np.sin(heading), np.cos(heading), np.zeros_like(heading)])
    rate = np.einsum("ij,ij->i", hdot, axis)
    start = pat.base_pitch[k, :2].copy()
    pitch = counter_rotation(-share * rate / inertia, start, pat.settings.dt_s, pat.settings.trunk_pitch_decay_s)
    pat.base_pitch[k : pat.end] = pitch
    return h + inertia * pitch[:, 1:2] * axis, hdot + inertia * pitch[:, 2:3] * axis


def max_horizontal_acc_mps2(pattern) -> float:
    """Largest horizontal CoM acceleration of a pattern: the plan's total horizontal contact force over m."""
    return float(np.max(np.hypot(pattern.com_acc[:, 0], pattern.com_acc[:, 1])))


def plan_with_pitch_share(build, mu: float, target_demand: float, share_max: float = TRUNK_PITCH_SHARE_MAX):
    """(pattern, share): the upright plan, or the least pelvis pitch that brings its friction demand to the target.

    ``build(share)`` makes the pattern with that ``trunk_pitch_share``. The friction demand of a plan is
    its largest horizontal CoM acceleration over mu g (the feet must supply m times it by friction,
    and with the weight on them they give at most mu m g). The upright plan (share 0) is kept when
    its demand is at most ``target_demand``; otherwise the demand falls with the share (the pelvis
    takes up that share of the legs' pitch moment, :func:`trunk_pitch`) nearly
    linearly, about 0.8 of itself per unit share on this project's humanoid, so the share is
    interpolated between 0 and ``share_max`` to meet the target, capped at ``share_max``.
    """
    g = GRAVITY_MPS2
    upright = build(0.0)
    demand_0 = max_horizontal_acc_mps2(upright) / (mu * g)
    if demand_0 <= target_demand or share_max <= 0.0:
        return upright, 0.0
    del upright  # one plan at a time: a long walk's plan is tens of MB, and its build several times that
    pitched = build(share_max)
    demand_max = max_horizontal_acc_mps2(pitched) / (mu * g)
    if demand_max >= target_demand or demand_max >= demand_0:
        return pitched, share_max
    del pitched
    share = share_max * (demand_0 - target_demand) / (demand_0 - demand_max)
    return build(share), share
