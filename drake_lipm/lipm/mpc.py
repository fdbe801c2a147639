"""LIPM model-predictive control with footstep adaptation: the condensed QP (pure numpy).

The model is Wieber's (2006) jerk-controlled LIPM: per horizontal axis the state (c, c_dot, c_ddot)
is driven by a piecewise-constant jerk over samples of length T,

    x_{k+1} = A x_k + B j_k,   A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]],   B = [T^3/6, T^2/2, T],

and the ZMP is z = c - (z_c / g) c_ddot (Kajita 2001 eq. 15 with zero input torque; the same plane).
Over N samples the states are affine in the jerks, X = S x0 + U j, which eliminates them (the
"condensed" form). The footholds of the next steps are decision variables as in Herdt et al. 2010;
their yaws are fixed by the turn command.

Constraints at every sample k = 1..N (the ZMP only at the samples, as in Wieber's scheme):

* single support on foot a: the ZMP in the foot's rotated sole rectangle (shrunk by a margin); on point feet (soles
  of no size) on its contact point;
* double support from foot a to foot b, a fraction s of the way: the ZMP in
  (1 - s)(p_a + A) + s (p_b + B), the Minkowski combination of the two rotated soles, whose
  half-planes use the normals of both rectangles with the support function
  (1 - s) h_A(n) + s h_B(n). It is linear in both foot positions and inside their convex hull. On point feet that
  is a point: a double support on two contacts already down has the whole segment between them instead (the
  ZMP of a point-foot walk has to pass beyond the CoM to shift it);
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
    MpcFeet,
    MpcQp,
    MpcSettings,
    MpcSolution,
)
from drake_lipm.lipm.mpc_rows import assemble, predict
from drake_lipm.qp.backends import solve_dense
from drake_lipm.qp.kkt import relaxed_optimum
from drake_lipm.qp.osqp_workspace import OsqpWorkspace

LIFTED_FOOT_SLOTS = 4
CONSTRAINT_TOLERANCE = {"daqp": 1e-6, "quadprog": 1e-6, "osqp": 1e-4}
OSQP_RETRIES = 3
"""Largest constraint violation a solver's answer may have (m for the ZMP and box rows): the dense
solvers are exact to about 1e-12; OSQP's first-order iterations stop at eps 1e-6 (its polished
answers reach 1e-9; an unpolished one slightly outside is solved again from itself, up to
OSQP_RETRIES times: on a pushed turning walk that fixed the first 1e-4 violation, not every one)."""
ASSEMBLY_PARAMETERS = (
    "sample_s",
    "zmp_ratio_s2",
    "sqrt_weight_zmp",
    "sqrt_weight_velocity",
    "sqrt_weight_jerk",
    "sqrt_weight_step",
    "sqrt_weight_step_lateral",
    "sqrt_weight_anchor",
    "half_length_m",
    "half_width_m",
    "step_box_m",
    "lateral_min_m",
    "lateral_max_m",
)
"""The scalars :func:`drake_lipm.lipm.mpc_rows.assemble` takes, in this order (z_c / g, the weights' square roots,
the sole's half sizes less the ZMP margin)."""
RELAXED_TOLERANCE = 1e-9
"""How far beyond an inequality row the optimum of the QP without its inequalities may lie and still be kept."""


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
        points = settings.sole_length_m == settings.sole_width_m == settings.zmp_margin_m == 0.0
        if np.any(half <= 0) and not points:  # point feet: soles of no size (mpc_rows.zmp_rows)
            raise ValueError("the ZMP margin leaves no sole")
        # the prediction rows the assembly reads, contiguous (the compiled matrix products need it)
        self._rows = {"s_zmp": np.ascontiguousarray(self._s["zmp"]), "u_zmp": np.ascontiguousarray(self._u["zmp"])}
        weights = [math.sqrt(getattr(settings, f"weight_{name}")) for name in ("zmp", "velocity", "jerk", "step")]
        weights += [math.sqrt(settings.weight_step_lateral), math.sqrt(settings.weight_anchor)]
        self._assembly = np.array(
            [t, ratio, *weights, *half, settings.step_box_m, settings.lateral_min_m, settings.lateral_max_m]
        )
        self._osqp = None
        self._lifted_masks = None
        self.relaxed_solves = 0
        """Solves answered by the QP without its inequalities, because its optimum met them all (``daqp`` only)."""
        w = max(1, min(settings.velocity_window, n))
        self._average = np.zeros((n, n))
        for k in range(n):
            k0 = min(k, n - w)
            self._average[k, k0 : k0 + w] = 1.0 / w
        self._rows["avg_s_vel"] = self._average @ self._s["vel"]  # the averaged velocity's prediction
        self._rows["avg_u_vel"] = self._average @ self._u["vel"]

    # ---------------------------------------------------------------- assembly
    def build(
        self, state: np.ndarray, feet: MpcFeet, support, velocity: np.ndarray, zmp_offset=None, lifted: bool = False
    ) -> MpcQp:
        """The QP for the CoM ``state`` (3, 2), footholds ``feet``, per-sample ``support`` and ``velocity`` (N, 2).

        ``feet`` is an :class:`MpcFeet`.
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
        free = feet.free
        if free.size and free[0]:
            raise ValueError("the first foothold of the horizon must be a foot on the ground")
        rows = self._rows
        p, q, g, upper, lower, slots = assemble(
            np.ascontiguousarray(state, dtype=float),
            feet.x_m,
            feet.y_m,
            feet.yaw_rad,
            free,
            feet.sign,
            feet.nominal_xy,
            feet.step_xy,
            np.asarray(ia, dtype=np.int64),
            np.asarray(ib, dtype=np.int64),
            np.asarray(sb, dtype=float),
            np.ascontiguousarray(velocity, dtype=float),
            np.zeros((n, 2)) if zmp_offset is None else np.ascontiguousarray(zmp_offset, dtype=float),
            lifted,
            self._assembly,
            rows["s_zmp"],
            rows["u_zmp"],
            rows["avg_s_vel"],
            rows["avg_u_vel"],
            self._average,
            LIFTED_FOOT_SLOTS,
        )
        n_eq = 6 * n if lifted else 0
        return MpcQp(p, q, g, upper, lower, int(free.sum()), n_eq, slots, cfg.sample_s if lifted else 1.0)

    def solution(self, qp: MpcQp, u: np.ndarray, state: np.ndarray) -> MpcSolution:
        """Predicted trajectories of a solver's ``u`` (either form)."""
        n, m = self.settings.horizon, qp.n_free
        slots = qp.foot_slots if qp.foot_slots is not None else m
        u, jerk, pred, footholds = predict(
            np.asarray(u, dtype=float), qp.n_states, qp.input_scale, n, m, slots, self._s_all, self._u_all,
            np.ascontiguousarray(state, dtype=float),
        )  # fmt: skip
        return MpcSolution(jerk, pred[:n], pred[n : 2 * n], pred[2 * n : 3 * n], pred[3 * n :], footholds, u)

    def solve(self, qp: MpcQp, solver: str = "daqp"):
        """U for ``qp``; raise :class:`MpcInfeasible` when the solver finds none or breaks a constraint.

        ``osqp`` expects the lifted form (``build(..., lifted=True)``) and keeps one persistent,
        warm-started workspace (:class:`drake_lipm.qp.osqp_workspace.OsqpWorkspace`); ``daqp`` and
        ``quadprog`` solve either form densely. ``daqp`` first solves the QP without its inequalities, in compiled
        code, and keeps that answer when it meets them all (:meth:`_relaxed`, exact).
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
        elif solver == "daqp" and (u := self._relaxed(qp)) is not None:
            self.relaxed_solves += 1
            return u
        else:  # the lifted form's first n_states rows are its dynamics: equalities
            u, ok, _ = solve_dense(qp.p, qp.q, qp.g, qp.lower, qp.h, qp.n_states, solver)
        if not ok or not np.all(np.isfinite(u)):
            raise MpcInfeasible(f"LIPM MPC: {solver} found no solution")
        violation = qp.violation(u)
        if violation > CONSTRAINT_TOLERANCE.get(solver, 1e-6):
            raise MpcInfeasible(f"LIPM MPC: {solver} returned a point violating a constraint by {violation:.2e}")
        return u

    def warm_up(self, qp: MpcQp, state: np.ndarray) -> None:
        """Run the compiled steps of a solve and of :meth:`solution` on ``qp`` and forget them (MpcWalk._warm_up)."""
        self._relaxed(qp)
        self.solution(qp, np.zeros(qp.n_var), state)

    @staticmethod
    def _relaxed(qp: MpcQp):
        """The optimum of ``qp`` without its inequalities if it meets every row, else None.

        Condensed: the unconstrained optimum; lifted: that of its dynamics only. Kept, it is the QP's optimum
        (:func:`drake_lipm.qp.kkt.relaxed_optimum`). On the humanoid's pushed walk 148 of 150 updates are answered so.
        """
        return relaxed_optimum(
            qp.p, qp.q, qp.g, qp.lower, qp.h, qp.n_states, CONSTRAINT_TOLERANCE["daqp"], RELAXED_TOLERANCE
        )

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
