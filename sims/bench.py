"""``drake-lipm bench``: performance figures on this machine (medians), never a timed test.

The full-stack figure is the humanoid walking forward (scenario ``forward``, 1 kHz whole-body QP,
placement planner): ``realtime_factor`` is that run's sim time over the wall time of its simulation
loop. The whole-body tick (``wbc_tick_us_median``: plant queries + QP assembly + solve + torque
output) and its solve (``wbc_qp_solve_us_median``) are measured by replaying every tick of that walk
(its recorded state, references and time) through a fresh controller, one tick after the other:
the controller's own cost. The same ticks measured inside the simulation loop are reported as
``wbc_tick_in_sim_us_median`` and ``wbc_qp_solve_in_sim_us_median``; they are about 1.7 times
larger on this machine, because the plant's step between two ticks evicts the controller's code and
data from the caches (README, performance). The QP size is read in double support. The MPC figures
are null until the MPC exists (issue 4).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def replay_ticks(robot_name: str, config, inputs: list) -> tuple:
    """(tick_us, solve_us) arrays of a fresh controller fed the recorded ``inputs`` one after the other."""
    from controllers.wbc_qp import QpFailure
    from controllers.wbc_system import WholeBodyController
    from drake_lipm.robot import load_robot

    controller = WholeBodyController(load_robot(robot_name), config.controller)
    ticks, solves = [], []
    for x, r, t in inputs:
        start = time.perf_counter()
        try:
            _, solve_us, _ = controller.compute(x, r, t)
        except QpFailure:
            continue
        ticks.append((time.perf_counter() - start) * 1e6)
        solves.append(solve_us)
    return np.array(ticks), np.array(solves)


def measure(steps: int = 10) -> dict:
    """Walk the humanoid ``steps`` steps forward and return the figures of outputs.md."""
    from sims.run import run_scenario
    from sims.scenarios import load_scenario, resolve_config

    overrides = [f"gait.steps={steps}"]
    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario(
            "forward", "kajita_humanoid", Path(tmp) / "bench", overrides, quiet=True, record_controller_inputs=True
        )
    s = result.summary
    config = resolve_config(load_scenario("forward"), "kajita_humanoid", overrides)
    ticks, solves = replay_ticks("kajita_humanoid", config, result.controller.input_log)
    problem = result.controller.last_problem
    return {
        "wbc_qp_solve_us_median": float(np.median(solves)),
        "wbc_tick_us_median": float(np.median(ticks)),
        "wbc_tick_us_p90": float(np.percentile(ticks, 90)),
        "wbc_qp_solve_in_sim_us_median": s["qp_solve_us_median"],
        "wbc_tick_in_sim_us_median": s["tick_us_median"],
        "mpc_solve_us_median": None,
        "mpc_tick_us_median": None,
        "realtime_factor": s["realtime_factor"],
        "realtime_scenario": f"forward (kajita_humanoid, {steps} steps, 1 kHz whole-body QP)",
        "ticks_replayed": int(len(ticks)),
        "status": s["status"],
        "n_var": int(problem.n_var),
        "n_eq": int(problem.a.shape[0]),
        "n_in": int(problem.g.shape[0]),
        "solver": s["config"]["controller"]["solver"],
        "qp_failures": s["qp_failures"],
    }


def main(as_json: bool = False, steps: int = 10) -> int:
    """Print the table (and, with ``as_json``, one JSON object as the last line)."""
    print(f"measuring: the humanoid walking {steps} steps forward under the whole-body QP ...", file=sys.stderr)
    figures = measure(steps)
    for key, value in figures.items():
        print(f"{key:30s} {value if not isinstance(value, float) else f'{value:.1f}'}")
    if as_json:
        print(json.dumps(figures))
    return 0
