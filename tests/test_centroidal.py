"""The kinematic momentum map (drake_lipm.robot.centroidal) against Drake's own momentum and finite differences."""

import numpy as np
import pytest

from drake_lipm.robot.centroidal import MomentumMap
from drake_lipm.robot.description import load_robot


@pytest.fixture(scope="module")
def humanoid_map():
    return MomentumMap(load_robot("kajita_humanoid"))


STEP_POSE = {
    "com": np.array([0.03, 0.01, 0.52]),
    "base_yaw": 0.15,
    "soles": [(0.1, np.array([0.14, 0.07, 0.0])), (0.25, np.array([-0.1, -0.06, 0.03]))],
}


def test_the_solved_posture_puts_the_soles_and_the_com_where_asked(humanoid_map):
    mm = humanoid_map
    q = mm.solve_posture(
        mm.first_guess(STEP_POSE["com"], 0.0), STEP_POSE["com"], STEP_POSE["base_yaw"], STEP_POSE["soles"]
    )
    plant, ctx = mm.plant, mm.context
    plant.SetPositions(ctx, q)
    np.testing.assert_allclose(plant.CalcCenterOfMassPositionInWorld(ctx), STEP_POSE["com"], atol=2e-5)
    for side, (yaw, pos) in zip(("left", "right"), STEP_POSE["soles"]):
        pose = plant.GetFrameByName(f"{side}_sole", mm.model).CalcPoseInWorld(ctx)
        np.testing.assert_allclose(pose.translation(), pos, atol=2e-5)
        rot = pose.rotation().matrix()
        assert rot[2, 2] == pytest.approx(1.0, abs=1e-8)  # flat
        assert np.arctan2(rot[1, 0], rot[0, 0]) == pytest.approx(yaw, abs=2e-5)
    base = plant.GetBodyByName("body", mm.model).EvalPoseInWorld(ctx).rotation().matrix()
    assert np.arctan2(base[1, 0], base[0, 0]) == pytest.approx(STEP_POSE["base_yaw"], abs=1e-9)
    assert base[2, 2] == pytest.approx(1.0, abs=1e-9)  # the pelvis upright


def test_the_momentum_matrix_gives_drakes_angular_momentum_about_the_com(humanoid_map):
    mm = humanoid_map
    q = mm.solve_posture(
        mm.first_guess(STEP_POSE["com"], 0.0), STEP_POSE["com"], STEP_POSE["base_yaw"], STEP_POSE["soles"]
    )
    a = mm.momentum_matrix(q)
    plant, ctx, world = mm.plant, mm.context, mm.plant.world_frame()
    rng = np.random.default_rng(3)
    for _ in range(5):
        v = rng.normal(size=plant.num_velocities())
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        truth = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, [mm.model], com).rotational()
        tasks = [v[:3]]
        for side in ("left", "right"):
            spatial = plant.GetFrameByName(f"{side}_sole", mm.model).CalcSpatialVelocity(ctx, world, world)
            tasks += [spatial.rotational(), spatial.translational()]
        tasks.append(plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx))
        np.testing.assert_allclose(a @ np.concatenate(tasks), truth, atol=1e-9 * (1 + np.abs(truth).max()))


def test_a_planned_swing_has_the_momentum_of_its_finite_differenced_postures():
    """The pattern's roll and pitch momentum (kinematic model) = Drake's momentum of the postures it plans, moved
    by finite differences: the oracle never sees the task velocities or the momentum matrix."""
    from drake_lipm.planners.placement import PlacementPlanner
    from sims.scenarios import load_scenario, resolve_config

    robot = load_robot("kajita_humanoid")
    config = resolve_config(
        load_scenario("forward"),
        "kajita_humanoid",
        ["gait.steps=3", "planner.trunk_pitch_share=0", "planner.momentum_model=kinematic"],
    )
    planner = PlacementPlanner(robot, config)
    pat, z = planner.pattern, planner.gait.com_height_m
    mm = MomentumMap(robot)
    plant, ctx = mm.plant, mm.context
    t_mid = planner.config.planner.initial_stand_s + pat.period_s + 0.5 * pat.gait.single_support_s
    peak = np.abs(pat.momentum[:, :2]).max()
    q = mm.first_guess([*pat.com[0], z], pat.base_yaw[0])
    for t in (t_mid - 0.1, t_mid, t_mid + 0.08):
        k = pat.index(t)
        postures = []
        for j in (k - 1, k + 1):
            soles = [(pat.feet[s]["yaw"][j], pat.feet[s]["pos"][j]) for s in ("left", "right")]
            q = mm.solve_posture(q, [*pat.com[j], z], pat.base_yaw[j], soles)
            postures.append(q.copy())
        dt = 2 * pat.settings.dt_s
        v = np.zeros(plant.num_velocities())
        v[2] = (pat.base_yaw[k + 1] - pat.base_yaw[k - 1]) / dt
        v[3:] = (postures[1][4:] - postures[0][4:]) / dt
        mid = 0.5 * (postures[0] + postures[1])
        mid[:4] /= np.linalg.norm(mid[:4])
        plant.SetPositions(ctx, mid)
        plant.SetVelocities(ctx, v)
        truth = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, [mm.model], plant.CalcCenterOfMassPositionInWorld(ctx))
        assert np.abs(pat.momentum[k, :2] - truth.rotational()[:2]).max() < 0.03 * peak, (t, pat.momentum[k], truth)


def test_the_compiled_newton_step_is_the_damped_least_squares_step_and_a_nan_is_never_met():
    """newton_step against numpy's solve of (J^T J + d I) s = -J^T e; posture_residual against rotations."""
    from drake_lipm.robot.centroidal import MAX_STEP, NEWTON_DAMPING, newton_step, posture_residual

    rng = np.random.default_rng(7)
    jac_l, jac_r, jac_com = rng.normal(size=(6, 18)), rng.normal(size=(6, 18)), rng.normal(size=(3, 18))
    err = 1e-3 * rng.normal(size=15)
    q = np.zeros(19)
    assert newton_step(q, err, jac_l, jac_r, jac_com, NEWTON_DAMPING, MAX_STEP, np.zeros((15, 31)))
    jac = np.vstack([jac_l, jac_r, jac_com])[:, 3:]
    expected = np.linalg.solve(jac.T @ jac + NEWTON_DAMPING * np.eye(15), -jac.T @ err)
    np.testing.assert_allclose(q[4:], expected * min(1.0, MAX_STEP / np.max(np.abs(expected))), rtol=1e-9, atol=1e-14)
    np.testing.assert_array_equal(q[:4], 0.0)  # the pelvis orientation is held

    def rot_z(a):
        return np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])

    pose_l, pose_r = np.hstack([rot_z(0.01), [[1.0], [2.0], [3.0]]]), np.hstack([rot_z(-0.02), [[0.0], [0.0], [0.0]]])
    rot_des, pos_des = np.array([np.eye(3), np.eye(3)]), np.array([[1.0, 2.0, 3.001], [0.0, 0.0, 0.0]])
    out = np.zeros(15)
    largest = posture_residual(pose_l, pose_r, np.zeros(3), rot_des, pos_des, np.array([0.0, 0.0, 0.002]), out)
    np.testing.assert_allclose(out[2], np.sin(0.01), rtol=1e-12)  # a yaw of 0.01 rad: axial part sin(0.01) about z
    np.testing.assert_allclose(out[8], -np.sin(0.02), rtol=1e-12)
    assert out[5] == pytest.approx(-0.001) and out[14] == pytest.approx(-0.002)
    assert largest == pytest.approx(np.sin(0.02))
    com_nan = np.array([np.nan, 0.0, 0.0])
    assert posture_residual(pose_l, pose_r, com_nan, rot_des, pos_des, np.zeros(3), out) == np.inf
