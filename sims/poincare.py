"""``drake-lipm poincare SCENARIO --robot R``: the return map of the full closed loop (planner, QP, Drake contact).

The section is the touchdown of one foot (``--foot``, default left): the moment its contact point (a point foot's
sphere bottom, a sole's lowest contact point) reaches the ground after it has been in the air, found between two
control ticks by linear interpolation. Walking from the scenario's start, the section is crossed every other
step; its state is written in coordinates that leave out what the dynamics cannot see (the position on the floor
and the heading, Lemma 15 of Razavi et al.):

* configuration: the joints, and for point feet the torso's roll and pitch in the yaw frame; the stance foot
  stays where it is (its sphere's centre, or its sole's pose) and the base follows from the legs;
* velocity: the generalized velocity in the yaw frame, in an orthonormal basis of the velocities that keep the
  stance foot still (the null space of its no-slip Jacobian): perturbing along them does not kick the contact;
* the planner's memory (:meth:`drake_lipm.planners.base.Planner.section_memory`): what it decided at an impact and
  uses after the next one (the invariant gait's torso pitch, placement turn, lift-off offset and the headings of
  the last two impacts, relative to the heading now). The closed loop's state is the plant's and this: a map of
  the plant's state alone, the memory held, has the plant block of the map's Jacobian, not the map's eigenvalues.
  The placement and MPC planners report none (their memory is a whole plan, held).

The map's point is the last section of the walk from rest at which the state has stopped changing (within
``--tolerance``), else the last one with two steps of the plan after it. Each coordinate is perturbed by
plus and minus ``--perturbation`` (and half of it, to check the Jacobian: the dominant eigenvalue must move by
less than 0.01), the diagram is run from the saved Context over two steps, and the Jacobian's columns are the
central differences (:mod:`drake_lipm.stability`). The perturbations are made half a step after the touchdown,
far from any contact event, and the state is read as long after the touchdown two steps on: that map is
conjugate to the touchdown's return map (it has the same eigenvalues). The perturbation is large (0.02 by
default) because the map of a loop sampled at 1 kHz is not smooth below about 5e-4: where an impact moves by a
tick, the exchange of the supports does too (measured: difference quotients that change sign between 1e-3
and 5e-4, while over 0.1 s without an impact they agree to 1e-2 from 4e-3 down to 2.5e-4). For the same
reason the analysis runs the controller and the plant at ``--rate-hz`` (4 kHz by default): across one impact
the quotients of a joint's perturbation then agree within 10 % from 4e-3 down to 2.5e-4.

Outputs in ``--out``: ``poincare.json`` (eigenvalues with magnitude and angle of the full-state map and of the
map restricted to Razavi's (alpha, gamma, theta_y_dot, v), the point and how far it is from a fixed point, the
perturbations and the halving check) and ``plots/poincare_sections.png`` ((alpha, gamma, theta_y_dot, v) at every
section from rest, the paper's Fig. 5). The perturbed runs are independent: ``--jobs`` processes share them.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from drake_lipm import stability
from drake_lipm.errors import ConfigError, DrakeLipmFailure
from drake_lipm.lipm.invariance import restricted_coordinates
from drake_lipm.robot.description import RobotDescription, load_robot, make_model_plant
from sims.outputs import check_out_dir, write_directory, write_json
from sims.settings import robot_for_run

AIRBORNE_M = 0.005
"""A foot must have been this high above the ground since its last touchdown for a new one to count."""
HALVING_LIMIT = 0.01
"""The dominant eigenvalue may move by less than this when the perturbation is halved."""
RESTRICTED = ("alpha", "gamma", "yaw_rate", "v")
DEFAULT_RATE_HZ = 4000.0
"""The controller's and the plant's rate for the analysis: the map of a sampled hybrid loop has steps where an
impact moves across a tick, 4 times smaller at 4 kHz than at 1 kHz (module text)."""


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class SectionGeometry:
    """Contact heights, section coordinates and pinned perturbations of one robot (its own model plant)."""

    def __init__(self, robot: RobotDescription):
        from pydrake.multibody.tree import JacobianWrtVariable

        self.robot = robot
        self.plant, self.model = make_model_plant(robot)
        self.context = self.plant.CreateDefaultContext()
        self.nq, self.nv = self.plant.num_positions(), self.plant.num_velocities()
        self._base = self.plant.GetBodyByName(robot.base_body, self.model)
        self._soles = {s: self.plant.GetFrameByName(f.sole_frame, self.model) for s, f in robot.feet.items()}
        self._points = robot.contact_points_m.T.copy()
        self._wrt = JacobianWrtVariable.kV
        joints = [self.plant.get_joint_actuator(i).joint() for i in self.plant.GetJointActuatorIndices(self.model)]
        self.joint_q = np.array([j.position_start() for j in joints])
        self.n_config = len(self.joint_q) + (2 if robot.point_feet else 0)

    def _set(self, x: np.ndarray) -> None:
        self.plant.SetPositionsAndVelocities(self.context, x)

    def contact_height(self, x: np.ndarray, side: str) -> float:
        """Height of the foot's lowest contact point (point feet: the sphere's bottom), m."""
        self._set(x)
        pose = self._soles[side].CalcPoseInWorld(self.context).GetAsMatrix34()
        if self.robot.point_feet:
            return float(pose[2, 3] - self.robot.foot_radius_m)
        return float((pose[2, :3] @ self._points).min() + pose[2, 3])

    def yaw(self, x: np.ndarray) -> float:
        """The base's heading, rad."""
        self._set(x)
        r = self._base.EvalPoseInWorld(self.context).rotation().matrix()
        return math.atan2(r[1, 0], r[0, 0])

    def _local_velocity(self, x: np.ndarray) -> np.ndarray:
        """The generalized velocity with the base's angular and linear parts in the yaw frame."""
        v = x[self.nq :].copy()
        rt = _yaw_rotation(self.yaw(x)).T
        v[:3], v[3:6] = rt @ v[:3], rt @ v[3:6]
        return v

    def velocity_basis(self, x: np.ndarray, stance: str) -> np.ndarray:
        """(nv, k) orthonormal basis, in yaw-frame velocities, of the velocities that keep the stance foot still."""
        self._set(x)
        frame, world = self._soles[stance], self.plant.world_frame()
        if self.robot.point_feet:
            below = np.array([0.0, 0.0, -self.robot.foot_radius_m])
            point = frame.CalcPoseInWorld(self.context).rotation().inverse().multiply(below)
            jac = self.plant.CalcJacobianTranslationalVelocity(self.context, self._wrt, frame, point, world, world)
        else:
            jac = self.plant.CalcJacobianSpatialVelocity(self.context, self._wrt, frame, np.zeros(3), world, world)
        # J v = J T^-1 v_local, with T rotating the base's parts into the yaw frame
        r = _yaw_rotation(self.yaw(x))
        jl = jac.copy()
        jl[:, :3], jl[:, 3:6] = jac[:, :3] @ r, jac[:, 3:6] @ r
        return stability.null_space_basis(jl)

    def _tilt(self, x: np.ndarray) -> tuple:
        """The base's roll and pitch in the yaw frame."""
        from pydrake.math import RollPitchYaw, RotationMatrix

        self._set(x)
        r = self._base.EvalPoseInWorld(self.context).rotation().matrix()
        local = _yaw_rotation(self.yaw(x)).T @ r
        rpy = RollPitchYaw(RotationMatrix(local)).vector()
        return float(rpy[0]), float(rpy[1])

    def coordinates(self, x: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """The section coordinates (module text): configuration, then the velocity in ``basis``."""
        config = list(x[self.joint_q])
        if self.robot.point_feet:
            config = list(self._tilt(x)) + config
        return np.concatenate([config, basis.T @ self._local_velocity(x)])

    def perturbed(self, x: np.ndarray, stance: str, basis: np.ndarray, index: int, delta: float) -> np.ndarray:
        """``x`` with section coordinate ``index`` moved by ``delta``, the stance foot held where it was."""
        from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

        out = x.copy()
        if index >= self.n_config:
            r = _yaw_rotation(self.yaw(x))
            dv = delta * basis[:, index - self.n_config]
            dv[:3], dv[3:6] = r @ dv[:3], r @ dv[3:6]
            out[self.nq :] += dv
            return out
        self._set(x)
        frame = self._soles[stance]
        before = frame.CalcPoseInWorld(self.context)
        base_pose = self._base.EvalPoseInWorld(self.context)
        q = x[: self.nq].copy()
        if self.robot.point_feet and index < 2:
            roll, pitch = self._tilt(x)
            roll, pitch = (roll + delta, pitch) if index == 0 else (roll, pitch + delta)
            rotation = RotationMatrix(_yaw_rotation(self.yaw(x))) @ RotationMatrix(RollPitchYaw(roll, pitch, 0.0))
            self.plant.SetPositions(self.context, q)
            self.plant.SetFreeBodyPose(self.context, self._base, RigidTransform(rotation, base_pose.translation()))
        else:
            q[self.joint_q[index - (2 if self.robot.point_feet else 0)]] += delta
            self.plant.SetPositions(self.context, q)
        after = frame.CalcPoseInWorld(self.context)
        base_now = self._base.EvalPoseInWorld(self.context)
        if self.robot.point_feet:  # the sphere's centre stays put
            pinned = RigidTransform(
                base_now.rotation(), base_now.translation() + before.translation() - after.translation()
            )
        else:  # the sole's pose stays put
            pinned = before @ after.inverse() @ base_now
        self.plant.SetFreeBodyPose(self.context, self._base, pinned)
        out[: self.nq] = self.plant.GetPositions(self.context)
        # the same velocity in the (possibly turned) yaw frame, so that only coordinate ``index`` moves
        local = self._local_velocity(x)
        r = _yaw_rotation(self.yaw(out))
        local[:3], local[3:6] = r @ local[:3], r @ local[3:6]
        out[self.nq :] = local
        return out

    def restricted(self, x: np.ndarray, stance: str) -> np.ndarray:
        """(alpha, gamma, theta_y_dot, v) of Proposition 14: the hip (the base's origin) in the stance foot's Y."""
        self._set(x)
        hip = self._base.EvalPoseInWorld(self.context).translation()
        vel = self._base.EvalSpatialVelocityInWorld(self.context)
        foot = self._soles[stance].CalcPoseInWorld(self.context).translation()
        yaw_rate = vel.rotational()[2]
        return np.array(restricted_coordinates(hip - foot, vel.translational(), self.yaw(x), yaw_rate, stance))


@dataclasses.dataclass
class Crossing:
    """One section crossing: the tick before it, its state, and the crossing's fraction of the next tick."""

    tick: int
    x_before: np.ndarray
    x_after: np.ndarray
    fraction: float
    x_earlier: np.ndarray | None = None
    """The state a tick before ``x_before`` (for a state up to a tick before it)."""

    def state_at(self, fraction: float) -> np.ndarray:
        """The state interpolated ``fraction`` (in [-1, 1]) of a tick after the tick before the crossing."""
        if fraction >= 0.0 or self.x_earlier is None:
            x = self.x_before + fraction * (self.x_after - self.x_before)
        else:
            x = self.x_before + fraction * (self.x_before - self.x_earlier)
        x[:4] /= np.linalg.norm(x[:4])  # the quaternion
        return x


class Walker:
    """A simulation of the scenario, advanced tick by tick, that reports the touchdowns of the section foot."""

    def __init__(self, scenario: str, robot_name: str, overrides: list, foot: str):
        from pydrake.systems.analysis import Simulator

        from sims.diagram import build_simulation
        from sims.run import _make_controller, _make_logger
        from sims.scenarios import load_scenario, resolve_config

        self.config = resolve_config(load_scenario(scenario), load_robot(robot_name).name, list(overrides))
        self.robot = robot_for_run(load_robot(robot_name), self.config)
        robot, config = self.robot, self.config
        self.sim = build_simulation(robot, config, _make_controller(robot, config), _make_logger(robot, config))
        self.dt = config.controller.period_s
        self.foot = foot
        self.stance = "right" if foot == "left" else "left"
        self.geometry = SectionGeometry(robot)
        self.simulator = Simulator(self.sim.diagram)
        self.context = self.simulator.get_mutable_context()
        plant_context = self.sim.plant.GetMyMutableContextFromRoot(self.context)
        self.sim.plant.SetPositions(plant_context, self.sim.model, self.sim.q0)
        self.simulator.Initialize()
        self.tick = 0

    def state(self) -> np.ndarray:
        """The plant's state now."""
        return self.sim.plant.GetPositionsAndVelocities(self.sim.plant.GetMyContextFromRoot(self.context)).copy()

    def advance_to_tick(self, tick: int) -> None:
        """Run to tick ``tick`` in one call (the same discrete events as tick by tick)."""
        self.simulator.AdvanceTo(tick * self.dt)
        self.tick = tick

    def failed(self) -> str:
        """Why the run cannot go on ("" while it can)."""
        return self.sim.controller.failed_reason or self.sim.planner.failed_reason or self.sim.logger.stop_reason

    def next_crossing(self, max_ticks: int, foot: str | None = None) -> Crossing | None:
        """Advance until ``foot`` (the section foot) touches down after being airborne; None if not within max_ticks."""
        foot = foot or self.foot
        x = self.state()
        x_earlier = None
        h = self.geometry.contact_height(x, foot)
        airborne = h > AIRBORNE_M
        for _ in range(max_ticks):
            if self.failed() or self.sim.planner.finished:
                return None
            try:
                self.advance_to_tick(self.tick + 1)
            except (DrakeLipmFailure, RuntimeError, ValueError):
                return None
            x_new = self.state()
            h_new = self.geometry.contact_height(x_new, foot)
            if airborne and h > 0.0 >= h_new:
                return Crossing(self.tick - 1, x, x_new, h / (h - h_new), x_earlier)
            airborne = airborne or h_new > AIRBORNE_M
            x_earlier, x, h = x, x_new, h_new
        return None

    def state_at_time(self, t_s: float) -> np.ndarray:
        """Advance to the first tick at or after ``t_s``; the state at ``t_s`` interpolated from the two last ticks."""
        x_prev, t_prev = self.state(), self.tick * self.dt
        while self.tick * self.dt < t_s - 1e-12:
            x_prev, t_prev = self.state(), self.tick * self.dt
            self.advance_to_tick(self.tick + 1)
        x = self.state()
        t_now = self.tick * self.dt
        if t_now - t_prev <= 0.0:
            return x
        out = x_prev + (t_s - t_prev) / (t_now - t_prev) * (x - x_prev)
        out[:4] /= np.linalg.norm(out[:4])
        return out

    def memory(self, x: np.ndarray) -> np.ndarray:
        """The planner's section memory now (:meth:`drake_lipm.planners.base.Planner.section_memory`)."""
        planner = self.sim.planner
        return planner.section_memory(planner.GetMyContextFromRoot(self.context), self.geometry.yaw(x))

    def set_memory(self, values, x: np.ndarray) -> None:
        """Replace the planner's section memory (the stored headings relative to the state ``x``'s)."""
        planner = self.sim.planner
        planner.set_section_memory(planner.GetMyMutableContextFromRoot(self.context), values, self.geometry.yaw(x))

    def restart_from(self, saved_context, x: np.ndarray) -> None:
        """Continue from a copy of ``saved_context`` with the plant's state replaced by ``x``."""
        context = saved_context.Clone()
        self.sim.plant.SetPositionsAndVelocities(self.sim.plant.GetMyMutableContextFromRoot(context), x)
        self.simulator.reset_context(context)
        self.context = self.simulator.get_mutable_context()
        self.sim.controller.failed_reason = ""
        self.sim.logger.discard_records()
        self.simulator.Initialize()
        self.tick = int(round(context.get_time() / self.dt))


def _ticks_per_step(walker: Walker) -> int:
    planner = walker.sim.planner
    per_step = planner.duration_s / max(1, planner.steps_planned)
    return int(4.0 * per_step / walker.dt) + 1


def _perturbation_batch(job: dict) -> list:
    """Worker: rebuild the walk, run to the perturbation tick, then each perturbation to the same point two steps on.

    Returns (index, delta, coordinates now, coordinates two steps on, (restricted at the next touchdown, at the one
    after)) per perturbation, with None for a run that did not get there.
    """
    walker = Walker(job["scenario"], job["robot"], job["overrides"], job["foot"])
    walker.advance_to_tick(job["tick"])
    x0 = walker.state()
    if not np.allclose(x0, job["x"], atol=1e-9):
        raise RuntimeError("the replayed walk does not reach the same state: the simulation is not deterministic")
    saved = walker.context.Clone()
    geometry, basis, foot = walker.geometry, job["basis"], walker.foot
    other = walker.stance
    n_plant = geometry.n_config + basis.shape[1]
    m0 = walker.memory(x0)
    out = []
    for index, delta in job["perturbations"]:
        x = x0 if index < 0 or index >= n_plant else geometry.perturbed(x0, foot, basis, index, delta)
        walker.restart_from(saved, x)
        m = m0.copy()
        if index >= n_plant:  # a perturbation of what the planner remembers
            m[index - n_plant] += delta
            walker.set_memory(m, x)
        first = walker.next_crossing(job["max_ticks"], other)  # the other foot lands: the stance on `foot` ends
        second = walker.next_crossing(job["max_ticks"], foot) if first is not None else None
        if second is None:
            out.append((index, delta, None, None, None))
            continue
        t_cross = (second.tick + second.fraction) * walker.dt
        x_next = walker.state_at_time(t_cross + job["lead_s"])
        r1 = geometry.restricted(first.state_at(first.fraction), foot)
        r2 = geometry.restricted(second.state_at(second.fraction), other)
        now = np.concatenate([geometry.coordinates(x, basis), m])
        later = np.concatenate([geometry.coordinates(x_next, basis), walker.memory(x_next)])
        out.append((index, delta, now, later, (r1, r2)))
    return out


def poincare(
    scenario: str,
    robot_name: str,
    out_dir=None,
    overrides=(),
    foot: str = "left",
    perturbation: float = 0.02,
    tolerance: float = 1e-3,
    jobs: int = 1,
    quiet: bool = False,
    rate_hz: float | None = DEFAULT_RATE_HZ,
) -> dict:
    """Compute the return map at the touchdown of ``foot`` and write ``poincare.json`` and the section plot.

    ``rate_hz`` runs the controller and the plant at that rate (``controller.period_s`` and ``sim.time_step_s``,
    unless an override sets them); None keeps the scenario's.
    """
    if foot not in ("left", "right"):
        raise ConfigError(f"invalid value {foot!r} for --foot: must be left or right")
    if not 1e-6 <= perturbation <= 0.1:
        raise ConfigError(f"invalid value {perturbation!r} for --perturbation: must be in [1e-6, 0.1]")
    if not tolerance > 0.0:
        raise ConfigError(f"invalid value {tolerance!r} for --tolerance: must be > 0")
    if not 1 <= jobs <= 64:
        raise ConfigError(f"invalid value {jobs!r} for --jobs: must be in [1, 64]")
    if rate_hz is not None and not 100.0 <= rate_hz <= 20000.0:
        raise ConfigError(f"invalid value {rate_hz!r} for --rate-hz: must be in [100, 20000]")
    overrides = list(overrides)
    if rate_hz is not None:
        given = {text.split("=", 1)[0].strip() for text in overrides}
        for key in ("controller.period_s", "sim.time_step_s"):
            if key not in given:
                overrides.insert(0, f"{key}={1.0 / rate_hz!r}")
    wall_start = time.perf_counter()
    walker = Walker(scenario, robot_name, overrides, foot)
    robot = walker.robot
    out_dir = Path(out_dir) if out_dir is not None else Path("runs") / f"poincare_{scenario}_{robot.name}"
    check_out_dir(out_dir, "poincare.json", "poincare output")
    planner = walker.sim.planner
    # the k-th touchdown of a foot comes at about step 2k: two steps of the plan must follow the point
    last_section = max(0, planner.steps_planned // 2 - 1)
    max_ticks = _ticks_per_step(walker)
    sections, changes, crossings, coordinates = [], [], [], []
    geometry = walker.geometry
    basis = None
    while len(crossings) < last_section:
        crossing = walker.next_crossing(max_ticks)
        if crossing is None:
            break
        x = crossing.state_at(crossing.fraction)
        if basis is None:
            basis = geometry.velocity_basis(x, walker.stance)
        crossings.append(crossing)
        sections.append(geometry.restricted(x, walker.stance))
        coordinates.append(geometry.coordinates(x, basis))
        changes.append(float(np.max(np.abs(coordinates[-1] - coordinates[-2]))) if len(coordinates) > 1 else math.inf)
        if not quiet:
            print(
                f"[poincare {scenario} {robot.name}] section {len(crossings)} at t = {crossing.tick * walker.dt:.3f} s,"
                " "
                f"change {changes[-1]:.2e}",
                file=sys.stderr,
            )
        if changes[-1] < tolerance:
            break
    if len(crossings) < 2:
        reason = walker.failed() or (
            f"the walk crossed the section {len(crossings)} time(s) with two steps left after it; a return map "
            f"needs two ({planner.steps_planned} steps planned: more steps, gait.steps, give more)"
        )
        raise DrakeLipmFailure(f"poincare: {reason}")
    point = crossings[-1]
    # perturb half a step after the touchdown, far from any contact event, and compare with the state as long
    # after the touchdown two steps on: a map conjugate to the touchdown's return map (the same eigenvalues)
    t_cross = (point.tick + point.fraction) * walker.dt
    period_s = t_cross - (crossings[-2].tick + crossings[-2].fraction) * walker.dt
    tick = int(round((t_cross + 0.25 * period_s) / walker.dt))
    walker.advance_to_tick(tick)
    x_point = walker.state()
    basis = geometry.velocity_basis(x_point, foot)
    n_memory = len(walker.memory(x_point))
    n = geometry.n_config + basis.shape[1] + n_memory
    steps = (perturbation, -perturbation, 0.5 * perturbation, -0.5 * perturbation)
    perturbations = [(-1, 0.0)] + [(i, d) for d in steps for i in range(n)]
    job = {
        "scenario": scenario,
        "robot": robot_name,
        "overrides": list(overrides),
        "foot": foot,
        "tick": tick,
        "x": x_point,
        "basis": basis,
        "lead_s": tick * walker.dt - t_cross,
        "max_ticks": 2 * max_ticks,
    }
    chunks = [perturbations[k::jobs] for k in range(jobs)]
    if not quiet:
        print(f"[poincare {scenario} {robot.name}] {len(perturbations)} runs from t = {tick * walker.dt:.3f} s "
              f"on {jobs} job(s)", file=sys.stderr)  # fmt: skip
    if jobs == 1:
        results = _perturbation_batch({**job, "perturbations": perturbations})
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
            parts = pool.map(_perturbation_batch, [{**job, "perturbations": c} for c in chunks])
            results = [r for part in parts for r in part]
    summary = _summarize(results, n, perturbation, geometry, basis)
    summary.update(
        {
            "scenario": scenario,
            "robot": robot.name,
            "planner": walker.config.planner.kind,
            "section": f"touchdown of the {foot} foot (stance {walker.stance})",
            "section_time_s": t_cross,
            "perturbed_at_s": tick * walker.dt,
            "period_s": period_s,
            "sections_walked": len(crossings),
            "point_change": float(changes[-1]),
            "tolerance": tolerance,
            "at_fixed_point": bool(changes[-1] < tolerance),
            "coordinates": f"{geometry.n_config} configuration + {basis.shape[1]} velocity + {n_memory} planner memory "
            "(module text)",
            "memory_coordinates": list(planner.MEMORY),
            "sections_from_rest": [dict(zip(RESTRICTED, map(float, s))) for s in sections],
            "jobs": jobs,
            "rate_hz": 1.0 / walker.dt,
            "overrides": overrides,
            "wall_time_s": time.perf_counter() - wall_start,
        }
    )

    def write(tmp: Path) -> None:
        write_json(tmp / "poincare.json", summary)
        _plot(tmp / "plots" / "poincare_sections.png", summary)

    write_directory(out_dir, write)
    summary["out_dir"] = str(out_dir)
    return summary


def _summarize(results: list, n: int, delta: float, geometry, basis) -> dict:
    by_key = {(i, d): (c, cn, r) for i, d, c, cn, r in results}
    base = by_key.get((-1, 0.0))
    if base is None or base[0] is None:
        raise DrakeLipmFailure("poincare: the unperturbed run did not reach the next section")
    out = {"status": "ok", "reason": ""}
    maps = {}
    for d in (delta, 0.5 * delta):
        plus, minus = [by_key.get((i, d)) for i in range(n)], [by_key.get((i, -d)) for i in range(n)]
        missing = [i for i in range(n) if any(row is None or row[0] is None for row in (plus[i], minus[i]))]
        if missing:
            out.update(status="failed", reason=f"perturbed runs {missing} (delta {d}) did not reach the next section")
            return out
        # central differences: the map of a 1 kHz hybrid loop has steps of about 5e-4 in its state where an
        # impact moves by a tick, so the perturbation must be well above that (docs/design.md)
        jac = stability.central_difference_jacobian(
            np.array([row[1] for row in plus]), np.array([row[1] for row in minus]), d
        )
        rows = plus + minus
        r_now = np.array([row[2][0] for row in rows])  # the touchdown ending the stance on the section foot
        r_next = np.array([row[2][1] for row in rows])  # the next touchdown: one step on (Remark 22)
        restricted, residual = stability.restricted_jacobian(r_now, r_next, base[2][0], base[2][1])
        maps[d] = (jac, restricted, residual)
    jac, restricted, residual = maps[delta]
    half = maps[0.5 * delta]
    dominant, dominant_half = stability.dominant_magnitude(jac), stability.dominant_magnitude(half[0])
    out.update(
        {
            "perturbation": delta,
            "dimension": n,
            "eigenvalues": stability.eigen_summary(jac),
            "dominant_magnitude": dominant,
            "dominant_magnitude_per_step": math.sqrt(dominant),
            "steps_per_map": 2,
            "stable": dominant < 1.0,
            "halving": {
                "perturbation": 0.5 * delta,
                "dominant_magnitude": dominant_half,
                "change": abs(dominant - dominant_half),
                "passed": abs(dominant - dominant_half) < HALVING_LIMIT,
            },
            "restricted": {
                "coordinates": list(RESTRICTED),
                "steps_per_map": 1,
                "eigenvalues": stability.eigen_summary(restricted),
                "dominant_magnitude": stability.dominant_magnitude(restricted),
                "fit_residual": residual,
                "halving_dominant_magnitude": stability.dominant_magnitude(half[1]),
            },
            "point": {
                "coordinates": [float(v) for v in base[0]],
                "next": [float(v) for v in base[1]],
                "restricted": dict(zip(RESTRICTED, map(float, base[2][0]))),
                "restricted_next": dict(zip(RESTRICTED, map(float, base[2][1]))),
            },
        }
    )
    return out


def _plot(path: Path, summary: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    sections = summary["sections_from_rest"]
    steps = np.arange(1, len(sections) + 1)
    labels = {"alpha": "α (rad)", "gamma": "γ (m²/s²)", "yaw_rate": "θ̇_y (rad/s)", "v": "v (m/s)"}
    fig, axes = plt.subplots(4, 1, figsize=(6.5, 7.5), sharex=True)
    for ax, key in zip(axes, RESTRICTED):
        ax.plot(steps, [s[key] for s in sections], "o-", ms=3)
        ax.set_ylabel(labels[key])
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("section (touchdown) number from rest")
    eig = summary.get("dominant_magnitude")
    title = f"{summary['robot']} {summary['scenario']} ({summary['planner']}): {summary['section']}"
    if eig is not None:
        title += f"\n|dominant eigenvalue| {eig:.3f} (restricted {summary['restricted']['dominant_magnitude']:.3f})"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
