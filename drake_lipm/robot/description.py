"""Robot descriptions: a URDF and its YAML sidecar in ``urdf/``, loaded into a MultibodyPlant.

The sidecar (``urdf/<robot>.yaml``) names the foot bodies and their sole frames, the foot type, the sole
rectangle and contact points (sole feet), the nominal posture and the nominal CoM height; nothing
robot-specific is hard-coded elsewhere. The base body becomes a quaternion floating base.

Two foot types (``feet.type``): ``sole`` (the default: a flat sole rectangle touching through its corner
points) and ``point`` (one contact sphere of ``feet.radius_m``; the sole frame is the sphere's centre and the
contact is ``radius_m`` below it, whatever the foot's orientation).
"""

from __future__ import annotations

import dataclasses
import os
import weakref
from pathlib import Path

import numpy as np
import yaml

from drake_lipm.errors import RobotModelError, UnknownRobotError

SIDES = ("left", "right")
FOOT_TYPES = ("sole", "point")
REQUIRED_KEYS = (
    "robot",
    "urdf",
    "base_body",
    "feet.left.body",
    "feet.left.sole_offset_m",
    "feet.right.body",
    "feet.right.sole_offset_m",
    "nominal_posture",
    "nominal_com_height_m",
    "nominal_step_width_m",
)
REQUIRED_KEYS_BY_FOOT = {"sole": ("sole.length_m", "sole.width_m", "contact_points_m"), "point": ("feet.radius_m",)}


def urdf_dir() -> Path:
    """The folder of robot models: ``$DRAKE_LIPM_URDF_DIR``, else the robots installed with the package.

    The repository's ``urdf/`` is installed as the package ``drake_lipm.robots`` (pyproject's
    ``package-dir``), so a non-editable ``pip install .`` finds the same robots as a clone.
    """
    env = os.environ.get("DRAKE_LIPM_URDF_DIR")
    if env:
        return Path(env)
    import importlib.util

    try:
        spec = importlib.util.find_spec("drake_lipm.robots")  # a namespace package: its folder, not its files
    except ModuleNotFoundError:
        spec = None
    if spec is not None and spec.submodule_search_locations:
        return Path(list(spec.submodule_search_locations)[0])
    return Path(__file__).resolve().parents[2] / "urdf"  # a source tree that is not installed


def is_sidecar_path(name: str) -> bool:
    """True when ``--robot`` names a sidecar file rather than a robot in :func:`urdf_dir`."""
    return name.endswith((".yaml", ".yml")) or os.sep in name or "/" in name


def list_robots() -> list[str]:
    """Names of the robots whose sidecar and URDF both exist."""
    folder = urdf_dir()
    return sorted(p.stem for p in folder.glob("*.yaml") if (folder / f"{p.stem}.urdf").exists())


@dataclasses.dataclass(frozen=True)
class FootDescription:
    """One foot: its body and the pose of its sole frame (the sole centre, z up) in that body."""

    side: str
    body: str
    sole_offset_m: tuple[float, float, float]

    @property
    def sole_frame(self) -> str:
        """Name of the sole frame that :func:`add_robot` adds to the plant."""
        return f"{self.side}_sole"


@dataclasses.dataclass(frozen=True)
class RobotDescription:
    """What the planner, controller and simulation need to know about a robot."""

    name: str
    urdf_path: Path
    base_body: str
    feet: dict
    """``{"left": FootDescription, "right": FootDescription}``."""
    sole_length_m: float
    sole_width_m: float
    contact_points_m: np.ndarray
    """(4, 3) contact points in the sole frame."""
    nominal_posture: dict
    """Joint name -> position (rad or m)."""
    nominal_com_height_m: float
    nominal_step_width_m: float
    raw: dict
    """The sidecar as read, for keys only some robots have (``total_mass_kg``, ``link_masses_kg``)."""
    knee_joints: tuple = ()
    """Revolute knee joints (sidecar ``knee_joints``, optional): straight, the leg is singular, so the
    whole-body controller keeps them bent by at least ``controller.knee_min_rad``."""
    foot_type: str = "sole"
    """``sole`` or ``point`` (sidecar ``feet.type``; module text)."""
    foot_radius_m: float = 0.0
    """A point foot's contact-sphere radius (its contact is this far below the sole frame); 0 for soles."""
    adds_foot_spheres: bool = False
    """True for sole feet turned into point contacts (:func:`as_point_feet`): the simulation gives each foot a
    contact sphere at its sole centre in place of the model's own foot geometry."""

    @property
    def point_feet(self) -> bool:
        """True for point feet: one contact per foot, no CoP, no ankle torque."""
        return self.foot_type == "point"

    def sole_corners_m(self) -> np.ndarray:
        """(4, 2) corners of the sole rectangle in the sole frame, counter-clockwise."""
        a, b = 0.5 * self.sole_length_m, 0.5 * self.sole_width_m
        return np.array([[a, b], [-a, b], [-a, -b], [a, -b]])


def _lookup(data: dict, dotted: str):
    node = data
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    return node


def load_robot(name: str) -> RobotDescription:
    """Read a robot: a name from :func:`urdf_dir` or the path of a sidecar YAML file.

    The sidecar's ``urdf:`` is relative to the sidecar's folder. Raises :class:`UnknownRobotError` or
    :class:`RobotModelError`.
    """
    if is_sidecar_path(name):
        sidecar = Path(name).expanduser()
        if not sidecar.is_file():
            raise UnknownRobotError(f"robot sidecar {name!r} does not exist")
    else:
        sidecar = urdf_dir() / f"{name}.yaml"
        if not sidecar.exists():
            known = ", ".join(list_robots()) or "none"
            raise UnknownRobotError(f"unknown robot {name!r} (known: {known})")
    folder = sidecar.resolve().parent
    try:
        data = yaml.safe_load(sidecar.read_text())
    except yaml.YAMLError as err:
        raise RobotModelError(f"sidecar {sidecar} does not parse: {err}".replace("\n", " ")) from err
    if not isinstance(data, dict):
        raise RobotModelError(f"sidecar {sidecar} is not a mapping")
    foot_type = data.get("feet", {}).get("type", "sole") if isinstance(data.get("feet"), dict) else "sole"
    if foot_type not in FOOT_TYPES:
        raise RobotModelError(f"sidecar {sidecar}: feet.type must be one of {', '.join(FOOT_TYPES)}, got {foot_type!r}")
    for key in REQUIRED_KEYS + REQUIRED_KEYS_BY_FOOT[foot_type]:
        try:
            _lookup(data, key)
        except KeyError:
            raise RobotModelError(f"sidecar {sidecar} is missing key {key!r}") from None
    urdf_path = folder / data["urdf"]
    if not urdf_path.exists():
        raise RobotModelError(f"sidecar {sidecar} names a URDF that does not exist: {urdf_path}")
    try:
        feet = {
            side: FootDescription(
                side=side,
                body=str(data["feet"][side]["body"]),
                sole_offset_m=tuple(float(v) for v in data["feet"][side]["sole_offset_m"]),
            )
            for side in SIDES
        }
        if foot_type == "point":
            radius = float(data["feet"]["radius_m"])
            points = np.zeros((1, 3))  # the contact, radius_m below the sole frame: placed per tick
            sole_length = sole_width = 0.0
        else:
            radius = 0.0
            points = np.asarray(data["contact_points_m"], dtype=float)
            sole_length, sole_width = float(data["sole"]["length_m"]), float(data["sole"]["width_m"])
        description = RobotDescription(
            name=str(data["robot"]),
            urdf_path=urdf_path,
            base_body=str(data["base_body"]),
            feet=feet,
            sole_length_m=sole_length,
            sole_width_m=sole_width,
            contact_points_m=points,
            nominal_posture={str(k): float(v) for k, v in data["nominal_posture"].items()},
            nominal_com_height_m=float(data["nominal_com_height_m"]),
            nominal_step_width_m=float(data["nominal_step_width_m"]),
            raw=data,
            knee_joints=tuple(str(name) for name in data.get("knee_joints", [])),
            foot_type=foot_type,
            foot_radius_m=radius,
        )
    except (TypeError, ValueError, AttributeError) as err:
        raise RobotModelError(f"sidecar {sidecar} has a malformed value: {err}") from err
    if foot_type == "point" and not radius > 0.0:
        raise RobotModelError(f"sidecar {sidecar}: feet.radius_m must be positive")
    if foot_type == "sole" and (points.ndim != 2 or points.shape[1] != 3 or len(points) < 3):
        raise RobotModelError(f"sidecar {sidecar}: contact_points_m must be a list of at least 3 points [x, y, z]")
    for foot in feet.values():
        if len(foot.sole_offset_m) != 3:
            raise RobotModelError(f"sidecar {sidecar}: feet.{foot.side}.sole_offset_m must have 3 numbers")
    unknown = [name for name in description.knee_joints if name not in description.nominal_posture]
    if unknown:
        raise RobotModelError(f"sidecar {sidecar}: knee_joints {unknown} are not joints of nominal_posture")
    soles_bad = foot_type == "sole" and (description.sole_length_m <= 0 or description.sole_width_m <= 0)
    if description.nominal_com_height_m <= 0 or soles_bad:
        raise RobotModelError(f"sidecar {sidecar}: heights and sole sizes must be positive")
    return description


def as_point_feet(robot: RobotDescription, radius_m: float) -> RobotDescription:
    """The same robot on point contacts at its sole centres: spheres of ``radius_m`` touching the sole plane.

    The sole frames move up by the radius to the spheres' centres (a point foot's convention, module text); the
    simulation replaces the feet's contact geometry (:attr:`RobotDescription.adds_foot_spheres`). A robot that
    already has point feet is returned as it is.
    """
    if robot.point_feet:
        return robot
    if not radius_m > 0.0:
        raise RobotModelError(f"{robot.name}: a point contact's radius must be positive, got {radius_m!r}")
    feet = {}
    for side, f in robot.feet.items():
        x, y, z = f.sole_offset_m
        feet[side] = dataclasses.replace(f, sole_offset_m=(x, y, z + radius_m))
    return dataclasses.replace(
        robot,
        feet=feet,
        contact_points_m=np.zeros((1, 3)),
        foot_type="point",
        foot_radius_m=float(radius_m),
        adds_foot_spheres=True,
    )


def add_robot(plant, robot: RobotDescription):
    """Parse the robot's URDF into ``plant`` (not yet finalized) and add its sole frames.

    Returns the model instance. Raises :class:`RobotModelError` when the URDF does not parse or
    names no body the sidecar asks for.
    """
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.tree import FixedOffsetFrame

    parser = Parser(plant)
    try:
        (model,) = parser.AddModels(str(robot.urdf_path))
    except Exception as err:  # Drake raises RuntimeError/ValueError with long texts
        first_line = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise RobotModelError(f"model file {robot.urdf_path} does not parse: {first_line}") from err
    for body_name in [robot.base_body] + [f.body for f in robot.feet.values()]:
        if not plant.HasBodyNamed(body_name, model):
            raise RobotModelError(f"model file {robot.urdf_path} has no body {body_name!r} named in its sidecar")
    for foot in robot.feet.values():
        body = plant.GetBodyByName(foot.body, model)
        plant.AddFrame(FixedOffsetFrame(foot.sole_frame, body.body_frame(), RigidTransform(list(foot.sole_offset_m))))
    for joint_name in robot.nominal_posture:
        if not plant.HasJointNamed(joint_name, model):
            raise RobotModelError(f"sidecar of {robot.name} names joint {joint_name!r}, which the URDF lacks")
    efforts, transmissions = _urdf_actuation(robot.urdf_path)
    if transmissions == 0:
        _add_actuators(plant, model, robot, efforts)
    return model


def _urdf_actuation(urdf_path: Path) -> tuple:
    """(joint name -> the ``effort`` of its URDF ``<limit>`` in N m or N, or None; number of ``<transmission>``)."""
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.parse(urdf_path).getroot()
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        effort = None if limit is None else limit.get("effort")
        limits[joint.get("name")] = float(effort) if effort is not None else None
    return limits, len(root.findall("transmission"))


def _add_actuators(plant, model, robot: RobotDescription, efforts: dict) -> None:
    """One actuator per moving joint, limited by the joint's URDF effort (a URDF without ``<transmission>``)."""
    for index in plant.GetJointIndices(model):
        joint = plant.get_joint(index)
        if joint.num_velocities() != 1:  # the floating base (added at Finalize) and fixed joints
            continue
        effort = efforts.get(joint.name())
        if effort is None or effort <= 0.0:
            raise RobotModelError(
                f"model file {robot.urdf_path}: joint {joint.name()!r} has no <transmission> and no positive "
                "effort limit (<limit effort=...>), so its actuator's torque limit is unknown"
            )
        plant.AddJointActuator(f"{joint.name()}_actuator", joint, effort)


BIPED_VELOCITIES = {"sole": (18,), "point": (12, 18)}
"""Velocities per foot type: a floating base (6) and two legs of 6 joints on soles; on point feet legs of 3
(hip roll, hip pitch, knee: Razavi et al.'s biped) or of 6."""
_MODEL_PLANTS: dict = {}
"""id(robot description) -> (plant, model): one model plant per description, while the description lives."""


def make_model_plant(robot: RobotDescription):
    """(plant, model): the finalized, continuous MultibodyPlant of the robot alone, for a controller or analysis.

    Built once per robot description and shared by everything of a run that reads the model (planner,
    controller, logger, momentum and reach models), each with a context of its own: a finalized plant does
    not change. The entry goes when the description is freed.
    """
    key = id(robot)
    if key in _MODEL_PLANTS:
        return _MODEL_PLANTS[key]
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    model = add_robot(plant, robot)
    plant.Finalize()
    allowed = BIPED_VELOCITIES[robot.foot_type]
    if plant.num_velocities() not in allowed:
        legs = "6-DOF legs" if robot.foot_type == "sole" else "3- or 6-DOF legs"
        raise RobotModelError(
            f"{robot.name}: drake-lipm walks bipeds on {robot.foot_type} feet with two {legs} on a floating base "
            f"({' or '.join(map(str, allowed))} velocities); this model has {plant.num_velocities()} (a waist, arms "
            "or more joints are not supported yet)"
        )
    _MODEL_PLANTS[key] = (plant, model)
    weakref.finalize(robot, _MODEL_PLANTS.pop, key, None)
    return plant, model


def knee_of_each_leg(plant, model, robot: RobotDescription) -> dict:
    """Side -> the knee joint (sidecar ``knee_joints``) whose motion moves that side's foot, for each leg with one."""
    out = {}
    for name in robot.knee_joints:
        joint = plant.GetJointByName(name, model)
        below = {int(b) for b in plant.GetBodiesKinematicallyAffectedBy([joint.index()])}
        for side, foot in robot.feet.items():
            if int(plant.GetBodyByName(foot.body, model).index()) in below:
                out[side] = joint
    return out


def nominal_positions(plant, model, robot: RobotDescription, xy_yaw=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Generalized positions of the nominal posture with both soles flat on z = 0 (point feet: touching it).

    ``xy_yaw`` places the point midway between the soles at (x, y) with the given heading.
    """
    from pydrake.math import RigidTransform, RollPitchYaw

    context = plant.CreateDefaultContext()
    q = plant.GetPositions(context)
    for joint_name, value in robot.nominal_posture.items():
        q[plant.GetJointByName(joint_name, model).position_start()] = value
    plant.SetPositions(context, q)
    base = plant.GetBodyByName(robot.base_body, model)
    plant.SetFreeBodyPose(context, base, RigidTransform())
    soles = [plant.GetFrameByName(f.sole_frame, model).CalcPoseInWorld(context) for f in robot.feet.values()]
    mid = 0.5 * (soles[0].translation() + soles[1].translation())
    x, y, yaw = xy_yaw
    lift = robot.foot_radius_m  # a point foot's sole frame is its sphere's centre, radius_m above the ground
    X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, yaw), [x, y, lift]) @ RigidTransform(-mid)
    plant.SetFreeBodyPose(context, base, X_WB)
    return plant.GetPositions(context, model).copy()
