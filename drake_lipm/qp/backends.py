"""One QP form and its dense backends, shared by the whole-body QP and the LIPM MPC.

The form: min 1/2 x^T P x + q^T x  s.t.  lower <= C x <= upper, the first ``n_eq`` rows equalities
(lower = upper there); a bound at or beyond ``NO_BOUND`` is no bound. Both problems are built this way
(:class:`controllers.wbc_qp.WbcQp`, :class:`drake_lipm.lipm.mpc_problem.MpcQp`) and solved here:

* ``daqp``: ``daqp.solve`` on the stacked rows with sense flags (equalities marked), called directly;
* any other dense backend of qpsolvers (``quadprog``, ``proxqp``, ...): the equality rows as A x = b, the
  finite upper and lower bounds as G x <= h;
* the sparse, persistent OSQP workspace is :mod:`drake_lipm.qp.osqp_workspace`.

Every call returns (x, solved, status); none returns zeros for a failure.
"""

from __future__ import annotations

import numpy as np

NO_BOUND = 1e30
"""A bound at or beyond this magnitude is none."""
EQUALITY = 5
"""daqp's sense flag of an equality row."""


def equality_sense(n_rows: int, n_eq: int) -> np.ndarray:
    """Daqp's sense flags: the first ``n_eq`` rows equalities, the rest two-sided inequalities."""
    sense = np.zeros(n_rows, dtype=np.intc)
    sense[:n_eq] = EQUALITY
    return sense


def solve_daqp(p, q, c, lower, upper, sense) -> tuple:
    """(x, solved, status) of daqp on the stacked rows; ``sense`` from :func:`equality_sense`."""
    import daqp

    x, _, exitflag, _ = daqp.solve(p, q, c, upper, lower, sense)
    solved = exitflag > 0 and bool(np.isfinite(x).all())
    status = "solved" if solved else ("infeasible" if exitflag in (-1, -2) else f"daqp exit flag {exitflag}")
    return x, solved, status


def solve_qpsolvers(p, q, c, lower, upper, n_eq: int, solver: str) -> tuple:
    """(x, solved, status) of a dense qpsolvers backend: equalities as A x = b, finite bounds as G x <= h."""
    import qpsolvers

    rows = np.arange(n_eq, len(upper))
    up, lo = rows[upper[n_eq:] < NO_BOUND], rows[lower[n_eq:] > -NO_BOUND]
    g = np.vstack([c[up], -c[lo]])
    h = np.concatenate([upper[up], -lower[lo]])
    a, b = (c[:n_eq], upper[:n_eq]) if n_eq else (None, None)
    try:
        x = qpsolvers.solve_qp(p, q, g if len(h) else None, h if len(h) else None, a, b, solver=solver)
    except Exception as err:  # a backend's own exception
        return None, False, f"{solver} raised {err}"
    solved = x is not None and bool(np.isfinite(x).all())
    return x, solved, "solved" if solved else "infeasible or failed"


def solve_dense(p, q, c, lower, upper, n_eq: int, solver: str = "daqp", sense=None) -> tuple:
    """(x, solved, status) of the QP by the dense backend ``solver`` (see the module text)."""
    if solver == "daqp":
        return solve_daqp(p, q, c, lower, upper, equality_sense(len(upper), n_eq) if sense is None else sense)
    return solve_qpsolvers(p, q, c, lower, upper, n_eq, solver)
