"""Meltran V's ideal stepping (Kajita, Matsumoto and Saigo, section 4): its timing and the free pendulum's times.

Pure mathematics for :mod:`drake_lipm.planners.energy`: the ideal stepping's single and double supports from
alpha, beta, s and T_c (eqs. 24, 27, 30, Fig. 7), the time the free LIPM takes to reach a lateral position
(eq. 21), and the double support's predicted duration under the planner's speed feedback.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2, lipm_transition
from drake_lipm.lipm.lateral import cop_offset_m, energy_feedback_input, energy_reference, exchange_speed_mps
from drake_lipm.lipm.placement import meltran_double_support_travel_m, placement_initial_position_m

COP_MARGIN_M = 0.01
"""The commanded CoP stays this far inside the sole's edges."""
STOP_GAIN_PER_S = 2.0
"""The final stop: the divergent component of motion decays at this rate toward the feet's midpoint."""
MAX_STEP_PER_COM_HEIGHT = 0.3 / 0.798
"""A foothold is at most this far ahead of or behind the support foot, per metre of nominal CoM height
(0.3 m on Meltran V)."""
SPEED_GAIN_PER_S = 10.0
"""Double support: lateral acceleration = gain x (v_ex - y_dot), through the ZMP."""
MAX_DOUBLE_SUPPORT_FACTOR = 6.0
"""The run fails if a double support lasts this many times the nominal one without the exchange."""
MIN_DOUBLE_SUPPORT_S = 0.02
"""The exchange is not considered before the landed foot has carried load this long."""


@dataclasses.dataclass(frozen=True)
class SteppingTiming:
    """The ideal stepping of section 4 for alpha, beta, s and T_c (all in s, m, m/s, J/kg)."""

    alpha: float
    beta: float
    s_m: float
    tc_s: float
    zc_m: float

    @property
    def energy_ref(self) -> float:
        """E_ref (eq. 27)."""
        return energy_reference(self.alpha, self.s_m, self.zc_m)

    @property
    def v_ex_mps(self) -> float:
        """The speed at the exchange of the ideal stepping (eq. 30)."""
        return exchange_speed_mps(self.alpha, self.s_m, self.tc_s)

    @property
    def touchdown_y_m(self) -> float:
        """|y| about the support foot at which the swing lands: (1 - 2 beta) s."""
        return (1.0 - 2.0 * self.beta) * self.s_m

    @property
    def single_support_s(self) -> float:
        """From the exchange at y = s (speed v_ex) in to alpha s and out to (1 - 2 beta) s, on the E_ref orbit."""
        return self.tc_s * (math.acosh(1.0 / self.alpha) + math.acosh(self.touchdown_y_m / (self.alpha * self.s_m)))

    @property
    def double_support_s(self) -> float:
        """2 beta s at v_ex (Fig. 7)."""
        return 2.0 * self.beta * self.s_m / self.v_ex_mps


def free_time_to_reach_s(y0_m: float, v0_mps: float, y_target_m: float, tc_s: float) -> float | None:
    """Time for the free LIPM (eq. 21) from (y0, v0) to reach |y| = y_target moving away from the foot.

    None if it never does (the body crosses over the foot or falls back toward it).
    """
    # y(t) = A e^{t/Tc} + B e^{-t/Tc}; moving away from the foot on the side of y0
    sign = 1.0 if y0_m > 0 else -1.0
    a = 0.5 * (y0_m + tc_s * v0_mps) * sign
    b = 0.5 * (y0_m - tc_s * v0_mps) * sign
    if a <= 0.0:
        return None
    # a w + b / w = y_target, w = e^{t/Tc} >= 1: the larger root
    disc = y_target_m * y_target_m - 4.0 * a * b
    if disc < 0.0:
        return None
    w = (y_target_m + math.sqrt(disc)) / (2.0 * a)
    return tc_s * math.log(w) if w > 1.0 else None


def predicted_double_support_s(timing: SteppingTiming, y_m: float, ydot_mps: float, dt_s: float = 1e-3) -> float:
    """Duration of the double support that starts with the CoM at (y, y_dot) about the old support foot.

    The double support's model, integrated at ``dt_s``: the lateral speed toward the new foot (2 s
    away) is driven to v_ex at SPEED_GAIN_PER_S, the ZMP between the feet bounding the acceleration,
    until the orbital energy about the new foot reaches E_ref (the exchange) and at least
    MIN_DOUBLE_SUPPORT_S has passed. At the ideal stepping's touchdown speed v_ex this is the time
    to cross 2 beta s at v_ex of eq. 34.
    """
    omega2 = GRAVITY_MPS2 / timing.zc_m
    r = 2.0 * timing.s_m - abs(y_m)  # distance to the new foot
    u = ydot_mps if y_m >= 0.0 else -ydot_mps  # speed toward it
    t = 0.0
    while t < 2.0:
        if t >= MIN_DOUBLE_SUPPORT_S and u > 0.0 and 0.5 * u * u - 0.5 * omega2 * r * r >= timing.energy_ref:
            return t
        a = SPEED_GAIN_PER_S * (timing.v_ex_mps - u)
        a = min(max(a, -omega2 * r), omega2 * (2.0 * timing.s_m - r))
        u += a * dt_s
        r -= u * dt_s
        t += dt_s
    return t


def single_support_targets(rel_com, v, foot, ss: dict, t: float, timing: SteppingTiming, gain: float, mass_kg, half):
    """(CoM (position, velocity), CoM acceleration, ZMP) in the heading frame in single support on ``foot``.

    Lateral: the free pendulum plus the orbital-energy feedback u_r (eqs. 25-27) as a CoP offset -u_r / (m g)
    clipped to ``half`` of the sole; the CoM reference is the measured lateral state and its LIPM acceleration
    about that CoP. Sagittal: the ideal LIPM from the lift-off state (eq. 31), the ZMP at the sole centre.
    """
    omega2 = GRAVITY_MPS2 / timing.zc_m
    y, ydot = float(rel_com[1] - foot[1]), float(v[1])
    u_r = float(energy_feedback_input(y, ydot, timing.energy_ref, gain, timing.zc_m))
    p_y = foot[1] + min(max(float(cop_offset_m(u_r, mass_kg)), -half), half)
    tau = t - ss["t0"]
    c, sh = math.cosh(tau / timing.tc_s), math.sinh(tau / timing.tc_s)
    x_ref = foot[0] + ss["x0"] * c + timing.tc_s * ss["v0"] * sh
    v_ref = ss["x0"] / timing.tc_s * sh + ss["v0"] * c
    a_ref = omega2 * (x_ref - foot[0])
    local_com = (x_ref, float(rel_com[1])), (v_ref, float(v[1]))
    return local_com, (a_ref, omega2 * (float(rel_com[1]) - p_y)), (float(foot[0]), p_y)


def double_support_targets(rel_com, v, toward, other, timing: SteppingTiming, sagittal_speed: float):
    """(CoM (position, velocity), acceleration, ZMP) in the heading frame in double support toward ``toward``.

    The lateral speed is driven to v_ex (eq. 30) at SPEED_GAIN_PER_S through the ZMP, kept between the feet;
    sagittally the body goes on at its speed.
    """
    omega2 = GRAVITY_MPS2 / timing.zc_m
    direction = 1.0 if toward[1] > other[1] else -1.0
    a_y = SPEED_GAIN_PER_S * (direction * timing.v_ex_mps - float(v[1]))
    lo, hi = sorted((float(toward[1]), float(other[1])))
    p_y = min(max(float(rel_com[1]) - a_y / omega2, lo), hi)
    local_com = (float(rel_com[0]), float(rel_com[1])), (sagittal_speed, float(v[1]))
    return local_com, (0.0, omega2 * (float(rel_com[1]) - p_y)), (float(rel_com[0]), p_y)


def stop_targets(rel_com, v, feet: np.ndarray, timing: SteppingTiming, reach_m: float):
    """(CoM (position, velocity), acceleration, ZMP) in the heading frame of the final stop over ``feet`` (2, 2).

    The divergent component of motion xi = c + c_dot / omega decays toward the feet's midpoint at
    STOP_GAIN_PER_S, the ZMP kept within the feet's extent plus ``reach_m`` fore and aft.
    """
    omega2 = GRAVITY_MPS2 / timing.zc_m
    omega = math.sqrt(omega2)
    mid = 0.5 * (feet[0] + feet[1])
    xi = rel_com + v / omega
    p = xi + STOP_GAIN_PER_S / omega * (xi - mid)
    reach = np.array([reach_m, 0.0])
    p = np.clip(p, feet.min(axis=0) - reach, feet.max(axis=0) + reach)
    local_com = (float(rel_com[0]), float(rel_com[1])), (float(v[0]), float(v[1]))
    acc = omega2 * (rel_com - p)
    return local_com, (float(acc[0]), float(acc[1])), (float(p[0]), float(p[1]))


def support_duration_s(y_m: float, ydot_mps: float, timing: SteppingTiming) -> float:
    """The single support that starts at the exchange with (y, y_dot) about the new support foot, s.

    The free pendulum's time to reach the touchdown position (1 - 2 beta) s, kept within half and one and a
    half of the ideal stepping's single support (the nominal one when it never gets there).
    """
    duration = free_time_to_reach_s(y_m, ydot_mps, timing.touchdown_y_m, timing.tc_s)
    nominal = timing.single_support_s
    return nominal if duration is None else min(max(duration, 0.5 * nominal), 1.5 * nominal)


def sagittal_step_m(x0, v0, y, ydot, duration_s, timing: SteppingTiming, end_state, weights, limit_m):
    """(step length, x_f, v_f): the sagittal placement of Meltran's eqs. 32-34 at a lift-off.

    From the sagittal state (x0, v0) about the support foot the body ends this support in (x_f, v_f)
    (eq. 31); the double support then travels d = v_f 2 beta s / v_ex (eq. 34), with the double support's
    predicted duration (from the lateral state at touchdown) in place of 2 beta s / v_ex; the next support
    must start where eq. 42's minimizer puts it for ``end_state`` (x_bar, v_bar), with the weights (a, b)
    of eq. 42. The step is clipped to +-``limit_m``.
    """
    x_f, v_f = lipm_transition(x0, v0, duration_s, timing.tc_s)
    y_td, v_td = lipm_transition(y, ydot, duration_s, timing.tc_s)
    ds_s = predicted_double_support_s(timing, float(y_td), float(v_td))
    d = meltran_double_support_travel_m(v_f, timing.beta, timing.s_m, timing.v_ex_mps) * (
        ds_s / timing.double_support_s
    )
    x_i = placement_initial_position_m(*end_state, v_f, timing.single_support_s, timing.tc_s, *weights)
    step = min(max(x_f + d - x_i, -limit_m), limit_m)
    return step, x_f, v_f
