"""Diagram-level tests: each robot stands for 2 s in the headless contact simulation."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_lipm.robot.description import load_robot
from sims.diagram import build_simulation
from sims.metrics import TIMESERIES_COLUMNS
from sims.run import _make_controller, _make_logger
from sims.settings import RunConfig


@pytest.mark.parametrize("name", ["kajita_humanoid", "meltran_v"])
def test_robot_stands_upright_for_2_s_touching_the_ground_only_with_its_feet(name):
    robot = load_robot(name)
    config = RunConfig()
    config.controller.kind = "pd"
    sim = build_simulation(robot, config, _make_controller(robot, config), _make_logger(robot, config))
    simulator = Simulator(sim.diagram)
    context = simulator.get_mutable_context()
    plant_context = sim.plant.GetMyMutableContextFromRoot(context)
    sim.plant.SetPositions(plant_context, sim.model, sim.q0)
    base = sim.plant.GetBodyByName(robot.base_body)
    z0 = sim.plant.EvalBodyPoseInWorld(plant_context, base).translation()[2]
    simulator.AdvanceTo(2.0)
    pose = sim.plant.EvalBodyPoseInWorld(plant_context, base)
    assert abs(pose.translation()[2] - z0) < 0.02  # pelvis height within 2 cm
    assert pose.rotation().matrix()[2, 2] > np.cos(np.radians(2))  # upright within 2 degrees
    assert sim.logger.fall_reason == ""  # only the feet touched the ground
    rows = np.array(
        [
            [
                r[i]
                for i in range(len(r))
                if TIMESERIES_COLUMNS[i] != "phase" and not TIMESERIES_COLUMNS[i].startswith(("qp_", "tick"))
            ]
            for r in sim.logger.rows
        ],
        float,
    )
    cols = [c for c in TIMESERIES_COLUMNS if c != "phase" and not c.startswith(("qp_", "tick"))]
    col = {c: rows[:, i] for i, c in enumerate(cols)}
    assert len(rows) == pytest.approx(2001, abs=1)
    assert np.all(col["lf_contact"][10:] == 1) and np.all(col["rf_contact"][10:] == 1)
    assert np.max(col["lf_friction_ratio"]) <= 1.0 and np.max(col["rf_friction_ratio"]) <= 1.0
    weight = 9.81 * (56.0 if name == "kajita_humanoid" else 46.0)
    assert col["lf_fn_N"][-1] + col["rf_fn_N"][-1] == pytest.approx(weight, rel=0.02)
    # the measured ZMP lies between the feet, under the CoM
    assert abs(col["zmp_x_m"][-1] - col["com_x_m"][-1]) < 0.01
    assert abs(col["zmp_y_m"][-1]) < 0.01
    assert np.max(col["lf_slip_mps"][100:]) < 1e-3  # sticking, per docs/drake-notes.md' threshold
