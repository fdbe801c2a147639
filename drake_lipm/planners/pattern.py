"""The walking pattern: ZMP, CoM, feet and base references on a time grid, from a footstep plan (pure numpy).

Timeline (Kajita 2001 section 4.2): ``initial_stand_s`` of double support, then for each step a
single support of T_s on footstep k (k = 1..steps) during which footstep k-1's foot swings to
footstep k+1, followed by a double support of T_dbl; after the last touchdown the ZMP moves to the
final standing point and the robot stands for ``final_stand_s``.

ZMP reference (the *multibody* ZMP the controller should see): the stance-sole centre in single
support, a straight line between the two sole centres in double support, the initial CoM while
standing. Kajita's double support crosses at constant CoM velocity instead, which makes the ZMP
jump between the CoM and the sole centre at every exchange; we keep the ZMP (and the contact
forces) continuous and keep his footholds (eqs. 42-43, from :mod:`drake_lipm.lipm.footsteps`).

CoM reference: the exact bounded LIPM solution for that ZMP (:func:`drake_lipm.lipm.zmp_lipm.lipm_from_zmp`);
in single support it is eq. 41, the zero-input pendulum about the sole. The LIPM's ZMP is shifted
by the legs' predicted angular-momentum rate (:mod:`drake_lipm.robot.momentum`) so that the multibody ZMP,
not the point-mass one, lands on the reference: the CoM plan absorbs the swing leg's moment
ahead of time (the role of Kajita 2003's second preview stage). Both the reference ZMP and the
shifted one are kept so tests can check each.

Launch: a bounded LIPM solution started at rest needs xi_0 = c_0; the ZMP is given a small
anticipatory hat-shaped offset during the initial stand, solved exactly for that.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_lipm.errors import FootstepPlanError
from drake_lipm.lipm.footsteps import Footstep, GaitParameters
from drake_lipm.lipm.planar import rotation
from drake_lipm.lipm.zmp_lipm import dcm_start_offset, lipm_from_zmp
from drake_lipm.planners.feet import feet_trajectories
from drake_lipm.planners.heading import base_heading, ground_force_yaw_moment, plan_counter_yaw
from drake_lipm.planners.legs_momentum import mapped_momentum
from drake_lipm.planners.trunk_pitch import trunk_pitch
from drake_lipm.robot.momentum import legs_momentum, zmp_shift_m

SIDES = ("left", "right")
MAX_PASSES = 10
MOMENTUM_TOLERANCE_KGM2PS = 0.02
"""The CoM plan and the legs' momentum depend on each other (the momentum's ZMP shift moves the CoM, whose
velocity drags the legs): _build iterates until the momentum changes by less than this between passes.
Each pass shrinks the change to about 0.37 of the last (at most MAX_PASSES passes)."""
REPLAN_POSTURE_PERIODS = 1.25
"""A replan solves the postures again over this many step periods ahead; beyond, the map is kept (the
footholds move by centimetres, and the next replans solve those postures again before they come)."""
REPLAN_HORIZON_TC = 20.0
"""A replan (and a foothold move) recomputes the references over at least this many LIPM time constants T_c
ahead, and at least REPLAN_HORIZON_DECAYS of the base's counter-yaw and pitch return time constants; past that
the earlier plan's references are kept. The window's last sample starts the CoM's backward recursion from the
earlier plan's divergent component there (exact: the ZMP beyond is the earlier plan's), and the new CoM meets the
kept one within exp(-20) of the change (the forward recursion contracts by exp(-t / T_c)); a replan moves only the
current and the next footholds, so the footsteps past the window are the plan's own. Without the window each
replan cost time in proportion to the rest of the walk, and a long walk's planning grew with the square of its
length (docs/performance.md)."""
REPLAN_HORIZON_DECAYS = 10.0
"""See REPLAN_HORIZON_TC: the counter-yaw and pitch returns meet the kept plan within exp(-10) of their change."""
PHASE_DS, PHASE_SS_LEFT, PHASE_SS_RIGHT = 0, 1, 2


@dataclasses.dataclass(frozen=True)
class PatternSettings:
    """Timing and geometry of a pattern that the gait does not fix."""

    dt_s: float = 0.001
    swing_height_m: float = 0.04
    initial_stand_s: float = 0.5
    final_stand_s: float = 1.0
    ground_z_m: float = 0.0
    """Sole-frame height of a standing foot."""
    transfer_s: float = 0.1
    """Least time for the ZMP to move onto the first stance foot and back to the middle at the end."""
    compensate_momentum: bool = True
    swing_horizontal_fraction: float = 0.9
    counter_yaw_decay_s: float = 0.6
    """Time constant of the base counter-rotation's return to the heading while walking (_set_momentum)."""
    trunk_pitch_share: float = 0.0
    """Share of the legs' pitch-momentum rate a planned pelvis pitch takes up (planners.trunk_pitch)."""
    trunk_pitch_decay_s: float = 0.3
    """Time constant of the pelvis pitch's return to upright."""


class WalkingPattern:
    """References on the grid t_k = k dt_s.

    Arrays (n samples): ``t``, ``zmp_ref`` (n, 2) multibody ZMP, ``zmp_lipm`` (n, 2) the ZMP of the
    point-mass plan, ``com``/``com_vel``/``com_acc`` (n, 2), ``feet[side]`` dict of ``pos``/``vel``/``acc``
    (n, 3), ``yaw``/``yaw_rate``/``yaw_acc`` (n,), ``stance`` (n,) bool, ``base_yaw``/``base_yaw_rate``/
    ``base_yaw_acc`` (n,), ``momentum``/``momentum_rate`` (n, 3) the legs' planned angular momentum
    about the CoM, ``phase`` (n,) int.
    """

    def __init__(
        self,
        gait: GaitParameters,
        footsteps: list,
        com_start_xy,
        settings: PatternSettings,
        mass_kg: float,
        momentum_gains: dict | None = None,
        yaw_inertia_kgm2: float | None = None,
        pitch_inertia_kgm2: float | None = None,
        momentum_map=None,
    ):
        if settings.initial_stand_s < settings.transfer_s and len(footsteps) > 2:
            raise FootstepPlanError(
                f"planner.initial_stand_s must be at least {settings.transfer_s} s to shift the weight before the "
                "first step"
            )
        self.gait = gait
        self.settings = settings
        self.mass_kg = mass_kg
        self.gains = momentum_gains if settings.compensate_momentum else None
        self.momentum_map = momentum_map if settings.compensate_momentum else None
        """A :class:`drake_lipm.robot.centroidal.MomentumMap`: the legs' momentum from the solved postures along the
        plan instead of the nominal-posture gains (which then only give the CoM's drag in drake_lipm.robot.reach)."""
        self.compensates = self.gains is not None
        if self.momentum_map is not None and self.gains is None:
            raise ValueError("a momentum map needs the nominal momentum gains too (the yaw row)")
        self._matrix_grid = None  # (grid sample indices, (m, 2, 11) momentum matrix entries) of the momentum map
        self._matrix_cache = None  # (k_from, the entries interpolated to the samples from k_from on)
        self._feet_velocity_cache = None  # (k_from, the soles' task velocities)
        self.yaw_inertia_kgm2 = yaw_inertia_kgm2
        self.pitch_inertia_kgm2 = pitch_inertia_kgm2
        self.counter_yaw = None
        self.base_pitch = None
        """(n, 3) planned pelvis pitch about the heading's lateral axis: angle, rate, acceleration."""
        self.footsteps = list(footsteps)
        self.n_steps = len(self.footsteps) - 2
        """Single supports in the pattern: one per footstep after the two initial stances."""
        self.com_start_xy = np.asarray(com_start_xy, dtype=float)
        period = gait.single_support_s + gait.double_support_s
        self.period_s = period
        if self.n_steps > 0:
            t_last = settings.initial_stand_s + (self.n_steps - 1) * period + gait.single_support_s
            self.duration_s = t_last + self._transfer_s() + settings.final_stand_s
        else:
            self.duration_s = settings.initial_stand_s + settings.final_stand_s
        n = int(round(self.duration_s / settings.dt_s)) + 1
        self.t = np.arange(n) * settings.dt_s
        self.end = n
        """Samples the current build writes end here (exclusive): all of them, or a replan's window
        (:data:`REPLAN_HORIZON_TC`); the functions a build calls work on samples k to ``end``."""
        self.com = None
        """(n, 2) the planned CoM (None until the first build)."""
        self.xi = None
        """(n, 2) the plan's divergent component of motion (the continuation a replan's window starts from)."""
        self._build(0, self.com_start_xy)

    # ----------------------------------------------------------------- timeline
    def _transfer_s(self) -> float:
        return max(self.gait.double_support_s, self.settings.transfer_s)

    def support_start_s(self, k: int) -> float:
        """Start of single support k (1-based): the lift-off of footstep k-1."""
        return self.settings.initial_stand_s + (k - 1) * self.period_s

    def index(self, t_s: float) -> int:
        """Grid index of a time (clipped to the pattern)."""
        return min(len(self.t) - 1, max(0, int(round(t_s / self.settings.dt_s))))

    def _changed_from(self, before: list) -> int:
        """First sample whose feet differ between the footsteps ``before`` and the current ones (n if none).

        A moved footstep j changes its foot from the lift-off of its swing on (the past stand of a moved stance
        too: a replan puts the feet where they were measured), and the base heading's spline passes through
        the feet's yaw in every double support, past ones included.
        """
        changed = [i for i, (a, b) in enumerate(zip(before, self.footsteps)) if a != b]
        if not changed:
            return len(self.t)
        j = changed[0]
        return 0 if j < 2 else self.index(self.support_start_s(j - 1))

    def horizon_end(self, k: int) -> int:
        """End (exclusive) of a replan's window from sample k (:data:`REPLAN_HORIZON_TC`), at most the pattern's."""
        s = self.settings
        decay_s = max(s.counter_yaw_decay_s, s.trunk_pitch_decay_s)
        ahead_s = max(REPLAN_HORIZON_TC * self.gait.tc_s, REPLAN_HORIZON_DECAYS * decay_s)
        return min(len(self.t), k + int(np.ceil(ahead_s / s.dt_s)))

    def final_stand_xy(self) -> np.ndarray:
        """Where the ZMP rests at the end: the final feet midpoint plus the initial CoM offset, turned with the walk."""
        fs = self.footsteps
        first_mid = 0.5 * (np.array([fs[0].x_m, fs[0].y_m]) + np.array([fs[1].x_m, fs[1].y_m]))
        last = fs[-2:]
        last_mid = 0.5 * (np.array([last[0].x_m, last[0].y_m]) + np.array([last[1].x_m, last[1].y_m]))
        turn = last[-1].yaw_rad - fs[1].yaw_rad
        offset = self.com_start_xy - first_mid
        return last_mid + rotation(turn) @ offset

    def _zmp_knots(self):
        g, s = self.gait, self.settings
        c0 = self.com_start_xy
        if self.n_steps == 0:
            return [0.0, self.duration_s], [c0, c0]
        fs = self.footsteps
        xy = [np.array([f.x_m, f.y_m]) for f in fs]
        transfer = self._transfer_s()
        times = [0.0, s.initial_stand_s - transfer]
        points = [c0, c0]
        for k in range(1, self.n_steps + 1):
            t0 = self.support_start_s(k)
            times += [t0, t0 + g.single_support_s]
            points += [xy[k], xy[k]]
        t_last = times[-1]
        times += [t_last + transfer, self.duration_s]
        end = self.final_stand_xy()
        points += [end, end]
        return times, points

    # ----------------------------------------------------------------- building
    def _momentum(self, com: np.ndarray, com_vel: np.ndarray, k_from: int, postures_until: int | None = None):
        """Planned angular momentum of the legs about the CoM and its rate from sample ``k_from`` on, (n, 3) each.

        With a momentum map the postures are solved again on the grid samples from ``k_from`` to
        ``postures_until`` (all when None; none when ``k_from`` is past it) and kept elsewhere.
        """
        n = len(com_vel)
        if not self.compensates:
            return np.zeros((n, 3)), np.zeros((n, 3))
        vel3 = np.zeros((n, 3))
        vel3[:, :2] = com_vel
        feet = {side: self.feet[side]["vel"][k_from : self.end] for side in SIDES}
        h = legs_momentum(self.gains, self.base_yaw[k_from : self.end], vel3, feet)
        if self.momentum_map is not None:  # roll and pitch from the solved postures; yaw as the nominal model
            h[:, :2] = mapped_momentum(self, com, vel3, k_from, postures_until)
        return h, np.gradient(h, self.settings.dt_s, axis=0)

    def _posture_window(self, k: int) -> int:
        """Last sample whose posture a replan from sample k solves again (REPLAN_POSTURE_PERIODS ahead)."""
        return k + int(round(REPLAN_POSTURE_PERIODS * self.period_s / self.settings.dt_s))

    def _launch_offset(self, zmp: np.ndarray) -> np.ndarray:
        """A hat-shaped ZMP offset over the initial stand that makes xi_0 = c_0 (the plan starts at rest)."""
        s = self.settings
        tc = self.gait.tc_s
        hold = s.initial_stand_s - (self._transfer_s() if self.n_steps > 0 else 0.0)
        if hold <= 2.0 * s.dt_s:
            return np.zeros_like(zmp)
        hat = np.clip(1.0 - np.abs(self.t - 0.5 * hold) / (0.5 * hold), 0.0, None)
        unit = dcm_start_offset(hat[:, None], s.dt_s, tc)[0]
        miss = dcm_start_offset(zmp, s.dt_s, tc) + zmp[0] - self.com_start_xy
        return -np.outer(hat, miss / unit)

    def _build(self, k_from: int, com_from: np.ndarray, feet_from: int | None = None) -> None:
        replanned = self.com is not None
        end = self.end = self.horizon_end(k_from) if replanned else len(self.t)
        window = slice(k_from, end)
        times, points = self._zmp_knots()
        points = np.array(points)
        ref = np.stack([np.interp(self.t[window], times, points[:, i]) for i in range(2)], axis=1)
        self._matrix_cache = self._feet_velocity_cache = None
        if replanned:  # the window only (the feet also where the moved footsteps changed them): the rest stands
            k_feet = k_from if feet_from is None else min(k_from, feet_from)
            self.feet = feet_trajectories(self, k_feet, end, self.feet)
            for mine, yours, new in zip(self.heading, (self.base_yaw, self.base_yaw_rate, self.base_yaw_acc),
                                        base_heading(self, k_from, end)):  # fmt: skip
                mine[window] = yours[window] = new
        else:
            self.feet = feet_trajectories(self)
            self.heading = base_heading(self)
            self.base_yaw, self.base_yaw_rate, self.base_yaw_acc = (a.copy() for a in self.heading)
        phase = np.full(len(self.t), PHASE_DS)
        phase[~self.feet["right"]["stance"]] = PHASE_SS_LEFT
        phase[~self.feet["left"]["stance"]] = PHASE_SS_RIGHT
        self.phase = phase
        tc, dt = self.gait.tc_s, self.settings.dt_s
        lipm_zmp = ref.copy()
        offset = np.zeros_like(ref)
        h = hdot = np.zeros((len(ref), 3))
        postures = self._posture_window(k_from) if replanned else None
        # the window's last sample keeps the earlier plan's continuation (xi - p there), or comes to rest
        final = self.xi[end - 1] - self.zmp_lipm[end - 1] if end < len(self.t) else None
        if replanned and self.compensates:  # start from the previous plan's momentum: one or two passes then
            h = self.momentum[window]
            lipm_zmp = ref - zmp_shift_m(self.momentum_rate[window], self.mass_kg)
        for it in range(MAX_PASSES if self.compensates else 1):
            if k_from == 0:
                offset = self._launch_offset(lipm_zmp)
            c, cd, cdd, _ = lipm_from_zmp(lipm_zmp + offset, dt, tc, com_from, final)
            # postures solved on the first three passes of a plan, each with the counter-yaw planned after
            # the pass before (the first pass's CoM has no ZMP shift yet, so its counter-yaw lacks the ground
            # force's moment); on the first pass of a replan (its counter-yaw is already planned); kept on the others
            posture_passes = 1 if replanned else 3
            until = postures if it < posture_passes else -1
            h_prev = h
            h, hdot = trunk_pitch(self, k_from, *self._momentum(c, cd, k_from, until))
            if self.compensates:
                if self.momentum_map is not None and not replanned and it < posture_passes - 1:
                    moment = ground_force_yaw_moment(ref, c, cdd, self.mass_kg)
                    plan_counter_yaw(self, k_from, hdot, moment)  # for the second pass's postures
                lipm_zmp = ref - zmp_shift_m(hdot, self.mass_kg)
                if it >= posture_passes and np.max(np.abs(h[:, :2] - h_prev[:, :2])) < MOMENTUM_TOLERANCE_KGM2PS:
                    break
        if k_from == 0:
            offset = self._launch_offset(lipm_zmp)
        c, cd, cdd, xi = lipm_from_zmp(lipm_zmp + offset, dt, tc, com_from, final)
        new = {
            "zmp_ref": ref + offset,
            "zmp_lipm": lipm_zmp + offset,
            "com": c,
            "com_vel": cd,
            "com_acc": cdd,
            "xi": xi,
            "momentum": h,
            "momentum_rate": hdot,
        }
        for name, value in new.items():
            if k_from == 0:
                setattr(self, name, value)
            else:
                getattr(self, name)[window] = value
        self._set_momentum(k_from, h, hdot)
        self._matrix_cache = self._feet_velocity_cache = None  # for the passes only: every build starts without them

    def _set_momentum(self, k: int, h: np.ndarray, hdot: np.ndarray) -> None:
        """Store the legs' planned momentum from sample k on, and let the base counter-rotate about z.

        A swing leg moving forward beside the CoM carries angular momentum h_z about the vertical; with the base
        held on its heading the stance foot would supply dh_z/dt by torsional friction. The base takes it instead:
        it is given the yaw acceleration (M_z - dh_z/dt) / I_z, I_z the robot's yaw inertia at the nominal
        posture and M_z the planned ground force's moment about the CoM's vertical
        (:func:`~drake_lipm.planners.heading.ground_force_yaw_moment`): with the foot giving no torsion, the
        momentum about z changes by M_z alone. The counter-yaw returns to the heading critically damped (time
        constant ``settings.counter_yaw_decay_s``) and, in the final stand, along a quintic to rest within 80 % of
        it (:func:`~drake_lipm.planners.heading.to_rest`), so that the pelvis ends on the heading. The planned
        momentum about z is h_z + I_z psi_dot; the foot is left the return's torque -I_z (2 w psi_dot + w^2 psi).
        The x and y parts are the legs' momentum alone. The measurements behind these choices: docs/design.md
        and CHANGELOG.md.
        """
        w = slice(k, self.end)
        self.momentum[w], self.momentum_rate[w] = h, hdot
        moment = ground_force_yaw_moment(self.zmp_ref[w], self.com[w], self.com_acc[w], self.mass_kg)
        if not plan_counter_yaw(self, k, hdot, moment):
            return
        psi, inertia = self.counter_yaw, self.yaw_inertia_kgm2
        heading, rate, acc = self.heading
        self.base_yaw[w] = heading[w] + psi[w, 0]
        self.base_yaw_rate[w] = rate[w] + psi[w, 1]
        self.base_yaw_acc[w] = acc[w] + psi[w, 2]
        self.momentum[w, 2] = h[:, 2] + inertia * psi[w, 1]
        self.momentum_rate[w, 2] = hdot[:, 2] + inertia * psi[w, 2]

    # ----------------------------------------------------------------- replanning
    def move_feet(self, t_s: float, footsteps: list) -> None:
        """Replace the footsteps and recompute the feet, the base yaw and the legs' momentum from ``t_s`` on.

        The CoM plan is kept (a planner that makes its own CoM reference, the MPC, needs only the
        swing trajectories and the momentum's ZMP shift, ``zmp_ref - zmp_lipm``, for the new footholds).
        """
        if len(footsteps) != len(self.footsteps):
            raise FootstepPlanError("a replanned footstep list must keep the number of footsteps")
        k = self.index(t_s)
        before, self.footsteps = self.footsteps, list(footsteps)
        end = self.end = self.horizon_end(k)
        self.feet = feet_trajectories(self, min(k, self._changed_from(before)), end, self.feet)
        self._matrix_cache = self._feet_velocity_cache = None
        for mine, yours, new in zip(self.heading, (self.base_yaw, self.base_yaw_rate, self.base_yaw_acc),
                                    base_heading(self, k, end)):  # fmt: skip
            mine[k:end] = yours[k:end] = new
        self.refresh_momentum(t_s)

    def refresh_momentum(self, t_s: float) -> None:
        """Recompute the legs' planned momentum and its ZMP shift from ``t_s`` on (after the feet changed)."""
        if not self.compensates:
            return
        k = self.index(t_s)
        until = self._posture_window(k)
        end = self.end = self.horizon_end(k)
        h, hdot = trunk_pitch(self, k, *self._momentum(self.com[k:end], self.com_vel[k:end], k, until))
        self.zmp_lipm[k:end] = self.zmp_ref[k:end] - zmp_shift_m(hdot, self.mass_kg)
        self._set_momentum(k, h, hdot)
        self._matrix_cache = self._feet_velocity_cache = None  # one pass: nothing to reuse (as after a build)

    def replan(self, t_s: float, footsteps: list, com_now_xy) -> None:
        """Replace the footsteps and recompute every reference from ``t_s`` on, the CoM starting at ``com_now_xy``.

        References before ``t_s`` are kept, so logs of the past stay what was commanded.
        """
        if len(footsteps) != len(self.footsteps):
            raise FootstepPlanError("a replanned footstep list must keep the number of footsteps")
        before, self.footsteps = self.footsteps, list(footsteps)
        self._build(self.index(t_s), np.asarray(com_now_xy, dtype=float), self._changed_from(before))


def moved_footstep(step: Footstep, x_m: float, y_m: float, yaw_rad: float | None = None) -> Footstep:
    """A copy of a footstep at another place."""
    return dataclasses.replace(
        step, x_m=float(x_m), y_m=float(y_m), yaw_rad=step.yaw_rad if yaw_rad is None else yaw_rad
    )
