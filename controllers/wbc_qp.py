"""The whole-body QP, assembled apart from its solver (pure numpy).

Decision variables x = [v_dot (nv), f (3 per active sole-corner contact point)]. The joint torques
are eliminated: only the 6 floating-base rows of the dynamics
M(q) v_dot + C(q, v) v - tau_g(q) = B tau + sum_i J_i^T f_i are kept as equalities, and
tau = S (M v_dot + h - J^T f) is recovered afterwards from the actuated rows (S selects them; the
robots here have one actuator per joint, so B's joint block is the identity). Eliminating tau
shrinks the QP by 12 variables and 12 equalities (drake-notes: 24-36 us instead of 38-56 us per
solve) without changing its optimum, since the torque limits become inequalities on (v_dot, f).

Constraints:
  * floating-base dynamics (6 equalities);
  * no-slip of each stance sole: J_s v_dot + Jdot_s v = -K_contact J_s v on its spatial velocity
    (6 equalities per foot; the 12 corner rows of a rigid foot are rank-deficient and, with the
    stabilizing term, inconsistent when the foot rotates, which makes the QP infeasible);
  * friction pyramid per corner |f_x|, |f_y| <= (mu / sqrt 2) f_z: the pyramid inscribed in the true
    cone, so ||f_t|| <= mu f_z holds for every feasible force; f_z >= f_min;
  * |tau| <= the URDF effort limits.
Because every corner's normal force is >= 0, each foot's CoP is a convex combination of its corners
and so lies inside its sole.

Cost: sum over tasks of w ||A x - b||^2 (stacked, one A^T A), plus force regularization.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.errors import DrakeLipmError


class QpFailure(DrakeLipmError):
    """The whole-body QP could not be solved; carries the problem and the solver's status."""

    def __init__(self, message: str, problem=None, status: str = ""):
        super().__init__(message)
        self.problem = problem
        self.status = status


@dataclasses.dataclass
class Task:
    """A least-squares task weight * ||A x - b||^2; A has nv columns (on v_dot) or nv + 3 n_c (on v_dot and f)."""

    name: str
    a: np.ndarray
    b: np.ndarray
    weight: float


@dataclasses.dataclass
class WbcQp:
    """min 1/2 x^T P x + q^T x  s.t.  A x = b,  G x <= h."""

    p: np.ndarray
    q: np.ndarray
    a: np.ndarray
    b: np.ndarray
    g: np.ndarray
    h: np.ndarray
    nv: int
    n_contacts: int
    torque_map: tuple
    """(T_vdot, T_f, t0): tau = T_vdot v_dot + T_f f + t0."""

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return self.p.shape[0]


@dataclasses.dataclass
class WbcSolution:
    """Solved accelerations (nv), corner forces (n_contacts, 3) in the world frame, joint torques."""

    vdot: np.ndarray
    forces: np.ndarray
    tau: np.ndarray


def build_wbc_qp(
    mass_matrix: np.ndarray,
    bias: np.ndarray,
    actuated_rows: np.ndarray,
    contact_jacobian: np.ndarray,
    stance_jacobian: np.ndarray,
    stance_bias: np.ndarray,
    stance_velocity: np.ndarray,
    tasks: list,
    mu: float,
    f_min_N: float,
    tau_limit: np.ndarray,
    contact_gain: float = 20.0,
    force_weight: float = 1e-5,
) -> WbcQp:
    """Assemble the QP.

    Args:
        mass_matrix: M(q), (nv, nv).
        bias: C(q, v) v - tau_g(q), (nv,), so that M v_dot + bias = B tau + J^T f.
        actuated_rows: indices of the velocity rows driven by the actuators, in actuator order.
        contact_jacobian: stacked translational Jacobians of the stance corners, (3 n_c, nv), world frame.
        stance_jacobian: stacked spatial-velocity Jacobians of the stance soles, (6 n_feet, nv).
        stance_bias: their Jdot v, (6 n_feet,).
        stance_velocity: their J v, (6 n_feet,).
        tasks: list of :class:`Task` on v_dot.
        mu: friction coefficient the controller assumes, one value or one per corner.
        f_min_N: least normal force per stance corner, N.
        tau_limit: effort limits per actuator, N m or N.
        contact_gain: K of the stabilized no-slip condition, 1/s.
        force_weight: weight of ||f||^2, 1/N^2.
    """
    nv = mass_matrix.shape[0]
    nf = contact_jacobian.shape[0]
    n_c = nf // 3
    n = nv + nf
    base = np.setdiff1d(np.arange(nv), actuated_rows)
    jt = contact_jacobian.T
    # equalities: floating-base dynamics, then the stance soles' no-slip
    ns = stance_jacobian.shape[0]
    a_eq = np.zeros((len(base) + ns, n))
    b_eq = np.zeros(len(base) + ns)
    a_eq[: len(base), :nv] = mass_matrix[base]
    a_eq[: len(base), nv:] = -jt[base]
    b_eq[: len(base)] = -bias[base]
    a_eq[len(base) :, :nv] = stance_jacobian
    b_eq[len(base) :] = -stance_bias - contact_gain * stance_velocity
    # inequalities: friction pyramid (4 rows) and f_z >= f_min per corner, then torque limits
    mu_in = np.broadcast_to(np.asarray(mu, dtype=float), (n_c,)) / math.sqrt(2.0)
    g = np.zeros((5 * n_c + 2 * len(actuated_rows), n))
    h = np.zeros(g.shape[0])
    for i in range(n_c):
        c = nv + 3 * i
        r = 5 * i
        for k, (axis, sign) in enumerate(((0, 1), (0, -1), (1, 1), (1, -1))):
            g[r + k, c + axis] = sign
            g[r + k, c + 2] = -mu_in[i]
        g[r + 4, c + 2] = -1.0
        h[r + 4] = -f_min_N
    t_vdot = mass_matrix[actuated_rows]
    t_f = -jt[actuated_rows]
    t0 = bias[actuated_rows]
    r = 5 * n_c
    m = len(actuated_rows)
    g[r : r + m, :nv], g[r : r + m, nv:] = t_vdot, t_f
    h[r : r + m] = tau_limit - t0
    g[r + m :, :nv], g[r + m :, nv:] = -t_vdot, -t_f
    h[r + m :] = tau_limit + t0
    # cost
    p = np.zeros((n, n))
    q = np.zeros(n)
    if tasks:
        a_stack = np.zeros((sum(t.a.shape[0] for t in tasks), n))
        b_stack = np.zeros(a_stack.shape[0])
        r = 0
        for t in tasks:
            w = math.sqrt(t.weight)
            a_stack[r : r + t.a.shape[0], : t.a.shape[1]] = w * t.a
            b_stack[r : r + t.a.shape[0]] = w * t.b
            r += t.a.shape[0]
        p[:, :] = 2.0 * a_stack.T @ a_stack
        q[:] = -2.0 * a_stack.T @ b_stack
    p[nv:, nv:] += 2.0 * force_weight * np.eye(nf)
    p[:nv, :nv] += 2e-8 * np.eye(nv)  # keeps P positive definite for the dense solvers
    return WbcQp(p, q, a_eq, b_eq, g, h, nv, n_c, (t_vdot, t_f, t0))


def solve_wbc_qp(problem: WbcQp, solver: str = "daqp") -> WbcSolution:
    """Solve with qpsolvers; raise :class:`QpFailure` when the solver finds no solution."""
    import qpsolvers

    try:
        x = qpsolvers.solve_qp(problem.p, problem.q, problem.g, problem.h, problem.a, problem.b, solver=solver)
    except Exception as err:  # a solver's own exception
        raise QpFailure(f"whole-body QP: {solver} raised {err}", problem, "error") from err
    if x is None or not np.all(np.isfinite(x)):
        raise QpFailure(f"whole-body QP: {solver} found no solution (infeasible or failed)", problem, "infeasible")
    vdot, f = x[: problem.nv], x[problem.nv :]
    t_vdot, t_f, t0 = problem.torque_map
    tau = t_vdot @ vdot + t_f @ f + t0
    return WbcSolution(vdot, f.reshape(-1, 3), tau)
