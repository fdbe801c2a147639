"""The run pipeline: scenario + robot + overrides -> simulation -> files in the output directory.

Everything that can be bad input (scenario, robot, configuration, model file, footstep plan) is
checked before the output directory is made, and the files are first written to a temporary
sibling directory that is renamed at the end, so a bad input or a crash leaves no partial output.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_lipm.errors import DrakeLipmFailure, FrictionDemandWarning
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.planar import wrap_angle
from drake_lipm.planners.registry import make_planner
from drake_lipm.robot.description import RobotDescription, load_robot
from sims.diagram import build_simulation, push_force_N
from sims.metrics import FLUSH_TICKS, PHASE_NAMES, TIMESERIES_COLUMNS, MetricsLogger
from sims.outputs import (
    STEPS_COLUMNS,
    check_out_dir,
    output_directory,
    write_csv,
    write_json,
    write_plots,
    write_stepping_plots,
)
from sims.scenarios import load_scenario, resolve_config
from sims.settings import RunConfig, robot_for_run
from sims.slip_report import write_slip_report
from sims.steps import step_rows as make_step_rows
from sims.steps import walking_interval
from sims.timeseries import TimeseriesStore


@dataclasses.dataclass
class RunResult:
    """What a run produced."""

    summary: dict
    out_dir: Path
    exit_status: int
    controller: object = None
    """The run's controller system (for its QP size and counters)."""
    planner: object = None
    """The run's planner system (its final footsteps and events)."""
    files: str = "timeseries.csv, steps.csv, summary.json, slip.md, plots/"
    """What the run wrote in ``out_dir``."""


def _make_controller(robot: RobotDescription, config: RunConfig):
    """A builder callback adding planner and controller, wired state -> planner -> controller -> torque."""

    def make(builder, plant, model):
        planner = builder.AddSystem(make_planner(robot, config))
        builder.Connect(plant.get_state_output_port(model), planner.get_state_input_port())
        if config.controller.kind == "pd":
            from controllers.pd import JointPdController

            c = config.controller
            system = JointPdController(robot, c.joint_kp, c.joint_kd, c.period_s)
        elif config.controller.kind == "ikpd":  # Kajita 2001 section 5: the pattern through IK to joint servos
            from controllers.ikpd import IkPdController

            system = IkPdController(robot, config.controller)
        else:
            from controllers.wbc_system import WholeBodyController

            system = WholeBodyController(robot, config.controller)
        controller = builder.AddSystem(system)
        controller.set_name("controller")
        builder.Connect(plant.get_state_output_port(model), controller.get_state_input_port())
        if controller.HasInputPort("references"):
            builder.Connect(planner.get_references_output_port(), controller.GetInputPort("references"))
        builder.Connect(controller.get_torque_output_port(), plant.get_actuation_input_port(model))
        if controller.HasOutputPort("desired_state"):  # servo set points for the plant's PD actuators
            builder.Connect(controller.GetOutputPort("desired_state"), plant.get_desired_state_input_port(model))
        return controller, planner

    return make


def _make_logger(robot: RobotDescription, config: RunConfig):
    def make(builder, plant, model, controller, planner):
        diag = controller.GetOutputPort("diagnostics").size() if controller.HasOutputPort("diagnostics") else 3
        from drake_lipm.lipm.lateral import energy_reference

        zc = config.gait.com_height_m or robot.nominal_com_height_m
        width = config.gait.step_width_m or robot.nominal_step_width_m
        e_ref = energy_reference(config.gait.lateral_alpha, 0.5 * width, zc)  # Meltran eq. 27, s = width / 2
        logger = builder.AddSystem(
            MetricsLogger(
                plant,
                robot,
                config.ground.mu,
                config.controller.period_s,
                diagnostics_size=diag,
                energy_ref_y=e_ref,
                energy_zc_m=zc,
            )
        )
        logger.set_name("metrics")
        builder.Connect(plant.get_state_output_port(model), logger.get_state_input_port())
        builder.Connect(plant.get_contact_results_output_port(), logger.get_contact_results_input_port())
        builder.Connect(planner.get_references_output_port(), logger.get_references_input_port())
        if controller.HasOutputPort("diagnostics"):
            builder.Connect(controller.GetOutputPort("diagnostics"), logger.get_diagnostics_input_port())
        return logger

    return make


def _friction_mu(config: RunConfig) -> float:
    return min(config.ground.mu, config.controller.mu)


def plan_friction_demand(planner, config: RunConfig):
    """The plan's largest horizontal CoM acceleration over mu g (None for a planner without one).

    The CoM's horizontal acceleration is the total horizontal contact force over the mass, and with
    the weight on the feet friction allows at most mu g: above 1 the plan itself asks for more than
    the ground can give (the feet slip, or the controller must press harder and lift the CoM). The
    placement planner's plan includes the legs' momentum compensation, which is what grows on fast
    gaits. The energy planner plans no CoM trajectory ahead: None.
    """
    if planner.planned_max_com_acc_mps2 is None:
        return None
    return planner.planned_max_com_acc_mps2 / (_friction_mu(config) * GRAVITY_MPS2)


def steps_within_duration(config: RunConfig) -> RunConfig:
    """The configuration with ``gait.steps`` cut to the steps that begin within ``sim.duration_s`` (plus one).

    A plan of every step of a long walk costs time and memory before anything is simulated; a run that is
    to end after ``sim.duration_s`` needs only the steps that start before then. Unchanged without a set
    duration or with a velocity command (whose profile fixes the steps).
    """
    g, duration = config.gait, config.sim.duration_s
    if duration is None or g.steps <= 0 or config.command.enabled:
        return config
    period = g.single_support_s + g.double_support_s
    needed = max(1, math.ceil(max(0.0, duration - config.planner.initial_stand_s) / period)) + 1
    if g.steps <= needed:
        return config
    return dataclasses.replace(config, gait=dataclasses.replace(g, steps=needed))


def _simulate(sim, duration_s: float, config: RunConfig, quiet: bool, label: str, peak_mb: dict | None = None):
    """Advance the diagram to ``duration_s`` (or an early stop): (loop wall time, simulated time, error text).

    ``peak_mb["before_loop"]`` gets the process's peak memory once the context and the planner's run state exist.
    """
    simulator = Simulator(sim.diagram)
    context = simulator.get_mutable_context()
    plant_context = sim.plant.GetMyMutableContextFromRoot(context)
    sim.plant.SetPositions(plant_context, sim.model, sim.q0)
    simulator.Initialize()
    sim.planner.prepare(sim.planner.GetMyContextFromRoot(context))
    if hasattr(sim.controller, "warm_up"):  # the compiled tick loaded now, not in the loop's first tick
        sim.controller.warm_up(sim.controller.GetMyContextFromRoot(context))
    if peak_mb is not None:
        peak_mb["before_loop"] = peak_rss_mb()
    chunk = min(0.05, duration_s)
    next_progress = config.sim.progress_interval_s
    wall_start = time.perf_counter()
    derived_before = sim.logger.derive_s
    t = 0.0

    def wall_s():  # the loop's wall time, without the logger's batches of rows derived between its chunks
        return time.perf_counter() - wall_start - (sim.logger.derive_s - derived_before)

    def failed():
        return sim.controller.failed_reason or sim.planner.failed_reason

    error = ""
    while t < duration_s - 1e-12 and not sim.logger.stop_reason and not failed() and not sim.planner.finished:
        t = min(duration_s, t + chunk)
        try:
            simulator.AdvanceTo(t)
        except (DrakeLipmFailure, RuntimeError, ValueError) as err:  # a solver (plant, MPC, QP) gave up
            first = (str(err).strip().splitlines() or [type(err).__name__])[0].split(". ")[0].rstrip(".")
            error = f"the simulation stopped at t = {context.get_time():.3f} s: {first}"
            break
        sim.logger.flush(FLUSH_TICKS)
        if not quiet and t + 1e-12 >= next_progress:
            wall = wall_s()
            print(
                f"[{label}] t = {t:6.2f} / {duration_s:.2f} s  ({t / max(wall, 1e-9):.2f}x real time)", file=sys.stderr
            )
            next_progress += config.sim.progress_interval_s
    return wall_s(), context.get_time(), error


def peak_rss_mb() -> float | None:
    """The process's peak resident memory so far, MB (None where the platform does not say).

    On Linux the high-water mark of the process's own memory (``VmHWM`` in /proc/self/status): ``getrusage``'s
    ``ru_maxrss`` survives exec, so a process started by a large one (``drake-lipm bench``'s walks in fresh
    processes) would report its parent's size at the fork as its own peak.
    """
    try:
        with open("/proc/self/status") as handle:
            for line in handle:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    try:
        import resource
    except ImportError:  # not on Windows
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024.0  # bytes on macOS, kB on Linux


def loop_us_per_ms(sim, wall_s: float, sim_time_s: float) -> dict:
    """Where a simulated millisecond's wall time went: each Python system's callbacks, and the rest.

    ``plant_and_framework`` is the wall time not spent in the controller, planner or logger callbacks: the
    plant's step and Drake's event dispatch (``drake-lipm bench`` splits it by timing the plant alone).
    """
    if sim_time_s <= 0:
        return {}
    parts = {name: getattr(sim, name).busy.us_per_ms(sim_time_s) for name in ("controller", "planner", "logger")}
    total = wall_s * 1e3 / sim_time_s
    parts["plant_and_framework"] = total - sum(parts.values())
    parts["wall"] = total
    return parts


def summarize(
    scenario: str,
    robot: RobotDescription,
    config: RunConfig,
    series,
    step_rows,
    status: str,
    reason: str,
    wall_s: float,
    sim_time_s: float,
    planned_final_yaw: float = 0.0,
    steps_planned: int = 0,
    steps_completed: int = 0,
    initial_stances: int = 2,
) -> dict:
    """The summary.json object of outputs.md from the timeseries (``series.column(name)``) and step rows."""
    column = series.column
    com_x, com_y = column("com_x_m"), column("com_y_m")
    t = column("t_s")
    start = [float(com_x[0]), float(com_y[0])]
    final = [float(com_x[-1]), float(com_y[-1])]
    yaw_final = float(column("base_yaw_rad")[-1])
    heading_error = float(wrap_angle(yaw_final - planned_final_yaw))
    speed_from, speed_to = 0, len(t) - 1
    interval = walking_interval(step_rows, initial_stances) if step_rows else None
    if interval is not None:
        speed_from, speed_to = int(np.searchsorted(t, interval[0])), int(np.searchsorted(t, interval[1]))
        speed_to = min(speed_to, len(t) - 1)
    span = float(t[speed_to] - t[speed_from]) if len(t) > 1 else 0.0
    travel = math.hypot(com_x[speed_to] - com_x[speed_from], com_y[speed_to] - com_y[speed_from])
    if steps_planned > 0:
        slips = [r["slip_m"] for r in step_rows]
        yaw_slips = [abs(r["slip_yaw_rad"]) for r in step_rows]
    else:  # standing: both feet are in one stance for the whole run
        slips, yaw_slips = [], []
        for p in ("lf_", "rf_"):
            fx, fy = column(p + "x_m"), column(p + "y_m")
            slips.append(float(math.hypot(fx[-1] - fx[0], fy[-1] - fy[0])))
            yaw = column(p + "yaw_rad")
            yaw_slips.append(abs(float(np.angle(np.exp(1j * (yaw[-1] - yaw[0]))))))
    max_ratio = max(float(np.nanmax(column(p + "friction_ratio"), initial=0.0)) for p in ("lf_", "rf_"))
    qp_status = column("qp_status")
    has_qp = np.isfinite(qp_status).any()
    return {
        "scenario": scenario,
        "robot": robot.name,
        "status": status,
        "reason": reason,
        "steps_planned": steps_planned,
        "steps_completed": steps_completed,
        "sim_time_s": sim_time_s,
        "wall_time_s": wall_s,
        "realtime_factor": sim_time_s / wall_s if wall_s > 0 else None,
        "mean_speed_mps": travel / span if span > 0 else 0.0,
        "start_com_xy_m": start,
        "final_com_xy_m": final,
        "closure_error_m": math.hypot(final[0] - start[0], final[1] - start[1]),
        "heading_error_rad": heading_error,
        "max_slip_m": max(slips) if slips else 0.0,
        "total_slip_m": float(sum(slips)),
        "max_slip_yaw_rad": max(yaw_slips) if yaw_slips else 0.0,
        "max_friction_ratio": max_ratio,
        "qp_failures": int(np.sum(qp_status[np.isfinite(qp_status)] != 0)) if has_qp else 0,
        "qp_solve_us_median": float(np.nanmedian(column("qp_solve_us"))) if has_qp else None,
        "tick_us_median": float(np.nanmedian(column("tick_us"))) if has_qp else None,
        "config": dataclasses.asdict(config),
    }


def _warn_friction_demand(sim, config: RunConfig):
    """The plan's friction demand (None without a CoM plan); a FrictionDemandWarning above 1."""
    demand = plan_friction_demand(sim.planner, config)
    if demand is not None and demand > 1.0:
        warnings.warn(
            FrictionDemandWarning(
                f"the plan needs {demand:.2f} times the friction available: its CoM accelerates at up to "
                f"{sim.planner.planned_max_com_acc_mps2:.2f} m/s^2 and mu g is "
                f"{_friction_mu(config) * GRAVITY_MPS2:.2f} m/s^2 (shorter steps or a longer single support help)"
            ),
            stacklevel=3,
        )
    return demand


def _status(sim, steps, sim_time: float, sim_error: str) -> tuple:
    """(status, reason) of a finished run (docs/outputs.md)."""
    logger, planner = sim.logger, sim.planner
    steps_completed = sum(1 for r in steps if r["step"] >= planner.initial_stances)
    diverged = logger.stop_reason if logger.stop_reason.startswith("the simulation diverged") else ""
    failed = sim.controller.failed_reason or planner.failed_reason
    if sim_error or diverged:
        return "failed", sim_error or diverged
    if logger.fall_reason:
        return "fell", logger.fall_reason
    if failed:
        return "failed", failed
    if steps_completed < planner.steps_planned and sim_time + 1e-9 >= planner.duration_s:
        return "failed", f"only {steps_completed} of {planner.steps_planned} steps were taken"
    return "ok", ""


def _write_files(tmp: Path, name: str, series, steps, robot, stepping_plots: bool) -> None:
    """Write steps.csv, the plots and slip.md into ``tmp`` (``series`` has written timeseries.csv)."""
    write_csv(tmp / "steps.csv", STEPS_COLUMNS, [[r[c] for c in STEPS_COLUMNS] for r in steps])
    write_plots(tmp, series, steps, robot)
    write_slip_report(tmp, name, series)  # slip.md and plots/slip_top.png
    if stepping_plots:
        write_stepping_plots(tmp, series)


def run_scenario(
    scenario_name: str,
    robot_name: str = "kajita_humanoid",
    out_dir=None,
    overrides=(),
    quiet: bool = False,
    record_controller_inputs: bool = False,
) -> RunResult:
    """Run one scenario and write its files; raises a :class:`DrakeLipmError` for bad input.

    ``robot_name`` is a robot of ``drake-lipm list`` or the path of a sidecar. With
    ``record_controller_inputs`` the whole-body controller keeps every tick's (state, references, time) in
    ``result.controller.input_log`` (the benchmark replays them).
    """
    scenario = load_scenario(scenario_name)
    if scenario.runner == "plan":  # a paper's gait plan reproduced and played back (sims/plan.py)
        from sims.plan import run_plan

        return run_plan(scenario, robot_name, out_dir, overrides, quiet)
    robot = load_robot(robot_name)  # a name, or a sidecar's path: from here on the sidecar's robot name
    requested = resolve_config(scenario, robot.name, list(overrides))
    config = steps_within_duration(requested)
    robot = robot_for_run(robot, config)
    out_dir = Path(out_dir) if out_dir is not None else Path("runs") / f"{scenario_name}_{robot.name}"
    check_out_dir(out_dir, "summary.json", "run")
    sim = build_simulation(robot, config, _make_controller(robot, config), _make_logger(robot, config))
    duration = config.sim.duration_s or sim.planner.duration_s
    demand = _warn_friction_demand(sim, config)
    if record_controller_inputs and config.controller.kind == "wbc":
        sim.controller.record_inputs()
    planner = sim.planner
    with output_directory(out_dir) as tmp:  # timeseries.csv is written as the loop goes; no partial out_dir
        series = TimeseriesStore(tmp / "timeseries.csv", TIMESERIES_COLUMNS, {"phase": PHASE_NAMES})
        sim.logger.set_sink(series)
        peak_mb = {}
        try:
            label = f"{scenario_name} {robot.name}"
            wall, sim_time, sim_error = _simulate(sim, duration, config, quiet, label, peak_mb)
        finally:
            sim.release()
        sim.logger.flush()
        series.close()
        peak_mb["loop"] = peak_rss_mb()
        steps = make_step_rows(series, planner.footsteps)
        status, reason = _status(sim, steps, sim_time, sim_error)
        completed = sum(1 for r in steps if r["step"] >= planner.initial_stances)
        summary = summarize(
            scenario_name, robot, planner.config, series, steps, status, reason, wall, sim_time,
            planner.planned_final_yaw_rad, planner.steps_planned, completed, planner.initial_stances,
        )  # fmt: skip
        summary["metrics_derive_s"] = sim.logger.derive_s  # between the loop's chunks: not in wall_time_s
        summary["loop_us_per_ms"] = loop_us_per_ms(sim, wall, sim_time)
        summary["peak_rss_mb"] = peak_mb
        if demand is not None:
            summary["planned_max_com_acc_mps2"] = planner.planned_max_com_acc_mps2
            summary["plan_friction_demand"] = demand
        summary["steps_requested"] = requested.gait.steps
        mass = sim.plant.CalcTotalMass(sim.plant.CreateDefaultContext())
        summary["push_force_N"] = push_force_N(config.push, mass)
        summary.update(planner.report())
        summary.update(sim.controller.report())
        _write_files(tmp, out_dir.name, series, steps, robot, config.planner.kind == "energy")
        peak_mb["files"] = peak_rss_mb()
        write_json(tmp / "summary.json", summary)
        series.discard()
    return RunResult(summary, out_dir, 0 if status == "ok" else 1, sim.controller, planner)
