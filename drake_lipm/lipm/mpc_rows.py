"""The rows of the LIPM MPC's QP, written into its preallocated arrays (pure numpy).

:meth:`drake_lipm.lipm.mpc.LipmMpc.build` allocates the arrays and calls these writers; ``mpc`` is the
:class:`~drake_lipm.lipm.mpc.LipmMpc` (its settings and prediction matrices), ``r`` the :class:`Rows` they share.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.lipm.planar import rotation
from drake_lipm.qp.backends import NO_BOUND


@dataclasses.dataclass
class Rows:
    """What the row writers of one LipmMpc.build share: horizon, form, columns, support, ZMP rows."""

    n: int
    lifted: bool
    jx: int
    jy: int
    slots: int
    n_eq: int
    krow: np.ndarray
    nrm: np.ndarray
    bound: np.ndarray
    ia: np.ndarray
    ib: np.ndarray
    sa: np.ndarray
    sb: np.ndarray
    col: np.ndarray
    zmp0: np.ndarray
    centre0: np.ndarray
    ratio: float

    def state_col(self, axis: int, k, part: int):
        """Column of a state in the lifted form."""
        return state_col(self.n, axis, k, part)


def zmp_rows(feet: list, ia, ib, sa, sb, half, lifted: bool):
    """(sample index, normal (2,), bound) of each two-sided ZMP row: -h(n) <= n . (z - centre) <= h(n).

    A single-support sample (or two soles of the same yaw) has its rectangle's 2 rows; a double support of
    two yaws 4, with the support function (1 - s) h_A(n) + s h_B(n). The lifted form pads every sample to 4
    rows (unbounded) so that its shapes stay fixed. Float arithmetic: 16 samples x 2-4 rows per tick.
    """
    k_rows, normal_rows, bound_rows = [], [], []
    trig = [(math.cos(f.yaw_rad), math.sin(f.yaw_rad)) for f in feet]
    hx, hy = float(half[0]), float(half[1])
    for k, (fa, fb, wa, wb) in enumerate(zip(ia.tolist(), ib.tolist(), sa.tolist(), sb.tolist())):
        before = len(k_rows)
        ca, sa_ = trig[fa]
        if fa != fb and abs(feet[fa].yaw_rad - feet[fb].yaw_rad) > 1e-9:
            cb, sb_ = trig[fb]
            for nx_, ny_ in ((ca, sa_), (-sa_, ca), (cb, sb_), (-sb_, cb)):
                h_a = abs(nx_ * ca + ny_ * sa_) * hx + abs(-nx_ * sa_ + ny_ * ca) * hy
                h_b = abs(nx_ * cb + ny_ * sb_) * hx + abs(-nx_ * sb_ + ny_ * cb) * hy
                k_rows.append(k)
                normal_rows.append((nx_, ny_))
                bound_rows.append(wa * h_a + wb * h_b)
        else:  # one rectangle (or two with the same yaw): its own half sizes
            k_rows += [k, k]
            normal_rows += [(ca, sa_), (-sa_, ca)]
            bound_rows += [hx, hy]
        if lifted:
            pad = 4 - (len(k_rows) - before)
            k_rows += [k] * pad
            normal_rows += [(0.0, 0.0)] * pad
            bound_rows += [NO_BOUND] * pad
    return np.array(k_rows), np.array(normal_rows), np.array(bound_rows)


def state_col(n: int, axis: int, k, part: int):
    """Column of state ``part`` (0 c, 1 c_dot, 2 c_ddot) of sample ``k`` on ``axis`` in the lifted form."""
    return axis * 3 * n + 3 * np.asarray(k) + part


def zmp_constraint_rows(mpc, r, g, lower, upper) -> None:
    """The two-sided ZMP rows: n . (z - centre) within the support's extent along n."""
    n, zu, state_col = r.n, mpc._u["zmp"], r.state_col
    zr = r.n_eq + np.arange(len(r.krow))
    if r.lifted:
        for axis in range(2):
            g[zr, state_col(axis, r.krow, 0)] = r.nrm[:, axis]
            g[zr, state_col(axis, r.krow, 2)] = -r.ratio * r.nrm[:, axis]
    else:
        g[zr, r.jx : r.jx + n] = r.nrm[:, 0:1] * zu[r.krow]
        g[zr, r.jy : r.jy + n] = r.nrm[:, 1:2] * zu[r.krow]
    for foot_index, weight in ((r.ia, r.sa), (r.ib, r.sb)):
        c = r.col[foot_index][r.krow]
        w = weight[r.krow]
        sel = (c >= 0) & (w != 0.0)  # rows are unique here, so fancy += is exact
        g[zr[sel], c[sel]] -= r.nrm[sel, 0] * w[sel]
        g[zr[sel], c[sel] + r.slots] -= r.nrm[sel, 1] * w[sel]
    offset = np.einsum("rd,rd->r", r.nrm, (r.zmp0 - r.centre0)[r.krow])
    upper[zr] = r.bound - offset
    lower[zr] = -r.bound - offset


def zmp_cost_rows(mpc, r, a_mat, b_vec) -> None:
    """Cost rows 0..2N: the ZMP to the support centre."""
    n, zu, state_col = r.n, mpc._u["zmp"], r.state_col
    w_z = math.sqrt(mpc.settings.weight_zmp)
    ks = np.arange(n)
    for axis, j0 in ((0, r.jx), (1, r.jy)):
        rows_z = axis * n + ks
        if r.lifted:
            a_mat[rows_z, state_col(axis, ks, 0)] = w_z
            a_mat[rows_z, state_col(axis, ks, 2)] = -w_z * r.ratio
        else:
            a_mat[rows_z, j0 : j0 + n] = w_z * zu
    for foot_index, weight in ((r.ia, r.sa), (r.ib, r.sb)):
        c = r.col[foot_index]
        sel = (c >= 0) & (weight != 0.0)
        k_sel = np.flatnonzero(sel)
        a_mat[k_sel, c[sel]] -= w_z * weight[sel]
        a_mat[n + k_sel, c[sel] + r.slots] -= w_z * weight[sel]
    b_vec[:n] = w_z * (r.centre0[:, 0] - r.zmp0[:, 0])
    b_vec[n : 2 * n] = w_z * (r.centre0[:, 1] - r.zmp0[:, 1])


def velocity_jerk_rows(mpc, state, velocity, r, a_mat, b_vec) -> None:
    """Cost rows 2N..6N: the CoM velocity averaged over velocity_window samples to the command, the jerk."""
    cfg, n, state_col = mpc.settings, r.n, r.state_col
    w_v, w_j = math.sqrt(cfg.weight_velocity), math.sqrt(cfg.weight_jerk)
    ks = np.arange(n)
    avg = mpc._average  # rows past the end repeat the last window
    vel0 = np.zeros((n, 2)) if r.lifted else avg @ (mpc._s["vel"] @ state)
    v_cmd = avg @ velocity
    for axis, j0 in ((0, r.jx), (1, r.jy)):
        rows_v = 2 * n + axis * n + ks
        if r.lifted:
            a_mat[np.ix_(rows_v, state_col(axis, ks, 1))] = w_v * avg
        else:
            a_mat[rows_v, j0 : j0 + n] = w_v * (avg @ mpc._u["vel"])
        b_vec[rows_v] = w_v * (v_cmd[:, axis] - vel0[:, axis])
    a_mat[4 * n + np.arange(2 * n), r.jx + np.arange(2 * n)] = w_j / cfg.sample_s if r.lifted else w_j


def dynamics_rows(mpc, state: np.ndarray, jerk_columns: tuple, g, lower, upper) -> None:
    """The lifted form's dynamics rows, X_k - A X_{k-1} - B j_k = 0 with X_{-1} the measured ``state``."""
    n, t = mpc.settings.horizon, mpc.settings.sample_s
    a_dyn = np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
    b_dyn = np.array([t**3 / 6, t * t / 2, t])
    for axis, j0 in enumerate(jerk_columns):
        for k in range(n):
            rows3 = state_col(n, axis, k, np.arange(3))  # the rows share the state's index
            g[rows3, rows3] = 1.0
            if k > 0:
                g[np.ix_(rows3, state_col(n, axis, k - 1, np.arange(3)))] = -a_dyn
            else:
                upper[rows3] = lower[rows3] = a_dyn @ state[:, axis]
            g[rows3, j0 + k] = -b_dyn / t  # the lifted form's input is the acceleration step j T


def foothold_rows(mpc, feet, free, col, slots, fixed_xy, g_row, r0, g, lower, upper, a_mat, b_vec) -> None:
    """Write each free foothold's rows: its box and its costs.

    The box lies in the previous foot's frame (constraint rows from ``g_row``); the cost rows from ``r0``
    pull the foothold to its nominal displacement and to its nominal place.
    """
    cfg = mpc.settings
    n_var = g.shape[1]
    w_s, w_l, w_a = math.sqrt(cfg.weight_step), math.sqrt(cfg.weight_step_lateral), math.sqrt(cfg.weight_anchor)
    for k, i in enumerate(free):
        fwd, lat = rotation(feet[i - 1].yaw_rad).T  # the previous foot's x and y axes in the world
        d_coef = np.zeros((2, n_var))  # p_i - p_prev
        d_coef[0, col[i]], d_coef[1, col[i] + slots] = 1.0, 1.0
        if col[i - 1] >= 0:
            d_coef[0, col[i - 1]], d_coef[1, col[i - 1] + slots] = -1.0, -1.0
        d0 = -fixed_xy[i - 1]
        f_coef, l_coef = fwd @ d_coef, lat @ d_coef
        f0, l0 = float(fwd @ d0), float(lat @ d0)
        sigma = 1.0 if feet[i].side == "left" else -1.0
        step_x, step_y = feet[i].step_xy
        row = g_row + 2 * k
        g[row], g[row + 1] = f_coef, sigma * l_coef
        lower[row], upper[row] = step_x - cfg.step_box_m - f0, step_x + cfg.step_box_m - f0
        lower[row + 1], upper[row + 1] = cfg.lateral_min_m - sigma * l0, cfg.lateral_max_m - sigma * l0
        a_mat[r0 + 4 * k] = w_s * f_coef
        a_mat[r0 + 4 * k + 1] = w_l * l_coef
        b_vec[r0 + 4 * k] = w_s * (step_x - f0)
        b_vec[r0 + 4 * k + 1] = w_l * (step_y - l0)
        a_mat[r0 + 4 * k + 2, col[i]] = w_a
        a_mat[r0 + 4 * k + 3, col[i] + slots] = w_a
        b_vec[r0 + 4 * k + 2] = w_a * feet[i].nominal_xy[0]
        b_vec[r0 + 4 * k + 3] = w_a * feet[i].nominal_xy[1]
