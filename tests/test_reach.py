"""The legs' reach (drake_lipm.robot.reach) against the plant, and the CoM plane the planner lowers for the knees."""

import math

import numpy as np
import pytest

from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions
from drake_lipm.robot.reach import hip_height_margin_m, leg_geometry


def test_the_leg_length_with_a_bent_knee_is_the_plants_hip_to_ankle_distance():
    robot = load_robot("kajita_humanoid")
    geometry = leg_geometry(robot)
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    q = nominal_positions(plant, model, robot)
    for knee in (0.0, 0.4, 0.62, 1.2):
        for name, value in (("l_knee", knee), ("l_hip_pitch", -knee / 2), ("l_ankle_pitch", -knee / 2)):
            q[plant.GetJointByName(name, model).position_start()] = value
        plant.SetPositions(context, q)
        hip, ankle = (
            plant.GetJointByName(name, model).frame_on_child().CalcPoseInWorld(context).translation()
            for name in ("l_hip_pitch", "l_ankle_pitch")
        )
        assert geometry.leg_length_m(knee) == pytest.approx(np.linalg.norm(hip - ankle), abs=1e-9)
    assert geometry.thigh_m + geometry.shank_m == pytest.approx(0.6, abs=1e-9)  # Kajita's legs, straight
    assert leg_geometry(load_robot("meltran_v")) is None  # telescopic legs: no knee to keep bent


def _planner(overrides):
    from drake_lipm.planners.placement import PlacementPlanner
    from sims.scenarios import load_scenario, resolve_config

    config = resolve_config(load_scenario("forward"), "kajita_humanoid", ["gait.steps=5"] + overrides)
    return PlacementPlanner(load_robot("kajita_humanoid"), config)


def test_standing_the_margin_is_the_height_the_hips_gain_when_the_knees_unbend_to_the_limit():
    robot = load_robot("kajita_humanoid")
    geometry = leg_geometry(robot)
    planner = _planner(["gait.com_height_m=0.542"])
    margin = hip_height_margin_m(planner.pattern, geometry, 0.542, 0.4)
    # at the start the hips stand straight over the ankles at the nominal bend (0.624 rad)
    expected = 0.6 * math.cos(0.2) - 0.6 * math.cos(0.623899 / 2)
    assert margin[0] == pytest.approx(expected, abs=2e-4)


def test_the_planner_lowers_the_com_plane_until_no_stance_knee_must_straighten_beyond_the_limit():
    fast = ["gait.step_length_m=0.25", "gait.single_support_s=0.3"]
    fixed = _planner(fast + ["gait.com_height_m=0.542"])
    assert np.min(fixed.knee_height_margin_m()) < -0.02  # at the nominal plane the knees would have to unbend
    auto = _planner(fast)
    assert auto.gait.com_height_m < 0.542 - 0.02
    assert np.min(auto.knee_height_margin_m()) >= -0.001
    # the reference goes down to the plane during the initial stand, smoothly, and stays there
    from drake_lipm.planners import references as refs

    rows = auto.timed_walk.table.all_rows(auto.timed_walk.pattern)
    z, vz = rows[:, refs.INDEX.com_z], rows[:, refs.INDEX.com_vel_z]
    assert z[0] == pytest.approx(0.542, abs=1e-3) and abs(vz[0]) < 1e-9
    assert np.allclose(z[500:], auto.gait.com_height_m)
    assert np.max(np.abs(np.diff(z) / 0.001 - vz[1:])) < 0.01
    # the default gait needs only millimetres
    assert 0.542 - 0.015 < _planner([]).gait.com_height_m <= 0.542


def test_the_highest_standing_com_is_what_the_telescopic_legs_reach_at_full_extension():
    """Meltran V's oracle by hand: the prismatic legs at their 0.9 m stop, the rest of the nominal posture."""
    from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions
    from drake_lipm.robot.reach import highest_standing_com_m

    robot = load_robot("meltran_v")
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    q = nominal_positions(plant, model, robot)
    for name in ("l_leg", "r_leg"):
        q[plant.GetJointByName(name, model).position_start()] = 0.9
    plant.SetPositions(context, q)
    soles = [plant.GetFrameByName(f.sole_frame, model).CalcPoseInWorld(context) for f in robot.feet.values()]
    extended = plant.CalcCenterOfMassPositionInWorld(context)[2] - soles[0].translation()[2]
    assert highest_standing_com_m(robot) == pytest.approx(extended, abs=1e-4)
    assert extended > robot.nominal_com_height_m + 0.1
