"""A finished run is freed: sweeping parameters in one process must not keep every run's diagram.

pydrake 1.51 keeps Python systems alive through references the garbage collector cannot see
(``drake_lipm.lifetime``); these tests drop a run and check, through weak references, that its
controller, planner and plants are gone after one collection.
"""

import gc
import weakref

import pytest
from pydrake.all import AbstractValue, DiagramBuilder, LeafSystem, Simulator

from drake_lipm.lifetime import release_diagram, weak_callback
from sims.run import run_scenario


class _Source(LeafSystem):
    def __init__(self, weak: bool):
        super().__init__()
        calc = weak_callback(self._calc) if weak else self._calc
        self.DeclareAbstractOutputPort("y", lambda: AbstractValue.Make(0.0), calc)

    def _calc(self, context, output):
        output.set_value(context.get_time())


def _survives(weak: bool, release: bool) -> bool:
    builder = DiagramBuilder()
    source = builder.AddSystem(_Source(weak))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.01)
    assert source.get_output_port().Eval(source.GetMyContextFromRoot(simulator.get_context())) == 0.01
    if release:
        release_diagram(diagram)
    ref = weakref.ref(source)
    del builder, source, diagram, simulator
    gc.collect()
    return ref() is not None


def test_the_leak_is_real_and_both_measures_are_needed():
    # The oracle is pydrake itself: without the measures the system outlives its diagram.
    assert _survives(weak=False, release=False)
    assert _survives(weak=True, release=False)
    assert _survives(weak=False, release=True)
    assert not _survives(weak=True, release=True)


@pytest.mark.parametrize(
    "scenario, robot, overrides",
    [
        ("forward", "kajita_humanoid", ["gait.steps=1"]),
        ("push", "kajita_humanoid", ["gait.steps=1", "push.start_s=0.3", "push.duration_s=0.05"]),
        ("forward", "kajita_humanoid", ["gait.steps=1", "planner.kind=mpc"]),
    ],
)
def test_a_finished_run_is_freed_when_dropped(tmp_path, scenario, robot, overrides):
    result = run_scenario(scenario, robot, tmp_path / "run", overrides, quiet=True)
    assert result.summary["status"] == "ok"
    controller, planner = weakref.ref(result.controller), weakref.ref(result.planner)
    plant = weakref.ref(result.controller._model.plant)  # the controller's own model
    assert result.controller.last_problem is not None  # still usable while referenced
    del result
    gc.collect()
    assert controller() is None and planner() is None and plant() is None
