"""Write urdf/compact_humanoid.urdf, the third robot, from its parameters (``python urdf/generate.py`` runs it).

Built to differ from the two robots of the papers: lighter (33 kg), a higher CoM for its size, hips in
pitch-roll-yaw order, a fixed roll offset inside each thigh (the thighs slant inward), light feet on narrow
soles, and no <transmission> elements (drake-lipm gives each joint an actuator from its effort limit). Its
sidecar is drafted by ``drake-lipm robot init urdf/compact_humanoid.urdf --out urdf/compact_humanoid.yaml``.
``compact_urdf`` takes variants of the parameters (the tests write robots of their own with it).
"""

from __future__ import annotations

from generate import HERE, _box_collision, _box_inertia, _foot_link, _header, _joint, _link, _rod_link

C = dict(
    hip_spacing=0.13,
    thigh=0.34,
    shank=0.34,
    thigh_slant=0.08,
    ankle_sole=0.06,
    foot_l=0.16,
    foot_w=0.05,
    m_body=21.0,
    body_com=(-0.01, 0.0, 0.07),
    body_inertia=(0.42, 0.36, 0.12),
    m_pitch=0.8,
    m_roll=0.7,
    m_thigh=2.2,
    m_shank=1.7,
    m_ankle=0.25,
    m_foot=0.35,
    foot_com_z=-0.045,
    sphere_r=0.004,
    mu=0.5,
)
C_LIMITS = dict(
    hip_pitch=(-1.6, 0.8, 130),
    hip_roll=(-0.6, 0.6, 120),
    hip_yaw=(-0.8, 0.8, 60),
    knee=(0.0, 2.4, 170),
    ankle_pitch=(-1.0, 1.0, 120),
    ankle_roll=(-0.6, 0.6, 80),
)


def compact_urdf(p=None, limits=None, name="compact_humanoid") -> str:
    """The compact humanoid's URDF text from its parameters (``C``, ``C_LIMITS``; tests pass variants)."""
    p, limits = {**C, **(p or {})}, {**C_LIMITS, **(limits or {})}
    out = _header(name)
    out += _link(
        "pelvis", p["m_body"], p["body_com"], p["body_inertia"], _box_collision((0.12, 0.22, 0.30), (0, 0, 0.06 + 0.15))
    )
    for side, sy in (("left", 1), ("right", -1)):
        slant = -sy * p["thigh_slant"]  # about x: the knee comes toward the midline
        out += _link(f"{side}_hip_pitch_link", p["m_pitch"], (0, 0, 0), _box_inertia(p["m_pitch"], 0.05, 0.05, 0.05))
        out += _link(f"{side}_hip_roll_link", p["m_roll"], (0, 0, 0), _box_inertia(p["m_roll"], 0.05, 0.05, 0.05))
        out += _link(f"{side}_thigh_upper", 0.2, (0, 0, -0.02), _box_inertia(0.2, 0.04, 0.04, 0.04))
        out += _rod_link(f"{side}_thigh", p["m_thigh"], p["thigh"], 0.04, 0.035)
        out += _rod_link(f"{side}_shank", p["m_shank"], p["shank"], 0.035, 0.03)
        out += _link(f"{side}_ankle_link", p["m_ankle"], (0, 0, 0), _box_inertia(p["m_ankle"], 0.04, 0.04, 0.04))
        out += _foot_link(
            f"{side}_foot",
            p["m_foot"],
            p["foot_com_z"],
            p["foot_l"],
            p["foot_w"],
            0.02,
            p["ankle_sole"],
            p["sphere_r"],
            p["mu"],
        )
        chain = [  # (joint, parent, child, origin xyz, origin rpy, axis)
            ("hip_pitch", "pelvis", f"{side}_hip_pitch_link", (0, sy * p["hip_spacing"] / 2, 0), (0, 0, 0), (0, 1, 0)),
            ("hip_roll", f"{side}_hip_pitch_link", f"{side}_hip_roll_link", (0, 0, 0), (0, 0, 0), (1, 0, 0)),
            ("hip_yaw", f"{side}_hip_roll_link", f"{side}_thigh_upper", (0, 0, 0), (0, 0, 0), (0, 0, 1)),
            ("knee", f"{side}_thigh", f"{side}_shank", (0, 0, -p["thigh"]), (-slant, 0, 0), (0, 1, 0)),
            ("ankle_pitch", f"{side}_shank", f"{side}_ankle_link", (0, 0, -p["shank"]), (0, 0, 0), (0, 1, 0)),
            ("ankle_roll", f"{side}_ankle_link", f"{side}_foot", (0, 0, 0), (0, 0, 0), (1, 0, 0)),
        ]
        for jname, parent, child, xyz, rpy, axis in chain:
            lo, hi, effort = limits[jname]
            out += _joint(
                f"{side}_{jname}", "revolute", parent, child, xyz, axis, lo, hi, effort, 12.0, rpy, transmission=False
            )
        out += (  # the fixed rotation offset inside the thigh (its inward slant); the knee's origin undoes it
            f'  <joint name="{side}_thigh_slant" type="fixed">\n'
            f'    <parent link="{side}_thigh_upper"/>\n    <child link="{side}_thigh"/>\n'
            f'    <origin xyz="0 0 -0.02" rpy="{slant:.6g} 0 0"/>\n  </joint>\n'
        )
    return out + "</robot>\n"


def write_compact():
    (HERE / "compact_humanoid.urdf").write_text(compact_urdf())
    print("compact_humanoid written (draft its sidecar with: drake-lipm robot init urdf/compact_humanoid.urdf)")
