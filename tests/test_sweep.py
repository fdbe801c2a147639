"""drake-lipm sweep: a grid of runs on a Dask LocalCluster, against single runs; resume; failures as rows."""

import csv
import subprocess
import sys

import pytest

from drake_lipm.errors import ConfigError
from sims.sweep import _overrides, grid_points, parse_grid, sweep

SETS = ["gait.steps=1"]
GRID = ["push.force_N=0,1500", "gait.step_length_m=0.15"]


def test_grid_axes_parse_ranges_and_lists_and_reject_bad_ones():
    assert parse_grid("ground.mu=0.2:0.5:0.1") == ("ground.mu", [0.2, 0.3, 0.4, 0.5])
    assert parse_grid("planner.kind=placement,mpc") == ("planner.kind", ["placement", "mpc"])
    assert _overrides(["ground.mu+controller.mu"], (0.3,), ["gait.steps=1"]) == [
        "gait.steps=1",
        "ground.mu=0.3",
        "controller.mu=0.3",
    ]
    keys, points = grid_points(["ground.mu=0.2,0.3", "gait.steps=1:3:1"])
    assert keys == ["ground.mu", "gait.steps"] and len(points) == 6
    for bad in ("ground.mu", "ground.mu=0.5:0.2:0.1", "ground.mu=0.1:0.5:0", "ground.mu=a:b:c"):
        with pytest.raises(ConfigError):
            parse_grid(bad)


def test_a_local_cluster_sweep_matches_single_runs_resumes_and_keeps_a_failed_run_as_a_row(tmp_path):
    from sims.run import run_scenario

    out = tmp_path / "sweep"
    result = sweep("forward", "kajita_humanoid", GRID, out, SETS, jobs=2, quiet=True)
    assert result["ran"] == 2 and result["resumed"] == 0
    with open(out / "sweep.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["push.force_N"] for r in rows] == ["0", "1500"]
    good, bad = rows
    assert good["status"] == "ok" and float(good["max_slip_m"]) < 5e-4
    # 1500 N on the pelvis for 0.2 s (2.7 times the weight): the run does not end ok, and its row says why
    assert bad["status"] != "ok" and bad["reason"]
    # the same figures as one run of the same configuration in this process (the simulation is deterministic)
    single = run_scenario(
        "forward",
        "kajita_humanoid",
        tmp_path / "single",
        SETS + ["push.force_N=0", "gait.step_length_m=0.15"],
        quiet=True,
    )
    assert float(good["max_slip_m"]) == pytest.approx(single.summary["max_slip_m"], rel=1e-6)
    assert int(good["steps_completed"]) == single.summary["steps_completed"]
    assert (out / good["run_dir"] / "timeseries.csv").exists()
    assert (out / "plots" / "sweep.png").stat().st_size > 10_000
    stamp = (out / good["run_dir"] / "summary.json").stat().st_mtime_ns
    again = sweep("forward", "kajita_humanoid", GRID, out, SETS, jobs=1, quiet=True)  # resumes: nothing to run
    assert again["ran"] == 0 and again["resumed"] == 2
    assert (out / good["run_dir"] / "summary.json").stat().st_mtime_ns == stamp
    with open(out / "sweep.csv") as handle:
        assert list(csv.DictReader(handle)) == rows


def test_one_bad_grid_value_stops_the_sweep_before_it_starts(tmp_path):
    out = tmp_path / "bad"
    with pytest.raises(ConfigError, match="ground.mu"):
        sweep("forward", "kajita_humanoid", ["ground.mu=0.5,-0.2"], out, SETS, jobs=1, quiet=True)
    assert not out.exists()
    cli = subprocess.run(
        [sys.executable, "-m", "sims", "sweep", "forward", "--grid", "gait.steps=1,-1", "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 2 and cli.stderr.count("\n") == 1 and "gait.steps" in cli.stderr
    assert not out.exists()
