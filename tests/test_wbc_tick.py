"""The compiled control tick (controllers.wbc_tick) against Drake's own queries of the same state.

The tick derives the contact points, their Jacobians and a point foot's bias acceleration from each sole frame's
spatial quantities, and writes the task rows from M and C v; each is checked here against the Drake query that
computes it directly (CoM Jacobian and bias, points' positions and Jacobians, translational bias acceleration).
"""

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from controllers.model import RobotModel
from controllers.wbc_tick import ROW_COM, ROW_MOMENTUM, ROW_SWING, ROW_ZMP, foot_contacts
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.planners import references as refs
from drake_lipm.robot.description import load_robot


def _random_state(model, rng, speed=0.5):
    q = model.q_nominal + rng.normal(0.0, 0.05, model.nq)
    q[:4] /= np.linalg.norm(q[:4])
    return np.concatenate([q, rng.normal(0.0, speed, model.nv)])


@pytest.mark.parametrize("robot_name", ["kajita_humanoid", "razavi_biped"])
def test_contact_points_jacobians_and_no_slip_rows_from_the_sole_frame_equal_drakes_queries(robot_name):
    robot = load_robot(robot_name)
    model = RobotModel(robot)
    points = robot.contact_points_m.T.copy()
    n_c, rows = points.shape[1], model.stance_rows
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = _random_state(model, rng)
        model.set_state(x)
        for side in ("left", "right"):
            corners, contact_jac = np.zeros((3, n_c)), np.zeros((3 * n_c, model.nv))
            stance_jac, stance_bias = np.zeros((rows, model.nv)), np.zeros(rows)
            pose, jac, acc = model.foot_kinematics(side)
            v = x[model.nq :]
            radius = robot.foot_radius_m
            foot_contacts(
                pose, jac, acc, v, points, model.point_feet, radius, 0, corners, contact_jac, stance_jac, stance_bias
            )
            assert np.allclose(corners, model.corner_positions(side), atol=1e-12)
            assert np.allclose(contact_jac, model.corner_jacobian(side), atol=1e-12)
            drake_jac, drake_bias = model.stance_jacobian(side)  # a point foot: CalcBiasTranslationalAcceleration
            assert np.allclose(stance_jac, drake_jac, atol=1e-12)
            assert np.allclose(stance_bias, drake_bias, rtol=1e-10, atol=1e-10)
            assert np.abs(stance_bias).max() > 1e-3  # the velocities are large enough for the bias to be checked


def test_the_ticks_task_rows_are_the_com_jacobian_the_corner_forces_moments_and_the_swing_sole_jacobian():
    from controllers.wbc_system import WholeBodyController
    from sims.settings import RunConfig

    robot = load_robot("kajita_humanoid")
    cfg = RunConfig().controller
    controller = WholeBodyController(robot, cfg)
    model = controller.model
    rng = np.random.default_rng(11)
    x = _random_state(model, rng, speed=0.2)
    r = refs.empty()
    r[refs.SLICES["right_stance"]] = 1.0  # single support on the right foot: the left sole swings
    for name in ("com", "com_vel", "com_acc", "zmp", "momentum", "momentum_rate", "left_pos", "left_vel"):
        r[refs.SLICES[name]] = rng.normal(0.0, 0.1, refs.SLICES[name].stop - refs.SLICES[name].start)
    r[refs.INDEX.com_z] = 0.55
    controller.compute(x, r)
    conf = controller._configurations[("right",)]
    ta, tb, nv = conf.buffers.task_a, conf.buffers.task_b, model.nv

    plant, ctx, world = model.plant, model.context, model.plant.world_frame()
    j_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, JacobianWrtVariable.kV, world, world)
    bias_com = plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, JacobianWrtVariable.kV, world, world)
    com = plant.CalcCenterOfMassPositionInWorld(ctx)
    v_com = j_com @ x[model.nq :]
    w_com = math.sqrt(cfg.weight_com)
    assert np.allclose(ta[ROW_COM : ROW_COM + 3, :nv], w_com * j_com, atol=1e-9)
    feedback = cfg.com_kp * (r[refs.SLICES["com"]] - com) + cfg.com_kd * (r[refs.SLICES["com_vel"]] - v_com)
    assert np.allclose(tb[ROW_COM : ROW_COM + 3], w_com * (r[refs.SLICES["com_acc"]] + feedback - bias_com), atol=1e-8)

    # ZMP and momentum rows on random corner forces: the centre of pressure's moment about the shifted ZMP, and the
    # forces' moment about the CoM, each over m g
    f = rng.normal(0.0, 50.0, (len(robot.contact_points_m), 3))
    u = np.concatenate([np.zeros(nv), f.ravel()])
    p = model.corner_positions("right").T
    weight = model.mass_kg * GRAVITY_MPS2
    zmp = r[refs.SLICES["zmp"]] - feedback[:2] * 0.55 / GRAVITY_MPS2
    expected_zmp = math.sqrt(cfg.weight_zmp) / weight * (f[:, 2:3] * (p[:, :2] - zmp)).sum(axis=0)
    assert np.allclose(ta[ROW_ZMP : ROW_ZMP + 2] @ u, expected_zmp, atol=1e-9)
    moment = np.cross(p - com, f).sum(axis=0)
    assert np.allclose(ta[ROW_MOMENTUM : ROW_MOMENTUM + 3] @ u, math.sqrt(cfg.weight_momentum) / weight * moment)

    jac, bias = model.sole_jacobian("left")
    assert np.allclose(ta[ROW_SWING : ROW_SWING + 6, :nv], math.sqrt(cfg.weight_swing) * jac, atol=1e-12)
    pose = model.sole_pose("left")
    sole_v = jac @ x[model.nq :]
    target = r[refs.SLICES["left_pos"]]
    expected = (
        cfg.swing_kp * (target - pose[:, 3]) + cfg.swing_kd * (r[refs.SLICES["left_vel"]] - sole_v[3:]) - bias[3:]
    )
    assert np.allclose(tb[ROW_SWING + 3 : ROW_SWING + 6], math.sqrt(cfg.weight_swing) * expected, atol=1e-9)


def test_a_diverged_state_raises_instead_of_reaching_drake_which_would_stop_the_process():
    from controllers.wbc_system import WholeBodyController
    from drake_lipm.errors import StateNotFinite
    from drake_lipm.planners.model_queries import ModelQueries
    from sims.settings import RunConfig

    robot = load_robot("kajita_humanoid")
    controller = WholeBodyController(robot, RunConfig().controller)
    model = controller.model
    x = np.concatenate([model.q_nominal, np.zeros(model.nv)])
    x[model.nq + 3] = np.nan
    with pytest.raises(StateNotFinite):
        controller.compute(x, refs.empty())
    queries = ModelQueries(robot)
    queries.set_state(x)
    queries.sole_pose("left")  # the positions are finite: the pose is read
    with pytest.raises(StateNotFinite):
        queries.set_velocities()
