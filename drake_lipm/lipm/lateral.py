"""Meltran V's lateral stepping control (Kajita, Matsumoto and Saigo, section 4).

The lateral position ``y_m`` is of the CoM relative to the support foot; ``s_m`` is half the
step width (the stepping width is 2s, Fig. 4); ``alpha`` in (0, 1) sets where the lateral
velocity changes sign (at y = alpha s).

Sign convention. With eq. 16 as printed (y_dd = g/z_c y - u_r/(m z_c)) the feedback of eq. 25
would give E_dot = -|y_dot| k_E (E_ref - E)/(m z_c), driving E away from E_ref, the opposite of
eq. 29. The paper's closed loop (eq. 29) is what the robot did, so this module takes u_r with
the sign that makes eq. 29 hold: y_dd = g/z_c y + u_r/(m z_c) (:func:`lateral_acceleration`),
i.e. a CoP offset of -u_r/(m g) from the support point (:func:`cop_offset_m`).
"""

from __future__ import annotations

import math

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2, orbital_energy


def _check_alpha(alpha: float) -> None:
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")


def half_period_s(alpha: float, tc_s: float) -> float:
    """Half cycle T of the ideal stepping motion, T = 2 T_c ln((1 + sqrt(1 - alpha^2))/alpha) (eq. 24).

    It solves s = alpha s cosh(T/(2 T_c)) (eq. 23).
    """
    _check_alpha(alpha)
    return 2.0 * tc_s * math.log((1.0 + math.sqrt(1.0 - alpha * alpha)) / alpha)


def energy_reference(alpha: float, s_m: float, zc_m: float, g_mps2: float = GRAVITY_MPS2) -> float:
    """E_ref = -g/(2 z_c) (alpha s)^2 in J/kg (eq. 27)."""
    _check_alpha(alpha)
    return -g_mps2 / (2.0 * zc_m) * (alpha * s_m) ** 2


def exchange_speed_mps(alpha: float, s_m: float, tc_s: float) -> float:
    """Speed at the support exchange of the ideal stepping, v_ex = alpha s/T_c sinh(T/(2 T_c)) (eq. 30)."""
    t_half = half_period_s(alpha, tc_s)
    return alpha * s_m / tc_s * math.sinh(t_half / (2.0 * tc_s))


def energy_feedback_input(y_m, ydot_mps, energy_ref, gain_k_e: float, zc_m: float, g_mps2: float = GRAVITY_MPS2):
    """u_r = sign(y_dot) k_E (E_ref - E) in N m (eq. 25), with E from eq. 26.

    sign(0) is taken as +1, as the paper's sign function returns +1 or -1.
    """
    energy = orbital_energy(y_m, ydot_mps, zc_m, g_mps2)
    sign = np.where(np.asarray(ydot_mps) >= 0.0, 1.0, -1.0)
    return sign * gain_k_e * (energy_ref - energy)


def lateral_acceleration(y_m, u_r, mass_kg: float, zc_m: float, g_mps2: float = GRAVITY_MPS2):
    """y_dd of the lateral 3D-LIPM under the roll input u_r (eq. 16, sign as in this module's note)."""
    return g_mps2 / zc_m * np.asarray(y_m) + np.asarray(u_r) / (mass_kg * zc_m)


def cop_offset_m(u_r, mass_kg: float, g_mps2: float = GRAVITY_MPS2):
    """Lateral CoP offset from the support point that realizes u_r: y_dd = g/z_c (y - p), p = -u_r/(m g)."""
    return -np.asarray(u_r) / (mass_kg * g_mps2)


def energy_rate(ydot_mps, energy, energy_ref, gain_k_e: float, mass_kg: float, zc_m: float):
    """Closed-loop E_dot = |y_dot| k_E (E_ref - E)/(m z_c) in W/kg (eq. 29)."""
    return np.abs(ydot_mps) * gain_k_e * (energy_ref - np.asarray(energy)) / (mass_kg * zc_m)


def exchange_due(
    y_next_m: float, ydot_mps: float, energy_ref: float, zc_m: float, g_mps2: float = GRAVITY_MPS2
) -> bool:
    """The state-triggered support exchange (section 4.2): the next single support starts now.

    True once the orbital energy about the *next* support foot (eq. 26, ``y_next_m`` the CoM's lateral
    position measured from that foot) has reached E_ref (eq. 27) while the body moves toward that foot.
    In double support the body crosses at constant speed, so |y| shrinks and E about the next foot
    rises; starting the single support when it equals E_ref puts the pendulum on the orbit whose
    lateral velocity changes sign at y = alpha s.
    """
    if y_next_m * ydot_mps >= 0.0:  # not moving toward the next foot
        return False
    return float(orbital_energy(y_next_m, ydot_mps, zc_m, g_mps2)) >= energy_ref
