"""``drake-lipm bench``: performance figures on this machine (medians), never a timed test.

The full-stack figure is the humanoid walking forward (scenario ``forward``, 1 kHz whole-body QP,
placement planner): ``realtime_factor`` is the median over REALTIME_RUNS runs of sim time over the
wall time of the simulation loop. The whole-body tick (``wbc_tick_us_median``: plant queries + QP
assembly + solve + torque output) and its solve (``wbc_qp_solve_us_median``) are measured by
replaying every tick of that walk (its recorded state, references and time) through a fresh
controller, one tick after the other: the controller's own cost. The same ticks measured inside
the simulation loop are reported as ``wbc_tick_in_sim_us_median`` and
``wbc_qp_solve_in_sim_us_median``; they are about twice as large on this machine, because the
plant's step between two ticks evicts the controller's code and data from the caches (docs/performance.md,
performance). The QP size is read in double support. The MPC figures come from :func:`measure_mpc`.
Memory: ``peak_rss_mb`` (the process's peak resident memory) and ``rss_growth_mb_per_run`` (resident
memory after each timed walk, dropped and collected, minus that after the one before, from the
second walk on): near zero unless finished runs are kept alive (:mod:`drake_lipm.lifetime`). The in-sim
figures are medians over the timed walks of each walk's median.
"""

from __future__ import annotations

import gc
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REALTIME_RUNS = 5
"""The full-stack walk is timed this many times; ``realtime_factor`` is the median. One more walk,
untimed, records the controller's inputs for the replay."""


def machine() -> dict:
    """The machine the figures were measured on: cores this process may use, and the CPU's model name."""
    import os
    import platform

    model = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as info:
            model = next((line.split(":", 1)[1].strip() for line in info if line.startswith("model name")), model)
    except OSError:
        pass
    return {"nproc": len(os.sched_getaffinity(0)), "cpu_model": model, "python": platform.python_version()}


def _phase_medians(values, phases) -> dict:
    """Median of ``values`` in double support (``ds``) and in single support (``ss``)."""
    values, phases = np.asarray(values, dtype=float), np.asarray(phases)
    out = {}
    for name, mask in (("ds", phases == 0), ("ss", phases != 0)):
        out[name] = float(np.median(values[mask])) if mask.any() else None
    return out


def rss_mb() -> float:
    """This process's resident memory now (MB), from /proc (0 where there is none)."""
    try:
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:")) / 1024.0
    except (OSError, StopIteration):
        return 0.0


def replay_ticks(robot_name: str, config, inputs: list, with_torques: bool = False) -> tuple:
    """(tick_us, solve_us, phase) arrays of a fresh controller fed the recorded ``inputs`` one after the other.

    ``phase`` is the references' (0 double support, 1 or 2 single support on the left or right foot). With
    ``with_torques`` a fourth item is the torque the plant stepped with at each recorded tick (the one computed a
    tick earlier: the loop's one-tick delay).
    """
    from controllers.wbc_qp import QpFailure
    from controllers.wbc_system import WholeBodyController
    from drake_lipm.planners import references as refs
    from drake_lipm.robot.description import load_robot

    controller = WholeBodyController(load_robot(robot_name), config.controller)
    ticks, solves, phases = [], [], []
    phase = refs.INDEX.phase
    tau = np.zeros(len(controller.model.actuated_rows))
    sent = []  # the torque the plant steps with at each recorded tick: the one computed a tick earlier
    for x, r, t in inputs:
        sent.append(tau)
        start = time.perf_counter()
        try:
            tau, solve_us, _ = controller.compute(x, r, t)
        except QpFailure:
            continue
        ticks.append((time.perf_counter() - start) * 1e6)
        tau = tau.copy()
        solves.append(solve_us)
        phases.append(int(round(r[phase])))
    if with_torques:
        return np.array(ticks), np.array(solves), np.array(phases), sent
    return np.array(ticks), np.array(solves), np.array(phases)


PLANT_APPROXIMATIONS = ("lagged", "similar", "sap", "tamsi")
"""The discrete contact approximations :func:`measure_plant` times (``sim.contact_approximation``)."""


def measure_plant(robot_name: str, config, inputs, torques, approximations=PLANT_APPROXIMATIONS) -> dict:
    """The plant's own step, µs per simulated ms, for each contact approximation: median over a recorded walk.

    Each recorded tick's plant state and the torque the controller sent for it (computed one tick earlier,
    as in the loop) are set on a plant of ``config``'s with the approximation replaced, alone in its diagram
    with its scene graph, and one simulator step of it (geometry query, contact problem, solve, and the
    simulator's own dispatch of that one system) is timed.
    """
    import dataclasses

    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from drake_lipm.robot.description import load_robot
    from sims.diagram import add_sim_plant

    robot = load_robot(robot_name)
    dt = config.sim.time_step_s
    steps_per_ms = 1e-3 / dt
    out = {}
    for name in approximations:
        run_config = dataclasses.replace(config, sim=dataclasses.replace(config.sim, contact_approximation=name))
        builder = DiagramBuilder()
        plant, _, model = add_sim_plant(builder, robot, run_config)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        plant_context = plant.GetMyMutableContextFromRoot(context)
        actuation = plant.get_actuation_input_port(model)
        value = actuation.FixValue(plant_context, np.zeros(actuation.size()))
        simulator.Initialize()
        times = []
        for k, ((x, _, _), tau) in enumerate(zip(inputs, torques)):
            plant.SetPositionsAndVelocities(plant_context, x)
            value.GetMutableData().set_value(tau)
            start = time.perf_counter()
            simulator.AdvanceTo((k + 1) * dt)  # one step from the recorded state (the clock runs on its own)
            times.append(time.perf_counter() - start)
        out[name] = float(np.median(times)) * 1e6 * steps_per_ms
    return out


def measure_mpc(steps: int = 10) -> dict:
    """The LIPM MPC's update (horizon + assembly + solve) and solve, medians over a closed-loop walk.

    The walk is the humanoid's forward gait on the ideal LIPM
    (:func:`drake_lipm.planners.mpc_walk.simulate_ideal_lipm`),
    footstep adaptation on, 1.6 s horizon (16 x 0.1 s), with a 20 N s push at mid single support so
    that the footholds move.
    """
    from drake_lipm.lipm.footsteps import GaitParameters, closing_footstep, plan_footsteps
    from drake_lipm.lipm.mpc import LipmMpc
    from drake_lipm.lipm.mpc_problem import MpcSettings
    from drake_lipm.planners.mpc_walk import MpcWalk, WalkTiming, simulate_ideal_lipm
    from drake_lipm.robot.description import load_robot, make_model_plant

    robot = load_robot("kajita_humanoid")
    plant, _ = make_model_plant(robot)
    mass_kg = plant.CalcTotalMass(plant.CreateDefaultContext())
    zc = robot.nominal_com_height_m
    gait = GaitParameters(steps, 0.2, robot.nominal_step_width_m, 0.0, 0.4, 0.1, zc)
    footsteps = closing_footstep(plan_footsteps(gait, (0.0, 0.0, 0.0), 1.0).footsteps, gait.step_width_m, 0.5, 0.4)
    settings = MpcSettings(com_height_m=zc, sole_length_m=robot.sole_length_m, sole_width_m=robot.sole_width_m)
    walk = MpcWalk(LipmMpc(settings), footsteps, WalkTiming(0.4, 0.1, 1.0, 1.0), adapt=True)
    for _ in range(2):  # the first pass warms the caches
        walk.timings_us.clear()
        walk.footholds[:] = [[f.x_m, f.y_m] for f in footsteps]
        simulate_ideal_lipm(walk, (0.0, 0.0), push=(np.array([100.0, 0.0]), 2.2, 0.2), mass_kg=mass_kg)
    ticks = np.array([t for t, _, _ in walk.timings_us])
    solves = np.array([s for _, s, _ in walk.timings_us])
    single = [walk.support_at(t).a == walk.support_at(t).b for _, _, t in walk.timings_us]
    by_phase = _phase_medians(ticks, single)
    return {
        "mpc_solve_us_median": float(np.median(solves)),
        "mpc_tick_us_median": float(np.median(ticks)),
        "mpc_tick_us_median_ds": by_phase["ds"],
        "mpc_tick_us_median_ss": by_phase["ss"],
        "mpc_n_var": int(walk.last_qp.n_var) if walk.last_qp is not None else None,
        "mpc_updates": int(len(ticks)),
        "mpc_solver": walk.solver,
    }


def measure_mpc_in_loop(steps: int = 10) -> dict:
    """The MPC planner's update as the simulator pays it (its horizon, assembly, solve and footholds), by phase.

    The humanoid's forward walk with ``planner.kind=mpc``; each update's phase is the pattern's at its time.
    """
    from sims.run import run_scenario

    with tempfile.TemporaryDirectory() as tmp:
        out = run_scenario(
            "forward", "kajita_humanoid", Path(tmp) / "mpc", [f"gait.steps={steps}", "planner.kind=mpc"], quiet=True
        )
    planner = out.planner
    pattern = planner.timed_walk.pattern
    phases = [int(pattern.phase[pattern.index(t)]) for t in planner.last_run_state.solve_times_s]
    by_phase = _phase_medians(planner.solve_us, phases)
    return {
        "mpc_update_in_sim_us_median": float(np.median(planner.solve_us)),
        "mpc_update_in_sim_us_median_ds": by_phase["ds"],
        "mpc_update_in_sim_us_median_ss": by_phase["ss"],
        "mpc_realtime_factor": out.summary["realtime_factor"],
    }


SCALING_STEPS = (10, 40, 160)
"""Walk lengths of :func:`measure_scaling` (the forward walk, each in a fresh process)."""

_SCALING_CHILD = """
import json, sys, tempfile, time
from pathlib import Path
from sims.run import peak_rss_mb, run_scenario
start = time.perf_counter()
with tempfile.TemporaryDirectory() as tmp:
    out = run_scenario("forward", "kajita_humanoid", Path(tmp) / "r", ["gait.steps=%d"], quiet=True)
    s = out.summary
print(json.dumps({"wall_time_s": s["wall_time_s"], "sim_time_s": s["sim_time_s"], "status": s["status"],
                  "process_s": time.perf_counter() - start, "milestones_mb": s["peak_rss_mb"],
                  "peak_rss_mb": peak_rss_mb()}))
"""


def measure_scaling(steps=SCALING_STEPS) -> dict:
    """Walks of ``steps`` steps forward, each in a fresh process: loop wall time, its growth, and peak memory.

    ``scaling_wall_per_step_s`` is the simulation loop's wall time over the steps walked (it includes the stands at
    either end, the same for every length); ``scaling_wall_per_added_step_s`` is the wall time each step adds
    between two consecutive lengths, and ``scaling_linearity`` the largest of those over the smallest, minus one
    (0 for a wall time exactly linear in the steps; a cost per replan growing with the walk shows here).
    ``scaling_peak_rss_growth_mb`` is the longest walk's peak resident memory minus the shortest's (the whole
    run: plan, loop, derived columns, files); ``scaling_peak_rss_before_loop_mb`` the peak once the diagram and
    its plan are built, and ``scaling_loop_peak_rss_growth_mb`` what the loop (with the streamed columns) adds
    to it (summary.json ``peak_rss_mb``).
    """
    import subprocess

    runs = {}
    for n in steps:
        done = subprocess.run(
            [sys.executable, "-c", _SCALING_CHILD % n], capture_output=True, text=True, check=True, cwd=Path.cwd()
        )
        runs[n] = json.loads(done.stdout.strip().splitlines()[-1])
    per_step = {n: r["wall_time_s"] / n for n, r in runs.items()}
    added = [(runs[b]["wall_time_s"] - runs[a]["wall_time_s"]) / (b - a) for a, b in zip(steps[:-1], steps[1:])]
    return {
        "scaling_steps": list(steps),
        "scaling_wall_s": [round(runs[n]["wall_time_s"], 2) for n in steps],
        "scaling_process_s": [round(runs[n]["process_s"], 2) for n in steps],
        "scaling_wall_per_step_s": [round(per_step[n], 4) for n in steps],
        "scaling_wall_per_added_step_s": [round(a, 4) for a in added],
        "scaling_linearity": max(added) / min(added) - 1.0,
        "scaling_peak_rss_mb": [round(runs[n]["peak_rss_mb"], 1) for n in steps],
        "scaling_peak_rss_growth_mb": runs[steps[-1]]["peak_rss_mb"] - runs[steps[0]]["peak_rss_mb"],
        "scaling_peak_rss_before_loop_mb": [round(runs[n]["milestones_mb"]["before_loop"], 1) for n in steps],
        "scaling_loop_peak_rss_growth_mb": [
            round(runs[n]["milestones_mb"]["loop"] - runs[n]["milestones_mb"]["before_loop"], 1) for n in steps
        ],
        "scaling_status": [runs[n]["status"] for n in steps],
    }


THROUGHPUT_RUNS = 20
"""Runs of :func:`measure_throughput`'s sweep."""


def measure_throughput(runs: int = THROUGHPUT_RUNS) -> dict:
    """A ``runs``-run sweep (2-step forward walks over ``ground.mu``) with ``--jobs 1`` and then ``--jobs 2``.

    ``sweep_jobs2_over_jobs1`` is the second's wall time over the first's (0.5 would be perfect on two cores).
    """
    from sims.sweep import sweep

    grid = [f"ground.mu=0.5:{0.5 + 0.01 * (runs - 0.5):.3f}:0.01"]
    walls = {}
    for jobs in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            result = sweep("forward", "kajita_humanoid", grid, Path(tmp) / "s", ["gait.steps=2"], jobs=jobs, quiet=True)
            walls[jobs] = time.perf_counter() - start
            assert result["ran"] == runs, result["ran"]
    return {
        "sweep_runs": runs,
        "sweep_jobs1_s": walls[1],
        "sweep_jobs2_s": walls[2],
        "sweep_jobs2_over_jobs1": walls[2] / walls[1],
    }


def _median_parts(parts: list) -> dict:
    """Median of each key over the timed walks' ``loop_us_per_ms``."""
    return {key: float(np.median([p[key] for p in parts])) for key in parts[0]}


def measure(steps: int = 10) -> dict:
    """Walk the humanoid ``steps`` steps forward and return the figures of outputs.md."""
    from sims.run import peak_rss_mb, run_scenario
    from sims.scenarios import load_scenario, resolve_config

    overrides = [f"gait.steps={steps}"]
    factors, rss, in_sim_solve, in_sim_tick, in_sim_phase, loop_parts = [], [], [], [], [], []
    equality_share = []
    # the timed walks record nothing: a walk run after one whose recorded inputs (7000 states and
    # references) are kept alive ran about 9 % slower here (a more scattered heap), so the walk
    # that records the controller's inputs for the replay comes last and is not timed
    for run in range(REALTIME_RUNS + 1):
        record = run == REALTIME_RUNS
        with tempfile.TemporaryDirectory() as tmp:
            out = run_scenario(
                "forward",
                "kajita_humanoid",
                Path(tmp) / "bench",
                overrides,
                quiet=True,
                record_controller_inputs=record,
            )
            if not record:  # the in-loop ticks by phase, from the walk's own timeseries
                import csv

                with open(Path(tmp) / "bench" / "timeseries.csv") as handle:
                    rows = [(r["tick_us"], r["phase"]) for r in csv.DictReader(handle) if r["tick_us"]]
                ticks_run = [float(v) for v, _ in rows]
                in_sim_phase.append(_phase_medians(ticks_run, [0 if p == "ds" else 1 for _, p in rows]))
                equality_share.append(out.summary["qp_equality_solves"] / max(1, len(rows)))
        if record:  # keep only what the replay needs
            s, inputs, problem = out.summary, out.controller.input_log, out.controller.last_problem
        else:
            factors.append(out.summary["realtime_factor"])
            loop_parts.append(out.summary["loop_us_per_ms"])
            in_sim_solve.append(out.summary["qp_solve_us_median"])
            in_sim_tick.append(out.summary["tick_us_median"])
        del out
        gc.collect()
        rss.append(rss_mb())
    config = resolve_config(load_scenario("forward"), "kajita_humanoid", overrides)
    ticks, solves, phases, torques = replay_ticks("kajita_humanoid", config, inputs, with_torques=True)
    by_phase = _phase_medians(ticks, phases)
    plant = measure_plant("kajita_humanoid", config, inputs, torques)
    mpc = {**measure_mpc(steps), **measure_mpc_in_loop(steps)}
    loop = _median_parts(loop_parts)
    wall = loop.pop("wall")
    loop.pop("plant_and_framework")
    loop = {"plant": plant[config.sim.contact_approximation], **loop}
    loop["other"] = wall - sum(loop.values())
    return {
        "mpc_solve_us_median": mpc.pop("mpc_solve_us_median"),
        "mpc_tick_us_median": mpc.pop("mpc_tick_us_median"),
        "wbc_qp_solve_us_median": float(np.median(solves)),
        "wbc_tick_us_median": float(np.median(ticks)),
        "wbc_tick_us_p90": float(np.percentile(ticks, 90)),
        "wbc_qp_solve_in_sim_us_median": float(np.median(in_sim_solve)),
        "wbc_tick_in_sim_us_median": float(np.median(in_sim_tick)),
        "wbc_tick_us_median_ds": by_phase["ds"],
        "wbc_tick_us_median_ss": by_phase["ss"],
        "wbc_tick_in_sim_us_median_ds": float(np.median([p["ds"] for p in in_sim_phase])),
        "wbc_tick_in_sim_us_median_ss": float(np.median([p["ss"] for p in in_sim_phase])),
        "wbc_equality_solve_share": float(np.median(equality_share)),
        "machine": machine(),
        "loop_us_per_ms": loop,
        "loop_wall_us_per_ms": wall,
        "wall_over_plant": wall / loop["plant"],
        "plant_us_per_ms": plant,
        "contact_approximation": config.sim.contact_approximation,
        "realtime_factor": float(np.median(factors)),
        "realtime_factor_runs": [round(f, 3) for f in factors],
        "realtime_scenario": f"forward (kajita_humanoid, {steps} steps, 1 kHz whole-body QP)",
        "ticks_replayed": int(len(ticks)),
        "rss_growth_mb_per_run": (
            (rss[REALTIME_RUNS - 1] - rss[1]) / (REALTIME_RUNS - 2) if REALTIME_RUNS > 2 else None
        ),
        "peak_rss_mb": peak_rss_mb(),
        "status": s["status"],
        "n_var": int(problem.n_var),
        "n_eq": int(problem.a.shape[0]),
        "n_in": int(problem.g.shape[0]),
        "solver": s["config"]["controller"]["solver"],
        "qp_failures": s["qp_failures"],
        **mpc,
    }


def main(as_json: bool = False, steps: int = 10, scaling: bool = True, throughput: bool = False) -> int:
    """Print the table (and, with ``as_json``, one JSON object as the last line)."""
    print(f"measuring: the humanoid walking {steps} steps forward under the whole-body QP ...", file=sys.stderr)
    figures = measure(steps)
    if scaling:
        lengths = ", ".join(map(str, SCALING_STEPS))
        print(f"measuring: walks of {lengths} steps, each in a new process ...", file=sys.stderr)
        figures.update(measure_scaling())
    if throughput:
        print(f"measuring: a {THROUGHPUT_RUNS}-run sweep with --jobs 1, then --jobs 2 ...", file=sys.stderr)
        figures.update(measure_throughput())
    for key, value in figures.items():
        if isinstance(value, float):  # two decimals below 10 (a realtime factor of 1.46 must not read 1.5)
            value = f"{value:.2f}" if abs(value) < 10 else f"{value:.1f}"
        elif isinstance(value, dict):
            value = ", ".join(f"{k} {v:.1f}" if isinstance(v, float) else f"{k} {v}" for k, v in value.items())
        print(f"{key:30s} {value}")
    if as_json:
        print(json.dumps(figures))
    return 0
