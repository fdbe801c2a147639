"""The planner interface and registry: kinds, a user's planner run through the CLI, the deprecated key."""

import copy
import json
import math
import warnings

import numpy as np
import pytest

from drake_lipm.config import normalize_config
from drake_lipm.errors import ConfigError, DeprecatedKeyWarning
from drake_lipm.lipm.footsteps import Footstep
from drake_lipm.planners import references
from drake_lipm.planners.base import Planner
from drake_lipm.planners.registry import planner_class, planner_kinds, register_planner, unregister_planner
from drake_lipm.robot.description import make_model_plant, nominal_positions
from sims.settings import RunConfig, validate_config


class StandStill(Planner):
    """A tiny planner: both feet down, the CoM held where the nominal posture puts it."""

    kind = "stand_still"

    def __init__(self, robot, config):
        super().__init__(robot, config)
        plant, model = make_model_plant(robot)
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, nominal_positions(plant, model, robot))
        r, s = references.empty(), references.SLICES
        com = plant.CalcCenterOfMassPositionInWorld(context)
        r[s["com"]] = com
        r[s["zmp"]] = com[:2]
        self._footsteps = []
        for i, (side, foot) in enumerate(robot.feet.items()):
            p = plant.GetFrameByName(foot.sole_frame, model).CalcPoseInWorld(context).translation()
            r[s[f"{side}_stance"]] = 1.0
            r[s[f"{side}_pos"]] = p
            self._footsteps.append(Footstep(i, side, float(p[0]), float(p[1]), 0.0, None, None))
        r[s["left_load_share"]] = 0.5
        self.declare_ports(plant.num_positions() + plant.num_velocities(), r, config.controller.period_s, self._hold)

    def _hold(self, context, discrete_state):
        """The references never change."""

    @property
    def footsteps(self):
        return self._footsteps

    @property
    def steps_planned(self):
        return 0

    @property
    def duration_s(self):
        return 1.0

    def report(self):
        return {"stand_still_planner": True}


@pytest.fixture
def stand_still_kind():
    register_planner("stand_still", StandStill)
    yield "stand_still"
    unregister_planner("stand_still")


def test_the_three_planners_are_registered_under_their_kinds():
    assert planner_kinds()[:3] == ("placement", "mpc", "energy")
    for kind in planner_kinds():
        assert planner_class(kind).kind == kind


def test_an_unknown_planner_kind_is_a_config_error_naming_the_known_ones():
    config = RunConfig()
    config.planner.kind = "mpx"
    with pytest.raises(ConfigError, match="placement, mpc, energy") as err:
        validate_config(config)
    assert err.value.key == "planner.kind"


def test_a_registered_planner_runs_through_the_cli_and_the_robot_stands_on_its_references(
    stand_still_kind, tmp_path, capsys
):
    from sims.cli import main

    out = tmp_path / "run"
    args = ["run", "stand", "--set", f"planner.kind={stand_still_kind}", "--set", "controller.kind=wbc"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["config"]["planner"]["kind"] == "stand_still"
    assert summary["stand_still_planner"] is True  # the planner's report() reached the summary
    assert summary["qp_failures"] == 0
    assert summary["max_slip_m"] < 1e-4  # the whole-body QP held both feet on this planner's references
    assert np.hypot(*np.subtract(summary["final_com_xy_m"], summary["start_com_xy_m"])) < 0.005


def test_the_deprecated_exchange_key_becomes_the_energy_planner_with_a_warning():
    config = RunConfig()
    config.gait.exchange = "energy"
    with pytest.warns(DeprecatedKeyWarning, match="planner.kind=energy"):
        normalized = normalize_config(config)
    assert normalized.planner.kind == "energy"
    assert normalized.gait.exchange is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert normalize_config(RunConfig()) == RunConfig()  # nothing to do, nothing said


def test_the_cli_prints_the_deprecation_as_one_line_and_runs_the_energy_planner(tmp_path):
    from test_cli import cli

    res = cli(
        "run",
        "stepping",
        "--robot",
        "meltran_v",
        "--set",
        "gait.exchange=energy",
        "--set",
        "gait.steps=0",
        "--set",
        "sim.duration_s=0.2",
        "--quiet",
        "--out",
        str(tmp_path / "run"),
    )
    assert res.returncode == 0, res.stderr
    warning_lines = [line for line in res.stderr.splitlines() if "deprecated" in line]
    assert warning_lines == [warning_lines[0]] and warning_lines[0].startswith("warning: gait.exchange=energy")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["config"]["planner"]["kind"] == "energy"


@pytest.mark.parametrize(
    "robot_name,overrides,duration_s",
    [
        ("kajita_humanoid", ["gait.steps=3"], 1.3),  # placement: two lift-offs with eq. 42 replans
        ("kajita_humanoid", ["gait.steps=3", "planner.kind=mpc"], 1.3),  # MPC solves and moved footholds
        ("meltran_v", ["gait.steps=2", "planner.kind=energy"], 1.6),  # state-triggered exchanges
    ],
    ids=["placement", "mpc", "energy"],
)
def test_the_same_diagram_simulated_twice_from_fresh_contexts_gives_identical_results(
    robot_name, overrides, duration_s
):
    from pydrake.systems.analysis import Simulator

    from drake_lipm.robot.description import load_robot
    from sims.diagram import build_simulation
    from sims.run import _make_controller, _make_logger
    from sims.scenarios import load_scenario, resolve_config

    robot = load_robot(robot_name)
    config = resolve_config(load_scenario("forward"), robot_name, overrides)
    sim = build_simulation(robot, config, _make_controller(robot, config), _make_logger(robot, config))
    initial = sim.planner.last_run_state
    before = copy.deepcopy(initial)
    runs = []
    for _ in range(2):
        simulator = Simulator(sim.diagram)  # a fresh context each time: the planner's state is the context's
        plant_context = sim.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        sim.plant.SetPositions(plant_context, sim.model, sim.q0)
        simulator.AdvanceTo(duration_s)
        runs.append((sim.plant.GetPositionsAndVelocities(plant_context).copy(), list(sim.planner.events)))
    (x1, events1), (x2, events2) = runs
    assert len(events1) >= 2  # the planner did change its state: lift-offs (and touchdowns) happened
    assert events1 == events2
    np.testing.assert_array_equal(x1, x2)
    assert sim.planner.last_run_state is not initial and _same(initial, before)  # runs never touch the initial state
    sim.release()


def _same(a, b) -> bool:
    """Deep equality of run states (dataclasses and objects by their attributes, arrays exactly, NaN equal)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    if hasattr(a, "__dict__") and not callable(a):
        return _same(vars(a), vars(b))
    return a == b


def test_a_cloned_context_keeps_its_own_run_state():
    from pydrake.systems.analysis import Simulator

    from drake_lipm.robot.description import load_robot
    from sims.diagram import build_simulation
    from sims.run import _make_controller, _make_logger
    from sims.scenarios import load_scenario, resolve_config

    robot = load_robot("kajita_humanoid")
    config = resolve_config(load_scenario("forward"), robot.name, ["gait.steps=3"])
    sim = build_simulation(robot, config, _make_controller(robot, config), _make_logger(robot, config))
    simulator = Simulator(sim.diagram)
    root = simulator.get_mutable_context()
    sim.plant.SetPositions(sim.plant.GetMyMutableContextFromRoot(root), sim.model, sim.q0)
    simulator.AdvanceTo(0.9)
    clone = root.Clone()
    state = sim.planner.run_state(sim.planner.GetMyContextFromRoot(clone))
    kept = copy.deepcopy(state)
    simulator.AdvanceTo(1.6)  # a lift-off and its replan in the original context
    original = sim.planner.run_state(sim.planner.GetMyContextFromRoot(root))
    assert original is not state and len(original.events) > len(kept.events)
    assert _same(state, kept)  # the clone's state did not move with the original's
    sim.release()


def test_each_planner_exposes_the_settings_it_was_built_from():
    from drake_lipm.config import PlannerConfig
    from drake_lipm.lipm.mpc_problem import MpcSettings
    from drake_lipm.lipm.stepping import SteppingTiming
    from drake_lipm.planners.registry import make_planner
    from drake_lipm.robot.description import load_robot
    from sims.scenarios import load_scenario, resolve_config

    expected = {"placement": PlannerConfig, "mpc": MpcSettings, "energy": SteppingTiming}
    robot = load_robot("meltran_v")
    for kind, kind_type in expected.items():
        config = resolve_config(load_scenario("forward"), "meltran_v", [f"planner.kind={kind}", "gait.steps=2"])
        planner = make_planner(robot, config)
        assert isinstance(planner.settings, kind_type)
    mpc = make_planner(robot, resolve_config(load_scenario("push"), "meltran_v", []))
    # the MPC's footstep box scales with the robot (a quarter of its nominal CoM height), not the humanoid's 0.1 m
    assert mpc.settings.step_box_m == pytest.approx(0.25 * robot.nominal_com_height_m)
    assert mpc.settings.lateral_min_m == pytest.approx(2.0 / 3.0 * robot.nominal_step_width_m)
