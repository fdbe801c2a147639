"""``drake-lipm bench``: performance figures on this machine (medians), never a timed test.

Until the walking diagram lands, the full-stack figure is the humanoid standing under the whole-body
QP at 1 kHz (scenario ``stand``, ``controller.kind=wbc``); the MPC figures are null until the MPC exists.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path


def measure(duration_s: float = 2.0) -> dict:
    """Run the humanoid's WBC standing for ``duration_s`` and return the figures of outputs.md."""
    from sims.run import run_scenario

    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario(
            "stand",
            "kajita_humanoid",
            Path(tmp) / "bench",
            [f"sim.duration_s={duration_s}", "controller.kind=wbc"],
            quiet=True,
        )
    s = result.summary
    from controllers.wbc_system import WholeBodyController
    from drake_lipm.config import ControllerConfig
    from drake_lipm.robot import load_robot

    controller = WholeBodyController(load_robot("kajita_humanoid"), ControllerConfig())
    import numpy as np

    m = controller.model
    controller.compute(np.concatenate([m.q_nominal, np.zeros(m.nv)]))
    problem = controller.last_problem
    return {
        "wbc_qp_solve_us_median": s["qp_solve_us_median"],
        "wbc_tick_us_median": s["tick_us_median"],
        "mpc_solve_us_median": None,
        "mpc_tick_us_median": None,
        "realtime_factor": s["realtime_factor"],
        "realtime_scenario": "stand (kajita_humanoid, controller.kind=wbc, 1 kHz)",
        "n_var": int(problem.n_var),
        "n_eq": int(problem.a.shape[0]),
        "n_in": int(problem.g.shape[0]),
        "solver": s["config"]["controller"]["solver"],
        "qp_failures": s["qp_failures"],
    }


def main(as_json: bool = False) -> int:
    """Print the table (and, with ``as_json``, one JSON object as the last line)."""
    print("measuring: 2 s of the humanoid standing under the whole-body QP ...", file=sys.stderr)
    figures = measure()
    for key, value in figures.items():
        print(f"{key:26s} {value if not isinstance(value, float) else f'{value:.1f}'}")
    if as_json:
        print(json.dumps(figures))
    return 0
