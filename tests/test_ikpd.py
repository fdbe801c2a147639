"""controller.kind=ikpd (Kajita 2001 section 5): its inverse kinematics against the model's forward kinematics."""

import numpy as np
import pytest

from controllers.ikpd import LegIk
from controllers.model import RobotModel
from drake_lipm.errors import ConfigError
from drake_lipm.robot.description import load_robot


@pytest.mark.parametrize("robot_name, seed", [("kajita_humanoid", 0), ("kajita_humanoid", 1), ("compact_humanoid", 2)])
def test_the_ik_puts_com_base_and_soles_where_forward_kinematics_of_a_posture_had_them(robot_name, seed):
    model = RobotModel(load_robot(robot_name))
    plant, context = model.plant, model.plant.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    q = model.q_nominal.copy()
    q[model.actuated_q] += rng.uniform(-0.15, 0.15, len(model.actuated_q))  # a reachable posture
    plant.SetPositions(context, q)
    base = plant.GetBodyByName(model.robot.base_body, model.model)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    rotation = base.EvalPoseInWorld(context).rotation().matrix()
    soles = {}
    for side, frame in model.soles.items():
        pose = frame.CalcPoseInWorld(context)
        soles[side] = (pose.translation().copy(), pose.rotation().matrix().copy())
    ik = LegIk(model)
    for _ in range(5):  # each call takes at most a few Newton steps, as a control tick does
        solution = ik.solve(com, rotation, soles)
    plant.SetPositions(context, solution)
    assert np.linalg.norm(plant.CalcCenterOfMassPositionInWorld(context) - com) < 1e-6
    assert np.abs(base.EvalPoseInWorld(context).rotation().matrix() - rotation).max() < 1e-6
    for side, (position, orientation) in soles.items():
        pose = model.soles[side].CalcPoseInWorld(context)
        assert np.linalg.norm(pose.translation() - position) < 1e-6
        assert np.abs(pose.rotation().matrix() - orientation).max() < 1e-6
    assert ik.residual_m < 1e-6


def test_ikpd_needs_two_6_dof_legs_on_soles():
    with pytest.raises(ConfigError, match="ikpd"):
        LegIk(RobotModel(load_robot("razavi_biped")))


def test_the_baseline_walks_a_short_distance_on_its_open_loop_pattern(tmp_path):
    """Kajita 2001 section 5: pattern, IK, joint servos. Two steps forward: it stays up and goes forward; its feet
    slip (no force or slip control), which is what the study measures."""
    from sims.run import run_scenario

    result = run_scenario(
        "forward", "kajita_humanoid", tmp_path / "run", ["controller.kind=ikpd", "gait.steps=2"], quiet=True
    )
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["steps_completed"] == s["steps_planned"]
    assert s["ik_residual_max_m"] < 0.02  # the open-loop pattern stays within the legs' reach
    import csv

    with open(tmp_path / "run" / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    com_x = [float(r["com_x_m"]) for r in rows]
    com_z = [float(r["com_z_m"]) for r in rows]
    assert com_x[-1] - com_x[0] > 0.25 and min(com_z) > 0.9 * com_z[0]


def test_the_contact_approximation_defaults_to_tamsi_and_to_lagged_under_the_implicit_servos(tmp_path):
    from sims.run import run_scenario
    from sims.scenarios import load_scenario, resolve_config

    forward = load_scenario("forward")
    assert resolve_config(forward, "kajita_humanoid", []).sim.contact_approximation == "tamsi"
    ikpd = resolve_config(forward, "kajita_humanoid", ["controller.kind=ikpd"])
    assert ikpd.sim.contact_approximation == "lagged"
    chosen = resolve_config(forward, "kajita_humanoid", ["controller.kind=ikpd", "sim.contact_approximation=sap"])
    assert chosen.sim.contact_approximation == "sap"
    # TAMSI ignores the actuators' PD gains: the servos would be gone, so it is refused before anything runs
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match="sim.contact_approximation"):
        run_scenario("forward", "kajita_humanoid", out, ["controller.kind=ikpd", "sim.contact_approximation=tamsi"])
    assert not out.exists()
