"""The compiled kinematic tree (drake_lipm.robot.rigid_body) against Drake's own queries, on every shipped robot."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from controllers.model import RobotModel
from drake_lipm.robot.description import list_robots, load_robot
from drake_lipm.robot.rigid_body import tree_from_plant


def _random_state(model, rng):
    q = model.q_nominal.copy()
    q[7:] += rng.normal(0.0, 0.3, model.nq - 7)
    quaternion = rng.normal(size=4)
    q[:4] = quaternion / np.linalg.norm(quaternion)
    q[4:7] = rng.normal(0.0, 1.0, 3)
    return np.concatenate([q, rng.normal(0.0, 1.5, model.nv)])


@pytest.mark.parametrize("name", list_robots())
def test_mass_matrix_bias_and_sole_kinematics_equal_drakes(name):
    model = RobotModel(load_robot(name))
    plant, world = model.plant, model.plant.world_frame()
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = _random_state(model, rng)
        model.set_state(x)
        mass_matrix, cv, *feet = model.tick_queries()
        ctx = model.context  # synced to x on first use
        assert np.array_equal(plant.GetPositionsAndVelocities(ctx), x)
        drake_m, drake_cv = plant.CalcMassMatrix(ctx), plant.CalcBiasTerm(ctx)
        assert np.allclose(mass_matrix, drake_m, rtol=0.0, atol=1e-11 * np.abs(drake_m).max())
        assert np.allclose(cv, drake_cv, rtol=0.0, atol=1e-11 * max(1.0, np.abs(drake_cv).max()))
        for side, (pose, jac, bias) in zip(("left", "right"), (feet[:3], feet[3:])):
            frame = model.soles[side]
            drake_jac = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, np.zeros(3), world, world)
            drake_bias = plant.CalcBiasSpatialAcceleration(
                ctx, JacobianWrtVariable.kV, frame, np.zeros(3), world, world
            ).get_coeffs()
            assert np.allclose(pose, frame.CalcPoseInWorld(ctx).GetAsMatrix34(), rtol=0.0, atol=1e-12)
            assert np.allclose(jac, drake_jac, rtol=0.0, atol=1e-12)
            assert np.allclose(bias, drake_bias, rtol=0.0, atol=1e-11 * max(1.0, np.abs(drake_bias).max()))


def test_the_finite_difference_of_the_sole_velocity_is_its_bias_when_v_dot_is_zero():
    """An oracle of its own: d/dt (J v) along the motion with v_dot = 0 (the state moved by q_dot dt) is J_dot v."""
    model = RobotModel(load_robot("kajita_humanoid"))
    plant = model.plant
    x = _random_state(model, np.random.default_rng(3))
    dt = 1e-6
    velocities = []
    for sign in (-1.0, 1.0):
        ctx = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(ctx, x)
        q = x[: model.nq] + sign * dt * plant.MapVelocityToQDot(ctx, x[model.nq :])
        moved = np.concatenate([q, x[model.nq :]])
        model.set_state(moved)
        _, _, _, jac, *_ = model.tick_queries()
        velocities.append(jac @ x[model.nq :])
    model.set_state(x)
    *_, bias_l, _, _, _ = model.tick_queries()
    assert np.allclose((velocities[1] - velocities[0]) / (2 * dt), bias_l, atol=1e-5)


def test_a_joint_kind_it_does_not_compute_is_an_error():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import BallRpyJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.AddJoint(BallRpyJoint("socket", plant.world_frame(), body.body_frame(), 0.0))
    plant.Finalize()
    with pytest.raises(ValueError, match="ball_rpy"):
        tree_from_plant(plant, body.model_instance(), (body.body_frame(), body.body_frame()))


def test_an_actuators_reflected_inertia_is_on_the_diagonal_as_drake_adds_it(tmp_path):
    """A user's URDF may give its motors rotor inertia and gear ratios: Drake's M has them, so must the tree's."""
    from drake_lipm.robot.description import urdf_dir

    source = urdf_dir() / "kajita_humanoid.urdf"
    text = source.read_text().replace(
        '<actuator name="l_knee_motor"><mechanicalReduction>1</mechanicalReduction>',
        '<actuator name="l_knee_motor"><mechanicalReduction>1</mechanicalReduction>'
        '<drake:rotor_inertia value="0.002"/><drake:gear_ratio value="50"/>',
    )
    assert text != source.read_text()
    (tmp_path / "geared.urdf").write_text(text)
    sidecar = (
        (urdf_dir() / "kajita_humanoid.yaml").read_text().replace("urdf: kajita_humanoid.urdf", "urdf: geared.urdf")
    )
    (tmp_path / "geared.yaml").write_text(sidecar)
    model = RobotModel(load_robot(str(tmp_path / "geared.yaml")))
    knee = model.plant.GetJointByName("l_knee").velocity_start()
    assert model.tree.reflected[knee] == pytest.approx(0.002 * 50**2)
    x = _random_state(model, np.random.default_rng(5))
    model.set_state(x)
    mass_matrix = model.tick_queries()[0]
    drake_m = model.plant.CalcMassMatrix(model.context)
    assert drake_m[knee, knee] > 5.0 and np.allclose(mass_matrix, drake_m, rtol=0.0, atol=1e-11 * np.abs(drake_m).max())


@pytest.mark.parametrize("name", ["kajita_humanoid", "meltran_v", "razavi_biped"])
def test_the_com_and_its_velocity_equal_drakes(name):
    from drake_lipm.robot.rigid_body import tree_com, tree_work

    model = RobotModel(load_robot(name))
    plant = model.plant
    tree = tree_from_plant(plant, model.model, (model.soles["left"], model.soles["right"]))
    work = tuple(tree_work(tree))
    com, vcom = np.zeros(3), np.zeros(3)
    for seed in range(3):
        x = _random_state(model, np.random.default_rng(seed))
        tree_com(x, tuple(tree), work, com, vcom)
        ctx = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(ctx, x)
        assert np.allclose(com, plant.CalcCenterOfMassPositionInWorld(ctx), rtol=0.0, atol=1e-13)
        assert np.allclose(vcom, plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx), rtol=0.0, atol=1e-12)
