"""Backends for the dense whole-body QP (:class:`controllers.wbc_qp.WbcQp`), chosen by ``controller.solver``.

* ``daqp`` (default, chosen by measurement: docs/performance.md): ``daqp.solve`` called
  directly on the stacked constraint arrays, without a wrapper's copies (docs/drake-notes.md: ~5 us of
  qpsolvers' 40 us per call is wrapper);
* ``osqp``: one persistent OSQP workspace per contact configuration, set up on the first call with
  a dense sparsity pattern and then only updated (P, A, bounds) and warm-started from the previous
  solution;
* ``quadprog`` and ``proxqp``: through qpsolvers.

Every backend returns x or raises :class:`controllers.wbc_qp.QpFailure`; none returns zeros.
"""

from __future__ import annotations

import numpy as np

from controllers.wbc_qp import NO_BOUND, QpFailure, WbcQp
from drake_lipm.qp.backends import solve_daqp, solve_qpsolvers
from drake_lipm.qp.kkt import relaxed_optimum, rows_hold
from drake_lipm.qp.osqp_workspace import OsqpWorkspace

SOLVERS = ("daqp", "osqp", "quadprog", "proxqp")


class DaqpSolver:
    """``daqp.solve`` on [A; G] x with sense flags (equalities marked, bounds -1e30 below).

    Two relaxations come first, each kept only when its optimum meets every row it left out (the optimum of a
    relaxation that is feasible for the full problem is the full problem's optimum, so both are exact):

    * with ``equality_first``, the QP under its equalities alone, solved from its KKT system in compiled code
      (:func:`drake_lipm.qp.kkt.relaxed_optimum`): on most ticks no inequality is active, and this skips daqp's set-up;
    * with ``screen_torque_limits``, daqp without the torque- and joint-limit rows (the last rows of the
      problem); otherwise it solves again with every row. The limits are rarely active, and 48 fewer rows save a
      part of the solve.
    """

    name = "daqp"

    EQUALITY_TOLERANCE = 1e-6
    """Largest residual of an equality row (N, m/s^2) the KKT step's answer may leave (daqp's own accuracy)."""
    INEQUALITY_TOLERANCE = 1e-9
    """How far beyond an inequality row's bound a relaxation's answer may lie and still be kept."""

    def __init__(self, screen_torque_limits: bool = True, equality_first: bool = True):
        self._screen = screen_torque_limits
        self._equality_first = equality_first
        self.equality_solves = 0
        """Solves answered by the equality-only KKT step (no inequality active)."""
        self.full_solves = 0
        """Screened solves whose torques broke a limit and were solved again with every row."""
        self.joint_limit_relaxations = 0
        """Ticks whose joint-limit rows made the QP infeasible, solved without them."""

    def _call(self, problem: WbcQp, rows: int) -> np.ndarray:
        c, lower, upper, sense = problem.constraints, problem.lower, problem.upper, problem.sense
        x, solved, status = solve_daqp(problem.p, problem.q, c[:rows], lower[:rows], upper[:rows], sense[:rows])
        if not solved:
            raise QpFailure(f"whole-body QP: daqp found no solution ({status})", problem, "infeasible")
        return x

    def solve(self, problem: WbcQp) -> np.ndarray:
        """Return x; raise QpFailure when daqp reports no optimum."""
        c, n_rows = problem.constraints, problem.constraints.shape[0]
        if self._equality_first:
            x = relaxed_optimum(
                problem.p, problem.q, c, problem.lower, problem.upper, problem.n_eq,
                self.EQUALITY_TOLERANCE, self.INEQUALITY_TOLERANCE,
            )  # fmt: skip
            if x is not None:
                self.equality_solves += 1
                return x
        if not self._screen or problem.first_torque_row >= n_rows:
            return self._call(problem, n_rows)
        try:
            x = self._call(problem, problem.first_torque_row)
        except QpFailure:
            return self._call(problem, n_rows)  # the relaxation failed: let the full problem say why
        t = problem.first_torque_row
        if rows_hold(c, problem.lower, problem.upper, x, t, n_rows, self.INEQUALITY_TOLERANCE):
            return x
        self.full_solves += 1
        try:
            return self._call(problem, n_rows)
        except QpFailure:
            if problem.first_joint_row <= t:
                raise
            # the joint-limit bounds are the one preference given up rather than the tick: Drake's
            # joint stop still holds the joint (counted in joint_limit_relaxations)
            x = self._call(problem, problem.first_joint_row)
            self.joint_limit_relaxations += 1
            return x


class OsqpSolver:
    """A persistent, warm-started OSQP workspace per problem (one per contact configuration), dense pattern."""

    name = "osqp"
    joint_limit_relaxations = 0
    """Always 0: this backend solves every row."""

    def __init__(self, eps: float = 1e-7, max_iter: int = 20000):
        self._settings = {"eps_abs": eps, "eps_rel": eps, "max_iter": max_iter}
        self._workspaces = {}

    @staticmethod
    def _bounds(problem: WbcQp):
        lower = problem.lower.copy()
        lower[: problem.n_eq] = problem.upper[: problem.n_eq]
        lower[lower <= -NO_BOUND] = -np.inf
        return lower, problem.upper

    def solve(self, problem: WbcQp) -> np.ndarray:
        """Update the workspace with this tick's numbers and solve; raise QpFailure unless solved."""
        entry = self._workspaces.get(id(problem))
        if entry is None or entry[0] is not problem:
            n, m = problem.n_var, problem.constraints.shape[0]
            workspace = OsqpWorkspace(
                np.triu(np.ones((n, n), dtype=bool)), np.ones((m, n), dtype=bool), **self._settings
            )
            self._workspaces[id(problem)] = entry = (problem, workspace)
        workspace = entry[1]
        x, solved = workspace.solve(problem.p, problem.q, problem.constraints, *self._bounds(problem))
        if not solved:
            raise QpFailure(f"whole-body QP: osqp ended {workspace.last_status!r}", problem, "infeasible")
        return x


class QpsolversSolver:
    """Any dense backend of qpsolvers (a wrapper's copies per call; for comparison)."""

    joint_limit_relaxations = 0
    """Always 0: this backend solves every row."""

    def __init__(self, name: str):
        self.name = name

    def solve(self, problem: WbcQp) -> np.ndarray:
        """Return x; raise QpFailure when the backend finds none."""
        c = problem.constraints
        x, solved, status = solve_qpsolvers(
            problem.p, problem.q, c, problem.lower, problem.upper, problem.n_eq, self.name
        )
        if not solved:
            raise QpFailure(f"whole-body QP: {self.name} found no solution ({status})", problem, "infeasible")
        return x


def make_solver(name: str):
    """The backend called ``name`` (one of :data:`SOLVERS`)."""
    if name == "daqp":
        return DaqpSolver()
    if name == "osqp":
        return OsqpSolver()
    if name in SOLVERS:
        return QpsolversSolver(name)
    raise ValueError(f"unknown whole-body QP solver {name!r} (known: {', '.join(SOLVERS)})")
