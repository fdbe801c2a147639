"""Duong & Tran's gait plan for their 7-DOF biped from the 3D-LIPM (sections 2-3), as printed and as derived.

The paper's frame: origin at the stance tip, x forward, y up, z to the side (its eqs. 1-2; the product's frame
is x forward, y left, z up, so paper z = -product y). One gait cycle:

* single phase (0 <= t <= T_s): the CoM on the LIPM at height y_G, x_G = C1 e^{-mu t} + C2 e^{mu t} and z_G =
  C3 e^{-mu t} + C4 e^{mu t} (eqs. 16-17), mu = sqrt(g / y_G) (eq. 15); the swing tip on x_e = -0.09 + 0.135 t^2
  - 0.045 t^3 and y_e = 0.08 t^2 - 0.08 t^3 + 0.02 t^4 (eqs. 23-24);
* double phase (0 <= t <= T_D, the clock restarted): the CoM on the straight line x_G = 0.03 + 0.16115 t, z_G =
  -0.0333 - 0.17651 t (eq. 25), both tips on the ground, the other one L_s ahead (eq. 26).

:data:`PRINTED` holds the paper's numbers. :func:`derived_plan` computes them from what the text states: the CoM
starts at (-x_c, -z_c) and ends at (x_c, -z_c) (points C and D, Fig. 5), x_c = L_s / 3 = 0.03 and z_c = 0.033
(C1 + C2 = -0.03 and C3 + C4 = -0.033 of the printed coefficients, which these conditions reproduce to their
printed digits; the printed double phase starts at z_G = -0.0333 instead), and the double phase continues D's
velocity on a straight line until x_G = L_s - x_c (point E, where the next single phase starts at -x_c
from the new stance tip). :func:`consistency` reports the jumps at D and E.

What the printed equations do not agree on (docs/papers.md):

* the swing tip's y_e is called a fifth-order polynomial and printed as a quartic (eq. 24);
* C4 is -0.000000712 in the text and -0.00000072 in eq. 22;
* eqs. 22-26 multiply the forward coordinates by cos(theta_r), which a declination (a rotation about the
  forward axis) leaves unchanged; eq. 18 has (cos theta_1 sin theta_4 - cos theta_r sin theta_2) where eq. 22
  has (sin theta_4 - sin theta_2), and eq. 20 a theta_7 the robot does not have;
* eq. 21b puts the CoM 0.041 + 0.0113 (cos theta_4 - cos theta_2) above the hip; the Table's masses at the
  joints the text names put it 0.045 m below (each leg's CoM 0.223 m below its hip): on a model built from the
  Table, y_G = 0.34 m is out of reach (0.30 m with straight legs);
* the printed double-phase line starts 0.4 mm off the printed single phase's end in z_G (the rounded C4).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2

TABLE1 = dict(l1=0.175, l2=0.165, l3=0.12, l4=0.165, l5=0.175, l6=0.10, m1=0.5, m5=0.5, m6=0.8, m7=2.5)
"""Duong & Tran's Table 1 (m, kg), as printed."""
LEG_MASS_KG = 1.5
BODY_MASS_KG = 4.3
DERIVED_MASSES = dict(m2=LEG_MASS_KG - TABLE1["m1"], m3=BODY_MASS_KG - TABLE1["m6"] - TABLE1["m7"])
DERIVED_MASSES["m4"] = LEG_MASS_KG - TABLE1["m5"]
"""The masses the Table leaves blank, from the text's sums: each leg 1.5 kg, the body m3 + m6 + m7 = 4.3 kg."""
BODY_TERM_M = 0.041
"""Eq. 21b's m_b d_b / M: the body's CoM offset above the hip over the whole mass, m."""
Z_C_M = 0.033
"""The CoM's side offset from the stance tip at the single phase's ends: C3 + C4 of the printed coefficients."""
LEG_TERM_M = 0.0113
"""Eqs. 21b-22's m_r (l2 - d_r) / M, m."""


@dataclasses.dataclass(frozen=True)
class GaitPlan:
    """One gait cycle of the paper's plan (lengths in m, times in s)."""

    y_g_m: float
    step_m: float
    """L_s: the distance from the stance tip to where the swing tip lands."""
    single_s: float
    """T_s."""
    c: tuple
    """(C1, C2, C3, C4) of eqs. 16-17."""
    line: tuple
    """(a0, a1, b0, b1) of eq. 25: x_G = a0 + a1 t, z_G = b0 + b1 t."""
    double_s: float
    """T_D: the double phase's duration (the paper does not print it: the line reaches x_G = L_s - x_c)."""
    tip_x: tuple = (-0.09, 0.0, 0.135, -0.045)
    """Coefficients of x_e in t^0..t^3 (eq. 23)."""
    tip_y: tuple = (0.0, 0.0, 0.08, -0.08, 0.02)
    """Coefficients of y_e in t^0..t^4 (eq. 24)."""

    @property
    def mu(self) -> float:
        """Mu = sqrt(g / y_G), 1/s (eq. 15)."""
        return math.sqrt(GRAVITY_MPS2 / self.y_g_m)

    def com_single(self, t_s):
        """(x_G, z_G, x_G_dot, z_G_dot) in the single phase at ``t_s`` (eqs. 16-17)."""
        c1, c2, c3, c4 = self.c
        mu = self.mu
        e_minus, e_plus = np.exp(-mu * np.asarray(t_s)), np.exp(mu * np.asarray(t_s))
        return (
            c1 * e_minus + c2 * e_plus,
            c3 * e_minus + c4 * e_plus,
            mu * (c2 * e_plus - c1 * e_minus),
            mu * (c4 * e_plus - c3 * e_minus),
        )

    def tip_single(self, t_s):
        """(x_e, y_e, x_e_dot, y_e_dot) of the swing tip in the single phase (eqs. 23-24)."""
        t = np.asarray(t_s, dtype=float)
        px, py = np.polynomial.Polynomial(self.tip_x), np.polynomial.Polynomial(self.tip_y)
        return px(t), py(t), px.deriv()(t), py.deriv()(t)

    def com_double(self, t_s):
        """(x_G, z_G, x_G_dot, z_G_dot) in the double phase (eq. 25)."""
        a0, a1, b0, b1 = self.line
        t = np.asarray(t_s, dtype=float)
        return a0 + a1 * t, b0 + b1 * t, a1 + 0.0 * t, b1 + 0.0 * t


def printed_plan() -> GaitPlan:
    """The paper's numbers: y_G 0.34, L_s 0.09, T_s 2, C1..C4 of section 3.2 and the line of eq. 25.

    T_D is not printed; it is the time the line takes to x_G = L_s - x_c = 0.06 (point E).
    """
    a0, a1 = 0.03, 0.16115
    return GaitPlan(
        y_g_m=0.34,
        step_m=0.09,
        single_s=2.0,
        c=(-0.03, 0.00000065, -0.03299, -0.000000712),
        line=(a0, a1, -0.0333, -0.17651),
        double_s=(0.09 - 0.03 - a0) / a1,
    )


def derived_plan(
    y_g_m: float = 0.34, step_m: float = 0.09, single_s: float = 2.0, x_c_m: float | None = None, z_c_m=None
) -> GaitPlan:
    """The plan from the text's conditions (module text).

    x_G from -x_c to x_c and z_G from -z_c back to -z_c over T_s (defaults x_c = L_s / 3 and z_c = 0.033 m, which
    give the printed C1..C4), then D's velocity on a straight line to x_G = L_s - x_c.

    The swing tip keeps the printed polynomials scaled to L_s and T_s: x_e from -L_s to L_s with zero speed at
    both ends, y_e the printed quartic's shape (a 0.02 m clearance at mid-phase for T_s = 2 s).
    """
    if not (y_g_m > 0.0 and step_m > 0.0 and single_s > 0.0):
        raise ValueError("the plan needs y_G > 0, L_s > 0 and T_s > 0")
    x_c = step_m / 3.0 if x_c_m is None else x_c_m
    z_c = Z_C_M if z_c_m is None else z_c_m
    if not 0.0 < x_c < step_m / 2.0:
        raise ValueError("x_c must be in (0, L_s / 2): the double phase must move the CoM forward")
    mu = math.sqrt(GRAVITY_MPS2 / y_g_m)
    e_minus, e_plus = math.exp(-mu * single_s), math.exp(mu * single_s)
    basis = np.array([[1.0, 1.0], [e_minus, e_plus]])
    c1, c2 = np.linalg.solve(basis, [-x_c, x_c])
    c3, c4 = np.linalg.solve(basis, [-z_c, -z_c])
    plan = GaitPlan(y_g_m, step_m, single_s, (float(c1), float(c2), float(c3), float(c4)), (0, 0, 0, 0), 0.0)
    x_d, z_d, xd_d, zd_d = (float(v) for v in plan.com_single(single_s))
    duration = (step_m - x_c - x_d) / xd_d
    scale_t = 2.0 / single_s
    stride = 2.0 * step_m  # from L_s behind the stance tip to L_s ahead of it
    tip_x = (-step_m, 0.0, 3.0 * stride / single_s**2, -2.0 * stride / single_s**3)
    tip_y = tuple(c * scale_t**k for k, c in enumerate(GaitPlan.tip_y))
    return dataclasses.replace(plan, line=(x_d, xd_d, z_d, zd_d), double_s=float(duration), tip_x=tip_x, tip_y=tip_y)


def consistency(plan: GaitPlan, l6_m: float = TABLE1["l6"]) -> dict:
    """The plan's own continuity (m, m/s).

    At D (single -> double) and at E (double -> the next single phase, whose CoM starts at (-x_c, +z_c) from the
    new stance tip, mirrored, L_s ahead and l6 to the side), and the swing tip's start and end (on the footholds
    -L_s and +L_s, at rest, on the ground).
    """
    x_end, z_end, xd_end, zd_end = (float(v) for v in plan.com_single(plan.single_s))
    a0, a1, b0, b1 = plan.line
    x0, z0, xd0, zd0 = (float(v) for v in plan.com_single(0.0))
    x_e, z_e = a0 + a1 * plan.double_s, b0 + b1 * plan.double_s
    tx0, ty0, txd0, tyd0 = (float(v) for v in plan.tip_single(0.0))
    tx1, ty1, txd1, tyd1 = (float(v) for v in plan.tip_single(plan.single_s))
    return {
        "D_position_jump_m": math.hypot(a0 - x_end, b0 - z_end),
        "D_velocity_jump_mps": math.hypot(a1 - xd_end, b1 - zd_end),
        # at E in the new stance tip's frame: x - L_s, and z mirrored about the new tip l6 to the side
        "E_position_jump_m": math.hypot((x_e - plan.step_m) - x0, (-l6_m - z_e) - z0),
        "E_velocity_jump_mps": math.hypot(a1 - xd0, -b1 - zd0),
        "tip_start_m": math.hypot(tx0 + plan.step_m, ty0),
        "tip_end_m": math.hypot(tx1 - plan.step_m, ty1),
        "tip_start_speed_mps": math.hypot(txd0, tyd0),
        "tip_end_speed_mps": math.hypot(txd1, tyd1),
    }


# ------------------------------------------------------------------------------------------- the printed kinematics
def printed_constraints(angles) -> np.ndarray:
    """The left-hand sides of eq. 22 (x_G, y_G, z_G) and eqs. 23-24 (x_e, y_e), as printed.

    Eq. 26 in the double phase is the same expression. The angles are (theta_1, theta_2, theta_4, theta_5,
    theta_r) in rad.
    """
    t1, t2, t4, t5, tr = (float(a) for a in angles)
    p = TABLE1
    cr, sr = math.cos(tr), math.sin(tr)
    leg_x = p["l1"] * math.sin(t1) + p["l2"] * math.sin(t2)
    leg_y = p["l1"] * math.cos(t1) + p["l2"] * math.cos(t2)
    return np.array(
        [
            leg_x * cr + LEG_TERM_M * cr * (math.sin(t4) - math.sin(t2)),
            leg_y * cr + BODY_TERM_M + LEG_TERM_M * cr * (math.cos(t4) - math.cos(t2)),
            leg_y * cr * math.tan(tr) - 0.5 * p["l6"] + LEG_TERM_M * sr * (math.cos(t4) - math.cos(t2)),
            (leg_x + p["l4"] * math.sin(t4) + p["l5"] * math.sin(t5)) * cr,
            (leg_y + p["l4"] * math.cos(t4) + p["l5"] * math.cos(t5)) * cr,
        ]
    )


def solve_printed(targets, guess, tolerance: float = 1e-12, max_iterations: int = 50) -> tuple:
    """(angles, residual): Newton on the five printed equations (the paper's Simulink solve).

    ``targets`` = (x_G, y_G, z_G, x_e, y_e); residual is the largest |lhs - target|, m. ValueError if Newton
    does not converge.
    """
    x = np.asarray(guess, dtype=float).copy()
    targets = np.asarray(targets, dtype=float)
    for _ in range(max_iterations):
        r = printed_constraints(x) - targets
        if np.max(np.abs(r)) < tolerance:
            return x, float(np.max(np.abs(r)))
        jac = np.empty((5, 5))
        for j in range(5):
            h = 1e-7
            dx = np.zeros(5)
            dx[j] = h
            jac[:, j] = (printed_constraints(x + dx) - printed_constraints(x - dx)) / (2.0 * h)
        x = x - np.linalg.solve(jac, r)
    r = printed_constraints(x) - targets
    if np.max(np.abs(r)) > 1e3 * tolerance:
        raise ValueError(f"the printed equations have no solution near the guess (residual {np.max(np.abs(r)):.3g} m)")
    return x, float(np.max(np.abs(r)))


def joint_positions(angles) -> dict:
    """The product's joint angles (rad) of the paper's (theta_1, theta_2, theta_4, theta_5, theta_r).

    With theta_3 = 0, theta_l = theta_r and the right leg in stance.

    The angles are absolute, from the vertical: the stance thigh (knee to hip) at theta_2, its shank (tip to
    knee) at theta_1, the swing thigh (hip to knee) at theta_4 and its shank at theta_5 (both near pi: they
    hang). A hip pitch p and knee k point the thigh along (-sin p, -cos p) and the shank along (-sin(p + k),
    -cos(p + k)) in the leg's plane (urdf/generate_duong.py), so p = theta_2, k = theta_1 - theta_2 for the
    stance leg and p = theta_4 - pi, k = theta_5 - theta_4 for the swing leg. The declination theta_r tilts
    both legs' planes about the forward axis, the hip toward the paper's +z (the product's -y) for theta_r > 0:
    a hip roll r puts the tip at (0, sin r, -cos r) times the leg's length from the hip, so r = theta_r on both
    legs (theta_l = theta_r keeps the hip bar level).
    """
    t1, t2, t4, t5, tr = (float(a) for a in angles)
    return {
        "r_hip_roll": tr,
        "r_hip_pitch": t2,
        "r_knee": t1 - t2,
        "l_hip_roll": tr,
        "l_hip_pitch": t4 - math.pi,
        "l_knee": t5 - t4,
    }
