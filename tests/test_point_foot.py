"""The point-foot biped of Razavi et al. §III and point contact through the stack (model, QP, logger, planner)."""

import csv
import math

import numpy as np
import pytest

from drake_lipm.errors import ConfigError, RobotModelError
from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions


def _plant():
    robot = load_robot("razavi_biped")
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_positions(plant, model, robot))
    return robot, plant, model, context


def test_the_9_dof_biped_has_point_feet_three_joints_per_leg_and_most_mass_in_the_torso():
    robot, plant, model, context = _plant()
    assert robot.point_feet and robot.foot_radius_m == pytest.approx(0.01)
    assert plant.num_velocities() == 12 and plant.num_actuators() == 6  # 6 floating + q1..q6
    mass = plant.CalcTotalMass(context)
    assert mass == pytest.approx(robot.raw["total_mass_kg"], abs=1e-9)
    assert plant.GetBodyByName("torso").default_mass() / mass > 0.8
    for foot in robot.feet.values():  # each foot touches the ground through one sphere, resting on it
        assert plant.GetFrameByName(foot.sole_frame).CalcPoseInWorld(context).translation()[2] == pytest.approx(0.01)


@pytest.mark.parametrize("seed", range(5))
def test_hip_to_foot_distance_is_eq_19_for_any_hip_angles(seed):
    """||r_H||^2 = L1^2 + L2^2 + W^2/4 + 2 L1 L2 cos(q3) (eq. 19), whatever the hip roll and pitch."""
    robot, plant, model, context = _plant()
    rng = np.random.default_rng(seed)
    segments = robot.raw["leg_segments_m"]
    l1, l2, w = segments["thigh"], segments["shank"], segments["hip_width"]
    for side, prefix in (("left", "l"), ("right", "r")):
        for joint, (lo, hi) in (("hip_roll", (-0.5, 0.5)), ("hip_pitch", (-1.0, 0.8)), ("knee", (0.1, 1.5))):
            plant.GetJointByName(f"{prefix}_{joint}").set_angle(context, rng.uniform(lo, hi))
        knee = plant.GetJointByName(f"{prefix}_knee").get_angle(context)
        hip = plant.GetBodyByName("torso").EvalPoseInWorld(context).translation()
        foot = plant.GetFrameByName(robot.feet[side].sole_frame).CalcPoseInWorld(context).translation()
        expected = l1 * l1 + l2 * l2 + w * w / 4 + 2 * l1 * l2 * math.cos(knee)
        assert np.sum((hip - foot) ** 2) == pytest.approx(expected, rel=1e-12)


def test_a_sidecar_with_an_unknown_foot_type_is_a_robot_model_error(tmp_path):
    import shutil

    from drake_lipm.robot.description import urdf_dir

    shutil.copy(urdf_dir() / "razavi_biped.urdf", tmp_path)
    text = (urdf_dir() / "razavi_biped.yaml").read_text().replace("type: point", "type: hoof")
    (tmp_path / "razavi_biped.yaml").write_text(text)
    with pytest.raises(RobotModelError, match="feet.type"):
        load_robot(str(tmp_path / "razavi_biped.yaml"))


def test_point_foot_qp_has_one_force_and_three_no_slip_rows_per_stance_foot_and_says_it_is_underactuated():
    from controllers.wbc_system import WholeBodyController
    from drake_lipm.planners import references as refs
    from drake_lipm.planners.invariant import invariant_settings, start_positions
    from sims.settings import RunConfig

    robot, plant, model, context = _plant()
    config = RunConfig()
    controller = WholeBodyController(robot, config.controller)
    q = start_positions(robot, invariant_settings(robot, config), "right")
    x = np.concatenate([q, np.zeros(plant.num_velocities())])
    r = refs.empty()
    r[refs.SLICES["task_mode"]] = refs.TASK_POSTURE
    r[refs.SLICES["right_stance"]] = 1.0
    r[refs.SLICES["left_knee"]] = (0.6, 0.0, 0.0)
    r[refs.SLICES["right_knee"]] = (0.6, 0.0, 0.0)
    tau, _, forces = controller.compute(x, r)
    problem, solution = controller.last_problem, controller.last_solution
    assert problem.n_contacts == 1 and problem.n_eq == 6 + 3
    assert controller.underactuated_dofs == 3 and controller.report()["underactuated_dofs"] == 3
    f = solution.forces[0]
    assert f[2] > 0 and math.hypot(f[0], f[1]) <= config.controller.mu * f[2] + 1e-9  # the pyramid inside the cone
    # the solution satisfies the floating base's Newton-Euler rows (KKT primal feasibility)
    mass_matrix = problem.a[:6, : problem.nv]
    residual = mass_matrix @ solution.vdot - problem.a[:6, problem.nv :] @ np.ravel(solution.forces) * -1.0
    assert np.allclose(
        problem.a[:6] @ np.concatenate([solution.vdot, np.ravel(solution.forces)]), problem.b[:6], atol=1e-6
    )
    assert np.all(np.isfinite(residual)) and np.all(np.abs(tau) <= plant.GetEffortUpperLimits() + 1e-6)
    # the stance foot is a pivot: its contact point does not accelerate
    m = controller.model
    jac, bias = m.stance_jacobian("right")
    assert np.allclose(jac @ solution.vdot + bias, 0.0, atol=1e-5)


def test_the_invariant_gait_needs_knees_and_a_reachable_placement():
    from sims.run import run_scenario

    with pytest.raises(ConfigError, match="knee"):
        run_scenario("invariant", "meltran_v", overrides=["gait.steps=2"], quiet=True)
    with pytest.raises(ConfigError, match="invariant_x0_m"):
        run_scenario("invariant", "razavi_biped", overrides=["planner.invariant_x0_m=0.95"], quiet=True)
    with pytest.raises(ConfigError, match="planner.invariant_energy_gain"):
        run_scenario("invariant", "razavi_biped", overrides=["planner.invariant_energy_gain=1.5"], quiet=True)
    with pytest.raises(ConfigError, match=r"planner.invariant_turn_gain: must be in \[0, 5\]"):
        run_scenario("invariant", "razavi_biped", overrides=["planner.invariant_turn_gain=-1"], quiet=True)
    with pytest.raises(ConfigError, match=r"planner.invariant_turn_rate_gain_s: must be in \[0, 1\] s"):
        run_scenario("invariant", "razavi_biped", overrides=["planner.invariant_turn_rate_gain_s=2"], quiet=True)
    with pytest.raises(ConfigError, match="point feet.*use alip or invariant or mpc"):  # this ZMP planner needs soles
        run_scenario("forward", "razavi_biped", overrides=["planner.kind=placement"], quiet=True)


def test_settled_steps_are_where_each_coordinates_same_foot_change_stays_below_the_tolerance():
    from drake_lipm.planners.invariant import Section, settled_steps

    def sections(alphas):
        return [Section(0.01 * i, i + 1, ("right", "left")[i % 2], a, 0.1, 0.0, 0.4) for i, a in enumerate(alphas)]

    # step 3 changed 0.1 from step 1; from step 4 on every change from two impacts before is below 1e-3
    walk = [0.0, 0.5, 0.1, 0.5, 0.1005, 0.5003, 0.1002, 0.5001]
    assert settled_steps(sections(walk)) == {"alpha": 4, "gamma": 3, "yaw_rate": 3, "v": 3}
    assert settled_steps(sections(walk + [0.2]))["alpha"] is None  # the last change is not below it
    assert settled_steps(sections(walk), tolerance=2.5e-4)["alpha"] == 8 and settled_steps(sections(walk[:2])) == {
        "alpha": None,
        "gamma": None,
        "yaw_rate": None,
        "v": None,
    }


def test_razavi_biped_walks_from_rest_on_the_invariant_gait_without_slipping(tmp_path):
    from sims.run import run_scenario

    at_4khz = ["controller.period_s=0.00025", "sim.time_step_s=0.00025"]  # the scenario's 20 kHz takes 5 times longer
    result = run_scenario("invariant", "razavi_biped", tmp_path / "run", ["gait.steps=12", *at_4khz], quiet=True)
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["steps_completed"] == 12 and s["qp_failures"] == 0 and s["underactuated_dofs"] == 3
    assert s["max_friction_ratio"] <= 1.0
    assert set(s["section_settled_step_by_coordinate"]) == {"alpha", "gamma", "yaw_rate", "v"}
    with open(tmp_path / "run" / "steps.csv") as handle:
        steps = list(csv.DictReader(handle))
    assert len(steps) == 13  # the stance at rest and 12 steps
    for row in steps[1:]:
        assert float(row["slip_m"]) < 5e-3, row
        landed = math.hypot(
            float(row["touchdown_x_m"]) - float(row["planned_x_m"]),
            float(row["touchdown_y_m"]) - float(row["planned_y_m"]),
        )
        assert landed < 0.03, row  # the swing foot lands where (x0, y0) from the hip put it
    with open(tmp_path / "run" / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert all(r["zmp_x_m"] == "" and r["zmp_ref_y_m"] == "" for r in rows)  # a point has no CoP
    com_z = np.array([float(r["com_z_m"]) for r in rows])
    assert com_z.min() > 0.9 * load_robot("razavi_biped").nominal_com_height_m  # it stayed up
    x = np.array([float(r["com_x_m"]) for r in rows])
    assert x[-1] - x[0] > 12 * 0.05  # and went forward
    # the section coordinates at every impact (Proposition 14): the hip ahead of the stance foot, moving forward
    sections = result.planner.sections
    assert len(sections) == 12
    for section in sections[2:]:
        assert 0.0 < section.alpha < math.pi / 2 and section.gamma > 0.0 and section.v > 0.1
    # the energy feedback: from rest (E_x < 0 at the first impact) the sagittal orbital energy of the CoM reaches
    # the synchronized LIP step's of gait.single_support_s within 5 % by step 12
    target = result.planner.settings.energy_target_jpkg
    errors = [abs(section.energy_jpkg - target) for section in sections[1:]]
    assert errors[-1] < 0.05 * target and errors[-1] < 0.2 * errors[0], errors
    assert all(abs(section.pitch_rad - 0.01) <= 0.2 + 1e-12 for section in sections)
    # the turn feedback: the walk's heading change over a stride (the torso's yaw between impacts of the same foot)
    # halves from impact 6 to impact 12 (measured 0.034 -> 0.018 rad; without the feedback, gain 0: 0.034 -> 0.032)
    yaws = result.planner.last_run_state.impact_yaws
    stride = [abs(math.remainder(yaws[k] - yaws[k - 2], 2 * math.pi)) for k in range(2, len(yaws))]
    assert stride[-1] < 0.7 * stride[3], stride


def test_sim_foot_contact_point_puts_a_sole_robot_on_one_sphere_at_each_sole_centre():
    """The contact of a converted humanoid, measured in the simulated plant: one point per foot, at the sole centre."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_lipm.robot.description import as_point_feet
    from sims.diagram import add_sim_plant
    from sims.scenarios import load_scenario, resolve_config
    from sims.settings import robot_for_run

    sole_robot = load_robot("kajita_humanoid")
    config = resolve_config(load_scenario("invariant"), sole_robot.name, ["sim.foot_contact=point"])
    robot = robot_for_run(sole_robot, config)
    assert robot.point_feet and robot.adds_foot_spheres and robot.foot_radius_m == config.sim.point_foot_radius_m
    assert as_point_feet(robot, 0.02) is robot  # already points
    builder = DiagramBuilder()
    plant, scene_graph, model = add_sim_plant(builder, robot, config)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q = nominal_positions(plant, model, robot)
    q[6] -= 0.002  # 2 mm into the ground: every contact that exists is active
    plant.SetPositions(plant_context, model, q)
    pairs = plant.get_geometry_query_input_port().Eval(plant_context).ComputePointPairPenetration()
    assert len(pairs) == 2  # the soles' own geometry no longer touches
    centres = []
    for side, foot in sole_robot.feet.items():  # the sole centres of the model with soles
        model_plant, model_model = make_model_plant(sole_robot)
        c = model_plant.CreateDefaultContext()
        model_plant.SetPositions(c, nominal_positions(model_plant, model_model, sole_robot))
        centres.append(model_plant.GetFrameByName(foot.sole_frame).CalcPoseInWorld(c).translation()[:2])
    for pair in pairs:
        assert pair.depth == pytest.approx(0.002, abs=1e-9)
        p = 0.5 * (pair.p_WCa + pair.p_WCb)[:2]
        assert min(np.linalg.norm(p - c) for c in centres) < 1e-3
    with pytest.raises(ConfigError, match="sim.foot_contact"):
        resolve_config(load_scenario("invariant"), sole_robot.name, ["sim.foot_contact=corners"])


def test_razavi_biped_walks_on_its_point_feet_under_the_lipm_mpc_and_stops_when_its_closing_step_lands(tmp_path):
    """planner.kind=mpc on point feet: the ZMP pinned on the stance contact, free between the two contacts of a
    double support (which also holds the torso's yaw), the footholds the MPC's; the walk starts with the CoM above
    the feet (drake_lipm.robot.point_stand) and ends when its closing step lands (no ZMP holds a stand on points)."""
    from sims.run import run_scenario

    gait = ["gait.steps=6", "gait.step_length_m=0.1", "gait.single_support_s=0.3", "gait.double_support_s=0.2"]
    overrides = ["planner.kind=mpc", "planner.initial_stand_s=0.3", *gait]
    result = run_scenario("forward", "razavi_biped", tmp_path / "run", overrides, quiet=True)
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["steps_completed"] == 7 and s["qp_failures"] == 0 and s["mpc_failures"] == 0
    assert s["max_friction_ratio"] <= 1.0
    assert s["sim_time_s"] < result.planner.duration_s - 0.5  # ended at the closing step's touchdown, not a stand
    with open(tmp_path / "run" / "steps.csv") as handle:
        steps = list(csv.DictReader(handle))
    for row in steps:
        assert float(row["slip_m"]) < 5e-3, row
        landed = math.hypot(
            float(row["touchdown_x_m"]) - float(row["planned_x_m"]),
            float(row["touchdown_y_m"]) - float(row["planned_y_m"]),
        )
        assert landed < 5e-3, row  # on the MPC's foothold
    with open(tmp_path / "run" / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    com_z = np.array([float(r["com_z_m"]) for r in rows])
    assert com_z.min() > 0.95 * load_robot("razavi_biped").nominal_com_height_m  # upright
    assert float(rows[-1]["com_x_m"]) - float(rows[0]["com_x_m"]) > 0.4


def test_the_point_stand_puts_the_com_above_the_feet_where_the_nominal_posture_has_them():
    from drake_lipm.robot.point_stand import point_stand_positions

    for name in ("razavi_biped", "duong_biped"):
        robot = load_robot(name)
        plant, model = make_model_plant(robot)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, nominal_positions(plant, model, robot))
        frames = [plant.GetFrameByName(f.sole_frame, model) for f in robot.feet.values()]
        nominal = [f.CalcPoseInWorld(context).translation() for f in frames]
        plant.SetPositions(context, point_stand_positions(robot))
        feet = [f.CalcPoseInWorld(context).translation() for f in frames]
        com = plant.CalcCenterOfMassPositionInWorld(context)
        assert np.allclose(feet, nominal, atol=1e-6)
        assert np.linalg.norm(com[:2] - 0.5 * (feet[0] + feet[1])[:2]) < 2e-6
        rotation = plant.GetBodyByName(robot.base_body, model).EvalPoseInWorld(context).rotation().matrix()
        assert abs(rotation[2, 2] - 1.0) < 1e-9  # the base upright


def test_a_point_foot_on_the_ground_is_landing_its_contact_height_is_the_sphere_centre_less_the_radius():
    """ModelQueries.lowest_corner_m on point feet: the sole frame is the sphere's centre, so a foot on the ground
    (its centre one radius up) is landing, and one lifted by more than LANDING_HEIGHT_M is not (+inf)."""
    from drake_lipm.planners.model_queries import LANDING_HEIGHT_M, ModelQueries

    robot, plant, model, context = _plant()
    queries = ModelQueries(robot)
    q = plant.GetPositions(context)
    v = np.zeros(plant.num_velocities())
    queries.set_state(np.concatenate([q, v]))
    centre = plant.GetFrameByName(robot.feet["left"].sole_frame, model).CalcPoseInWorld(context).translation()[2]
    assert queries.lowest_corner_m("left") == pytest.approx(centre - robot.foot_radius_m, abs=1e-12)
    assert abs(queries.lowest_corner_m("left")) < LANDING_HEIGHT_M
    q[6] += 2 * LANDING_HEIGHT_M  # the whole robot up: both feet off the ground
    queries.set_state(np.concatenate([q, v]))
    assert queries.lowest_corner_m("left") == math.inf


def test_the_one_foot_start_puts_the_com_and_the_lifted_foot_where_asked():
    from drake_lipm.robot.point_stand import one_foot_positions

    for name, com_offset, swing in (
        ("duong_biped", (0.01, 0.012), (0.0, 0.1, 0.02)),
        ("razavi_biped", (0.02, 0.03), (-0.05, 0.2, 0.03)),
    ):
        robot = load_robot(name)
        plant, model = make_model_plant(robot)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, nominal_positions(plant, model, robot))
        frames = {s: plant.GetFrameByName(f.sole_frame, model) for s, f in robot.feet.items()}
        stance_at_rest = frames["right"].CalcPoseInWorld(context).translation()
        plant.SetPositions(context, one_foot_positions(robot, "right", com_offset, swing, 0.02))
        stance = frames["right"].CalcPoseInWorld(context).translation()
        lifted = frames["left"].CalcPoseInWorld(context).translation()
        com = plant.CalcCenterOfMassPositionInWorld(context)
        assert np.allclose(stance, stance_at_rest, atol=1e-6)
        assert np.allclose(lifted - stance, swing, atol=1e-6)
        assert np.allclose(com[:2] - stance[:2], com_offset, atol=2e-6)
