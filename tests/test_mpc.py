"""The LIPM MPC against independent oracles: ZmpPlanner, sole geometry (ConvexHull), its own constraints."""

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from drake_lipm.lipm.footsteps import GaitParameters, closing_footstep, plan_footsteps
from drake_lipm.lipm.mpc import LipmMpc, MpcInfeasible
from drake_lipm.lipm.mpc_problem import MpcSettings
from drake_lipm.planners.mpc_walk import MpcWalk, WalkTiming, simulate_ideal_lipm
from drake_lipm.qp.backends import solve_dense

ZC = 0.542
SOLE = (0.21, 0.10)


def _footsteps(steps=10, turn=0.0):
    gait = GaitParameters(steps, 0.2, 0.12, turn, 0.4, 0.1, ZC)
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 1.0)
    return closing_footstep(plan.footsteps, 0.12, 0.5, 0.4)


def _walk(adapt=True, steps=10, turn=0.0, solver="daqp", **weights):
    mpc = LipmMpc(MpcSettings(com_height_m=ZC, sole_length_m=SOLE[0], sole_width_m=SOLE[1], **weights))
    return MpcWalk(mpc, _footsteps(steps, turn), WalkTiming(0.4, 0.1, 1.0, 1.0), adapt=adapt, solver=solver)


def _sole_corners(x, y, yaw, margin=0.0):
    hx, hy = SOLE[0] / 2 - margin, SOLE[1] / 2 - margin
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + [x, y]


def _inside_hull(point, corners, tol=1e-6):
    hull = ConvexHull(corners)
    return np.all(hull.equations[:, :2] @ point + hull.equations[:, 2] <= tol)


def test_with_fixed_footsteps_the_mpc_com_follows_zmp_planner():
    from pydrake.planning import ZmpPlanner
    from pydrake.trajectories import PiecewisePolynomial

    walk = _walk(adapt=False, weight_velocity=0.0, weight_jerk=1e-6)
    out = simulate_ideal_lipm(walk, (0.0, 0.0))
    ts = np.arange(0.0, walk.duration_s + 1e-9, 0.01)
    a, b, s = walk.supports(ts)
    desired = (1 - s)[:, None] * walk.footholds[a] + s[:, None] * walk.footholds[b]
    planner = ZmpPlanner()
    planner.Plan(PiecewisePolynomial.FirstOrderHold(ts, desired.T), np.zeros(4), ZC, 9.81, np.eye(2), 1e-5 * np.eye(2))
    errors = [np.linalg.norm(planner.get_nominal_com(t).ravel() - c) for t, c in zip(out["t"], out["com"])]
    assert max(errors) < 0.01  # measured 0.5 mm
    # both keep the ZMP in the support polygon of the planned contacts
    for t, zmp in zip(out["t"][1:], out["zmp"]):
        sup = walk.support_at(t)
        feet = {sup.a, sup.b}
        corners = np.vstack([_sole_corners(*walk.footholds[i], walk.nominal[i].yaw_rad) for i in feet])
        assert _inside_hull(zmp, corners, tol=1e-6)
        z_planner = planner.get_nominal_com(t).ravel() - planner.get_nominal_comdd(t).ravel() * ZC / 9.81
        assert _inside_hull(z_planner, corners, tol=2e-3)


def test_every_solution_meets_its_constraints_and_the_zmp_stays_in_the_soles():
    walk = _walk(adapt=True, turn=math.pi / 10)
    state = np.zeros((3, 2))
    t = 0.0
    checked = 0
    while t < walk.duration_s - 1e-9:
        solution, feet, first = walk.plan(t, state)
        assert walk.last_qp.violation(solution.u) <= 1e-7
        # independent check of the ZMP region: inside the hull of the support soles (with the margin)
        a, b, s = walk.supports(t + walk.mpc.settings.sample_s * np.arange(1, walk.mpc.settings.horizon + 1))
        for k, zmp in enumerate(solution.zmp):
            feet_k = {int(a[k]), int(b[k])}
            corners = np.vstack([_sole_corners(*walk.footholds[i], walk.nominal[i].yaw_rad, 0.01) for i in feet_k])
            assert _inside_hull(zmp, corners, tol=1e-6)
        # free footholds stay in their box: sideways between 0.08 and 0.25 m on their own side
        for i in np.flatnonzero(feet.free):
            prev = walk.nominal[first + i - 1]
            d = walk.footholds[first + i] - walk.footholds[first + i - 1]
            c, s_ = math.cos(prev.yaw_rad), math.sin(prev.yaw_rad)
            lateral = (-s_ * d[0] + c * d[1]) * (1.0 if walk.nominal[first + i].side == "left" else -1.0)
            assert 0.08 - 1e-7 <= lateral <= 0.25 + 1e-7
        state = np.array([solution.com[0], solution.com_vel[0], solution.com_acc[0]])
        t += walk.mpc.settings.sample_s
        checked += 1
    assert checked > 50


def test_undisturbed_adaptive_walk_keeps_its_footholds():
    walk = _walk(adapt=True)
    simulate_ideal_lipm(walk, (0.0, 0.0))
    nominal = np.array([[f.x_m, f.y_m] for f in walk.nominal])
    assert np.max(np.linalg.norm(walk.footholds - nominal, axis=1)) < 0.015


def _recovers(adapt, impulse_Ns, direction):
    walk = _walk(adapt=adapt)
    force = impulse_Ns / 0.2 * np.array([math.cos(direction), math.sin(direction)])
    try:
        out = simulate_ideal_lipm(walk, (0.0, 0.0), push=(force, 2.2, 0.2), t_end_s=walk.duration_s + 1.0, mass_kg=56.0)
    except MpcInfeasible:
        return False
    final = 0.5 * (walk.footholds[-1] + walk.footholds[-2])
    return np.linalg.norm(out["com"][-1] - final) < 0.05 and np.linalg.norm(out["com_vel"][-1]) < 0.05


@pytest.mark.parametrize(
    "impulse_Ns, direction", [(20.0, 0.0), (20.0, math.pi), (8.0, math.pi / 2), (8.0, -math.pi / 2)]
)
def test_footstep_adaptation_recovers_from_pushes_on_the_ideal_lipm(impulse_Ns, direction):
    # a push at mid single support of the third step; "recovered" = the CoM ends at rest over the feet
    assert _recovers(True, impulse_Ns, direction)


def test_fixed_footsteps_do_not_recover_from_the_same_forward_push():
    assert not _recovers(False, 20.0, 0.0)


@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_an_infeasible_problem_is_reported_not_hidden(solver):
    # the ZMP constraints hold only at the samples and nothing ends the horizon, so the MPC stays feasible
    # even while the CoM diverges (docs/drake-notes.md); make one row contradictory: lower bound above upper
    walk = _walk(adapt=True)
    feet, support, velocity, _ = walk.horizon(2.25)
    qp = walk.mpc.build(np.zeros((3, 2)), feet, support, velocity)
    qp.lower[3], qp.h[3] = 1.0, 0.0
    with pytest.raises(MpcInfeasible):
        walk.mpc.solve(qp, solver)


def test_quadprog_agrees_with_daqp():
    walk = _walk(adapt=True)
    feet, support, velocity, _ = walk.horizon(2.25)
    state = np.array([[0.35, -0.02], [0.45, 0.1], [0.5, -0.3]])
    qp = walk.mpc.build(state, feet, support, velocity)
    u_daqp = walk.mpc.solve(qp, "daqp")
    u_quadprog = walk.mpc.solve(qp, "quadprog")
    assert np.allclose(u_daqp, u_quadprog, atol=1e-5 * max(1.0, np.abs(u_daqp).max()))


def test_the_lifted_sparse_form_has_the_condensed_optimum_and_fits_its_pattern():
    walk = _walk(adapt=True, turn=math.pi / 10)
    rng = np.random.default_rng(1)
    mask_p, mask_a = walk.mpc.lifted_pattern()
    for t in np.arange(0.0, walk.duration_s, 0.3):
        feet, support, velocity, _ = walk.horizon(t)
        state = rng.normal(0.0, [[0.05, 0.03], [0.2, 0.1], [0.5, 0.5]])
        condensed = walk.mpc.build(state, feet, support, velocity)
        lifted = walk.mpc.build(state, feet, support, velocity, lifted=True)
        assert lifted.g.shape == mask_a.shape
        assert not np.any((lifted.g != 0) & ~mask_a) and not np.any(np.triu(lifted.p != 0) & ~mask_p)
        u_c = walk.mpc.solve(condensed, "daqp")
        u_l = walk.mpc.solve(lifted, "daqp")
        a, b = walk.mpc.solution(condensed, u_c, state), walk.mpc.solution(lifted, u_l, state)
        assert np.allclose(a.jerk, b.jerk, atol=1e-4) and np.allclose(a.footholds, b.footholds, atol=1e-6)
        assert np.allclose(a.com, b.com, atol=1e-7)


def test_the_persistent_osqp_workspace_walks_like_daqp():
    out = {}
    for solver in ("daqp", "osqp"):
        walk = _walk(adapt=True, solver=solver)
        out[solver] = simulate_ideal_lipm(walk, (0.0, 0.0), push=(np.array([100.0, 0.0]), 2.2, 0.2), mass_kg=56.0)[
            "com"
        ]
        if solver == "osqp":
            assert walk.mpc._osqp.setups == 1  # one setup, then updates only
    assert np.max(np.abs(out["daqp"] - out["osqp"])) < 1e-5


def test_the_unconstrained_optimum_is_kept_only_where_it_meets_every_row_and_equals_daqps():
    walk = _walk(adapt=True)
    assert walk.mpc.relaxed_solves == 0  # the walk's warm-up of the compiled code at construction is not counted
    rng = np.random.default_rng(4)
    relaxed = 0
    for t in np.arange(0.0, walk.duration_s, 0.25):
        feet, support, velocity, _ = walk.horizon(t)
        state = rng.normal(0.0, [[0.02, 0.02], [0.1, 0.1], [0.3, 0.3]])
        qp = walk.mpc.build(state, feet, support, velocity)
        before = walk.mpc.relaxed_solves
        u = walk.mpc.solve(qp, "daqp")
        u_daqp, ok, _ = solve_dense(qp.p, qp.q, qp.g, qp.lower, qp.h, 0, "daqp")  # the solver on every row
        assert ok and np.allclose(u, u_daqp, atol=1e-6 * max(1.0, np.abs(u_daqp).max()))
        free = np.linalg.solve(qp.p, -qp.q)  # the oracle: the unconstrained optimum, and whether it is feasible
        feasible = np.all(qp.g @ free <= qp.h + 1e-9) and np.all(qp.g @ free >= qp.lower - 1e-9)
        assert (walk.mpc.relaxed_solves > before) == feasible
        relaxed += feasible
    # a push state far off makes the ZMP rows bind: both paths ran
    state = np.array([[0.0, 0.0], [1.5, 0.8], [0.0, 0.0]])
    feet, support, velocity, _ = walk.horizon(0.0)
    before = walk.mpc.relaxed_solves
    walk.mpc.solve(walk.mpc.build(state, feet, support, velocity), "daqp")
    assert walk.mpc.relaxed_solves == before and relaxed > 0
    qp.q[0] = np.nan  # a broken problem is not answered by the relaxation
    with pytest.raises(MpcInfeasible):
        walk.mpc.solve(qp, "daqp")


def _segment_distance(point, a, b) -> float:
    d = b - a
    s = np.clip(np.dot(point - a, d) / np.dot(d, d), 0.0, 1.0)
    return float(np.linalg.norm(point - (a + s * d)))


def test_on_point_feet_the_zmp_is_the_contact_in_single_support_and_between_the_contacts_in_double_support():
    """Point feet (soles of zero size, no margin): the ZMP rows pin the ZMP on the stance contact, and in a double
    support on two contacts already down they leave it anywhere on the segment between them. The closed loop on the
    ideal LIPM, from rest, walks to the end of the plan with every planned ZMP there (geometry is the oracle)."""
    gait = GaitParameters(8, 0.1, 0.2, 0.0, 0.3, 0.2, 0.9)
    plan = plan_footsteps(gait, (0.0, 0.0, 0.0), 0.3)
    footsteps = closing_footstep(plan.footsteps, 0.2, 0.5, 0.3)
    settings = MpcSettings(com_height_m=0.9, sole_length_m=0.0, sole_width_m=0.0, zmp_margin_m=0.0)
    walk = MpcWalk(LipmMpc(settings), footsteps, WalkTiming(0.3, 0.2, 0.3, 0.0), adapt=True)
    # at rest right above the feet no ZMP between them moves the CoM forward (an equilibrium): start 1 cm ahead
    state, t, on_segment, moved = np.array([[0.01, 0.0], [0.0, 0.0], [0.0, 0.0]]), 0.0, 0, 0.0
    while t < walk.duration_s - 1e-9:
        solution, feet, first = walk.plan(t, state)
        assert walk.last_qp.violation(solution.u) <= 1e-7
        times = t + settings.sample_s * np.arange(1, settings.horizon + 1)
        a, b, s = walk.supports(times)
        landed = walk.landed(t)
        for k, zmp in enumerate(solution.zmp):
            pa, pb = walk.footholds[a[k]], walk.footholds[b[k]]
            if a[k] == b[k]:
                assert np.linalg.norm(zmp - pa) < 1e-6
            elif max(a[k], b[k]) <= landed:  # both down: on the segment, not only at its scheduled point
                assert _segment_distance(zmp, pa, pb) < 1e-6
                moved = max(moved, float(np.linalg.norm(zmp - ((1 - s[k]) * pa + s[k] * pb))))
                on_segment += 1
        state = np.array([solution.com[0], solution.com_vel[0], solution.com_acc[0]])
        t += settings.sample_s
    assert on_segment > 20 and moved > 0.01  # the double supports used the segment's freedom
    # the walk reached its last footholds with the CoM between them
    last = walk.footholds[-2:]
    assert _segment_distance(state[0], *last) < 0.1 and state[0][0] > 0.5, (state, walk.footholds)
