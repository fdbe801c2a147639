"""The whole-body QP, assembled apart from its solver (preallocated; the per-tick arithmetic compiled).

Decision variables x = [v_dot (nv), f (3 per active sole-corner contact point)]. The joint torques
are eliminated: only the 6 floating-base rows of the dynamics
M(q) v_dot + C(q, v) v - tau_g(q) = B tau + sum_i J_i^T f_i are kept as equalities, and
tau = S (M v_dot + h - J^T f) is recovered afterwards from the actuated rows (S selects them; the
robots here have one actuator per joint, so B's joint block is the identity). Eliminating tau
shrinks the QP by 12 variables and 12 equalities (docs/drake-notes.md: 24-36 us instead of 38-56 us per
solve) without changing its optimum, since the torque limits become inequalities on (v_dot, f).

Constraints:
  * floating-base dynamics (6 equalities);
  * no-slip of each stance sole: J_s v_dot + Jdot_s v = -K_contact J_s v on its spatial velocity
    (6 equalities per foot; the 12 corner rows of a rigid foot are rank-deficient and, with the
    stabilizing term, inconsistent when the foot rotates, which makes the QP infeasible); a point foot
    has 3, on its contact point's velocity (a pivot: no moment rows, no CoP), and one force;
  * friction pyramid per corner |f_x|, |f_y| <= (mu / sqrt 2) f_z: the pyramid inscribed in the true
    cone, so ||f_t|| <= mu f_z holds for every feasible force; f_z >= f_min;
  * |tau| <= the URDF effort limits;
  * the joints' accelerations within bounds that stop each joint at its URDF position limit
    (``controllers.wbc_tick`` computes them; without them the stance knee ran into its stop at full
    extension and Drake's limit impulse kicked the robot);
  * in double support, optionally, a cap on one foot's total normal force (the controller caps the
    foot the plan is unloading, so that lift-off does not remove a load the QP still put there).
Because every corner's normal force is >= 0, each foot's CoP is a convex combination of its corners
and so lies inside its sole.

Cost: sum over tasks of w ||A x - b||^2, stacked in ``task_a``, ``task_b`` (each row pre-scaled by sqrt w) so
that the cost is one A^T A and one A^T b, plus force regularization.

:class:`WbcQpBuffers` holds every array of one contact configuration, allocated once: the
constant parts (friction rows, f_min, torque-limit signs, regularization) are written at
construction, and a control tick writes only M, the Jacobian blocks and right-hand sides
(:func:`controllers.wbc_tick.control_tick`, one compiled call).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controllers.wbc_tick import QpArrays, assemble_rows, torques
from drake_lipm.errors import DrakeLipmFailure
from drake_lipm.qp.backends import EQUALITY, NO_BOUND


class QpFailure(DrakeLipmFailure):
    """The whole-body QP could not be solved; carries the problem and the solver's status."""

    def __init__(self, message: str, problem=None, status: str = ""):
        super().__init__(message)
        self.problem = problem
        self.status = status


@dataclasses.dataclass
class WbcQp:
    """min 1/2 x^T P x + q^T x  s.t.  A x = b,  G x <= h.

    ``constraints`` = [A; G] and ``upper`` = [b; h] are the stacked arrays a dense solver takes
    (``a``, ``g``, ``b``, ``h`` are views into them); ``sense`` marks the equality rows.
    """

    p: np.ndarray
    q: np.ndarray
    constraints: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    sense: np.ndarray
    n_eq: int
    nv: int
    n_contacts: int
    torque_rows: np.ndarray
    """tau = torque_rows @ x + torque_offset."""
    torque_offset: np.ndarray
    first_torque_row: int
    """The torque-limit and joint-limit rows come last, from this row: a solver may first solve without them."""
    first_joint_row: int = -1
    """The joint-limit rows (the very last ones), from this row."""

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return self.p.shape[0]

    @property
    def a(self) -> np.ndarray:
        """Equality matrix."""
        return self.constraints[: self.n_eq]

    @property
    def b(self) -> np.ndarray:
        """Equality right-hand side."""
        return self.upper[: self.n_eq]

    @property
    def g(self) -> np.ndarray:
        """Inequality matrix (G x <= h)."""
        return self.constraints[self.n_eq :]

    @property
    def h(self) -> np.ndarray:
        """Inequality bound."""
        return self.upper[self.n_eq :]


@dataclasses.dataclass
class WbcSolution:
    """Solved accelerations (nv), corner forces (n_contacts, 3) in the world frame, joint torques."""

    vdot: np.ndarray
    forces: np.ndarray
    tau: np.ndarray


class WbcQpBuffers:
    """Every array of the QP of one contact configuration, allocated once (see the module text).

    A tick fills ``task_a`` / ``task_b`` (rows already scaled by sqrt of their weight; rows that a
    task does not use stay as the caller left them), optionally calls :meth:`set_mu`, then
    :meth:`assemble`. Row offsets: the friction pyramids from ``friction_row`` (5 a contact), the load caps from
    ``caps_row`` (double support), the torque limits from ``torque_row``, the joint bounds from ``joint_row``.
    """

    def __init__(
        self,
        nv: int,
        actuated_rows: np.ndarray,
        n_contacts: int,
        n_stance_rows: int,
        n_task_rows: int,
        mu,
        f_min_N: float,
        tau_limit: np.ndarray,
        force_weight: float = 1e-5,
        rows_per_foot: int = 6,
    ):
        self.nv = nv
        self.n_contacts = n_contacts
        n = nv + 3 * n_contacts
        self.actuated_rows = np.asarray(actuated_rows)
        self.base_rows = np.setdiff1d(np.arange(nv), self.actuated_rows)
        n_base, n_u = len(self.base_rows), len(self.actuated_rows)
        n_eq = n_base + n_stance_rows
        self.friction_row = n_eq
        n_feet = n_stance_rows // rows_per_foot
        self.caps_row = n_eq + 5 * n_contacts
        self.torque_row = self.caps_row + (n_feet if n_feet > 1 else 0)  # torque-limit rows last (screened solves)
        self.joint_row = self.torque_row + 2 * n_u  # then the joint-acceleration bounds (screened too)
        n_con = self.joint_row + 2 * n_u
        self.constraints = np.zeros((n_con, n))
        self.upper = np.zeros(n_con)
        self.lower = np.full(n_con, -NO_BOUND)
        self.sense = np.zeros(n_con, dtype=np.intc)
        self.sense[:n_eq] = EQUALITY
        c, r0 = self.constraints, self.friction_row
        for i in range(n_contacts):
            col, r = nv + 3 * i, r0 + 5 * i
            c[r, col], c[r + 1, col], c[r + 2, col + 1], c[r + 3, col + 1] = 1.0, -1.0, 1.0, -1.0
            c[r + 4, col + 2] = -1.0
            self.upper[r + 4] = -f_min_N
        self._mu_rows = (r0 + 5 * np.arange(n_contacts)[:, None] + np.arange(4)[None, :]).ravel()
        self._mu_cols = np.repeat(nv + 3 * np.arange(n_contacts) + 2, 4)
        self.set_mu(mu)
        jl = self.joint_row
        self.constraints[jl + np.arange(n_u), self.actuated_rows] = -1.0  # -q_ddot <= -lower
        self.constraints[jl + n_u + np.arange(n_u), self.actuated_rows] = 1.0  # q_ddot <= upper
        self.upper[jl:] = NO_BOUND
        per_foot = n_contacts // max(n_feet, 1)
        for k in range(self.torque_row - self.caps_row):  # one foot's total normal force <= its cap
            self.constraints[self.caps_row + k, nv + 3 * per_foot * k + 2 : nv + 3 * per_foot * (k + 1) : 3] = 1.0
            self.upper[self.caps_row + k] = NO_BOUND
        self.tau_limit = np.asarray(tau_limit, dtype=float)
        self.torque_offset = np.zeros(n_u)
        self.task_a = np.zeros((n_task_rows, n))
        self.task_b = np.zeros(n_task_rows)
        self.p = np.zeros((n, n))
        self.q = np.zeros(n)
        self.regularization = np.zeros(n)
        """Added to P's diagonal: keeps P positive definite for the dense solvers, and the force regularization."""
        self.regularization[:nv] = 2e-8
        self.regularization[nv:] = 2.0 * force_weight
        self.arrays = tuple(
            QpArrays(
                self.constraints,
                self.upper,
                self.torque_offset,
                self.p,
                self.q,
                self.task_a,
                self.task_b,
                self.regularization,
                self.tau_limit,
                self.base_rows.astype(np.int64),
                self.actuated_rows.astype(np.int64),
            )
        )
        """The same arrays as one tuple, what the compiled tick takes (controllers.wbc_tick.QpArrays)."""
        self.problem = WbcQp(
            self.p,
            self.q,
            self.constraints,
            self.upper,
            self.lower,
            self.sense,
            n_eq,
            nv,
            n_contacts,
            self.constraints[self.torque_row : self.torque_row + n_u],
            self.torque_offset,
            self.torque_row,
            self.joint_row,
        )

    def set_mu(self, mu) -> None:
        """Friction coefficient the pyramid uses: one value or one per corner."""
        mu_in = np.broadcast_to(np.asarray(mu, dtype=float), (self.n_contacts,)) / math.sqrt(2.0)
        self.constraints[self._mu_rows, self._mu_cols] = -np.repeat(mu_in, 4)

    def assemble(
        self,
        mass_matrix: np.ndarray,
        bias: np.ndarray,
        contact_jacobian: np.ndarray,
        stance_jacobian: np.ndarray,
        stance_bias: np.ndarray,
        stance_velocity: np.ndarray,
        contact_gain: float,
    ) -> WbcQp:
        """Write the tick's constraint blocks and the cost; return the (shared) problem (wbc_tick.assemble_rows).

        The friction, load-cap and joint-bound rows are the caller's (the controller's tick writes them in the
        same compiled call, :func:`controllers.wbc_tick.control_tick`).
        """
        assemble_rows(
            self.arrays,
            self.problem.n_eq,
            self.torque_row,
            mass_matrix,
            bias,
            contact_jacobian,
            stance_jacobian,
            stance_bias,
            stance_velocity,
            float(contact_gain),
        )
        return self.problem


def solution_from_x(problem: WbcQp, x: np.ndarray) -> WbcSolution:
    """Split a solver's x into accelerations and forces, and recover the torques (tau = torque_rows x + offset)."""
    tau = np.empty(len(problem.torque_offset))
    torques(problem.torque_rows, problem.torque_offset, x, tau)
    return WbcSolution(x[: problem.nv], x[problem.nv :].reshape(-1, 3), tau)


def solve_wbc_qp(problem: WbcQp, solver: str = "daqp") -> WbcSolution:
    """Solve once with a backend of :mod:`controllers.qp_solvers`; raise :class:`QpFailure` if it fails."""
    from controllers.qp_solvers import make_solver

    return solution_from_x(problem, make_solver(solver).solve(problem))
