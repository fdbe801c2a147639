"""Write urdf/razavi_biped.urdf, the 9-DOF point-foot biped of Razavi et al. §III (``python urdf/generate.py`` runs it).

A simplified ATRIAS (the paper's Figs. 2-4): a torso with three rotations (the floating base) and two legs of hip
roll, hip pitch and knee (q1..q6), each ending in a point foot (one small contact sphere). Both hip-roll axes pass
through the hip point H, the middle of the torso's hip line; the roll link carries the hip-pitch joint W/2 to the
side, so the leg's plane stays perpendicular to that offset and ||r_H||^2 = L1^2 + L2^2 + W^2/4 + 2 L1 L2 cos(q3)
(eq. 19) for every hip angle. The knee angle is 0 with the leg straight. Every number and its reason is recorded
in ``razavi_biped.yaml``.
"""

from __future__ import annotations

import math

from generate import HERE, _box_collision, _box_inertia, _header, _link, _rod_inertia, _three_joint_leg

R = dict(
    thigh=0.45,  # L1
    shank=0.45,  # L2
    hip_width=0.20,  # W
    m_torso=44.0,
    torso_com_z=0.15,
    torso_size=(0.30, 0.34, 0.50),
    m_hip=1.0,
    m_thigh=2.2,
    m_shank=0.9,
    m_foot=0.1,
    foot_radius=0.01,
    knee=0.6,  # the nominal (standing) knee bend, rad
    mu=0.5,
)
R_LIMITS = dict(hip_roll=(-0.6, 0.6, 250), hip_pitch=(-1.6, 1.2, 250), knee=(0.0, 2.2, 250))


def _point_foot(name, mass, radius, mu):
    """A point foot: a light link whose one collision sphere is the contact (its centre is the link origin)."""
    return _link(
        name,
        mass,
        (0, 0, 0),
        _box_inertia(mass, 0.02, 0.02, 0.02),
        '    <collision name="point_foot">\n'
        f'      <geometry><sphere radius="{radius}"/></geometry>\n'
        "      <drake:proximity_properties>\n"
        f'        <drake:mu_dynamic value="{mu}"/>\n        <drake:mu_static value="{mu}"/>\n'
        "      </drake:proximity_properties>\n"
        "    </collision>\n",
    )


def razavi_hip_height(knee: float) -> float:
    """Height of the hip point H above the foot centres with both legs in the nominal posture (eq. 19)."""
    l1, l2 = R["thigh"], R["shank"]
    return math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(knee))


def razavi_com_height(knee: float) -> float:
    """Whole-robot CoM height above the ground in the nominal posture (legs vertical, hip pitch -knee/2)."""
    hip = razavi_hip_height(knee) + R["foot_radius"]
    c = math.cos(knee / 2.0)
    parts = [(R["m_torso"], hip + R["torso_com_z"])]
    for _ in range(2):
        parts += [
            (R["m_hip"], hip),
            (R["m_thigh"], hip - 0.5 * R["thigh"] * c),
            (R["m_shank"], R["foot_radius"] + 0.5 * R["shank"] * c),
            (R["m_foot"], R["foot_radius"]),
        ]
    return sum(m * z for m, z in parts) / sum(m for m, _ in parts)


def write_razavi():
    out = _header("razavi_biped")
    sx, sy, sz = R["torso_size"]
    out += _link(
        "torso",
        R["m_torso"],
        (0, 0, R["torso_com_z"]),
        _box_inertia(R["m_torso"], sx, sy, sz),
        _box_collision((sx, sy, sz), (0, 0, 0.08 + sz / 2)),
    )
    for side, sgn in (("l", 1), ("r", -1)):
        out += _link(
            f"{side}_hip", R["m_hip"], (0, sgn * R["hip_width"] / 2, 0), _box_inertia(R["m_hip"], 0.06, 0.06, 0.06)
        )
        out += _link(
            f"{side}_thigh", R["m_thigh"], (0, 0, -R["thigh"] / 2), _rod_inertia(R["m_thigh"], R["thigh"], 0.04)
        )
        out += _link(
            f"{side}_shank", R["m_shank"], (0, 0, -R["shank"] / 2), _rod_inertia(R["m_shank"], R["shank"], 0.025)
        )
        out += _point_foot(f"{side}_foot", R["m_foot"], R["foot_radius"], R["mu"])
        out += _three_joint_leg(
            side, "torso", (0, 0, 0), (0, sgn * R["hip_width"] / 2, 0), R["thigh"], R["shank"], R_LIMITS, 15.0
        )
    out += "</robot>\n"
    (HERE / "razavi_biped.urdf").write_text(out)
    knee = R["knee"]
    print(
        f"razavi_biped: hip height {razavi_hip_height(knee) + R['foot_radius']:.6f} m, "
        f"CoM height {razavi_com_height(knee):.6f} m at knee {knee} rad"
    )


if __name__ == "__main__":
    write_razavi()
