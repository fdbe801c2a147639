"""LIPM model-predictive control with footstep adaptation: the condensed QP (pure numpy).

The model is Wieber's (2006) jerk-controlled LIPM: per horizontal axis the state (c, c_dot, c_ddot)
is driven by a piecewise-constant jerk over samples of length T,

    x_{k+1} = A x_k + B j_k,   A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],   B = [T^3/6, T^2/2, T],

and the ZMP is z = c - (z_c / g) c_ddot (Kajita 2001 eq. 15 with zero input torque; the same plane).
Over N samples the states are affine in the jerks, X = S x0 + U j, which eliminates them (the
"condensed" form). The footholds of the next steps are decision variables as in Herdt et al. 2010;
their yaws are fixed by the turn command.

Constraints at every sample k = 1..N (the ZMP only at the samples, as in Wieber's scheme):

* single support on foot a: the ZMP in the foot's rotated sole rectangle (shrunk by a margin);
* double support from foot a to foot b, a fraction s of the way: the ZMP in
  (1 - s)(p_a + A) + s (p_b + B), the Minkowski combination of the two rotated soles, whose
  half-planes use the normals of both rectangles with the support function
  (1 - s) h_A(n) + s h_B(n). It is linear in both foot positions and inside their convex hull;
* each free foothold in a box in the frame of the foot before it: forward within
  ``step_box_m`` of the nominal displacement, sideways between ``lateral_min_m`` and
  ``lateral_max_m`` on its own side (the legs never cross).

Cost (each term a weighted least-squares row block, stacked once): jerk, the CoM velocity averaged
over one step period minus the commanded velocity (so the lateral sway of walking costs nothing),
ZMP minus the planned support centre ((1 - s) p_a + s p_b), each free
foothold minus its nominal place relative to the foot before it, and a pull of each free foothold to
its nominal absolute place (so that a long walk does not drift).
"""

from __future__ import annotations

import math

import numpy as np

from drake_lipm.errors import DrakeLipmFailure
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.mpc_problem import (
    MpcQp,
    MpcSettings,
    MpcSolution,
)
from drake_lipm.lipm.planar import rotation
from drake_lipm.qp.osqp_workspace import OsqpWorkspace

NO_BOUND = 1e30
LIFTED_FOOT_SLOTS = 4
CONSTRAINT_TOLERANCE = {"daqp": 1e-6, "quadprog": 1e-6, "osqp": 1e-4}
OSQP_RETRIES = 3
"""Largest constraint violation a solver's answer may have (m for the ZMP and box rows): the dense
solvers are exact to about 1e-12; OSQP's first-order iterations stop at eps 1e-6 (its polished
answers reach 1e-9; an unpolished one slightly outside is solved again from itself, up to
OSQP_RETRIES times: on a pushed turning walk that fixed the first 1e-4 violation, not every one)."""


class MpcInfeasible(DrakeLipmFailure):
    """The MPC's QP has no solution (for example a push no footstep in the box can catch)."""

    def __init__(self, message: str, status: str = "infeasible"):
        super().__init__(message)
        self.status = status


class LipmMpc:
    """The condensed LIPM MPC of the module text; :meth:`build` then :meth:`solve`."""

    def __init__(self, settings: MpcSettings):
        self.settings = settings
        n, t = settings.horizon, settings.sample_s
        a = np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
        b = np.array([t**3 / 6, t * t / 2, t])
        s_mat = np.zeros((3 * n, 3))
        u_mat = np.zeros((3 * n, n))
        power = np.eye(3)
        for k in range(n):
            power = a @ power
            s_mat[3 * k : 3 * k + 3] = power
            for i in range(k + 1):
                u_mat[3 * k : 3 * k + 3, i] = np.linalg.matrix_power(a, k - i) @ b
        self._s = {name: s_mat[row::3] for row, name in enumerate(("pos", "vel", "acc"))}
        self._u = {name: u_mat[row::3] for row, name in enumerate(("pos", "vel", "acc"))}
        ratio = settings.com_height_m / GRAVITY_MPS2
        self._s["zmp"] = self._s["pos"] - ratio * self._s["acc"]
        self._u["zmp"] = self._u["pos"] - ratio * self._u["acc"]
        names = ("pos", "vel", "acc", "zmp")
        self._s_all = np.vstack([self._s[k] for k in names])  # (4 n, 3): every prediction at once
        self._u_all = np.vstack([self._u[k] for k in names])
        half = np.array(
            [settings.sole_length_m / 2 - settings.zmp_margin_m, settings.sole_width_m / 2 - settings.zmp_margin_m]
        )
        if np.any(half <= 0):
            raise ValueError("the ZMP margin leaves no sole")
        self._half = half
        self._osqp = None
        self._lifted_masks = None
        w = max(1, min(settings.velocity_window, n))
        self._average = np.zeros((n, n))
        for k in range(n):
            k0 = min(k, n - w)
            self._average[k, k0 : k0 + w] = 1.0 / w

    # ---------------------------------------------------------------- assembly
    def build(
        self, state: np.ndarray, feet: list, support, velocity: np.ndarray, zmp_offset=None, lifted: bool = False
    ) -> MpcQp:
        """The QP for the CoM ``state`` (3, 2), footholds ``feet``, per-sample ``support`` and ``velocity`` (N, 2).

        ``support`` is a list of :class:`SupportSample` or a tuple of arrays (a, b, s). ``zmp_offset``
        (N, 2) is added to the pendulum's ZMP before it meets the support region and the centring cost:
        the shift the legs' planned angular momentum gives the multibody ZMP (drake_lipm.robot.momentum), so
        that the ZMP the robot produces, not the pendulum's, is kept in the soles.

        The ZMP rows are two-sided: each pair of opposite normals n, -n of a sole is one row
        -h(n) <= n . (z - centre) <= h(n), so a single-support sample has 2 rows and a double-support
        sample 4 (2 when both soles have the same yaw).

        ``lifted`` keeps the states as variables, u = [X (6 N: per axis, per sample c, c_dot, c_ddot),
        jerks, footholds], with the dynamics as the first 6 N rows (lower = upper): the sparse form for
        OSQP. Otherwise the states are eliminated (the condensed, dense form).
        """
        cfg = self.settings
        n = cfg.horizon
        if isinstance(support, tuple):  # (a, b, s) arrays
            ia, ib, sb = (np.asarray(v) for v in support)
        else:
            ia = np.array([sp.a for sp in support])
            ib = np.array([sp.b for sp in support])
            sb = np.array([sp.s for sp in support], dtype=float)
        if len(ia) != n:
            raise ValueError(f"support has {len(ia)} samples, the horizon {n}")
        free = [i for i, f in enumerate(feet) if f.free]
        if free and free[0] == 0:
            raise ValueError("the first foothold of the horizon must be a foot on the ground")
        m = len(free)
        n_x = 6 * n if lifted else 0  # state columns before the jerks
        n_eq = 6 * n if lifted else 0
        # the lifted form keeps fixed shapes for a persistent workspace: LIFTED_FOOT_SLOTS foothold
        # slots (unused ones pinned at 0) and 4 ZMP rows per sample (unused ones unbounded)
        slots = max(m, LIFTED_FOOT_SLOTS) if lifted else m
        n_var = n_x + 2 * n + 2 * slots
        jx, jy = n_x, n_x + n  # first jerk column of each axis
        col = np.full(len(feet), -1)
        col[free] = n_x + 2 * n + np.arange(m)
        fixed_xy = np.array([[0.0, 0.0] if f.free else [f.x_m, f.y_m] for f in feet])
        sa = 1.0 - sb
        ratio = cfg.com_height_m / GRAVITY_MPS2
        zu = self._u["zmp"]
        zmp0 = np.zeros((n, 2)) if lifted else self._s["zmp"] @ state  # (n, 2)
        if zmp_offset is not None:
            zmp0 = zmp0 + zmp_offset
        centre0 = sa[:, None] * fixed_xy[ia] + sb[:, None] * fixed_xy[ib]

        def state_col(axis: int, k, part: int):
            return _state_col(n, axis, k, part)

        krow, nrm, bound = _zmp_rows(feet, ia, ib, sa, sb, self._half, lifted)
        n_zmp = len(krow)
        g = np.zeros((n_eq + n_zmp + 2 * slots, n_var))
        upper = np.zeros(len(g))
        lower = np.zeros(len(g))
        if lifted:
            self._dynamics_rows(state, (jx, jy), g, lower, upper)
        zr = n_eq + np.arange(n_zmp)
        if lifted:
            for axis in range(2):
                g[zr, state_col(axis, krow, 0)] = nrm[:, axis]
                g[zr, state_col(axis, krow, 2)] = -ratio * nrm[:, axis]
        else:
            g[zr, jx : jx + n] = nrm[:, 0:1] * zu[krow]
            g[zr, jy : jy + n] = nrm[:, 1:2] * zu[krow]
        for foot_index, weight in ((ia, sa), (ib, sb)):
            c = col[foot_index][krow]
            w = weight[krow]
            sel = (c >= 0) & (w != 0.0)  # rows are unique here, so fancy += is exact
            g[zr[sel], c[sel]] -= nrm[sel, 0] * w[sel]
            g[zr[sel], c[sel] + slots] -= nrm[sel, 1] * w[sel]
        offset = np.einsum("rd,rd->r", nrm, (zmp0 - centre0)[krow])
        upper[zr] = bound - offset
        lower[zr] = -bound - offset
        # cost rows: ZMP to the support centre, velocity, jerk, then 4 per free foothold
        w_z, w_v, w_j = math.sqrt(cfg.weight_zmp), math.sqrt(cfg.weight_velocity), math.sqrt(cfg.weight_jerk)
        a_mat = np.zeros((6 * n + 4 * slots, n_var))
        b_vec = np.zeros(6 * n + 4 * slots)
        ks = np.arange(n)
        for axis, j0 in ((0, jx), (1, jy)):
            rows_z = axis * n + ks
            if lifted:
                a_mat[rows_z, state_col(axis, ks, 0)] = w_z
                a_mat[rows_z, state_col(axis, ks, 2)] = -w_z * ratio
            else:
                a_mat[rows_z, j0 : j0 + n] = w_z * zu
        for foot_index, weight in ((ia, sa), (ib, sb)):
            c = col[foot_index]
            sel = (c >= 0) & (weight != 0.0)
            k_sel = np.flatnonzero(sel)
            a_mat[k_sel, c[sel]] -= w_z * weight[sel]
            a_mat[n + k_sel, c[sel] + slots] -= w_z * weight[sel]
        b_vec[:n] = w_z * (centre0[:, 0] - zmp0[:, 0])
        b_vec[n : 2 * n] = w_z * (centre0[:, 1] - zmp0[:, 1])
        # velocity: the moving average over velocity_window samples (rows past the end repeat the last window)
        avg = self._average
        vel0 = np.zeros((n, 2)) if lifted else avg @ (self._s["vel"] @ state)
        v_cmd = avg @ velocity
        for axis, j0 in ((0, jx), (1, jy)):
            rows_v = 2 * n + axis * n + ks
            if lifted:
                a_mat[np.ix_(rows_v, state_col(axis, ks, 1))] = w_v * avg
            else:
                a_mat[rows_v, j0 : j0 + n] = w_v * (avg @ self._u["vel"])
            b_vec[rows_v] = w_v * (v_cmd[:, axis] - vel0[:, axis])
        a_mat[4 * n + np.arange(2 * n), jx + np.arange(2 * n)] = w_j / cfg.sample_s if lifted else w_j
        self._foothold_rows(feet, free, col, slots, fixed_xy, n_eq + n_zmp, 6 * n, g, lower, upper, a_mat, b_vec)
        for k in range(m, slots):  # unused slots of the lifted form: pinned at 0
            row = n_eq + n_zmp + 2 * k
            g[row, n_x + 2 * n + k], g[row + 1, n_x + 2 * n + slots + k] = 1.0, 1.0
        p = 2.0 * a_mat.T @ a_mat
        p[np.diag_indices(n_var)] += 1e-9
        q = -2.0 * a_mat.T @ b_vec
        return MpcQp(p, q, g, upper, lower, m, n_eq, slots, cfg.sample_s if lifted else 1.0)

    def _dynamics_rows(self, state: np.ndarray, jerk_columns: tuple, g, lower, upper) -> None:
        """The lifted form's dynamics rows, X_k - A X_{k-1} - B j_k = 0 with X_{-1} the measured ``state``."""
        n, t = self.settings.horizon, self.settings.sample_s
        a_dyn = np.array([[1.0, t, t * t / 2], [0.0, 1.0, t], [0.0, 0.0, 1.0]])
        b_dyn = np.array([t**3 / 6, t * t / 2, t])
        for axis, j0 in enumerate(jerk_columns):
            for k in range(n):
                rows3 = _state_col(n, axis, k, np.arange(3))  # the rows share the state's index
                g[rows3, rows3] = 1.0
                if k > 0:
                    g[np.ix_(rows3, _state_col(n, axis, k - 1, np.arange(3)))] = -a_dyn
                else:
                    upper[rows3] = lower[rows3] = a_dyn @ state[:, axis]
                g[rows3, j0 + k] = -b_dyn / t  # the lifted form's input is the acceleration step j T

    def _foothold_rows(self, feet, free, col, slots, fixed_xy, g_row, r0, g, lower, upper, a_mat, b_vec) -> None:
        """Write each free foothold's rows: its box and its costs.

        The box lies in the previous foot's frame (constraint rows from ``g_row``); the cost rows from ``r0``
        pull the foothold to its nominal displacement and to its nominal place.
        """
        cfg = self.settings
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

    def solution(self, qp: MpcQp, u: np.ndarray, state: np.ndarray) -> MpcSolution:
        """Predicted trajectories of a solver's ``u`` (either form)."""
        u = qp.condensed_u(u)
        n, m = self.settings.horizon, qp.n_free
        slots = qp.foot_slots if qp.foot_slots is not None else m
        jerk = np.column_stack([u[:n], u[n : 2 * n]])
        pred = self._s_all @ state + self._u_all @ jerk  # (4 n, 2)
        footholds = np.column_stack([u[2 * n : 2 * n + m], u[2 * n + slots : 2 * n + slots + m]])
        return MpcSolution(jerk, pred[:n], pred[n : 2 * n], pred[2 * n : 3 * n], pred[3 * n :], footholds, u)

    def solve(self, qp: MpcQp, solver: str = "daqp"):
        """U for ``qp``; raise :class:`MpcInfeasible` when the solver finds none or breaks a constraint.

        ``osqp`` expects the lifted form (``build(..., lifted=True)``) and keeps one persistent,
        warm-started workspace (:class:`drake_lipm.qp.osqp_workspace.OsqpWorkspace`); ``daqp`` and
        ``quadprog`` solve either form densely.
        daqp starts cold: warm-starting it from the previous plan shifted by one sample (its
        ``primal_start``) made the median solve slower on this machine, 48 against 35 us.
        """
        if solver == "osqp":
            if self._osqp is None:
                # eps_prim_inf: at OSQP's default 1e-5 it called a pushed turning walk infeasible
                self._osqp = OsqpWorkspace(
                    *self.lifted_pattern(),
                    eps_abs=1e-6,
                    eps_rel=1e-6,
                    max_iter=20000,
                    eps_prim_inf=1e-9,
                    eps_dual_inf=1e-9,
                )
            u, ok = self._osqp.solve(qp.p, qp.q, qp.g, qp.lower, qp.h)
            for _ in range(OSQP_RETRIES):  # an unpolished answer a little outside: iterate on from it
                if not ok or qp.violation(u) <= CONSTRAINT_TOLERANCE["osqp"]:
                    break
                u, ok = self._osqp.solve(qp.p, qp.q, qp.g, qp.lower, qp.h)
        elif solver == "daqp":
            import daqp

            u, _, flag, _ = daqp.solve(qp.p, qp.q, qp.g, qp.h, qp.lower, self._sense(qp))
            ok = flag > 0
        else:
            import qpsolvers

            eq = slice(0, qp.n_states)
            rows = slice(qp.n_states, None)
            u = qpsolvers.solve_qp(
                qp.p,
                qp.q,
                np.vstack([qp.g[rows], -qp.g[rows]]),
                np.concatenate([qp.h[rows], -qp.lower[rows]]),
                qp.g[eq] if qp.n_states else None,
                qp.h[eq] if qp.n_states else None,
                solver=solver,
            )
            ok = u is not None
        if not ok or not np.all(np.isfinite(u)):
            raise MpcInfeasible(f"LIPM MPC: {solver} found no solution")
        violation = qp.violation(u)
        if violation > CONSTRAINT_TOLERANCE.get(solver, 1e-6):
            raise MpcInfeasible(f"LIPM MPC: {solver} returned a point violating a constraint by {violation:.2e}")
        return u

    def lifted_pattern(self):
        """(upper-triangular P mask, constraint mask) of every lifted problem: its structural nonzeros."""
        if self._lifted_masks is not None:
            return self._lifted_masks
        n, slots = self.settings.horizon, LIFTED_FOOT_SLOTS
        n_x, n_var = 6 * n, 8 * n + 2 * slots
        feet = np.arange(n_x + 2 * n, n_var)
        mask_a = np.zeros((n_x + 4 * n + 2 * slots, n_var), dtype=bool)
        cost = np.zeros((6 * n + 4 * slots, n_var), dtype=bool)
        for axis in range(2):
            for k in range(n):
                base = axis * 3 * n + 3 * k
                rows3 = base + np.arange(3)
                mask_a[np.ix_(rows3, rows3)] = True
                if k > 0:
                    mask_a[np.ix_(rows3, rows3 - 3)] = True
                mask_a[rows3, n_x + axis * n + k] = True
                cost[axis * n + k, [base, base + 2]] = True  # ZMP rows
                cost[2 * n + axis * n + k, axis * 3 * n + 3 * np.arange(n) + 1] = True  # averaged velocity
            cost[axis * n : (axis + 1) * n, feet] = True
        for k in range(n):
            rows = n_x + 4 * k + np.arange(4)
            for axis in range(2):
                mask_a[np.ix_(rows, axis * 3 * n + 3 * k + np.array([0, 2]))] = True
            mask_a[np.ix_(rows, feet)] = True
        mask_a[n_x + 4 * n :, feet] = True
        cost[4 * n + np.arange(2 * n), n_x + np.arange(2 * n)] = True
        cost[6 * n :, feet] = True
        structural = (cost.astype(float).T @ cost.astype(float)) > 0
        mask_p = np.triu(structural | np.eye(n_var, dtype=bool))
        self._lifted_masks = (mask_p, mask_a)
        return self._lifted_masks

    @staticmethod
    def _sense(qp: MpcQp) -> np.ndarray:
        sense = np.zeros(len(qp.h), dtype=np.intc)
        sense[: qp.n_states] = 5  # equality rows (daqp)
        return sense


def _zmp_rows(feet: list, ia, ib, sa, sb, half, lifted: bool):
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


def _state_col(n: int, axis: int, k, part: int):
    """Column of state ``part`` (0 c, 1 c_dot, 2 c_ddot) of sample ``k`` on ``axis`` in the lifted form."""
    return axis * 3 * n + 3 * np.asarray(k) + part
