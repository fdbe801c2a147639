"""The robot's kinematic tree, compiled: M, C v and both sole frames' pose, Jacobian and bias in one call (numba).

Each tick the whole-body controller needs nine things of its model (:mod:`controllers.wbc_tick`): the mass matrix
M, the bias C v, and each sole frame's pose, spatial Jacobian and bias acceleration J_dot v. Through Drake's Python
bindings those are nine queries and a context update, about 60-90 µs a tick; the same arithmetic on a tree of a
dozen bodies, compiled, is about 10 µs (docs/performance.md). The planner's posture solves
(:mod:`drake_lipm.robot.centroidal`) use it too, at rest (v = 0), for the soles' poses and Jacobians and, through
the floating-base identities, the CoM and its Jacobian; the planners read the CoM and its velocity from
:func:`tree_com`, which runs only the forward pass. :func:`tree_from_plant` reads the tree once from the
controller's own MultibodyPlant (joints, their frames and axes, the bodies' spatial inertias, the actuators'
reflected inertias, the sole frames) and :func:`tree_dynamics` computes the nine quantities in Drake's
conventions: v = [w_WB, v_WBo, joints] for the quaternion floating base, Jacobians and biases of a frame's origin
as [angular; translational] in the world frame. ``tests/test_rigid_body.py`` checks every output against Drake's
own queries on every shipped robot.

The algebra is Featherstone's (Rigid Body Dynamics Algorithms, 2008, ch. 2-6) in Plücker coordinates of the world
frame about its origin: a motion vector is [w; v_O], v_O the velocity of the body point at the world origin, so
a point p of the body moves with v_O + w x p; a force vector is [n_O; f], the moment about the origin. In these
fixed coordinates a joint's motion subspace S moves with its parent, so a body's bias acceleration (the part not
from v_dot) is its parent's plus V x (S q_dot), V the body's velocity:

* a revolute joint of world axis a through the point o has S = [a; o x a]; a prismatic one S = [0; a];
* the floating base, its velocity measured at its own origin p (Drake's v_WBo), has the columns [e_k; p x e_k]
  and [0; e_k], and its bias is [0; v_WBo x w] (d/dt of p x w at fixed w);
* M by the composite-rigid-body algorithm (ch. 6), plus the actuators' reflected inertia on the diagonal as
  Drake adds it; C v by the recursive Newton-Euler algorithm with v_dot = 0 and no gravity (ch. 5);
* a frame's origin p moves with v_O + w x p and accelerates with a_O + alpha x p + w x v_p.

Only a quaternion floating base on the world is supported (every robot of this product is one); revolute,
prismatic and weld joints below it.
"""

from __future__ import annotations

import collections

import numba
import numpy as np

WELD, REVOLUTE, PRISMATIC, FLOATING = 0, 1, 2, 3
_KINDS = {"weld": WELD, "revolute": REVOLUTE, "prismatic": PRISMATIC, "quaternion_floating": FLOATING}

TreeArrays = collections.namedtuple(
    "TreeArrays",
    (
        "parent",  # (nb,) int: the parent body's place in the order, -1 for the world
        "kind",  # (nb,) int: the inboard joint's kind (WELD ... FLOATING)
        "x_pf",  # (nb, 3, 4): the joint's frame F on the parent body, [R | p]
        "x_mb",  # (nb, 3, 4): the body in the joint's frame M
        "axis",  # (nb, 3): a revolute or prismatic joint's unit axis in F (= in M)
        "q_start",  # (nb,) int
        "v_start",  # (nb,) int
        "n_dof",  # (nb,) int: 0, 1 or 6
        "mass",  # (nb,)
        "com",  # (nb, 3): the body's CoM in its frame
        "inertia",  # (nb, 3, 3): the body's rotational inertia about its CoM, in its frame
        "reflected",  # (nv,): the actuators' reflected inertia on M's diagonal
        "foot_body",  # (2,) int: the left and right sole frames' bodies
        "x_bs",  # (2, 3, 4): the sole frames in their bodies
    ),
)
"""The tree as plain arrays, bodies in an order where every parent comes before its children."""

TreeWork = collections.namedtuple("TreeWork", ("pose", "vel", "acc", "subspace", "dof_body", "composite", "force"))
"""Per-call scratch, allocated once (:func:`tree_work`)."""


def _pose34(transform) -> np.ndarray:
    return np.asarray(transform.GetAsMatrix34(), dtype=float)


def tree_from_plant(plant, model, sole_frames: tuple) -> TreeArrays:
    """The kinematic tree of ``model`` in a finalized ``plant``; ``sole_frames`` the (left, right) sole frames.

    Raises ValueError for a joint kind this module does not compute, or a floating base that is not on the world.
    """
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(model)]
    inboard = {joint.child_body().index(): joint for joint in joints}
    bodies = [plant.get_body(b) for b in plant.GetBodyIndices(model)]
    world = plant.world_body().index()
    order, placed = [], {world}
    while len(order) < len(bodies):  # parents first
        grew = False
        for body in bodies:
            joint = inboard.get(body.index())
            if body.index() in placed or joint is None or joint.parent_body().index() not in placed:
                continue
            order.append(body)
            placed.add(body.index())
            grew = True
        if not grew:
            missing = [b.name() for b in bodies if b.index() not in placed]
            raise ValueError(f"bodies without an inboard joint from the world: {missing}")
    place = {body.index(): i for i, body in enumerate(order)}
    nb, nv = len(order), plant.num_velocities()
    arrays = dict(
        parent=np.full(nb, -1, dtype=np.int64),
        kind=np.zeros(nb, dtype=np.int64),
        x_pf=np.zeros((nb, 3, 4)),
        x_mb=np.zeros((nb, 3, 4)),
        axis=np.zeros((nb, 3)),
        q_start=np.zeros(nb, dtype=np.int64),
        v_start=np.zeros(nb, dtype=np.int64),
        n_dof=np.zeros(nb, dtype=np.int64),
        mass=np.zeros(nb),
        com=np.zeros((nb, 3)),
        inertia=np.zeros((nb, 3, 3)),
        reflected=np.zeros(nv),
    )
    for i, body in enumerate(order):
        joint = inboard[body.index()]
        kind = _KINDS.get(joint.type_name())
        if kind is None:
            raise ValueError(f"joint {joint.name()}: kind {joint.type_name()!r} is not supported")
        parent = joint.parent_body().index()
        if kind == FLOATING and parent != world:
            raise ValueError(f"joint {joint.name()}: a floating joint must be on the world")
        arrays["parent"][i] = -1 if parent == world else place[parent]
        arrays["kind"][i] = kind
        arrays["x_pf"][i] = _pose34(joint.frame_on_parent().GetFixedPoseInBodyFrame())
        arrays["x_mb"][i] = _pose34(joint.frame_on_child().GetFixedPoseInBodyFrame().inverse())
        if kind == REVOLUTE:
            arrays["axis"][i] = joint.revolute_axis()
        elif kind == PRISMATIC:
            arrays["axis"][i] = joint.translation_axis()
        arrays["q_start"][i] = joint.position_start()
        arrays["v_start"][i] = joint.velocity_start()
        arrays["n_dof"][i] = joint.num_velocities()
        inertia = body.default_spatial_inertia()
        com = inertia.get_com()
        arrays["mass"][i] = inertia.get_mass()
        arrays["com"][i] = com
        arrays["inertia"][i] = inertia.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    for index in plant.GetJointActuatorIndices(model):
        actuator = plant.get_joint_actuator(index)
        arrays["reflected"][actuator.joint().velocity_start()] += actuator.default_reflected_inertia()
    arrays["foot_body"] = np.array([place[f.body().index()] for f in sole_frames], dtype=np.int64)
    arrays["x_bs"] = np.array([_pose34(f.GetFixedPoseInBodyFrame()) for f in sole_frames])
    return TreeArrays(**arrays)


def tree_work(tree: TreeArrays) -> TreeWork:
    """The scratch arrays of :func:`tree_dynamics` for ``tree``."""
    nb, nv = len(tree.parent), len(tree.reflected)
    dof_body = np.zeros(nv, dtype=np.int64)
    for i in range(nb):
        dof_body[tree.v_start[i] : tree.v_start[i] + tree.n_dof[i]] = i
    return TreeWork(
        pose=np.zeros((nb, 3, 4)),
        vel=np.zeros((nb, 6)),
        acc=np.zeros((nb, 6)),
        subspace=np.zeros((nv, 6)),
        dof_body=dof_body,
        composite=np.zeros((nb, 6, 6)),
        force=np.zeros((nb, 6)),
    )


@numba.njit(cache=True)
def _cross(a, b, out, o):
    """out[o:o+3] = a x b (three-element slices)."""
    out[o] = a[1] * b[2] - a[2] * b[1]
    out[o + 1] = a[2] * b[0] - a[0] * b[2]
    out[o + 2] = a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True)
def _compose(a, b, out):
    """The pose a b of two poses [R | p] (3 x 4), into out."""
    for r in range(3):
        for c in range(3):
            out[r, c] = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]
        out[r, 3] = a[r, 0] * b[0, 3] + a[r, 1] * b[1, 3] + a[r, 2] * b[2, 3] + a[r, 3]


@numba.njit(cache=True)
def _joint_pose(kind, axis, q, qs, out):
    """X_FM(q) of one joint into ``out`` (3 x 4)."""
    out[:, :] = 0.0
    for r in range(3):
        out[r, r] = 1.0
    if kind == REVOLUTE:
        c, s = np.cos(q[qs]), np.sin(q[qs])
        x, y, z = axis[0], axis[1], axis[2]
        t = 1.0 - c
        out[0, 0], out[0, 1], out[0, 2] = t * x * x + c, t * x * y - s * z, t * x * z + s * y
        out[1, 0], out[1, 1], out[1, 2] = t * x * y + s * z, t * y * y + c, t * y * z - s * x
        out[2, 0], out[2, 1], out[2, 2] = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    elif kind == PRISMATIC:
        for r in range(3):
            out[r, 3] = axis[r] * q[qs]
    elif kind == FLOATING:
        w, x, y, z = q[qs], q[qs + 1], q[qs + 2], q[qs + 3]
        n = w * w + x * x + y * y + z * z
        s = 2.0 / n
        out[0, 0], out[0, 1], out[0, 2] = 1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)
        out[1, 0], out[1, 1], out[1, 2] = s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)
        out[2, 0], out[2, 1], out[2, 2] = s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)
        for r in range(3):
            out[r, 3] = q[qs + 4 + r]


@numba.njit(cache=True)
def _motion_cross(v, u, out):
    """The motion cross product v x u of [w; v_O] vectors (Featherstone's crm(v) u), into out."""
    _cross(v[:3], u[:3], out, 0)
    out[3] = v[1] * u[5] - v[2] * u[4] + v[4] * u[2] - v[5] * u[1]
    out[4] = v[2] * u[3] - v[0] * u[5] + v[5] * u[0] - v[3] * u[2]
    out[5] = v[0] * u[4] - v[1] * u[3] + v[3] * u[1] - v[4] * u[0]


@numba.njit(cache=True)
def _spatial_inertia(mass, com_w, inertia_w, out):
    """The 6 x 6 spatial inertia about the world origin of a body of CoM ``com_w`` and inertia ``inertia_w`` (world)."""
    cx, cy, cz = com_w[0], com_w[1], com_w[2]
    # m [c]x [c]x^T = m (|c|^2 1 - c c^T) on top of the inertia about the CoM; m [c]x off the diagonal
    cc = cx * cx + cy * cy + cz * cz
    for r in range(3):
        for c in range(3):
            out[r, c] = inertia_w[r, c] + mass * ((cc if r == c else 0.0) - com_w[r] * com_w[c])
            out[3 + r, 3 + c] = mass if r == c else 0.0
    out[0, 3], out[0, 4], out[0, 5] = 0.0, -mass * cz, mass * cy
    out[1, 3], out[1, 4], out[1, 5] = mass * cz, 0.0, -mass * cx
    out[2, 3], out[2, 4], out[2, 5] = -mass * cy, mass * cx, 0.0
    for r in range(3):
        for c in range(3):
            out[3 + r, c] = out[c, 3 + r]


@numba.njit(cache=True)
def _forward(x, tree, work):
    """Every body's pose, spatial velocity and bias acceleration, and every dof's motion subspace, into ``work``."""
    parent, kind, x_pf, x_mb, axis, q_start, v_start, n_dof, mass, com, inertia, reflected, foot_body, x_bs = tree
    pose, vel, acc, subspace, dof_body, composite, force = work
    nb = parent.shape[0]
    nv = subspace.shape[0]
    nq = x.shape[0] - nv
    q = x[:nq]
    v = x[nq:]
    x_wf = np.empty((3, 4))
    x_fm = np.empty((3, 4))
    x_wm = np.empty((3, 4))
    ident = np.zeros((3, 4))
    for r in range(3):
        ident[r, r] = 1.0
    s = np.empty(6)
    sq = np.empty(6)
    tmp = np.empty(6)
    a = np.empty(3)
    w = np.empty(3)
    lin = np.empty(3)
    e = np.empty(3)
    # positions, velocities and bias accelerations, root to leaves
    for i in range(nb):
        p = parent[i]
        if p < 0:
            _compose(ident, x_pf[i], x_wf)
        else:
            _compose(pose[p], x_pf[i], x_wf)
        _joint_pose(kind[i], axis[i], q, q_start[i], x_fm)
        _compose(x_wf, x_fm, x_wm)
        _compose(x_wm, x_mb[i], pose[i])
        for k in range(6):
            vel[i, k] = 0.0 if p < 0 else vel[p, k]
            acc[i, k] = 0.0 if p < 0 else acc[p, k]
        vs = v_start[i]
        o = x_wm[:, 3]
        if kind[i] == REVOLUTE or kind[i] == PRISMATIC:
            for r in range(3):
                a[r] = x_wf[r, 0] * axis[i, 0] + x_wf[r, 1] * axis[i, 1] + x_wf[r, 2] * axis[i, 2]
            if kind[i] == REVOLUTE:
                s[0], s[1], s[2] = a[0], a[1], a[2]
                _cross(o, a, s, 3)
            else:
                s[0], s[1], s[2] = 0.0, 0.0, 0.0
                s[3], s[4], s[5] = a[0], a[1], a[2]
            for k in range(6):
                subspace[vs, k] = s[k]
                sq[k] = s[k] * v[vs]
                vel[i, k] += sq[k]
            _motion_cross(vel[i], sq, tmp)
            for k in range(6):
                acc[i, k] += tmp[k]
        elif kind[i] == FLOATING:  # on the world: F is a fixed frame, the velocity measured at M's origin o
            for r in range(3):
                w[r] = x_wf[r, 0] * v[vs] + x_wf[r, 1] * v[vs + 1] + x_wf[r, 2] * v[vs + 2]
                lin[r] = x_wf[r, 0] * v[vs + 3] + x_wf[r, 1] * v[vs + 4] + x_wf[r, 2] * v[vs + 5]
            for c in range(3):
                for r in range(3):
                    e[r] = x_wf[r, c]
                subspace[vs + c, :3] = e
                _cross(o, e, tmp, 0)
                subspace[vs + c, 3:] = tmp[:3]
                subspace[vs + 3 + c, :3] = 0.0
                subspace[vs + 3 + c, 3:] = e
            _cross(o, w, tmp, 0)
            for k in range(3):
                vel[i, k] += w[k]
                vel[i, 3 + k] += lin[k] + tmp[k]
            _cross(lin, w, tmp, 0)
            for k in range(3):
                acc[i, 3 + k] += tmp[k]


@numba.njit(cache=True)
def tree_dynamics(x, tree, work, mass_matrix, cv, poses, jacobians, biases):
    """M, C v and both sole frames' pose (2, 3, 4), spatial Jacobian (2, 6, nv) and bias (2, 6) at the state ``x``.

    ``tree`` and ``work`` are the plain tuples of a :class:`TreeArrays` and its :class:`TreeWork`; the outputs are
    written in place (module text).
    """
    parent, kind, x_pf, x_mb, axis, q_start, v_start, n_dof, mass, com, inertia, reflected, foot_body, x_bs = tree
    pose, vel, acc, subspace, dof_body, composite, force = work
    nb = parent.shape[0]
    nv = mass_matrix.shape[0]
    _forward(x, tree, work)
    tmp = np.empty(6)
    h = np.empty(6)
    r_w = np.empty((3, 3))
    c_w = np.empty(3)
    f = np.empty(6)
    vp = np.empty(3)
    for i in range(nb):
        # the body's spatial inertia about the world origin
        rot = pose[i]
        for r in range(3):
            c_w[r] = rot[r, 0] * com[i, 0] + rot[r, 1] * com[i, 1] + rot[r, 2] * com[i, 2] + rot[r, 3]
            for c in range(3):
                t = 0.0
                for k in range(3):
                    t += rot[r, k] * (
                        inertia[i, k, 0] * rot[c, 0] + inertia[i, k, 1] * rot[c, 1] + inertia[i, k, 2] * rot[c, 2]
                    )
                r_w[r, c] = t
        _spatial_inertia(mass[i], c_w, r_w, composite[i])
        # Newton-Euler with v_dot = 0: f = I a + v x* (I v)
        for r in range(6):
            t = 0.0
            u = 0.0
            for c in range(6):
                t += composite[i, r, c] * vel[i, c]
                u += composite[i, r, c] * acc[i, c]
            h[r] = t
            force[i, r] = u
        wv = vel[i]
        _cross(wv[:3], h[:3], tmp, 0)  # force cross: [w x n + v x f; w x f]
        _cross(wv[3:], h[3:], tmp, 3)
        for k in range(3):
            force[i, k] += tmp[k] + tmp[3 + k]
        _cross(wv[:3], h[3:], tmp, 0)
        for k in range(3):
            force[i, 3 + k] += tmp[k]
    # leaves to root: composite inertias and the forces' sums
    for i in range(nb - 1, -1, -1):
        p = parent[i]
        if p >= 0:
            for r in range(6):
                force[p, r] += force[i, r]
                for c in range(6):
                    composite[p, r, c] += composite[i, r, c]
    mass_matrix[:, :] = 0.0
    for j in range(nv):
        b = dof_body[j]
        for r in range(6):
            t = 0.0
            for c in range(6):
                t += composite[b, r, c] * subspace[j, c]
            f[r] = t
        t = 0.0
        for r in range(6):
            t += subspace[j, r] * force[b, r]
        cv[j] = t
        a = b
        while a >= 0:  # the dofs of the body and of its ancestors
            for k in range(v_start[a], v_start[a] + n_dof[a]):
                t = 0.0
                for r in range(6):
                    t += subspace[k, r] * f[r]
                mass_matrix[k, j] = t
                mass_matrix[j, k] = t
            a = parent[a]
        mass_matrix[j, j] += reflected[j]
    # the sole frames
    for side in range(2):
        b = foot_body[side]
        _compose(pose[b], x_bs[side], poses[side])
        ps = poses[side][:, 3]
        jacobians[side, :, :] = 0.0
        a = b
        while a >= 0:
            for k in range(v_start[a], v_start[a] + n_dof[a]):
                _cross(subspace[k, :3], ps, tmp, 0)
                for r in range(3):
                    jacobians[side, r, k] = subspace[k, r]
                    jacobians[side, 3 + r, k] = subspace[k, 3 + r] + tmp[r]
            a = parent[a]
        wv = vel[b]
        av = acc[b]
        _cross(wv[:3], ps, tmp, 0)
        for r in range(3):
            vp[r] = wv[3 + r] + tmp[r]
        _cross(av[:3], ps, tmp, 0)
        _cross(wv[:3], vp, tmp, 3)
        for r in range(3):
            biases[side, r] = av[r]
            biases[side, 3 + r] = av[3 + r] + tmp[r] + tmp[3 + r]


@numba.njit(cache=True)
def tree_com(x, tree, work, com_out, vcom_out) -> None:
    """The CoM's position and velocity in the world at the state ``x`` into ``com_out`` and ``vcom_out`` (3,)."""
    mass, com = tree[8], tree[9]
    pose, vel = work[0], work[1]
    _forward(x, tree, work)
    total = 0.0
    c = np.empty(3)
    for a in range(3):
        com_out[a] = 0.0
        vcom_out[a] = 0.0
    for i in range(mass.shape[0]):
        m = mass[i]
        if m == 0.0:
            continue
        total += m
        for r in range(3):
            c[r] = pose[i, r, 0] * com[i, 0] + pose[i, r, 1] * com[i, 1] + pose[i, r, 2] * com[i, 2] + pose[i, r, 3]
        w0, w1, w2 = vel[i, 0], vel[i, 1], vel[i, 2]
        com_out[0] += m * c[0]
        com_out[1] += m * c[1]
        com_out[2] += m * c[2]
        vcom_out[0] += m * (vel[i, 3] + w1 * c[2] - w2 * c[1])  # v_O + w x c
        vcom_out[1] += m * (vel[i, 4] + w2 * c[0] - w0 * c[2])
        vcom_out[2] += m * (vel[i, 5] + w0 * c[1] - w1 * c[0])
    for a in range(3):
        com_out[a] /= total
        vcom_out[a] /= total
