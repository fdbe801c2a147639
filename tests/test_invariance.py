"""Razavi §II against independent oracles: the hybrid 3D LIP integrated by solve_ivp with its switching event."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drake_lipm.lipm import invariance as inv

# (x0, y0, z0, K0): y0 > x0 (self-synchronizing, |lambda| < 1) and y0 < x0 (|lambda| > 1)
GAITS = [
    (0.10, 0.15, 0.80, 0.5),
    (0.08, 0.12, 0.60, 0.3),
    (0.15, 0.20, 1.00, 0.9),
    (0.05, 0.10, 0.50, 0.25),
    (0.12, 0.08, 0.80, 0.6),
    (0.20, 0.10, 0.90, 1.2),
]


def _oracle_step(gait, state):
    """One continuous phase by numerical integration, ended by the outward crossing of x^2 + y^2 = r0^2."""
    w2 = gait.omega**2

    def rhs(_, s):
        return [s[2], s[3], w2 * s[0], w2 * s[1]]

    def surface(_, s):
        return s[0] ** 2 + s[1] ** 2 - gait.r0_m**2

    surface.terminal, surface.direction = True, 1.0
    sol = solve_ivp(rhs, (0.0, 10.0), state, events=surface, rtol=1e-12, atol=1e-14, method="DOP853")
    assert sol.t_events[0].size == 1
    return sol.y_events[0][0], sol.t_events[0][0]


def _oracle_map(gait, coordinates):
    """The Poincaré map by the oracle: velocities from (gamma, v), integrate, read the section at impact."""
    _, gamma, v = coordinates
    xd, yd = inv.velocities_from_section(gamma, v)
    pre, _ = _oracle_step(gait, gait.start(xd, yd))
    return inv.section_coordinates(pre)


def _jacobian(fun, point, h):
    jac = np.zeros((len(point), len(point)))
    for j in range(len(point)):
        e = np.zeros(len(point))
        e[j] = h
        jac[:, j] = (fun(point + e) - fun(point - e)) / (2.0 * h)
    return jac


@pytest.mark.parametrize("x0,y0,z0,k0", GAITS)
def test_the_closed_form_step_is_the_integrated_hybrid_lip(x0, y0, z0, k0):
    gait = inv.InvariantGait(x0, y0, z0)
    xd, yd = inv.synchronized_velocities(gait, k0)
    start = gait.start(1.05 * xd, 0.9 * yd)  # off the periodic orbit
    pre, duration = inv.step(gait, start)
    oracle_pre, oracle_duration = _oracle_step(gait, start)
    assert duration == pytest.approx(oracle_duration, rel=1e-9)
    np.testing.assert_allclose(pre, oracle_pre, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("x0,y0,z0,k0", GAITS)
def test_the_integrated_maps_eigenvalues_are_0_minus_lambda_1_and_restricted_minus_lambda_0(x0, y0, z0, k0):
    gait = inv.InvariantGait(x0, y0, z0)
    fixed = inv.fixed_point(gait, k0)
    np.testing.assert_allclose(_oracle_map(gait, fixed), fixed, rtol=1e-10, atol=1e-12)  # Proposition 11
    jac = _jacobian(lambda c: _oracle_map(gait, c), fixed, 1e-5)
    full, restricted = inv.map_eigenvalues(gait, k0)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(jac).real), np.sort(full), atol=1e-6)
    # on S_K0 (v fixed at sqrt(2 K0)) the map acts on (alpha, gamma)
    jac_k0 = _jacobian(lambda c: _oracle_map(gait, [c[0], c[1], fixed[2]])[:2], fixed[:2], 1e-5)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(jac_k0).real), np.sort(restricted), atol=1e-6)
    # lambda of eq. 9 to 1e-6, relative: d P_gamma / d gamma = -lambda
    assert -jac[1, 1] == pytest.approx(inv.lambda_eq9(gait, k0), rel=1e-6)
    assert abs(jac[0, 0]) < 1e-9 and abs(jac[1, 0]) < 1e-9  # alpha does not enter (massless legs)


def test_lambda_is_inside_the_unit_circle_exactly_when_y0_exceeds_x0():
    for x0, y0, z0, k0 in GAITS:
        lam = inv.lambda_eq9(inv.InvariantGait(x0, y0, z0), k0)
        assert (abs(lam) < 1.0) == (y0 > x0)


@pytest.mark.parametrize("seed", range(10))
def test_the_lip_self_synchronizes_from_perturbed_starts_at_the_rate_lambda(seed):
    rng = np.random.default_rng(seed)
    gait = inv.InvariantGait(0.10, 0.15, 0.80)
    k0 = 0.5
    xd, yd = inv.synchronized_velocities(gait, k0)
    start = gait.start(xd * (1.0 + rng.uniform(-0.03, 0.03)), yd * (1.0 + rng.uniform(-0.2, 0.2)))
    history = inv.walk(gait, start, 25)
    # the two half-periods (eqs. 7-8) converge to one another, the gap shrinking by |lambda| per step
    gaps = [abs(tx - ty) for tx, ty in history.half_periods_s]
    assert all(b < a for a, b in zip(gaps[:-1], gaps[1:]) if a > 1e-12)
    k = history.kinetic_energies[0]
    lam = inv.lambda_eq9(gait, k)
    ratios = [b / a for a, b in zip(gaps[-8:-1], gaps[-7:])]
    assert ratios[-1] == pytest.approx(abs(lam), rel=1e-3)
    # the synchronization measure alternates in sign, L1 / L0 -> -lambda (Proposition 9)
    sync = history.sync_measures
    assert sync[-1] / sync[-2] == pytest.approx(-lam, rel=1e-3)
    # the kinetic energy at every step's beginning is K0 (Proposition 4)
    np.testing.assert_allclose(history.kinetic_energies, k, rtol=1e-12)
    np.testing.assert_allclose(history.sections[-1], inv.fixed_point(gait, k), atol=1e-4)


def test_the_synchronized_step_is_one_periodic_and_its_half_periods_agree():
    gait = inv.InvariantGait(0.10, 0.15, 0.80)
    xd, yd = inv.synchronized_velocities(gait, 0.5)
    start = gait.start(xd, yd)
    assert inv.synchronization_measure(gait, start) == pytest.approx(0.0, abs=1e-12)  # Definition 7
    t_x, t_y = inv.half_periods_s(gait, start)
    assert t_x == pytest.approx(t_y, rel=1e-12)
    pre, duration = inv.step(gait, start)
    np.testing.assert_allclose(pre, [0.10, 0.15, xd, -yd], atol=1e-12)  # ends at (x0, y0), y_dot reversed
    assert duration == pytest.approx(2.0 * t_x, rel=1e-12)
    np.testing.assert_allclose(inv.reset(gait, pre), start, atol=1e-12)


def _oracle_sagittal_step(omega, x0, d, x, xdot):
    """One sagittal LIP step of the mass by integration: from x until the leg point H = x - d reaches x0."""

    def rhs(_, s):
        return [s[1], omega * omega * s[0]]

    def end(_, s):
        return s[0] - d - x0

    end.terminal, end.direction = True, 1.0
    sol = solve_ivp(rhs, (0.0, 10.0), [x, xdot], events=end, rtol=1e-12, atol=1e-14, method="DOP853")
    assert sol.t_events[0].size == 1
    return sol.y_events[0][0], sol.t_events[0][0]


@pytest.mark.parametrize("x0, z0, period_s", [(0.087, 0.85, 0.4), (0.10, 0.80, 0.6), (0.05, 0.5, 0.3)])
def test_the_target_energy_is_the_integrated_synchronized_step_of_that_duration(x0, z0, period_s):
    omega = math.sqrt(9.81 / z0)
    e = inv.synchronized_sagittal_energy(x0, omega, period_s)
    xdot = math.sqrt(2.0 * e + omega * omega * x0 * x0)
    (x_end, xdot_end), duration = _oracle_sagittal_step(omega, x0, 0.0, -x0, xdot)
    assert duration == pytest.approx(period_s, rel=1e-7)
    assert xdot_end == pytest.approx(xdot, rel=1e-7)  # symmetric: it ends as it began


@pytest.mark.parametrize("gain", [0.25, 0.5, 0.9])
def test_the_energy_feedback_turns_the_neutral_eigenvalue_1_into_1_minus_the_gain(gain):
    """Integrated steps with the mass a lean d(n) ahead of H: the error of E_x shrinks by 1 - gain each step."""
    x0, omega = 0.087, math.sqrt(9.81 / 0.85)
    target = inv.synchronized_sagittal_energy(x0, omega, 0.4)
    x, xdot = -x0, math.sqrt(2.0 * 1.6 * target + omega * omega * x0 * x0)  # 60 % too much energy
    errors = []
    for _ in range(6):
        e = 0.5 * xdot * xdot - 0.5 * omega * omega * x * x
        errors.append(e - target)
        d = inv.energy_feedback_offset(e, target, x0, omega, gain)
        (x, xdot), _ = _oracle_sagittal_step(omega, x0, d, x, xdot)
        x -= 2.0 * x0  # the next foot 2 x0 ahead of the last (x0 beyond H at impact)
    ratios = np.array(errors[1:]) / np.array(errors[:-1])
    np.testing.assert_allclose(ratios, 1.0 - gain, rtol=1e-6)
    e = 0.5 * xdot * xdot - 0.5 * omega * omega * x * x
    assert abs(e - target) < abs(errors[0]) * (1.0 - gain) ** 6 * 1.001


def test_zero_gain_keeps_the_energy_and_a_lean_d_adds_2_omega2_x0_d():
    x0, omega = 0.1, 3.5
    assert inv.energy_feedback_offset(0.3, 0.1, x0, omega, 0.0) == 0.0
    d = 0.004
    x, xdot = -x0 + d, 0.6
    e0 = 0.5 * xdot * xdot - 0.5 * omega * omega * x * x
    (x, xdot), _ = _oracle_sagittal_step(omega, x0, d, x, xdot)
    e1 = 0.5 * xdot * xdot - 0.5 * omega * omega * (x - 2.0 * x0) ** 2
    assert e1 - e0 == pytest.approx(inv.energy_per_offset(x0, omega) * d, rel=1e-7)


def test_bad_gaits_and_unreachable_steps_are_errors():
    with pytest.raises(ValueError, match="x0 > 0"):
        inv.InvariantGait(0.0, 0.1, 0.8)
    gait = inv.InvariantGait(0.10, 0.15, 0.80)
    with pytest.raises(ValueError, match="eq. 9"):
        inv.lambda_eq9(gait, 0.01)
    with pytest.raises(ValueError, match="falls back"):
        inv.step(gait, gait.start(0.05, -0.01))  # too slow to pass over the support point
    assert math.isfinite(inv.lambda_eq9(gait, 0.5))


def test_lip_sync_writes_the_walk_and_its_plot_and_says_when_it_does_not_synchronize(tmp_path):
    import json

    from sims.cli import main

    out = tmp_path / "sync"
    assert main(["lip-sync", "--steps", "25", "--out", str(out)]) == 0
    result = json.loads((out / "lip_sync.json").read_text())
    gait = inv.InvariantGait(0.10, 0.15, 0.80)
    assert result["status"] == "ok" and result["lambda_eq9"] == pytest.approx(inv.lambda_eq9(gait, 0.5), rel=1e-12)
    sync = [abs(s["sync_measure"]) for s in result["steps"]]
    assert sync[-1] < 1e-3 * sync[0]  # synchronized
    assert (out / "plots" / "lip_sync.png").stat().st_size > 10_000
    # y0 < x0: |lambda| > 1, L grows until a step falls back: status failed, exit 1, files written
    diverging = tmp_path / "diverging"
    assert main(["lip-sync", "--x0-m", "0.15", "--y0-m", "0.10", "--out", str(diverging)]) == 1
    result = json.loads((diverging / "lip_sync.json").read_text())
    assert result["status"] == "failed" and "falls back" in result["reason"]
    assert not result["self_synchronizing"] and abs(result["lambda_eq9"]) > 1.0
    assert main(["lip-sync", "--z0-m", "0", "--out", str(tmp_path / "bad")]) == 2
    assert not (tmp_path / "bad").exists()


def test_lip_sync_never_replaces_a_folder_of_the_users(tmp_path, capsys):
    from sims.cli import main

    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    assert main(["lip-sync", "--steps", "3", "--out", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not hold a drake-lipm lip-sync output" in err[0]
    assert (folder / "notes.txt").read_text() == "keep me" and sorted(p.name for p in folder.iterdir()) == ["notes.txt"]
    out = tmp_path / "sync"
    assert main(["lip-sync", "--steps", "3", "--out", str(out)]) == 0
    assert main(["lip-sync", "--steps", "4", "--out", str(out)]) == 0  # an earlier output is replaced
