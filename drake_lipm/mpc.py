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

import dataclasses
import math

import numpy as np

from drake_lipm.errors import DrakeLipmError

GRAVITY = 9.81


class MpcInfeasible(DrakeLipmError):
    """The MPC's QP has no solution (for example a push no footstep in the box can catch)."""

    def __init__(self, message: str, status: str = "infeasible"):
        super().__init__(message)
        self.status = status


@dataclasses.dataclass(frozen=True)
class MpcSettings:
    """Horizon, weights and footstep box of the MPC (``planner.mpc_*`` keys)."""

    com_height_m: float
    sole_length_m: float
    sole_width_m: float
    sample_s: float = 0.1
    horizon: int = 16
    weight_jerk: float = 1e-5
    weight_velocity: float = 1.0
    velocity_window: int = 5
    """Samples over which the CoM velocity is averaged before it is compared with the command (one step
    period: the lateral sway of walking averages out, so tracking does not narrow the steps)."""
    weight_zmp: float = 10.0
    """ZMP (the multibody one: pendulum ZMP + momentum shift) minus the support centre. At 1 the MPC
    let it run to the toe at lift-off (4 m/s) and the humanoid's stance foot rocked on the circle."""
    weight_step: float = 1.0
    """Each free foothold's forward displacement from the foot before it minus the nominal one."""
    weight_step_lateral: float = 10.0
    """The same sideways: without it the walk narrows its steps to save the jerk of the lateral sway."""
    weight_anchor: float = 1.0
    zmp_margin_m: float = 0.01
    step_box_m: float = 0.1
    lateral_min_m: float = 0.08
    lateral_max_m: float = 0.25


@dataclasses.dataclass(frozen=True)
class MpcFoot:
    """A foothold the horizon uses: fixed (a foot on the ground) or free (a decision variable).

    ``nominal_xy`` is the foothold's nominal absolute place; ``step_xy`` the nominal displacement
    from the foot before it, in that foot's frame (x forward, y to the left).
    """

    side: str
    x_m: float
    y_m: float
    yaw_rad: float
    free: bool
    nominal_xy: tuple = (0.0, 0.0)
    step_xy: tuple = (0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class SupportSample:
    """The support at one horizon sample: feet a and b (equal in single support), fraction s toward b."""

    a: int
    b: int
    s: float = 0.0


@dataclasses.dataclass
class MpcQp:
    """min 1/2 u^T P u + q^T u  s.t.  lower <= G u <= h, u = [jerk_x (N), jerk_y (N), free x (m), free y (m)]."""

    p: np.ndarray
    q: np.ndarray
    g: np.ndarray
    h: np.ndarray
    lower: np.ndarray
    n_free: int

    def violation(self, u: np.ndarray) -> float:
        """Largest constraint violation at u (0 when feasible)."""
        gu = self.g @ u
        return float(max(0.0, np.max(gu - self.h, initial=0.0), np.max(self.lower - gu, initial=0.0)))

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        return self.p.shape[0]


@dataclasses.dataclass
class MpcSolution:
    """The plan: jerks (N, 2), predicted CoM position/velocity/acceleration and ZMP (N, 2), free footholds (m, 2)."""

    jerk: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    footholds: np.ndarray
    u: np.ndarray


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def step_state(state: np.ndarray, jerk, dt: float) -> np.ndarray:
    """Exact integration of (c, c_dot, c_ddot) per axis (columns) under constant jerk for ``dt``."""
    c, v, a = state
    j = np.asarray(jerk, dtype=float)
    return np.array(
        [c + v * dt + a * dt**2 / 2 + j * dt**3 / 6, v + a * dt + j * dt**2 / 2, a + j * dt],
    )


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
        ratio = settings.com_height_m / GRAVITY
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
        w = max(1, min(settings.velocity_window, n))
        self._average = np.zeros((n, n))
        for k in range(n):
            k0 = min(k, n - w)
            self._average[k, k0 : k0 + w] = 1.0 / w

    # ---------------------------------------------------------------- assembly
    def build(self, state: np.ndarray, feet: list, support, velocity: np.ndarray, zmp_offset=None) -> MpcQp:
        """The QP for the CoM ``state`` (3, 2), footholds ``feet``, per-sample ``support`` and ``velocity`` (N, 2).

        ``support`` is a list of :class:`SupportSample` or a tuple of arrays (a, b, s). ``zmp_offset``
        (N, 2) is added to the pendulum's ZMP before it meets the support region and the centring cost:
        the shift the legs' planned angular momentum gives the multibody ZMP (drake_lipm.momentum), so
        that the ZMP the robot produces, not the pendulum's, is kept in the soles.

        The ZMP rows are two-sided: each pair of opposite normals n, -n of a sole is one row
        -h(n) <= n . (z - centre) <= h(n), so a single-support sample has 2 rows and a double-support
        sample 4 (2 when both soles have the same yaw).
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
        n_var = 2 * n + 2 * m
        col = np.full(len(feet), -1)
        col[free] = 2 * n + np.arange(m)
        fixed_xy = np.array([[0.0, 0.0] if f.free else [f.x_m, f.y_m] for f in feet])
        half = self._half
        sa = 1.0 - sb
        zu = self._u["zmp"]
        zmp0 = self._s["zmp"] @ state  # (n, 2)
        if zmp_offset is not None:
            zmp0 = zmp0 + zmp_offset
        centre0 = sa[:, None] * fixed_xy[ia] + sb[:, None] * fixed_xy[ib]
        # one row per (sample, normal): normal, bound (float arithmetic: 16 samples x 2-4 rows per tick)
        k_rows, normal_rows, bound_rows = [], [], []
        trig = [(math.cos(f.yaw_rad), math.sin(f.yaw_rad)) for f in feet]
        hx, hy = float(half[0]), float(half[1])
        for k, (fa, fb, wa, wb) in enumerate(zip(ia.tolist(), ib.tolist(), sa.tolist(), sb.tolist())):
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
        krow = np.array(k_rows)
        nrm = np.array(normal_rows)
        bound = np.array(bound_rows)
        n_zmp = len(krow)
        g = np.zeros((n_zmp + 2 * m, n_var))
        g[:n_zmp, :n] = nrm[:, 0:1] * zu[krow]
        g[:n_zmp, n : 2 * n] = nrm[:, 1:2] * zu[krow]
        rows = np.arange(n_zmp)
        for foot_index, weight in ((ia, sa), (ib, sb)):
            c = col[foot_index][krow]
            w = weight[krow]
            sel = (c >= 0) & (w != 0.0)  # rows are unique here, so fancy += is exact
            g[rows[sel], c[sel]] -= nrm[sel, 0] * w[sel]
            g[rows[sel], c[sel] + m] -= nrm[sel, 1] * w[sel]
        offset = np.einsum("rd,rd->r", nrm, (zmp0 - centre0)[krow])
        upper = np.concatenate([bound - offset, np.zeros(2 * m)])
        lower = np.concatenate([-bound - offset, np.zeros(2 * m)])
        # cost rows: ZMP to the support centre, velocity, jerk, then 4 per free foothold
        w_z, w_v, w_j = math.sqrt(cfg.weight_zmp), math.sqrt(cfg.weight_velocity), math.sqrt(cfg.weight_jerk)
        a_mat = np.zeros((6 * n + 4 * m, n_var))
        b_vec = np.zeros(6 * n + 4 * m)
        a_mat[:n, :n] = w_z * zu
        a_mat[n : 2 * n, n : 2 * n] = w_z * zu
        for foot_index, weight in ((ia, sa), (ib, sb)):
            c = col[foot_index]
            sel = (c >= 0) & (weight != 0.0)
            k_sel = np.flatnonzero(sel)
            a_mat[k_sel, c[sel]] -= w_z * weight[sel]
            a_mat[n + k_sel, c[sel] + m] -= w_z * weight[sel]
        b_vec[:n] = w_z * (centre0[:, 0] - zmp0[:, 0])
        b_vec[n : 2 * n] = w_z * (centre0[:, 1] - zmp0[:, 1])
        # velocity: the moving average over velocity_window samples (rows past the end repeat the last window)
        avg = self._average
        vel0 = avg @ (self._s["vel"] @ state)
        uv = avg @ self._u["vel"]
        v_cmd = avg @ velocity
        a_mat[2 * n : 3 * n, :n] = w_v * uv
        a_mat[3 * n : 4 * n, n : 2 * n] = w_v * uv
        b_vec[2 * n : 3 * n] = w_v * (v_cmd[:, 0] - vel0[:, 0])
        b_vec[3 * n : 4 * n] = w_v * (v_cmd[:, 1] - vel0[:, 1])
        a_mat[4 * n + np.arange(2 * n), np.arange(2 * n)] = w_j
        # free footholds: box in the previous foot's frame, nominal displacement, nominal place
        w_s, w_l, w_a = math.sqrt(cfg.weight_step), math.sqrt(cfg.weight_step_lateral), math.sqrt(cfg.weight_anchor)
        r0 = 6 * n
        for k, i in enumerate(free):
            fwd, lat = _rot(feet[i - 1].yaw_rad).T  # the previous foot's x and y axes in the world
            d_coef = np.zeros((2, n_var))  # p_i - p_prev
            d_coef[0, col[i]], d_coef[1, col[i] + m] = 1.0, 1.0
            if col[i - 1] >= 0:
                d_coef[0, col[i - 1]], d_coef[1, col[i - 1] + m] = -1.0, -1.0
            d0 = -fixed_xy[i - 1]
            f_coef, l_coef = fwd @ d_coef, lat @ d_coef
            f0, l0 = float(fwd @ d0), float(lat @ d0)
            sigma = 1.0 if feet[i].side == "left" else -1.0
            step_x, step_y = feet[i].step_xy
            row = n_zmp + 2 * k
            g[row], g[row + 1] = f_coef, sigma * l_coef
            lower[row], upper[row] = step_x - cfg.step_box_m - f0, step_x + cfg.step_box_m - f0
            lower[row + 1], upper[row + 1] = cfg.lateral_min_m - sigma * l0, cfg.lateral_max_m - sigma * l0
            a_mat[r0 + 4 * k] = w_s * f_coef
            a_mat[r0 + 4 * k + 1] = w_l * l_coef
            b_vec[r0 + 4 * k] = w_s * (step_x - f0)
            b_vec[r0 + 4 * k + 1] = w_l * (step_y - l0)
            a_mat[r0 + 4 * k + 2, col[i]] = w_a
            a_mat[r0 + 4 * k + 3, col[i] + m] = w_a
            b_vec[r0 + 4 * k + 2] = w_a * feet[i].nominal_xy[0]
            b_vec[r0 + 4 * k + 3] = w_a * feet[i].nominal_xy[1]
        p = 2.0 * a_mat.T @ a_mat
        p[np.diag_indices(n_var)] += 1e-9
        q = -2.0 * a_mat.T @ b_vec
        return MpcQp(p, q, g, upper, lower, m)

    def solution(self, qp: MpcQp, u: np.ndarray, state: np.ndarray) -> MpcSolution:
        """Predicted trajectories of a solver's ``u``."""
        n, m = self.settings.horizon, qp.n_free
        jerk = np.column_stack([u[:n], u[n : 2 * n]])
        pred = self._s_all @ state + self._u_all @ jerk  # (4 n, 2)
        footholds = np.column_stack([u[2 * n : 2 * n + m], u[2 * n + m :]])
        return MpcSolution(jerk, pred[:n], pred[n : 2 * n], pred[2 * n : 3 * n], pred[3 * n :], footholds, u)

    def solve(self, qp: MpcQp, solver: str = "daqp"):
        """U for ``qp``; raise :class:`MpcInfeasible` when the solver finds none or breaks a constraint."""
        if solver == "daqp":
            import daqp

            u, _, flag, _ = daqp.solve(qp.p, qp.q, qp.g, qp.h, qp.lower, np.zeros(len(qp.h), dtype=np.intc))
            ok = flag > 0
        else:
            import qpsolvers

            u = qpsolvers.solve_qp(
                qp.p, qp.q, np.vstack([qp.g, -qp.g]), np.concatenate([qp.h, -qp.lower]), solver=solver
            )
            ok = u is not None
        if not ok or not np.all(np.isfinite(u)):
            raise MpcInfeasible(f"LIPM MPC: {solver} found no solution")
        violation = qp.violation(u)
        if violation > 1e-6:
            raise MpcInfeasible(f"LIPM MPC: {solver} returned a point violating a constraint by {violation:.2e}")
        return u
