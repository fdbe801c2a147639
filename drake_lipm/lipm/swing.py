"""Swing-foot trajectories: smooth polynomials with zero velocity and acceleration at both ends.

Horizontal position and yaw follow the quintic s(v) = 10v^3 - 15v^4 + 6v^5 with v = u / f_h
(u = elapsed / duration): they arrive at the fraction f_h of the swing (``horizontal_fraction``,
``gait.swing_horizontal_fraction``), so the last part of the descent is vertical and a foot that touches
down a little early does not land sliding. The height follows z(u) proportional to u^3 (1 - u)^4
(:data:`LIFT_POWERS`): apex h at u = 3/7, zero first and second derivatives at lift-off and touchdown,
so the foot arrives with zero vertical speed (Kajita 2001 section 4.2: the swing tip arrives at the
foothold at the expected touchdown time).
"""

from __future__ import annotations

import numpy as np

from drake_lipm.lipm.planar import wrap_angle


def quintic_blend(u):
    """(s, ds/du, d2s/du2) of the rest-to-rest quintic for u in [0, 1] (clipped outside)."""
    return _quintic(np.clip(u, 0.0, 1.0))


def _quintic(u):
    """:func:`quintic_blend` of an array or a float already within [0, 1]."""
    s = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    ds = 30.0 * u * u * (1.0 - u) ** 2
    dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return s, ds, dds


LIFT_POWERS = (3, 4)
"""z(u) proportional to u^3 (1 - u)^4: zero velocity and acceleration at lift-off and touchdown.

A compromise measured on the circle and on 0.25 m steps (docs/design.md): u^3 (1 - u)^5 approaches slowly but
spends its last 50 ms within 0.2 mm of the ground, so 0.3 mm of tracking error lands the foot 50 ms
early while it still moves sideways at 0.1 m/s (first contact ticks at 2-3 times the friction the
ground gives); the symmetric u^3 (1 - u)^3 stays up longer but comes down at 12 cm/s 2 mm above the
ground, and a slightly tilted foot then slams in (7.7 mm slip on 0.25 m steps)."""


def lift_profile(u, height_m: float):
    """(z, dz/du, d2z/du2) of the lift h u^a (1-u)^b / peak for u in [0, 1] (zero outside); the apex is h."""
    return _lift(np.clip(u, 0.0, 1.0), height_m)


def _lift(u, height_m: float):
    """:func:`lift_profile` of an array or a float already within [0, 1]."""
    a, b = LIFT_POWERS
    u_peak = a / (a + b)
    scale = height_m / (u_peak**a * (1.0 - u_peak) ** b)
    v = 1.0 - u
    z = scale * u**a * v**b
    dz = scale * u ** (a - 1) * v ** (b - 1) * (a * v - b * u)
    ddz = scale * (
        a * (a - 1) * u ** (a - 2) * v**b - 2 * a * b * u ** (a - 1) * v ** (b - 1) + b * (b - 1) * u**a * v ** (b - 2)
    )
    return z, dz, ddz


def swing_trajectory(
    start,
    end,
    yaw_start: float,
    yaw_end: float,
    duration_s: float,
    height_m: float,
    t_s,
    horizontal_fraction: float = 0.8,
):
    """Sole position, velocity, acceleration (each (n, 3)) and yaw, yaw rate, yaw acceleration (each (n,)).

    ``start`` and ``end`` are sole-centre positions (x, y, z) in the world; ``t_s`` is the time since
    lift-off (scalar or array). The yaw is interpolated along the shorter arc.
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    u = t / duration_s
    t_h = horizontal_fraction * duration_s
    s, ds, dds = quintic_blend(t / t_h)
    z, dz, ddz = lift_profile(u, height_m)
    inside_h = (t > 0.0) & (t < t_h)
    inside = (u > 0.0) & (u < 1.0)
    ds, dds, dz, ddz = ds * inside_h, dds * inside_h, dz * inside, ddz * inside
    delta = end - start
    pos = start + s[:, None] * delta
    vel = (ds / t_h)[:, None] * delta
    acc = (dds / t_h**2)[:, None] * delta
    return _with_lift_and_yaw(pos, vel, acc, (s, ds, dds), (z, dz, ddz), t_h, duration_s, yaw_start, yaw_end)


def _with_lift_and_yaw(pos, vel, acc, blend, lift, t_h: float, duration_s: float, yaw_start: float, yaw_end: float):
    """The swing's result from its horizontal part, ``pos``, ``vel`` and ``acc`` (changed in place).

    ``lift`` (z, dz/du, d2z/du2) goes on their vertical axis, and the yaw follows ``blend`` (s, ds/dv, d2s/dv2)
    along the shorter arc.
    """
    s, ds, dds = blend
    z, dz, ddz = lift
    pos[..., 2] += z
    vel[..., 2] += dz / duration_s
    acc[..., 2] += ddz / duration_s**2
    dyaw = float(wrap_angle(yaw_end - yaw_start))
    return pos, vel, acc, yaw_start + s * dyaw, ds / t_h * dyaw, dds / t_h**2 * dyaw


def swing_sample(
    start,
    end,
    yaw_start: float,
    yaw_end: float,
    duration_s: float,
    height_m: float,
    t_s: float,
    horizontal_fraction: float = 0.8,
):
    """:func:`swing_trajectory` at one time, in floats: (pos (3,), vel (3,), acc (3,), yaw, yaw rate, yaw acc).

    The same expressions (:func:`_quintic`, :func:`_lift`) on Python floats, for a planner that needs one sample a
    tick (the array version costs about 110 µs a call on small arrays, this one a few).
    """
    t = float(t_s)
    u = t / duration_s
    t_h = horizontal_fraction * duration_s
    s, ds, dds = _quintic(min(max(t / t_h, 0.0), 1.0))
    z, dz, ddz = _lift(min(max(u, 0.0), 1.0), height_m)
    if not 0.0 < t < t_h:
        ds = dds = 0.0
    if not 0.0 < u < 1.0:
        dz = ddz = 0.0
    pos, vel, acc = np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        d = float(end[i]) - float(start[i])
        pos[i] = float(start[i]) + s * d
        vel[i] = ds / t_h * d
        acc[i] = dds / t_h**2 * d
    return _with_lift_and_yaw(pos, vel, acc, (s, ds, dds), (z, dz, ddz), t_h, duration_s, yaw_start, yaw_end)
