"""Return maps: the finite-difference machinery against known linear maps, the section's pinned coordinates,
and ``drake-lipm poincare`` end to end on a short walk."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_lipm import stability


def test_central_and_forward_differences_recover_a_known_map_and_its_eigenvalues():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 5)) * 0.4
    q = rng.normal(size=(5, 5, 5)) * 0.1  # a quadratic term: central differences cancel it

    def p(x):
        return a @ x + np.einsum("ijk,j,k->i", q, x, x) + 1.0

    delta = 1e-3
    plus = np.array([p(delta * e) for e in np.eye(5)])
    minus = np.array([p(-delta * e) for e in np.eye(5)])
    central = stability.central_difference_jacobian(plus, minus, delta)
    forward = stability.forward_difference_jacobian(p(np.zeros(5)), plus, delta)
    assert np.allclose(central, a, atol=1e-12)  # exact for a quadratic map
    assert np.allclose(forward, a, atol=5 * delta)  # first order
    summary = stability.eigen_summary(a)
    values = np.linalg.eigvals(a)
    assert [s["magnitude"] for s in summary] == pytest.approx(sorted(np.abs(values), reverse=True))
    assert summary[0]["magnitude"] == pytest.approx(stability.dominant_magnitude(a))
    for s in summary:
        assert np.hypot(s["real"], s["imag"]) == pytest.approx(s["magnitude"])
        assert np.arctan2(s["imag"], s["real"]) == pytest.approx(s["angle_rad"])


def test_the_restricted_map_is_recovered_when_the_next_coordinates_depend_on_the_present_ones_alone():
    rng = np.random.default_rng(4)
    j_r = rng.normal(size=(4, 4)) * 0.3
    h = rng.normal(size=(4, 9))  # restricted coordinates of a 9-dimensional state
    states = rng.normal(size=(12, 9)) * 1e-2
    r_now = states @ h.T
    r_next = r_now @ j_r.T
    fit, residual = stability.restricted_jacobian(r_now, r_next, np.zeros(4), np.zeros(4))
    assert np.allclose(fit, j_r, atol=1e-10) and residual < 1e-10
    # when the next coordinates depend on more than the present ones, the residual says so
    noisy = r_next + (states @ rng.normal(size=(9, 4))) * 0.5
    assert stability.restricted_jacobian(r_now, noisy, np.zeros(4), np.zeros(4))[1] > 0.1


def test_null_space_basis_is_orthonormal_and_annihilated():
    rng = np.random.default_rng(5)
    m = rng.normal(size=(3, 12))
    basis = stability.null_space_basis(m)
    assert basis.shape == (12, 9)
    assert np.allclose(m @ basis, 0.0, atol=1e-12) and np.allclose(basis.T @ basis, np.eye(9), atol=1e-12)


@pytest.mark.parametrize("robot_name", ["razavi_biped", "kajita_humanoid"])
def test_section_perturbations_move_one_coordinate_and_keep_the_stance_foot_still(robot_name):
    from drake_lipm.robot.description import load_robot, make_model_plant, nominal_positions
    from sims.poincare import SectionGeometry

    robot = load_robot(robot_name)
    plant, model = make_model_plant(robot)
    geometry = SectionGeometry(robot)
    rng = np.random.default_rng(6)
    q = nominal_positions(plant, model, robot)
    x = np.concatenate([q, rng.normal(size=plant.num_velocities()) * 0.1])
    basis = geometry.velocity_basis(x, "right")
    assert basis.shape[1] == plant.num_velocities() - (3 if robot.point_feet else 6)
    context = plant.CreateDefaultContext()
    sole = plant.GetFrameByName(robot.feet["right"].sole_frame, model)
    plant.SetPositionsAndVelocities(context, x)
    pose0 = sole.CalcPoseInWorld(context)
    v_stance0 = _stance_velocity(plant, context, sole, robot)
    base = geometry.coordinates(x, basis)
    for index in range(geometry.n_config + basis.shape[1]):
        moved = geometry.perturbed(x, "right", basis, index, 1e-3)
        change = geometry.coordinates(moved, basis) - base
        expected = np.zeros_like(change)
        expected[index] = 1e-3
        assert np.allclose(change, expected, atol=1e-9), index
        plant.SetPositionsAndVelocities(context, moved)
        pose = sole.CalcPoseInWorld(context)
        assert np.allclose(pose.translation(), pose0.translation(), atol=1e-12)
        if not robot.point_feet:
            assert np.allclose(pose.rotation().matrix(), pose0.rotation().matrix(), atol=1e-12)
        if index >= geometry.n_config:  # the velocity moves along the stance's null space
            assert np.allclose(_stance_velocity(plant, context, sole, robot), v_stance0, atol=1e-9), index


def _stance_velocity(plant, context, sole, robot):
    """The sole's spatial velocity, or a point foot's contact point's velocity (radius_m below its centre)."""
    if not robot.point_feet:
        return sole.CalcSpatialVelocityInWorld(context).get_coeffs()
    from pydrake.multibody.tree import JacobianWrtVariable

    below = sole.CalcPoseInWorld(context).rotation().inverse().multiply([0.0, 0.0, -robot.foot_radius_m])
    world = plant.world_frame()
    jac = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, sole, below, world, world)
    return jac @ plant.GetVelocities(context)


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "sims", *args], capture_output=True, text=True, cwd=cwd)


def test_poincare_bad_input_is_one_line_and_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "p"
    for args in (["invariant", "--robot", "nobody"], ["invariant", "--robot", "razavi_biped", "--perturbation", "5"]):
        result = _cli("poincare", *args, "--out", str(out))
        assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert not out.exists()


def test_poincare_on_a_short_invariant_walk_reports_the_return_map(tmp_path):
    from sims.poincare import poincare

    out = tmp_path / "p"
    r = poincare("invariant", "razavi_biped", out, ["gait.steps=8"], jobs=1, quiet=True, rate_hz=1000.0)
    saved = json.loads((out / "poincare.json").read_text())
    assert (out / "plots" / "poincare_sections.png").stat().st_size > 10_000
    # roll, pitch, 6 joints; 12 - 3 velocities; the planner's memory (InvariantPlanner.MEMORY)
    assert saved["status"] == "ok" and saved["dimension"] == 8 + 9 + 9
    assert saved["memory_coordinates"][0] == "pitch_rad" and len(saved["memory_coordinates"]) == 9
    assert len(saved["eigenvalues"]) == 26 and len(saved["restricted"]["eigenvalues"]) == 4
    magnitudes = [e["magnitude"] for e in saved["eigenvalues"]]
    assert magnitudes == sorted(magnitudes, reverse=True) and saved["dominant_magnitude"] == magnitudes[0]
    assert saved["halving"]["perturbation"] == pytest.approx(0.5 * saved["perturbation"])
    assert len(saved["sections_from_rest"]) == saved["sections_walked"] >= 2
    assert r["rate_hz"] == pytest.approx(1000.0)


def test_the_invariant_planners_memory_is_read_and_written_in_the_context_it_belongs_to():
    """Set memory reads back (the stored headings relative to the heading given); the saved context is untouched."""
    from sims.poincare import Walker

    walker = Walker(
        "invariant", "razavi_biped", ["gait.steps=6", "controller.period_s=0.001", "sim.time_step_s=0.001"], "left"
    )
    assert walker.next_crossing(4000) is not None and walker.next_crossing(4000) is not None
    x = walker.state()
    saved = walker.context.Clone()
    before = walker.memory(x)
    assert len(before) == 9 and np.all(np.isfinite(before)) and before[6] != 0.0  # two impacts behind
    assert before[8] != 0.0  # the last impact's yaw rate
    changed = before + np.arange(1, 10) * 1e-3
    walker.restart_from(saved, x)
    walker.set_memory(changed, x)
    np.testing.assert_allclose(walker.memory(x), changed, rtol=0, atol=1e-12)
    walker.restart_from(saved, x)
    np.testing.assert_allclose(walker.memory(x), before, rtol=0, atol=0)  # the saved context kept its own
