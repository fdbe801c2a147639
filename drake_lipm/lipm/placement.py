"""The foot-placement law and the periodic LIPM gait it aims at (Kajita 2001 section 4.2; Meltran V section 5).

Positions are of the CoM relative to the support foot along one axis of the step's reference
frame, in m; velocities in m/s; durations in s.
"""

from __future__ import annotations

import math

from drake_lipm.lipm.dynamics import lipm_transition


def placement_initial_position_m(
    x_d_m: float,
    v_d_mps: float,
    v_f_mps: float,
    single_support_s: float,
    tc_s: float,
    weight_position: float = 1.0,
    weight_velocity: float = 1.0,
) -> float:
    """The initial CoM position x_i relative to the next foot that minimizes N (Kajita 2001 eq. 42 = Meltran eq. 33).

    x_i = (a C_T (x_d - S_T T_c v_f) + b S_T/T_c (v_d - C_T v_f)) / D_T, D_T = a C_T^2 + b (S_T/T_c)^2,
    where ``v_f_mps`` is the CoM velocity at the start of the coming single support (the speed
    held through the double support) and N = a (x_d - x_f)^2 + b (v_d - v_f^(2))^2 is the error of
    the state at the end of that support. The foothold is the CoM position minus x_i.

    Both papers print ``x_d - S_T T_c v_d`` in the first bracket; setting dN/dx_i = 0 with eq. 41
    gives ``v_f`` there. The two agree when v_d = v_f (the sagittal periodic walk) but not on the
    lateral axis, where the velocity reverses within a support; this function is the true
    minimizer of N, which the tests check against a numerical one.
    """
    c = math.cosh(single_support_s / tc_s)
    s = math.sinh(single_support_s / tc_s)
    a, b = weight_position, weight_velocity
    d = a * c * c + b * (s / tc_s) ** 2
    if d <= 0.0:
        raise ValueError("the weights a and b of eq. 42 must not both be 0")
    return (a * c * (x_d_m - s * tc_s * v_f_mps) + b * s / tc_s * (v_d_mps - c * v_f_mps)) / d


def placement_error_norm(
    x_i_m: float,
    v_i_mps: float,
    x_d_m: float,
    v_d_mps: float,
    single_support_s: float,
    tc_s: float,
    weight_position: float = 1.0,
    weight_velocity: float = 1.0,
) -> float:
    """N = a (x_d - x_f)^2 + b (v_d - v_f)^2 with (x_f, v_f) from eq. 41 applied to (x_i, v_i)."""
    x_f, v_f = lipm_transition(x_i_m, v_i_mps, single_support_s, tc_s)
    return float(weight_position * (x_d_m - x_f) ** 2 + weight_velocity * (v_d_mps - v_f) ** 2)


def double_support_travel_m(v_f_mps: float, double_support_s: float) -> float:
    """Distance the CoM travels at constant speed through the double support, d = v_f T_dbl (Kajita 2001 eq. 43)."""
    return v_f_mps * double_support_s


def meltran_double_support_travel_m(v_f_mps: float, beta: float, s_m: float, v_ex_mps: float) -> float:
    """Sagittal double-support travel d = v_f 2 beta s / v_ex (Meltran eq. 34): the phase lasts 2 beta s / v_ex."""
    return v_f_mps * 2.0 * beta * s_m / v_ex_mps


def periodic_sagittal_state(step_length_m: float, single_support_s: float, double_support_s: float, tc_s: float):
    """End-of-support state (x_bar, v_bar) of the symmetric periodic walk with the given step length.

    The CoM runs from -x_bar to +x_bar over the support foot (eq. 41, symmetric about mid-support)
    and then travels at speed v_bar through the double support (eq. 43), so that
    L = 2 x_bar + v_bar T_dbl with x_bar = v_bar T_c tanh(T_s/(2 T_c)).
    """
    th = math.tanh(single_support_s / (2.0 * tc_s))
    v_bar = step_length_m / (2.0 * tc_s * th + double_support_s)
    return v_bar * tc_s * th, v_bar


def periodic_lateral_amplitude_m(
    step_width_m: float, single_support_s: float, double_support_s: float, tc_s: float
) -> float:
    """Closest lateral approach B of the CoM to the support foot in the periodic walk of width w.

    Relative to the support foot the lateral CoM path is y = -sigma B cosh((t - T_s/2)/T_c) (sigma = +1 on
    the left foot); crossing the double support at constant speed gives w = B (2 cosh h + sinh(h) T_dbl/T_c),
    h = T_s/(2 T_c).
    """
    h = single_support_s / (2.0 * tc_s)
    return step_width_m / (2.0 * math.cosh(h) + math.sinh(h) * double_support_s / tc_s)
