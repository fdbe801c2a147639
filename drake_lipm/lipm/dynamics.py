"""The 3D Linear Inverted Pendulum Mode (Kajita et al. 2001, sections 2-3; Meltran V paper, section 3).

Pure numpy. Positions are of the point mass (the CoM) relative to the support point, in m;
velocities in m/s; ``zc_m`` is the z intersection of the constraint plane; ``g_mps2`` gravity.
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY_MPS2 = 9.81


def time_constant_s(zc_m: float, g_mps2: float = GRAVITY_MPS2) -> float:
    """T_c = sqrt(z_c / g) in s (Kajita 2001 eq. 41; Meltran eqs. 21-22)."""
    if zc_m <= 0.0:
        raise ValueError(f"zc must be > 0 m, got {zc_m}")
    return math.sqrt(zc_m / g_mps2)


def constraint_plane_height(x_m, y_m, kx: float, ky: float, zc_m: float):
    """Height of the constraint plane z = k_x x + k_y y + z_c (eq. 10)."""
    return kx * np.asarray(x_m) + ky * np.asarray(y_m) + zc_m


def constrained_acceleration(
    x_m: float,
    y_m: float,
    u_r: float,
    u_p: float,
    mass_kg: float,
    zc_m: float,
    kx: float = 0.0,
    ky: float = 0.0,
    g_mps2: float = GRAVITY_MPS2,
) -> tuple[float, float]:
    """Horizontal acceleration (x_dd, y_dd) in m/s^2 of the pendulum on the plane of eq. 10.

    Solves eqs. 12-13 (with k_1 = k_x, k_2 = k_y, as the substitution of eqs. 10-11 into 8-9
    gives) for the two accelerations, which both appear in the coupling term x*y_dd - x_dd*y.
    ``u_r``, ``u_p`` are the virtual inputs of eqs. 14-15 in N m. When they satisfy the input
    constraint of eq. 19 the result equals the decoupled flat-ground dynamics of eqs. 16-17.
    """
    a = np.array(
        [
            [-kx * y_m / zc_m, 1.0 + kx * x_m / zc_m],  # eq. 12 for (x_dd, y_dd)
            [1.0 + ky * y_m / zc_m, -ky * x_m / zc_m],  # eq. 13
        ]
    )
    rhs = np.array(
        [
            g_mps2 / zc_m * y_m - u_r / (mass_kg * zc_m),
            g_mps2 / zc_m * x_m + u_p / (mass_kg * zc_m),
        ]
    )
    xdd, ydd = np.linalg.solve(a, rhs)
    return float(xdd), float(ydd)


def input_constraint_residual(x_m, y_m, u_r, u_p):
    """u_r x + u_p y, which eq. 19 requires to be 0 on an inclined constraint plane."""
    return u_r * np.asarray(x_m) + u_p * np.asarray(y_m)


def flat_acceleration(x_m, y_m, u_r, u_p, mass_kg, zc_m, g_mps2: float = GRAVITY_MPS2):
    """(x_dd, y_dd) of the 3D-LIPM with inputs, eqs. 17 and 16."""
    xdd = g_mps2 / zc_m * np.asarray(x_m) + u_p / (mass_kg * zc_m)
    ydd = g_mps2 / zc_m * np.asarray(y_m) - u_r / (mass_kg * zc_m)
    return xdd, ydd


def transition_matrix(duration_s: float, tc_s: float) -> np.ndarray:
    """The 2x2 state transition [[C, Tc S], [S/Tc, C]] over ``duration_s`` (eq. 41)."""
    c, s = math.cosh(duration_s / tc_s), math.sinh(duration_s / tc_s)
    return np.array([[c, tc_s * s], [s / tc_s, c]])


def lipm_transition(x0_m, v0_mps, duration_s, tc_s: float):
    """State (x, v) after ``duration_s`` of zero-input LIPM motion (eq. 41; Meltran eqs. 21-22).

    Works elementwise on arrays (several axes or several durations at once).
    """
    tau = np.asarray(duration_s) / tc_s
    c, s = np.cosh(tau), np.sinh(tau)
    x0, v0 = np.asarray(x0_m), np.asarray(v0_mps)
    return x0 * c + tc_s * v0 * s, x0 * s / tc_s + v0 * c


def orbital_energy(x_m, v_mps, zc_m: float, g_mps2: float = GRAVITY_MPS2):
    """Orbital energy per unit mass, E = -g/(2 z_c) x^2 + v^2/2 in J/kg (eqs. 28-29; Meltran eq. 26)."""
    x, v = np.asarray(x_m), np.asarray(v_mps)
    return -g_mps2 / (2.0 * zc_m) * x * x + 0.5 * v * v


def rotated_orbital_energies(x_m, y_m, vx_mps, vy_mps, theta_rad, zc_m: float, g_mps2: float = GRAVITY_MPS2):
    """(E'_x, E'_y) in a frame rotated by ``theta_rad`` (eqs. 30-31); their sum is eq. 32's constant."""
    c, s = np.cos(theta_rad), np.sin(theta_rad)
    ex = orbital_energy(c * x_m + s * y_m, c * vx_mps + s * vy_mps, zc_m, g_mps2)
    ey = orbital_energy(-s * x_m + c * y_m, -s * vx_mps + c * vy_mps, zc_m, g_mps2)
    return ex, ey


def axis_of_symmetry_rad(x_m, y_m, vx_mps, vy_mps, zc_m: float, g_mps2: float = GRAVITY_MPS2) -> float:
    """Rotation theta of the frame X'Y' whose Y' axis is the trajectory's axis of symmetry (eqs. 33-38).

    Eq. 36 gives the stationary points of E'_x(theta), theta = atan(2A/B)/2 and theta + pi/2;
    the axis of symmetry is the one where E'_x is largest (section 3.2), which is returned,
    wrapped to (-pi/2, pi/2].
    """
    w2 = g_mps2 / zc_m
    a = w2 * x_m * y_m - vx_mps * vy_mps  # eq. 34
    b = w2 * (x_m * x_m - y_m * y_m) - (vx_mps * vx_mps - vy_mps * vy_mps)  # eq. 35
    if b != 0.0:
        theta = 0.5 * math.atan(2.0 * a / b)  # eq. 36
    elif a != 0.0:
        theta = math.pi / 4.0  # eq. 37
    else:
        return math.atan2(y_m, x_m)  # eq. 38
    candidates = (theta, theta + math.pi / 2.0)
    best = max(
        candidates, key=lambda th: float(rotated_orbital_energies(x_m, y_m, vx_mps, vy_mps, th, zc_m, g_mps2)[0])
    )
    return best - math.pi if best > math.pi / 2.0 else best


def hyperbola_residual(x_m, y_m, energy_x, energy_y, zc_m: float, g_mps2: float = GRAVITY_MPS2):
    """Left side of eq. 40, g/(2 z_c E_x) x^2 + g/(2 z_c E_y) y^2 + 1, in the symmetric frame (0 on the path)."""
    k = g_mps2 / (2.0 * zc_m)
    return k / energy_x * np.asarray(x_m) ** 2 + k / energy_y * np.asarray(y_m) ** 2 + 1.0
