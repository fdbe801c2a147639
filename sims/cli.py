"""The ``drake-lipm`` command line (see the README and docs/outputs.md)."""

from __future__ import annotations

import argparse
import sys
import warnings

from drake_lipm.errors import DrakeLipmError, DrakeLipmWarning


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="drake-lipm", description="3D-LIPM biped walking in Drake, headless.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="List the scenarios and robots, one line each.")
    run = sub.add_parser("run", help="Run a scenario and write timeseries.csv, steps.csv, summary.json and plots/.")
    run.add_argument("scenario", help="Scenario name (see `drake-lipm list`).")
    run.add_argument(
        "--robot",
        default="kajita_humanoid",
        help="Robot name (see `drake-lipm list`) or the path of a sidecar YAML file (default kajita_humanoid).",
    )
    run.add_argument("--out", default=None, help="Output directory (default runs/SCENARIO_ROBOT).")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="Override one configuration field by its dotted name, e.g. gait.step_length_m=0.15.",
    )
    run.add_argument("--quiet", action="store_true", help="No progress lines on stderr.")
    robot = sub.add_parser("robot", help="Draft or check a robot's sidecar (docs/robots.md).")
    robot_sub = robot.add_subparsers(dest="robot_command", required=True)
    init = robot_sub.add_parser("init", help="Draft a sidecar YAML for a URDF biped.")
    init.add_argument("urdf", help="The robot's URDF file.")
    init.add_argument("--out", required=True, help="The sidecar to write (a new file; its urdf: is relative to it).")
    check = robot_sub.add_parser("check", help="Print a sidecar's robot and fail on an inconsistency.")
    check.add_argument("sidecar", help="The sidecar YAML file (or a robot name from `drake-lipm list`).")
    sync = sub.add_parser("lip-sync", help="The 3D LIP's self-synchronization under the invariant gait (Razavi).")
    sync.add_argument("--x0-m", type=float, default=0.10, help="x0 of the (x0, y0)-invariant gait, m (default 0.1).")
    sync.add_argument("--y0-m", type=float, default=0.15, help="y0, m (default 0.15; y0 > x0 synchronizes).")
    sync.add_argument("--z0-m", type=float, default=0.80, help="Height of the LIP's plane, m (default 0.8).")
    sync.add_argument("--kinetic-energy", type=float, default=0.5, help="K0 = v^2 / 2, J/kg (default 0.5).")
    sync.add_argument(
        "--sync-error", type=float, default=0.2, help="Start with y_dot off its synchronized value by this fraction."
    )
    sync.add_argument("--steps", type=int, default=30, help="Steps to walk (default 30).")
    sync.add_argument("--out", default="runs/lip_sync", help="Output directory (default runs/lip_sync).")
    ret = sub.add_parser("poincare", help="Eigenvalues of the full closed loop's return map at a foot's touchdown.")
    ret.add_argument("scenario", help="Scenario name (see `drake-lipm list`).")
    ret.add_argument("--robot", default="kajita_humanoid", help="Robot name or sidecar path (default kajita_humanoid).")
    ret.add_argument("--out", default=None, help="Output directory (default runs/poincare_SCENARIO_ROBOT).")
    ret.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="Override a configuration key.")
    ret.add_argument("--foot", default="left", help="The section is this foot's touchdown: left (default) or right.")
    ret.add_argument("--perturbation", type=float, default=0.02, help="Central-difference step (default 0.02).")
    ret.add_argument("--tolerance", type=float, default=1e-3, help="Section change that counts as a fixed point.")
    ret.add_argument("--jobs", type=int, default=None, help="Processes for the perturbed runs (default: all cores).")
    ret.add_argument(
        "--rate-hz", type=float, default=4000.0, help="Controller and plant rate of the analysis (default 4000)."
    )
    ret.add_argument("--quiet", action="store_true", help="No progress lines on stderr.")
    sw = sub.add_parser("sweep", help="Run a scenario over a grid of configuration values (locally or on Dask).")
    sw.add_argument("scenario", help="Scenario name (see `drake-lipm list`).")
    sw.add_argument("--robot", default="kajita_humanoid", help="Robot name or sidecar path (default kajita_humanoid).")
    sw.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="KEY=START:STOP:STEP|KEY=v1,v2,...",
        help="One axis of the grid (repeat for a product), e.g. ground.mu=0.2:0.5:0.1.",
    )
    sw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="Override a key in every run.")
    sw.add_argument(
        "--jobs", type=int, default=None, help="Worker processes of the local cluster (default: all cores)."
    )
    sw.add_argument(
        "--scheduler", default=None, help="Address of a Dask scheduler to run on instead (tcp://host:8786)."
    )
    sw.add_argument("--out", required=True, help="The sweep's folder (sweep.csv, plots/, runs/); rerun to resume.")
    sw.add_argument("--quiet", action="store_true", help="No progress on stderr.")
    slip = sub.add_parser("slip-report", help="Write a run's slip.md and plots/slip_top.png (each run does it too).")
    slip.add_argument("run_dir", help="A run's folder (it has timeseries.csv and steps.csv).")
    bench = sub.add_parser("bench", help="Measure the performance figures of docs/outputs.md.")
    bench.add_argument("--json", action="store_true", help="End the output with one JSON object.")
    bench.add_argument("--steps", type=int, default=10, help="Steps of the forward walk to time (default 10).")
    bench.add_argument(
        "--no-scaling", action="store_true", help="Skip the walks of 10, 40 and 160 steps (about 3 minutes)."
    )
    bench.add_argument(
        "--throughput", action="store_true", help="Also time a 20-run sweep with --jobs 1 and --jobs 2 (minutes)."
    )
    return parser


_SHOW_WARNING = warnings.showwarning


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    """Print a drake-lipm warning as one line on stderr (``warning: ...``), with or without ``--quiet``.

    Warnings of other packages keep Python's own format.
    """
    if issubclass(category, DrakeLipmWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        _SHOW_WARNING(message, category, filename, lineno, file, line)


def _robot(args) -> int:
    from drake_lipm.robot.description import load_robot
    from drake_lipm.robot.draft import check_sidecar, write_sidecar

    if args.robot_command == "init":
        data = write_sidecar(args.urdf, args.out)
        print(
            f"wrote {args.out}: {data['robot']}, {data['total_mass_kg']} kg, CoM {data['nominal_com_height_m']} m, "
            f"soles {data['sole']['length_m']} x {data['sole']['width_m']} m, knees {', '.join(data['knee_joints'])}"
        )
        print(f"review its choices, then: drake-lipm robot check {args.out}")
        return 0
    for line in check_sidecar(load_robot(args.sidecar)):
        print(line)
    print("ok")
    return 0


def main(argv=None) -> int:
    """Entry point; returns the exit status (0 ok, 1 fell/failed, 2 bad input)."""
    warnings.showwarning = _one_line_warning
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on a usage error
        return int(exc.code or 0)
    try:
        if args.command == "list":
            from drake_lipm.robot.description import list_robots
            from sims.scenarios import list_scenarios, load_scenario

            for name in list_scenarios():
                print(f"scenario {name}: {load_scenario(name).description}")
            for name in list_robots():
                from drake_lipm.robot.description import load_robot

                print(f"robot {name}: {load_robot(name).raw.get('description', '')}")
            return 0
        if args.command == "run":
            from sims.run import run_scenario

            result = run_scenario(args.scenario, args.robot, args.out, args.set, args.quiet)
            s = result.summary
            line = f"{s['scenario']} {s['robot']}: {s['status']}"
            if s["reason"]:
                line += f" ({s['reason']})"
            print(line)
            print(f"wrote {result.out_dir}/ ({result.files})")
            return result.exit_status
        if args.command == "robot":
            return _robot(args)
        if args.command == "lip-sync":
            from sims.lip_sync import lip_sync

            r = lip_sync(args.x0_m, args.y0_m, args.z0_m, args.kinetic_energy, args.sync_error, args.steps, args.out)
            kind = "self-synchronizing" if r["self_synchronizing"] else "not self-synchronizing"
            line = f"lambda (eq. 9) {r['lambda_eq9']:.6f}, {kind}: {len(r['steps'])} steps"
            if r["steps"] and r["steps"][-1]["t_x_s"] is not None and r["steps"][-1]["t_y_s"] is not None:
                line += f", last |t_x - t_y| = {abs(r['steps'][-1]['t_x_s'] - r['steps'][-1]['t_y_s']):.2e} s"
            print(line + (f" ({r['reason']})" if r["reason"] else ""))
            print(f"wrote {args.out}/ (lip_sync.json, plots/lip_sync.png)")
            return 0 if r["status"] == "ok" else 1
        if args.command == "poincare":
            import os

            from drake_lipm.errors import DrakeLipmFailure
            from sims.poincare import poincare

            jobs = args.jobs if args.jobs is not None else max(1, len(os.sched_getaffinity(0)))
            try:
                r = poincare(
                    args.scenario, args.robot, args.out, args.set, args.foot, args.perturbation, args.tolerance,
                    jobs, args.quiet, args.rate_hz,
                )  # fmt: skip
            except DrakeLipmFailure as err:
                print(f"drake-lipm: {err}", file=sys.stderr)
                return 1
            if r["status"] != "ok":
                print(f"poincare {args.scenario} {r['robot']}: {r['status']} ({r['reason']})")
                return 1
            half = r["halving"]
            print(
                f"poincare {args.scenario} {r['robot']} ({r['planner']}): |dominant eigenvalue| "
                f"{r['dominant_magnitude']:.4f} of {r['dimension']} ({'stable' if r['stable'] else 'unstable'}); "
                f"restricted to (alpha, gamma, theta_y_dot, v) {r['restricted']['dominant_magnitude']:.4f}; "
                f"halving the perturbation moves it {half['change']:.4f}"
            )
            print(f"wrote {r['out_dir']}/ (poincare.json, plots/poincare_sections.png)")
            return 0
        if args.command == "sweep":
            import os

            from sims.sweep import sweep

            jobs = args.jobs if args.jobs is not None else max(1, len(os.sched_getaffinity(0)))
            r = sweep(args.scenario, args.robot, args.grid, args.out, args.set, jobs, args.scheduler, args.quiet)
            statuses = [row["status"] for row in r["rows"]]
            print(
                f"sweep {args.scenario}: {len(statuses)} runs ({r['ran']} run now, {r['resumed']} resumed), "
                f"{statuses.count('ok')} ok, {len(statuses) - statuses.count('ok')} not ok"
            )
            print(f"wrote {r['out_dir']}/ (sweep.csv, plots/sweep.png, runs/)")
            return 0
        if args.command == "slip-report":
            from sims.slip_report import write_slip_report

            r = write_slip_report(args.run_dir)
            print(f"slip-report: {len(r['stances'])} stances; wrote {args.run_dir}/ (slip.md, plots/slip_top.png)")
            return 0
        if args.command == "bench":
            from sims.bench import main as bench_main

            return bench_main(args.json, args.steps, not args.no_scaling, args.throughput)
    except DrakeLipmError as err:
        print(f"drake-lipm: error: {err}", file=sys.stderr)
        return 2
    return 0
