"""Tests of footstep sequences with direction control (Kajita 2001 sections 4.2-4.3)."""

import math

import numpy as np
import pytest

from drake_lipm.errors import FootstepPlanError
from drake_lipm.lipm.dynamics import lipm_transition
from drake_lipm.lipm.footsteps import GaitParameters, plan_footsteps, steady_start_state


def _gait(**kw):
    base = dict(
        steps=10,
        step_length_m=0.2,
        step_width_m=0.12,
        turn_per_step_rad=0.0,
        single_support_s=0.4,
        double_support_s=0.1,
        com_height_m=0.542,
    )
    base.update(kw)
    return GaitParameters(**base)


def test_straight_walk_places_feet_at_the_step_length_and_width():
    plan = plan_footsteps(_gait())
    xs = np.array([f.x_m for f in plan.footsteps])
    ys = np.array([f.y_m for f in plan.footsteps])
    assert np.allclose(np.diff(xs[1:]), 0.2, atol=1e-9)
    assert np.allclose(np.abs(ys), 0.06, atol=1e-9)
    sides = [f.side for f in plan.footsteps]
    assert sides[:4] == ["left", "right", "left", "right"]
    assert all(sides[i] != sides[i + 1] for i in range(len(sides) - 1))


def test_kajita_circle_of_20_steps_returns_to_its_start_within_1_mm():
    plan = plan_footsteps(_gait(steps=20, turn_per_step_rad=math.pi / 10))
    first, last = plan.footsteps[1], plan.footsteps[-1]  # the right foot: first support and the 20th step
    assert last.side == first.side == "right"
    assert math.hypot(last.x_m - first.x_m, last.y_m - first.y_m) < 1e-3
    assert last.yaw_rad == pytest.approx(2 * math.pi)
    # every step turns by pi/10
    yaws = [f.yaw_rad for f in plan.footsteps[1:]]
    assert np.allclose(np.diff(yaws), math.pi / 10)


def test_timing_of_touchdowns_and_liftoffs():
    g = _gait(steps=4)
    plan = plan_footsteps(g, t_first_support_s=1.0)
    period = g.single_support_s + g.double_support_s
    fs = plan.footsteps
    assert fs[0].t_touchdown_s is None and fs[0].t_liftoff_s == pytest.approx(1.0)
    for i in range(2, len(fs)):
        assert fs[i].t_touchdown_s == pytest.approx(1.0 + (i - 2) * period + g.single_support_s)
    assert fs[-1].t_liftoff_s is None and fs[-2].t_liftoff_s is None
    for f in fs:
        if f.t_touchdown_s is not None and f.t_liftoff_s is not None:
            assert f.t_liftoff_s - f.t_touchdown_s == pytest.approx(period + g.double_support_s)


def test_supports_follow_the_closed_form_and_the_double_support_is_straight():
    g = _gait(steps=6, turn_per_step_rad=0.2)
    plan = plan_footsteps(g)
    for k, sp in enumerate(plan.supports):
        foot = plan.footsteps[sp.footstep]
        x, v = lipm_transition(sp.com_start_m - [foot.x_m, foot.y_m], sp.vel_start_mps, g.single_support_s, g.tc_s)
        assert sp.com_end_m == pytest.approx(x + [foot.x_m, foot.y_m])
        if k + 1 < len(plan.supports):
            nxt = plan.supports[k + 1]
            assert nxt.com_start_m == pytest.approx(sp.com_end_m + sp.vel_end_mps * g.double_support_s)
            assert nxt.vel_start_mps == pytest.approx(sp.vel_end_mps)


def test_steady_state_is_a_fixed_point_and_straight_walk_has_the_periodic_one():
    from drake_lipm.lipm.footsteps import periodic_start_state

    rel, vel = steady_start_state(_gait())
    p_rel, p_vel = periodic_start_state(_gait(), -1.0)
    assert rel == pytest.approx(p_rel, abs=1e-9) and vel == pytest.approx(p_vel, abs=1e-9)


def test_bad_plans_raise_footstep_plan_errors():
    with pytest.raises(FootstepPlanError):
        plan_footsteps(_gait(steps=0))
    with pytest.raises(FootstepPlanError):
        plan_footsteps(_gait(step_width_m=0.0))
