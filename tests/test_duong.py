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
