"""Razavi, Bloch, Chevallereau and Grizzle §II: the (x0, y0)-invariant gait of the 3D LIP and its self-synchronization.

The hybrid 3D LIP with massless legs and unit mass (the paper's Fig. 1), in the frame of the support point:

* continuous phase: x_dd = omega^2 x, y_dd = omega^2 y, omega = sqrt(g / z0) (eq. 1's flow);
* switching surface (eq. 2): x^2 + y^2 = r0^2 = x0^2 + y0^2, crossed outward;
* reset (eq. 1): x_dot+ = x_dot-, y_dot+ = -y_dot-, (x+, y+) = (x_FH-, -y_FH-) with the swing foot placed so
  that (x_FH, y_FH) = (-x0, -y0) (Definition 1): every step starts at (-x0, y0).

A step from (-x0, y0, x_dot, y_dot) is x(t) = a_x e^{wt} + b_x e^{-wt} (and so for y), so r(t)^2 = A e^{2wt} +
C + B e^{-2wt}; r = r0 at t = 0 and once more at e^{2wT} = B / A (the product of the roots of the quadratic in
e^{2wt}), the step's duration in closed form.

The section coordinates (Definition 10, as the proof of Proposition 11 uses them): alpha = atan(x / y) of the
position at impact, gamma = x_dot y_dot and v = |(x_dot, y_dot)| of the velocities just after it (eq. 1 flips
y_dot). Then the fixed point is (atan(x0 / y0), -omega^2 x0 y0, sqrt(2 K0)) (Proposition 11), with K0 the kinetic
energy (conserved from step to step, Proposition 4), and the map's eigenvalues are {0, -lambda, 1}, restricted to
the constant-energy section S_K0 {0, -lambda} (Corollary 12), lambda from eq. 9.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2


@dataclasses.dataclass(frozen=True)
class InvariantGait:
    """The (x0, y0)-invariant gait of a 3D LIP at height z0 (Definition 1); lengths in m."""

    x0_m: float
    y0_m: float
    z0_m: float

    def __post_init__(self):
        if not (self.x0_m > 0.0 and self.y0_m > 0.0 and self.z0_m > 0.0):
            raise ValueError("an (x0, y0)-invariant gait needs x0 > 0, y0 > 0 and z0 > 0")

    @property
    def omega(self) -> float:
        """Omega = sqrt(g / z0), 1/s."""
        return math.sqrt(GRAVITY_MPS2 / self.z0_m)

    @property
    def r0_m(self) -> float:
        """The switching surface's radius (eq. 2)."""
        return math.hypot(self.x0_m, self.y0_m)

    def start(self, xdot_mps: float, ydot_mps: float) -> np.ndarray:
        """The state (x, y, x_dot, y_dot) at the beginning of a step: at (-x0, y0)."""
        return np.array([-self.x0_m, self.y0_m, xdot_mps, ydot_mps])


def lambda_eq9(gait: InvariantGait, k0: float) -> float:
    """Lambda of eq. 9: lim L1 / L0 = -lambda, for kinetic energy K0 (m = 1, J/kg); needs K0 > omega^2 x0 y0."""
    w2, x0, y0 = gait.omega**2, gait.x0_m, gait.y0_m
    root = k0 * k0 - w2 * w2 * x0 * x0 * y0 * y0
    if root <= 0.0:
        raise ValueError("eq. 9 needs K0 > omega^2 x0 y0")
    d = w2 * (y0 * y0 - x0 * x0)
    return 1.0 - 2.0 * d / (d + 2.0 * math.sqrt(root))


def synchronized_velocities(gait: InvariantGait, k0: float) -> tuple:
    """(x_dot0, y_dot0) of the 1-periodic, synchronized step of kinetic energy K0 (L = 0, Proposition 8).

    x_dot0^2 + y_dot0^2 = 2 K0 and x_dot0 y_dot0 = -omega^2 x0 y0, x_dot0 > 0 > y_dot0; x_dot0 the larger (eq. 14).
    """
    return velocities_from_section(-(gait.omega**2) * gait.x0_m * gait.y0_m, math.sqrt(2.0 * k0))


def velocities_from_section(gamma: float, v: float) -> tuple:
    """(x_dot, y_dot) with x_dot y_dot = gamma < 0, |(x_dot, y_dot)| = v, x_dot > 0 the larger in magnitude."""
    disc = v**4 - 4.0 * gamma * gamma
    if disc < 0.0 or gamma >= 0.0:
        raise ValueError("no velocities with that gamma and v (needs v^2 >= 2 |gamma| and gamma < 0)")
    xdot = math.sqrt(0.5 * (v * v + math.sqrt(disc)))
    return xdot, gamma / xdot


def synchronization_measure(gait: InvariantGait, state) -> float:
    """L = x_dot y_dot - omega^2 x y, conserved in a step; at a step's start x_dot0 y_dot0 + omega^2 x0 y0 (Def. 7)."""
    x, y, xd, yd = (float(s) for s in state)
    return xd * yd - gait.omega**2 * x * y


def half_periods_s(gait: InvariantGait, state) -> tuple:
    """(t_x, t_y): the times from a step's start to x = 0 (eq. 8) and to y_dot = 0 (eq. 7); equal when synchronized.

    None for a time the step never reaches.
    """
    w = gait.omega
    x, y, xd, yd = (float(s) for s in state)
    ratio_x, ratio_y = -x * w / xd if xd != 0.0 else math.inf, -yd / (y * w)
    t_x = math.atanh(ratio_x) / w if 0.0 < ratio_x < 1.0 else None
    t_y = math.atanh(ratio_y) / w if 0.0 < ratio_y < 1.0 else None
    return t_x, t_y


def step(gait: InvariantGait, state) -> tuple:
    """(state just before impact, duration in s) of the continuous phase from ``state`` to the switching surface.

    Closed form (see the module text). ValueError if the mass never comes back out to r0 (it falls back over
    the support point or its y never turns).
    """
    w = gait.omega
    x, y, xd, yd = (float(s) for s in state)
    a = np.array([x + xd / w, y + yd / w]) / 2.0  # coefficients of e^{wt}
    b = np.array([x - xd / w, y - yd / w]) / 2.0  # of e^{-wt}
    big_a, big_b = float(a @ a), float(b @ b)
    if big_a <= 0.0 or big_b <= big_a:
        raise ValueError("the mass does not reach the switching surface again")
    duration = math.log(big_b / big_a) / (2.0 * w)
    pre = flow(gait, state, duration)
    if pre[0] <= 0.0:
        raise ValueError("the mass falls back: it reaches the switching surface again behind the support point")
    return pre, duration


def flow(gait: InvariantGait, state, t_s: float) -> np.ndarray:
    """The continuous phase's state ``t_s`` after ``state``."""
    w = gait.omega
    x, y, xd, yd = (float(s) for s in state)
    c, s = math.cosh(w * t_s), math.sinh(w * t_s)
    return np.array([x * c + xd / w * s, y * c + yd / w * s, x * w * s + xd * c, y * w * s + yd * c])


def reset(gait: InvariantGait, pre) -> np.ndarray:
    """Eq. 1 at an invariant step's impact: the new support frame, the mass at (-x0, y0), y_dot flipped."""
    return np.array([-gait.x0_m, gait.y0_m, float(pre[2]), -float(pre[3])])


def section_coordinates(pre) -> np.ndarray:
    """(alpha, gamma, v) of a state at impact: alpha of its position, gamma and v of the velocities after eq. 1."""
    x, y, xd, yd = (float(s) for s in pre)
    return np.array([math.atan2(x, y), -xd * yd, math.hypot(xd, yd)])


def poincare_map(gait: InvariantGait, coordinates) -> np.ndarray:
    """P: the section coordinates (alpha, gamma, v) at one impact to those at the next (alpha does not enter)."""
    _, gamma, v = (float(c) for c in coordinates)
    pre, _ = step(gait, gait.start(*velocities_from_section(gamma, v)))
    return section_coordinates(pre)


def fixed_point(gait: InvariantGait, k0: float) -> np.ndarray:
    """(alpha*, gamma*, v*) = (atan(x0 / y0), -omega^2 x0 y0, sqrt(2 K0)) (Proposition 11)."""
    return np.array([math.atan2(gait.x0_m, gait.y0_m), -(gait.omega**2) * gait.x0_m * gait.y0_m, math.sqrt(2.0 * k0)])


def map_eigenvalues(gait: InvariantGait, k0: float) -> tuple:
    """Closed-form eigenvalues: of P in (alpha, gamma, v) {0, -lambda, 1}; of P restricted to S_K0 {-lambda, 0}."""
    lam = lambda_eq9(gait, k0)
    return (0.0, -lam, 1.0), (-lam, 0.0)


def synchronized_sagittal_energy(x0_m: float, omega: float, period_s: float) -> float:
    """E_x = x_dot^2 / 2 - omega^2 x^2 / 2 (J/kg, conserved in a step) of the invariant step that lasts ``period_s``.

    The synchronized step is symmetric about mid-step (x = 0 there, Proposition 8): x(t) = (x_dot_mid / omega)
    sinh(omega (t - T/2)) reaches x0 at t = T, so E_x = x_dot_mid^2 / 2 = omega^2 x0^2 / (2 sinh^2(omega T / 2)).
    """
    if not (x0_m > 0.0 and omega > 0.0 and period_s > 0.0):
        raise ValueError("the synchronized step's energy needs x0 > 0, omega > 0 and a duration > 0")
    return 0.5 * (omega * x0_m / math.sinh(0.5 * omega * period_s)) ** 2


def energy_per_offset(x0_m: float, omega: float) -> float:
    """dE_x / dd (J/kg per m) of one step whose mass runs d ahead of H.

    A step from x = -x0 + d to x0 + d (the mass d ahead of the point the legs place around, as a torso's lean
    puts it) gains omega^2 ((x0 + d)^2 - (x0 - d)^2) / 2 = 2 omega^2 x0 d of E_x.
    """
    return 2.0 * omega * omega * x0_m


def energy_feedback_offset(e_x: float, e_target: float, x0_m: float, omega: float, gain: float) -> float:
    """The mass's offset d (m) for the next step that removes ``gain`` of the sagittal energy error.

    With every step from -x0 + d to x0 + d, E_x(n+1) = E_x(n) + 2 omega^2 x0 d(n) (:func:`energy_per_offset`), so
    d(n) = -gain (E_x(n) - E*) / (2 omega^2 x0) makes E_x(n+1) - E* = (1 - gain) (E_x(n) - E*): the neutral
    eigenvalue 1 of the energy (Corollary 12: P's eigenvalues are {0, -lambda, 1}) becomes 1 - gain, and on the
    target's orbit d = 0 (the invariant gait itself).
    """
    return -gain * (e_x - e_target) / energy_per_offset(x0_m, omega)


@dataclasses.dataclass
class WalkHistory:
    """Step-by-step record of a walk of the hybrid 3D LIP under the invariant gait."""

    starts: list = dataclasses.field(default_factory=list)
    """State at each step's beginning."""
    durations_s: list = dataclasses.field(default_factory=list)
    half_periods_s: list = dataclasses.field(default_factory=list)
    """(t_x, t_y) of each step (eqs. 7-8)."""
    sync_measures: list = dataclasses.field(default_factory=list)
    """L of each step (Definition 7)."""
    kinetic_energies: list = dataclasses.field(default_factory=list)
    """K = (x_dot^2 + y_dot^2) / 2 at each step's beginning, J/kg."""
    sections: list = dataclasses.field(default_factory=list)
    """(alpha, gamma, v) at each impact."""
    failure: str = ""
    """Why the walk stopped before its last step ("" when it took them all): a step that never ends."""


def walk(gait: InvariantGait, start, steps: int) -> WalkHistory:
    """Up to ``steps`` invariant steps of the hybrid 3D LIP from the step-start state ``start``.

    A step that does not end on the switching surface ahead of the support point ends the walk
    (:attr:`WalkHistory.failure`).
    """
    history, state = WalkHistory(), np.asarray(start, dtype=float)
    for _ in range(steps):
        history.starts.append(state)
        history.half_periods_s.append(half_periods_s(gait, state))
        history.sync_measures.append(synchronization_measure(gait, state))
        history.kinetic_energies.append(0.5 * (state[2] ** 2 + state[3] ** 2))
        try:
            pre, duration = step(gait, state)
        except ValueError as err:  # the mass falls back or never returns: the walk ends here
            history.failure = f"step {len(history.starts) - 1}: {err}"
            for column in (history.starts, history.half_periods_s, history.sync_measures, history.kinetic_energies):
                column.pop()
            break
        history.durations_s.append(duration)
        history.sections.append(section_coordinates(pre))
        state = reset(gait, pre)
    return history


def to_frame_y(vector_xy, yaw_rad: float, stance: str) -> tuple:
    """A world horizontal vector in the frame Y of §III-A (rotated by the torso's yaw, mirrored for a left stance).

    Mirrored (y -> -y) for a left stance foot (Remark 22), so that the robot's midline is at +y for either one.
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    sign = 1.0 if stance == "right" else -1.0
    return c * vector_xy[0] + s * vector_xy[1], sign * (-s * vector_xy[0] + c * vector_xy[1])


def from_frame_y(vector_xy, yaw_rad: float, stance: str) -> tuple:
    """The world horizontal vector of a vector given in Y (the inverse of :func:`to_frame_y`)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    x, y = vector_xy[0], (1.0 if stance == "right" else -1.0) * vector_xy[1]
    return c * x - s * y, s * x + c * y


def restricted_coordinates(hip_from_stance_xy, hip_velocity_xy, yaw_rad: float, yaw_rate_radps: float, stance: str):
    """(alpha, gamma, theta_y_dot, v) of Proposition 14 from the hip's world offset from the stance foot and velocity.

    alpha = atan(x / y) and gamma = v_x v_y, v = |(v_x, v_y)| in Y; theta_y_dot mirrored with Y.
    """
    px, py = to_frame_y(hip_from_stance_xy, yaw_rad, stance)
    vx, vy = to_frame_y(hip_velocity_xy, yaw_rad, stance)
    sign = 1.0 if stance == "right" else -1.0
    return math.atan2(px, py), vx * vy, sign * yaw_rate_radps, math.hypot(vx, vy)
