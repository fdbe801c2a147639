"""The LIPM MPC's problem: its settings (scaled to a robot), footholds and support samples, the QP and its solution.

Pure numpy; :mod:`drake_lipm.lipm.mpc` assembles and solves the QP.
"""

from __future__ import annotations

import dataclasses

import numpy as np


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


STEP_BOX_PER_COM_HEIGHT = 0.25
"""A free foothold's forward freedom around its nominal place, per metre of nominal CoM height (the legs' scale):
0.135 m on Kajita's humanoid, 0.2 m on Meltran V. Measured: at 0.1845 (0.1 m on the humanoid) Meltran V's pushed
walk ran out of step and fell; at 0.25 and 0.3 every robot's pushed walk ends ok (docs/limits.md)."""
LATERAL_MIN_PER_STEP_WIDTH = 2.0 / 3.0
"""The least lateral distance of a foothold from the foot before it, per nominal step width (no crossing)."""
LATERAL_REACH_PER_COM_HEIGHT = 0.13 / 0.542
"""How much wider than the nominal step width a foothold may go, per metre of nominal CoM height."""
ZMP_MARGIN_PER_SOLE_WIDTH = 0.1
"""The ZMP's margin inside the soles, per sole width."""


def robot_mpc_settings(
    com_height_m: float, sole_length_m: float, sole_width_m: float, nominal_com_height_m: float, step_width_m: float
) -> MpcSettings:
    """:class:`MpcSettings` whose footstep box and ZMP margin scale with the robot.

    The box scales with the nominal CoM height (a stand-in for the legs' reach) and the nominal step width,
    the margin with the sole; the weights are per unit of what they weigh and stay. On Kajita's humanoid (CoM
    0.542 m, step width 0.12 m, 0.1 m sole) the lateral bounds and the margin are MpcSettings' defaults.
    """
    return MpcSettings(
        com_height_m=com_height_m,
        sole_length_m=sole_length_m,
        sole_width_m=sole_width_m,
        zmp_margin_m=ZMP_MARGIN_PER_SOLE_WIDTH * sole_width_m,
        step_box_m=STEP_BOX_PER_COM_HEIGHT * nominal_com_height_m,
        lateral_min_m=LATERAL_MIN_PER_STEP_WIDTH * step_width_m,
        lateral_max_m=step_width_m + LATERAL_REACH_PER_COM_HEIGHT * nominal_com_height_m,
    )


@dataclasses.dataclass
class MpcFeet:
    """The footholds a horizon uses, one entry per foot: fixed (a foot on the ground) or free (a decision variable).

    ``sign`` is +1 for a left foot and -1 for a right one; ``nominal_xy`` (m, 2) is each foothold's nominal
    absolute place, ``step_xy`` (m, 2) its nominal displacement from the foot before it, in that foot's frame (x
    forward, y to the left).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    free: np.ndarray
    sign: np.ndarray
    nominal_xy: np.ndarray
    step_xy: np.ndarray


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
    n_states: int = 0
    """Leading variables that are states (the lifted, sparse form; 0 when condensed)."""
    foot_slots: int | None = None
    """Foothold variables per axis (>= n_free in the lifted form, whose unused slots are pinned at 0)."""

    input_scale: float = 1.0
    """The lifted form's inputs are jerk x sample time (acceleration steps, better scaled for OSQP)."""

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


def step_state(state: np.ndarray, jerk, dt: float) -> np.ndarray:
    """Exact integration of (c, c_dot, c_ddot) per axis (columns) under constant jerk for ``dt``."""
    c, v, a = state
    j = np.asarray(jerk, dtype=float)
    return np.array(
        [c + v * dt + a * dt**2 / 2 + j * dt**3 / 6, v + a * dt + j * dt**2 / 2, a + j * dt],
    )
