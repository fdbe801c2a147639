"""Tests of the foot-placement law (eq. 42) and the periodic gait it aims at."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from drake_lipm.lipm import dynamics as lipm
from drake_lipm.lipm import placement

TC = lipm.time_constant_s(0.542)


@pytest.mark.parametrize("a,b", [(1.0, 1.0), (10.0, 1.0), (1.0, 0.0), (0.0, 1.0), (3.0, 0.2)])
@pytest.mark.parametrize("x_d,v_d,v_f", [(0.08, 0.47, 0.40), (-0.04, 0.15, -0.2), (0.0, 0.0, 0.3)])
def test_placement_law_matches_a_numerical_minimizer_of_N(a, b, x_d, v_d, v_f):
    ts = 0.4
    x_i = placement.placement_initial_position_m(x_d, v_d, v_f, ts, TC, a, b)
    res = minimize_scalar(
        lambda x: placement.placement_error_norm(x, v_f, x_d, v_d, ts, TC, a, b),
        bounds=(-2, 2),
        method="bounded",
        options={"xatol": 1e-12},
    )
    assert x_i == pytest.approx(res.x, abs=1e-7)
    assert placement.placement_error_norm(x_i, v_f, x_d, v_d, ts, TC, a, b) <= res.fun + 1e-12


def test_periodic_sagittal_state_is_symmetric_and_gives_the_step_length():
    length, ts, td = 0.2, 0.4, 0.1
    x_bar, v_bar = placement.periodic_sagittal_state(length, ts, td, TC)
    x_end, v_end = lipm.lipm_transition(-x_bar, v_bar, ts, TC)
    assert (x_end, v_end) == pytest.approx((x_bar, v_bar), abs=1e-12)
    assert 2 * x_bar + placement.double_support_travel_m(v_bar, td) == pytest.approx(length)
    # in the periodic state the placement law returns the periodic start: N = 0
    assert placement.placement_initial_position_m(x_bar, v_bar, v_bar, ts, TC) == pytest.approx(-x_bar)


def test_periodic_lateral_amplitude_closes_the_step_width():
    w, ts, td = 0.12, 0.4, 0.1
    b = placement.periodic_lateral_amplitude_m(w, ts, td, TC)
    h = ts / (2 * TC)
    y_end, v_end = lipm.lipm_transition(-b * math.cosh(h), b / TC * math.sinh(h), ts, TC)  # on the left foot
    y_world_start_right = w / 2 + y_end + v_end * td  # crossing the double support
    assert y_world_start_right - (-w / 2) == pytest.approx(b * math.cosh(h), abs=1e-12)


def test_meltran_double_support_travel_is_speed_times_duration():
    v_f, beta, s, v_ex = 0.3, 0.1, 0.08, 0.25
    assert placement.meltran_double_support_travel_m(v_f, beta, s, v_ex) == pytest.approx(v_f * (2 * beta * s / v_ex))


def test_zero_weights_are_rejected():
    with pytest.raises(ValueError):
        placement.placement_initial_position_m(0.1, 0.4, 0.4, 0.4, TC, 0.0, 0.0)
    assert np.isfinite(placement.placement_initial_position_m(0.1, 0.4, 0.4, 0.4, TC, 1.0, 0.0))
