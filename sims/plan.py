"""Scenario ``plan`` (``drake-lipm run plan --robot duong_biped``): Duong & Tran's gait cycle, reproduced and played.

1. The plan (:mod:`drake_lipm.lipm.duong`), printed and derived, sampled every ``SAMPLE_S`` over one cycle (the
   single phase, then the double phase), with its own continuity at D and E.
2. The joint angles: the paper's five equations as printed (eqs. 22-26, its Simulink solve) by Newton, plus
   theta_3 = 0 and theta_r = theta_l; the model's forward kinematics at those angles (the tips and the hip, and
   the model's own CoM). Then pydrake ``InverseKinematics`` on the Drake model with the five constraints on
   the model's own CoM: infeasible in y_G (the Table's leg masses hang the CoM below the hip, docs/papers.md),
   so it is solved again with the CoM's height left free, and the height it reaches is reported.
3. The open-loop playback ("damping control", the paper's proposed next step): the printed solve's joint
   angles, two cycles (the second mirrored), tracked by joint PD (``controller.joint_kp``, ``joint_kd``, the
   torques clipped to the model's limits) in the contact simulation, from the plan's first state. It stops
   when the robot falls (the CoM below ``FALL_SHARE`` of its start height or the body tilted beyond
   ``FALL_TILT_RAD``) and says when and which way.

Outputs in ``--out``: ``plan.csv`` (one row per sample), ``playback.csv`` (the simulation every 10 ms),
``summary.json`` and ``plots/plan.png`` (the paper's Figs. 10-13: x_G and z_G in the single phase, the swing
tip, the hip and the CoM in the double phase) and ``plots/playback.png``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from drake_lipm.errors import ConfigError
from drake_lipm.lipm import duong
from drake_lipm.robot.description import RobotDescription, load_robot, make_model_plant, nominal_positions
from sims.outputs import check_out_dir, write_csv, write_directory, write_json

SAMPLE_S = 0.01
FALL_SHARE = 0.7
FALL_TILT_RAD = 0.6
LOG_S = 0.01
PLAN_COLUMNS = (
    "t_s", "phase", "x_G_m", "y_G_m", "z_G_m", "x_e_m", "y_e_m",
    "theta1_rad", "theta2_rad", "theta4_rad", "theta5_rad", "theta_r_rad", "printed_residual_m",
    "model_hip_x_m", "model_hip_y_m", "model_hip_z_m", "model_com_x_m", "model_com_y_m", "model_com_z_m",
    "ik_com_z_m", "ik_residual_m",
)  # fmt: skip
PLAYBACK_COLUMNS = (
    "t_s",
    "com_x_m",
    "com_y_m",
    "com_z_m",
    "plan_com_x_m",
    "plan_com_y_m",
    "body_roll_rad",
    "body_pitch_rad",
    "right_tip_z_m",
    "left_tip_z_m",
)
SIDES = ("right", "left")
JOINTS = ("r_hip_roll", "r_hip_pitch", "r_knee", "l_hip_roll", "l_hip_pitch", "l_knee")


def _require_duong(robot: RobotDescription) -> None:
    if robot.raw.get("robot") != "duong_biped" and robot.name != "duong_biped":
        raise ConfigError(
            f"scenario plan reproduces Duong & Tran's gait plan, which is for duong_biped, not {robot.name}"
        )


def cycle_samples(plan: duong.GaitPlan) -> list:
    """(phase, t, targets (x_G, y_G, z_G, x_e, y_e) in the paper's frame) every SAMPLE_S over one cycle."""
    out = []
    for t in np.arange(0.0, plan.single_s + 1e-9, SAMPLE_S):
        x, z, _, _ = plan.com_single(t)
        xe, ye, _, _ = plan.tip_single(t)
        out.append(("single", float(t), (float(x), plan.y_g_m, float(z), float(xe), float(ye))))
    for t in np.arange(SAMPLE_S, plan.double_s + 1e-9, SAMPLE_S):
        x, z, _, _ = plan.com_double(t)
        out.append(("double", float(t), (float(x), plan.y_g_m, float(z), plan.step_m, 0.0)))
    return out


def solve_cycle(samples: list) -> list:
    """The printed equations' angles at every sample (Newton from the last sample's solution)."""
    guess = np.array([0.3, -0.3, math.pi - 0.3, math.pi + 0.3, 0.1])  # both knees forward of their legs' lines
    out = []
    for phase, t, targets in samples:
        angles, residual = duong.solve_printed(targets, guess)
        guess = angles
        out.append((phase, t, targets, angles, residual))
    return out


def _configuration(plant, model, robot, joints: dict, stance: str = "right") -> np.ndarray:
    """Generalized positions with these joint angles, the body upright, the stance tip on the ground at the origin."""
    from pydrake.math import RigidTransform

    context = plant.CreateDefaultContext()
    q = nominal_positions(plant, model, robot)
    for name, value in joints.items():
        q[plant.GetJointByName(name, model).position_start()] = value
    plant.SetPositions(context, q)
    base = plant.GetBodyByName(robot.base_body, model)
    tip = plant.GetFrameByName(robot.feet[stance].sole_frame, model).CalcPoseInWorld(context).translation()
    pose = base.EvalPoseInWorld(context)
    shift = np.array([0.0, 0.0, robot.foot_radius_m]) - tip
    plant.SetFreeBodyPose(context, base, RigidTransform(pose.rotation(), pose.translation() + shift))
    return plant.GetPositions(context, model).copy()


def _mirror(joints: dict) -> dict:
    """The same posture on the other stance leg: left and right swapped, the declination's sign flipped."""
    out = {}
    for name, value in joints.items():
        other = ("l" if name[0] == "r" else "r") + name[1:]
        out[other] = -value if name.endswith("hip_roll") else value
    return out


def model_kinematics(robot: RobotDescription, solved: list) -> list:
    """Per sample: (hip, model CoM) in the product frame at the printed solve's angles, stance tip at the origin."""
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName(robot.base_body, model)
    out = []
    for _, _, _, angles, _ in solved:
        plant.SetPositions(context, _configuration(plant, model, robot, duong.joint_positions(angles)))
        out.append((base.EvalPoseInWorld(context).translation().copy(), plant.CalcCenterOfMassPositionInWorld(context)))
    return out


def true_com_ik(robot: RobotDescription, targets, q_guess: np.ndarray, free_height: bool) -> tuple:
    """Pydrake's InverseKinematics with the paper's constraints on the model's own CoM (product frame).

    Constraints: the stance (right) tip at the origin, the swing tip at (x_e, y_e) (the paper's x and height),
    the model's CoM at (x_G, -z_G, y_G) (its height left free when ``free_height``), the body upright
    (theta_3 = 0), both hip rolls equal (theta_r = theta_l). Returns (success, q, CoM).
    """
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import ComInPolyhedronConstraint, InverseKinematics
    from pydrake.solvers import Solve

    plant, model = make_model_plant(robot)
    ik = InverseKinematics(plant, with_joint_limits=True)
    context = ik.context()
    world = plant.world_frame()
    x_g, y_g, z_g, x_e, y_e = targets
    r = robot.foot_radius_m
    right = plant.GetFrameByName(robot.feet["right"].sole_frame, model)
    left = plant.GetFrameByName(robot.feet["left"].sole_frame, model)
    ik.AddPositionConstraint(right, np.zeros(3), world, [0.0, 0.0, r], [0.0, 0.0, r])
    ik.AddPositionConstraint(left, np.zeros(3), world, [x_e, -1.0, y_e + r], [x_e, 1.0, y_e + r])
    rows = 2 if free_height else 3
    target = np.array([x_g, -z_g, y_g])[:rows]
    com = ComInPolyhedronConstraint(plant, [model], world, np.eye(3)[:rows], target, target, context)
    prog, q = ik.get_mutable_prog(), ik.q()
    prog.AddConstraint(com, q)
    base = plant.GetBodyByName(robot.base_body, model)
    ik.AddOrientationConstraint(world, RotationMatrix(), base.body_frame(), RotationMatrix(), 0.0)
    rolls = [plant.GetJointByName(n, model).position_start() for n in ("l_hip_roll", "r_hip_roll")]
    prog.AddLinearEqualityConstraint(np.array([[1.0, -1.0]]), [0.0], [q[rolls[0]], q[rolls[1]]])
    prog.AddQuadraticErrorCost(np.eye(len(q)), q_guess, q)
    prog.SetInitialGuess(q, q_guess)
    result = Solve(prog)
    q_out = result.GetSolution(q)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositions(plant_context, q_out)
    return result.is_success(), q_out, plant.CalcCenterOfMassPositionInWorld(plant_context)


def _two_cycles(solved: list, plan: duong.GaitPlan) -> tuple:
    """(times, joint angles (n, 6) in JOINTS order, plan CoM x, plan CoM y) over the playback's two cycles.

    The second cycle is on the left leg (mirrored): its tip plan.step_m ahead and l6 to the left. The CoM is in the
    product frame.
    """
    times, rows, xs, ys = [], [], [], []
    cycle = plan.single_s + plan.double_s
    for k in range(2):
        for phase, t, targets, angles, _ in solved:
            joints = duong.joint_positions(angles)
            x_g, _, z_g = targets[:3]
            if k == 1:
                joints = _mirror(joints)
            times.append(k * cycle + (t if phase == "single" else plan.single_s + t))
            rows.append([joints[n] for n in JOINTS])
            xs.append(x_g if k == 0 else plan.step_m + x_g)
            ys.append(-z_g if k == 0 else duong.TABLE1["l6"] + z_g)
    return np.array(times), np.array(rows), np.array(xs), np.array(ys)


def playback(robot: RobotDescription, config, solved: list, plan: duong.GaitPlan) -> dict:
    """The open-loop joint-PD playback of the printed solve in the contact simulation (module text)."""
    from pydrake.math import RollPitchYaw
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

    from sims.diagram import add_sim_plant

    builder = DiagramBuilder()
    plant, _, model = add_sim_plant(builder, robot, config)
    times, track, plan_x, plan_y = _two_cycles(solved, plan)
    rates = np.gradient(track, times, axis=0)
    q_index = [plant.GetJointByName(n, model).position_start() for n in JOINTS]
    v_index = [plant.num_positions() + plant.GetJointByName(n, model).velocity_start() for n in JOINTS]
    actuators = {}
    for i in plant.GetJointActuatorIndices(model):
        actuators[plant.get_joint_actuator(i).joint().name()] = plant.get_joint_actuator(i)
    order = [int(actuators[n].input_start()) for n in JOINTS]  # each joint's entry in the actuation vector
    limits = np.array([actuators[n].effort_limit() for n in JOINTS])
    kp, kd = config.controller.joint_kp, config.controller.joint_kd
    n_act = plant.num_actuators()

    class Playback(LeafSystem):
        def __init__(self):
            super().__init__()
            self.state = self.DeclareVectorInputPort("state", plant.num_positions() + plant.num_velocities())
            self.DeclareVectorOutputPort("torque", n_act, self._torque)

        def _torque(self, context, output: BasicVector):
            x = self.state.Eval(context)
            t = context.get_time()
            ref = np.array([np.interp(t, times, track[:, j]) for j in range(6)])
            rate = np.array([np.interp(t, times, rates[:, j]) for j in range(6)])
            tau = kp * (ref - x[q_index]) + kd * (rate - x[v_index])
            out = np.zeros(n_act)
            out[order] = np.clip(tau, -limits, limits)
            output.SetFromVector(out)

    controller = builder.AddSystem(Playback())
    builder.Connect(plant.get_state_output_port(model), controller.state)
    builder.Connect(controller.get_output_port(0), plant.get_actuation_input_port(model))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    # the plan's first state: its posture, and the velocities of its first sample interval (the stance tip still)
    q0 = _configuration(plant, model, robot, dict(zip(JOINTS, track[0])))
    q1 = _configuration(plant, model, robot, dict(zip(JOINTS, track[1])))
    v0 = np.zeros(plant.num_velocities())
    v0[3:6] = (q1[4:7] - q0[4:7]) / (times[1] - times[0])  # the body's translation; it does not turn
    q0[6] -= config.sim.penetration_allowance_m  # the point contact's sink under the weight
    plant.SetPositions(plant_context, model, q0)
    for j, name in enumerate(JOINTS):
        v0[plant.GetJointByName(name, model).velocity_start()] = rates[0, j]
    plant.SetVelocities(plant_context, model, v0)
    simulator.Initialize()
    base = plant.GetBodyByName(robot.base_body, model)
    tips = {s: plant.GetFrameByName(f.sole_frame, model) for s, f in robot.feet.items()}
    rows, fell, start_height = [], "", None
    t_end = times[-1]
    t = 0.0
    while t < t_end - 1e-9:
        com = plant.CalcCenterOfMassPositionInWorld(plant_context)
        rpy = RollPitchYaw(base.EvalPoseInWorld(plant_context).rotation()).vector()
        start_height = com[2] if start_height is None else start_height
        px, py = float(np.interp(t, times, plan_x)), float(np.interp(t, times, plan_y))
        heights = [
            tips[s].CalcPoseInWorld(plant_context).translation()[2] - robot.foot_radius_m for s in ("right", "left")
        ]
        rows.append([t, *com, px, py, rpy[0], rpy[1], *heights])
        if com[2] < FALL_SHARE * start_height or max(abs(rpy[0]), abs(rpy[1])) > FALL_TILT_RAD:
            way = "forward" if rpy[1] > 0.3 else "backward" if rpy[1] < -0.3 else "sideways"
            error = math.hypot(com[0] - px, com[1] - py)
            fell = f"fell {way} at t = {t:.2f} s (CoM {1000 * error:.0f} mm off the plan's)"
            break
        t += LOG_S
        simulator.AdvanceTo(t)
    return {"rows": rows, "fell": fell, "duration_s": t_end, "kp": kp, "kd": kd}


def _divergence(rows: list, mu: float) -> dict:
    """How the playback's CoM left the plan's: the error's growth rate fitted over its last decade, against mu."""
    t = np.array([r[0] for r in rows])
    err = np.array([math.hypot(r[1] - r[4], r[2] - r[5]) for r in rows])
    if len(t) < 5:
        return {}
    top = err.max()
    window = (err > top / 10.0) & (err < top) & (t > t[np.argmax(err > top / 10.0)] - 1e-9)
    rate = float(np.polyfit(t[window], np.log(err[window]), 1)[0]) if window.sum() >= 3 else float("nan")
    return {"com_error_start_m": float(err[0]), "com_error_max_m": float(top), "com_error_growth_per_s": rate,
            "lipm_mu_per_s": mu}  # fmt: skip


def run_plan(scenario, robot_name: str, out_dir, overrides, quiet: bool):
    """Reproduce, check and play the plan (module text); returns a :class:`sims.run.RunResult`."""
    from sims.run import RunResult
    from sims.scenarios import resolve_config
    from sims.settings import robot_for_run

    robot = load_robot(robot_name)
    _require_duong(robot)
    config = resolve_config(scenario, robot.name, list(overrides))
    robot = robot_for_run(robot, config)
    out_dir = Path(out_dir) if out_dir is not None else Path("runs") / f"plan_{robot.name}"
    check_out_dir(out_dir, "summary.json", "run")
    start = time.perf_counter()
    printed, derived = duong.printed_plan(), duong.derived_plan()
    solved = solve_cycle(cycle_samples(printed))
    kinematics = model_kinematics(robot, solved)
    plant, model = make_model_plant(robot)
    ik_rows, full_feasible = {}, 0
    for i, (phase, t, targets, angles, _) in enumerate(solved):
        if i % 10:  # every 0.1 s: each solve is a nonlinear program
            continue
        guess = _configuration(plant, model, robot, duong.joint_positions(angles))
        ok_full, _, _ = true_com_ik(robot, targets, guess, free_height=False)
        full_feasible += int(ok_full)
        ok, _, com = true_com_ik(robot, targets, guess, free_height=True)
        residual = math.hypot(com[0] - targets[0], com[1] + targets[2]) if ok else float("nan")
        ik_rows[i] = (float(com[2]) if ok else float("nan"), residual)
    if not quiet:
        print(f"[plan {robot.name}] cycle solved ({len(solved)} samples); playing it back", flush=True)
    played = playback(robot, config, solved, printed)
    rows = []
    for i, ((phase, t, targets, angles, residual), (hip, com)) in enumerate(zip(solved, kinematics)):
        ik_z, ik_res = ik_rows.get(i, (None, None))
        rows.append([t, phase, *targets, *angles, residual, *hip, *com, ik_z, ik_res])
    ik_heights = [v[0] for v in ik_rows.values() if v[0] == v[0]]
    summary = {
        "scenario": scenario.name,
        "robot": robot.name,
        "status": "ok",
        "reason": "",
        "plan": {"C": list(printed.c), "line": list(printed.line), "T_D_s": printed.double_s, "mu": printed.mu},
        "derived_plan": {"C": list(derived.c), "line": list(derived.line)},
        "consistency_printed": duong.consistency(printed),
        "consistency_derived": duong.consistency(derived),
        "printed_residual_max_m": max(r[4] for r in solved),
        "model_com_below_plan_m": float(np.mean([printed.y_g_m - c[2] for _, c in kinematics])),
        "ik_full_feasible": f"{full_feasible} of {len(ik_rows)}",
        "ik_com_height_max_m": max(ik_heights) if ik_heights else None,
        "ik_com_residual_max_m": max((v[1] for v in ik_rows.values() if v[1] == v[1]), default=None),
        "playback": played["fell"] or f"stood the {played['duration_s']:.2f} s",
        "playback_joint_kp": played["kp"],
        "playback_joint_kd": played["kd"],
        **_divergence(played["rows"], math.sqrt(9.81 / max(1e-3, played["rows"][0][3]))),
        "lipm_time_constant_s": 1.0 / printed.mu,
        "single_support_in_time_constants": printed.single_s * printed.mu,
        "wall_time_s": time.perf_counter() - start,
    }

    def write(tmp: Path) -> None:
        write_csv(tmp / "plan.csv", PLAN_COLUMNS, rows)
        write_csv(tmp / "playback.csv", PLAYBACK_COLUMNS, played["rows"])
        _plots(tmp / "plots", solved, kinematics, played["rows"], printed)
        write_json(tmp / "summary.json", summary)

    write_directory(out_dir, write)
    return RunResult(summary, out_dir, 0, files="plan.csv, playback.csv, summary.json, plots/")


def _plots(folder: Path, solved: list, kinematics: list, played: list, plan: duong.GaitPlan) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    single = [(s, k) for s, k in zip(solved, kinematics) if s[0] == "single"]
    double = [(s, k) for s, k in zip(solved, kinematics) if s[0] == "double"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    t = [s[1] for s, _ in single]
    ax[0, 0].plot(t, [s[2][0] for s, _ in single], label="x_G (eq. 16)")
    ax[0, 0].plot(t, [s[2][2] for s, _ in single], label="z_G (eq. 17)")
    ax[0, 0].set(title="Fig. 10: CoM in the single phase", xlabel="t (s)", ylabel="m")
    ax[0, 1].plot(t, [s[2][3] for s, _ in single], label="x_e (eq. 23)")
    ax[0, 1].plot(t, [s[2][4] for s, _ in single], label="y_e (eq. 24)")
    ax[0, 1].set(title="Fig. 11: swing tip in the single phase", xlabel="t (s)", ylabel="m")
    td = [s[1] for s, _ in double]
    ax[1, 0].plot(td, [k[0][0] for _, k in double], label="x_hip (model)")
    ax[1, 0].plot(td, [k[0][2] for _, k in double], label="y_hip = height (model)")
    ax[1, 0].set(title="Fig. 12: hip in the double phase", xlabel="t (s)", ylabel="m")
    ax[1, 1].plot(td, [s[2][0] for s, _ in double], label="x_G (eq. 25)")
    ax[1, 1].plot(td, [s[2][2] for s, _ in double], label="z_G (eq. 25)")
    ax[1, 1].plot(td, [k[1][0] for _, k in double], "--", label="model CoM x")
    ax[1, 1].set(title="Fig. 13: CoM in the double phase", xlabel="t (s)", ylabel="m")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "plan.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    tt = [r[0] for r in played]
    ax[0].plot(tt, [r[1] for r in played], label="CoM x")
    ax[0].plot(tt, [r[4] for r in played], "--", label="plan x_G")
    ax[0].plot(tt, [r[2] for r in played], label="CoM y")
    ax[0].plot(tt, [r[5] for r in played], "--", label="plan y (= -z_G)")
    ax[0].set(ylabel="m", title="Open-loop joint-PD playback")
    ax[1].plot(tt, [r[6] for r in played], label="body roll")
    ax[1].plot(tt, [r[7] for r in played], label="body pitch")
    ax[1].set(xlabel="t (s)", ylabel="rad")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "playback.png", dpi=110)
    plt.close(fig)
