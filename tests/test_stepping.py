"""Meltran V's stepping controller (``planner.kind=energy``): its timing model and the diagram.

Oracles: numerical integration of the free LIPM (scipy), the closed forms of eqs. 24, 27 and 30,
and, in the diagram tests, the orbital energy recomputed from the logged CoM and foot positions.
"""

import csv
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drake_lipm.errors import ConfigError
from drake_lipm.lipm.dynamics import GRAVITY_MPS2, time_constant_s
from drake_lipm.lipm.lateral import energy_reference, exchange_speed_mps, half_period_s
from drake_lipm.lipm.stepping import (
    MIN_DOUBLE_SUPPORT_S,
    SteppingTiming,
    free_time_to_reach_s,
    predicted_double_support_s,
)
from drake_lipm.planners.energy import stepping_timing
from drake_lipm.robot.description import load_robot
from sims.run import run_scenario
from sims.settings import RunConfig

ZC = 0.798
TC = time_constant_s(ZC)


def _free_lipm_time(y0, v0, target):
    """Oracle: integrate y'' = g/zc y until y reaches the target on y0's side, moving away from the foot."""
    side = 1.0 if y0 > 0 else -1.0

    def event(t, z):
        return side * z[0] - target

    event.terminal = True
    event.direction = 1.0
    sol = solve_ivp(
        lambda t, z: [z[1], GRAVITY_MPS2 / ZC * z[0]], (0, 5), [y0, v0], events=event, rtol=1e-11, atol=1e-13
    )
    return sol.t_events[0][0] if len(sol.t_events[0]) else None


@pytest.mark.parametrize("y0,v0", [(0.08, -0.2245), (-0.08, 0.2245), (0.05, -0.05), (0.07, -0.3), (0.06, 0.02)])
def test_free_time_to_reach_matches_integration(y0, v0):
    expected = _free_lipm_time(y0, v0, 0.064)
    got = free_time_to_reach_s(y0, v0, 0.064, TC)
    if expected is None:
        assert got is None
    else:
        assert got == pytest.approx(expected, abs=1e-7)


def test_free_time_is_none_when_the_body_crosses_over_the_foot():
    # E > 0 toward the foot: the body passes over it and never comes back out on its own side
    assert free_time_to_reach_s(0.05, -0.5, 0.064, TC) is None


def test_ideal_single_support_is_the_e_ref_orbit_from_the_midpoint_to_the_touchdown():
    timing = SteppingTiming(alpha=0.6, beta=0.1, s_m=0.08, tc_s=TC, zc_m=ZC)
    v_ex = exchange_speed_mps(0.6, 0.08, TC)
    assert timing.v_ex_mps == pytest.approx(v_ex)
    assert timing.energy_ref == pytest.approx(energy_reference(0.6, 0.08, ZC))
    # the ideal exchange at y = s with speed v_ex toward the foot is on the E_ref orbit (eqs. 26, 27, 30)
    assert 0.5 * v_ex**2 - 0.5 * GRAVITY_MPS2 / ZC * 0.08**2 == pytest.approx(timing.energy_ref, rel=1e-9)
    assert timing.single_support_s == pytest.approx(_free_lipm_time(0.08, -v_ex, 0.064), abs=1e-6)
    # with the double support at v_ex the half period is within 3 % of eq. 24's
    half = timing.single_support_s + timing.double_support_s
    assert half == pytest.approx(half_period_s(0.6, TC), rel=0.03)


def test_predicted_double_support_at_v_ex_is_eq_34s_crossing_time():
    timing = SteppingTiming(alpha=0.6, beta=0.1, s_m=0.08, tc_s=TC, zc_m=ZC)
    t = predicted_double_support_s(timing, timing.touchdown_y_m, timing.v_ex_mps, dt_s=1e-5)
    assert t == pytest.approx(2 * 0.1 * 0.08 / timing.v_ex_mps, abs=2e-4)
    # slower at the touchdown: it takes longer; never shorter than the minimum
    assert predicted_double_support_s(timing, timing.touchdown_y_m, 0.5 * timing.v_ex_mps) > t
    assert predicted_double_support_s(timing, 0.08, 2.0) >= MIN_DOUBLE_SUPPORT_S


def test_a_swing_landing_before_the_turning_point_is_a_config_error():
    config = RunConfig()
    config.gait.lateral_alpha, config.gait.lateral_beta = 0.7, 0.2
    with pytest.raises(ConfigError, match="lateral_beta"):
        stepping_timing(load_robot("meltran_v"), config)


# ---------------------------------------------------------------- the diagram


def _read(out_dir):
    with open(out_dir / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    cols = {k: np.array([np.nan if r[k] == "" else float(r[k]) for r in rows]) for k in rows[0] if k != "phase"}
    cols["phase"] = np.array([r["phase"] for r in rows])
    with open(out_dir / "steps.csv") as handle:
        steps = list(csv.DictReader(handle))
    return cols, steps


def _energy_about(col, prefix, zc):
    """Oracle: eq. 26 from the logged CoM and sole positions, sideways to the base heading."""
    yaw = col["base_yaw_rad"]
    y = -np.sin(yaw) * (col["com_x_m"] - col[prefix + "x_m"]) + np.cos(yaw) * (col["com_y_m"] - col[prefix + "y_m"])
    vy = -np.sin(yaw) * col["com_vx_mps"] + np.cos(yaw) * col["com_vy_mps"]
    return 0.5 * vy**2 - GRAVITY_MPS2 / (2 * zc) * y**2


def _check_stepping(result, col, steps, robot):
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["qp_failures"] == 0
    assert s["max_friction_ratio"] <= 1.0
    assert np.nanmin(col["com_z_m"]) > robot.nominal_com_height_m - 0.03
    assert max(float(r["slip_m"]) for r in steps) < 0.002
    zc = robot.nominal_com_height_m
    e_ref = energy_reference(0.6, 0.5 * robot.nominal_step_width_m, zc)
    phase = col["phase"]
    starts = [i for i in range(1, len(phase)) if phase[i] != "ds" and phase[i - 1] == "ds"]
    assert len(starts) == s["steps_planned"]
    for i in starts:  # the exchange happens the tick the energy about the new support reaches E_ref
        prefix = "lf_" if phase[i] == "ss_left" else "rf_"
        energy = _energy_about(col, prefix, zc)
        assert energy[i] >= e_ref - 1e-9
        assert energy[i - 1] < e_ref
    # from the third step on, E about the support foot stays within 10 % of E_ref through each single support
    for k, i in enumerate(starts):
        end = next(j for j in range(i, len(phase)) if phase[j] == "ds")
        prefix = "lf_" if phase[i] == "ss_left" else "rf_"
        energy = _energy_about(col, prefix, zc)[i:end]
        if k >= 2:
            assert np.max(np.abs(energy - e_ref)) <= 0.1 * abs(e_ref), f"step {k}"
    half = np.diff(col["t_s"][starts])
    assert np.median(half[1:]) == pytest.approx(half_period_s(0.6, time_constant_s(zc)), rel=0.10)
    return starts


def test_meltran_steps_in_place_with_the_energy_triggered_exchange(tmp_path):
    robot = load_robot("meltran_v")
    result = run_scenario("stepping", "meltran_v", tmp_path / "run", ["gait.steps=6"], quiet=True)
    col, steps = _read(tmp_path / "run")
    _check_stepping(result, col, steps, robot)
    # in place: every foot lands within 1 cm of where it stood
    for r in steps[2:]:
        assert abs(float(r["touchdown_x_m"])) < 0.01
    assert (tmp_path / "run" / "plots" / "stepping_lateral.png").stat().st_size > 10_000


def test_meltran_stepping_recovers_from_a_perturbed_lateral_start(tmp_path):
    robot = load_robot("meltran_v")
    push = ["push.force_N=60", "push.direction_rad=-1.5708", "push.start_s=0.35", "push.duration_s=0.2"]
    result = run_scenario("stepping", "meltran_v", tmp_path / "run", ["gait.steps=6"] + push, quiet=True)
    col, steps = _read(tmp_path / "run")
    y0, v0 = result.planner.stepping.lateral_state_at_launch
    assert v0 < -0.1  # the push sent the body right: the first support is the right foot
    assert col["phase"][np.flatnonzero(col["phase"] != "ds")[0]] == "ss_right"
    _check_stepping(result, col, steps, robot)


def test_meltran_walks_forward_six_steps_of_the_papers_fig_11(tmp_path):
    result = run_scenario("forward", "meltran_v", tmp_path / "run", [], quiet=True)
    col, steps = _read(tmp_path / "run")
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["steps_completed"] == 6 and s["qp_failures"] == 0 and s["max_friction_ratio"] <= 1.0
    lengths = np.diff([float(r["touchdown_x_m"]) for r in steps[1:]])
    assert np.all(lengths[1:-1] == pytest.approx(0.15, abs=0.03))  # the steady steps, placement law eqs. 32-34
    assert max(float(r["slip_m"]) for r in steps) < 0.002
    starts = [i for i in range(1, len(col["phase"])) if col["phase"][i] != "ds" and col["phase"][i - 1] == "ds"]
    ss = [
        next(j for j in range(i, len(col["phase"])) if col["phase"][j] == "ds") - i for i in starts
    ]  # single-support lengths in ticks
    assert np.median(ss) * 1e-3 == pytest.approx(0.55, rel=0.1)
    assert math.isfinite(s["mean_speed_mps"]) and s["mean_speed_mps"] > 0.1
