"""The QP with its inequalities dropped, solved exactly from its KKT system, and the feasibility check (numba).

For min 1/2 x^T P x + q^T x s.t. A x = b (the first ``n_eq`` rows of the stacked form of :mod:`.backends`) with P
positive definite, the optimum and multipliers solve

    P x + A^T lam = -q,   A x = b:   S lam = -(b + A P^-1 q),  S = A P^-1 A^T,   x = -P^-1 (q + A^T lam),

computed here with the Cholesky factor P = L L^T (Y = L^-1 A^T, S = Y^T Y). When that x also satisfies every
inequality row, it is the optimum of the whole QP: a relaxation's optimum that is feasible for the full problem
is the full problem's optimum (the same argument as the whole-body controller's screened torque rows). An
active-set solver started from the empty working set takes exactly this step first; doing it here in compiled
code skips the solver's own set-up on the ticks where no inequality is active (92 % of a forward walk's ticks,
docs/performance.md). Anything else (P or S not positive definite, a row broken) returns False, and the caller
solves the full QP.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def cholesky_in_place(a, n) -> bool:
    """Overwrite the lower triangle of a[:n, :n] with its Cholesky factor L; False if a is not positive definite."""
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d
    return True


@numba.njit(cache=True)
def _forward(lower, n, y):
    """Overwrite the vector y with L^-1 y, L the lower triangle of lower[:n, :n]."""
    for i in range(n):
        s = y[i]
        for k in range(i):
            s -= lower[i, k] * y[k]
        y[i] = s / lower[i, i]


@numba.njit(cache=True)
def _backward(lower, n, y):
    """Overwrite the vector y with L^-T y."""
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= lower[k, i] * y[k]
        y[i] = s / lower[i, i]


@numba.njit(cache=True)
def solve_factored(lower, n, y):
    """Overwrite the vector y with (L L^T)^-1 y, L the Cholesky factor in the lower triangle of lower[:n, :n]."""
    _forward(lower, n, y)
    _backward(lower, n, y)


@numba.njit(cache=True)
def rows_hold(c, lower, upper, x, first_row, last_row, tolerance) -> bool:
    """True when lower[i] - tolerance <= c[i] x <= upper[i] + tolerance for every row first_row <= i < last_row.

    A row that is not a number (x with a NaN) does not hold.
    """
    n = x.shape[0]
    for i in range(first_row, last_row):
        s = 0.0
        for j in range(n):
            s += c[i, j] * x[j]
        if not (lower[i] - tolerance <= s <= upper[i] + tolerance):
            return False
    return True


@numba.njit(cache=True)
def equality_qp(p, q, c, upper, n_eq, x) -> bool:
    """Write into ``x`` the optimum of the QP (p, q) under only its first ``n_eq`` rows c x = upper (module text).

    Returns False when P or the Schur complement S is not numerically positive definite.
    """
    n = p.shape[0]
    factor = np.empty((n, n))
    for i in range(n):
        for j in range(i + 1):
            factor[i, j] = p[i, j]
    if not cholesky_in_place(factor, n):
        return False
    y = np.empty((n_eq, n))  # row e: L^-1 a_e
    for e in range(n_eq):
        for j in range(n):
            y[e, j] = c[e, j]
        _forward(factor, n, y[e])
    w = q.copy()
    _forward(factor, n, w)
    s = np.empty((n_eq, n_eq))
    lam = np.empty(n_eq)
    for e in range(n_eq):
        t = upper[e]
        for j in range(n):
            t += y[e, j] * w[j]
        lam[e] = -t
        for f in range(e + 1):
            t = 0.0
            for j in range(n):
                t += y[e, j] * y[f, j]
            s[e, f] = t
    if not cholesky_in_place(s, n_eq):
        return False
    solve_factored(s, n_eq, lam)
    for j in range(n):  # x = -L^-T (w + Y^T lam)
        t = w[j]
        for e in range(n_eq):
            t += y[e, j] * lam[e]
        x[j] = -t
    _backward(factor, n, x)
    return True


def relaxed_optimum(p, q, c, lower, upper, n_eq, equality_tolerance, inequality_tolerance):
    """The QP's optimum if it is that of its first ``n_eq`` rows (equalities) alone, else None (module text).

    The equality-only optimum is kept when its equality rows hold within ``equality_tolerance`` and every other row
    within ``inequality_tolerance``; P or the Schur complement not positive definite also gives None.
    """
    x = np.empty(p.shape[0])
    if (
        equality_qp(p, q, c, upper, n_eq, x)
        and rows_hold(c, upper, upper, x, 0, n_eq, equality_tolerance)
        and rows_hold(c, lower, upper, x, n_eq, len(upper), inequality_tolerance)
    ):
        return x
    return None
