"""Diagram-level test: the humanoid stands under the whole-body QP controller."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_humanoid_stands_under_the_whole_body_qp_with_every_qp_solved(tmp_path):
    from sims.run import run_scenario

    result = run_scenario(
        "stand",
        "kajita_humanoid",
        tmp_path / "wbc",
        ["controller.kind=wbc", "sim.duration_s=1.0", "push.force_N=30", "push.start_s=0.3", "push.duration_s=0.1"],
        quiet=True,
    )
    s = result.summary
    assert s["status"] == "ok" and result.exit_status == 0
    assert s["qp_failures"] == 0 and s["qp_solve_us_median"] > 0
    assert s["qp_equality_solves"] == 1000  # 1 s at 1 kHz standing: no friction, force or torque row is active
    assert s["max_friction_ratio"] <= 1.0
    assert s["max_slip_m"] < 1e-3
    assert s["closure_error_m"] < 0.01  # the CoM returned over the feet after the push


def test_bench_prints_the_documented_figures_as_json():
    out = subprocess.run(
        [sys.executable, "-m", "sims", "bench", "--json", "--steps", "2", "--no-scaling"],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout.strip().splitlines()[-1])
    for key in (
        "wbc_qp_solve_us_median",
        "wbc_tick_us_median",
        "mpc_solve_us_median",
        "mpc_tick_us_median",
        "realtime_factor",
        "n_var",
        "n_eq",
        "n_in",
        "solver",
    ):
        assert key in figures
    # double support: v_dot (18) + 8 corner forces (24); 6 base dynamics rows + 2 x 6 sole rows
    # inequalities: 5 per corner (pyramid, f_min), 2 x 12 torque limits, 2 load caps
    assert figures["n_var"] == 42 and figures["n_eq"] == 18 and figures["n_in"] == 5 * 8 + 24 + 2 + 24
    assert figures["qp_failures"] == 0 and figures["status"] == "ok"
    assert figures["wbc_tick_us_median"] > figures["wbc_qp_solve_us_median"] > 0
    for phase in ("ds", "ss"):  # the ticks by phase, replayed and in the loop; the MPC's updates too
        assert figures[f"wbc_tick_us_median_{phase}"] > 0 and figures[f"wbc_tick_in_sim_us_median_{phase}"] > 0
        assert figures[f"mpc_tick_us_median_{phase}"] > 0 and figures[f"mpc_update_in_sim_us_median_{phase}"] > 0
    assert figures["mpc_update_in_sim_us_median"] > figures["mpc_solve_us_median"] > 0
    assert figures["mpc_realtime_factor"] > 0
    assert figures["machine"]["nproc"] >= 1 and isinstance(figures["machine"]["cpu_model"], str)
    assert 0.0 < figures["wbc_equality_solve_share"] < 1.0  # the KKT step answers some ticks, daqp the others
    # the loop's breakdown adds up to its wall time; the plant is timed under every approximation
    loop = figures["loop_us_per_ms"]
    assert set(loop) == {"plant", "controller", "planner", "logger", "other"}
    assert abs(sum(loop.values()) - figures["loop_wall_us_per_ms"]) < 1e-6 * figures["loop_wall_us_per_ms"]
    assert all(loop[k] > 0 for k in ("plant", "controller", "planner", "logger"))
    assert set(figures["plant_us_per_ms"]) == {"lagged", "similar", "sap", "tamsi"}
    assert loop["plant"] == figures["plant_us_per_ms"][figures["contact_approximation"]]
    assert "scaling_linearity" not in figures  # --no-scaling


def test_bench_scaling_runs_each_walk_in_a_fresh_process_and_reports_its_growth():
    from sims.bench import measure_scaling

    figures = measure_scaling(steps=(1, 2))
    assert figures["scaling_status"] == ["ok", "ok"]
    walls, rss = figures["scaling_wall_s"], figures["scaling_peak_rss_mb"]
    assert min(walls) > 0 and min(rss) > 50  # (no order of the wall times: one step apart, noise can swap them)
    assert abs(figures["scaling_peak_rss_growth_mb"] - (rss[1] - rss[0])) < 0.11
    added = figures["scaling_wall_per_added_step_s"]
    assert len(added) == 1 and abs(added[0] - (walls[1] - walls[0])) < 0.02  # one step added: its wall time
    assert figures["scaling_linearity"] == 0.0  # one interval: nothing to compare
    before, loop = figures["scaling_peak_rss_before_loop_mb"], figures["scaling_loop_peak_rss_growth_mb"]
    assert all(50 < b <= r for b, r in zip(before, rss))  # the built diagram's peak, at most the whole run's
    assert all(0.0 <= g < 50.0 for g in loop)  # the loop streams its rows: it adds little to the build's peak


def test_a_fresh_process_reports_its_own_peak_memory_not_its_parents():
    """bench's walks run in fresh processes started by a large one: getrusage's ru_maxrss survives exec, VmHWM not."""
    import numpy as np

    ballast = np.ones(30_000_000)  # 240 MB in this process
    child = "import sys; sys.path.insert(0, %r); from sims.run import peak_rss_mb; print(peak_rss_mb())" % str(REPO)
    out = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.strip()) < 200.0 < ballast.nbytes / 2**20
