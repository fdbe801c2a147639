"""``drake-lipm bench``: performance figures on this machine (medians), never a timed test.

The full-stack figure is the humanoid walking forward (scenario ``forward``, 1 kHz whole-body QP,
placement planner); the QP size is read from the run's own controller at the end of the run, when
the robot stands in double support. The MPC figures are null until the MPC exists (issue 4).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path


def measure(steps: int = 10) -> dict:
    """Walk the humanoid ``steps`` steps forward and return the figures of outputs.md."""
    from sims.run import run_scenario

    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario("forward", "kajita_humanoid", Path(tmp) / "bench", [f"gait.steps={steps}"], quiet=True)
    s = result.summary
    problem = result.controller.last_problem
    return {
        "wbc_qp_solve_us_median": s["qp_solve_us_median"],
        "wbc_tick_us_median": s["tick_us_median"],
        "mpc_solve_us_median": None,
        "mpc_tick_us_median": None,
        "realtime_factor": s["realtime_factor"],
        "realtime_scenario": f"forward (kajita_humanoid, {steps} steps, 1 kHz whole-body QP)",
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
        print(f"{key:26s} {value if not isinstance(value, float) else f'{value:.1f}'}")
    if as_json:
        print(json.dumps(figures))
    return 0
