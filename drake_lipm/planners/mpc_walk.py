"""The receding-horizon walk: what the LIPM MPC sees at each instant, and its closed loop on the ideal LIPM.

:class:`MpcWalk` holds the footstep sequence of a walk (the two initial stances, the steps, the
closing step), its timing (initial stand, single support T_s, double support T_dbl, then standing)
and the footholds the MPC has chosen so far. :meth:`MpcWalk.plan` turns a time and a CoM state into
one MPC problem: the support at each horizon sample (single support on the stance foot; double
support moving the support centre linearly from one foot to the next; the initial stand first holds
the ZMP between the feet and then moves it onto the first stance foot; the final stand brings it back
between the feet), the footholds on the ground (fixed) and those of the steps still to land (free,
or fixed when ``adapt`` is off), and the commanded velocity along the walk. It solves, stores the
chosen footholds and returns the solution.

:func:`simulate_ideal_lipm` closes the loop on the ideal 3D-LIPM (Kajita 2001 eq. 15, z = z_c):
each MPC sample it applies the planned ZMP of the first sample, integrates c_ddot = omega^2 (c - z) +
F/m (an optional push F) by RK4 at 1 ms, and re-plans from the integrated state.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.mpc import LipmMpc
from drake_lipm.lipm.mpc_problem import MpcFeet, SupportSample, step_state
from drake_lipm.lipm.mpc_rows import horizon_samples
from drake_lipm.lipm.zmp_lipm import lipm_from_zmp

NOMINAL_DT_S = 0.01
SUPPORT_DT_S = 0.001


@dataclasses.dataclass(frozen=True)
class WalkTiming:
    """Durations of the walk's phases, s."""

    single_support_s: float
    double_support_s: float
    initial_stand_s: float
    final_stand_s: float

    @property
    def period_s(self) -> float:
        """One step: single plus double support."""
        return self.single_support_s + self.double_support_s


class MpcWalk:
    """Footsteps, timing and the footholds chosen so far (see the module text)."""

    def __init__(self, mpc: LipmMpc, footsteps: list, timing: WalkTiming, adapt: bool = True, solver: str = "daqp"):
        self.mpc = mpc
        self.timing = timing
        self.adapt = adapt
        self.solver = solver
        self.nominal = list(footsteps)
        self.footholds = np.array([[f.x_m, f.y_m] for f in footsteps], dtype=float)
        self.n_feet = len(footsteps)
        self.solves = 0
        self.last_qp = None
        self._support_table = None
        self.timings_us = []
        """(tick, solve, t) of every :meth:`plan`: wall times in us (the tick is horizon + assembly + solve) and the
        walk's time t in s."""
        self.frozen = set()
        """Indices of footholds kept fixed even if not yet landed (a swing too far along to retarget)."""
        self.adapt_closing_step = True
        nominal_xy = self.footholds.copy()
        # nominal displacement of each foot from the one before it, in that foot's frame
        self._steps = np.zeros((self.n_feet, 2))
        for i in range(1, self.n_feet):
            prev = footsteps[i - 1]
            c, s = math.cos(prev.yaw_rad), math.sin(prev.yaw_rad)
            d = nominal_xy[i] - nominal_xy[i - 1]
            self._steps[i] = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
        self._nominal_xy = nominal_xy
        self._yaw = np.array([f.yaw_rad for f in footsteps], dtype=float)
        self._sign = np.array([1.0 if f.side == "left" else -1.0 for f in footsteps])
        # the commanded CoM velocity: that of the exact LIPM walk on the nominal footsteps (zmp_lipm), so
        # an undisturbed MPC has no reason to move a foothold; sampled every NOMINAL_DT_S
        grid = np.arange(0.0, self.duration_s + 2.0, NOMINAL_DT_S)
        a, b, s = self.supports(grid)
        centre = (1.0 - s)[:, None] * nominal_xy[a] + s[:, None] * nominal_xy[b]
        tc = math.sqrt(mpc.settings.com_height_m / GRAVITY_MPS2)
        _, self._nominal_com_vel, _, _ = lipm_from_zmp(centre, NOMINAL_DT_S, tc, centre[0])
        self.velocity_command = None
        """None (follow the nominal walk) or a function t -> commanded CoM velocity (2,) in the world."""
        self._warm_up()

    def _warm_up(self) -> None:
        """Assemble, relax and predict one problem now, and keep nothing.

        A new process loads the compiled MPC from numba's cache on its first call (about 0.5 s); that then happens
        here, not inside a timed loop.
        """
        feet, support, velocity, _ = self.horizon(0.0)
        state = np.zeros((3, 2))
        zmp_offset = np.zeros((self.mpc.settings.horizon, 2))
        qp = self.mpc.build(state, feet, support, velocity, zmp_offset, lifted=self.solver == "osqp")
        self.mpc.warm_up(qp, state)

    # ---------------------------------------------------------------- timeline
    @property
    def duration_s(self) -> float:
        """Initial stand, every step, final stand."""
        return self.timing.initial_stand_s + (self.n_feet - 2) * self.timing.period_s + self.timing.final_stand_s

    def liftoff_s(self, j: int) -> float:
        """Start of the single support on foot j (j >= 1): the foot before it lifts off."""
        return self.timing.initial_stand_s + (j - 1) * self.timing.period_s

    def support_at(self, t: float) -> SupportSample:
        """The support at time t, in foot indices of the whole walk (see :meth:`supports`)."""
        a, b, s = self.supports(np.array([t]))
        return SupportSample(int(a[0]), int(b[0]), float(s[0]))

    def supports(self, times: np.ndarray):
        """(a, b, s) arrays: the support at each time, foot a to foot b a fraction s of the way.

        Initial stand: both feet, the ZMP between them, moving onto foot 1 during the last double-support
        time; single support j: (j, j, 0); the double support after it: (j, j + 1, 0 -> 1), only
        halfway for the closing step; the final stand: halfway between the last two feet.
        """
        tm = self.timing
        last = self.n_feet - 1
        t0 = tm.initial_stand_s
        times = np.asarray(times, dtype=float) + 1e-9  # a sample on a phase boundary belongs to the next phase
        k = np.floor((times - t0) / tm.period_s).astype(int)
        j = 1 + k
        phase = times - t0 - k * tm.period_s
        frac = (phase - tm.single_support_s) / tm.double_support_s
        single = phase < tm.single_support_s
        a = j.copy()
        b = np.where(single, j, j + 1)
        s = np.where(single, 0.0, np.minimum(1.0, frac))
        closing = ~single & (j + 1 == last)
        s = np.where(closing, 0.5 * np.minimum(1.0, frac), s)
        end = j >= last
        a, b, s = np.where(end, last - 1, a), np.where(end, last, b), np.where(end, 0.5, s)
        stand = times < t0
        s_stand = 0.5 + 0.5 * np.clip((times - (t0 - tm.double_support_s)) / tm.double_support_s, 0.0, 1.0)
        a, b, s = np.where(stand, 0, a), np.where(stand, 1, b), np.where(stand, s_stand, s)
        return a, b, s

    def _schedule(self) -> tuple:
        """The (a, b, s) arrays of :meth:`supports` tabulated once on a SUPPORT_DT_S grid, past the last horizon."""
        if self._support_table is None:
            horizon_s = (self.mpc.settings.horizon + 2) * self.mpc.settings.sample_s
            self._support_table = self.supports(np.arange(0.0, self.duration_s + horizon_s + 1.0, SUPPORT_DT_S))
        return self._support_table

    def scheduled_supports(self, times: np.ndarray):
        """:meth:`supports` read from the schedule tabulated once on a 1 ms grid (times rounded to it)."""
        table = self._schedule()
        index = np.minimum(np.rint(np.asarray(times) / SUPPORT_DT_S).astype(int), len(table[0]) - 1)
        return tuple(column[index] for column in table)

    def landed(self, t: float) -> int:
        """Index of the last foot that is on the ground (or has landed) at time t."""
        if t < self.timing.initial_stand_s:
            return 1
        sup = self.support_at(t)
        return max(sup.a, sup.b)

    def commanded_velocity(self, t: float) -> np.ndarray:
        """The CoM velocity the MPC is asked for at time t, (2,) m/s in the world."""
        if self.velocity_command is not None:
            return np.asarray(self.velocity_command(t), dtype=float)
        index = min(int(round(t / NOMINAL_DT_S)), len(self._nominal_com_vel) - 1)
        return self._nominal_com_vel[max(index, 0)]

    # ---------------------------------------------------------------- one MPC problem
    def horizon(self, t: float):
        """(feet (:class:`MpcFeet`), support (a, b, s) arrays per sample, velocities, the walk's index of feet[0])."""
        n, dt = self.mpc.settings.horizon, self.mpc.settings.sample_s
        n_adapt = self.n_feet if self.adapt_closing_step else self.n_feet - 1
        first, free, a, b, s, nominal_velocity = horizon_samples(
            t, dt, n, *self._schedule(), SUPPORT_DT_S, self._nominal_com_vel, NOMINAL_DT_S, self.adapt, n_adapt
        )
        first, end = int(first), int(first) + len(free)
        if self.frozen:
            free &= ~np.isin(np.arange(first, end), list(self.frozen))
        held = self.footholds[first:end]
        feet = MpcFeet(
            held[:, 0].copy(),
            held[:, 1].copy(),
            self._yaw[first:end],
            free,
            self._sign[first:end],
            self._nominal_xy[first:end],
            self._steps[first:end],
        )
        support = (a, b, s)
        if self.velocity_command is None:
            velocity = nominal_velocity
        else:
            velocity = np.array([self.velocity_command(t + dt * k) for k in range(1, n + 1)], dtype=float)
        return feet, support, velocity, first

    def plan(self, t: float, state: np.ndarray, zmp_offset=None):
        """Solve the MPC at time t from the CoM ``state`` (3, 2); store and return (solution, feet, first).

        ``zmp_offset`` (N, 2): see :meth:`drake_lipm.lipm.mpc.LipmMpc.build`.
        """
        start = time.perf_counter()
        feet, support, velocity, first = self.horizon(t)
        qp = self.mpc.build(state, feet, support, velocity, zmp_offset, lifted=self.solver == "osqp")
        solve_start = time.perf_counter()
        u = self.mpc.solve(qp, self.solver)
        solve_end = time.perf_counter()
        solution = self.mpc.solution(qp, u, state)
        for k, i in enumerate(i for i, f in enumerate(feet.free.tolist()) if f):  # one or two free footholds
            self.footholds[first + i] = solution.footholds[k]
        self.solves += 1
        self.last_qp = qp
        self.timings_us.append(((time.perf_counter() - start) * 1e6, (solve_end - solve_start) * 1e6, t))
        return solution, feet, first


def _lipm_rk4(c, v, zmp_fn, t0: float, dt: float, steps: int, omega2: float, force_fn):
    h = dt / steps
    t = t0
    for _ in range(steps):

        def acc(tt, cc):
            return omega2 * (cc - zmp_fn(tt)) + force_fn(tt)

        k1v, k1c = acc(t, c), v
        k2v, k2c = acc(t + h / 2, c + h / 2 * k1c), v + h / 2 * k1v
        k3v, k3c = acc(t + h / 2, c + h / 2 * k2c), v + h / 2 * k2v
        k4v, k4c = acc(t + h, c + h * k3c), v + h * k3v
        c = c + h / 6 * (k1c + 2 * k2c + 2 * k3c + k4c)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        t += h
    return c, v


def simulate_ideal_lipm(walk: MpcWalk, com_start_xy, push=None, t_end_s: float | None = None, mass_kg=None):
    """Closed loop of ``walk`` on the ideal LIPM; returns dict of arrays t, com (n, 2), com_vel, zmp.

    ``push`` = (force_xy (2,) in N, start_s, duration_s) applies a constant horizontal force on the CoM of a
    robot of ``mass_kg`` (required with a push).
    """
    if push is not None and mass_kg is None:
        raise ValueError("simulate_ideal_lipm: a push needs the robot's mass_kg")
    mpc = walk.mpc
    dt = mpc.settings.sample_s
    omega2 = GRAVITY_MPS2 / mpc.settings.com_height_m
    c = np.array(com_start_xy, dtype=float)
    v = np.zeros(2)
    a = np.zeros(2)
    t = 0.0
    t_end = walk.duration_s if t_end_s is None else t_end_s
    out = {"t": [0.0], "com": [c.copy()], "com_vel": [v.copy()], "zmp": [], "footholds": []}
    force = np.zeros(2) if push is None else np.asarray(push[0], dtype=float)

    def force_fn(tt):
        if push is None or not (push[1] <= tt < push[1] + push[2]):
            return np.zeros(2)
        return force / mass_kg

    while t < t_end - 1e-9:
        state = np.array([c, v, a])
        solution, _, _ = walk.plan(t, state)
        jerk = solution.jerk[0]

        # the planned ZMP over the first sample (cubic in time), applied to the true pendulum
        def zmp_fn(tt, t0=t, s0=state, j=jerk):
            p = step_state(s0, j, tt - t0)
            return p[0] - p[2] / omega2

        c, v = _lipm_rk4(c, v, zmp_fn, t, dt, 20, omega2, force_fn)
        z_end = zmp_fn(t + dt)
        a = omega2 * (c - z_end)
        t += dt
        out["t"].append(t)
        out["com"].append(c.copy())
        out["com_vel"].append(v.copy())
        out["zmp"].append(z_end)
    return {k: np.array(v_) for k, v_ in out.items()}
