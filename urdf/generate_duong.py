"""Write urdf/duong_biped.urdf, the small 7-DOF biped of Duong & Tran (``python urdf/generate.py`` runs it).

Table 1 gives the links (l1 ... l6) and some masses; the text puts each part's mass at a joint: part 1 (the
stance shank, l1) at joint 1 (its tip), part 2 (the thigh, l2) at joint 2 (its knee), part 3 and the hip bar
(part 6, l6 wide) at joint 4 (the middle of the hip bar), part 4 (the swing thigh, l4) at joint 6 (its knee),
part 5 (the swing shank, l5) at joint 7 (its tip), and part 7, a homogeneous body, l3 above joint 4. The missing
masses follow from the stated sums: each leg 1.5 kg (m2 = m4 = 1.0), the body 4.3 kg (m3 = 1.0).

The model: the body (parts 3, 6 and 7, one rigid link) is the floating base; each leg hangs from an end of the
hip bar by a hip roll (the paper's declination theta_r or theta_l), a hip pitch and a knee, and ends in a point
foot (one small contact sphere). With the body upright (theta_3 = 0) the paper's 7 angles are the body's
pitch, theta_1 ... theta_5 (absolute, from the vertical) and the two declinations; the 6 joints are relative
(``drake_lipm.lipm.duong.joint_positions``). Every number and its reason is recorded in ``duong_biped.yaml``.
Lengths in m, masses in kg; the product's frame is x forward, y left, z up (the paper's y is up).
"""

from __future__ import annotations

import math

from generate import HERE, _box_inertia, _foot_collisions, _header, _inertial, _joint, _rod_inertia, _three_joint_leg

D = dict(
    l1=0.175,  # stance shank (tip to knee)
    l2=0.165,  # stance thigh (knee to hip)
    l3=0.12,  # body CoM above the hip bar's middle
    l4=0.165,  # swing thigh
    l5=0.175,  # swing shank
    l6=0.10,  # hip bar: the hips' spacing
    m_tip=0.5,  # m1 = m5: each shank's mass, at its tip
    m_knee=1.0,  # m2 = m4: each thigh's mass, at its knee
    m_hip_centre=1.0,  # m3, at joint 4
    m_bar=0.8,  # m6, the hip bar, centred at joint 4
    m_body=2.5,  # m7, homogeneous, l3 above joint 4
    body_side=0.10,  # the homogeneous body: a 0.1 m cube
    point_radius=0.02,  # the radius of the small spheres whose inertia the point masses get
    foot_radius=0.005,
    knee=0.661,  # the nominal knee bend: the hip 0.3216 m up, where eq. 21b puts it
    mu=0.5,
)
D_LIMITS = dict(hip_roll=(-0.5, 0.5, 20.0), hip_pitch=(-1.6, 1.6, 20.0), knee=(0.0, 2.4, 20.0))
# The sole variant (duong_biped_soles): the same robot with an ankle (pitch, then roll) at each tip and a small
# flat sole below it. The sole is sized from the robot, not tuned: its length is the paper's step length L_s
# (so that the ZMP can travel under the CoM the whole step, as the paper's 2 s single phase needs), its width
# half the hip spacing (the soles clear each other at the nominal step width l6), the ankle a tenth of the
# shank above the sole.
S = dict(sole_length=0.09, sole_width=0.05, ankle_height=0.0175, corner_radius=0.003)
S_LIMITS = dict(hip_yaw=(-0.8, 0.8, 20.0), ankle_pitch=(-1.0, 1.0, 20.0), ankle_roll=(-0.5, 0.5, 20.0))
MASSLESS = (0.0, (0.0, 0.0, 0.0))


def _sphere_inertia(mass: float, radius: float) -> tuple:
    i = 0.4 * mass * radius * radius
    return i, i, i


def body_inertial() -> tuple:
    """(mass, CoM z above joint 4, (Ixx, Iyy, Izz) about the CoM) of the body: parts 3, 6 and 7."""
    m3, m6, m7, l3 = D["m_hip_centre"], D["m_bar"], D["m_body"], D["l3"]
    mass = m3 + m6 + m7
    com_z = m7 * l3 / mass
    s3 = _sphere_inertia(m3, D["point_radius"])
    bar = _rod_inertia(m6, D["l6"], 0.01)  # along z: turn it to lie along y
    s6 = (bar[0], bar[2], bar[1])
    s7 = _box_inertia(m7, D["body_side"], D["body_side"], D["body_side"])
    parts = ((m3, 0.0, s3), (m6, 0.0, s6), (m7, l3, s7))
    inertia = [0.0, 0.0, 0.0]
    for m, z, (ixx, iyy, izz) in parts:
        d = z - com_z
        inertia[0] += ixx + m * d * d
        inertia[1] += iyy + m * d * d
        inertia[2] += izz
    return mass, com_z, tuple(inertia)


def hip_pitch_for_knee(knee: float) -> float:
    """The hip pitch that puts the tip straight below the hip: l2 sin(p) + l1 sin(p + k) = 0."""
    l1, l2 = D["l1"], D["l2"]
    return -math.atan2(l1 * math.sin(knee), l2 + l1 * math.cos(knee))


def hip_height(knee: float) -> float:
    """The hip above the tip (law of cosines), m."""
    l1, l2 = D["l1"], D["l2"]
    return math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(knee))


def write_duong():
    out = _header("duong_biped")
    mass, com_z, inertia = body_inertial()
    out += f'  <link name="body">\n{_inertial(mass, (0, 0, com_z), *inertia)}  </link>\n'
    for side, sgn in (("l", 1), ("r", -1)):
        out += f'  <link name="{side}_hip">\n{_inertial(MASSLESS[0], (0, 0, 0), *MASSLESS[1])}  </link>\n'
        out += (
            f'  <link name="{side}_thigh">\n'
            f"{_inertial(D['m_knee'], (0, 0, -D['l2']), *_sphere_inertia(D['m_knee'], D['point_radius']))}"
            "  </link>\n"
        )
        out += f'  <link name="{side}_shank">\n{_inertial(MASSLESS[0], (0, 0, 0), *MASSLESS[1])}  </link>\n'
        out += (
            f'  <link name="{side}_foot">\n'
            f"{_inertial(D['m_tip'], (0, 0, 0), *_sphere_inertia(D['m_tip'], D['point_radius']))}"
            '    <collision name="point_foot">\n'
            f'      <geometry><sphere radius="{D["foot_radius"]}"/></geometry>\n'
            "      <drake:proximity_properties>\n"
            f'        <drake:mu_dynamic value="{D["mu"]}"/>\n        <drake:mu_static value="{D["mu"]}"/>\n'
            "      </drake:proximity_properties>\n"
            "    </collision>\n  </link>\n"
        )
        out += _three_joint_leg(side, "body", (0, sgn * D["l6"] / 2, 0), (0, 0, 0), D["l2"], D["l1"], D_LIMITS, 10.0)
    out += "</robot>\n"
    (HERE / "duong_biped.urdf").write_text(out)
    knee = D["knee"]
    hip = hip_height(knee) + D["foot_radius"]
    legs = 2 * (D["m_tip"] * D["foot_radius"] + D["m_knee"] * (hip - D["l2"] * math.cos(hip_pitch_for_knee(knee))))
    com = (legs + mass * (hip + com_z)) / (mass + 2 * (D["m_tip"] + D["m_knee"]))
    print(
        f"duong_biped: hip height {hip:.6f} m, CoM height {com:.6f} m, hip pitch "
        f"{hip_pitch_for_knee(knee):.6f} rad at knee {knee} rad"
    )


def write_duong_soles():
    """Write urdf/duong_biped_soles.urdf: duong_biped with hip yaws, ankles and soles (the tip's mass in the foot)."""
    out = _header("duong_biped_soles")
    mass, com_z, inertia = body_inertial()
    out += f'  <link name="body">\n{_inertial(mass, (0, 0, com_z), *inertia)}  </link>\n'
    h = S["ankle_height"]
    for side, sgn in (("l", 1), ("r", -1)):
        for link in ("hip_yaw_link", "hip", "shank", "ankle"):
            out += f'  <link name="{side}_{link}">\n{_inertial(MASSLESS[0], (0, 0, 0), *MASSLESS[1])}  </link>\n'
        out += (
            f'  <link name="{side}_thigh">\n'
            f"{_inertial(D['m_knee'], (0, 0, -D['l2']), *_sphere_inertia(D['m_knee'], D['point_radius']))}"
            "  </link>\n"
        )
        out += (
            f'  <link name="{side}_foot">\n'
            f"{_inertial(D['m_tip'], (0, 0, 0), *_sphere_inertia(D['m_tip'], D['point_radius']))}"
            f"{_foot_collisions(S['sole_length'], S['sole_width'], -h, S['corner_radius'], D['mu'])}"
            "  </link>\n"
        )
        lo, hi, effort = S_LIMITS["hip_yaw"]
        yaw_link = f"{side}_hip_yaw_link"
        out += _joint(
            f"{side}_hip_yaw", "revolute", "body", yaw_link, (0, sgn * D["l6"] / 2, 0), (0, 0, 1), lo, hi, effort, 10.0
        )
        leg = _three_joint_leg(side, yaw_link, (0, 0, 0), (0, 0, 0), D["l2"], D["l1"], D_LIMITS, 10.0)
        out += leg.split(f'  <joint name="{side}_ankle" type="fixed">')[0]  # the ankles below replace the weld
        for name, parent, child, xyz, axis in (
            ("ankle_pitch", f"{side}_shank", f"{side}_ankle", (0, 0, -D["l1"]), (0, 1, 0)),
            ("ankle_roll", f"{side}_ankle", f"{side}_foot", (0, 0, 0), (1, 0, 0)),
        ):
            lo, hi, effort = S_LIMITS[name]
            out += _joint(f"{side}_{name}", "revolute", parent, child, xyz, axis, lo, hi, effort, 10.0)
    out += "</robot>\n"
    (HERE / "duong_biped_soles.urdf").write_text(out)
    knee = D["knee"]
    hip = hip_height(knee) + h
    legs = 2 * (D["m_tip"] * h + D["m_knee"] * (hip - D["l2"] * math.cos(hip_pitch_for_knee(knee))))
    com = (legs + mass * (hip + com_z)) / (mass + 2 * (D["m_tip"] + D["m_knee"]))
    print(
        f"duong_biped_soles: hip height {hip:.6f} m, CoM height {com:.6f} m, ankle pitch "
        f"{-(hip_pitch_for_knee(knee) + knee):.6f} rad"
    )


if __name__ == "__main__":
    write_duong()
    write_duong_soles()
