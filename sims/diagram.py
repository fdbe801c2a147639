"""The simulation diagram: MultibodyPlant + ground, controller, optional push, and the metrics logger."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
    Role,
    RoleAssign,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    ExternallyAppliedSpatialForce,
    MultibodyPlantConfig,
)
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from drake_lipm.lifetime import release_diagram, weak_callback
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.robot.description import RobotDescription, add_robot
from sims.settings import PushConfig, RunConfig, contact_approximation


@dataclasses.dataclass
class Simulation:
    """The parts of a built simulation a runner needs."""

    diagram: object
    plant: object
    model: object
    controller: object
    planner: object
    logger: object
    q0: np.ndarray

    def release(self) -> None:
        """Let Python free this simulation once the caller drops it (:func:`drake_lipm.lifetime.release_diagram`).

        Without it every run's diagram (its plants, the controller, the logger's records) stays in
        memory until the process ends, so a parameter sweep in one process grows without bound.
        :func:`sims.run.run_scenario` calls it when the loop ends.
        """
        release_diagram(self.diagram)


def add_sim_plant(builder, robot: RobotDescription, config: RunConfig):
    """The simulated plant: the robot, a flat ground, friction ``ground.mu`` on the ground and the feet."""
    # Drake warns that a half space takes no part in deformable contact; we use none.
    logging.getLogger("drake").setLevel(logging.ERROR)
    plant_config = MultibodyPlantConfig(
        time_step=config.sim.time_step_s,
        contact_model="point",
        discrete_contact_approximation=contact_approximation(config),
        penetration_allowance=config.sim.penetration_allowance_m,
    )
    plant, scene_graph = AddMultibodyPlant(plant_config, builder)
    model = add_robot(plant, robot)
    mu = config.ground.mu
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "ground", CoulombFriction(mu, mu)
    )
    if config.controller.kind == "ikpd":  # the joints' servos: the plant's own PD, implicit in its step
        from pydrake.multibody.tree import PdControllerGains

        for index in plant.GetJointActuatorIndices():  # (by model instance only after Finalize)
            if plant.get_joint_actuator(index).model_instance() == model:
                gains = PdControllerGains(p=config.controller.servo_kp, d=config.controller.servo_kd)
                plant.get_mutable_joint_actuator(index).set_controller_gains(gains)
    spheres = set()
    if robot.adds_foot_spheres:  # point contacts at the sole centres (sim.foot_contact=point)
        for side, foot in robot.feet.items():
            body = plant.GetBodyByName(foot.body, model)
            spheres.add(
                plant.RegisterCollisionGeometry(
                    body,
                    RigidTransform(list(foot.sole_offset_m)),
                    Sphere(robot.foot_radius_m),
                    f"{side}_point_contact",
                    CoulombFriction(mu, mu),
                )
            )
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    if robot.adds_foot_spheres:  # the feet touch the ground only through their spheres
        for foot in robot.feet.values():
            for geometry in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(foot.body, model)):
                if geometry not in spheres:
                    scene_graph.RemoveRole(plant.get_source_id(), geometry, Role.kProximity)
    robot_geometries = []
    for body_index in plant.GetBodyIndices(model):
        robot_geometries += plant.GetCollisionGeometriesForBody(plant.get_body(body_index))
    foot_bodies = {plant.GetBodyByName(f.body, model).index() for f in robot.feet.values()}
    for body_index in foot_bodies:
        for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
            if inspector.GetProximityProperties(geometry) is None:  # a replaced foot geometry
                continue
            props = ProximityProperties(inspector.GetProximityProperties(geometry))
            props.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
            scene_graph.AssignRole(plant.get_source_id(), geometry, props, RoleAssign.kReplace)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(robot_geometries))
    )
    assert inspector.NumGeometriesWithRole(Role.kProximity) > 0
    return plant, scene_graph, model


def push_force_N(push: PushConfig, mass_kg: float) -> float:
    """The push's magnitude: ``push.force_N``, or ``push.force_per_weight`` times the robot's weight when set."""
    if push.force_per_weight is not None:
        return push.force_per_weight * mass_kg * GRAVITY_MPS2
    return push.force_N


class PelvisPush(LeafSystem):
    """A constant horizontal force on the base body during [start, start + duration). Output port ``push``."""

    def __init__(self, plant, body_index, push: PushConfig, force_N: float):
        super().__init__()
        self._body_index = body_index
        self._push = push
        self._force_N = force_N
        force = force_N * np.array([np.cos(push.direction_rad), np.sin(push.direction_rad), 0.0])
        self._active = ExternallyAppliedSpatialForce()
        self._active.body_index = body_index
        self._active.p_BoBq_B = np.zeros(3)
        self._active.F_Bq_W = SpatialForce(np.zeros(3), force)
        self.DeclareAbstractOutputPort(
            "push", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), weak_callback(self._calc)
        )

    def _calc(self, context, output):
        t = context.get_time()
        on = self._force_N > 0.0 and self._push.start_s <= t < self._push.start_s + self._push.duration_s
        output.set_value([self._active] if on else [])


def build_simulation(robot: RobotDescription, config: RunConfig, make_controller, make_logger) -> Simulation:
    """Assemble plant, controller and logger.

    ``make_controller(builder, plant, model)`` adds and connects the planner and controller and
    returns (controller, planner); ``make_logger(builder, plant, model, controller, planner)`` adds
    the logger.
    """
    from drake_lipm.robot.description import nominal_positions

    builder = DiagramBuilder()
    plant, _, model = add_sim_plant(builder, robot, config)
    controller, planner = make_controller(builder, plant, model)
    force_N = push_force_N(config.push, plant.CalcTotalMass(plant.CreateDefaultContext()))
    if force_N > 0.0:  # a Python output port the plant evaluates every step: only when needed
        base = plant.GetBodyByName(robot.base_body, model)
        push = builder.AddSystem(PelvisPush(plant, base.index(), config.push, force_N))
        push.set_name("push")
        builder.Connect(push.get_output_port(), plant.get_applied_spatial_force_input_port())
    logger = make_logger(builder, plant, model, controller, planner)
    diagram = builder.Build()
    q0 = planner.initial_positions()
    q0 = nominal_positions(plant, model, robot) if q0 is None else q0.copy()
    if robot.point_feet:  # Drake's point contact sinks by about the penetration allowance under the weight: start there
        q0[6] -= config.sim.penetration_allowance_m  # (without it the first ms loads the sphere from nothing, sideways)
    return Simulation(diagram, plant, model, controller, planner, logger, q0)
