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
    assert s["max_friction_ratio"] <= 1.0
    assert s["max_slip_m"] < 1e-3
    assert s["closure_error_m"] < 0.01  # the CoM returned over the feet after the push


def test_bench_prints_the_documented_figures_as_json():
    out = subprocess.run(
        [sys.executable, "-m", "sims", "bench", "--json", "--steps", "2"],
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
    for phase in ("ds", "ss"):  # the ticks by phase, replayed and in the loop
        assert figures[f"wbc_tick_us_median_{phase}"] > 0 and figures[f"wbc_tick_in_sim_us_median_{phase}"] > 0
    assert figures["machine"]["nproc"] >= 1 and isinstance(figures["machine"]["cpu_model"], str)
