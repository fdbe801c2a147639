"""Tests of Meltran V's lateral stepping formulas against simulations of eqs. 20 and 16."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drake_lipm.lipm import dynamics as lipm
from drake_lipm.lipm import lateral

ZC = 0.80
TC = lipm.time_constant_s(ZC)
G = lipm.GRAVITY_MPS2
MASS = 46.0


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.6, 0.8, 0.95])
def test_half_period_and_exchange_speed_match_a_simulation_of_eq_20(alpha):
    s = 0.08
    # Start at the turning point y = alpha s with zero speed; the support exchange happens at y = s.
    hit = lambda t, st: st[0] - s  # noqa: E731
    hit.terminal, hit.direction = True, 1
    sol = solve_ivp(
        lambda t, st: [st[1], G / ZC * st[0]], (0, 10), [alpha * s, 0.0], events=hit, rtol=1e-12, atol=1e-14
    )
    t_exchange = sol.t_events[0][0]
    assert 2 * t_exchange == pytest.approx(lateral.half_period_s(alpha, TC), rel=1e-8)  # eq. 24
    assert sol.y_events[0][0][1] == pytest.approx(lateral.exchange_speed_mps(alpha, s, TC), rel=1e-8)  # eq. 30
    # and the energy at the exchange is E_ref (eq. 27), conserved along the way
    assert lipm.orbital_energy(s, sol.y_events[0][0][1], ZC) == pytest.approx(
        lateral.energy_reference(alpha, s, ZC), rel=1e-8
    )


def test_alpha_outside_the_open_unit_interval_is_rejected():
    for alpha in (0.0, 1.0, -0.2, 1.5):
        with pytest.raises(ValueError):
            lateral.half_period_s(alpha, TC)
        with pytest.raises(ValueError):
            lateral.energy_reference(alpha, 0.08, ZC)


def test_energy_feedback_closed_loop_rate_is_eq_29_and_drives_energy_to_reference():
    alpha, s, k_e = 0.6, 0.08, 3000.0
    e_ref = lateral.energy_reference(alpha, s, ZC)

    def rhs(t, st):
        y, ydot = st
        u_r = lateral.energy_feedback_input(y, ydot, e_ref, k_e, ZC)
        return [ydot, lateral.lateral_acceleration(y, u_r, MASS, ZC)]

    # start away from E_ref, moving towards the support foot
    y0, v0 = 0.07, -0.10
    sol = solve_ivp(rhs, (0, 0.25), [y0, v0], rtol=1e-11, atol=1e-13, dense_output=True)
    ts = np.linspace(0.01, 0.24, 40)
    y, ydot = sol.sol(ts)
    energy = lipm.orbital_energy(y, ydot, ZC)
    h = 1e-5
    yp, vp = sol.sol(ts + h)
    ym, vm = sol.sol(ts - h)
    rate_numeric = (lipm.orbital_energy(yp, vp, ZC) - lipm.orbital_energy(ym, vm, ZC)) / (2 * h)
    rate_eq29 = lateral.energy_rate(ydot, energy, e_ref, k_e, MASS, ZC)
    assert np.allclose(rate_numeric, rate_eq29, atol=1e-6, rtol=1e-5)
    # |E - E_ref| never grows (eq. 29 with k_E > 0)
    gap = np.abs(energy - e_ref)
    assert np.all(np.diff(gap) <= 1e-12)
    assert gap[-1] < 0.5 * gap[0]


def test_cop_offset_realizes_u_r_through_the_zmp_form_of_the_lipm():
    y, u_r = 0.03, 4.0
    p = lateral.cop_offset_m(u_r, MASS)
    assert G / ZC * (y - p) == pytest.approx(lateral.lateral_acceleration(y, u_r, MASS, ZC))
    assert math.copysign(1, p) == -1


def test_energy_triggered_exchange_starts_the_orbit_that_turns_at_alpha_s():
    from scipy.integrate import solve_ivp

    alpha, s, beta = 0.6, 0.08, 0.1
    e_ref = lateral.energy_reference(alpha, s, ZC)
    v_ex = lateral.exchange_speed_mps(alpha, s, TC)
    # double support: the body crosses at v_ex toward the next foot, from 2 beta s before the exchange point
    dt = 1e-5
    y = -(s + 2.0 * beta * s)  # the CoM measured from the next foot: 2 beta s before the exchange point
    fired_at = None
    for _ in range(200000):
        if lateral.exchange_due(y, v_ex, e_ref, ZC):
            fired_at = y
            break
        y += v_ex * dt
    assert fired_at is not None
    assert fired_at == pytest.approx(-s, abs=2 * v_ex * dt)  # E about the next foot reaches E_ref at |y| = s
    assert not lateral.exchange_due(-s, -v_ex, e_ref, ZC)  # moving away from the next foot: never
    # single support on the next foot (eq. 20, zero input): the lateral velocity turns at |y| = alpha s

    def pendulum(t, q):
        return [q[1], 9.81 / ZC * q[0]]

    def turn(t, q):
        return q[1]

    turn.terminal = True
    sol = solve_ivp(pendulum, (0, 2.0), [fired_at, v_ex], events=turn, rtol=1e-11, atol=1e-13)
    assert abs(sol.y_events[0][0][0]) == pytest.approx(alpha * s, rel=1e-3)
