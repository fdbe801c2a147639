"""A run's settings beyond planning: the ground, the simulation and a push, and the whole tree :class:`RunConfig`.

(No ``from __future__ import annotations`` here: pydrake's ``yaml_load_typed`` needs the fields' real types.)
"""

import dataclasses
import typing

from drake_lipm.config import PlanningConfig, field_names, requirer, validate_common, validate_planning


@dataclasses.dataclass
class GroundConfig:
    """The simulated ground: a flat half-space at z = 0."""

    mu: float = 0.5
    """Friction coefficient of the ground; it is given to the foot contact geometry too."""


@dataclasses.dataclass
class SimConfig:
    """The MultibodyPlant simulation."""

    time_step_s: float = 0.001
    """Discrete step of the plant."""
    duration_s: typing.Optional[float] = None
    """Simulated time; None lets the scenario derive it (for example from the footstep plan)."""
    contact_approximation: typing.Optional[str] = None
    """Drake's discrete contact approximation: ``tamsi``, ``lagged``, ``sap`` or ``similar``. Null (the default)
    chooses ``tamsi``, or ``lagged`` under ``controller.kind=ikpd``, whose implicit joint servos only the SAP-family
    approximations integrate (:func:`contact_approximation`; the measurements behind the choice are in
    docs/performance.md)."""
    penetration_allowance_m: float = 0.0005
    """Drake's point-contact penetration allowance, which sets the contact stiffness."""
    progress_interval_s: float = 1.0
    """Simulated time between two progress lines on stderr."""
    foot_contact: str = "model"
    """``model`` (the sidecar's feet) or ``point``: a sole robot on one contact sphere at each sole centre, walked
    by the point-foot controller (no CoP, no ankle torque on the ground)."""
    point_foot_radius_m: float = 0.01
    """The contact spheres' radius under ``sim.foot_contact=point``."""


@dataclasses.dataclass
class PushConfig:
    """An external push on the pelvis (the base body), constant over its duration."""

    force_N: float = 0.0
    """Magnitude of the horizontal force (0: no push)."""
    force_per_weight: typing.Optional[float] = None
    """The magnitude as a fraction of the robot's weight m g instead (null: use ``force_N``): the same push for
    robots of any mass (0.182 is 100 N on Kajita's 56 kg humanoid)."""
    direction_rad: float = 0.0
    """Direction of the force in the world xy plane (0: +x, pi/2: +y)."""
    start_s: float = 1.0
    """Time at which the push starts."""
    duration_s: float = 0.2
    """How long the push lasts."""


@dataclasses.dataclass
class RunConfig(PlanningConfig):
    """Everything one run needs besides the scenario and robot names: planning, ground, simulation, push."""

    ground: GroundConfig = dataclasses.field(default_factory=GroundConfig)
    sim: SimConfig = dataclasses.field(default_factory=SimConfig)
    push: PushConfig = dataclasses.field(default_factory=PushConfig)


RUN_CHOICES = {
    "sim.contact_approximation": ("tamsi", "lagged", "sap", "similar", None),
    "sim.foot_contact": ("model", "point"),
}


def contact_approximation(config: RunConfig) -> str:
    """The discrete contact approximation the plant uses: ``sim.contact_approximation``, or its default.

    The default is TAMSI: on the humanoid's walks it steps in half of Lagged's time, with the same slip (within
    0.1 mm a stance on forward, circle and push; docs/performance.md). Under ``controller.kind=ikpd`` it is
    Lagged, because the plant's implicit PD servos (``servo_kp``, ``servo_kd``) need a SAP-family approximation.
    """
    chosen = config.sim.contact_approximation
    if chosen is not None:
        return chosen
    return "lagged" if config.controller.kind == "ikpd" else "tamsi"


def validate_config(config: RunConfig) -> None:
    """Raise :class:`~drake_lipm.errors.ConfigError` naming the first key whose value is out of range."""
    validate_planning(config)
    run_keys = [k for k in field_names(RunConfig) if k.split(".")[0] in ("ground", "sim", "push")]
    validate_common(config, run_keys, RUN_CHOICES)
    require = requirer(config)
    s, u = config.sim, config.push
    require("ground.mu", config.ground.mu > 0.0, "mu must be > 0")
    require("sim.time_step_s", 1e-5 <= s.time_step_s <= 0.01, "must be in [1e-5, 0.01] s")
    require("sim.duration_s", s.duration_s is None or s.duration_s > 0.0, "must be > 0 s")
    require("sim.penetration_allowance_m", s.penetration_allowance_m > 0.0, "must be > 0 m")
    require("sim.progress_interval_s", s.progress_interval_s > 0.0, "must be > 0 s")
    require(
        "sim.contact_approximation",
        not (s.contact_approximation == "tamsi" and config.controller.kind == "ikpd"),
        "tamsi cannot integrate controller.kind=ikpd's implicit joint servos: use lagged, similar or sap",
    )
    require("sim.point_foot_radius_m", 0.001 <= s.point_foot_radius_m <= 0.05, "must be in [0.001, 0.05] m")
    require("push.force_N", u.force_N >= 0.0, "must be >= 0 N (set the direction with push.direction_rad)")
    require(
        "push.force_per_weight",
        u.force_per_weight is None or 0.0 <= u.force_per_weight <= 10.0,
        "must be in [0, 10] (a fraction of the robot's weight), or null",
    )
    require(
        "push.force_N",
        u.force_per_weight is None or u.force_N == 0.0,
        "give the push as force_N or as force_per_weight, not both (set the other to 0 / null)",
    )
    require("push.start_s", u.start_s >= 0.0, "must be >= 0 s")
    require("push.duration_s", u.duration_s >= 0.0, "must be >= 0 s")


def robot_for_run(robot, config: RunConfig):
    """The robot as this run simulates it: on point contacts under ``sim.foot_contact=point``."""
    from drake_lipm.robot.description import as_point_feet

    if config.sim.foot_contact == "point":
        return as_point_feet(robot, config.sim.point_foot_radius_m)
    return robot
