"""Tests of the robot models: masses, CoM height, joint ranges, contact points, bad model files."""

import shutil

import numpy as np
import pytest

from drake_lipm.errors import RobotModelError, UnknownRobotError
from drake_lipm.robot.description import list_robots, load_robot, make_model_plant, nominal_positions

ROBOTS = ["kajita_humanoid", "meltran_v"]


def _plant(name):
    robot = load_robot(name)
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_positions(plant, model, robot))
    return robot, plant, model, context


def test_both_robots_are_listed():
    assert set(ROBOTS) <= set(list_robots())


@pytest.mark.parametrize("name", ROBOTS)
def test_model_loads_with_a_floating_base_and_12_actuated_joints(name):
    robot, plant, model, context = _plant(name)
    assert plant.num_velocities() == 18 and plant.num_positions() == 19
    assert plant.num_actuators() == 12
    assert np.all(plant.GetEffortUpperLimits() > 0) and np.all(np.isfinite(plant.GetEffortUpperLimits()))


@pytest.mark.parametrize("name,total", [("kajita_humanoid", 56.0), ("meltran_v", 46.0)])
def test_total_and_per_link_masses_match_the_tables(name, total):
    robot, plant, model, context = _plant(name)
    assert plant.CalcTotalMass(context) == pytest.approx(total, abs=1e-9)
    for link, mass in robot.raw["link_masses_kg"].items():
        assert plant.GetBodyByName(link, model).default_mass() == pytest.approx(mass, abs=1e-9), link


def test_kajita_table_1_masses_per_leg():
    robot, plant, model, _ = _plant("kajita_humanoid")
    table = {"body": 20, "crotch_yaw": 1, "crotch_roll": 2, "thigh": 5, "shank": 4, "ankle_pitch_link": 3, "foot": 3}
    assert plant.GetBodyByName("body").default_mass() == 20
    for side in "lr":
        for part, mass in table.items():
            if part != "body":
                assert plant.GetBodyByName(f"{side}_{part}").default_mass() == pytest.approx(mass)
    spatial = plant.GetBodyByName("body").default_spatial_inertia()
    about_com = spatial.Shift(spatial.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
    assert about_com == pytest.approx(np.diag([0.5548, 0.4882, 0.1417]), abs=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_nominal_com_height_matches_the_sidecar_within_1_cm_and_feet_are_flat(name):
    robot, plant, model, context = _plant(name)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    assert abs(com[2] - robot.nominal_com_height_m) < 0.01
    if name == "kajita_humanoid":
        assert abs(com[2] - 0.542) < 0.01
    for foot in robot.feet.values():
        pose = plant.GetFrameByName(foot.sole_frame).CalcPoseInWorld(context)
        assert pose.translation()[2] == pytest.approx(0.0, abs=1e-9)
        assert pose.rotation().matrix() == pytest.approx(np.eye(3), abs=1e-5)  # posture rounded to 1e-6 rad
    # the CoM is above the middle of the support polygon
    assert abs(com[0]) < 0.01 and abs(com[1]) < 1e-9


def test_meltran_prismatic_range_gives_0_6_to_0_9_m_hip_to_ankle():
    robot, plant, model, context = _plant("meltran_v")
    for side in "lr":
        joint = plant.GetJointByName(f"{side}_leg")
        assert (joint.position_lower_limits()[0], joint.position_upper_limits()[0]) == pytest.approx((0.6, 0.9))
        for value in (0.6, 0.9):
            q = plant.GetPositions(context)
            q[joint.position_start()] = value
            plant.SetPositions(context, q)
            hip = plant.GetFrameByName(f"{side}_hip_roll_link").CalcPoseInWorld(context).translation()
            ankle = plant.GetFrameByName(f"{side}_lower_leg").CalcPoseInWorld(context).translation()
            assert np.linalg.norm(hip - ankle) == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_sidecar_contact_points_are_the_lowest_points_of_the_urdf_corner_spheres(name):
    from pydrake.geometry import Sphere
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    from drake_lipm.robot.description import add_robot

    robot = load_robot(name)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
    add_robot(plant, robot)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    for foot in robot.feet.values():
        body = plant.GetBodyByName(foot.body)
        lowest = []
        for gid in plant.GetCollisionGeometriesForBody(body):
            shape = inspector.GetShape(gid)
            assert isinstance(shape, Sphere)
            p = inspector.GetPoseInFrame(gid).translation() - np.array(foot.sole_offset_m)
            lowest.append(p - [0, 0, shape.radius()])
        assert sorted(map(tuple, np.round(lowest, 9))) == sorted(map(tuple, np.round(robot.contact_points_m, 9)))


def test_unknown_robot_is_a_specific_error():
    with pytest.raises(UnknownRobotError, match="unknown robot 'nao'"):
        load_robot("nao")


def _copy_models(tmp_path, monkeypatch):
    from drake_lipm.robot.description import urdf_dir

    for p in urdf_dir().glob("kajita_humanoid.*"):
        shutil.copy(p, tmp_path / p.name)
    monkeypatch.setenv("DRAKE_LIPM_URDF_DIR", str(tmp_path))
    return tmp_path


@pytest.mark.parametrize(
    "old,new,message",
    [
        ("nominal_com_height_m: 0.542", "", "missing key 'nominal_com_height_m'"),
        ("knee_joints: [l_knee, r_knee]", "knee_joints: [l_knee, r_kneee]", "r_kneee"),  # not a posture joint
    ],
)
def test_a_malformed_sidecar_is_a_robot_model_error(tmp_path, monkeypatch, old, new, message):
    folder = _copy_models(tmp_path, monkeypatch)
    sidecar = folder / "kajita_humanoid.yaml"
    assert old in sidecar.read_text()
    sidecar.write_text(sidecar.read_text().replace(old, new))
    with pytest.raises(RobotModelError, match=message):
        load_robot("kajita_humanoid")


def test_unparseable_urdf_is_a_robot_model_error(tmp_path, monkeypatch):
    folder = _copy_models(tmp_path, monkeypatch)
    (folder / "kajita_humanoid.urdf").write_text("<robot name='x'><link name='body'>")
    robot = load_robot("kajita_humanoid")
    with pytest.raises(RobotModelError, match="does not parse"):
        make_model_plant(robot)


def _copy_without_transmissions(tmp_path, name="kajita_humanoid", folder="elsewhere"):
    """The robot's URDF without <transmission> elements and its sidecar, in a folder of their own."""
    import re

    from test_cli import REPO

    target = tmp_path / folder
    target.mkdir()
    urdf = (REPO / "urdf" / f"{name}.urdf").read_text()
    stripped = re.sub(r"\s*<transmission.*?</transmission>", "", urdf, flags=re.S)
    assert "<transmission" not in stripped and stripped.count("effort=") >= 12
    (target / "model.urdf").write_text(stripped)
    sidecar = (REPO / "urdf" / f"{name}.yaml").read_text().replace(f"urdf: {name}.urdf", "urdf: model.urdf")
    (target / "robot.yaml").write_text(sidecar)
    return target / "robot.yaml"


def test_a_sidecar_path_loads_with_its_urdf_relative_to_the_sidecar(tmp_path):
    sidecar = _copy_without_transmissions(tmp_path)
    robot = load_robot(str(sidecar))
    assert robot.name == "kajita_humanoid"
    assert robot.urdf_path == sidecar.parent / "model.urdf"
    with pytest.raises(UnknownRobotError, match="does not exist"):
        load_robot(str(tmp_path / "nothing.yaml"))


def test_without_transmissions_each_moving_joint_gets_an_actuator_limited_by_its_urdf_effort(tmp_path):
    robot = load_robot(str(_copy_without_transmissions(tmp_path)))
    plant, model = make_model_plant(robot)
    original, original_model = make_model_plant(load_robot("kajita_humanoid"))
    assert plant.num_actuators() == 12

    def limits(p, m):
        return {
            p.get_joint_actuator(i).joint().name(): p.get_joint_actuator(i).effort_limit()
            for i in p.GetJointActuatorIndices(m)
        }

    assert limits(plant, model) == limits(original, original_model)  # the transmissions' limits are the efforts


def test_a_moving_joint_without_transmission_or_effort_limit_is_a_robot_model_error(tmp_path):
    sidecar = _copy_without_transmissions(tmp_path)
    urdf = sidecar.parent / "model.urdf"
    text = urdf.read_text()
    start = text.index('<joint name="l_knee"')
    limit = text.index("effort=", start)
    end = text.index('"', text.index('"', limit) + 1) + 1
    urdf.write_text(text[:limit] + text[end:])
    with pytest.raises(RobotModelError, match="l_knee.*effort"):
        make_model_plant(load_robot(str(sidecar)))


def test_a_robot_without_transmissions_stands_from_the_cli_given_as_a_sidecar_path(tmp_path):
    import json

    from test_cli import cli

    sidecar = _copy_without_transmissions(tmp_path)
    out = tmp_path / "run"
    res = cli("run", "stand", "--robot", str(sidecar), "--set", "sim.duration_s=1.0", "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["robot"] == "kajita_humanoid"
    assert summary["max_slip_m"] < 1e-3


def test_the_wheel_installs_the_robots_with_the_package(tmp_path):
    """A non-editable install finds the robots: the wheel carries urdf/ as drake_lipm/robots."""
    import shutil
    import subprocess
    import sys
    import zipfile

    from test_cli import REPO

    source = tmp_path / "source"  # a copy: building in place would leave build/ in the repository
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, source / name)
    for name in ("drake_lipm", "controllers", "sims", "urdf"):
        shutil.copytree(REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path)]
    res = subprocess.run([*command, str(source)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    (wheel,) = tmp_path.glob("drake_lipm-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for robot in list_robots():
        assert f"drake_lipm/robots/{robot}.urdf" in names and f"drake_lipm/robots/{robot}.yaml" in names
    assert "sims/scenarios/circle.yaml" in names
