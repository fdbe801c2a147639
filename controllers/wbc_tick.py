"""One whole-body control tick's arithmetic, compiled: from the plant's queries to the QP's arrays (numba).

The controller (:mod:`controllers.wbc_system`) asks its Drake model for nine things a tick: M, C v, and each foot's
pose, spatial Jacobian and bias acceleration. Everything else of the tick is arithmetic on small arrays: the foot
contact points' positions and Jacobians, the CoM terms of the floating-base identities (:mod:`controllers.model`),
the task rows, the friction and load rows, the joint bounds, and the QP's constraint matrix, Hessian and gradient
(:mod:`controllers.wbc_qp`). In numpy that was about 80 calls of 0.5-1.5 µs each, more than half of the tick; here
it is one call of :func:`control_tick` (docs/performance.md). The functions are plain numpy and loops under
``numba.njit``, so ``NUMBA_DISABLE_JIT=1`` runs them as Python. Compiled code is cached beside this file
(``cache=True``): the first process compiles for some seconds, later ones load it.

Every function writes into arrays the caller allocated once (:class:`controllers.wbc_qp.WbcQpBuffers`,
:class:`controllers.wbc_configuration.SupportConfiguration`); none allocates per tick except numba's small
temporaries.

Foot kinematics from the sole frame's spatial quantities: a point fixed on the foot at world offset r from the
sole origin moves with v_o + w x r, so its Jacobian is J_v - [r]x J_w, and its bias acceleration (the part not from
v_dot) is a_o + alpha x r + w x (w x r), with (alpha, a_o) the sole's spatial bias and w = J_w v. A sole's corners
are r = R p_i (p_i in the sole frame); a point foot's contact is r = (0, 0, -radius), straight below the sphere's
centre (:mod:`controllers.model`).
"""

from __future__ import annotations

import collections
import math

import numba
import numpy as np

ROW_COM, ROW_ZMP, ROW_MOMENTUM, ROW_BASE, ROW_SWING = 0, 3, 5, 8, 11
"""Rows of the stacked task matrix: CoM 3, ZMP 2, momentum 3, pelvis 3, then 6 per swing sole, then posture."""

NO_BOUND = 1e30
"""A bound at or beyond this magnitude is none (drake_lipm.qp.backends.NO_BOUND)."""

FOOT_REFERENCES = (
    "yaw",
    "yaw_rate",
    "yaw_acc",
    "pos_x",
    "pos_y",
    "pos_z",
    "vel_x",
    "vel_y",
    "vel_z",
    "acc_x",
    "acc_y",
    "acc_z",
    "knee",
    "knee_rate",
    "knee_acc",
)
"""Each foot's references the tick reads (``<side>_<name>`` of drake_lipm.planners.references), in this order."""
TICK_REFERENCES = (
    "task_mode",
    "com_x",
    "com_y",
    "com_z",
    "com_vel_x",
    "com_vel_y",
    "com_vel_z",
    "com_acc_x",
    "com_acc_y",
    "com_acc_z",
    "zmp_x",
    "zmp_y",
    "momentum_x",
    "momentum_y",
    "momentum_z",
    "momentum_rate_x",
    "momentum_rate_y",
    "momentum_rate_z",
    "base_yaw",
    "base_yaw_rate",
    "base_yaw_acc",
    "base_pitch",
    "base_pitch_rate",
    "base_pitch_acc",
    "left_load_share",
) + tuple(f"{side}_{name}" for side in ("left", "right") for name in FOOT_REFERENCES)
"""The references the tick reads, in the order of the index array :func:`control_tick` takes."""
(
    _MODE,
    _COM_X,
    _COM_Y,
    _COM_Z,
    _VEL_X,
    _VEL_Y,
    _VEL_Z,
    _ACC_X,
    _ACC_Y,
    _ACC_Z,
    _ZMP_X,
    _ZMP_Y,
    _L_X,
    _L_Y,
    _L_Z,
    _LDOT_X,
    _LDOT_Y,
    _LDOT_Z,
    _YAW,
    _YAW_RATE,
    _YAW_ACC,
    _PITCH,
    _PITCH_RATE,
    _PITCH_ACC,
    _LOAD_SHARE,
) = range(25)
_FOOT0, _FOOT_N = 25, len(FOOT_REFERENCES)

TICK_PARAMETERS = (
    "mass_kg",
    "gravity_z",
    "gravity_mps2",
    "w_com",
    "com_kp",
    "com_kd",
    "k_zmp",
    "k_momentum",
    "momentum_kd",
    "base_kp",
    "base_kd",
    "w_base",
    "w_base_tilt",
    "swing_kp",
    "swing_kd",
    "posture_kp",
    "posture_kd",
    "w_posture",
    "w_knee",
    "knee_kp",
    "knee_kd",
    "mu",
    "load_cap_floor_N",
    "load_cap_factor",
    "mu_floor_fraction",
    "full_load_share",
    "contact_gain",
    "foot_radius_m",
    "joint_limit_s",
    "joint_limit_acc",
)
"""The scalars of the tick, in the order of the float array :func:`control_tick` takes (the controller's
weights are square roots of ``controller.weight_*``, gains as configured; ``k_zmp``, ``k_momentum`` the ZMP and
momentum rows' scale, 0 for point feet)."""
(
    _MASS,
    _GZ,
    _G,
    _W_COM,
    _COM_KP,
    _COM_KD,
    _K_ZMP,
    _K_MOM,
    _MOM_KD,
    _BASE_KP,
    _BASE_KD,
    _W_BASE,
    _W_TILT,
    _SWING_KP,
    _SWING_KD,
    _POSTURE_KP,
    _POSTURE_KD,
    _W_POSTURE,
    _W_KNEE,
    _KNEE_KP,
    _KNEE_KD,
    _MU,
    _CAP_FLOOR,
    _CAP_FACTOR,
    _MU_FLOOR,
    _FULL_SHARE,
    _GAIN,
    _RADIUS,
    _LIMIT_S,
    _LIMIT_ACC,
) = range(30)

LAYOUT = ("posture_row", "n_eq", "friction_row", "caps_row", "torque_row", "joint_row", "point_feet")
"""Row offsets of one configuration's QP, in the order of the int array :func:`control_tick` takes."""


QpArrays = collections.namedtuple(
    "QpArrays",
    "constraints upper torque_offset p q task_a task_b regularization tau_limit base_rows actuated_rows",
)
"""The arrays of one configuration's QP the tick writes or reads, in this order (WbcQpBuffers.arrays).

The compiled functions take these three layouts as plain tuples (``tuple(QpArrays(...))``): numba passes a plain
tuple of arrays in about 0.4 µs more than the arrays one by one, a named tuple in about 2 µs more."""
SupportArrays = collections.namedtuple(
    "SupportArrays",
    "stance_sides swing_sides layout contact_jacobian stance_jacobian stance_bias stance_velocity corners",
)
"""One set of support feet's indices, row layout (:data:`LAYOUT`) and contact buffers
(controllers.wbc_configuration.SupportConfiguration.arrays)."""
ControllerArrays = collections.namedtuple(
    "ControllerArrays",
    "ref_index parameters points q_target q_lower q_upper actuated_q knee_act swing_weights",
)
"""The controller's constants: :data:`TICK_REFERENCES`' indices into the references, :data:`TICK_PARAMETERS`, the
sole-frame contact points (3, n_c), the posture target and joint limits of the actuated joints, their positions'
indices in q, each leg's knee among them (-1: none) and the swing rows' weights (3, 6), one row per ``task_mode``: the
centroidal gait's, the posture gait's and the posture gait's with the swing height."""


def parameters(**values) -> np.ndarray:
    """The float array of :data:`TICK_PARAMETERS` from keyword values (every name required)."""
    missing = set(TICK_PARAMETERS) - set(values)
    if missing or len(values) != len(TICK_PARAMETERS):
        unknown = sorted(set(values) - set(TICK_PARAMETERS))
        raise ValueError(f"tick parameters: missing {sorted(missing)}, unknown {unknown}")
    return np.array([float(values[name]) for name in TICK_PARAMETERS])


def layout(**values) -> np.ndarray:
    """The int array of :data:`LAYOUT` from keyword values (every name required)."""
    return np.array([int(values[name]) for name in LAYOUT], dtype=np.int64)


@numba.njit(cache=True)
def yaw_orientation_error(yaw, rot):
    """World-frame small-angle rotation vector turning ``rot`` (3 x 3, or the first three columns of 3 x 4) to Rz(yaw).

    It is the axial part of E = Rz(yaw) rot^T, (E_21 - E_12, E_02 - E_20, E_10 - E_01) / 2.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return (
        0.5 * (rot[1, 2] - s * rot[2, 0] - c * rot[2, 1]),
        0.5 * (c * rot[2, 0] - s * rot[2, 1] - rot[0, 2]),
        0.5 * (s * rot[0, 0] + c * rot[0, 1] - c * rot[1, 0] + s * rot[1, 1]),
    )


@numba.njit(cache=True)
def quaternion_rotation(q, out):
    """Write the rotation matrix of the (not necessarily unit) quaternion q = (w, x, y, z) into ``out`` (3 x 3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    out[0, 0], out[0, 1], out[0, 2] = 1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)


@numba.njit(cache=True)
def com_terms(mass, cv, x, mass_kg):
    """(p_WCcm, Jdot_com v, v_com, L about the CoM), 12 floats, from M, C v and the state (controllers.model).

    Rows 0-5 of M v are the spatial momentum about the base origin; M[0:3, 3:6] is m [c - p_Bo]x; rows 3-5 of
    C v over m are the CoM's bias acceleration.
    """
    nv = mass.shape[0]
    v = x[x.shape[0] - nv :]
    mom = np.zeros(6)
    for a in range(6):
        s = 0.0
        for j in range(nv):
            s += mass[a, j] * v[j]
        mom[a] = s
    lx, ly, lz, px, py, pz = mom[0], mom[1], mom[2], mom[3], mom[4], mom[5]
    inv_m = 1.0 / mass_kg
    ox, oy, oz = mass[2, 4] * inv_m, mass[0, 5] * inv_m, mass[1, 3] * inv_m
    return (
        x[4] + ox,
        x[5] + oy,
        x[6] + oz,
        cv[3] * inv_m,
        cv[4] * inv_m,
        cv[5] * inv_m,
        px * inv_m,
        py * inv_m,
        pz * inv_m,
        lx - (oy * pz - oz * py),
        ly - (oz * px - ox * pz),
        lz - (ox * py - oy * px),
    )


@numba.njit(cache=True)
def point_rows(jac, r, out, row):
    """Write the translational Jacobian J_v - [r]x J_w of a point at world offset ``r`` into ``out[row:row + 3]``."""
    nv = jac.shape[1]
    rx, ry, rz = r[0], r[1], r[2]
    for j in range(nv):
        w0, w1, w2 = jac[0, j], jac[1, j], jac[2, j]
        out[row, j] = jac[3, j] + rz * w1 - ry * w2
        out[row + 1, j] = jac[4, j] + rx * w2 - rz * w0
        out[row + 2, j] = jac[5, j] + ry * w0 - rx * w1


@numba.njit(cache=True)
def point_bias(jac, acc, v, r, out, row):
    """Write the bias acceleration a_o + alpha x r + w x (w x r) of a point at world offset ``r`` (module text)."""
    w0 = w1 = w2 = 0.0
    for j in range(jac.shape[1]):
        w0 += jac[0, j] * v[j]
        w1 += jac[1, j] * v[j]
        w2 += jac[2, j] * v[j]
    rx, ry, rz = r[0], r[1], r[2]
    ux, uy, uz = w1 * rz - w2 * ry, w2 * rx - w0 * rz, w0 * ry - w1 * rx  # w x r
    out[row] = acc[3] + (acc[1] * rz - acc[2] * ry) + (w1 * uz - w2 * uy)
    out[row + 1] = acc[4] + (acc[2] * rx - acc[0] * rz) + (w2 * ux - w0 * uz)
    out[row + 2] = acc[5] + (acc[0] * ry - acc[1] * rx) + (w0 * uy - w1 * ux)


@numba.njit(cache=True)
def foot_contacts(
    pose, jac, acc, v, points, point_foot, radius, stance_index, corners, contact_jac, stance_jac, stance_bias
):
    """One support foot's contact points (world positions, Jacobians) and its no-slip rows (module text).

    ``points`` (3, n_c) are the sole-frame corners; a ``point_foot``'s one contact is ``radius`` below the sole
    frame. ``stance_index`` is the foot's place among the support feet.
    """
    n_c = points.shape[1]
    r = np.empty(3)
    for k in range(n_c):
        if point_foot:
            r[0], r[1], r[2] = 0.0, 0.0, -radius
        else:
            for a in range(3):
                r[a] = pose[a, 0] * points[0, k] + pose[a, 1] * points[1, k] + pose[a, 2] * points[2, k]
        col = stance_index * n_c + k
        for a in range(3):
            corners[a, col] = pose[a, 3] + r[a]
        point_rows(jac, r, contact_jac, 3 * col)
    if point_foot:  # a pivot: the contact point's 3 rows
        row = 3 * stance_index
        point_rows(jac, r, stance_jac, row)
        point_bias(jac, acc, v, r, stance_bias, row)
    else:  # the sole's spatial velocity
        row = 6 * stance_index
        stance_jac[row : row + 6] = jac
        stance_bias[row : row + 6] = acc


@numba.njit(cache=True)
def joint_acceleration_bounds(upper, row, ahead, lower_q, upper_q, horizon_s, max_pull):
    """Bounds that stop each joint at its position limits within ``horizon_s``, into ``upper[row:]``.

    ``ahead`` = q + horizon_s q_dot; the rows are -q_ddot <= 2 (ahead - lower) / horizon_s^2 and
    q_ddot <= 2 (upper - ahead) / horizon_s^2, and a joint already past a limit is pulled back at most ``max_pull``.
    """
    n_u = len(ahead)
    k = 2.0 / (horizon_s * horizon_s)
    for i in range(n_u):
        upper[row + i] = max((ahead[i] - lower_q[i]) * k, -max_pull)
        upper[row + n_u + i] = max((upper_q[i] - ahead[i]) * k, -max_pull)


@numba.njit(cache=True)
def assemble_rows(qp, n_eq, torque_row, mass, bias, contact_jac, stance_jac, stance_bias, stance_vel, contact_gain):
    """Write the tick's constraint blocks (base dynamics, no-slip, torque limits) and the cost P, q into ``qp``.

    Base rows: [M_b, -J_c,b^T] x = -h_b. No-slip: J_s v_dot = -Jdot_s v - K J_s v. Torque rows:
    tau = [M_a, -J_c,a^T] x + h_a within +-tau_limit (both signs). Cost: P = 2 A^T A + diag(regularization),
    q = -2 A^T b.
    """
    c, upper, torque_offset, p, q, task_a, task_b, regularization, tau_limit, base_rows, actuated_rows = qp
    nv = mass.shape[0]
    n3 = contact_jac.shape[0]
    nb = len(base_rows)
    for i in range(nb):
        b = base_rows[i]
        for j in range(nv):
            c[i, j] = mass[b, j]
        for k in range(n3):
            c[i, nv + k] = -contact_jac[k, b]
        upper[i] = -bias[b]
    for i in range(n_eq - nb):
        for j in range(nv):
            c[nb + i, j] = stance_jac[i, j]
        upper[nb + i] = stance_vel[i] * -contact_gain - stance_bias[i]
    n_u = len(actuated_rows)
    t = torque_row
    for i in range(n_u):
        a = actuated_rows[i]
        for j in range(nv):
            c[t + i, j] = mass[a, j]
            c[t + n_u + i, j] = -mass[a, j]
        for k in range(n3):
            c[t + i, nv + k] = -contact_jac[k, a]
            c[t + n_u + i, nv + k] = contact_jac[k, a]
        torque_offset[i] = bias[a]
        upper[t + i] = tau_limit[i] - bias[a]
        upper[t + n_u + i] = tau_limit[i] + bias[a]
    np.dot(task_a.T, task_a, p)
    np.dot(task_a.T, task_b, q)
    n = p.shape[0]
    for i in range(n):
        for j in range(n):
            p[i, j] *= 2.0
        p[i, i] += regularization[i]
        q[i] *= -2.0


@numba.njit(cache=True)
def load_share_mu(mu, share, floor_fraction, full_share):
    """The friction the QP may use on a support foot carrying ``share`` of the planned load.

    A foot about to lift off or just landed carries little weight; letting the QP use the whole cone there puts its
    tangential force at the edge of sliding while its normal force changes fastest. So the pyramid is scaled from
    ``floor_fraction`` of ``mu`` at no load up to the full ``mu`` at ``full_share`` of the load
    (controllers.wbc_system: MU_FLOOR_FRACTION, FULL_LOAD_SHARE).
    """
    return mu * min(1.0, floor_fraction + (1.0 - floor_fraction) * max(0.0, share) / full_share)


@numba.njit(cache=True)
def control_tick(x, r, mass, cv, pose_l, jac_l, acc_l, pose_r, jac_r, acc_r, const, conf, qp):
    """Fill one configuration's QP for the state ``x`` and references ``r`` (controllers.wbc_system, module text).

    ``mass``, ``cv`` are M and C v; ``pose_*``, ``jac_*``, ``acc_*`` each sole frame's pose, spatial Jacobian and
    bias; ``const`` the :class:`ControllerArrays`, ``conf`` the :class:`SupportArrays` of the support feet and
    ``qp`` their :class:`QpArrays` (as plain tuples).
    """
    ref_index, prm, points, q_target, q_lower, q_upper, actuated_q, knee_act, swing_weights = const
    stance_sides, swing_sides, rows, contact_jac, stance_jac, stance_bias, stance_vel, corners = conf
    task_a, task_b, c, upper, actuated_rows = qp[5], qp[6], qp[0], qp[1], qp[10]
    nv = mass.shape[0]
    nq = x.shape[0] - nv
    v = x[nq:]
    rk = np.empty(len(ref_index))
    for i in range(len(ref_index)):
        rk[i] = r[ref_index[i]]
    posture_row, n_eq, friction_row, caps_row, torque_row, joint_row, point_foot = rows
    n_c = points.shape[1]

    # the dynamics' bias with gravity: C v - tau_g, tau_g = g_z M[5] (controllers.model)
    bias = cv - prm[_GZ] * mass[5]
    # support feet: contact points, their Jacobians, the no-slip rows
    for i in range(len(stance_sides)):
        side = stance_sides[i]
        pose, jac, acc = (pose_l, jac_l, acc_l) if side == 0 else (pose_r, jac_r, acc_r)
        foot_contacts(
            pose, jac, acc, v, points, point_foot, prm[_RADIUS], i, corners, contact_jac, stance_jac, stance_bias
        )
    for i in range(stance_jac.shape[0]):
        s = 0.0
        for j in range(nv):
            s += stance_jac[i, j] * v[j]
        stance_vel[i] = s

    # CoM terms from M and C v (floating-base identities, controllers.model)
    m = prm[_MASS]
    cx, cy, cz, bx, by, bz, vx, vy, vz, lcx, lcy, lcz = com_terms(mass, cv, x, m)

    # CoM: the LIPM acceleration + PD, height held (J_com = M[3:6] / m)
    kp, kd = prm[_COM_KP], prm[_COM_KD]
    fx = kp * (rk[_COM_X] - cx) + kd * (rk[_VEL_X] - vx)
    fy = kp * (rk[_COM_Y] - cy) + kd * (rk[_VEL_Y] - vy)
    fz = kp * (rk[_COM_Z] - cz) + kd * (rk[_VEL_Z] - vz)
    posture_gait = rk[_MODE] > 0.5
    wc = 0.0 if posture_gait else prm[_W_COM]
    for a in range(3):
        for j in range(nv):
            task_a[ROW_COM + a, j] = mass[3 + a, j] * (wc / m)
    # ZMP of the corner forces (sum_i f_zi (p_i - zmp) = 0, over m g) shifted by the CoM feedback, and the
    # angular-momentum rate about the CoM = the corner forces' moment (r x f, r = p_i - c)
    h_over_g = max(rk[_COM_Z], 1e-3) / prm[_G]
    zx, zy = rk[_ZMP_X] - fx * h_over_g, rk[_ZMP_Y] - fy * h_over_g
    kz, km = (0.0, 0.0) if posture_gait else (prm[_K_ZMP], prm[_K_MOM])
    for i in range(corners.shape[1]):
        col = nv + 3 * i
        qx, qy, qz = corners[0, i], corners[1, i], corners[2, i]
        task_a[ROW_ZMP, col + 2] = kz * qx - kz * zx
        task_a[ROW_ZMP + 1, col + 2] = kz * qy - kz * zy
        task_a[ROW_MOMENTUM, col + 1] = -km * qz + km * cz
        task_a[ROW_MOMENTUM, col + 2] = km * qy - km * cy
        task_a[ROW_MOMENTUM + 1, col] = km * qz - km * cz
        task_a[ROW_MOMENTUM + 1, col + 2] = -km * qx + km * cx
        task_a[ROW_MOMENTUM + 2, col] = -km * qy + km * cy
        task_a[ROW_MOMENTUM + 2, col + 1] = km * qx - km * cx
    # pelvis orientation: roll 0, pitch theta about the heading's lateral axis a = (-sin yaw, cos yaw, 0), yaw
    # along the plan (its angular Jacobian is [I 0] with zero bias: the error is the yaw-only one plus theta a)
    rot = np.empty((3, 3))
    quaternion_rotation(x[:4], rot)
    yaw = rk[_YAW]
    ex, ey, ez = yaw_orientation_error(yaw, rot)
    wx, wy, wz = x[nq], x[nq + 1], x[nq + 2]
    kpb, kdb, wb, wt = prm[_BASE_KP], prm[_BASE_KD], prm[_W_BASE], prm[_W_TILT]
    ax, ay = -math.sin(yaw), math.cos(yaw)
    pitch = kpb * rk[_PITCH] + kdb * rk[_PITCH_RATE] + rk[_PITCH_ACC]
    kl = prm[_MOM_KD]
    task_b[0] = wc * (rk[_ACC_X] + fx - bx)
    task_b[1] = wc * (rk[_ACC_Y] + fy - by)
    task_b[2] = wc * (rk[_ACC_Z] + fz - bz)
    task_b[3] = 0.0
    task_b[4] = 0.0
    task_b[5] = km * (rk[_LDOT_X] + kl * (rk[_L_X] - lcx))
    task_b[6] = km * (rk[_LDOT_Y] + kl * (rk[_L_Y] - lcy))
    task_b[7] = km * (rk[_LDOT_Z] + kl * (rk[_L_Z] - lcz))
    task_b[8] = wt * (kpb * ex - kdb * wx + pitch * ax)
    task_b[9] = wt * (kpb * ey - kdb * wy + pitch * ay)
    task_b[10] = wb * (kpb * ez + kdb * (rk[_YAW_RATE] - wz) + rk[_YAW_ACC])

    # swing soles: position and yaw along the plan, kept flat; a posture gait's swing height follows from its knee,
    # unless it asks for the height itself (task_mode 2: the swing knee is then left to the posture row)
    swing_height = rk[_MODE] > 1.5
    weights = swing_weights[2 if swing_height else (1 if posture_gait else 0)]
    skp, skd = prm[_SWING_KP], prm[_SWING_KD]
    jl = np.empty(6)
    for n_swing in range(len(swing_sides)):
        side = swing_sides[n_swing]
        pose, jac, acc = (pose_l, jac_l, acc_l) if side == 0 else (pose_r, jac_r, acc_r)
        f0 = _FOOT0 + _FOOT_N * side
        for a in range(6):
            s = 0.0
            for j in range(nv):
                s += jac[a, j] * v[j]
            jl[a] = s
        sx, sy, sz = yaw_orientation_error(rk[f0], pose)
        row = ROW_SWING + 6 * n_swing
        for a in range(6):
            for j in range(nv):
                task_a[row + a, j] = jac[a, j] * weights[a]
        task_b[row] = weights[0] * (skp * sx - skd * jl[0] - acc[0])
        task_b[row + 1] = weights[1] * (skp * sy - skd * jl[1] - acc[1])
        task_b[row + 2] = weights[2] * (skp * sz + skd * (rk[f0 + 1] - jl[2]) + rk[f0 + 2] - acc[2])
        for a in range(3):
            task_b[row + 3 + a] = weights[3 + a] * (
                rk[f0 + 9 + a] + skp * (rk[f0 + 3 + a] - pose[a, 3]) + skd * (rk[f0 + 6 + a] - jl[3 + a]) - acc[3 + a]
            )

    # posture: w (kp (q_target - q) - kd q_dot) on the actuated joints; a posture gait's knees track their references
    n_u = len(actuated_rows)
    ahead = np.empty(n_u)
    for i in range(n_u):
        qa, va = x[actuated_q[i]], v[actuated_rows[i]]
        task_b[posture_row + i] = (q_target[i] - qa) * prm[_POSTURE_KP] - prm[_POSTURE_KD] * va
        ahead[i] = qa + prm[_LIMIT_S] * va
    w_knee = prm[_W_KNEE] if posture_gait else prm[_W_POSTURE]
    for side in range(2):
        i = knee_act[side]
        if i < 0:
            continue
        free_knee = swing_height and (len(swing_sides) > 0 and swing_sides[0] == side)
        task_a[posture_row + i, actuated_rows[i]] = prm[_W_POSTURE] if free_knee else w_knee
        if posture_gait and not free_knee:
            f0 = _FOOT0 + _FOOT_N * side
            qa, va = x[actuated_q[i]], v[actuated_rows[i]]
            task_b[posture_row + i] = w_knee * (
                rk[f0 + 14] + prm[_KNEE_KP] * (rk[f0 + 12] - qa) + prm[_KNEE_KD] * (rk[f0 + 13] - va)
            )

    # friction per support foot (each foot's corners consecutive) and, in double support, the load cap of the
    # foot the plan unloads
    mu = prm[_MU]
    n_feet = len(stance_sides)
    if n_feet == 2:
        share = min(1.0, max(0.0, rk[_LOAD_SHARE]))
        weight_n = m * prm[_G]
        light = max(prm[_CAP_FLOOR], prm[_CAP_FACTOR] * min(share, 1.0 - share) * weight_n)
        upper[caps_row] = light if share < 0.5 else NO_BOUND
        upper[caps_row + 1] = NO_BOUND if share < 0.5 else light
    for i in range(n_feet):
        mu_i = mu
        if n_feet == 2:
            part = share if i == 0 else 1.0 - share
            mu_i = load_share_mu(mu, part, prm[_MU_FLOOR], prm[_FULL_SHARE])
        entry = -mu_i / math.sqrt(2.0)
        for k in range(n_c):
            row = friction_row + 5 * (i * n_c + k)
            col = nv + 3 * (i * n_c + k) + 2
            for e in range(4):
                c[row + e, col] = entry
    joint_acceleration_bounds(upper, joint_row, ahead, q_lower, q_upper, prm[_LIMIT_S], prm[_LIMIT_ACC])
    assemble_rows(qp, n_eq, torque_row, mass, bias, contact_jac, stance_jac, stance_bias, stance_vel, prm[_GAIN])


@numba.njit(cache=True)
def torques(torque_rows, torque_offset, x, out):
    """The torques torque_rows x + torque_offset, into ``out``."""
    for i in range(torque_rows.shape[0]):
        s = torque_offset[i]
        for j in range(x.shape[0]):
            s += torque_rows[i, j] * x[j]
        out[i] = s
