"""The angular-momentum LIP (drake_lipm.lipm.alip) against integration and geometry, and the ALIP gait in Drake."""

import csv
import math

import numpy as np
import pytest

from drake_lipm.lipm import alip
from drake_lipm.lipm.dynamics import GRAVITY_MPS2

MASS, HEIGHT = 7.3, 0.28


def _integrate(x, momentum, duration, steps=20000):
    """RK4 of x_dot = L / (m H), L_dot = m g x (the oracle)."""
    h = duration / steps

    def f(s):
        return np.array([s[1] / (MASS * HEIGHT), MASS * GRAVITY_MPS2 * s[0]])

    s = np.array([x, momentum], dtype=float)
    for _ in range(steps):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


@pytest.mark.parametrize("x, momentum, duration", [(0.02, 0.1, 0.3), (-0.05, 0.4, 0.25), (0.0, -0.2, 0.5)])
def test_the_flow_is_the_solution_of_the_alip(x, momentum, duration):
    expected = _integrate(x, momentum, duration)
    assert np.allclose(alip.flow(x, momentum, duration, MASS, HEIGHT), expected, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("step_m, step_s", [(0.09, 0.3), (0.2, 0.4), (0.03, 0.2)])
def test_the_periodic_momenta_close_their_orbits(step_m, step_s):
    l_star = alip.periodic_sagittal_momentum(step_m, step_s, MASS, HEIGHT)
    x_end, l_end = _integrate(-0.5 * step_m, l_star, step_s)
    assert x_end == pytest.approx(0.5 * step_m, abs=1e-9) and l_end == pytest.approx(l_star, rel=1e-9)
    width = 0.1
    for stance, y_side in (("left", -1.0), ("right", 1.0)):  # the CoM on the midline's side of the stance foot
        l_end = alip.periodic_lateral_momentum(width, step_s, MASS, HEIGHT, stance)
        y_end, l_back = _integrate(y_side * 0.5 * width, -l_end, step_s)
        assert y_end == pytest.approx(y_side * 0.5 * width, abs=1e-9) and l_back == pytest.approx(l_end, rel=1e-9)
        assert l_end * y_side > 0.0  # the CoM leaves toward the next stance foot


@pytest.mark.parametrize("zdot", [0.0, -0.08, 0.05])
def test_the_placement_reaches_the_target_momentum_one_step_later(zdot):
    x_end, l_end, target, step_s = 0.04, 0.45, 0.3, 0.3
    u = alip.placement(x_end, l_end, target, step_s, MASS, HEIGHT, zdot)
    start = alip.transferred_momentum(l_end, u, MASS, zdot)
    assert _integrate(x_end - u, start, step_s)[1] == pytest.approx(target, abs=1e-9)


def test_the_transferred_momentum_is_the_moment_of_the_momentum_about_the_new_contact():
    """L about p2 = L about p1 + (p1 - p2) x P, with both contacts on the ground: per axis the ALIP's L (the
    momentum about +y for x, minus the one about +x for y) moves by u m z_dot."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        l1, velocity = rng.normal(size=3), rng.normal(size=3)
        u = np.array([rng.normal(), rng.normal(), 0.0])
        l2 = l1 + np.cross(-u, MASS * velocity)
        assert l2[1] == pytest.approx(alip.transferred_momentum(l1[1], u[0], MASS, velocity[2]), abs=1e-12)
        assert -l2[0] == pytest.approx(alip.transferred_momentum(-l1[0], u[1], MASS, velocity[2]), abs=1e-12)


def test_the_momentum_about_the_stance_contact_changes_by_gravitys_moment_alone_in_drake(tmp_path, monkeypatch):
    """The ALIP's exact part, on the multibody model: with one point on the ground, dL/dt about it = (c - p) x m g
    (finite differences of Drake's momentum over the first single support of a simulated walk)."""
    from drake_lipm.planners import alip as planner_module
    from sims.run import run_scenario

    samples = []
    original = planner_module.AlipPlanner._foothold

    def record(self, st, t, *tick):
        p = self._contact_point(st.stance)
        com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
        momentum = self.plant.CalcSpatialMomentumInWorldAboutPoint(self.context, [self.model], p).rotational()
        samples.append((t, st.stance, p.copy(), com.copy(), momentum.copy(), self.mass_kg))
        return original(self, st, t, *tick)

    monkeypatch.setattr(planner_module.AlipPlanner, "_foothold", record)
    run_scenario("forward", "duong_biped", tmp_path / "run", ["gait.steps=2"], quiet=True)
    first = [s for s in samples if s[1] == samples[0][1] and 0.05 < s[0] < 0.2]
    assert len(first) > 100
    errors, rates = [], []
    for a, b in zip(first[:-1], first[1:]):
        rate = (b[4] - a[4]) / (b[0] - a[0])
        predicted = np.cross(0.5 * (a[3] + b[3]) - a[2], [0.0, 0.0, -a[5] * GRAVITY_MPS2])
        errors.append(np.abs(rate[:2] - predicted[:2]).max())
        rates.append(np.abs(predicted[:2]).max())
    assert np.median(errors) < 0.02 * np.median(rates), (np.median(errors), np.median(rates))


def _mean_touchdown_yaw(steps: list) -> float:
    """The torso's mean yaw over the last two touchdowns (the steps' own yaw swing cancels in it)."""
    yaws = [float(r["touchdown_yaw_rad"]) for r in steps[-2:]]
    return 0.5 * (yaws[0] + yaws[1])


def test_duongs_robot_walks_on_its_point_tips_under_the_alip_gait(tmp_path):
    """The done-when's walk, shortened: every step ok, friction ratio <= 1, slip per stance <= 3 mm, each tip within
    5 mm of its foothold, upright, forward at about the commanded step length, and facing the walk's direction
    on average (the heading bump; without it the torso's mean yaw is more than 0.3 rad off)."""
    from drake_lipm.robot.description import load_robot
    from sims.run import run_scenario

    result = run_scenario("forward", "duong_biped", tmp_path / "run", ["gait.steps=8"], quiet=True)
    s = result.summary
    assert s["status"] == "ok", s["reason"]
    assert s["steps_completed"] == 8 and s["qp_failures"] == 0
    assert s["max_friction_ratio"] <= 1.0 and s["max_slip_m"] <= 3e-3
    with open(tmp_path / "run" / "steps.csv") as handle:
        steps = list(csv.DictReader(handle))
    for row in steps[1:]:
        landed = math.hypot(
            float(row["touchdown_x_m"]) - float(row["planned_x_m"]),
            float(row["touchdown_y_m"]) - float(row["planned_y_m"]),
        )
        assert landed < 5e-3, row
    with open(tmp_path / "run" / "timeseries.csv") as handle:
        rows = list(csv.DictReader(handle))
    com_z = np.array([float(r["com_z_m"]) for r in rows])
    assert com_z.min() > 0.9 * load_robot("duong_biped").nominal_com_height_m
    advance = float(steps[-1]["touchdown_x_m"]) - float(steps[0]["touchdown_x_m"])
    assert 0.5 * 8 * 0.09 < advance < 1.5 * 8 * 0.09, advance
    assert abs(_mean_touchdown_yaw(steps)) < 0.15, _mean_touchdown_yaw(steps)
    overrides = ["gait.steps=8", "planner.alip_heading_gain=0"]
    free = run_scenario("forward", "duong_biped", tmp_path / "free", overrides, quiet=True)
    assert free.summary["status"] == "ok"
    with open(tmp_path / "free" / "steps.csv") as handle:
        assert abs(_mean_touchdown_yaw(list(csv.DictReader(handle)))) > 0.3


def test_the_alip_gait_is_for_point_feet_and_timed_steps():
    from drake_lipm.errors import ConfigError
    from sims.run import run_scenario

    with pytest.raises(ConfigError, match="planner.kind"):
        run_scenario("forward", "kajita_humanoid", overrides=["planner.kind=alip"], quiet=True)
    with pytest.raises(ConfigError, match="gait.single_support_s"):
        run_scenario("forward", "duong_biped", overrides=["gait.single_support_s=0.05"], quiet=True)
    with pytest.raises(ConfigError, match="gait.turn_per_step_rad"):
        run_scenario("circle", "duong_biped", overrides=["planner.kind=alip"], quiet=True)
    with pytest.raises(ConfigError, match="planner.alip_heading_gain"):
        run_scenario("forward", "duong_biped", overrides=["planner.alip_heading_gain=1.5"], quiet=True)


def _free_flight_swing_yaw(name: str, forward_m: float, bump_m: float, samples: int = 400) -> float:
    """Free flight at zero spatial momentum (a point tip takes no moment about the vertical): the left foot moves
    ``forward_m`` ahead along the smoothstep and ``bump_m`` sideways as b sin^2(pi u), by its three leg joints, the
    base following from the momentum. Returns the base's yaw change."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions

    robot = load_robot(name)
    plant, model = make_model_plant(robot)
    ctx = plant.CreateDefaultContext()
    q = nominal_positions(plant, model, robot)
    nv = plant.num_velocities()
    foot = plant.GetFrameByName(robot.feet["left"].sole_frame, model)
    legs = [plant.GetJointByName(f"l_{j}", model).velocity_start() for j in ("hip_roll", "hip_pitch", "knee")]
    world = plant.world_frame()
    plant.SetPositions(ctx, q)  # the foot starts half the swing behind the hip, as a step's does
    hip_z = plant.GetBodyByName(robot.base_body, model).EvalPoseInWorld(ctx).translation()[2]
    pitch = plant.GetJointByName("l_hip_pitch", model).position_start()
    q[pitch] += math.atan2(0.5 * forward_m, hip_z - foot.CalcPoseInWorld(ctx).translation()[2])

    def velocity(q, u):
        plant.SetPositions(ctx, q)
        mass = plant.CalcMassMatrix(ctx)
        jac = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, foot, np.zeros(3), world, world)
        base_per_joint = -np.linalg.solve(mass[:6, :6], mass[:6, legs])  # the base's rows: momentum zero
        reduced = jac[:, legs] + jac[:, :6] @ base_per_joint
        wanted = np.array([forward_m * 6.0 * u * (1.0 - u), bump_m * math.pi * math.sin(2.0 * math.pi * u), 0.0])
        v = np.zeros(nv)
        v[legs] = np.linalg.solve(reduced, wanted)
        v[:6] = base_per_joint @ v[legs]
        plant.SetVelocities(ctx, v)
        return plant.MapVelocityToQDot(ctx, v)

    def yaw(q):
        w, x, y, z = q[:4]
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    start, dt = yaw(q), 1.0 / samples
    for k in range(samples):  # the midpoint rule
        middle = q + 0.5 * dt * velocity(q, k * dt)
        middle[:4] /= np.linalg.norm(middle[:4])
        q = q + dt * velocity(middle, (k + 0.5) * dt)
        q[:4] /= np.linalg.norm(q[:4])
    return yaw(q) - start


def test_the_heading_bump_turns_the_robot_as_its_gain_says_in_free_flight():
    """planners.alip.bump_per_turn_m against Drake's free flight at zero momentum: sideways bumps of +-b of the swing
    foot turn the robot by 2 b / gain apart, toward +yaw for the bump toward +y (within 35 %: the gain is
    linearized at the nominal posture; measured 29 % at the paper's step; the walk uses it as a feedback gain)."""
    from drake_lipm.planners.alip import bump_per_turn_m
    from drake_lipm.robot.description import load_robot

    step, bump = 0.09, 0.02
    gain = bump_per_turn_m(load_robot("duong_biped"), step)
    up, down = (_free_flight_swing_yaw("duong_biped", step, b) for b in (bump, -bump))
    assert up > _free_flight_swing_yaw("duong_biped", step, 0.0) > down
    assert 0.5 * (up - down) == pytest.approx(bump / gain, rel=0.35), (0.5 * (up - down), bump / gain)
