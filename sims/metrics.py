"""The metrics logger: one row of ``timeseries.csv`` per control tick, from the simulated plant.

CoM, feet and base come from the simulated state (through the logger's own model plant); ZMP,
contact flags, forces, slip speeds and friction ratios from the plant's contact results. The
logger also watches for a fall: a body other than a foot touching the ground, or the CoM below
``fall_com_fraction`` of its nominal height.
"""

from __future__ import annotations

import copy
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from drake_lipm.busy import BusyTime
from drake_lipm.lipm.dynamics import GRAVITY_MPS2
from drake_lipm.lipm.planar import yaw_of
from drake_lipm.planners import references as refs
from drake_lipm.robot.description import SIDES, RobotDescription, make_model_plant

FOOT_PREFIX = {"left": "lf_", "right": "rf_"}
FOOT_COLUMNS = ("x_m", "y_m", "z_m", "yaw_rad", "contact", "fn_N", "ft_N", "slip_mps", "friction_ratio")
TIMESERIES_COLUMNS = (
    [
        "t_s",
        "com_x_m",
        "com_y_m",
        "com_z_m",
        "com_vx_mps",
        "com_vy_mps",
        "com_ref_x_m",
        "com_ref_y_m",
        "zmp_x_m",
        "zmp_y_m",
        "zmp_ref_x_m",
        "zmp_ref_y_m",
        "base_yaw_rad",
    ]
    + [FOOT_PREFIX[s] + c for s in SIDES for c in FOOT_COLUMNS]
    + ["phase", "qp_status", "qp_solve_us", "tick_us", "cmd_vx_mps", "cmd_vy_mps", "energy_y", "energy_ref_y"]
    + [FOOT_PREFIX[s] + c for s in SIDES for c in ("slip_vx_mps", "slip_vy_mps")]
)
PHASE_NAMES = ("ds", "ss_left", "ss_right")
FALL_CHECK_TICKS = 10  # the loop checks the CoM height for an early stop every this many ticks (10 ms)
FLUSH_TICKS = 1000
"""The run loop has the logger derive its rows once this many records wait (:meth:`MetricsLogger.flush`)."""
LOAD_FRACTION = 0.1  # a foot's friction ratio counts while it carries at least this share of the weight


class MetricsLogger(LeafSystem):
    """Records one row per ``period_s``: raw inputs in the loop, the columns derived in batches (:meth:`flush`).

    Without a sink the derived rows are kept (:attr:`rows`); with one (:meth:`set_sink`, a run's
    :class:`sims.timeseries.TimeseriesStore`) each batch goes to it and is forgotten, so memory does not grow
    with the run's length.

    Input ports: ``state`` (plant state), ``contact_results`` (abstract ContactResults), and the
    optional ``references`` (the planner's vector, :mod:`drake_lipm.planners.references`) and ``diagnostics``
    (qp_status, qp_solve_us, tick_us, then anything); when those two are not connected the logger
    writes the fixed ``static_reference`` (com_ref_x, com_ref_y, zmp_ref_x, zmp_ref_y, phase index
    into PHASE_NAMES) and leaves the QP columns empty.
    """

    def __init__(
        self,
        sim_plant,
        robot: RobotDescription,
        ground_mu: float,
        period_s: float,
        static_reference=(0.0, 0.0, 0.0, 0.0, 0),
        fall_com_fraction: float = 0.7,
        diagnostics_size: int = 3,
        energy_ref_y: float | None = None,
        energy_zc_m: float | None = None,
    ):
        super().__init__()
        self._plant, self._model = make_model_plant(robot)
        self._context = self._plant.CreateDefaultContext()
        self._robot = robot
        self._mu = ground_mu
        self._static_reference = tuple(static_reference)
        self._energy_ref_y = energy_ref_y
        self._energy_zc = energy_zc_m if energy_zc_m is not None else robot.nominal_com_height_m
        self._fall_com_z = fall_com_fraction * robot.nominal_com_height_m
        n_x = sim_plant.num_positions() + sim_plant.num_velocities()
        self._nq = sim_plant.num_positions()
        self._state = self.DeclareVectorInputPort("state", n_x)
        self._contacts = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self._references = self.DeclareVectorInputPort("references", refs.SIZE)
        self._diagnostics = self.DeclareVectorInputPort("diagnostics", diagnostics_size)
        self.busy = BusyTime()
        """Wall time spent recording (the loop's breakdown)."""
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self.busy.timed(self._record))
        self._foot_body = {}
        for foot in robot.feet.values():
            self._foot_body[int(sim_plant.GetBodyByName(foot.body).index())] = foot.side
        self._sim_body_names = {int(i): sim_plant.get_body(BodyIndex(i)).name() for i in range(sim_plant.num_bodies())}
        self._soles = {f.side: self._plant.GetFrameByName(f.sole_frame, self._model) for f in robot.feet.values()}
        self._weight_N = self._plant.CalcTotalMass(self._context) * GRAVITY_MPS2
        self._raw = []  # (t, state, ContactResults copy, references, diagnostics) per tick not yet derived
        self._rows = []  # the derived rows, without a sink
        self._sink = None
        self._records = 0  # ticks recorded
        self.derive_s = 0.0
        """Wall time spent deriving rows (:meth:`flush`), which the run leaves out of its loop's wall time."""
        self._falls = []  # (t, text) of every fall criterion met, in the loop or in derivation
        self._com_fell = False
        self.stop_reason = ""
        """Set in the loop when the CoM has fallen (checked every FALL_CHECK_TICKS ticks): what the run
        loop polls to stop early. The fall's time in :attr:`fall_reason` is the first tick below."""

    def get_state_input_port(self):
        """Plant state input."""
        return self._state

    def get_contact_results_input_port(self):
        """Contact results input."""
        return self._contacts

    def get_references_input_port(self):
        """Planner references input (optional)."""
        return self._references

    def get_diagnostics_input_port(self):
        """Controller diagnostics input (optional)."""
        return self._diagnostics

    def _lateral_energy(self, ref, share, poses, cx, cy, vcom):
        """(energy_y, energy_ref_y) in J/kg: Meltran V's lateral orbital energy (eq. 26) about the support foot.

        y is the CoM's offset from the support sole sideways to that sole's own heading (not the pelvis's,
        which counter-yaws by up to 0.6 rad); the support foot is the stance foot in single support and, in
        double support, the one the plan loads more.
        """
        if share is None or self._energy_ref_y is None:
            return "", ""
        phase = int(ref[4])
        side = "left" if phase == 1 or (phase == 0 and share >= 0.5) else "right"
        pose = poses[side]
        p = pose[:, 3]
        yaw = yaw_of(pose)
        c, s = math.cos(yaw), math.sin(yaw)
        y = -s * (cx - p[0]) + c * (cy - p[1])
        vy = -s * float(vcom[0]) + c * float(vcom[1])
        zc = self._energy_zc
        return 0.5 * vy * vy - GRAVITY_MPS2 / (2.0 * zc) * y * y, self._energy_ref_y

    def _record(self, context):
        """The in-loop part: copy the inputs (the contact results by a C++ copy) and check the CoM height.

        Everything else — per-foot force sums, the measured ZMP, kinematics, friction ratios, the
        lateral energy, the ground-touch check — is derived from these records by :meth:`flush`,
        between the loop's chunks and outside its timing (the per-contact Python loop cost about 50 µs
        a tick in the loop), or when :attr:`rows` or :attr:`fall_reason` is read.
        """
        t = context.get_time()
        x = self._state.Eval(context).copy()
        if not np.isfinite(x).all():  # not recorded: its rows could not be derived (Drake stops on such a state)
            if not self.stop_reason:
                self.stop_reason = f"the simulation diverged: the plant state is not finite at t = {t:.3f} s"
            return
        contacts = copy.copy(self._contacts.Eval(context))  # Eval returns the cache entry, reused next step
        r = self._references.Eval(context).copy() if self._references.HasValue(context) else None
        d = self._diagnostics.Eval(context)[:3].copy() if self._diagnostics.HasValue(context) else None
        self._raw.append((t, x, contacts, r, d))
        self._records += 1
        if self._records % FALL_CHECK_TICKS == 0 and not self.stop_reason:
            plant, ctx = self._plant, self._context
            plant.SetPositions(ctx, x[: self._nq])
            com_z = plant.CalcCenterOfMassPositionInWorld(ctx)[2]
            if com_z < self._fall_com_z:
                self.stop_reason = self._com_fall(t, com_z)

    def discard_records(self) -> None:
        """Forget every record so far (a tool that restarts the diagram from saved Contexts keeps none)."""
        self._raw.clear()
        self._rows.clear()
        self._records = 0
        self._falls.clear()
        self._com_fell = False
        self.stop_reason = ""

    def _com_fall(self, t: float, com_z: float) -> str:
        return f"CoM height {com_z:.3f} m fell below {self._fall_com_z:.3f} m at t = {t:.3f} s"

    def set_sink(self, sink) -> None:
        """Hand every derived batch of rows to ``sink.append(rows)`` from now on, instead of keeping them."""
        self._sink = sink

    def flush(self, min_records: int = 0) -> None:
        """Derive the rows of the waiting records (if at least ``min_records`` wait) and free the records.

        The rows go to the sink, or are kept in :attr:`rows`. The run loop calls this between its chunks,
        timed in :attr:`derive_s`.
        """
        if not self._raw or len(self._raw) < min_records:
            return
        start = time.perf_counter()
        rows = [self._row(*raw) for raw in self._raw]
        self._raw.clear()
        if self._sink is not None:
            self._sink.append(rows)
        else:
            self._rows += rows
        self.derive_s += time.perf_counter() - start

    @property
    def rows(self) -> list:
        """One list per recorded tick, in the order of ``TIMESERIES_COLUMNS`` (without a sink; else empty)."""
        self.flush()
        return self._rows

    @property
    def fall_reason(self) -> str:
        """The first fall of the run ("" if none): a body other than a foot on the ground, or the CoM low."""
        self.flush()
        return min(self._falls)[1] if self._falls else ""

    def _contact_sums(self, t, results):
        """Per foot [fn, fx, fy, max slip speed, contact, slip vx, slip vy] of the forces, and the measured ZMP.

        The slip velocity is the contacts' own: each contact point's slip speed along the direction its friction
        force opposes, averaged with the normal forces as weights (the foot's sliding, from the contact results).
        """
        per_foot = {s: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] for s in SIDES}
        zmp_x = zmp_y = zmp_den = 0.0
        foot_body = self._foot_body
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            fx, fy, fz = info.contact_force().tolist()  # on body B
            if a in foot_body:
                side, fx, fy, fz = foot_body[a], -fx, -fy, -fz
            elif b in foot_body:
                side = foot_body[b]
            else:
                if not any("touched the ground" in text for _, text in self._falls):
                    name = self._sim_body_names.get(b if a == 0 else a, "?")
                    self._falls.append((t, f"body {name} touched the ground at t = {t:.3f} s"))
                continue
            entry = per_foot[side]
            entry[0] += fz
            entry[1] += fx
            entry[2] += fy
            entry[3] = max(entry[3], info.slip_speed())
            entry[4] = 1.0
            ft = math.hypot(fx, fy)
            if ft > 1e-9 and fz > 0.0:  # friction on the foot opposes the foot's slip
                entry[5] -= fz * info.slip_speed() * fx / ft
                entry[6] -= fz * info.slip_speed() * fy / ft
            px, py, _ = info.contact_point().tolist()
            zmp_x += fz * px
            zmp_y += fz * py
            zmp_den += fz
        if self._robot.point_feet:  # a point foot has no CoP: the ZMP columns stay empty (docs/outputs.md)
            return per_foot, ("", "")
        zmp = (zmp_x / zmp_den, zmp_y / zmp_den) if zmp_den > 1e-6 else (math.nan, math.nan)
        return per_foot, zmp

    def _row(self, t, x, contacts, r, d):
        per_foot, zmp = self._contact_sums(t, contacts)
        plant, ctx = self._plant, self._context
        plant.SetPositionsAndVelocities(ctx, x)
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        vcom = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
        qw, qx, qy, qz = x[0:4].tolist()
        base_yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if r is not None:
            sl = refs.SLICES
            com_ref, zmp_ref = r[sl["com"]], r[sl["zmp"]]
            ref = (com_ref[0], com_ref[1], zmp_ref[0], zmp_ref[1], r[sl["phase"]][0])
            if self._robot.point_feet:
                ref = (com_ref[0], com_ref[1], "", "", ref[4])
            cmd = r[sl["command_vel"]].tolist()
            share = float(r[sl["left_load_share"].start])
        else:
            ref = self._static_reference
            cmd = ["", ""]
            share = None
        qp = (int(d[0]), float(d[1]), float(d[2])) if d is not None else ("", "", "")
        cx, cy, cz = com.tolist()
        if cz < self._fall_com_z and not self._com_fell:  # the first tick below: the fall's time
            self._com_fell = True
            self._falls.append((t, self._com_fall(t, cz)))
        row = [t, cx, cy, cz, float(vcom[0]), float(vcom[1]), ref[0], ref[1], zmp[0], zmp[1], ref[2], ref[3], base_yaw]
        poses = {}
        for side in SIDES:
            pose = poses[side] = self._soles[side].CalcPoseInWorld(ctx).GetAsMatrix34()
            fn, fx, fy, slip, contact = per_foot[side][:5]
            ft = math.hypot(fx, fy)
            ratio = ft / (self._mu * fn) if fn >= LOAD_FRACTION * self._weight_N else 0.0
            row += [*pose[:, 3].tolist(), yaw_of(pose), int(contact), fn, ft, slip, ratio]
        row += [PHASE_NAMES[int(ref[4])], *qp, *cmd, *self._lateral_energy(ref, share, poses, cx, cy, vcom)]
        for side in SIDES:
            fn, vx, vy = per_foot[side][0], per_foot[side][5], per_foot[side][6]
            row += [vx / fn, vy / fn] if fn > 1e-6 else [0.0, 0.0]
        return row
