"""The rows of the LIPM MPC's QP, assembled in compiled code (numba): :func:`assemble` writes both forms.

:meth:`drake_lipm.lipm.mpc.LipmMpc.build` turns its footholds into arrays and calls :func:`assemble`, which
allocates the QP's arrays and writes every block of the module text of :mod:`drake_lipm.lipm.mpc`: the ZMP rows
of each sample's support (:func:`zmp_rows`), the cost rows (ZMP to the support centre, averaged velocity, jerk),
each free foothold's box and costs, and in the lifted form the dynamics rows. In numpy these were about 40
fancy-indexed writes and Python loops over the samples, about 500 µs an update; compiled they are a few tens.
``NUMBA_DISABLE_JIT=1`` runs the same functions as Python.
"""

from __future__ import annotations

import math

import numba
import numpy as np

NO_BOUND = 1e30
"""A bound at or beyond this magnitude is none (drake_lipm.qp.backends.NO_BOUND)."""


@numba.njit(cache=True)
def state_col(n, axis, k, part):
    """Column of state ``part`` (0 c, 1 c_dot, 2 c_ddot) of sample ``k`` on ``axis`` in the lifted form."""
    return axis * 3 * n + 3 * k + part


@numba.njit(cache=True)
def _two_yaws(yaw, fa, fb) -> bool:
    return fa != fb and abs(yaw[fa] - yaw[fb]) > 1e-9


@numba.njit(cache=True)
def zmp_rows(yaw, ia, ib, sa, sb, hx, hy, lifted, fixed, free):
    """(sample index, normal (2,), lower, upper) of each ZMP row: lower <= n . (z - centre) <= upper.

    A single-support sample (or two soles of the same yaw) has its rectangle's 2 rows, -h <= n . (z - centre) <= h;
    a double support of two yaws 4, with the support function (1 - s) h_A(n) + s h_B(n). The lifted form pads every
    sample to 4 rows (unbounded) so that its shapes stay fixed. ``yaw`` is each foothold's; ``ia``, ``ib``, ``sb``
    the support samples (``sa`` = 1 - ``sb``); ``hx``, ``hy`` the sole's half sizes less the margin.

    Point feet (``hx`` = ``hy`` = 0): a single support pins the ZMP on its contact point; a double support on two
    contacts already down (``fixed`` (n_feet, 2) their places, ``free`` False) has the segment between them, its
    2 rows along the segment's normal (0) and its direction (from -s L to (1 - s) L about the centre, L its
    length): the ZMP is anywhere between the feet, which a point-foot walk needs to shift its CoM (the ZMP has to
    pass beyond the CoM to push it). A double support toward a free foothold keeps the interpolated point.
    """
    n = len(ia)
    count = 0
    for k in range(n):
        count += 4 if lifted or _two_yaws(yaw, ia[k], ib[k]) else 2
    krow = np.empty(count, dtype=np.int64)
    nrm = np.zeros((count, 2))
    lo = np.empty(count)
    bound = np.empty(count)
    r = 0
    points = hx == 0.0 and hy == 0.0
    for k in range(n):
        fa, fb = ia[k], ib[k]
        ca, sn_a = math.cos(yaw[fa]), math.sin(yaw[fa])
        start = r
        dx, dy = fixed[fb, 0] - fixed[fa, 0], fixed[fb, 1] - fixed[fa, 1]
        length = math.hypot(dx, dy)
        if points and fa != fb and not free[fa] and not free[fb] and length > 1e-9:
            ux, uy = dx / length, dy / length
            krow[r], nrm[r, 0], nrm[r, 1], lo[r], bound[r] = k, -uy, ux, 0.0, 0.0
            krow[r + 1], nrm[r + 1, 0], nrm[r + 1, 1] = k, ux, uy
            lo[r + 1], bound[r + 1] = -sb[k] * length, sa[k] * length
            r += 2
        elif _two_yaws(yaw, fa, fb):
            cb, sn_b = math.cos(yaw[fb]), math.sin(yaw[fb])
            normals = ((ca, sn_a), (-sn_a, ca), (cb, sn_b), (-sn_b, cb))
            for nx_, ny_ in normals:
                h_a = abs(nx_ * ca + ny_ * sn_a) * hx + abs(-nx_ * sn_a + ny_ * ca) * hy
                h_b = abs(nx_ * cb + ny_ * sn_b) * hx + abs(-nx_ * sn_b + ny_ * cb) * hy
                krow[r], nrm[r, 0], nrm[r, 1], bound[r] = k, nx_, ny_, sa[k] * h_a + sb[k] * h_b
                lo[r] = -bound[r]
                r += 1
        else:  # one rectangle (or two with the same yaw): its own half sizes
            krow[r], nrm[r, 0], nrm[r, 1], bound[r], lo[r] = k, ca, sn_a, hx, -hx
            krow[r + 1], nrm[r + 1, 0], nrm[r + 1, 1], bound[r + 1], lo[r + 1] = k, -sn_a, ca, hy, -hy
            r += 2
        if lifted:
            while r < start + 4:
                krow[r], bound[r], lo[r] = k, NO_BOUND, -NO_BOUND
                r += 1
    return krow, nrm, lo, bound


@numba.njit(cache=True)
def _dynamics_rows(n, t, state, jx, jy, g, lower, upper):
    """The lifted form's dynamics rows, X_k - A X_{k-1} - B j_k = 0 with X_{-1} the measured ``state``."""
    a_dyn = np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    b_dyn = np.array([t**3 / 6, t * t / 2, t])
    for axis in range(2):
        j0 = jx if axis == 0 else jy
        for k in range(n):
            base = state_col(n, axis, k, 0)  # the rows share the state's index
            for i in range(3):
                g[base + i, base + i] = 1.0
                if k > 0:
                    for j in range(3):
                        g[base + i, base - 3 + j] = -a_dyn[i, j]
                else:
                    value = a_dyn[i, 0] * state[0, axis] + a_dyn[i, 1] * state[1, axis] + a_dyn[i, 2] * state[2, axis]
                    upper[base + i] = lower[base + i] = value
                g[base + i, j0 + k] = -b_dyn[i] / t  # the lifted form's input is the acceleration step j T


@numba.njit(cache=True)
def assemble(
    state,
    foot_x,
    foot_y,
    yaw,
    free,
    sign,
    nominal,
    step,
    ia,
    ib,
    sb,
    velocity,
    zmp_offset,
    lifted,
    prm,
    s_zmp,
    u_zmp,
    avg_s_vel,
    avg_u_vel,
    average,
    min_slots,
):
    """(P, q, G, upper, lower, slots) of one MPC problem (the module text of :mod:`drake_lipm.lipm.mpc`).

    Footholds: ``foot_x``, ``foot_y``, ``yaw``, ``free`` (bool), ``sign`` (+1 left, -1 right), ``nominal`` (m, 2)
    absolute nominal places, ``step`` (m, 2) nominal displacements in the previous foot's frame. Support samples
    ``ia``, ``ib``, ``sb``; ``velocity`` and ``zmp_offset`` (N, 2). ``prm``: sample time, ZMP ratio z_c / g, the
    square-rooted weights of ZMP, velocity, jerk, step, lateral step and anchor, the sole's half sizes, the step box
    and the lateral bounds (:data:`drake_lipm.lipm.mpc.ASSEMBLY_PARAMETERS`). The ZMP's prediction matrices
    ``s_zmp``, ``u_zmp``, the velocity ``average`` and the averaged velocity's (``average`` times the velocity's
    prediction matrices) are the MPC's; ``min_slots`` the lifted form's foothold slots.
    """
    t, ratio, w_z, w_v, w_j, w_s, w_l, w_a = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6], prm[7]
    hx, hy, box, lat_min, lat_max = prm[8], prm[9], prm[10], prm[11], prm[12]
    n = len(ia)
    n_feet = len(foot_x)
    m = 0
    for i in range(n_feet):
        m += 1 if free[i] else 0
    n_x = 6 * n if lifted else 0  # state columns before the jerks
    n_eq = n_x
    slots = max(m, min_slots) if lifted else m
    n_var = n_x + 2 * n + 2 * slots
    jx, jy = n_x, n_x + n
    col = np.full(n_feet, -1, dtype=np.int64)
    fixed = np.zeros((n_feet, 2))
    c = 0
    for i in range(n_feet):
        if free[i]:
            col[i] = n_x + 2 * n + c
            c += 1
        else:
            fixed[i, 0], fixed[i, 1] = foot_x[i], foot_y[i]
    sa = 1.0 - sb
    zmp0 = zmp_offset.copy()
    if not lifted:
        _add_product(s_zmp, state, zmp0)
    centre0 = np.empty((n, 2))
    for k in range(n):
        for d in range(2):
            centre0[k, d] = sa[k] * fixed[ia[k], d] + sb[k] * fixed[ib[k], d]
    krow, nrm, lo, bound = zmp_rows(yaw, ia, ib, sa, sb, hx, hy, lifted, fixed, free)
    n_zmp = len(krow)
    n_con = n_eq + n_zmp + 2 * slots
    g = np.zeros((n_con, n_var))
    upper = np.zeros(n_con)
    lower = np.zeros(n_con)
    if lifted:
        _dynamics_rows(n, t, state, jx, jy, g, lower, upper)

    # the two-sided ZMP rows: n . (z - centre) within the support's extent along n
    for r in range(n_zmp):
        k, row = krow[r], n_eq + r
        nx_, ny_ = nrm[r, 0], nrm[r, 1]
        if lifted:
            g[row, state_col(n, 0, k, 0)] = nx_
            g[row, state_col(n, 0, k, 2)] = -ratio * nx_
            g[row, state_col(n, 1, k, 0)] = ny_
            g[row, state_col(n, 1, k, 2)] = -ratio * ny_
        else:
            for j in range(n):
                g[row, jx + j] = nx_ * u_zmp[k, j]
                g[row, jy + j] = ny_ * u_zmp[k, j]
        for foot, w in ((ia[k], sa[k]), (ib[k], sb[k])):
            if col[foot] >= 0 and w != 0.0:
                g[row, col[foot]] -= nx_ * w
                g[row, col[foot] + slots] -= ny_ * w
        offset = nx_ * (zmp0[k, 0] - centre0[k, 0]) + ny_ * (zmp0[k, 1] - centre0[k, 1])
        upper[row] = bound[r] - offset
        lower[row] = lo[r] - offset

    # cost rows: ZMP to the support centre (0..2N), velocity (2N..4N), jerk (4N..6N), then 4 per free foothold
    a_mat = np.zeros((6 * n + 4 * slots, n_var))
    b_vec = np.zeros(6 * n + 4 * slots)
    for axis in range(2):
        j0 = jx if axis == 0 else jy
        for k in range(n):
            row = axis * n + k
            if lifted:
                a_mat[row, state_col(n, axis, k, 0)] = w_z
                a_mat[row, state_col(n, axis, k, 2)] = -w_z * ratio
            else:
                for j in range(n):
                    a_mat[row, j0 + j] = w_z * u_zmp[k, j]
            b_vec[row] = w_z * (centre0[k, axis] - zmp0[k, axis])
    for k in range(n):
        for foot, w in ((ia[k], sa[k]), (ib[k], sb[k])):
            if col[foot] >= 0 and w != 0.0:
                a_mat[k, col[foot]] -= w_z * w
                a_mat[n + k, col[foot] + slots] -= w_z * w
    # the CoM velocity averaged over the window to the command (rows past the end repeat the last window)
    vel0 = np.zeros((n, 2))
    if not lifted:
        _add_product(avg_s_vel, state, vel0)
    v_cmd = np.zeros((n, 2))
    _add_product(average, velocity, v_cmd)
    for axis in range(2):
        j0 = jx if axis == 0 else jy
        for k in range(n):
            row = 2 * n + axis * n + k
            for j in range(n):
                if lifted:
                    a_mat[row, state_col(n, axis, j, 1)] = w_v * average[k, j]
                else:
                    a_mat[row, j0 + j] = w_v * avg_u_vel[k, j]
            b_vec[row] = w_v * (v_cmd[k, axis] - vel0[k, axis])
    jerk = w_j / t if lifted else w_j
    for i in range(2 * n):
        a_mat[4 * n + i, jx + i] = jerk

    # each free foothold: its box in the previous foot's frame, its displacement and place costs
    g_row, r0 = n_eq + n_zmp, 6 * n
    k = 0
    for i in range(n_feet):
        if not free[i]:
            continue
        cy, sy = math.cos(yaw[i - 1]), math.sin(yaw[i - 1])  # the previous foot's x axis (cy, sy), y (-sy, cy)
        d0x, d0y = -fixed[i - 1, 0], -fixed[i - 1, 1]
        f0, l0 = cy * d0x + sy * d0y, -sy * d0x + cy * d0y
        sigma = sign[i]
        row = g_row + 2 * k
        cx_, cy_ = col[i], col[i] + slots
        g[row, cx_], g[row, cy_] = cy, sy
        g[row + 1, cx_], g[row + 1, cy_] = -sy * sigma, cy * sigma
        a_mat[r0 + 4 * k, cx_], a_mat[r0 + 4 * k, cy_] = w_s * cy, w_s * sy
        a_mat[r0 + 4 * k + 1, cx_], a_mat[r0 + 4 * k + 1, cy_] = -w_l * sy, w_l * cy
        if col[i - 1] >= 0:  # p_i - p_prev: the previous foothold is free too
            px_, py_ = col[i - 1], col[i - 1] + slots
            g[row, px_], g[row, py_] = -cy, -sy
            g[row + 1, px_], g[row + 1, py_] = sy * sigma, -cy * sigma
            a_mat[r0 + 4 * k, px_], a_mat[r0 + 4 * k, py_] = -w_s * cy, -w_s * sy
            a_mat[r0 + 4 * k + 1, px_], a_mat[r0 + 4 * k + 1, py_] = w_l * sy, -w_l * cy
        lower[row], upper[row] = step[i, 0] - box - f0, step[i, 0] + box - f0
        lower[row + 1], upper[row + 1] = lat_min - sigma * l0, lat_max - sigma * l0
        b_vec[r0 + 4 * k] = w_s * (step[i, 0] - f0)
        b_vec[r0 + 4 * k + 1] = w_l * (step[i, 1] - l0)
        a_mat[r0 + 4 * k + 2, cx_] = w_a
        a_mat[r0 + 4 * k + 3, cy_] = w_a
        b_vec[r0 + 4 * k + 2] = w_a * nominal[i, 0]
        b_vec[r0 + 4 * k + 3] = w_a * nominal[i, 1]
        k += 1
    for k in range(m, slots):  # unused slots of the lifted form: pinned at 0
        row = n_eq + n_zmp + 2 * k
        g[row, n_x + 2 * n + k], g[row + 1, n_x + 2 * n + slots + k] = 1.0, 1.0
    p, q = _gram(a_mat, b_vec)
    return p, q, g, upper, lower, slots


@numba.njit(cache=True)
def _add_product(a, b, out):
    """Add a @ b to ``out``, for small matrices (loops: cheaper than a BLAS call at these sizes)."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            s = 0.0
            for k in range(a.shape[1]):
                s += a[i, k] * b[k, j]
            out[i, j] += s


@numba.njit(cache=True)
def _gram(a_mat, b_vec):
    """P = 2 A^T A + 1e-9 I and q = -2 A^T b, row by row over each row's nonzero columns (A is mostly zeros)."""
    rows, n_var = a_mat.shape
    p = np.zeros((n_var, n_var))
    q = np.zeros(n_var)
    nz = np.empty(n_var, dtype=np.int64)
    for r in range(rows):
        m = 0
        for j in range(n_var):
            if a_mat[r, j] != 0.0:
                nz[m] = j
                m += 1
        br = b_vec[r]
        for i in range(m):
            ci = nz[i]
            ai = a_mat[r, ci]
            q[ci] += ai * br
            for k in range(i, m):
                p[ci, nz[k]] += ai * a_mat[r, nz[k]]
    for i in range(n_var):
        for k in range(i + 1, n_var):
            p[i, k] *= 2.0
            p[k, i] = p[i, k]
        p[i, i] = 2.0 * p[i, i] + 1e-9
        q[i] *= -2.0
    return p, q


@numba.njit(cache=True)
def horizon_samples(t, sample_s, n, table_a, table_b, table_s, table_dt, nominal_vel, nominal_dt, adapt, n_adapt):
    """The horizon at t: its footholds' range, which are free, the supports and the nominal CoM velocities.

    The support at t + sample_s k, k = 0..n, is read from tables on a grid of ``table_dt``, the velocity at
    k = 1..n from ``nominal_vel`` on a grid of ``nominal_dt`` (each time rounded to its grid's nearest sample and
    clipped to the table's end, as MpcWalk.scheduled_supports reads them). The horizon's footholds are the walk's
    ``first`` to ``last``; one is free when ``adapt``, it has not landed, it is not the first, and its index is
    below ``n_adapt``. Returns (first, free, a, b, s, velocity): a and b counted from ``first``, for k = 1..n.
    """
    a = np.empty(n + 1, dtype=np.int64)
    b = np.empty(n + 1, dtype=np.int64)
    s = np.empty(n)
    velocity = np.empty((n, 2))
    last_support, last_vel = len(table_a) - 1, len(nominal_vel) - 1
    for k in range(n + 1):
        tk = t + sample_s * k
        j = min(int(np.rint(tk / table_dt)), last_support)
        a[k], b[k] = table_a[j], table_b[j]
        if k > 0:
            s[k - 1] = table_s[j]
            i = min(int(np.rint(tk / nominal_dt)), last_vel)
            velocity[k - 1, 0], velocity[k - 1, 1] = nominal_vel[i, 0], nominal_vel[i, 1]
    first = min(a.min(), b.min())
    last = max(a[1:].max(), b[1:].max())
    landed = max(a[0], b[0])
    free = np.zeros(last - first + 1, dtype=np.bool_)
    for i in range(first, last + 1):
        free[i - first] = adapt and i > landed and i > first and i < n_adapt
    return first, free, a[1:] - first, b[1:] - first, s, velocity


@numba.njit(cache=True)
def predict(z, n_states, input_scale, n, n_free, slots, s_all, u_all, state):
    """The condensed [jerks, footholds] part of a solution ``z`` (either form) and its predictions.

    Returns (u, jerk (n, 2), pred (4 n, 2): position, velocity, acceleration, ZMP; footholds (n_free, 2)); the
    lifted form's inputs are jerk x sample time (``input_scale``).
    """
    u = z[n_states:].copy()
    if n_states:
        for i in range(n_states // 3):
            u[i] /= input_scale
    jerk = np.empty((n, 2))
    for k in range(n):
        jerk[k, 0], jerk[k, 1] = u[k], u[n + k]
    pred = s_all @ state + u_all @ jerk
    footholds = np.empty((n_free, 2))
    for k in range(n_free):
        footholds[k, 0], footholds[k, 1] = u[2 * n + k], u[2 * n + slots + k]
    return u, jerk, pred, footholds
