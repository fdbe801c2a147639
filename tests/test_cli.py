"""Tests of the command line: list, a stand run's files and columns, and every kind of bad input."""

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from drake_lipm.robot.description import load_robot
from sims.metrics import TIMESERIES_COLUMNS
from sims.outputs import STEPS_COLUMNS

REPO = Path(__file__).resolve().parent.parent
SUMMARY_KEYS = {
    "scenario",
    "robot",
    "status",
    "reason",
    "steps_planned",
    "steps_completed",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "mean_speed_mps",
    "start_com_xy_m",
    "final_com_xy_m",
    "closure_error_m",
    "heading_error_rad",
    "max_slip_m",
    "total_slip_m",
    "max_slip_yaw_rad",
    "max_friction_ratio",
    "qp_failures",
    "qp_solve_us_median",
    "tick_us_median",
    "config",
}
DOCUMENTED_TIMESERIES = (
    "t_s com_x_m com_y_m com_z_m com_vx_mps com_vy_mps com_ref_x_m com_ref_y_m zmp_x_m zmp_y_m zmp_ref_x_m "
    "zmp_ref_y_m base_yaw_rad phase qp_status qp_solve_us tick_us"
).split() + [
    p + c for p in ("lf_", "rf_") for c in "x_m y_m z_m yaw_rad contact fn_N ft_N slip_mps friction_ratio".split()
]
DOCUMENTED_STEPS = (
    "step foot t_touchdown_s t_liftoff_s planned_x_m planned_y_m planned_yaw_rad touchdown_x_m touchdown_y_m "
    "touchdown_yaw_rad slip_m slip_yaw_rad max_slip_mps max_friction_ratio"
).split()


def cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "sims", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={**os.environ, **(env or {})},
        timeout=600,
    )


def test_list_names_both_robots_and_the_stand_scenario():
    out = cli("list")
    assert out.returncode == 0
    lines = out.stdout.splitlines()
    assert any(line.startswith("scenario stand") for line in lines)
    assert any(line.startswith("robot kajita_humanoid") for line in lines)
    assert any(line.startswith("robot meltran_v") for line in lines)


def test_documented_columns_are_the_ones_written():
    assert set(DOCUMENTED_TIMESERIES) <= set(TIMESERIES_COLUMNS)
    assert list(STEPS_COLUMNS) == DOCUMENTED_STEPS


def test_stand_run_writes_the_documented_files_and_ends_ok(tmp_path):
    out_dir = tmp_path / "stand"
    res = cli("run", "stand", "--robot", "kajita_humanoid", "--out", str(out_dir), "--set", "sim.duration_s=1.0")
    assert res.returncode == 0, res.stderr
    assert "ok" in res.stdout
    assert "t =" in res.stderr  # progress lines
    with open(out_dir / "timeseries.csv") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        rows = list(reader)
    assert set(DOCUMENTED_TIMESERIES) <= set(header)
    assert len(rows) == pytest.approx(1001, abs=1)
    with open(out_dir / "steps.csv") as handle:
        steps = list(csv.reader(handle))
    assert steps[0] == DOCUMENTED_STEPS
    assert [r[1] for r in steps[1:]] == ["left", "right"]  # standing: the two initial stances, never lifted
    assert all(r[3] == "" for r in steps[1:])
    summary = json.loads((out_dir / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["status"] == "ok" and summary["reason"] == ""
    assert summary["config"]["sim"]["duration_s"] == 1.0
    assert summary["max_friction_ratio"] <= 1.0
    assert (out_dir / "plots" / "top_view.png").stat().st_size > 10_000
    assert (out_dir / "plots" / "com_zmp_time.png").stat().st_size > 10_000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary leftovers
    assert not [p for p in out_dir.iterdir() if p.name.startswith(".")]  # nor the streamed columns' scratch
    # quiet suppresses progress, and a second run replaces the first
    res = cli("run", "stand", "--out", str(out_dir), "--set", "sim.duration_s=0.2", "--quiet")
    assert res.returncode == 0 and res.stderr == ""
    assert json.loads((out_dir / "summary.json").read_text())["sim_time_s"] == pytest.approx(0.2)


def test_a_fall_ends_the_run_with_status_fell_and_exit_1(tmp_path):
    out_dir = tmp_path / "fall"
    res = cli(
        "run",
        "stand",
        "--out",
        str(out_dir),
        "--quiet",
        "--set",
        "controller.joint_kp=0",
        "--set",
        "controller.joint_kd=0",
    )
    assert res.returncode == 1
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["status"] == "fell" and summary["reason"]
    assert summary["sim_time_s"] < 3.0
    # the reason names the first tick at which the logged CoM is below 70 % of its nominal height
    t_fall = float(summary["reason"].split("at t = ")[1].split(" s")[0])
    with open(out_dir / "timeseries.csv") as handle:
        rows = [(float(r["t_s"]), float(r["com_z_m"])) for r in csv.DictReader(handle)]
    threshold = 0.7 * load_robot("kajita_humanoid").nominal_com_height_m
    first = next(t for t, z in rows if z < threshold)
    assert first == pytest.approx(t_fall, abs=5e-4)


BAD_INPUTS = [
    (["run", "stand", "--robot", "nao"], "unknown robot 'nao'"),
    (["run", "sprint"], "unknown scenario 'sprint'"),
    (["run", "stand", "--set", "gait.foo=1"], "unknown configuration key 'gait.foo'"),
    (["run", "stand", "--set", "gait.steps=two"], "gait.steps"),
    (["run", "stand", "--set", "ground.mu=abc"], "ground.mu"),
    (["run", "stand", "--set", "ground.mu=0"], "ground.mu"),
    (["run", "stand", "--set", "controller.mu=-0.5"], "controller.mu"),
    (["run", "stand", "--set", "sim.duration_s=-1"], "sim.duration_s"),
    (["run", "stand", "--set", "gait.com_height_m=0"], "gait.com_height_m"),
    (["run", "stand", "--set", "gait.lateral_alpha=1.2"], "gait.lateral_alpha"),
    (["run", "stand", "--set", "gait.lateral_alpha=0"], "gait.lateral_alpha"),
    (["run", "stand", "--set", "planner.kind=magic"], "planner.kind"),
    (["run", "forward", "--set", "planner.touchdown_height_m=-0.01"], "planner.touchdown_height_m"),
    (["run", "forward", "--set", "gait.swing_horizontal_fraction=0.2"], "gait.swing_horizontal_fraction"),
    (["run", "forward", "--set", "controller.weight_com=0"], "controller.weight_com"),
    (["run", "forward", "--set", "controller.weight_base_tilt=0"], "controller.weight_base_tilt"),
    (["run", "forward", "--set", "planner.trunk_pitch_share=1"], "planner.trunk_pitch_share"),
    (["run", "forward", "--set", "planner.friction_demand_target=0"], "planner.friction_demand_target"),
    (["run", "forward", "--set", "controller.knee_min_rad=-0.1"], "controller.knee_min_rad"),
    (["run", "forward", "--set", "planner.momentum_model=exact"], "planner.momentum_model"),
    (["run", "push", "--set", "planner.momentum_model=kinematic"], "needs planner.kind=placement"),
    (["run", "forward", "--set", "controller.knee_min_rad=0.7"], "nominal knee angle"),
    (["run", "forward", "--set", "planner.initial_stand_s=0.05"], "planner.initial_stand_s"),
    (["run", "push", "--set", "planner.solver=gurobi"], "planner.solver"),
    (["run", "push", "--set", "push.duration_s=-0.1"], "push.duration_s"),
    (["run", "velocity", "--set", "command.speed_mps=2"], "command.speed_mps"),
    (["run", "velocity", "--set", "command.stop_s=1.5"], "command.stop_s"),
    (["run", "stepping", "--set", "planner.kind=mpx"], "planner.kind"),
    (["run", "stepping", "--set", "gait.lateral_beta=0.3"], "gait.lateral_beta"),
    (["run", "stepping", "--set", "gait.turn_per_step_rad=0.1"], "gait.turn_per_step_rad"),
    (
        ["run", "invariant", "--robot", "razavi_biped", "--set", "planner.invariant_turn_gain=6"],
        "planner.invariant_turn_gain",
    ),
    (
        ["run", "invariant", "--robot", "razavi_biped", "--set", "planner.invariant_turn_rate_gain_s=-0.1"],
        "planner.invariant_turn_rate_gain_s",
    ),
    (["run", "invariant", "--robot", "razavi_biped", "--set", "controller.period_s=0.00001"], "controller.period_s"),
    (
        ["run", "forward", "--robot", "duong_biped", "--set", "planner.alip_heading_gain=1.5"],
        "planner.alip_heading_gain",
    ),
    (["run", "forward", "--robot", "duong_biped", "--set", "gait.single_support_s=0.05"], "gait.single_support_s"),
    (["run", "forward", "--set", "planner.kind=alip"], "which it cannot walk"),
    (["run", "stand", "--set", "nokey"], "KEY=VALUE"),
    (["run", "forward", "--set", "gait.com_height_m=5"], "beyond kajita_humanoid's reach"),
    (["run", "stepping", "--robot", "meltran_v", "--set", "gait.com_height_m=5"], "beyond meltran_v's reach"),
    (["run", "forward", "--set", "gait.steps=100000", "--set", "sim.duration_s=0.01"], "gait.steps"),
]


@pytest.mark.parametrize("args,message", BAD_INPUTS)
def test_bad_input_gives_one_line_exit_2_and_no_output(tmp_path, args, message):
    out_dir = tmp_path / "out"
    res = cli(*args, "--out", str(out_dir))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert not out_dir.exists()
    assert list(tmp_path.iterdir()) == []


def test_an_output_path_through_a_file_is_one_line_and_exit_2(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("not a directory")
    for out in (afile, afile / "run"):
        res = cli("run", "stand", "--out", str(out), "--quiet")
        assert res.returncode == 2
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "is not a directory" in lines[0], res.stderr
    assert afile.read_text() == "not a directory"


def test_a_simulation_that_blows_up_ends_failed_with_its_reason_and_keeps_the_files(tmp_path):
    out = tmp_path / "run"
    push = [
        "--set",
        "push.force_per_weight=null",
        "--set",
        "push.force_N=1e9",
        "--set",
        "push.start_s=0.55",
        "--set",
        "sim.duration_s=1.0",
    ]
    res = cli("run", "push", *push, "--out", str(out), "--quiet")
    assert res.returncode == 1, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert "the simulation" in summary["reason"] and "t = 0.5" in summary["reason"]
    assert 0.55 <= summary["sim_time_s"] < 0.6  # stopped at the blow-up, not at the end
    with open(out / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    assert len(rows) > 500  # the ticks up to the failure are kept
    assert "Traceback" not in res.stderr


def test_a_long_walk_with_a_short_duration_plans_only_the_steps_it_can_start(tmp_path):
    out = tmp_path / "run"
    res = cli("run", "forward", "--set", "gait.steps=2000", "--set", "sim.duration_s=1.2", "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps_requested"] == 2000
    # 0.5 s stand + two 0.5 s periods reach 1.2 s: 3 steps and the closing step, not 2001
    assert summary["steps_planned"] == 4
    assert summary["config"]["gait"]["steps"] == 3


def _broken_models(tmp_path, edit):
    models = tmp_path / "models"
    models.mkdir()
    for p in (REPO / "urdf").glob("kajita_humanoid.*"):
        shutil.copy(p, models / p.name)
    edit(models)
    return {"DRAKE_LIPM_URDF_DIR": str(models)}


@pytest.mark.parametrize(
    "edit,message",
    [
        (lambda m: (m / "kajita_humanoid.urdf").write_text("<robot name='x'><link"), "does not parse"),
        (
            lambda m: (m / "kajita_humanoid.yaml").write_text(
                (m / "kajita_humanoid.yaml").read_text().replace("base_body: body", "")
            ),
            "missing key 'base_body'",
        ),
    ],
)
def test_bad_model_files_give_one_line_exit_2_and_no_output(tmp_path, edit, message):
    env = _broken_models(tmp_path, edit)
    out_dir = tmp_path / "out"
    res = cli("run", "stand", "--out", str(out_dir), env=env)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
    assert not out_dir.exists()


def test_an_output_directory_that_is_not_a_run_is_not_overwritten(tmp_path):
    (tmp_path / "precious.txt").write_text("keep me")
    res = cli("run", "stand", "--out", str(tmp_path))
    assert res.returncode == 2
    assert (tmp_path / "precious.txt").read_text() == "keep me"


def test_a_velocity_command_needs_a_planner_that_plans_footsteps_ahead(tmp_path):
    res = cli("run", "velocity", "--set", "planner.kind=energy", "--out", str(tmp_path / "out"))
    assert res.returncode == 2 and "command.enabled" in res.stderr
    assert not (tmp_path / "out").exists()


def test_a_plan_beyond_friction_warns_in_one_line_even_when_quiet(tmp_path):
    out = tmp_path / "fast"
    args = [
        "run",
        "forward",
        "--out",
        str(out),
        "--quiet",
        "--set",
        "gait.steps=2",
        "--set",
        "planner.final_stand_s=0.5",
        "--set",
        "planner.trunk_pitch_share=0",  # the upright plan (the automatic share would pitch the pelvis)
    ]
    proc = cli(*args, "--set", "gait.step_length_m=0.25", "--set", "gait.single_support_s=0.3")
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: the plan needs 1.1"), proc.stderr
    demand = json.loads((out / "summary.json").read_text())["plan_friction_demand"]
    assert demand > 1.0 and f"needs {demand:.2f} times" in lines[0]
    assert (out / "plots" / "steps.png").exists()


def test_a_run_never_replaces_a_folder_of_the_users(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    res = cli("run", "stand", "--out", str(folder), "--quiet")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "does not hold a drake-lipm run" in lines[0]
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
