"""Tests of drake_lipm.lipm.dynamics against numerical integration and numerical search."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from drake_lipm.lipm import dynamics as lipm

ZC = 0.542
TC = lipm.time_constant_s(ZC)
G = lipm.GRAVITY_MPS2


def _integrate_free(x0, v0, duration, zc=ZC):
    sol = solve_ivp(
        lambda t, s: [s[1], G / zc * s[0]], (0.0, duration), [x0, v0], rtol=1e-11, atol=1e-13, dense_output=True
    )
    return sol


def test_time_constant_is_sqrt_zc_over_g():
    assert TC == pytest.approx(math.sqrt(ZC / 9.81))
    with pytest.raises(ValueError):
        lipm.time_constant_s(0.0)


@pytest.mark.parametrize("x0,v0,duration", [(-0.08, 0.45, 0.4), (0.02, -0.3, 0.7), (0.0, 0.1, 1.2)])
def test_closed_form_transition_matches_numerical_integration(x0, v0, duration):
    sol = _integrate_free(x0, v0, duration)
    x, v = lipm.lipm_transition(x0, v0, duration, TC)
    assert x == pytest.approx(sol.y[0, -1], abs=1e-9)
    assert v == pytest.approx(sol.y[1, -1], abs=1e-9)
    m = lipm.transition_matrix(duration, TC)
    assert m @ [x0, v0] == pytest.approx([x, v], abs=1e-12)


def test_orbital_energy_is_conserved_along_zero_input_trajectories():
    sol = _integrate_free(-0.1, 0.5, 1.0)
    ts = np.linspace(0, 1.0, 50)
    x, v = sol.sol(ts)
    energy = lipm.orbital_energy(x, v, ZC)
    assert np.ptp(energy) < 1e-9


def test_rotated_energies_sum_to_the_same_constant_and_are_conserved():
    rng = np.random.default_rng(3)
    for _ in range(5):
        x, y, vx, vy = rng.normal(0, [0.1, 0.1, 0.4, 0.4])
        total = lipm.orbital_energy(x, vx, ZC) + lipm.orbital_energy(y, vy, ZC)
        for theta in rng.uniform(-math.pi, math.pi, 4):
            ex, ey = lipm.rotated_orbital_energies(x, y, vx, vy, theta, ZC)
            assert ex + ey == pytest.approx(total, abs=1e-12)  # eq. 32
            # and each rotated energy is itself conserved along the motion (central force field)
            (x1, vx1) = lipm.lipm_transition(x, vx, 0.3, TC)
            (y1, vy1) = lipm.lipm_transition(y, vy, 0.3, TC)
            ex1, _ = lipm.rotated_orbital_energies(x1, y1, vx1, vy1, theta, ZC)
            assert ex1 == pytest.approx(ex, abs=1e-12)


def test_axis_of_symmetry_maximizes_rotated_sagittal_energy_found_by_numerical_search():
    rng = np.random.default_rng(7)
    for _ in range(10):
        x, y, vx, vy = rng.normal(0, [0.1, 0.1, 0.4, 0.4])
        theta = lipm.axis_of_symmetry_rad(x, y, vx, vy, ZC)
        grid = np.linspace(-math.pi / 2, math.pi / 2, 3601)
        ex = lipm.rotated_orbital_energies(x, y, vx, vy, grid, ZC)[0]
        best = grid[np.argmax(ex)]
        res = minimize_scalar(
            lambda th: -lipm.rotated_orbital_energies(x, y, vx, vy, th, ZC)[0],
            bounds=(best - 0.01, best + 0.01),
            method="bounded",
            options={"xatol": 1e-10},
        )
        diff = (theta - res.x + math.pi / 2) % math.pi - math.pi / 2  # axes are lines: modulo pi
        assert abs(diff) < 1e-5


def test_trajectory_lies_on_the_hyperbola_with_its_vertex_on_the_axis_of_symmetry():
    x0, y0, vx0, vy0 = 0.12, -0.05, -0.2, 0.35
    theta = lipm.axis_of_symmetry_rad(x0, y0, vx0, vy0, ZC)
    ex, ey = lipm.rotated_orbital_energies(x0, y0, vx0, vy0, theta, ZC)
    ts = np.linspace(-1.0, 1.0, 4001)
    x, _ = lipm.lipm_transition(x0, vx0, ts, TC)
    y, _ = lipm.lipm_transition(y0, vy0, ts, TC)
    c, s = math.cos(theta), math.sin(theta)
    xp, yp = c * x + s * y, -s * x + c * y
    assert ex > 0 > ey
    assert np.max(np.abs(lipm.hyperbola_residual(xp, yp, ex, ey, ZC))) < 1e-9  # eq. 40
    k = int(np.argmin(np.hypot(xp, yp)))  # the vertex: closest approach to the support point
    assert 0 < k < len(ts) - 1
    assert abs(xp[k]) < 1e-3  # lies on the Y' axis
    # mirror symmetry: x'(t_k + d) = -x'(t_k - d), y'(t_k + d) = y'(t_k - d)
    d = min(k, len(ts) - 1 - k)
    assert np.allclose(xp[k + 1 : k + d], -xp[k - 1 : k - d : -1], atol=2e-3)
    assert np.allclose(yp[k + 1 : k + d], yp[k - 1 : k - d : -1], atol=2e-3)


def test_constrained_dynamics_with_input_constraint_reduce_to_flat_ground_and_satisfy_eqs_8_9():
    rng = np.random.default_rng(11)
    mass = 56.0
    for _ in range(10):
        x, y = rng.normal(0, 0.1, 2)
        kx, ky = rng.uniform(-0.3, 0.3, 2)
        u_p = rng.normal(0, 20)
        u_r = -u_p * y / x  # eq. 19: u_r x + u_p y = 0
        assert lipm.input_constraint_residual(x, y, u_r, u_p) == pytest.approx(0.0, abs=1e-9)
        xdd, ydd = lipm.constrained_acceleration(x, y, u_r, u_p, mass, ZC, kx, ky)
        fx, fy = lipm.flat_acceleration(x, y, u_r, u_p, mass, ZC)
        assert (xdd, ydd) == pytest.approx((fx, fy), abs=1e-9)
        # independent check against the unconstrained-form equations 8, 9 and 11
        z = float(lipm.constraint_plane_height(x, y, kx, ky, ZC))
        zdd = kx * xdd + ky * ydd
        assert mass * (-z * ydd + y * zdd) == pytest.approx(u_r - mass * G * y, abs=1e-8)
        assert mass * (z * xdd - x * zdd) == pytest.approx(u_p + mass * G * x, abs=1e-8)


def test_constrained_dynamics_without_input_constraint_satisfy_eqs_8_9_on_a_slope():
    x, y, kx, ky, mass, u_r, u_p = 0.05, -0.04, 0.2, -0.1, 46.0, 3.0, -5.0
    xdd, ydd = lipm.constrained_acceleration(x, y, u_r, u_p, mass, ZC, kx, ky)
    z = float(lipm.constraint_plane_height(x, y, kx, ky, ZC))
    zdd = kx * xdd + ky * ydd
    assert mass * (-z * ydd + y * zdd) == pytest.approx(u_r - mass * G * y, abs=1e-9)
    assert mass * (z * xdd - x * zdd) == pytest.approx(u_p + mass * G * x, abs=1e-9)
    # and the slope couples the axes when eq. 19 does not hold
    assert lipm.flat_acceleration(x, y, u_r, u_p, mass, ZC)[0] != pytest.approx(xdd, abs=1e-6)
