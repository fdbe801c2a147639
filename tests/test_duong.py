"""Duong & Tran's 7-DOF biped and its gait plan, against independent oracles (integration, Drake kinematics)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drake_lipm.lipm import duong
from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions


def test_the_model_has_table_1s_masses_and_the_derived_ones_where_the_text_puts_them():
    robot = load_robot("duong_biped")
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    assert plant.num_velocities() == 12 and plant.num_actuators() == 6 and robot.point_feet
    assert plant.CalcTotalMass(context) == pytest.approx(7.3, abs=1e-12)
    assert duong.DERIVED_MASSES == pytest.approx({"m2": 1.0, "m3": 1.0, "m4": 1.0})
    plant.SetPositions(context, nominal_positions(plant, model, robot))
    body = plant.GetBodyByName("body")
    hip = body.EvalPoseInWorld(context).translation()
    # parts 3, 6 and 7: 4.3 kg with part 7 l3 = 0.12 m above the hip bar's middle
    assert body.default_mass() == pytest.approx(4.3)
    assert body.default_com()[2] == pytest.approx(2.5 * 0.12 / 4.3)
    for side in ("l", "r"):  # the thigh's mass at the knee, the shank's at the tip
        knee = plant.GetJointByName(f"{side}_knee").frame_on_child().CalcPoseInWorld(context).translation()
        thigh = plant.GetBodyByName(f"{side}_thigh")
        com = thigh.EvalPoseInWorld(context).multiply(thigh.default_com())
        assert np.linalg.norm(com - knee) < 1e-12
        assert np.linalg.norm(knee - hip) == pytest.approx(math.hypot(0.165, 0.05), abs=1e-12)
    # the whole CoM sits below the hip (each leg's CoM 0.223 m under it), not 0.041 + 0.023 m above (eq. 21b)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    assert com[2] < hip[2] - 0.04


def test_the_derived_plan_gives_the_printed_coefficients_and_the_lipm_integrated_gives_the_same_com():
    printed, derived = duong.printed_plan(), duong.derived_plan()
    assert derived.mu == pytest.approx(5.37, abs=5e-3)  # eq. 15
    np.testing.assert_allclose(derived.c[0], printed.c[0], atol=1e-5)
    np.testing.assert_allclose(derived.c[2], printed.c[2], atol=1e-5)
    np.testing.assert_allclose(derived.c[1], printed.c[1], rtol=0.01)  # printed to two digits
    np.testing.assert_allclose(derived.c[3], printed.c[3], rtol=0.01)
    mu2 = derived.mu**2
    x0, z0, xd0, zd0 = (float(v) for v in derived.com_single(0.0))
    sol = solve_ivp(
        lambda _, s: [s[2], s[3], mu2 * s[0], mu2 * s[1]],
        (0.0, derived.single_s),
        [x0, z0, xd0, zd0],
        rtol=1e-12,
        atol=1e-15,
        dense_output=True,
    )
    for t in np.linspace(0.0, derived.single_s, 9):
        np.testing.assert_allclose(sol.sol(t), derived.com_single(t), atol=1e-9)
    x_end, z_end, _, _ = derived.com_single(derived.single_s)
    assert x_end == pytest.approx(0.03, abs=1e-12) and z_end == pytest.approx(-0.033, abs=1e-12)  # point D


def test_the_plans_continuity_at_d_and_e_and_the_tip_on_its_footholds():
    printed, derived = duong.consistency(duong.printed_plan()), duong.consistency(duong.derived_plan())
    assert derived["D_position_jump_m"] < 1e-12 and derived["D_velocity_jump_mps"] < 1e-12
    assert derived["E_velocity_jump_mps"] < 1e-12
    assert 1e-4 < printed["D_position_jump_m"] < 1e-3  # the printed line starts at z_G = -0.0333, D is at -0.033
    for report in (printed, derived):
        for key in ("tip_start_m", "tip_end_m", "tip_start_speed_mps", "tip_end_speed_mps"):
            assert report[key] < 1e-12, key
    tip = duong.printed_plan().tip_single(np.linspace(0.0, 2.0, 201))
    assert tip[1].max() == pytest.approx(0.02, abs=1e-9) and tip[1].min() >= -1e-12  # 2 cm clearance, above ground


def test_the_printed_equations_solve_and_drake_kinematics_agree_with_their_geometry():
    """The Newton solve of eqs. 22-24, then the model's forward kinematics at those angles: the tips and hip where
    the angles put them (the forward coordinates without the printed cos(theta_r), which a roll leaves alone)."""
    robot = load_robot("duong_biped")
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plan = duong.printed_plan()
    guess = np.array([0.3, -0.3, math.pi - 0.3, math.pi + 0.3, 0.1])  # both knees forward
    for t in np.linspace(0.0, 2.0, 5):
        x, z, _, _ = plan.com_single(t)
        xe, ye, _, _ = plan.tip_single(t)
        angles, residual = duong.solve_printed([x, plan.y_g_m, z, xe, ye], guess)
        assert residual < 1e-10
        guess = angles
        q = nominal_positions(plant, model, robot)
        for name, value in duong.joint_positions(angles).items():
            q[plant.GetJointByName(name).position_start()] = value
        plant.SetPositions(context, q)
        stance = plant.GetFrameByName("right_sole").CalcPoseInWorld(context).translation()
        swing = plant.GetFrameByName("left_sole").CalcPoseInWorld(context).translation() - stance
        t1, t2, t4, t5, tr = angles
        p = duong.TABLE1
        leg_x = p["l1"] * math.sin(t1) + p["l2"] * math.sin(t2) + p["l4"] * math.sin(t4) + p["l5"] * math.sin(t5)
        # paper (x, y, z) = product (x, z, -y); the hips l6 apart, both legs' planes tilted by theta_r
        assert swing[0] == pytest.approx(leg_x, abs=1e-12)
        assert swing[2] == pytest.approx(ye, abs=1e-12)  # eq. 24's height, cos(theta_r) and all
        assert swing[1] == pytest.approx(p["l6"] - ye * math.tan(tr), abs=1e-12)
        assert abs(swing[0] - xe) == pytest.approx(abs(leg_x) * (1.0 - math.cos(tr)), abs=1e-12)


def test_bad_plans_are_errors():
    with pytest.raises(ValueError):
        duong.derived_plan(step_m=0.0)
    with pytest.raises(ValueError):
        duong.derived_plan(x_c_m=0.05)  # beyond L_s / 2: the double phase would move the CoM back
    with pytest.raises(ValueError):
        duong.solve_printed([0.0, 0.6, 0.0, 0.0, 0.0], [0.3, -0.3, math.pi + 0.3, math.pi - 0.3, 0.1])  # too high


def test_scenario_plan_reproduces_the_cycle_and_its_open_loop_playback_falls_at_the_lipms_rate(tmp_path):
    import csv

    from drake_lipm.errors import ConfigError
    from sims.run import run_scenario

    result = run_scenario("plan", "duong_biped", tmp_path / "plan", [], quiet=True)
    s = result.summary
    assert s["status"] == "ok" and result.exit_status == 0
    assert s["printed_residual_max_m"] < 1e-10  # the paper's five equations, solved at every sample
    assert s["ik_com_residual_max_m"] < 1e-6  # pydrake IK on the model's CoM, its height left free
    assert s["ik_full_feasible"].startswith("0 of")  # y_G = 0.34 m is out of the model's reach
    assert s["ik_com_height_max_m"] < 0.30 < s["plan"]["mu"]
    # open loop, the CoM's error from the plan grows like the LIPM's unstable mode: e^{mu t}, mu = sqrt(g / z)
    assert s["playback"].startswith("fell")
    assert 0.5 * s["lipm_mu_per_s"] < s["com_error_growth_per_s"] < 1.5 * s["lipm_mu_per_s"]
    with open(tmp_path / "plan" / "plan.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) > 200 and {r["phase"] for r in rows} == {"single", "double"}
    assert (tmp_path / "plan" / "plots" / "plan.png").stat().st_size > 20_000
    with pytest.raises(ConfigError, match="duong_biped"):
        run_scenario("plan", "razavi_biped", tmp_path / "other", [], quiet=True)
    assert not (tmp_path / "other").exists()


def test_the_sole_variant_keeps_the_papers_masses_and_walks_its_gait_with_the_mpc(tmp_path):
    """duong_biped_soles: the same legs and masses plus hip yaws, ankles and soles; the paper's L_s, T_s and T_D."""
    import csv

    from sims.run import run_scenario

    tips, soles = load_robot("duong_biped"), load_robot("duong_biped_soles")
    (plant_t, _), (plant_s, model_s) = make_model_plant(tips), make_model_plant(soles)
    assert plant_s.num_velocities() == 18 and plant_s.num_actuators() == 12 and not soles.point_feet
    for name in ("body", "l_thigh", "r_thigh", "l_foot", "r_foot"):  # the mass where the paper's text puts it
        a, b = plant_t.GetBodyByName(name), plant_s.GetBodyByName(name)
        assert b.default_mass() == a.default_mass() and np.allclose(b.default_com(), a.default_com())
    context = plant_s.CreateDefaultContext()
    assert plant_s.CalcTotalMass(context) == pytest.approx(7.3, abs=1e-12)
    plant_s.SetPositions(context, nominal_positions(plant_s, model_s, soles))
    assert plant_s.CalcCenterOfMassPositionInWorld(context)[2] == pytest.approx(soles.nominal_com_height_m, abs=1e-4)

    out = tmp_path / "walk"
    overrides = ["gait.steps=3", "planner.final_stand_s=0.5"]
    result = run_scenario("forward", "duong_biped_soles", out, overrides, quiet=True)
    s = result.summary
    assert s["status"] == "ok" and s["steps_completed"] == 4 and s["qp_failures"] == 0 and s["mpc_failures"] == 0
    assert s["max_friction_ratio"] <= 1.0 and s["max_slip_m"] < 5e-4
    with open(out / "steps.csv") as handle:
        steps = list(csv.DictReader(handle))
    for row in steps:  # every foot where planned, and the soles held the robot's yaw
        dx = float(row["touchdown_x_m"]) - float(row["planned_x_m"])
        dy = float(row["touchdown_y_m"]) - float(row["planned_y_m"])
        assert math.hypot(dx, dy) < 5e-3 and abs(float(row["slip_yaw_rad"])) < 1e-3, row
    xs = [float(row["touchdown_x_m"]) for row in steps]
    assert np.diff(xs[1:4]) == pytest.approx([0.09, 0.09], abs=0.005)  # the paper's L_s
    with open(out / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    single = [r for r in rows if r["phase"].startswith("ss")]
    assert len(single) > 0.7 * len(rows)  # 2 s single phases, 0.186 s double ones
    assert max(abs(float(r["com_z_m"]) - soles.nominal_com_height_m) for r in rows) < 0.01
    assert abs(s["heading_error_rad"]) < 1e-3


def _scissor_yaw(name: str, x0_m: float, samples: int = 500) -> tuple:
    """Free flight, no gravity: the hip pitches move the tips 2 x0 apart and back past each other, the base follows
    from zero spatial momentum (no ground moment). Returns (the base's yaw change, the largest momentum met)."""
    robot = load_robot(name)
    plant, model = make_model_plant(robot)
    ctx = plant.CreateDefaultContext()
    q = nominal_positions(plant, model, robot)
    nv = plant.num_velocities()
    joints = [plant.GetJointByName(f"{side}_hip_pitch") for side in ("l", "r")]
    plant.SetPositions(ctx, q)
    hip_z = plant.GetBodyByName(robot.base_body).EvalPoseInWorld(ctx).translation()[2]
    tip_z = plant.GetFrameByName(robot.feet["left"].sole_frame).CalcPoseInWorld(ctx).translation()[2]
    theta = math.atan2(x0_m, hip_z - tip_z)
    q[joints[0].position_start()] += theta
    q[joints[1].position_start()] -= theta

    def velocity(q, t):
        rate = -theta * math.pi * math.sin(math.pi * t)  # one leg from +theta to -theta in 1 s, the other back
        v = np.zeros(nv)
        v[joints[0].velocity_start()], v[joints[1].velocity_start()] = rate, -rate
        plant.SetPositions(ctx, q)
        mass = plant.CalcMassMatrix(ctx)
        v[:6] = np.linalg.solve(mass[:6, :6], -mass[:6, 6:] @ v[6:])  # the base's rows: spatial momentum zero
        plant.SetVelocities(ctx, v)
        return plant.MapVelocityToQDot(ctx, v)

    def yaw(q):
        w, x, y, z = q[:4]
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    start, largest, dt = yaw(q), 0.0, 1.0 / samples
    for k in range(samples):  # the midpoint rule
        middle = q + 0.5 * dt * velocity(q, k * dt)
        middle[:4] /= np.linalg.norm(middle[:4])
        q = q + dt * velocity(middle, (k + 0.5) * dt)
        q[:4] /= np.linalg.norm(q[:4])
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        momentum = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, com)
        largest = max(
            largest, float(np.abs(momentum.rotational()).max()), float(np.abs(momentum.translational()).max())
        )
    return yaw(q) - start, largest


def test_on_point_tips_a_step_of_its_heavy_legs_turns_duongs_robot_half_a_radian():
    """docs/limits.md: with no moment about the vertical (a point tip) the legs' scissor turns the whole robot.

    Drake's own momentum (zero throughout, checked) is the oracle: at the paper's step (x0 = L_s / 2) the robot turns
    by half a radian, against 0.06 rad on Razavi's biped at x0 = 0.1 m, whose legs are light against its torso.
    """
    duong, momentum = _scissor_yaw("duong_biped", 0.045)
    assert momentum < 1e-9
    assert 0.45 < abs(duong) < 0.56
    assert abs(_scissor_yaw("duong_biped", 0.02)[0]) == pytest.approx(abs(duong) * 0.02 / 0.045, rel=0.1)
    razavi, _ = _scissor_yaw("razavi_biped", 0.1)
    assert abs(razavi) < 0.1
