"""The walking pattern's base heading and the base's counter-rotation about the vertical (numpy; one numba loop).

The heading is a C2 spline through the double supports (:func:`base_heading`); the base counter-rotates
against the legs' momentum about z and the planned ground force's yaw moment about the CoM
(:func:`plan_counter_yaw`, :func:`ground_force_yaw_moment`), with a critically damped return to the heading
(:func:`counter_rotation`) and a quintic to rest in the final stand (:func:`to_rest`). ``pat`` is a
:class:`~drake_lipm.planners.pattern.WalkingPattern`.
"""

from __future__ import annotations

import numba
import numpy as np

from drake_lipm.lipm.planar import wrap_angle


def base_heading(pat, k_from: int = 0, k_end: int | None = None):
    """The base's heading (angle, rate, acceleration) on samples ``k_from`` to ``k_end`` (all by default).

    A C2 spline through the double supports.

    In each double support both feet stand and their mean yaw is the heading of that step; the
    spline passes through it at the middle of every double support (and holds it over the
    initial and final stands), so a steady turn is a steady yaw rate. Taking the feet's mean at
    every instant instead turns the base only while a foot swings, with the swing's quintic:
    0.2 rad in 0.3 s (pi/8 per step) is a peak yaw acceleration near 25 rad/s^2, which the stance
    foot must give the whole robot by torsional friction (measured: it spun 0.2 rad).
    """
    from scipy.interpolate import CubicSpline

    yl, yr = pat.feet["left"]["yaw"], pat.feet["right"]["yaw"]
    mean = yl + 0.5 * wrap_angle(yr - yl)
    both = pat.feet["left"]["stance"] & pat.feet["right"]["stance"]
    edges = np.flatnonzero(np.diff(both.astype(int)))  # last index before each change
    starts = np.concatenate([[0], edges[both[edges + 1]] + 1])
    ends = np.concatenate([edges[~both[edges + 1]], [len(both) - 1]])
    window = slice(k_from, k_end)
    if not both[0] or len(starts) != len(ends) or len(starts) < 2:
        return (
            mean[window],
            0.5 * (pat.feet["left"]["yaw_rate"][window] + pat.feet["right"]["yaw_rate"][window]),
            0.5 * (pat.feet["left"]["yaw_acc"][window] + pat.feet["right"]["yaw_acc"][window]),
        )
    knots = [starts[0], ends[0]] + [(a + b) // 2 for a, b in zip(starts[1:-1], ends[1:-1])] + [starts[-1], ends[-1]]
    knots = np.unique(knots)
    spline = CubicSpline(pat.t[knots], np.unwrap(mean[knots]), bc_type="clamped")
    t = pat.t[window]
    return spline(t), spline(t, 1), spline(t, 2)


def plan_counter_yaw(pat, k: int, hdot: np.ndarray, moment_z: np.ndarray) -> bool:
    """Plan the base counter-yaw on samples k to ``pat.end`` (_set_momentum); False if there is none.

    ``hdot`` (m, 3) is the legs' momentum rate, ``moment_z`` (m,) the planned ground force's yaw moment
    about the CoM (:func:`ground_force_yaw_moment`), m = ``pat.end`` - k.
    """
    n = len(pat.t)
    if pat.counter_yaw is None or len(pat.counter_yaw) != n:
        pat.counter_yaw = np.zeros((n, 3))  # angle, rate, acceleration
    if not pat.compensates or not pat.yaw_inertia_kgm2:
        return False
    dt, inertia, cfg = pat.settings.dt_s, pat.yaw_inertia_kgm2, pat.settings
    psi = pat.counter_yaw
    u = (moment_z - hdot[:, 2]) / inertia
    end = pat.end
    k_rest = pat.index(pat.duration_s - cfg.final_stand_s)  # the final stand: return to the heading
    if k < k_rest:
        stop = min(k_rest + 1, end)
        psi[k:stop] = counter_rotation(u[: stop - k], psi[k, :2], dt, cfg.counter_yaw_decay_s)
    k_rest = max(k, k_rest)
    if k_rest < end:
        psi[k_rest:end] = to_rest(psi[k_rest], pat.t[k_rest:end] - pat.t[k_rest], 0.8 * cfg.final_stand_s)
    return True


def ground_force_yaw_moment(zmp: np.ndarray, com: np.ndarray, com_acc: np.ndarray, mass_kg: float) -> np.ndarray:
    """(n,) moment about the vertical through the CoM of the planned ground force acting at the planned ZMP, N m.

    The feet push the robot with m c_dd horizontally (Newton) at the multibody ZMP p, so about the CoM's
    vertical that force has the moment ((p - c) x m c_dd)_z. On the point-mass LIPM it is zero: the force
    points along c - p. With the legs' momentum compensated it is not: the CoM accelerates away from the
    LIPM's ZMP, p - shift, while the force acts at p, and the moment is m (shift x c_dd)_z, up to about
    10 N m on 0.25 m steps in 0.3 s (a 0.2 m shift across a force of 55 N). Either the stance foot gives
    it by torsional friction, or the robot's yaw momentum takes it: the counter-yaw plans for it
    (WalkingPattern._set_momentum).
    """
    arm = zmp - com
    return mass_kg * (arm[:, 0] * com_acc[:, 1] - arm[:, 1] * com_acc[:, 0])


def to_rest(state, t: np.ndarray, duration_s: float) -> np.ndarray:
    """(m, 3) angle, rate, acceleration of the quintic from ``state`` (angle, rate, acc) to rest at 0 in ``duration_s``.

    Held at 0 after ``duration_s``; all zeros when ``duration_s`` is 0.
    """
    p0, v0, a0 = (float(x) for x in state)
    out = np.zeros((len(t), 3))
    if duration_s <= 0.0:
        return out
    big_t = duration_s
    powers = np.array(
        [
            [big_t**3, big_t**4, big_t**5],
            [3 * big_t**2, 4 * big_t**3, 5 * big_t**4],
            [6 * big_t, 12 * big_t**2, 20 * big_t**3],
        ]
    )
    rest = -np.array([p0 + v0 * big_t + 0.5 * a0 * big_t**2, v0 + a0 * big_t, a0])
    c3, c4, c5 = np.linalg.solve(powers, rest)
    s_ = np.minimum(t, big_t)
    inside = t < big_t
    out[:, 0] = np.where(inside, p0 + v0 * s_ + 0.5 * a0 * s_**2 + c3 * s_**3 + c4 * s_**4 + c5 * s_**5, 0.0)
    out[:, 1] = np.where(inside, v0 + a0 * s_ + 3 * c3 * s_**2 + 4 * c4 * s_**3 + 5 * c5 * s_**4, 0.0)
    out[:, 2] = np.where(inside, a0 + 6 * c3 * s_ + 12 * c4 * s_**2 + 20 * c5 * s_**3, 0.0)
    return out


def counter_rotation(u: np.ndarray, start, dt_s: float, decay_s: float) -> np.ndarray:
    """(m, 3) angle, rate, acceleration of psi_dd = u - 2 w psi_d - w^2 psi, w = 1 / decay_s, from start.

    Semi-implicit Euler at ``dt_s`` (rate first, then angle), compiled (:func:`_semi_implicit`).
    """
    out = np.empty((len(u), 3))
    start = np.asarray(start, dtype=float)
    _semi_implicit(np.ascontiguousarray(u, dtype=float), start[0], start[1], dt_s, 1.0 / decay_s, out)
    return out


@numba.njit(cache=True)
def _semi_implicit(u, angle, rate, dt_s, w, out):
    """out[k] = (psi, psi_d, psi_dd) at sample k from (angle, rate) at sample 0 (:func:`counter_rotation`)."""
    for k in range(u.shape[0]):
        acc = u[k] - 2.0 * w * rate - w * w * angle
        out[k, 0], out[k, 1], out[k, 2] = angle, rate, acc
        rate += dt_s * acc
        angle += dt_s * rate
