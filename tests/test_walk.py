"""Diagram-level walking tests: short runs of the full stack, asserting what physically happened."""

import csv
import math

import numpy as np
import pytest

from sims.run import run_scenario

FAST = ["planner.final_stand_s=0.5"]


def _timeseries(out_dir):
    with open(out_dir / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([float(r[k]) if r[k] not in ("",) and k != "phase" else np.nan for r in rows]) for k in rows[0]}


def _steps(out_dir):
    with open(out_dir / "steps.csv") as handle:
        return list(csv.DictReader(handle))


def _walk(tmp_path, scenario, overrides, name="run"):
    result = run_scenario(scenario, "kajita_humanoid", tmp_path / name, FAST + overrides, quiet=True)
    return result, _timeseries(tmp_path / name), _steps(tmp_path / name)


def test_forward_walk_takes_every_step_where_planned_without_slipping(tmp_path):
    result, ts, steps = _walk(tmp_path, "forward", ["gait.steps=4"])
    s = result.summary
    assert s["status"] == "ok" and result.exit_status == 0
    assert s["steps_planned"] == 5 and s["steps_completed"] == 5  # 4 steps and the closing step
    assert s["qp_failures"] == 0
    assert np.nanmax(np.abs(ts["com_z_m"] - 0.542)) < 0.03
    for row in steps:
        assert float(row["slip_m"]) < 2e-3
        assert abs(float(row["slip_yaw_rad"])) < 0.01
        landed = np.hypot(
            float(row["touchdown_x_m"]) - float(row["planned_x_m"]),
            float(row["touchdown_y_m"]) - float(row["planned_y_m"]),
        )
        assert landed < 0.01, row
    # the robot went forward by 4 steps plus the closing step's half step, and ended over its feet
    assert s["final_com_xy_m"][0] == pytest.approx(0.8, abs=0.05)
    assert abs(s["final_com_xy_m"][1]) < 0.01
    # the CoM followed its reference
    assert np.nanmax(np.hypot(ts["com_x_m"] - ts["com_ref_x_m"], ts["com_y_m"] - ts["com_ref_y_m"])) < 0.01
    ratio = np.concatenate([ts["lf_friction_ratio"], ts["rf_friction_ratio"]])
    assert np.nanmax(ratio) <= 1.0  # foot-level friction never reaches the ground's (outputs.md)
    # Meltran's lateral orbital energy columns (eq. 26 about the support foot, E_ref of eq. 27)
    from drake_lipm.lipm.lateral import energy_reference

    assert np.allclose(ts["energy_ref_y"], energy_reference(0.6, 0.06, 0.542))
    single = np.isin(np.arange(len(ts["t_s"])), np.flatnonzero((ts["t_s"] > 1.0) & (ts["t_s"] < 2.4)))
    assert np.all(np.isfinite(ts["energy_y"][single])) and np.all(ts["energy_y"][single] < 0.0)
    assert s["max_friction_ratio"] == pytest.approx(np.nanmax(ratio))


def test_short_circle_turns_by_the_planned_heading(tmp_path):
    result, ts, steps = _walk(tmp_path, "circle", ["gait.steps=6"])
    s = result.summary
    assert s["status"] == "ok" and s["steps_completed"] == 7
    assert abs(s["heading_error_rad"]) < 0.03
    yaws = [float(r["touchdown_yaw_rad"]) for r in steps[2:]]
    planned = [float(r["planned_yaw_rad"]) for r in steps[2:]]
    assert np.allclose(np.angle(np.exp(1j * (np.array(yaws) - planned))), 0.0, atol=0.02)
    assert s["max_slip_m"] < 2e-3


@pytest.mark.parametrize(
    "overrides",
    [
        ["gait.step_length_m=0.1", "gait.single_support_s=0.7"],
        ["gait.step_length_m=0.15", "gait.single_support_s=0.5"],
        ["gait.turn_per_step_rad=0.3927"],  # pi/8
        ["gait.turn_per_step_rad=0.3927", "ground.mu=0.4", "controller.mu=0.4"],
        ["gait.step_length_m=0.25", "gait.single_support_s=0.5"],
        ["gait.step_length_m=0.15", "gait.single_support_s=0.3"],
        ["gait.step_length_m=0.25"],
        ["gait.step_length_m=0.2", "gait.single_support_s=0.3"],
        ["gait.step_length_m=0.15", "gait.single_support_s=0.3", "gait.turn_per_step_rad=0.3927"],
        ["gait.step_length_m=0.15", "gait.single_support_s=0.3", "ground.mu=0.4", "controller.mu=0.4"],
        ["gait.step_length_m=0.25", "gait.turn_per_step_rad=0.3927", "ground.mu=0.4", "controller.mu=0.4"],
        # the automatic pelvis pitch (planner.trunk_pitch_share): upright these slipped 21 and 18 mm
        ["gait.step_length_m=0.2", "gait.single_support_s=0.3", "ground.mu=0.4", "controller.mu=0.4"],
        ["gait.step_length_m=0.2", "gait.single_support_s=0.3", "gait.turn_per_step_rad=0.3927"]
        + ["ground.mu=0.4", "controller.mu=0.4"],
        # and the knees kept bent (controller.knee_min_rad): with them straight this one slipped 4.7-20 mm
        ["gait.step_length_m=0.25", "gait.single_support_s=0.3"],
        # and the pelvis's slower return from its counter-yaw (0.6 s): with 0.3 s this one slipped 6.2 mm
        ["gait.step_length_m=0.25", "gait.single_support_s=0.3", "gait.turn_per_step_rad=0.3927"],
    ],
    ids=[
        "short-slow",
        "medium",
        "turn-pi/8",
        "turn-pi/8-mu0.4",
        "long-0.25-slow",
        "fast-ss-0.3",
        "long-0.25",
        "fast-0.2-ss-0.3",
        "fast-turn-pi/8-ss-0.3",
        "fast-ss-0.3-mu0.4",
        "long-0.25-turn-pi/8-mu0.4",
        "fast-0.2-ss-0.3-mu0.4",
        "fast-0.2-ss-0.3-turn-pi/8-mu0.4",
        "fastest-0.25-ss-0.3",
        "fastest-0.25-ss-0.3-turn-pi/8",
    ],
)
def test_parameter_sweep_walks_end_ok_with_little_slip(tmp_path, overrides):
    scenario = "circle" if any("turn" in o for o in overrides) else "forward"
    result, _, steps = _walk(tmp_path, scenario, ["gait.steps=5"] + overrides)
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["qp_failures"] == 0
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3


def test_a_pi_over_8_circle_closes(tmp_path):
    result, _, steps = _walk(tmp_path, "circle", ["gait.steps=16", "gait.turn_per_step_rad=0.3927"])
    s = result.summary
    assert s["status"] == "ok" and s["steps_completed"] == 17
    assert s["closure_error_m"] <= 0.05 and abs(s["heading_error_rad"]) <= 0.03
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3


def test_a_fast_gait_on_low_friction_walks_with_the_whole_swing_and_a_compliant_pelvis_tilt(tmp_path):
    # 0.2 m in 0.3 s on mu 0.4 slips 21 mm with an upright pelvis and the other defaults; spreading the swing
    # over the whole single support and letting the torso tilt take up the swing leg's reaction brings it
    # under 5 mm (the default, automatic pelvis pitch is the other way: the parameter sweep)
    knobs = ["gait.swing_horizontal_fraction=1.0", "controller.weight_base_tilt=0.5", "planner.trunk_pitch_share=0"]
    fast = ["gait.step_length_m=0.2", "gait.single_support_s=0.3", "ground.mu=0.4", "controller.mu=0.4"]
    result, ts, steps = _walk(tmp_path, "forward", ["gait.steps=5"] + fast + knobs)
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["qp_failures"] == 0 and s["steps_completed"] == 6
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3
    assert np.nanmax(np.abs(ts["com_z_m"] - 0.542)) < 0.03


def test_the_fastest_steps_on_low_friction_walk_with_a_pitching_pelvis_that_follows_its_plan(tmp_path):
    # 0.25 m in 0.3 s on mu 0.4: the plan needs 1.56 times the friction there is with the pelvis upright
    # (it falls); by default the pelvis pitches to take up half of the legs' pitch moment (the automatic
    # share's cap), which brings that to 0.93
    from drake_lipm.planners import references as refs

    fast = ["gait.step_length_m=0.25", "gait.single_support_s=0.3", "ground.mu=0.4", "controller.mu=0.4"]
    overrides = FAST + ["gait.steps=5"] + fast
    result = run_scenario("forward", "kajita_humanoid", tmp_path / "run", overrides, True, True)
    s, steps = result.summary, _steps(tmp_path / "run")
    assert s["status"] == "ok", s["reason"]
    assert s["qp_failures"] == 0 and s["steps_completed"] == 6
    assert s["trunk_pitch_share"] > 0.4 and s["plan_friction_demand"] < 1.0
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3
    # the pelvis pitched as planned (the price: 0.45 rad at the peak, at 5 rad/s), tracked to 0.03 rad rms
    log = result.controller.input_log
    x = np.array([row[0] for row in log])
    r = np.array([row[1] for row in log])
    w, qx, qy, qz = x[:, :4].T
    pitch = np.arcsin(np.clip(2.0 * (w * qy - qz * qx), -1.0, 1.0))
    planned = r[:, refs.SLICES["base_pitch"].start]
    assert np.max(np.abs(planned)) > 0.2
    assert np.sqrt(np.mean((pitch - planned) ** 2)) < 0.03 and np.max(np.abs(pitch - planned)) < 0.12


@pytest.mark.parametrize("model", ["kinematic", "nominal"])
def test_the_fastest_corner_walks_when_the_pelvis_takes_the_ground_forces_yaw_moment(tmp_path, model):
    """0.25 m steps in 0.3 s with pi/8 turns on mu 0.4, the corner of the parameter box: until the counter-yaw
    took the planned ground force's yaw moment about the CoM (pattern.ground_force_yaw_moment) the stance
    foot spun at the second turning step and slipped 6.0 mm (nominal) and 7.8 mm (kinematic)."""
    fast = ["gait.single_support_s=0.3", "gait.step_length_m=0.25", "gait.turn_per_step_rad=0.3927"]
    overrides = ["gait.steps=5", "ground.mu=0.4", "controller.mu=0.4", f"planner.momentum_model={model}"]
    result, _, steps = _walk(tmp_path, "circle", overrides + fast)
    assert result.summary["status"] == "ok" and result.summary["qp_failures"] == 0
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3
    assert max(abs(float(r["slip_yaw_rad"])) for r in steps if r["slip_yaw_rad"] and r["t_liftoff_s"]) < 0.03


def test_walking_summary_reports_speed_and_touchdowns_from_contact(tmp_path):
    result, ts, steps = _walk(tmp_path, "forward", ["gait.steps=6"])
    s = result.summary
    # mean speed over the walk, step_length / (T_s + T_dbl) = 0.4 m/s in the steady part
    assert s["mean_speed_mps"] == pytest.approx(0.4, rel=0.2)
    for row in steps[2:]:
        t_down = float(row["t_touchdown_s"])
        i = int(round(t_down / 0.001))
        foot = "lf_" if row["foot"] == "left" else "rf_"
        assert ts[foot + "contact"][i] == 1 and ts[foot + "contact"][i - 2] == 0
    assert math.isfinite(s["tick_us_median"]) and s["qp_solve_us_median"] > 0


def test_the_mpc_planner_walks_forward_and_reports_its_solves(tmp_path):
    result, ts, steps = _walk(tmp_path, "forward", ["gait.steps=4", "planner.kind=mpc"])
    s = result.summary
    assert s["status"] == "ok" and s["steps_completed"] == 5 and s["qp_failures"] == 0
    assert max(float(r["slip_m"]) for r in steps) <= 2e-3
    assert s["max_friction_ratio"] <= 1.0
    assert np.nanmax(np.abs(ts["com_z_m"] - 0.542)) < 0.03
    assert s["final_com_xy_m"][0] == pytest.approx(0.8, abs=0.05)
    planner = result.planner
    assert len(planner.solve_us) >= 40  # 10 Hz over the walk, plus every lift-off and touchdown
    # the CoM reference is the MPC's: the logged reference follows its plan, not the closed-form pattern
    assert np.nanmax(np.abs(ts["com_ref_x_m"] - planner.pattern.com[: len(ts["t_s"]), 0])) > 1e-3


def test_the_mpc_tracks_a_velocity_command_with_a_turn(tmp_path):
    command = [
        "command.start_s=0.6",
        "command.ramp_s=0.5",
        "command.turn_start_s=1.6",
        "command.turn_duration_s=1.0",
        "command.turn_rate_radps=0.4",
        "command.stop_s=3.0",
    ]
    result, ts, steps = _walk(tmp_path, "velocity", command)
    s = result.summary
    assert s["status"] == "ok" and s["qp_failures"] == 0 and s["mpc_failures"] == 0
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3
    cmd = np.hypot(ts["cmd_vx_mps"], ts["cmd_vy_mps"])
    actual = np.hypot(ts["com_vx_mps"], ts["com_vy_mps"])
    steady = (ts["t_s"] >= 1.6) & (ts["t_s"] < 3.0)  # at 0.3 m/s, turning then straight
    assert np.allclose(cmd[steady], 0.3)
    assert np.mean(actual[steady]) == pytest.approx(0.3, rel=0.15)
    assert ts["base_yaw_rad"][-1] == pytest.approx(0.4, abs=0.05)  # 0.4 rad/s for 1 s
    assert np.hypot(*ts["com_vx_mps"][-1:], *ts["com_vy_mps"][-1:]) < 0.05  # stopped


def test_the_mpc_recovers_from_a_100_N_push_by_moving_its_footholds(tmp_path):
    result, ts, steps = _walk(tmp_path, "push", ["gait.steps=7"])
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["steps_completed"] == s["steps_planned"] == 8
    assert s["qp_failures"] == 0 and s["mpc_failures"] == 0
    assert s["max_friction_ratio"] <= 1.0
    assert max(float(r["slip_m"]) for r in steps) <= 5e-3
    # the CoM stayed bounded: it ends at rest between the last two footholds
    walk = result.planner.walk
    end = 0.5 * (walk.footholds[-1] + walk.footholds[-2])
    assert np.hypot(*(np.array(s["final_com_xy_m"]) - end)) < 0.05
    # and it adapted: footholds after the push moved from their nominal places
    nominal = np.array([[f.x_m, f.y_m] for f in walk.nominal])
    assert np.max(np.linalg.norm(walk.footholds - nominal, axis=1)) > 0.02


def _planner(scenario, overrides):
    from drake_lipm.planners.placement import PlacementPlanner
    from drake_lipm.robot.description import load_robot
    from sims.scenarios import load_scenario, resolve_config

    config = resolve_config(load_scenario(scenario), "kajita_humanoid", ["gait.steps=5"] + overrides)
    return PlacementPlanner(load_robot("kajita_humanoid"), config), config


def test_the_plans_friction_demand_is_its_com_acceleration_over_mu_g():
    from sims.run import plan_friction_demand

    planner, config = _planner("forward", [])
    pat = planner.pattern
    # oracle: the second finite difference of the planned CoM position
    dt = pat.t[1] - pat.t[0]
    acc = np.gradient(np.gradient(pat.com, dt, axis=0), dt, axis=0)
    assert planner.planned_max_com_acc_mps2 == pytest.approx(np.max(np.hypot(acc[2:-2, 0], acc[2:-2, 1])), rel=0.02)
    assert plan_friction_demand(planner, config) < 0.6  # the default gait uses half of the friction at most
    upright = ["planner.trunk_pitch_share=0"]
    fastest, config = _planner("forward", ["gait.single_support_s=0.3", "gait.step_length_m=0.25"] + upright)
    assert plan_friction_demand(fastest, config) > 1.05  # with the pelvis upright it asks for more than mu g
    slower, config = _planner(
        "circle", ["gait.single_support_s=0.3", "gait.turn_per_step_rad=0.3927"] + ["gait.step_length_m=0.15"]
    )
    assert plan_friction_demand(slower, config) < 1.0  # in the sweep, ends ok


def test_a_run_reports_the_plans_friction_demand_and_warns_above_one(tmp_path):
    import warnings

    from drake_lipm.errors import FrictionDemandWarning

    fast = ["gait.single_support_s=0.3", "gait.step_length_m=0.25"]
    for steps, warned in ((1, False), (2, True)):  # one fast step needs 0.87 mu g, two need 1.23 mu g
        overrides = FAST + [f"gait.steps={steps}", "planner.trunk_pitch_share=0"] + fast
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = run_scenario("forward", "kajita_humanoid", tmp_path / f"run{steps}", overrides, quiet=True)
        s = result.summary
        assert s["plan_friction_demand"] == pytest.approx(s["planned_max_com_acc_mps2"] / (0.5 * 9.81))
        assert (s["plan_friction_demand"] > 1.0) == warned
        ours = [w for w in caught if issubclass(w.category, FrictionDemandWarning)]
        assert len(ours) == int(warned)
        if warned:
            assert "times the friction available" in str(ours[0].message)


def test_the_knees_stay_bent_by_the_configured_margin_on_the_fastest_steps(tmp_path):
    # straight, a leg is singular: 0.25 m steps in 0.3 s straightened the knees (to 0.000 rad) with no margin
    from drake_lipm.robot.description import load_robot, make_model_plant

    plant, model = make_model_plant(load_robot("kajita_humanoid"))
    knees = [plant.GetJointByName(name, model).position_start() for name in ("l_knee", "r_knee")]
    fast = FAST + ["gait.steps=5", "gait.step_length_m=0.25", "gait.single_support_s=0.3"]
    fast += ["gait.com_height_m=0.542"]  # the nominal plane: the automatic one is lowered for the knees
    # the nominal momentum model: on this plane the plan's stance knees straighten, where the kinematic model
    # has no posture (it solves them with the CoM lowered) and the knee then dips to 0.35 rad
    fast += ["planner.momentum_model=nominal"]
    least = {}
    for bend in (0.0, 0.4):
        overrides = fast + [f"controller.knee_min_rad={bend}"]
        result = run_scenario("forward", "kajita_humanoid", tmp_path / f"run{bend}", overrides, True, True)
        x = np.array([row[0] for row in result.controller.input_log])
        least[bend] = x[:, knees].min()
        if bend > 0.0:
            assert result.summary["status"] == "ok" and result.controller.joint_limit_relaxations == 0
    assert least[0.0] < 0.05
    assert least[0.4] > 0.4 - 0.05  # the joint-limit rows stop the knee within their 50 ms horizon (0.383)


def test_the_kinematic_momentum_model_puts_the_measured_zmp_on_its_reference(tmp_path):
    """planner.momentum_model=kinematic: the multibody ZMP the contact forces make stays within millimetres of the
    planned ZMP in single support (measured on the 20-step walk: p95 2.6 mm, against 46 mm with the nominal
    model), because the CoM plan pays for the momentum the legs really have."""
    errors = {}
    for model in ("kinematic", "nominal"):
        result, _, _ = _walk(tmp_path, "forward", ["gait.steps=4", f"planner.momentum_model={model}"], name=model)
        assert result.summary["status"] == "ok" and result.summary["max_slip_m"] < 0.002
        with open(tmp_path / model / "timeseries.csv") as handle:
            rows = [r for r in csv.DictReader(handle) if r["phase"] != "ds"]
        err = [
            math.hypot(float(r["zmp_x_m"]) - float(r["zmp_ref_x_m"]), float(r["zmp_y_m"]) - float(r["zmp_ref_y_m"]))
            for r in rows
        ]
        errors[model] = np.percentile(err, 95)
    assert errors["kinematic"] < 0.008, errors
    assert errors["nominal"] > 3 * errors["kinematic"], errors


def test_the_placement_planner_tracks_a_velocity_command_too(tmp_path):
    result, ts, steps = _walk(
        tmp_path, "velocity", ["planner.kind=placement", "command.stop_s=3.0", "command.turn_start_s=2.0"]
    )
    s = result.summary
    assert s["status"] == "ok" and s["steps_completed"] == s["steps_planned"]
    assert s["max_slip_m"] < 1e-3 and s["max_friction_ratio"] < 1.0
    walking = (ts["t_s"] > 2.0) & (ts["t_s"] < 3.0)  # at the commanded speed, turning
    speed = np.hypot(ts["com_vx_mps"][walking], ts["com_vy_mps"][walking]).mean()
    assert abs(speed - 0.3) < 0.05
