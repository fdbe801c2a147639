"""The walking pattern against independent oracles: ODE integration, Kajita's closed form, ZmpPlanner, geometry."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drake_lipm.lipm.footsteps import GaitParameters, closing_footstep, plan_footsteps
from drake_lipm.lipm.swing import lift_profile, swing_trajectory
from drake_lipm.lipm.zmp_lipm import lipm_from_zmp
from drake_lipm.planners.heading import ground_force_yaw_moment
from drake_lipm.planners.pattern import PHASE_DS, PatternSettings, WalkingPattern
from drake_lipm.robot.description import load_robot
from drake_lipm.robot.momentum import foot_momentum_gains, legs_momentum

TC = math.sqrt(0.542 / 9.81)


def _nominal_plant(robot):
    """(plant, model, context) of the robot's own model at its nominal posture."""
    from drake_lipm.robot.description import make_model_plant, nominal_positions

    plant, model = make_model_plant(robot)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, model, nominal_positions(plant, model, robot))
    return plant, model, ctx


def _gait(steps=10, turn=0.0, length=0.2, ss=0.4, ds=0.1):
    return GaitParameters(steps, length, 0.12, turn, ss, ds, 0.542)


def _pattern(gait, compensate=False, gains=None):
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.5)
    footsteps = closing_footstep(plan.footsteps, gait.step_width_m, 0.5, gait.single_support_s)
    settings = PatternSettings(compensate_momentum=compensate)
    return plan, WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, gains)


def test_lipm_from_zmp_agrees_with_numerical_integration_and_implies_its_zmp():
    dt = 0.002
    t = np.arange(0, 3.0 + 1e-9, dt)
    zmp = np.stack([np.interp(t, [0, 1, 1.3, 2, 3], [0, 0, 0.1, 0.1, 0.12]), 0.03 * np.sin(4 * t)], axis=1)
    c, cd, cdd, xi = lipm_from_zmp(zmp, dt, TC, np.array([0.0, 0.0]))
    assert np.max(np.abs(c - cdd * TC**2 - zmp)) < 1e-12  # implied ZMP is the given ZMP
    w2 = 1.0 / TC**2

    def rhs(tt, y):
        p = [np.interp(tt, t, zmp[:, 0]), np.interp(tt, t, zmp[:, 1])]
        return [y[2], y[3], w2 * (y[0] - p[0]), w2 * (y[1] - p[1])]

    # the unstable LIPM integrated forward from the solution's own initial state follows it for a while
    sol = solve_ivp(rhs, (0, 1.5), [c[0, 0], c[0, 1], cd[0, 0], cd[0, 1]], t_eval=t[t <= 1.5], rtol=1e-11, atol=1e-13)
    n = sol.y.shape[1]
    assert np.max(np.abs(sol.y[0] - c[:n, 0])) < 1e-5
    assert np.max(np.abs(sol.y[1] - c[:n, 1])) < 1e-5
    # velocity by finite differences of the position
    assert np.max(np.abs(np.gradient(c[:, 0], dt)[5:-5] - cd[5:-5, 0])) < 2e-3


def test_uncompensated_pattern_follows_kajitas_closed_form_supports_mid_walk():
    gait = _gait(steps=12)
    plan, pat = _pattern(gait)
    for support in plan.supports[3:9]:
        k = pat.index(support.t_start_s)
        assert np.allclose(pat.com[k], support.com_start_m, atol=2e-3)
        assert np.allclose(pat.com_vel[k], support.vel_start_mps, atol=1.5e-2)
        # single support is eq. 41 about the sole: the LIPM ZMP sits on the sole centre
        foot = plan.footsteps[support.footstep]
        mid = pat.index(0.5 * (support.t_start_s + support.t_end_s))
        assert np.allclose(pat.zmp_lipm[mid], [foot.x_m, foot.y_m], atol=1e-9)


def test_pattern_starts_and_ends_at_rest_over_the_feet():
    for turn in (0.0, math.pi / 10):
        gait = _gait(steps=20, turn=turn)
        _, pat = _pattern(gait)
        assert np.allclose(pat.com_vel[0], 0.0, atol=1e-9)
        assert np.allclose(pat.com[0], 0.0, atol=1e-12)
        assert np.linalg.norm(pat.com_vel[-1]) < 0.01
        assert np.linalg.norm(pat.com[-1] - pat.final_stand_xy()) < 3e-3
    assert np.linalg.norm(pat.final_stand_xy()) < 1e-9  # the circle's closing step ends where it started


def _inside_convex(point, polygon, tol=1e-9):
    from scipy.spatial import ConvexHull

    hull = ConvexHull(polygon)
    return np.all(hull.equations[:, :2] @ point + hull.equations[:, 2] <= tol)


def _sole(x, y, yaw, half_l=0.105, half_w=0.05):
    c, s = math.cos(yaw), math.sin(yaw)
    return [
        (x + c * a - s * b, y + s * a + c * b)
        for a, b in [(half_l, half_w), (-half_l, half_w), (-half_l, -half_w), (half_l, -half_w)]
    ]


@pytest.mark.parametrize("turn", [0.0, math.pi / 8])
def test_planned_multibody_zmp_stays_in_the_support_polygon(turn):
    robot = load_robot("kajita_humanoid")
    gait = _gait(steps=8, turn=turn)
    _, pat = _pattern(gait, compensate=True, gains=foot_momentum_gains(robot))
    for k in range(0, len(pat.t), 7):
        polygon = []
        for side in ("left", "right"):
            f = pat.feet[side]
            if f["stance"][k]:
                polygon += _sole(f["pos"][k, 0], f["pos"][k, 1], f["yaw"][k])
        assert _inside_convex(pat.zmp_ref[k], np.array(polygon)), pat.t[k]
        if pat.phase[k] != PHASE_DS:
            assert len(polygon) == 4


def test_compensated_plan_is_consistent_and_shifts_the_lipm_zmp_by_the_momentum_rate():
    robot = load_robot("kajita_humanoid")
    gains = foot_momentum_gains(robot)
    _, pat = _pattern(_gait(steps=6), compensate=True, gains=gains)
    implied = pat.com - pat.com_acc * TC**2
    assert np.max(np.abs(implied - pat.zmp_lipm)) < 1e-10
    shift = pat.zmp_ref - pat.zmp_lipm
    expected = np.stack([-pat.momentum_rate[:, 1], pat.momentum_rate[:, 0]], axis=1) / (56.0 * 9.81)
    assert np.allclose(shift[100:-100], expected[100:-100], atol=1e-9)
    assert 0.03 < np.max(np.abs(shift[:, 0])) < 0.2  # the swing leg matters (docs/drake-notes.md: +-130 mm)


def test_momentum_model_against_drake_for_a_leg_motion():
    from pydrake.multibody.tree import JacobianWrtVariable

    robot = load_robot("kajita_humanoid")
    gains = foot_momentum_gains(robot)
    plant, model, ctx = _nominal_plant(robot)
    world = plant.world_frame()
    # move the left sole at (0.3, 0.1, 0.2) m/s relative to a base translating at (0.2, -0.1, 0)
    frame = plant.GetFrameByName("left_sole", model)
    jac = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, np.zeros(3), world, world)
    cols = [i for i in range(6, plant.num_velocities()) if np.any(np.abs(jac[:, i]) > 1e-12)]
    rel = np.array([0.3, 0.1, 0.2])
    qdot = np.linalg.lstsq(jac[:, cols], np.concatenate([np.zeros(3), rel]), rcond=None)[0]
    v = np.zeros(plant.num_velocities())
    v[cols] = qdot
    v[3:6] = [0.2, -0.1, 0.0]
    plant.SetVelocities(ctx, model, v)
    com = plant.CalcCenterOfMassPositionInWorld(ctx)
    h = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, [model], com).rotational()
    com_vel = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
    feet = {"left": (v[3:6] + rel)[None, :], "right": v[3:6][None, :].copy()}
    model_h = legs_momentum(gains, np.zeros(1), com_vel[None, :], feet)[0]
    assert np.allclose(model_h, h, atol=1e-9)


def test_swing_starts_and_ends_at_rest_and_reaches_its_apex():
    t = np.linspace(0, 0.4, 4001)
    pos, vel, acc, yaw, yaw_rate, yaw_acc = swing_trajectory((0, 0, 0), (0.4, 0.05, 0), 0.0, 0.3, 0.4, 0.04, t)
    assert np.allclose(pos[0], 0) and np.allclose(pos[-1], [0.4, 0.05, 0])
    for a in (vel[0], vel[-1], acc[0], acc[-1]):
        assert np.allclose(a, 0, atol=1e-9)
    assert yaw[-1] == pytest.approx(0.3) and yaw_rate[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.max(pos[:, 2]) == pytest.approx(0.04, rel=1e-4)
    dt = t[1] - t[0]
    assert np.allclose(np.gradient(pos[:, 0], dt)[2:-2], vel[2:-2, 0], atol=2e-4)
    assert np.allclose(np.gradient(vel[:, 2], dt)[2:-2], acc[2:-2, 2], atol=2e-2)
    z, dz, _ = lift_profile(np.array([0.95]), 0.04)
    assert z[0] > 0 and dz[0] < 0


def test_one_swing_sample_is_the_trajectorys_sample_bit_for_bit():
    """swing_sample (a planner's one sample a tick, floats) against swing_trajectory (arrays), over random swings."""
    from drake_lipm.lipm.swing import swing_sample

    rng = np.random.default_rng(0)
    for _ in range(500):
        start, end = rng.normal(size=3), rng.normal(size=3)
        yaw0, yaw1 = rng.normal(size=2) * 3.0
        duration, height, fraction = rng.uniform(0.2, 2.0), rng.uniform(0.01, 0.1), rng.uniform(0.5, 1.0)
        t = rng.uniform(-0.1, duration + 0.1)  # before, inside and after the swing
        arrays = swing_trajectory(start, end, yaw0, yaw1, duration, height, t, fraction)
        sample = swing_sample(start, end, yaw0, yaw1, duration, height, t, fraction)
        for a, b in zip(arrays, sample):
            assert np.array_equal(np.ravel(a), np.ravel(b))


def test_pattern_agrees_with_drakes_zmp_planner():
    from pydrake.planning import ZmpPlanner
    from pydrake.trajectories import PiecewisePolynomial

    gait = _gait(steps=10)
    _, pat = _pattern(gait)
    planner = ZmpPlanner()
    zmp = PiecewisePolynomial.FirstOrderHold(pat.t[::10], pat.zmp_lipm[::10].T)
    planner.Plan(zmp, np.array([0.0, 0.0, 0.0, 0.0]), 0.542, 9.81, np.eye(2), 1e-5 * np.eye(2))
    errors = [np.linalg.norm(planner.get_nominal_com(t).ravel() - pat.com[pat.index(t)]) for t in pat.t[::50]]
    assert max(errors) < 0.01


def test_counter_rotation_is_the_semi_implicit_euler_step_of_its_ode():
    """Against the step matrix of semi-implicit Euler (exact) and against the ODE itself (solve_ivp, to O(dt))."""
    from scipy.integrate import solve_ivp

    from drake_lipm.planners.heading import counter_rotation

    u = np.sin(np.linspace(0.0, 9.0, 3000)) + 0.3
    dt, decay = 0.001, 0.3
    w = 1.0 / decay
    got = counter_rotation(u, (0.02, -0.1), dt, decay)
    # x_k+1 = A x_k + B u_k: rate first (v' = v + dt (u - 2 w v - w^2 p)), then angle (p' = p + dt v')
    a_mat = np.array([[1.0 - (w * dt) ** 2, dt * (1.0 - 2.0 * w * dt)], [-w * w * dt, 1.0 - 2.0 * w * dt]])
    b_vec = np.array([dt * dt, dt])
    x = np.array([0.02, -0.1])
    for k, uk in enumerate(u):
        np.testing.assert_allclose(got[k, :2], x, rtol=0, atol=1e-12)
        assert abs(got[k, 2] - (uk - 2 * w * x[1] - w * w * x[0])) < 1e-12
        x = a_mat @ x + b_vec * uk
    # the ODE p'' = u - 2 w p' - w^2 p with u held over each sample
    ode = solve_ivp(
        lambda t, y: [y[1], u[min(int(t / dt), len(u) - 1)] - 2 * w * y[1] - w * w * y[0]],
        (0.0, dt * (len(u) - 1)), [0.02, -0.1], t_eval=dt * np.arange(len(u)), max_step=dt, rtol=1e-9, atol=1e-12,
    )  # fmt: skip
    scale = np.max(np.abs(ode.y[0]))
    assert np.max(np.abs(got[:, 0] - ode.y[0])) < 0.01 * scale


def test_the_base_counter_rotates_so_the_stance_foot_is_asked_for_little_yaw_torque():
    from drake_lipm.robot.momentum import yaw_inertia_kgm2

    robot = load_robot("kajita_humanoid")
    gait = GaitParameters(6, 0.2, 0.12, 0.0, 0.3, 0.1, 0.542)
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.5)
    footsteps = closing_footstep(plan.footsteps, gait.step_width_m, 0.4, gait.single_support_s)
    settings = PatternSettings(compensate_momentum=True)
    gains = foot_momentum_gains(robot)
    inertia = yaw_inertia_kgm2(robot)
    pat = WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, gains, inertia)
    legs = WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, gains)  # base held on its heading

    def foot_torque(p):  # about the vertical: the momentum rate less the ground force's moment about the CoM
        return p.momentum_rate[:, 2] - ground_force_yaw_moment(p.zmp_ref, p.com, p.com_acc, 56.0)

    legs_torque = np.max(np.abs(foot_torque(legs)))
    assert legs_torque > 15.0  # N m: what the stance foot would have to twist with
    # the base's yaw follows (M_z - dh_z/dt) / I_z, so the foot is left the return's torque
    # (-I_z (2 w psi_dot + w^2 psi)) only
    assert np.max(np.abs(foot_torque(pat))) < 0.5 * legs_torque
    assert np.max(np.abs(pat.base_yaw)) < 0.8  # within the hip yaw range, and back on the heading at the end
    assert abs(pat.base_yaw[-1]) < 0.01
    # angular momentum is conserved by construction: I_z psi_dot + h_z is the planned total
    psi_rate = pat.base_yaw_rate - legs.base_yaw_rate
    assert np.allclose(pat.momentum[:, 2], legs.momentum[:, 2] + inertia * psi_rate, atol=1e-9)


def test_the_base_heading_turns_at_a_steady_rate_through_the_double_supports():
    gait = _gait(steps=10, turn=math.pi / 10)
    _, pat = _pattern(gait)
    left, right = pat.feet["left"], pat.feet["right"]
    mean = left["yaw"] + 0.5 * np.angle(np.exp(1j * (right["yaw"] - left["yaw"])))
    both = left["stance"] & right["stance"]
    # in every double support both feet stand: the heading passes through their mean at its middle
    runs = np.split(np.flatnonzero(both), np.flatnonzero(np.diff(np.flatnonzero(both)) > 1) + 1)
    for run in runs[1:-1]:
        mid = (run[0] + run[-1]) // 2
        assert abs(pat.base_yaw[mid] - mean[mid]) < 1e-9
    # C2: the rate and the acceleration are the derivatives of the angle (finite differences)
    dt = pat.settings.dt_s
    assert np.max(np.abs(np.gradient(pat.base_yaw, dt)[1:-1] - pat.base_yaw_rate[1:-1])) < 1e-3
    assert np.max(np.abs(np.gradient(pat.base_yaw_rate, dt)[1:-1] - pat.base_yaw_acc[1:-1])) < 0.05
    # mid-walk a steady turn is a steady yaw rate of turn / period, not the swing's quintic
    mid_walk = (pat.t > pat.support_start_s(3)) & (pat.t < pat.support_start_s(8))
    steady = gait.turn_per_step_rad / pat.period_s
    assert np.max(np.abs(pat.base_yaw_rate[mid_walk] - steady)) < 0.05 * steady
    feet_acc = 0.5 * (left["yaw_acc"] + right["yaw_acc"])
    assert np.max(np.abs(pat.base_yaw_acc)) < 0.2 * np.max(np.abs(feet_acc))
    assert abs(pat.base_yaw[-1] - mean[-1]) < 1e-9 and abs(pat.base_yaw_rate[-1]) < 1e-9


def test_the_pitch_inertia_is_of_a_motion_that_holds_the_soles_and_the_com_still():
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_lipm.robot.momentum import pitch_inertia_kgm2

    robot = load_robot("kajita_humanoid")
    inertia = pitch_inertia_kgm2(robot)
    plant, model, ctx = _nominal_plant(robot)
    # bounds from the bodies alone: the pelvis body's own central inertia about y below, the whole robot
    # turning as one rigid body about its CoM above (the legs turn back against the pelvis)
    body = plant.GetBodyByName(robot.base_body, model)
    own = body.CalcSpatialInertiaInBodyFrame(ctx).Shift(body.CalcCenterOfMassInBodyFrame(ctx))
    bodies = list(plant.GetBodyIndices(model))
    whole = plant.CalcSpatialInertia(ctx, plant.world_frame(), bodies)
    locked = whole.Shift(whole.get_com()).CalcRotationalInertia().get_moments()[1]
    assert own.CalcRotationalInertia().get_moments()[1] < inertia < locked
    # the motion: take the least-squares velocity again, step the positions by it (finite difference)
    # and check that the soles and the CoM stayed while the base pitched
    world = plant.world_frame()
    soles = [plant.GetFrameByName(f.sole_frame, model) for f in robot.feet.values()]
    jac = np.vstack(
        [plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, f, np.zeros(3), world, world) for f in soles]
        + [plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, JacobianWrtVariable.kV, world, world)]
    )
    v = np.zeros(plant.num_velocities())
    v[1] = 1.0
    v[3:] = np.linalg.lstsq(jac[:, 3:], -jac[:, :3] @ v[:3], rcond=None)[0]
    before = [f.CalcPoseInWorld(ctx).translation() for f in soles] + [plant.CalcCenterOfMassPositionInWorld(ctx)]
    eps = 1e-6
    plant.SetPositions(ctx, plant.GetPositions(ctx) + eps * plant.MapVelocityToQDot(ctx, v))
    after = [f.CalcPoseInWorld(ctx).translation() for f in soles] + [plant.CalcCenterOfMassPositionInWorld(ctx)]
    assert max(np.max(np.abs(a - b)) for a, b in zip(after, before)) < 1e-9
    plant.SetVelocities(ctx, v)
    com = plant.CalcCenterOfMassPositionInWorld(ctx)
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, [model], com).rotational()
    assert abs(momentum[1] - inertia) < 1e-6 * inertia and abs(momentum[0]) < 1e-6


def test_a_pitching_pelvis_takes_up_its_share_of_the_legs_moment_and_the_com_plan_accelerates_less():
    from drake_lipm.robot.momentum import pitch_inertia_kgm2

    robot = load_robot("kajita_humanoid")
    gait = GaitParameters(6, 0.25, 0.12, 0.0, 0.3, 0.1, 0.542)
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.5)
    footsteps = closing_footstep(plan.footsteps, gait.step_width_m, 0.4, gait.single_support_s)
    gains, inertia = foot_momentum_gains(robot), pitch_inertia_kgm2(robot)
    upright = WalkingPattern(gait, footsteps, [0.0, 0.0], PatternSettings(compensate_momentum=True), 56.0, gains)
    settings = PatternSettings(compensate_momentum=True, trunk_pitch_share=0.5)
    pat = WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, gains, None, inertia)
    assert np.all(upright.base_pitch == 0.0)
    theta, rate, acc = pat.base_pitch.T
    dt = settings.dt_s
    # the pitch is the filter's answer to -share * (the legs' pitch-momentum rate) / I_p: integrate it
    legs_rate = pat.momentum_rate[:, 1] - inertia * acc  # heading 0: the lateral axis is y
    w = 1.0 / settings.trunk_pitch_decay_s
    expected = -0.5 * legs_rate / inertia - 2 * w * rate - w * w * theta
    assert np.max(np.abs(acc - expected)) < 1e-9
    assert np.max(np.abs(np.diff(theta) / dt - rate[1:])) < 1e-9  # semi-implicit Euler: rate first
    assert np.max(np.abs(theta)) < 0.4 and abs(theta[-1]) < 0.02 and abs(rate[-1]) < 0.05  # returning upright
    # the plan's ZMP shift is the total rate's (legs' plus pelvis'), and the CoM plan accelerates less
    shift = pat.zmp_ref - pat.zmp_lipm
    total = np.stack([-pat.momentum_rate[:, 1], pat.momentum_rate[:, 0]], axis=1) / (56.0 * 9.81)
    assert np.allclose(shift[100:-100], total[100:-100], atol=1e-9)
    peak = np.max(np.hypot(*pat.com_acc.T))
    assert peak < 0.75 * np.max(np.hypot(*upright.com_acc.T))


def test_the_automatic_pitch_share_is_the_least_that_brings_the_friction_demand_to_its_target():
    from drake_lipm.planners.trunk_pitch import TRUNK_PITCH_SHARE_MAX, plan_with_pitch_share
    from drake_lipm.robot.momentum import pitch_inertia_kgm2

    robot = load_robot("kajita_humanoid")
    gains, inertia = foot_momentum_gains(robot), pitch_inertia_kgm2(robot)

    def builder(length, ss):
        gait = GaitParameters(6, length, 0.12, 0.0, ss, 0.1, 0.542)
        plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.5)
        footsteps = closing_footstep(plan.footsteps, gait.step_width_m, ss + 0.1, ss)
        built = []

        def build(share):
            settings = PatternSettings(compensate_momentum=True, trunk_pitch_share=share)
            built.append(share)
            return WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, gains, None, inertia)

        return build, built

    def demand(pattern, mu):  # oracle: the second finite difference of the planned CoM, over mu g
        acc = np.gradient(np.gradient(pattern.com, 0.001, axis=0), 0.001, axis=0)
        return np.max(np.hypot(acc[2:-2, 0], acc[2:-2, 1])) / (mu * 9.81)

    # the default gait needs half the friction: the pelvis stays upright
    build, built = builder(0.2, 0.4)
    pattern, share = plan_with_pitch_share(build, 0.5, 0.75)
    assert share == 0.0 and built == [0.0] and np.all(pattern.base_pitch == 0.0)
    # 0.2 m in 0.3 s needs 0.97 upright: a share brings it to the target, and a smaller one would not
    build, _ = builder(0.2, 0.3)
    assert demand(build(0.0), 0.5) > 0.95
    pattern, share = plan_with_pitch_share(build, 0.5, 0.75)
    assert 0.1 < share < TRUNK_PITCH_SHARE_MAX
    assert demand(pattern, 0.5) == pytest.approx(0.75, abs=0.02)
    assert demand(build(0.85 * share), 0.5) > 0.77
    assert np.max(np.abs(pattern.base_pitch[:, 0])) > 0.05
    # on mu 0.4, 0.25 m in 0.3 s cannot reach the target: the share stops at its cap
    build, _ = builder(0.25, 0.3)
    pattern, share = plan_with_pitch_share(build, 0.4, 0.75)
    assert share == TRUNK_PITCH_SHARE_MAX and 0.75 < demand(pattern, 0.4) < 1.0


def test_to_rest_meets_its_start_and_rests_at_zero_and_its_derivatives_agree_with_finite_differences():
    from drake_lipm.planners.heading import to_rest

    t = np.arange(0.0, 0.6, 0.001)
    out = to_rest((0.1, -0.07, -3.7), t, 0.4)
    assert out[0] == pytest.approx([0.1, -0.07, -3.7], abs=1e-12)
    assert np.allclose(out[t >= 0.4], 0.0, atol=1e-9)
    assert np.max(np.abs(np.gradient(out[:, 0], 0.001) - out[:, 1])[1:-1]) < 2e-3
    assert np.max(np.abs(np.gradient(out[:, 1], 0.001) - out[:, 2])[1:-1]) < 0.05
    assert np.all(to_rest((0.1, 0.0, 0.0), t, 0.0) == 0.0)


def test_the_pelvis_ends_the_walk_on_the_heading():
    robot = load_robot("kajita_humanoid")
    gait = GaitParameters(6, 0.2, 0.12, 0.3927, 0.4, 0.1, 0.542)
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.5)
    footsteps = closing_footstep(plan.footsteps, gait.step_width_m, 0.5, gait.single_support_s)
    settings = PatternSettings(compensate_momentum=True, final_stand_s=0.5)
    pat = WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, foot_momentum_gains(robot), 0.415)
    k = pat.index(pat.duration_s - 0.5)
    assert abs(pat.counter_yaw[k, 0]) > 0.02  # the walk ends with the pelvis still turned ...
    assert np.allclose(pat.counter_yaw[pat.index(pat.duration_s - 0.1) :], 0.0, atol=1e-9)  # ... and it returns
    assert pat.base_yaw[-1] == pytest.approx(pat.heading[0][-1], abs=1e-9)


def test_the_ground_force_yaw_moment_is_the_cross_product_of_the_arm_and_the_force():
    rng = np.random.default_rng(5)
    zmp, com, acc = rng.normal(size=(3, 50, 2))
    arm = np.column_stack([zmp - com, np.zeros(50)])
    force = np.column_stack([56.0 * acc, np.full(50, 56.0 * 9.81)])
    truth = np.cross(arm, force)[:, 2]
    np.testing.assert_allclose(ground_force_yaw_moment(zmp, com, acc, 56.0), truth, atol=1e-9)
    # a LIPM about its own ZMP pushes the CoM straight away from it: no moment
    np.testing.assert_allclose(ground_force_yaw_moment(zmp, com, 18.0 * (com - zmp), 56.0), 0.0, atol=1e-9)


def test_a_lipm_window_started_from_its_continuation_is_the_whole_solution():
    dt = 0.001
    t = np.arange(0, 8.0 + 1e-9, dt)
    zmp = np.stack([np.interp(t, [0, 1, 1.4, 3, 5, 8], [0, 0, 0.1, 0.1, 0.3, 0.3]), 0.04 * np.sin(3 * t)], axis=1)
    whole = lipm_from_zmp(zmp, dt, TC, np.array([0.01, -0.02]))
    k, end = 500, 4000  # the window [k, end) with the whole solution's divergent component at its last sample
    part = lipm_from_zmp(zmp[k:end], dt, TC, whole[0][k], whole[3][end - 1] - zmp[end - 1])
    for mine, truth in zip(part, whole):
        np.testing.assert_allclose(mine, truth[k:end], atol=1e-12)


def test_a_replan_recomputes_a_window_and_gives_the_whole_replans_references(monkeypatch):
    import drake_lipm.planners.pattern as pattern_module
    from drake_lipm.planners.feet import feet_trajectories
    from drake_lipm.planners.pattern import moved_footstep
    from drake_lipm.robot.momentum import yaw_inertia_kgm2

    robot = load_robot("kajita_humanoid")
    gait = GaitParameters(40, 0.2, 0.12, 0.05, 0.4, 0.1, 0.542)  # 40 turning steps: 21 s, beyond one window
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.5)
    footsteps = closing_footstep(plan.footsteps, gait.step_width_m, 0.5, gait.single_support_s)
    settings = PatternSettings(compensate_momentum=True, trunk_pitch_share=0.3)
    gains, inertia = foot_momentum_gains(robot), yaw_inertia_kgm2(robot)

    def replanned():
        pat = WalkingPattern(gait, footsteps, [0.0, 0.0], settings, 56.0, gains, inertia, 2.0)
        fs = list(footsteps)
        for j in (3, 4, 5):  # three lift-offs, each moving the next foothold by 2 cm as the placement law does
            t = pat.support_start_s(j)
            fs[j + 1] = moved_footstep(fs[j + 1], fs[j + 1].x_m + 0.02, fs[j + 1].y_m - 0.01)
            pat.replan(t, fs, pat.com[pat.index(t)])
        return pat, pat.index(t)

    windowed, k = replanned()
    assert windowed.end < len(windowed.t) - 5000  # the last replan wrote a window, not the rest of the walk
    monkeypatch.setattr(pattern_module, "REPLAN_HORIZON_TC", 1e9)
    whole, _ = replanned()
    assert whole.end == len(whole.t)
    # what the controller reads before the next replans (two steps): the same to 1e-6 (the windows' far ends, which
    # a later replan writes again before they are reached, differ more: the momentum's rate is one-sided there)
    used = slice(k, k + windowed.index(2 * windowed.period_s))
    for name, tol in (("com", 1e-6), ("com_vel", 1e-6), ("zmp_lipm", 1e-6), ("momentum", 1e-5), ("base_yaw", 1e-5)):
        np.testing.assert_allclose(getattr(windowed, name)[used], getattr(whole, name)[used], atol=tol, err_msg=name)
    assert np.abs(windowed.com[k : windowed.end - 2000] - whole.com[k : windowed.end - 2000]).max() < 1e-6
    for side in ("left", "right"):
        for name in ("pos", "vel", "yaw", "stance"):
            np.testing.assert_array_equal(windowed.feet[side][name], whole.feet[side][name], err_msg=f"{side} {name}")
    # the feet's window alone, from another plan's arrays, is what a whole recomputation gives there
    other = feet_trajectories(whole)
    for side in ("left", "right"):
        other[side]["pos"] += 0.5
    feet_trajectories(whole, k, whole.end - 7000, other)
    fresh = feet_trajectories(whole)
    for side in ("left", "right"):
        np.testing.assert_array_equal(
            other[side]["pos"][k : whole.end - 7000], fresh[side]["pos"][k : whole.end - 7000]
        )


@pytest.mark.parametrize("t_s", [0.0, 0.1, 2.05])
def test_moving_the_feet_at_any_time_gives_a_fresh_plans_feet_from_then_on(t_s):
    from drake_lipm.planners.pattern import moved_footstep

    gait = _gait(steps=30)  # 16 s: a move early in it writes a window, not the rest of the walk
    _, pat = _pattern(gait)
    fs = list(pat.footsteps)
    fs[6] = moved_footstep(fs[6], fs[6].x_m + 0.03, fs[6].y_m - 0.02)
    pat.move_feet(t_s, fs)
    fresh = WalkingPattern(gait, fs, [0.0, 0.0], pat.settings, 56.0)
    k = pat.index(t_s)
    for side in ("left", "right"):
        for name in ("pos", "vel", "acc", "yaw", "stance"):
            np.testing.assert_array_equal(pat.feet[side][name][k:], fresh.feet[side][name][k:], err_msg=name)


def test_the_reference_table_read_tick_by_tick_through_replans_is_the_whole_tables_rows():
    from drake_lipm.planners.pattern import moved_footstep
    from drake_lipm.planners.reference_table import WINDOW_SAMPLES, ReferenceTable, landing_index

    gait = _gait(steps=16)  # 9 s: several windows of the table
    _, pat = _pattern(gait)
    table = ReferenceTable(0.56, 0.542, pat.settings.initial_stand_s)
    table.build(pat)
    fs = list(pat.footsteps)
    replans = {pat.index(pat.support_start_s(j)): j for j in (3, 6, 9)}
    current = table.all_rows(pat)  # the oracle: the whole table of the plan of each tick's time
    for k in range(len(pat.t)):
        if k in replans:  # a lift-off moves the next foothold, as the placement law does, mid-window
            j = replans[k]
            fs[j + 1] = moved_footstep(fs[j + 1], fs[j + 1].x_m + 0.03, fs[j + 1].y_m - 0.02)
            pat.replan(pat.t[k], fs, pat.com[k])
            table.build(pat, k)
            current = table.all_rows(pat)  # (the replans fall inside a window: the rows held are rewritten)
        np.testing.assert_array_equal(table.row(pat, k, {}), current[k], err_msg=f"sample {k}")
        assert len(table._rows) <= WINDOW_SAMPLES  # held: one window, not the walk
    # the landing sample of a late or early touchdown, against the whole-walk oracle (first support at or after k)
    for side in ("left", "right"):
        stance = pat.feet[side]["stance"]
        n = len(stance)
        oracle = np.minimum.accumulate(np.where(stance, np.arange(n), n - 1)[::-1])[::-1]
        assert all(landing_index(stance, k) == oracle[k] for k in range(0, n, 7))
