"""Tests of the whole-body QP assembly: constraints, KKT conditions, an independent solve, failures."""

import numpy as np
import pytest

from controllers.model import RobotModel
from controllers.wbc_qp import QpFailure, Task, build_wbc_qp, solve_wbc_qp
from drake_lipm.robot import load_robot

MU = 0.5


@pytest.fixture(scope="module")
def model():
    return RobotModel(load_robot("kajita_humanoid"))


def _standing_qp(model, seed=0, f_min=5.0, com_acc=(0.3, -0.2, 0.1), tau_scale=1.0):
    rng = np.random.default_rng(seed)
    x = np.concatenate([model.q_nominal, rng.normal(0, 0.05, model.nv)])
    x[model.nq : model.nq + 6] *= 0.2
    model.set_state(x)
    m, bias = model.dynamics()
    jc = np.vstack([model.corner_jacobian(s) for s in ("left", "right")])
    soles = [model.sole_terms(s) for s in ("left", "right")]
    js = np.vstack([t[0] for t in soles])
    jdv = np.concatenate([t[1] for t in soles])
    jv = np.concatenate([t[2] for t in soles])
    _, j_com, com_bias, _ = model.com_terms()
    posture = np.zeros((12, model.nv))
    posture[np.arange(12), model.actuated_rows] = 1.0
    tasks = [
        Task("com", j_com, np.asarray(com_acc) - com_bias, 100.0),
        Task("base_orientation", np.eye(model.nv)[:3], np.zeros(3), 10.0),
        Task("posture", posture, rng.normal(0, 1.0, 12), 0.1),
    ]
    return build_wbc_qp(m, bias, model.actuated_rows, jc, js, jdv, jv, tasks, MU, f_min, tau_scale * model.tau_limit), (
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
    assert qp.n_var == 18 + 24 and qp.a.shape[0] == 6 + 12 and qp.g.shape[0] == 5 * 8 + 24
    assert np.linalg.eigvalsh(qp.p).min() > 0  # positive definite for the dense solvers
