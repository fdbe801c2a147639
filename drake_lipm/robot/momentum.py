"""The legs' centroidal angular momentum, which the LIPM leaves out, from the robot's own model.

The LIPM treats the robot as a point mass. A real leg swinging 0.4 m in 0.4 s carries angular
momentum about the CoM, and its rate moves the multibody ZMP away from the LIPM's by
(L_dot_y, -L_dot_x) / (m g) (moment balance about the CoM, flat ground, constant CoM height).
docs/drake-notes.md measured +-130 mm of CoP swing from this on the Kajita humanoid.

Model: at the nominal posture, the angular momentum about the CoM and the CoM velocity are linear
in the velocities of the soles relative to the base (base frame):
    h     = K_left (v_left - v_base) + K_right (v_right - v_base)
    c_dot = v_base + G_left (v_left - v_base) + G_right (v_right - v_base)
The K and G come from the robot's MultibodyPlant (the leg Jacobian inverted for a pure sole
translation, then Drake's spatial momentum about the CoM and CoM velocity), so they need no tuning
and change with the robot and its masses. A uniform translation of the whole robot carries no
angular momentum about its own CoM. Given the planned CoM and sole velocities, the second line
gives the base velocity (the swing leg drags the CoM ahead of the pelvis: taking v_base = c_dot
underestimates h by about a third on the humanoid) and the first the momentum.
"""

from __future__ import annotations

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.robot.description import RobotDescription, make_model_plant, nominal_positions


def nominal_model(robot: RobotDescription):
    """(plant, model, context) of the robot's own model at its nominal posture."""
    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model, nominal_positions(plant, model, robot))
    return plant, model, context


def foot_momentum_gains(robot: RobotDescription) -> dict:
    """{side: (K, G)}, each (3, 3), per m/s of sole velocity relative to the base (base frame).

    K: angular momentum about the CoM, kg m^2/s per m/s; G: CoM velocity, dimensionless.
    """
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, model, context = nominal_model(robot)
    world = plant.world_frame()
    com = plant.CalcCenterOfMassPositionInWorld(context)
    gains = {}
    for side, foot in robot.feet.items():
        frame = plant.GetFrameByName(foot.sole_frame, model)
        jac = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world)
        cols = [i for i in range(6, plant.num_velocities()) if np.any(np.abs(jac[:, i]) > 1e-12)]
        leg = jac[:, cols]
        k = np.zeros((3, 3))
        g = np.zeros((3, 3))
        for axis in range(3):
            target = np.zeros(6)
            target[3 + axis] = 1.0
            qdot = np.linalg.lstsq(leg, target, rcond=None)[0]
            v = np.zeros(plant.num_velocities())
            v[cols] = qdot
            plant.SetVelocities(context, model, v)
            k[:, axis] = plant.CalcSpatialMomentumInWorldAboutPoint(context, [model], com).rotational()
            g[:, axis] = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
        plant.SetVelocities(context, model, np.zeros(plant.num_velocities()))
        gains[side] = (k, g)
    return gains


def yaw_inertia_kgm2(robot: RobotDescription) -> float:
    """The whole robot's rotational inertia about the vertical through its CoM at the nominal posture, kg m^2."""
    plant, model, context = nominal_model(robot)
    bodies = list(plant.GetBodyIndices(model))
    inertia = plant.CalcSpatialInertia(context, plant.world_frame(), bodies)
    return float(inertia.Shift(inertia.get_com()).CalcRotationalInertia().get_moments()[2])


def pitch_inertia_kgm2(robot: RobotDescription) -> float:
    """Angular momentum about the CoM per rad/s of pelvis pitch, both soles and the CoM held still, kg m^2.

    The pelvis turns about the lateral axis while the legs keep both soles in place and the base
    translates so that the CoM does not move: what a pitching trunk stores, the whole robot
    moving as the whole-body controller would make it (about 1.0 on the humanoid, whose 20 kg body
    has its CoM 0.22 m above the hips).
    """
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, model, context = nominal_model(robot)
    world = plant.world_frame()
    rows = [
        plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, plant.GetFrameByName(f.sole_frame, model), np.zeros(3), world, world
        )
        for f in robot.feet.values()
    ]
    rows.append(plant.CalcJacobianCenterOfMassTranslationalVelocity(context, JacobianWrtVariable.kV, world, world))
    jac = np.vstack(rows)
    omega = np.array([0.0, 1.0, 0.0])  # the floating base's velocities start with its angular velocity
    v = np.zeros(plant.num_velocities())
    v[:3] = omega
    v[3:] = np.linalg.lstsq(jac[:, 3:], -jac[:, :3] @ omega, rcond=None)[0]
    plant.SetVelocities(context, model, v)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    return float(plant.CalcSpatialMomentumInWorldAboutPoint(context, [model], com).rotational()[1])


def legs_momentum(gains: dict, yaw: np.ndarray, com_vel: np.ndarray, foot_vel: dict) -> np.ndarray:
    """(n, 3) angular momentum about the CoM from CoM velocities (n, 3) and sole velocities (n, 3) per side.

    ``yaw`` (n,) is the base heading; the gains act in the base frame.
    """
    c, s = np.cos(yaw), np.sin(yaw)

    def to_local(v):
        return np.stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]], axis=1)

    sides = list(gains)
    g_sum = sum(gains[side][1] for side in sides)
    local = {side: to_local(foot_vel[side]) for side in sides}
    rhs = to_local(com_vel) - sum(local[side] @ gains[side][1].T for side in sides)
    base = rhs @ np.linalg.inv(np.eye(3) - g_sum).T
    h = sum((local[side] - base) @ gains[side][0].T for side in sides)
    return np.stack([c * h[:, 0] - s * h[:, 1], s * h[:, 0] + c * h[:, 1], h[:, 2]], axis=1)


def zmp_shift_m(l_dot: np.ndarray, mass_kg: float, gravity: float = GRAVITY_MPS2) -> np.ndarray:
    """(n, 2) shift of the multibody ZMP from the LIPM ZMP caused by an angular-momentum rate (n, 3)."""
    l_dot = np.atleast_2d(l_dot)
    return np.stack([-l_dot[:, 1], l_dot[:, 0]], axis=1) / (mass_kg * gravity)
