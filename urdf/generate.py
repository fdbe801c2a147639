"""Write the robot URDFs of this folder from their physical parameters.

Run ``python urdf/generate.py`` after changing a number below; the URDFs are
committed, so users never need to run this. Every parameter and the reason
for it is also recorded in the robot's YAML sidecar.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _inertial(mass, com, ixx, iyy, izz):
    x, y, z = com
    return (
        f'    <inertial>\n      <origin xyz="{x:.6g} {y:.6g} {z:.6g}"/>\n'
        f'      <mass value="{mass:.6g}"/>\n'
        f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>\n'
        "    </inertial>\n"
    )


def _rod_inertia(mass, length, radius):
    """Inertia of a solid cylinder along z: (Ixx, Iyy, Izz) in kg m^2."""
    i_t = mass * (3 * radius**2 + length**2) / 12.0
    return i_t, i_t, 0.5 * mass * radius**2


def _box_inertia(mass, lx, ly, lz):
    return (
        mass * (ly**2 + lz**2) / 12.0,
        mass * (lx**2 + lz**2) / 12.0,
        mass * (lx**2 + ly**2) / 12.0,
    )


def _link(name, mass, com, inertia, collision=""):
    return f'  <link name="{name}">\n{_inertial(mass, com, *inertia)}{collision}  </link>\n'


def _joint(name, kind, parent, child, xyz, axis, lower, upper, effort, velocity, rpy=(0, 0, 0), transmission=True):
    joint = (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"'
        + (f' rpy="{rpy[0]:.6g} {rpy[1]:.6g} {rpy[2]:.6g}"/>\n' if any(rpy) else "/>\n")
        + f'    <axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>\n'
        f'    <limit lower="{lower:.6g}" upper="{upper:.6g}" effort="{effort:.6g}" velocity="{velocity:.6g}"/>\n'
        "  </joint>\n"
    )
    if not transmission:
        return joint
    return joint + (
        f'  <transmission name="{name}_transmission">\n'
        "    <type>transmission_interface/SimpleTransmission</type>\n"
        f'    <joint name="{name}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>\n'
        f'    <actuator name="{name}_motor"><mechanicalReduction>1</mechanicalReduction></actuator>\n'
        "  </transmission>\n"
    )


def _three_joint_leg(side, parent, roll_xyz, pitch_xyz, thigh, shank, limits, velocity):
    """Joints of a leg of hip roll, hip pitch and knee with its foot welded ``shank`` below the knee.

    The links are ``{side}_hip``, ``{side}_thigh``, ``{side}_shank`` and ``{side}_foot``; ``limits`` maps each
    joint to (lower, upper, effort).
    """
    chain = [
        ("hip_roll", parent, f"{side}_hip", roll_xyz, (1, 0, 0)),
        ("hip_pitch", f"{side}_hip", f"{side}_thigh", pitch_xyz, (0, 1, 0)),
        ("knee", f"{side}_thigh", f"{side}_shank", (0, 0, -thigh), (0, 1, 0)),
    ]
    out = ""
    for jname, parent_link, child, xyz, axis in chain:
        lo, hi, effort = limits[jname]
        out += _joint(f"{side}_{jname}", "revolute", parent_link, child, xyz, axis, lo, hi, effort, velocity)
    return out + (
        f'  <joint name="{side}_ankle" type="fixed">\n    <parent link="{side}_shank"/>\n'
        f'    <child link="{side}_foot"/>\n    <origin xyz="0 0 {-shank:.6g}"/>\n  </joint>\n'
    )


def _foot_collisions(length, width, sole_z, radius, mu):
    """Four corner spheres whose lowest points lie in the sole plane."""
    out = ""
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        x, y, z = sx * length / 2, sy * width / 2, sole_z + radius
        out += (
            f'    <collision name="corner_{i}">\n'
            f'      <origin xyz="{x:.6g} {y:.6g} {z:.6g}"/>\n'
            f'      <geometry><sphere radius="{radius}"/></geometry>\n'
            "      <drake:proximity_properties>\n"
            f'        <drake:mu_dynamic value="{mu}"/>\n        <drake:mu_static value="{mu}"/>\n'
            "      </drake:proximity_properties>\n"
            "    </collision>\n"
        )
    return out


def _box_collision(size, xyz):
    return (
        '    <collision name="shell">\n'
        f'      <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/>\n'
        f'      <geometry><box size="{size[0]:.6g} {size[1]:.6g} {size[2]:.6g}"/></geometry>\n'
        "    </collision>\n"
    )


def _cylinder_collision(length, radius, z_center):
    return (
        '    <collision name="shell">\n'
        f'      <origin xyz="0 0 {z_center:.6g}"/>\n'
        f'      <geometry><cylinder length="{length:.6g}" radius="{radius:.6g}"/></geometry>\n'
        "    </collision>\n"
    )


def _rod_link(name, mass, length, radius, shell_radius):
    """A leg segment hanging down its own z axis: a solid rod of ``radius`` with a collision shell."""
    return _link(
        name,
        mass,
        (0, 0, -length / 2),
        _rod_inertia(mass, length, radius),
        _cylinder_collision(length - 0.1, shell_radius, -length / 2),
    )


def _foot_link(name, mass, com_z, length, width, height, ankle_sole, sphere_r, mu):
    """A foot: a box of inertia below the ankle and four corner spheres whose lowest points are the sole."""
    return _link(
        name,
        mass,
        (0, 0, com_z),
        _box_inertia(mass, length, width, height),
        _foot_collisions(length, width, -ankle_sole, sphere_r, mu),
    )


def _header(name):
    return (
        '<?xml version="1.0"?>\n<!-- Generated by urdf/generate.py; edit that file, not this one. -->\n'
        f'<robot name="{name}" xmlns:drake="http://drake.mit.edu">\n'
    )


# --------------------------------------------------------------------------- Kajita humanoid
K = dict(
    hip_spacing=0.12,
    thigh=0.3,
    shank=0.3,
    ankle_sole=0.11,
    foot_l=0.21,
    foot_w=0.10,
    m_body=20.0,
    m_yaw=1.0,
    m_roll=2.0,
    m_thigh=5.0,
    m_shank=4.0,
    m_ankle=3.0,
    m_foot=3.0,
    body_inertia=(0.5548, 0.4882, 0.1417),
    body_com_z=0.22,
    foot_com_z=-0.08,
    sphere_r=0.005,
    mu=0.5,
)
K_LIMITS = dict(
    hip_yaw=(-0.8, 0.8, 100),
    hip_roll=(-0.6, 0.6, 200),
    hip_pitch=(-1.6, 0.8, 200),
    knee=(0.0, 2.4, 250),
    ankle_pitch=(-1.0, 1.0, 200),
    ankle_roll=(-0.6, 0.6, 150),
)


def kajita_com_height(knee):
    """Whole-robot CoM (x, z) and hip height above the soles, in m, for the symmetric crouch.

    The hip pitch and the ankle pitch are both -knee/2, so the body is upright, the soles are
    flat and the hip sits straight above the ankle (x = 0); the thigh and shank lean forward.
    """
    c, s = math.cos(knee / 2), math.sin(knee / 2)
    ankle_z = K["ankle_sole"]
    hip_z = ankle_z + (K["thigh"] + K["shank"]) * c
    parts = [(K["m_body"], 0.0, hip_z + K["body_com_z"])]  # (mass kg, x m, z m)
    for _ in range(2):
        parts += [
            (K["m_yaw"] + K["m_roll"], 0.0, hip_z),
            (K["m_thigh"], 0.5 * K["thigh"] * s, hip_z - 0.5 * K["thigh"] * c),
            (K["m_shank"], 0.5 * K["shank"] * s, ankle_z + 0.5 * K["shank"] * c),
            (K["m_ankle"], 0.0, ankle_z),
            (K["m_foot"], 0.0, ankle_z + K["foot_com_z"]),
        ]
    m = sum(p[0] for p in parts)
    return sum(p[0] * p[1] for p in parts) / m, sum(p[0] * p[2] for p in parts) / m, hip_z


def kajita_nominal_knee(target_com_z=0.542):
    lo, hi = 0.05, 2.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if kajita_com_height(mid)[1] > target_com_z:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def write_kajita():
    knee = kajita_nominal_knee()
    com_x, com_z, hip_z = kajita_com_height(knee)
    # Shift the body block's CoM back so that the whole-robot CoM is above the ankles.
    body_com_x = -com_x * 56.0 / K["m_body"]
    out = _header("kajita_humanoid")
    bx, by, bz = 0.14, 0.24, 0.40
    out += _link(
        "body",
        K["m_body"],
        (body_com_x, 0, K["body_com_z"]),
        K["body_inertia"],
        _box_collision((bx, by, bz), (0, 0, 0.08 + bz / 2)),
    )
    for side, sy in (("l", 1), ("r", -1)):
        small = _box_inertia(K["m_yaw"], 0.06, 0.06, 0.06)
        out += _link(f"{side}_crotch_yaw", K["m_yaw"], (0, 0, 0), small)
        out += _link(f"{side}_crotch_roll", K["m_roll"], (0, 0, 0), _box_inertia(K["m_roll"], 0.08, 0.08, 0.08))
        out += _rod_link(f"{side}_thigh", K["m_thigh"], K["thigh"], 0.05, 0.04)
        out += _rod_link(f"{side}_shank", K["m_shank"], K["shank"], 0.045, 0.035)
        out += _link(f"{side}_ankle_pitch_link", K["m_ankle"], (0, 0, 0), _box_inertia(K["m_ankle"], 0.08, 0.08, 0.06))
        out += _foot_link(
            f"{side}_foot",
            K["m_foot"],
            K["foot_com_z"],
            K["foot_l"],
            K["foot_w"],
            0.04,
            K["ankle_sole"],
            K["sphere_r"],
            K["mu"],
        )
        chain = [
            ("hip_yaw", "body", f"{side}_crotch_yaw", (0, sy * K["hip_spacing"] / 2, 0), (0, 0, 1)),
            ("hip_roll", f"{side}_crotch_yaw", f"{side}_crotch_roll", (0, 0, 0), (1, 0, 0)),
            ("hip_pitch", f"{side}_crotch_roll", f"{side}_thigh", (0, 0, 0), (0, 1, 0)),
            ("knee", f"{side}_thigh", f"{side}_shank", (0, 0, -K["thigh"]), (0, 1, 0)),
            ("ankle_pitch", f"{side}_shank", f"{side}_ankle_pitch_link", (0, 0, -K["shank"]), (0, 1, 0)),
            ("ankle_roll", f"{side}_ankle_pitch_link", f"{side}_foot", (0, 0, 0), (1, 0, 0)),
        ]
        for jname, parent, child, xyz, axis in chain:
            lo, hi, effort = K_LIMITS[jname]
            out += _joint(f"{side}_{jname}", "revolute", parent, child, xyz, axis, lo, hi, effort, 12.0)
    out += "</robot>\n"
    (HERE / "kajita_humanoid.urdf").write_text(out)
    print(f"kajita_humanoid: knee {knee:.6f} rad, hip height {hip_z:.6f} m, body CoM x {body_com_x:.6f} m")


# --------------------------------------------------------------------------- Meltran V
M = dict(
    hip_spacing=0.16,
    ankle_sole=0.06,
    foot_l=0.12,
    foot_w=0.08,
    m_body=32.0,
    body_com_z=0.06,
    body_inertia=(0.80, 0.75, 0.35),
    m_hip_roll=1.0,
    m_hip_pitch=1.0,
    m_upper=3.5,
    upper_com_z=-0.10 * 2.5 / 3.5,
    m_tube=1.0,
    tube_com_up=0.15,
    m_ankle=0.2,
    m_foot=0.3,
    foot_com_z=-0.04,
    sphere_r=0.005,
    mu=0.5,
)
M_LIMITS = dict(
    hip_roll=(-0.6, 0.6, 100),
    hip_pitch=(-1.2, 1.2, 100),
    hip_yaw=(-0.8, 0.8, 100),
    leg=(0.6, 0.9, 1500),
    ankle_roll=(-0.6, 0.6, 40),
    ankle_pitch=(-1.0, 1.0, 40),
)


def write_meltran():
    out = _header("meltran_v")
    out += _link(
        "body",
        M["m_body"],
        (0, 0, M["body_com_z"]),
        M["body_inertia"],
        _box_collision((0.25, 0.30, 0.55), (0, 0, 0.06 + 0.55 / 2)),
    )
    for side, sy in (("l", 1), ("r", -1)):
        out += _link(
            f"{side}_hip_roll_link", M["m_hip_roll"], (0, 0, 0), _box_inertia(M["m_hip_roll"], 0.06, 0.06, 0.06)
        )
        out += _link(
            f"{side}_hip_pitch_link", M["m_hip_pitch"], (0, 0, 0), _box_inertia(M["m_hip_pitch"], 0.06, 0.06, 0.06)
        )
        out += _link(
            f"{side}_upper_leg",
            M["m_upper"],
            (0, 0, M["upper_com_z"]),
            _rod_inertia(M["m_upper"], 0.25, 0.04),
            _cylinder_collision(0.3, 0.035, -0.25),
        )
        out += _link(
            f"{side}_lower_leg",
            M["m_tube"],
            (0, 0, M["tube_com_up"]),
            _rod_inertia(M["m_tube"], 0.3, 0.02),
            _cylinder_collision(0.2, 0.02, 0.2),
        )
        out += _link(f"{side}_ankle_roll_link", M["m_ankle"], (0, 0, 0), _box_inertia(M["m_ankle"], 0.04, 0.04, 0.04))
        out += _link(
            f"{side}_foot",
            M["m_foot"],
            (0, 0, M["foot_com_z"]),
            _box_inertia(M["m_foot"], M["foot_l"], M["foot_w"], 0.02),
            _foot_collisions(M["foot_l"], M["foot_w"], -M["ankle_sole"], M["sphere_r"], M["mu"]),
        )
        chain = [
            ("hip_roll", "revolute", "body", f"{side}_hip_roll_link", (0, sy * M["hip_spacing"] / 2, 0), (1, 0, 0)),
            ("hip_pitch", "revolute", f"{side}_hip_roll_link", f"{side}_hip_pitch_link", (0, 0, 0), (0, 1, 0)),
            ("hip_yaw", "revolute", f"{side}_hip_pitch_link", f"{side}_upper_leg", (0, 0, 0), (0, 0, 1)),
            # The joint coordinate is the hip-to-ankle distance itself.
            ("leg", "prismatic", f"{side}_upper_leg", f"{side}_lower_leg", (0, 0, 0), (0, 0, -1)),
            ("ankle_roll", "revolute", f"{side}_lower_leg", f"{side}_ankle_roll_link", (0, 0, 0), (1, 0, 0)),
            ("ankle_pitch", "revolute", f"{side}_ankle_roll_link", f"{side}_foot", (0, 0, 0), (0, 1, 0)),
        ]
        for jname, kind, parent, child, xyz, axis in chain:
            lo, hi, effort = M_LIMITS[jname]
            out += _joint(
                f"{side}_{jname}", kind, parent, child, xyz, axis, lo, hi, effort, 2.0 if kind == "prismatic" else 10.0
            )
    out += "</robot>\n"
    (HERE / "meltran_v.urdf").write_text(out)
    print("meltran_v written")


if __name__ == "__main__":
    import generate_compact  # the third robot (its own file: it reuses the helpers above)
    import generate_duong  # the small 7-DOF biped of Duong & Tran
    import generate_razavi  # the point-foot biped of Razavi et al.

    write_kajita()
    write_meltran()
    generate_compact.write_compact()
    generate_razavi.write_razavi()
    generate_duong.write_duong()
    generate_duong.write_duong_soles()
