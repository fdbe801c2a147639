"""Tests of the whole-body QP assembly: constraints, KKT conditions, an independent solve, failures."""

import numpy as np
import pytest

from controllers.model import RobotModel
from controllers.wbc_qp import QpFailure, WbcQpBuffers, solve_wbc_qp
from drake_lipm.robot.description import load_robot

MU = 0.5


@pytest.fixture(scope="module")
def model():
    return RobotModel(load_robot("kajita_humanoid"))


def _standing_terms(model, rng):
    """A standing state with small random velocities; its dynamics and both soles' terms."""
    x = np.concatenate([model.q_nominal, rng.normal(0, 0.05, model.nv)])
    x[model.nq : model.nq + 6] *= 0.2
    model.set_state(x)
    m, bias, cv = model.dynamics()
    jc = np.vstack([model.corner_jacobian(s) for s in ("left", "right")])
    soles = [model.sole_terms(s) for s in ("left", "right")]
    js = np.vstack([t[0] for t in soles])
    jdv = np.concatenate([t[1] for t in soles])
    jv = np.concatenate([t[2] for t in soles])
    _, com_bias, _, _ = model.com_terms(m, cv)
    return m, bias, jc, js, jdv, jv, com_bias


def _standing_qp(model, seed=0, f_min=5.0, com_acc=(0.3, -0.2, 0.1), tau_scale=1.0):
    rng = np.random.default_rng(seed)
    m, bias, jc, js, jdv, jv, com_bias = _standing_terms(model, rng)
    j_com = m[3:6] / model.mass_kg
    posture = np.zeros((12, model.nv))
    posture[np.arange(12), model.actuated_rows] = 1.0
    tasks = [  # (A, b, weight): CoM acceleration, pelvis angular acceleration 0, a random posture pull
        (j_com, np.asarray(com_acc) - com_bias, 100.0),
        (np.eye(model.nv)[:3], np.zeros(3), 10.0),
        (posture, rng.normal(0, 1.0, 12), 0.1),
    ]
    rows = sum(a.shape[0] for a, _, _ in tasks)
    buffers = WbcQpBuffers(
        model.nv, model.actuated_rows, jc.shape[0] // 3, js.shape[0], rows, MU, f_min, tau_scale * model.tau_limit, 1e-5
    )
    r = 0
    for a, b, weight in tasks:  # the controller's path: weighted rows written into the preallocated buffers
        buffers.task_a[r : r + a.shape[0], : a.shape[1]] = np.sqrt(weight) * a
        buffers.task_b[r : r + a.shape[0]] = np.sqrt(weight) * b
        r += a.shape[0]
    return buffers.assemble(m, bias, jc, js, jdv, jv, 20.0), (
        m,
        bias,
        jc,
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_solution_satisfies_constraints_and_full_dynamics(model, seed):
    qp, (m, bias, jc) = _standing_qp(model, seed)
    sol = solve_wbc_qp(qp, "daqp")
    x = np.concatenate([sol.vdot, sol.forces.ravel()])
    assert np.allclose(qp.a @ x, qp.b, atol=1e-6)
    assert np.all(qp.g @ x <= qp.h + 1e-6)
    b_matrix = np.zeros((model.nv, 12))
    b_matrix[model.actuated_rows, np.arange(12)] = 1.0
    # the recovered torque satisfies all 18 rows of M v_dot + bias = B tau + J^T f
    assert np.allclose(m @ sol.vdot + bias, b_matrix @ sol.tau + jc.T @ sol.forces.ravel(), atol=1e-6)
    assert np.all(np.abs(sol.tau) <= model.tau_limit + 1e-6)


def test_forces_lie_in_the_true_friction_cone_and_the_cop_in_each_sole(model):
    for seed in range(5):
        qp, _ = _standing_qp(model, seed, com_acc=(1.5, 1.0, 0.0))
        sol = solve_wbc_qp(qp, "daqp")
        f = sol.forces
        assert np.all(np.hypot(f[:, 0], f[:, 1]) <= MU * f[:, 2] + 1e-9)  # inscribed pyramid
        assert np.all(f[:, 2] >= 5.0 - 1e-9)
        robot = model.robot
        for k, side in enumerate(("left", "right")):
            fz = f[4 * k : 4 * k + 4, 2]
            cop_local = (fz[:, None] * robot.contact_points_m[:, :2]).sum(0) / fz.sum()
            assert abs(cop_local[0]) <= robot.sole_length_m / 2 + 1e-12
            assert abs(cop_local[1]) <= robot.sole_width_m / 2 + 1e-12


def test_kkt_conditions_hold_at_the_solution(model):
    qp, _ = _standing_qp(model, 3, com_acc=(2.0, 0.5, 0.0))
    sol = solve_wbc_qp(qp, "daqp")
    x = np.concatenate([sol.vdot, sol.forces.ravel()])
    slack = qp.h - qp.g @ x
    active = slack < 1e-7
    # multipliers from the stationarity condition on the active set, by least squares
    basis = np.hstack([qp.a.T, qp.g[active].T])
    gradient = qp.p @ x + qp.q
    mult, *_ = np.linalg.lstsq(basis, -gradient, rcond=None)
    assert np.linalg.norm(basis @ mult + gradient) < 1e-6 * max(1.0, np.linalg.norm(gradient))
    assert np.all(mult[qp.a.shape[0] :] >= -1e-6)  # dual feasibility of the active inequalities


def test_daqp_agrees_with_an_independent_osqp_solve(model):
    qp, _ = _standing_qp(model, 4)
    ref = solve_wbc_qp(qp, "daqp")
    import qpsolvers

    x = qpsolvers.solve_qp(
        qp.p, qp.q, qp.g, qp.h, qp.a, qp.b, solver="osqp", eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polishing=True
    )
    assert np.allclose(x[: qp.nv], ref.vdot, atol=1e-4)
    assert np.allclose(x[qp.nv :], ref.forces.ravel(), atol=1e-2)


def test_an_infeasible_qp_is_reported_not_hidden(model):
    # corners must each push 5 kN down but the joints may give only 1 % of their torque: impossible
    qp, _ = _standing_qp(model, 0, f_min=5000.0, tau_scale=0.01)
    with pytest.raises(QpFailure) as info:
        solve_wbc_qp(qp, "daqp")
    assert info.value.status == "infeasible" and info.value.problem is qp


def test_problem_size_in_double_support(model):
    qp, _ = _standing_qp(model)
    assert qp.n_var == 18 + 24 and qp.a.shape[0] == 6 + 12 and qp.g.shape[0] == 5 * 8 + 24 + 2 + 24
    assert np.linalg.eigvalsh(qp.p).min() > 0  # positive definite for the dense solvers


@pytest.mark.parametrize("robot_name", ["kajita_humanoid", "meltran_v"])
def test_floating_base_identities_match_drakes_own_queries(robot_name):
    from pydrake.multibody.tree import JacobianWrtVariable

    model = RobotModel(load_robot(robot_name))
    plant, ctx, world = model.plant, model.context, model.plant.world_frame()
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = model.q_nominal.copy()
        quat = rng.normal(size=4)
        q[:4] = quat / np.linalg.norm(quat)
        q[4:7] += rng.normal(0, 0.1, 3)
        q[7:] += rng.normal(0, 0.2, model.nq - 7)
        x = np.concatenate([q, rng.normal(0, 1.0, model.nv)])
        model.set_state(x)
        m, bias, cv = model.dynamics()
        com, com_bias, v_com, momentum = model.com_terms(m, cv)
        j_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, JacobianWrtVariable.kV, world, world)
        assert np.allclose(m[3:6] / model.mass_kg, j_com, atol=1e-12)
        assert np.allclose(
            com_bias,
            plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, JacobianWrtVariable.kV, world, world),
            atol=1e-10,
        )
        assert np.allclose(bias, plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx), atol=1e-10)
        assert np.allclose(v_com, plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx), atol=1e-12)
        h = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, com)
        assert np.allclose(momentum, h.rotational(), atol=1e-10)
        assert np.allclose(com, plant.CalcCenterOfMassPositionInWorld(ctx), atol=1e-12)
        base = plant.GetBodyByName(model.robot.base_body, model.model)
        assert np.allclose(model.base_rotation(), base.EvalPoseInWorld(ctx).rotation().matrix(), atol=1e-12)
        x[:4] *= 1.3  # a quaternion off the unit sphere (an integrator's drift) means the same rotation
        model.set_state(x)
        assert np.allclose(model.base_rotation(), base.EvalPoseInWorld(ctx).rotation().matrix(), atol=1e-12)


def test_refilled_buffers_give_the_same_problem_as_fresh_ones(model):
    from controllers.wbc_qp import WbcQpBuffers

    # one set of buffers assembled for two different states must equal a fresh assembly of the second
    first, _ = _standing_qp(model, 5)
    second, _ = _standing_qp(model, 6, com_acc=(-0.4, 0.3, 0.2))
    buffers = WbcQpBuffers(model.nv, model.actuated_rows, 8, 12, 3 + 3 + 12, MU, 5.0, model.tau_limit)
    for seed, com_acc in ((5, (0.3, -0.2, 0.1)), (6, (-0.4, 0.3, 0.2))):
        rng = np.random.default_rng(seed)
        m, bias, jc, js, jdv, jv, com_bias = _standing_terms(model, rng)
        a, b = buffers.task_a, buffers.task_b
        a[:] = 0.0
        a[0:3, : model.nv] = 10.0 * m[3:6] / model.mass_kg
        b[0:3] = 10.0 * (np.asarray(com_acc) - com_bias)
        a[3:6, :3] = np.sqrt(10.0) * np.eye(3)
        b[3:6] = 0.0
        a[6 + np.arange(12), model.actuated_rows] = np.sqrt(0.1)
        b[6:] = np.sqrt(0.1) * rng.normal(0, 1.0, 12)
        problem = buffers.assemble(m, bias, jc, js, jdv, jv, 20.0)
    for name in ("p", "q", "a", "b", "g", "h"):
        assert np.allclose(getattr(problem, name), getattr(second, name), atol=1e-12), name
    assert not np.allclose(first.q, second.q)


def test_persistent_osqp_workspace_agrees_with_daqp_across_updates(model):
    from controllers.qp_solvers import OsqpSolver
    from controllers.wbc_qp import solution_from_x

    solver = OsqpSolver()
    for seed in (0, 1, 2):  # one workspace, updated with each new problem's numbers
        qp, _ = _standing_qp(model, seed)
        ref = solve_wbc_qp(qp, "daqp")
        x = solver.solve(qp)
        sol = solution_from_x(qp, x)
        assert np.allclose(sol.vdot, ref.vdot, atol=1e-3)
        assert np.allclose(sol.forces, ref.forces, atol=0.5)
        assert np.all(qp.g @ x <= qp.h + 1e-3 * np.maximum(1.0, np.abs(qp.h)))
    bad, _ = _standing_qp(model, 0, f_min=5000.0, tau_scale=0.01)
    with pytest.raises(QpFailure):
        solver.solve(bad)


def test_yaw_orientation_error_is_the_small_angle_rotation_vector():
    from scipy.spatial.transform import Rotation

    from controllers.wbc_tick import yaw_orientation_error

    rng = np.random.default_rng(3)
    for _ in range(20):
        yaw = rng.uniform(-np.pi, np.pi)
        delta = rng.normal(0, 1e-3, 3)
        r = Rotation.from_rotvec(-delta) * Rotation.from_euler("z", yaw)  # rot = exp(-delta) Rz(yaw)
        err = yaw_orientation_error(yaw, r.as_matrix())
        assert np.allclose(err, delta, atol=1e-8)  # the rotation that turns rot back to Rz(yaw)


def test_screened_daqp_solve_equals_the_full_solve_with_and_without_active_torque_limits(model):
    from controllers.qp_solvers import DaqpSolver

    screened, full = DaqpSolver(screen_torque_limits=True), DaqpSolver(screen_torque_limits=False)
    active_cases = 0
    for seed, scale in ((0, 1.0), (1, 1.0), (2, 0.15), (3, 0.1)):
        qp, _ = _standing_qp(model, seed, com_acc=(2.0, 1.0, 0.5), tau_scale=scale)
        before = screened.full_solves
        x_s, x_f = screened.solve(qp), full.solve(qp)
        assert np.allclose(x_s, x_f, atol=1e-7)
        tau = qp.torque_rows @ x_f + qp.torque_offset
        assert np.all(np.abs(tau) <= scale * model.tau_limit + 1e-6)
        binding = np.any(np.abs(tau) >= scale * model.tau_limit - 1e-6)
        assert (screened.full_solves > before) == binding
        active_cases += binding
    assert active_cases >= 1  # the low limits did bind, so the re-solve path was exercised


def test_joint_limit_rows_bound_the_joint_accelerations_and_give_way_before_the_tick_fails(model):
    from controllers.qp_solvers import DaqpSolver

    qp, _ = _standing_qp(model, 2)
    jl, n_u = qp.first_joint_row, qp.torque_rows.shape[0]
    solver = DaqpSolver()
    free = solver.solve(qp)
    # bound one joint's acceleration below what the free optimum uses: the solution must respect it
    joint = 3
    row_upper = jl + n_u + joint
    limit = free[model.actuated_rows[joint]] - 0.5
    qp.upper[row_upper] = limit
    bounded = solver.solve(qp)
    assert bounded[model.actuated_rows[joint]] <= limit + 1e-9
    assert solver.joint_limit_relaxations == 0
    # contradictory bounds (q_ddot >= 5 and <= -5): solved without the joint rows, and counted
    qp.upper[jl + joint], qp.upper[row_upper] = -5.0, -5.0
    relaxed = solver.solve(qp)
    assert solver.joint_limit_relaxations == 1
    assert np.allclose(relaxed, free, atol=1e-6)


def test_the_input_recorder_keeps_every_tick_in_order_across_growth():
    from controllers.input_recorder import InputRecorder

    recorder = InputRecorder(3, 2, capacity=2)
    ticks = [(np.arange(3.0) + k, np.array([k, -k], dtype=float), 0.001 * k) for k in range(5)]
    for x, r, t in ticks:
        recorder.append(x, r, t)
        x[:] = np.nan  # the recorder copied the values, not the caller's buffer
    assert len(recorder) == 5
    for k, (x, r, t) in enumerate(recorder):
        assert np.array_equal(x, np.arange(3.0) + k) and np.array_equal(r, [k, -k]) and t == 0.001 * k


def test_the_equality_kkt_step_solves_the_kkt_system_and_refuses_an_indefinite_hessian():
    from drake_lipm.qp.kkt import equality_qp

    rng = np.random.default_rng(5)
    for n, n_eq in ((6, 2), (42, 18), (30, 12)):
        m = rng.normal(size=(n, n))
        p, q = m @ m.T + 0.1 * np.eye(n), rng.normal(size=n)
        c, b = rng.normal(size=(n_eq, n)), rng.normal(size=n_eq)
        x = np.empty(n)
        assert equality_qp(p, q, c, b, n_eq, x)
        kkt = np.block([[p, c.T], [c, np.zeros((n_eq, n_eq))]])  # the oracle: the KKT system solved densely
        expected = np.linalg.solve(kkt, np.concatenate([-q, b]))[:n]
        assert np.allclose(x, expected, rtol=1e-9, atol=1e-9)
    p[0, 0] = -1.0
    assert not equality_qp(p, q, c, b, n_eq, x)


def test_the_equality_first_solve_equals_daqps_with_and_without_active_inequalities(model):
    from controllers.qp_solvers import DaqpSolver

    first, plain = DaqpSolver(), DaqpSolver(screen_torque_limits=False, equality_first=False)
    cases = [(0, (0.3, -0.2, 0.1), 1.0, 5.0), (1, (0.0, 0.0, 0.0), 1.0, 5.0)]  # no inequality active
    cases += [(2, (2.0, 1.0, 0.5), 1.0, 5.0), (3, (2.0, 1.0, 0.5), 0.1, 5.0), (4, (0.3, -0.2, 0.1), 1.0, 150.0)]
    free = 0
    for seed, com_acc, scale, f_min in cases:  # then friction, a torque limit, f_min binding
        qp, _ = _standing_qp(model, seed, f_min=f_min, com_acc=com_acc, tau_scale=scale)
        x_first, x_plain = first.solve(qp), plain.solve(qp)
        assert np.allclose(x_first, x_plain, atol=1e-6)
        assert np.all(qp.g @ x_first <= qp.h + 1e-6)  # daqp's own accuracy where it solved
        free += bool(np.all(qp.g @ x_plain < qp.h - 1e-7))  # no inequality active at daqp's optimum
    assert free == 2 and first.equality_solves == free  # the KKT step answered exactly those
