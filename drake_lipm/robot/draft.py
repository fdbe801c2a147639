"""Draft a sidecar for a URDF biped (``drake-lipm robot init``), and check a sidecar against its URDF.

Drafting reads the URDF into a MultibodyPlant with its collision geometry and decides, for a robot with a
floating base and two legs of six moving joints:

* the feet: the end bodies of the two leg chains (with the bodies welded to them); left is the one with the
  larger y in the zero posture;
* the soles: each foot's lowest collision points in the zero posture (sphere bottoms, box corners,
  cylinder rims), whose bounding rectangle is the sole and whose extreme points are the contact points;
  the foot's frame must be level there (the sole frame is a translation of it);
* the knees: in each leg, the middle one of the joints whose axis is along y (pitch); none for a leg
  without three pitch joints (a telescopic leg);
* the nominal posture: the knees bent by ``DRAFT_KNEE_RAD`` (within their limits), the soles flat on z = 0
  at the zero posture's hip spacing, the pelvis upright, the CoM over the soles' centre, the rest as close
  to zero as inverse kinematics allows (pydrake ``InverseKinematics``);
* the nominal CoM height and step width in that posture.

Every decision is written into the sidecar's ``choices`` with its reason, to be reviewed (docs/robots.md).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from drake_lipm.errors import RobotModelError

DRAFT_KNEE_RAD = 0.6
"""Knee bend of the drafted posture, rad (the humanoid's is 0.62): bent well away from the singular straight leg."""
LOWEST_TOLERANCE_M = 1e-3
"""Collision points within this of a foot's lowest point are sole points."""
PITCH_AXIS_COS = 0.9
"""A joint is a pitch joint when its axis is within about 25 degrees of y in the zero posture."""
CYLINDER_RIM_POINTS = 16


@dataclasses.dataclass
class Leg:
    """One leg as drafting sees it."""

    side: str
    foot_body: str
    joints: list
    """The chain's moving joints, base to foot."""
    knee: str | None


def _load(urdf: Path):
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    try:
        (model,) = Parser(plant).AddModels(str(urdf))
    except Exception as err:  # Drake raises RuntimeError/ValueError with long texts
        text = str(err).strip().splitlines()
        raise RobotModelError(f"model file {urdf} does not parse: {text[0] if text else type(err).__name__}") from err
    plant.Finalize()
    diagram = builder.Build()
    return diagram, plant, scene_graph, model


def _legs(plant, model) -> tuple:
    """(base body name, [Leg, Leg]) from the kinematic tree; RobotModelError unless two 6-joint legs."""
    bases = list(plant.GetFloatingBaseBodies())
    if len(bases) != 1:
        raise RobotModelError(f"robot init needs one free root link (a floating base); found {len(bases)}")
    base = plant.get_body(bases[0])
    children = {}
    for index in plant.GetJointIndices(model):
        joint = plant.get_joint(index)
        if joint.parent_body().index() == plant.world_body().index():
            continue
        children.setdefault(joint.parent_body().index(), []).append(joint)

    def chains(body, moving):
        """Each path to a leaf: (the moving joints on it, the last body reached by a moving joint)."""
        below = children.get(body.index(), [])
        if not below:
            return [(moving, moving[-1].child_body() if moving else body)]
        out = []
        for joint in below:
            step = [joint] if joint.num_velocities() > 0 else []
            for path, end in chains(joint.child_body(), moving + step):
                out.append((path, end))
        return out

    limbs = {}
    for path, end in chains(base, []):
        if path:
            limbs.setdefault(end.index(), path)
    if len(limbs) != 2 or any(len(p) != 6 for p in limbs.values()):
        sizes = sorted(len(p) for p in limbs.values())
        raise RobotModelError(
            f"robot init drafts bipeds with two legs of six moving joints; this URDF has {len(limbs)} limbs with "
            f"{sizes} moving joints (a waist or arms: write the sidecar by hand, docs/robots.md)"
        )
    return base, limbs


def _foot_points(plant, scene_graph, context, body) -> np.ndarray:
    """(n, 3) candidate lowest points of the collision geometry of ``body`` and the bodies welded to it, world frame."""
    from pydrake.geometry import Box, Capsule, Cylinder, Sphere

    inspector = scene_graph.model_inspector()
    bodies = [body] + [b for b in plant.GetBodiesWeldedTo(body) if b.index() != body.index()]
    points = []
    for b in bodies:
        if b.index() == plant.world_body().index():
            continue
        X_WB = plant.EvalBodyPoseInWorld(context, b)
        for geometry in plant.GetCollisionGeometriesForBody(b):
            X_WG = X_WB @ inspector.GetPoseInFrame(geometry)
            shape = inspector.GetShape(geometry)
            local = []
            if isinstance(shape, Sphere):
                center = X_WG.translation()
                points.append(center - [0.0, 0.0, shape.radius()])
                continue
            if isinstance(shape, Box):
                half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
                local = [half * (2 * np.array(s) - 1) for s in np.ndindex(2, 2, 2)]
            elif isinstance(shape, (Cylinder, Capsule)):
                r, h = shape.radius(), shape.length()
                angles = np.linspace(0.0, 2 * np.pi, CYLINDER_RIM_POINTS, endpoint=False)
                for z in (-h / 2, h / 2):
                    local += [np.array([r * np.cos(a), r * np.sin(a), z]) for a in angles]
                if isinstance(shape, Capsule):  # the end spheres' lowest points, whatever the axis
                    for z in (-h / 2, h / 2):
                        points.append(X_WG.multiply(np.array([0.0, 0.0, z])) - [0.0, 0.0, r])
                    local = []
            else:
                raise RobotModelError(
                    f"robot init reads spheres, boxes, cylinders and capsules on the feet; {b.name()} has a "
                    f"{type(shape).__name__}"
                )
            points += [X_WG.multiply(p) for p in local]
    if not points:
        raise RobotModelError(f"foot {body.name()} has no collision geometry: it could not touch the ground")
    return np.array(points)


def _sole(plant, scene_graph, context, body) -> dict:
    """Sole offset (foot frame), rectangle and contact points (sole frame) of a foot in the zero posture."""
    X_WF = plant.EvalBodyPoseInWorld(context, body)
    if not np.allclose(X_WF.rotation().matrix(), np.eye(3), atol=1e-6):
        raise RobotModelError(
            f"foot {body.name()}'s frame is not level in the zero posture: write its sole_offset_m by hand "
            "(the sole frame is a translation of the foot frame, docs/robots.md)"
        )
    world = _foot_points(plant, scene_graph, context, body)
    low = world[world[:, 2] <= world[:, 2].min() + LOWEST_TOLERANCE_M]
    lo, hi = low[:, :2].min(axis=0), low[:, :2].max(axis=0)
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, world[:, 2].min()])
    corners = [np.array([sx, sy]) for sx in (hi[0], lo[0]) for sy in (hi[1], lo[1])]
    contacts = []
    for corner in corners:  # the sole points nearest the rectangle's corners (one each, no repeats)
        nearest = low[np.argmin(np.linalg.norm(low[:, :2] - corner, axis=1))]
        point = tuple(np.round(nearest - centre, 6).tolist())
        if point not in contacts:
            contacts.append(point)
    if len(contacts) < 3:
        raise RobotModelError(f"foot {body.name()}'s lowest collision points span no sole (found {len(contacts)})")
    contacts = [[x, y, 0.0] for x, y, _ in contacts]
    offset = X_WF.inverse().multiply(centre)
    return {
        "offset": [round(float(v), 6) for v in offset],
        "length": round(float(hi[0] - lo[0]), 6),
        "width": round(float(hi[1] - lo[1]), 6),
        "contacts": contacts,
        "centre_w": centre,
    }


def _knee(plant, context, joints) -> str | None:
    """The middle pitch joint of a leg chain (hip pitch, knee, ankle pitch), or None."""
    from pydrake.multibody.tree import RevoluteJoint

    pitch = []
    for joint in joints:
        if isinstance(joint, RevoluteJoint):
            axis_w = joint.frame_on_child().CalcRotationMatrixInWorld(context).multiply(joint.revolute_axis())
            if abs(axis_w[1]) >= PITCH_AXIS_COS:
                pitch.append(joint)
    return pitch[1].name() if len(pitch) == 3 else None


def _nominal_posture(plant, model, base, legs: list, soles: dict, knee_rad: dict):
    """Generalized positions of the drafted posture (see the module text) and the CoM in it."""
    from pydrake.math import RotationMatrix
    from pydrake.multibody.inverse_kinematics import InverseKinematics
    from pydrake.solvers import Solve

    context = plant.CreateDefaultContext()
    q_zero = plant.GetPositions(context)
    x = float(np.mean([soles[leg.side]["centre_w"][0] for leg in legs]))
    q = q_zero
    for _ in range(8):  # move the soles under the CoM: a fixed point in x
        ik = InverseKinematics(plant, with_joint_limits=True)
        world = plant.world_frame()
        for leg in legs:
            sole = soles[leg.side]
            foot = plant.GetBodyByName(leg.foot_body, model).body_frame()
            target = np.array([x, sole["centre_w"][1], 0.0])
            ik.AddPositionConstraint(foot, sole["offset"], world, target, target)
            ik.AddOrientationConstraint(world, RotationMatrix(), foot, RotationMatrix(), 0.0)
        base_frame = base.body_frame()
        ik.AddOrientationConstraint(world, RotationMatrix(), base_frame, RotationMatrix(), 0.0)
        ik.AddPositionConstraint(base_frame, np.zeros(3), world, [0.0, 0.0, -10.0], [0.0, 0.0, 10.0])
        prog, q_var = ik.get_mutable_prog(), ik.q()
        for name, value in knee_rad.items():
            i = plant.GetJointByName(name, model).position_start()
            prog.AddBoundingBoxConstraint(value, value, q_var[i])
        joints = np.arange(7, plant.num_positions())
        lower, upper = plant.GetPositionLowerLimits()[joints], plant.GetPositionUpperLimits()[joints]
        # toward zero (the URDF's reference posture) where the range allows, else the range's middle
        reference = np.where((lower <= 0.0) & (upper >= 0.0), 0.0, 0.5 * (lower + upper))
        prog.AddQuadraticErrorCost(np.eye(len(joints)), reference, q_var[joints])
        guess = q.copy()
        prog.SetInitialGuess(q_var, guess)
        result = Solve(prog)
        if not result.is_success():
            raise RobotModelError(
                "robot init found no posture with the knees bent, the soles flat on the ground and the pelvis "
                "upright within the joint limits: write nominal_posture by hand (docs/robots.md)"
            )
        q = result.GetSolution(q_var)
        plant.SetPositions(context, q)
        com = plant.CalcCenterOfMassPositionInWorld(context)
        if abs(com[0] - x) < 1e-5:
            break
        x = float(com[0])
    return q, plant.CalcCenterOfMassPositionInWorld(context), context


def draft_sidecar(urdf: Path, out: Path) -> dict:
    """The sidecar mapping drafted for ``urdf`` (see the module text), with ``urdf`` relative to ``out``'s folder."""
    import os

    urdf, out = Path(urdf), Path(out)
    if not urdf.is_file():
        raise RobotModelError(f"model file {urdf} does not exist")
    diagram, plant, scene_graph, model = _load(urdf)
    context = plant.CreateDefaultContext()
    base, limbs = _legs(plant, model)
    legs = []
    for end_index, joints in limbs.items():
        end = plant.get_body(end_index)
        legs.append(Leg("", end.name(), joints, _knee(plant, context, joints)))
    y = [plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(leg.foot_body, model)).translation()[1] for leg in legs]
    if abs(y[0] - y[1]) < 1e-6:
        raise RobotModelError("robot init cannot tell left from right: both feet are at the same y in the zero posture")
    left = int(np.argmax(y))
    legs[left].side, legs[1 - left].side = "left", "right"
    legs.sort(key=lambda leg: leg.side)
    soles = {leg.side: _sole(plant, scene_graph, context, plant.GetBodyByName(leg.foot_body, model)) for leg in legs}
    knee_rad = {}
    for leg in legs:
        if leg.knee is None:
            continue
        joint = plant.GetJointByName(leg.knee, model)
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if upper >= DRAFT_KNEE_RAD / 0.8:
            knee_rad[leg.knee] = DRAFT_KNEE_RAD
        elif lower <= -DRAFT_KNEE_RAD / 0.8:
            knee_rad[leg.knee] = -DRAFT_KNEE_RAD
        else:
            knee_rad[leg.knee] = 0.8 * (upper if upper > -lower else lower)
    q, com, _ = _nominal_posture(plant, model, base, legs, soles, knee_rad)
    posture = {joint.name(): round(float(q[joint.position_start()]), 5) + 0.0 for leg in legs for joint in leg.joints}
    width = abs(soles["left"]["centre_w"][1] - soles["right"]["centre_w"][1])
    left_sole, right_sole = soles["left"], soles["right"]
    sole_length = min(left_sole["length"], right_sole["length"])
    sole_width = min(left_sole["width"], right_sole["width"])
    mass = plant.CalcTotalMass(plant.CreateDefaultContext())
    name = plant.GetModelInstanceName(model)
    data = {
        "robot": name,
        "urdf": os.path.relpath(urdf.resolve(), out.resolve().parent),
        "description": f"{name}: drafted by drake-lipm robot init from {urdf.name} ({mass:.1f} kg)",
        "base_body": base.name(),
        "feet": {leg.side: {"body": leg.foot_body, "sole_offset_m": soles[leg.side]["offset"]} for leg in legs},
        "sole": {"length_m": sole_length, "width_m": sole_width},
        "contact_points_m": left_sole["contacts"],
        "nominal_posture": posture,
        "nominal_com_height_m": round(float(com[2]), 4),
        "nominal_step_width_m": round(float(width), 4),
        "knee_joints": sorted(knee_rad),
        "total_mass_kg": round(float(mass), 3),
        "choices": _choices(legs, knee_rad, left_sole),
    }
    if left_sole["contacts"] != right_sole["contacts"]:
        data["choices"].append(
            {"what": "contact points from the left foot", "why": "the sidecar has one set; the right foot's differ"}
        )
    return data


def _choices(legs, knee_rad, sole) -> list:
    feet = " and ".join(f"{leg.foot_body} ({leg.side})" for leg in legs)
    knees = ", ".join(f"{k} {v:+.3f} rad" for k, v in knee_rad.items()) or "none (no leg has three pitch joints)"
    return [
        {"what": f"feet {feet}", "why": "the end bodies of the two six-joint leg chains; left has the larger y"},
        {
            "what": f"sole {sole['length']} x {sole['width']} m with {len(sole['contacts'])} contact points",
            "why": "the foot's lowest collision points in the zero posture: their bounding rectangle and extremes",
        },
        {
            "what": f"knees {knees}",
            "why": "the middle pitch joint of each leg, bent by robot init's draft bend within the joint's limits",
        },
        {
            "what": "nominal posture by inverse kinematics",
            "why": "soles flat on z = 0 at the zero posture's hip spacing, pelvis upright, CoM over the soles, the "
            "other joints as near zero as the constraints allow: review it with drake-lipm robot check",
        },
    ]


CHECK_COM_TOLERANCE_M = 0.01
"""How far the nominal posture's CoM height may be from the sidecar's ``nominal_com_height_m``."""


def check_sidecar(robot) -> list:
    """Lines describing ``robot`` (a RobotDescription); RobotModelError naming the first inconsistency.

    Checked: the nominal posture within the joint limits, its CoM within ``CHECK_COM_TOLERANCE_M`` of
    ``nominal_com_height_m``, both soles flat on z = 0 (point feet: their spheres touching it), the contact points
    inside the sole rectangle, and the knees bent in the nominal posture.
    """
    from drake_lipm.robot.description import make_model_plant, nominal_positions

    plant, model = make_model_plant(robot)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, nominal_positions(plant, model, robot))
    mass = plant.CalcTotalMass(context)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    lines = [f"robot {robot.name}: {mass:.3f} kg, {plant.num_actuators()} actuators, URDF {robot.urdf_path}"]
    lines.append(f"CoM height {com[2]:.4f} m in the nominal posture (sidecar {robot.nominal_com_height_m:.4f} m)")
    if abs(com[2] - robot.nominal_com_height_m) > CHECK_COM_TOLERANCE_M:
        raise RobotModelError(
            f"{robot.name}: nominal_com_height_m is {robot.nominal_com_height_m:.4f} m but the nominal posture puts "
            f"the CoM at {com[2]:.4f} m"
        )
    if robot.point_feet:
        lines.append(f"point feet of {robot.foot_radius_m:.4f} m radius, step width {robot.nominal_step_width_m:.3f} m")
    else:
        lines.append(
            f"soles {robot.sole_length_m:.3f} x {robot.sole_width_m:.3f} m, {len(robot.contact_points_m)} contact "
            f"points, step width {robot.nominal_step_width_m:.3f} m"
        )
        half = np.array([robot.sole_length_m, robot.sole_width_m]) / 2 + 1e-9
        if np.any(np.abs(robot.contact_points_m[:, :2]) > half):
            raise RobotModelError(f"{robot.name}: a contact point lies outside the sole rectangle")
    for side, foot in robot.feet.items():
        X = plant.GetFrameByName(foot.sole_frame, model).CalcPoseInWorld(context)
        if robot.point_feet:  # a sphere touches the ground whatever its orientation
            if abs(X.translation()[2] - robot.foot_radius_m) > 1e-3:
                raise RobotModelError(
                    f"{robot.name}: the {side} point foot does not touch the ground in the nominal posture "
                    f"(its sphere's bottom at {X.translation()[2] - robot.foot_radius_m:.4f} m)"
                )
            continue
        tilt = float(np.degrees(np.arccos(np.clip(X.rotation().matrix()[2, 2], -1.0, 1.0))))
        if tilt > 0.5 or abs(X.translation()[2]) > 1e-3:
            raise RobotModelError(
                f"{robot.name}: the {side} sole is not flat on the ground in the nominal posture "
                f"(height {X.translation()[2]:.4f} m, tilt {tilt:.2f} deg)"
            )
    for name, value in robot.nominal_posture.items():
        joint = plant.GetJointByName(name, model)
        lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not lo - 1e-9 <= value <= hi + 1e-9:
            raise RobotModelError(f"{robot.name}: nominal_posture {name} = {value} is outside its limits [{lo}, {hi}]")
        margin = min(value - lo, hi - value)
        lines.append(f"  {name:24s} {value:+.4f}  limits [{lo:+.3f}, {hi:+.3f}]  margin {margin:.3f}")
    for name in robot.knee_joints:
        if abs(robot.nominal_posture[name]) < 0.1:
            raise RobotModelError(f"{robot.name}: knee {name} is nearly straight in the nominal posture (singular)")
    return lines


def write_sidecar(urdf: Path, out: Path) -> dict:
    """Draft the sidecar of ``urdf`` and write it to ``out`` (a new file; RobotModelError if it exists)."""
    import os

    import yaml

    out = Path(out)
    if out.exists():
        raise RobotModelError(f"{out} exists: robot init writes a new sidecar (remove it, or choose another --out)")
    if out.parent.exists() and not out.parent.is_dir():
        raise RobotModelError(f"{out.parent} is not a directory")
    data = draft_sidecar(urdf, out)
    text = (
        f"# Robot description sidecar for {data['urdf']}, drafted by `drake-lipm robot init` (docs/robots.md).\n"
        "# Review every entry of `choices`, then run `drake-lipm robot check` on this file.\n"
        + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, out)
    return data
