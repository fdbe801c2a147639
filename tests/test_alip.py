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

    def record(self, st, t):
        p = self._contact_point(st.stance)
        com = self.plant.CalcCenterOfMassPositionInWorld(self.context)
        momentum = self.plant.CalcSpatialMomentumInWorldAboutPoint(self.context, [self.model], p).rotational()
        samples.append((t, st.stance, p.copy(), com.copy(), momentum.copy(), self.mass_kg))
        return original(self, st, t)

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


def test_duongs_robot_walks_on_its_point_tips_under_the_alip_gait(tmp_path):
    """The done-when's walk, shortened: every step ok, friction ratio <= 1, slip per stance <= 3 mm, each tip within
    5 mm of its foothold, upright, and forward at about the commanded step length."""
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


def test_the_alip_gait_is_for_point_feet_and_timed_steps():
    from drake_lipm.errors import ConfigError
    from sims.run import run_scenario

    with pytest.raises(ConfigError, match="planner.kind"):
        run_scenario("forward", "kajita_humanoid", overrides=["planner.kind=alip"], quiet=True)
    with pytest.raises(ConfigError, match="gait.single_support_s"):
        run_scenario("forward", "duong_biped", overrides=["gait.single_support_s=0.05"], quiet=True)
    with pytest.raises(ConfigError, match="gait.turn_per_step_rad"):
        run_scenario("circle", "duong_biped", overrides=["planner.kind=alip"], quiet=True)
