"""A persistent OSQP workspace with a fixed sparsity pattern: set up once, then updated and warm-started.

Both sparse backends use it: the whole-body QP's ``osqp`` solver (a dense pattern per set of support
feet) and the LIPM MPC's lifted form (its structural pattern). Problems come as dense numpy arrays;
the entries under the pattern's masks are OSQP's data, in its column-major (CSC) order.
"""

from __future__ import annotations

import numpy as np

DEFAULT_SETTINGS = {"polishing": True, "warm_starting": True, "verbose": False}


class OsqpWorkspace:
    """min 1/2 x^T P x + q^T x  s.t.  lower <= A x <= upper, with P's upper triangle on ``mask_p``, A on ``mask_a``."""

    def __init__(self, mask_p: np.ndarray, mask_a: np.ndarray, **settings):
        self._p_index = np.nonzero(mask_p.T)[::-1]  # (rows, cols) in column-major order: CSC data order
        self._a_index = np.nonzero(mask_a.T)[::-1]
        self._shapes = (mask_p.shape, mask_a.shape)
        self._settings = {**DEFAULT_SETTINGS, **settings}
        self._solver = None
        self.setups = 0
        self.last_status = ""
        """OSQP's status text of the last solve."""

    def __deepcopy__(self, memo):
        """A workspace of the same pattern and settings, not yet set up (a new context starts cold)."""
        fresh = OsqpWorkspace.__new__(OsqpWorkspace)
        fresh.__dict__.update(self.__dict__)
        fresh._solver, fresh.setups, fresh.last_status = None, 0, ""
        return fresh

    def solve(self, p, q, a, lower, upper):
        """(x, solved); raises ValueError if ``a`` has a nonzero off the pattern."""
        px, ax = p[self._p_index], a[self._a_index]
        if a.shape != self._shapes[1] or np.count_nonzero(a) != np.count_nonzero(ax):
            raise ValueError("the problem does not fit the OSQP workspace's sparsity pattern")
        if self._solver is None:
            import osqp
            from scipy import sparse

            self._solver = osqp.OSQP()
            self._solver.setup(
                sparse.csc_matrix((px, self._p_index), shape=self._shapes[0]),
                q,
                sparse.csc_matrix((ax, self._a_index), shape=self._shapes[1]),
                lower,
                upper,
                **self._settings,
            )
            self.setups += 1
        else:
            self._solver.update(Px=px, q=q, Ax=ax, l=lower, u=upper)
        result = self._solver.solve(raise_error=False)
        self.last_status = str(result.info.status).lower()
        x = np.array(result.x)
        solved = "solved" in self.last_status and "inaccurate" not in self.last_status
        return x, solved and bool(np.all(np.isfinite(x)))
