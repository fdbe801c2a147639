"""The legs' centroidal angular momentum along a planned motion, from the robot's full kinematics.

:func:`drake_lipm.robot.momentum.foot_momentum_gains` linearizes the momentum at the nominal posture. On
the humanoid that is 30 % off in the middle of a swing (the swing knee bends to lift the foot, the
stance leg leans, the CoM plane is lowered): measured on Kajita's circle, the pitch momentum
peaked at 3.7 kg m^2/s against the nominal model's 4.9, and the multibody ZMP strayed 3-5 cm from
its reference in every single support, since the CoM plan paid for momentum the legs never had.

Here the posture itself is solved along the plan. With the pelvis orientation, both sole poses and
the CoM position given (18 task coordinates for 18 velocities: 6 of the floating base, 12 of the
joints), the posture q is fixed, and Newton's method on the 15 position residuals (the pelvis
orientation is set directly) finds it from the previous sample. At q the task Jacobian J (pelvis
angular velocity, both soles' spatial velocities, CoM velocity) is square, and

    h = H(q) J(q)^-1 [w_pelvis; V_left; V_right; c_dot]

is the exact angular momentum about the CoM (H: the rows of the mass matrix that give the
floating base's angular momentum, shifted from the base origin to the CoM). :class:`MomentumMap`
returns the 3 x 18 matrix A = H J^-1 on a time grid; the pattern interpolates it and multiplies the
planned velocities (:meth:`drake_lipm.planners.pattern.WalkingPattern._momentum`).

The pattern uses the roll and pitch rows (they move the ZMP), with the world-frame velocities of
the plan (:func:`task_velocities`: the pelvis turning with the heading and its counter-yaw, the
soles, the CoM). The yaw row stays the nominal model's, with which the counter-yaw and its
locked yaw inertia I_z were measured (drake_lipm.planners.pattern.WalkingPattern._momentum).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from drake_lipm.errors import RobotModelError
from drake_lipm.qp.kkt import cholesky_in_place, solve_factored
from drake_lipm.robot.description import RobotDescription
from drake_lipm.robot.momentum import nominal_model
from drake_lipm.robot.rigid_body import tree_dynamics, tree_from_plant, tree_work

NEWTON_ITERATIONS = 6
NEWTON_TOLERANCE_M = 1e-5
NEWTON_DAMPING = 1e-8
MAX_STEP = 0.3
"""Largest change of a joint angle (rad) or of the pelvis position (m) in one Newton step."""
KNEE_LEAST_RAD = 0.2
"""Least knee bend of a solved posture (half the controller's default knee_min_rad)."""
LOWER_STEP_M = 0.01
LOWER_ATTEMPTS = 15
"""A pose out of reach is solved with the CoM lowered by LOWER_STEP_M up to this many times."""
TASK_SIZE = 18
"""[w_pelvis (3); left sole (w, v) (6); right sole (w, v) (6); c_dot (3)]."""


@numba.njit(cache=True)
def posture_residual(pose_l, pose_r, com_now, rot_des, pos_des, com_des, err) -> float:
    """Write the 15 residuals of :meth:`MomentumMap.solve_posture` into ``err``; return the largest magnitude.

    Infinity when a residual is not a number (a NaN never counts as met).

    ``pose_*``: each sole's 3 x 4 pose in the world; ``rot_des`` (2, 3, 3) and ``pos_des`` (2, 3) their targets,
    ``com_now`` and ``com_des`` the CoM. Per sole the orientation error (the axial part of R R_des^T) and the
    position error, then the CoM's (world frame).
    """
    r = np.empty((3, 3))
    for side in range(2):
        pose = pose_l if side == 0 else pose_r
        for i in range(3):
            for j in range(3):
                r[i, j] = (
                    pose[i, 0] * rot_des[side, j, 0]
                    + pose[i, 1] * rot_des[side, j, 1]
                    + pose[i, 2] * rot_des[side, j, 2]
                )
        o = 6 * side
        err[o] = 0.5 * (r[2, 1] - r[1, 2])
        err[o + 1] = 0.5 * (r[0, 2] - r[2, 0])
        err[o + 2] = 0.5 * (r[1, 0] - r[0, 1])
        for a in range(3):
            err[o + 3 + a] = pose[a, 3] - pos_des[side, a]
    for a in range(3):
        err[12 + a] = com_now[a] - com_des[a]
    largest = 0.0
    for i in range(15):
        e = abs(err[i])
        if e != e:
            return np.inf
        largest = max(largest, e)
    return largest


@numba.njit(cache=True)
def newton_step(q, err, jac_l, jac_r, jac_com, damping, max_step, work) -> bool:
    """One damped Newton step on q (in place) from the residuals ``err`` (:func:`posture_residual`).

    ``jac_*``: the soles' (6, nv) spatial Jacobians and the CoM's (3, nv), with respect to v. The unknowns are v[3:]
    (the pelvis orientation is held: its angular velocity is 0), applied to q[4:] (the base position, then the
    joints). The step solves (J^T J + damping I) s = -J^T e and is scaled down to at most ``max_step`` in any
    entry. ``work``: a (15, 31) scratch array. False if J^T J + damping I is not positive definite.
    """
    jac = work[:, 16:]
    for j in range(15):
        for i in range(6):
            jac[i, j] = jac_l[i, 3 + j]
            jac[6 + i, j] = jac_r[i, 3 + j]
        for i in range(3):
            jac[12 + i, j] = jac_com[i, 3 + j]
    normal = work[:, :15]
    step = work[:, 15]
    for a in range(15):
        s = 0.0
        for i in range(15):
            s -= jac[i, a] * err[i]
        step[a] = s
        for b in range(a + 1):
            s = 0.0
            for i in range(15):
                s += jac[i, a] * jac[i, b]
            normal[a, b] = s
        normal[a, a] += damping
    if not cholesky_in_place(normal, 15):
        return False
    solve_factored(normal, 15, step)
    largest = 1e-12
    for i in range(15):
        largest = max(largest, abs(step[i]))
    scale = min(1.0, max_step / largest)
    for i in range(15):
        q[4 + i] += scale * step[i]
    return True


@numba.njit(cache=True)
def posture_kinematics(q, x, tree, tree_work_, out, mass_kg, com):
    """The compiled tree at posture q, at rest, into ``out`` (M, C v, poses, Jacobians, biases); the CoM into ``com``.

    The CoM is p_Bo + (M[2, 4], M[0, 5], M[1, 3]) / m (the floating-base identity of controllers.model).
    """
    mass_matrix, cv, poses, jacobians, biases = out
    for i in range(q.shape[0]):
        x[i] = q[i]
    tree_dynamics(x, tree, tree_work_, mass_matrix, cv, poses, jacobians, biases)
    com[0] = q[4] + mass_matrix[2, 4] / mass_kg
    com[1] = q[5] + mass_matrix[0, 5] / mass_kg
    com[2] = q[6] + mass_matrix[1, 3] / mass_kg


@numba.njit(cache=True)
def newton_solve(q, com_des, rot_des, pos_des, x, tree, tree_work_, out, mass_kg, err, work, prm) -> bool:
    """Damped Newton steps on q (in place) toward the soles' and the CoM's targets; True when they are met.

    Each step: the tree's kinematics (:func:`posture_kinematics`), the residuals (:func:`posture_residual`) and,
    unless they are met, one :func:`newton_step`. ``prm``: (iterations, tolerance, damping, max_step).
    """
    iterations, tolerance, damping, max_step = int(prm[0]), prm[1], prm[2], prm[3]
    mass_matrix, poses, jacobians = out[0], out[2], out[3]
    nv = mass_matrix.shape[0]
    com = np.empty(3)
    jac_com = np.empty((3, nv))
    for it in range(iterations + 1):
        posture_kinematics(q, x, tree, tree_work_, out, mass_kg, com)
        if posture_residual(poses[0], poses[1], com, rot_des, pos_des, com_des, err) < tolerance:
            return True
        if it == iterations:
            return False
        for r in range(3):
            for c in range(nv):
                jac_com[r, c] = mass_matrix[3 + r, c] / mass_kg
        if not newton_step(q, err, jacobians[0], jacobians[1], jac_com, damping, max_step, work):
            return False
    return False


@numba.njit(cache=True)
def momentum_matrix_at(q, x, tree, tree_work_, out, mass_kg, result) -> None:
    """(3, 18) A = H J^-1 at posture q into ``result`` (:meth:`MomentumMap.momentum_matrix`)."""
    mass_matrix, jacobians = out[0], out[3]
    nv = mass_matrix.shape[0]
    com = np.empty(3)
    posture_kinematics(q, x, tree, tree_work_, out, mass_kg, com)
    ax, ay, az = com[0] - q[4], com[1] - q[5], com[2] - q[6]
    h_rows = np.empty((nv, 3))  # H^T: the angular momentum about the CoM, L_Bo - arm x P
    for c in range(nv):
        px, py, pz = mass_matrix[3, c], mass_matrix[4, c], mass_matrix[5, c]
        h_rows[c, 0] = mass_matrix[0, c] - (ay * pz - az * py)
        h_rows[c, 1] = mass_matrix[1, c] - (az * px - ax * pz)
        h_rows[c, 2] = mass_matrix[2, c] - (ax * py - ay * px)
    task_t = np.zeros((nv, nv))  # J^T: pelvis w, left sole [w; v], right sole [w; v], CoM
    for c in range(nv):
        if c < 3:
            task_t[c, c] = 1.0
        for r in range(6):
            task_t[c, 3 + r] = jacobians[0, r, c]
            task_t[c, 9 + r] = jacobians[1, r, c]
        for r in range(3):
            task_t[c, 15 + r] = mass_matrix[3 + r, c] / mass_kg
    solved = np.linalg.solve(task_t, h_rows)
    for r in range(3):
        for c in range(nv):
            result[r, c] = solved[c, r]


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _yaw_quaternion(yaw: float) -> np.ndarray:
    """(w, x, y, z) of the rotation by ``yaw`` about z, in Drake's canonical form (w >= 0)."""
    w, z = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([w, 0.0, 0.0, z]) if w >= 0.0 else np.array([-w, 0.0, 0.0, -z])


class MomentumMap:
    """Postures and momentum matrices of a robot along planned CoM, pelvis and sole poses.

    Robots with two 6-DOF legs and a quaternion floating base first in q and v (both of this
    project's 12-DOF bipeds); anything else is a :class:`~drake_lipm.errors.RobotModelError`.
    """

    def __deepcopy__(self, memo):
        """The same model: it holds no state of a run (a planner's context copies its plan, not its robot)."""
        return self

    def __init__(self, robot: RobotDescription):
        self.robot = robot
        self.plant, self.model, self.context = nominal_model(robot)
        plant = self.plant
        self.nv = plant.num_velocities()
        base = plant.GetBodyByName(robot.base_body, self.model)
        if (
            self.nv != TASK_SIZE
            or not base.is_floating_base_body()
            or not base.has_quaternion_dofs()
            or base.floating_positions_start() != 0
            or base.floating_velocities_start_in_v() != 0
        ):
            raise RobotModelError(
                f"{robot.name}: the kinematic momentum model needs a quaternion floating base first and "
                f"two 6-DOF legs ({TASK_SIZE} velocities), not {self.nv}"
            )
        self.lowered = 0
        """Poses solved with a lowered CoM (out of the legs' reach, or a knee nearly straight)."""
        self.unsolved = 0
        """Poses with no posture at all: their matrix is the previous pose's (MomentumMap.matrices)."""
        self._knees = np.array(
            [plant.GetJointByName(name, self.model).position_start() for name in robot.knee_joints], dtype=int
        )
        self._work = np.zeros((15, 31))
        self._err = np.zeros(15)
        self._soles = [plant.GetFrameByName(robot.feet[s].sole_frame, self.model) for s in ("left", "right")]
        self.q_nominal = plant.GetPositions(self.context)
        self._mass_kg = plant.CalcTotalMass(self.context)
        tree = tree_from_plant(plant, self.model, tuple(self._soles))
        self._tree, self._tree_work = tuple(tree), tuple(tree_work(tree))
        self._x = np.zeros(plant.num_positions() + self.nv)  # at rest: only the positions matter
        self._newton_prm = np.array([NEWTON_ITERATIONS, NEWTON_TOLERANCE_M, NEWTON_DAMPING, MAX_STEP], dtype=float)
        self._tree_out = (  # M, C v, sole poses, sole Jacobians, sole biases
            np.zeros((self.nv, self.nv)),
            np.zeros(self.nv),
            np.zeros((2, 3, 4)),
            np.zeros((2, 6, self.nv)),
            np.zeros((2, 6)),
        )
        com = plant.CalcCenterOfMassPositionInWorld(self.context)
        self._base_from_com = self.q_nominal[4:7] - com
        """The pelvis origin relative to the CoM at the nominal posture, heading frame (a first guess)."""

    # ------------------------------------------------------------------ kinematics
    def solve_posture(self, q_guess: np.ndarray, com: np.ndarray, base_yaw: float, soles: list) -> np.ndarray:
        """Q with the pelvis upright at ``base_yaw``, the CoM at ``com`` and each sole at (yaw, position).

        ``soles``: [(yaw_rad, xyz), (yaw_rad, xyz)] for left and right, soles flat. Damped Newton steps
        on the positions from ``q_guess`` (the pelvis orientation is set exactly). A pose beyond the
        legs' reach, or one that leaves a knee (sidecar ``knee_joints``) bent less than
        ``KNEE_LEAST_RAD``, is solved with the CoM lowered in steps of ``LOWER_STEP_M`` instead and
        counted in :attr:`lowered`: near a straight knee the joint rates, and so the momentum, blow up,
        and the planner lowers such a plan's CoM plane anyway (drake_lipm.robot.reach).
        """
        q = np.array(q_guess, dtype=float)
        q[:4] = _yaw_quaternion(base_yaw)
        targets = [(_rot_z(yaw), np.asarray(p, dtype=float)) for yaw, p in soles]
        com = np.array(com, dtype=float)
        for attempt in range(LOWER_ATTEMPTS + 1):
            if attempt > 0:  # from the nominal posture again: a failed solve may have bent a knee backwards
                q = self.first_guess(com, base_yaw)
            if self._newton(q, com, targets) and np.min(q[self._knees], initial=np.inf) >= KNEE_LEAST_RAD:
                return q
            if attempt == 0:
                self.lowered += 1
                continue  # the same height once more from the nominal posture
            com[2] -= LOWER_STEP_M
        raise RobotModelError(
            f"{self.robot.name}: no posture puts the CoM within {LOWER_ATTEMPTS * LOWER_STEP_M:.2f} m below "
            f"{np.round(com + [0, 0, LOWER_ATTEMPTS * LOWER_STEP_M], 3)} over the planned soles"
        )

    def first_guess(self, com: np.ndarray, base_yaw: float) -> np.ndarray:
        """The nominal posture with the pelvis turned to ``base_yaw`` and placed for the CoM at ``com``."""
        q = self.q_nominal.copy()
        q[:4] = _yaw_quaternion(base_yaw)
        q[4:7] = np.asarray(com, dtype=float) + _rot_z(base_yaw) @ self._base_from_com
        return q

    def _newton(self, q: np.ndarray, com: np.ndarray, targets: list) -> bool:
        """Damped Newton steps on q (in place) toward the targets; True when they are met (:func:`newton_solve`)."""
        rot_des = np.array([rot for rot, _ in targets])
        pos_des = np.array([p for _, p in targets])
        return newton_solve(
            q, com, rot_des, pos_des, self._x, self._tree, self._tree_work, self._tree_out, self._mass_kg, self._err,
            self._work, self._newton_prm,
        )  # fmt: skip

    def momentum_matrix(self, q: np.ndarray) -> np.ndarray:
        """(3, 18) A with h_about_CoM = A [w_pelvis; V_left; V_right; c_dot] at posture q."""
        result = np.empty((3, TASK_SIZE))
        q = np.asarray(q, dtype=float)
        momentum_matrix_at(q, self._x, self._tree, self._tree_work, self._tree_out, self._mass_kg, result)
        return result

    # ------------------------------------------------------------------ along a plan
    def matrices(self, com: np.ndarray, base_yaw: np.ndarray, sole_yaw: list, sole_pos: list) -> np.ndarray:
        """(m, 3, 18) momentum matrices at m poses.

        ``com`` (m, 3), ``base_yaw`` (m,) the upright pelvis's yaw, ``sole_yaw`` and ``sole_pos``: [left, right]
        of (m,) and (m, 3). Each posture starts from the previous one.
        """
        m = len(com)
        out = np.empty((m, 3, TASK_SIZE))
        q = self.first_guess(com[0], base_yaw[0])
        last = None
        for j in range(m):
            soles = [(sole_yaw[i][j], sole_pos[i][j]) for i in range(2)]
            try:
                q = self.solve_posture(q, com[j], base_yaw[j], soles)
            except RobotModelError:
                # no posture (a replanned foothold far off): keep the previous sample's matrix and count it
                self.unsolved += 1
                q = self.first_guess(com[j], base_yaw[j])
                out[j] = last if last is not None else self.momentum_matrix(q)
                continue
            out[j] = last = self.momentum_matrix(q)
        return out


def task_velocities(pelvis_yaw_rate, sole_yaw_rate: list, sole_vel: list, com_vel: np.ndarray) -> np.ndarray:
    """(n, 18) world-frame task velocities of an upright pelvis and flat soles: [w_pelvis; V_left; V_right; c_dot].

    The pelvis and each sole turn about the vertical only (``*_yaw_rate`` (n,)); ``sole_vel`` [left, right]
    and ``com_vel`` are (n, 3).
    """
    n = len(com_vel)
    out = np.zeros((n, TASK_SIZE))
    out[:, 2] = pelvis_yaw_rate
    for i in range(2):
        out[:, 3 + 6 * i + 2] = sole_yaw_rate[i]
        out[:, 6 + 6 * i : 9 + 6 * i] = sole_vel[i]
    out[:, 15:] = com_vel
    return out
