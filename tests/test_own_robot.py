"""A user's own robot: robot init drafts a sidecar, robot check reads it, and the README's walkthrough runs."""

import importlib.util
import json
import re
import shlex
import subprocess
import sys

import numpy as np
import pytest
import yaml
from test_cli import REPO

from drake_lipm.errors import RobotModelError
from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions
from drake_lipm.robot.draft import check_sidecar, draft_sidecar, write_sidecar

VARIANT = dict(hip_spacing=0.16, thigh=0.30, shank=0.32, thigh_slant=0.05, foot_l=0.18, foot_w=0.07, m_body=24.0)


def _generator():
    """urdf/generate_compact.py, which imports its helpers from urdf/generate.py beside it."""
    import sys

    if str(REPO / "urdf") not in sys.path:
        sys.path.insert(0, str(REPO / "urdf"))
    spec = importlib.util.spec_from_file_location("generate_compact", REPO / "urdf" / "generate_compact.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write_urdf(folder, name="my_robot", **changes):
    text = _generator().compact_urdf({**VARIANT, **changes}, name=name)
    path = folder / f"{name}.urdf"
    path.write_text(text)
    return path


def test_the_drafted_sidecar_stands_the_robot_on_flat_soles_with_the_com_it_states(tmp_path):
    urdf = _write_urdf(tmp_path)
    data = write_sidecar(urdf, tmp_path / "my_robot.yaml")
    assert data["urdf"] == "my_robot.urdf"  # relative to the sidecar
    robot = load_robot(str(tmp_path / "my_robot.yaml"))
    assert robot.sole_length_m == pytest.approx(VARIANT["foot_l"]) and robot.sole_width_m == pytest.approx(0.07)
    assert set(robot.knee_joints) == {"left_knee", "right_knee"}
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_positions(plant, model, robot))
    com = plant.CalcCenterOfMassPositionInWorld(context)
    assert com[2] == pytest.approx(robot.nominal_com_height_m, abs=1e-4)
    soles = [plant.GetFrameByName(f.sole_frame, model).CalcPoseInWorld(context) for f in robot.feet.values()]
    mid = 0.5 * (soles[0].translation() + soles[1].translation())
    assert np.hypot(*(com[:2] - mid[:2])) < 1e-4  # the CoM over the soles' centre
    for pose in soles:  # flat on the ground, and the contact points are the corner spheres' lowest points
        assert abs(pose.translation()[2]) < 1e-6 and pose.rotation().matrix()[2, 2] > 1 - 1e-9
    half = np.array([VARIANT["foot_l"], VARIANT["foot_w"]]) / 2
    assert np.allclose(np.sort(np.abs(robot.contact_points_m[:, :2]), axis=0), np.tile(half, (4, 1)), atol=1e-9)
    assert robot.nominal_posture["left_knee"] == pytest.approx(0.6)
    assert check_sidecar(robot)[-1].strip().startswith("right_ankle_roll")


def test_robot_init_refuses_a_robot_it_cannot_read_and_an_existing_file(tmp_path):
    urdf = _write_urdf(tmp_path)
    (tmp_path / "taken.yaml").write_text("x: 1\n")
    with pytest.raises(RobotModelError, match="exists"):
        write_sidecar(urdf, tmp_path / "taken.yaml")
    text = urdf.read_text()
    arm = (  # a one-joint arm on the pelvis: three limbs
        '  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
        'izz="0.01"/></inertial></link>\n  <joint name="shoulder" type="revolute"><parent link="pelvis"/>'
        '<child link="arm"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>\n'
    )
    urdf.write_text(text.replace("</robot>", arm + "</robot>"))
    with pytest.raises(RobotModelError, match="two legs of six moving joints"):
        draft_sidecar(urdf, tmp_path / "arm.yaml")


def test_robot_check_names_a_sidecar_that_disagrees_with_its_urdf(tmp_path):
    urdf = _write_urdf(tmp_path)
    sidecar = tmp_path / "my_robot.yaml"
    data = write_sidecar(urdf, sidecar)
    wrong = dict(data, nominal_com_height_m=data["nominal_com_height_m"] + 0.05)
    sidecar.write_text(yaml.safe_dump(wrong))
    with pytest.raises(RobotModelError, match="nominal_com_height_m"):
        check_sidecar(load_robot(str(sidecar)))
    from test_cli import cli

    res = cli("robot", "check", str(sidecar))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1


def _walkthrough() -> list:
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Your own robot") :]
    block = re.search(r"```bash\n(.*?)```", section, flags=re.S).group(1)
    return [line.split("#")[0].strip() for line in block.splitlines() if line.strip()]


def test_the_readmes_own_robot_walkthrough_runs_as_written_on_a_urdf_the_test_writes(tmp_path):
    _write_urdf(tmp_path)
    lines = _walkthrough()
    assert [shlex.split(line)[1] for line in lines] == ["robot", "robot", "run", "run"]
    for line in lines:
        args = shlex.split(line)
        assert args[0] == "drake-lipm"
        res = subprocess.run(
            [sys.executable, "-m", "sims", *args[1:], *(["--quiet"] if args[1] == "run" else [])],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=600,
        )
        assert res.returncode == 0, (line, res.stderr)
    summary = json.loads((tmp_path / "runs" / "my_robot_forward" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["steps_completed"] == summary["steps_planned"] == 5
    assert summary["max_slip_m"] < 0.002 and summary["max_friction_ratio"] < 1.0
    assert summary["mean_speed_mps"] > 0.2  # it walked forward


def test_a_hand_written_sidecar_for_a_robot_with_an_arm_is_refused_with_one_clear_line(tmp_path):
    urdf = _write_urdf(tmp_path)
    sidecar = tmp_path / "my_robot.yaml"
    write_sidecar(urdf, sidecar)
    arm = (
        '  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
        'izz="0.01"/></inertial></link>\n  <joint name="shoulder" type="revolute"><parent link="pelvis"/>'
        '<child link="arm"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>\n'
    )
    urdf.write_text(urdf.read_text().replace("</robot>", arm + "</robot>"))
    with pytest.raises(RobotModelError, match="sole feet with two 6-DOF legs.*this model has 19"):
        make_model_plant(load_robot(str(sidecar)))
    from test_cli import cli

    res = cli("run", "stand", "--robot", str(sidecar), "--out", str(tmp_path / "run"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "not supported" in res.stderr
    assert not (tmp_path / "run").exists()
