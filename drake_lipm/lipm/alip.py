"""The angular-momentum LIP (ALIP) of a point-foot biped, and its one-step-ahead foot placement.

On a point contact p every ground force passes through p, so the robot's whole angular momentum about p changes
only by gravity's moment: L_dot = (c - p) x m g, exactly, however the legs swing. In a horizontal axis, with the
CoM at a height H above p held constant,

    x_dot = L / (m H),    L_dot = m g x,

where x is the CoM's offset from p along the axis and L the angular momentum about p that moves it (for x forward,
L is the momentum about +y; for y to the left, minus the momentum about +x). It is the 3D LIP of Kajita 2001 (eq.
1's flow) written in (x, L) instead of (x, x_dot): L = m H x_dot + L_G, where L_G, the momentum about the CoM that
swinging legs carry, moves x_dot fast but L only through x. A foot placement predicted from L is therefore far
less disturbed by a heavy swing leg than one predicted from the CoM's velocity (the reason for the ALIP in
point-foot control; Gong and Grizzle's Cassie controllers). At a support exchange with the feet at one height L
about the new contact equals L about the old one up to the vertical momentum's moment, which the placement here
neglects.

Pure numpy/math; lengths in m, momentum per axis in kg m^2/s, times in s.
"""

from __future__ import annotations

import math

from drake_lipm.lipm.dynamics import GRAVITY_MPS2


def omega(height_m: float) -> float:
    """sqrt(g / H), 1/s."""
    return math.sqrt(GRAVITY_MPS2 / height_m)


def flow(x_m: float, l_kgm2ps: float, dt_s: float, mass_kg: float, height_m: float) -> tuple:
    """(x, L) after ``dt_s`` of the ALIP from (x, L): the exact solution of x_dot = L / (m H), L_dot = m g x."""
    w = omega(height_m)
    k = mass_kg * height_m * w
    c, s = math.cosh(w * dt_s), math.sinh(w * dt_s)
    return c * x_m + s / k * l_kgm2ps, k * s * x_m + c * l_kgm2ps


def periodic_sagittal_momentum(step_m: float, step_s: float, mass_kg: float, height_m: float) -> float:
    """L at every support exchange of the periodic walk of steps ``step_m`` each ``step_s`` long.

    The symmetric orbit x(0) = -s/2, x(T) = s/2 with L(0) = L(T): L = m H w (s / 2) coth(w T / 2).
    """
    w = omega(height_m)
    return mass_kg * height_m * w * 0.5 * step_m / math.tanh(0.5 * w * step_s)


def periodic_lateral_momentum(width_m: float, step_s: float, mass_kg: float, height_m: float, stance: str) -> float:
    """L at the end of a ``stance`` step of the periodic walk with the feet ``width_m`` apart (lateral axis, +y).

    The orbit y(0) = y(T) = -+W/2 (the CoM on the midline's side of the stance foot), L(T) = -L(0): on a left
    foot the CoM ends moving right, L = -m H w (W / 2) tanh(w T / 2); on a right foot the mirror.
    """
    w = omega(height_m)
    value = mass_kg * height_m * w * 0.5 * width_m * math.tanh(0.5 * w * step_s)
    return -value if stance == "left" else value


def placement(
    x_end_m: float,
    l_end: float,
    l_target: float,
    next_step_s: float,
    mass_kg: float,
    height_m: float,
    zdot_end_mps: float = 0.0,
):
    """The next contact's offset u from the present one that makes L reach ``l_target`` at the next step's end.

    (x_end, L_end) is the state predicted at the exchange and ``zdot_end_mps`` the CoM's vertical velocity
    there. The impact's impulse passes through the new contact, so L about it is kept: L about the new contact
    is L_end + u m z_dot (the moment of the vertical momentum about the old contact, moved by u). On the new
    contact x starts at x_end - u, and after ``next_step_s``
    L = m H w sinh(w T) (x_end - u) + cosh(w T) (L_end + u m z_dot); solved for u (deadbeat in L).
    """
    w = omega(height_m)
    k = mass_kg * height_m * w
    c, s = math.cosh(w * next_step_s), math.sinh(w * next_step_s)
    return (k * s * x_end_m + c * l_end - l_target) / (k * s - c * mass_kg * zdot_end_mps)


def transferred_momentum(l_kgm2ps: float, u_m: float, mass_kg: float, zdot_mps: float) -> float:
    """L about a contact ``u_m`` along the axis from the one ``l_kgm2ps`` is about.

    ``zdot_mps`` is the CoM's vertical velocity; the horizontal momentum's moment vanishes with both contacts at one
    height.
    """
    return l_kgm2ps + u_m * mass_kg * zdot_mps
