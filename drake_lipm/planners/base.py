"""The interface every planner implements: one LeafSystem shape, picked by ``planner.kind``.

A planner reads the plant state and writes the references the controller tracks. Ports, by name:

* input ``state``: the plant's state [q; v] (``nq + nv``);
* output ``references``: the vector laid out in :mod:`drake_lipm.planners.references`, held in the
  planner's discrete state and updated every ``controller.period_s``;
* output ``footsteps``: the current list of :class:`~drake_lipm.lipm.footsteps.Footstep` (abstract).

What the run pipeline reads of a planner, besides the ports, is declared here and nothing else:
``duration_s``, ``steps_planned``, ``footsteps``, ``planned_final_yaw_rad``, ``failed_reason``,
``planned_max_com_acc_mps2`` (None when the planner plans no CoM trajectory ahead), ``config`` (the
configuration the planner actually uses, which the summary reports) and :meth:`Planner.report`
(what it adds to ``summary.json``). A new planner is one module with a subclass of :class:`Planner`
plus one line in :mod:`drake_lipm.planners.registry` (or a call of
:func:`~drake_lipm.planners.registry.register_planner`).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from drake_lipm.busy import BusyTime
from drake_lipm.config import PlanningConfig
from drake_lipm.lifetime import weak_callback
from drake_lipm.robot.description import RobotDescription


class RunStateBox:
    """A context's run state: a deep copy of the planner's initial one, made when the context first reads it.

    Drake copies an abstract state's value when the state is declared and whenever it makes a context; the box
    makes those copies share the initial state until :meth:`get`, so a walk's sampled plan is held twice (the
    planner's initial state and the running context's own), not three times. A box that has made its state
    deep-copies it with itself (``Context.Clone``).
    """

    __slots__ = ("initial", "state")

    def __init__(self, initial, state=None):
        self.initial = initial
        self.state = state

    def __deepcopy__(self, memo):
        return RunStateBox(self.initial, copy.deepcopy(self.state, memo) if self.state is not None else None)

    def get(self):
        """This context's run state (made from the initial one on the first call)."""
        if self.state is None:
            self.state = copy.deepcopy(self.initial)
        return self.state


@dataclasses.dataclass(kw_only=True)
class RunState:
    """Base of a planner's run state (:meth:`Planner.declare_run_state`): what every planner's run has."""

    failed_reason: str = ""
    """Why the planner could not go on ("" while it can)."""


class Planner(LeafSystem):
    """Base of every planner: the named ports, their accessors and the run pipeline's read-outs.

    Args:
        robot: The robot description.
        config: The run's configuration; a planner that changes a value for itself (the MPC turns the
            eq. 42 correction off) stores the changed copy in :attr:`config`.
    """

    kind = ""
    """The ``planner.kind`` this class is registered under."""
    initial_stances = 2
    """Footsteps at the head of :attr:`footsteps` that are stances at the start, not steps (both feet standing)."""
    foot_types = ("sole",)
    """The sidecar foot types (``feet.type``) this planner can walk: a ZMP planner needs soles to put its ZMP in."""

    def __init__(self, robot: RobotDescription, config: PlanningConfig):
        super().__init__()
        self.robot = robot
        self.config = config
        """The configuration this planner uses (reported in ``summary.json``)."""
        self._failed_reason = ""
        self.planned_max_com_acc_mps2: float | None = None
        """Largest horizontal CoM acceleration of the plan, m/s^2 (None: no CoM plan ahead)."""
        self.planned_final_yaw_rad = 0.0
        """Heading the walk should end on, rad (the summary's heading error is measured against it)."""
        self.settings = config.planner
        """The planner's own settings dataclass, resolved for this robot (``planner.*`` by default; the MPC's
        :class:`~drake_lipm.lipm.mpc_problem.MpcSettings`, the energy planner's ideal stepping)."""
        self._run_state_index = None
        self._last_run_state = None
        self.busy = BusyTime()
        """Wall time spent in the periodic update (the loop's breakdown)."""

    @classmethod
    def check_config(cls, config: PlanningConfig) -> None:
        """Raise :class:`~drake_lipm.errors.ConfigError` for a value this planner cannot work with."""

    def declare_ports(self, n_state: int, initial_references: np.ndarray, period_s: float, update) -> None:
        """Declare the ``state`` input, the ``references`` and ``footsteps`` outputs and the periodic update.

        Args:
            n_state: Size of the plant state [q; v].
            initial_references: The references before the first update.
            period_s: Update period in [s].
            update: ``update(context, discrete_state)`` writing the new references into discrete state 0.
        """
        self.state_input = self.DeclareVectorInputPort("state", n_state)
        """The ``state`` input port (kept for the 1 kHz update: no lookup by name)."""
        self._references_state = self.DeclareDiscreteState(np.asarray(initial_references, dtype=float))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self.busy.timed(update))
        self.DeclareStateOutputPort("references", self._references_state)
        self.DeclareAbstractOutputPort("footsteps", lambda: AbstractValue.Make([]), weak_callback(self._calc_footsteps))

    def declare_run_state(self, initial) -> None:
        """Keep the planner's changing state (``initial``, any deep-copyable object) in the Context.

        Each new context starts from a deep copy of ``initial`` (made when it is first read, :class:`RunStateBox`),
        so the same diagram simulated twice from fresh contexts gives the same results; :meth:`run_state`
        returns the context's copy, which the periodic update changes in place. ``initial`` itself is never
        changed by a run.
        """
        self._run_state_index = self.DeclareAbstractState(AbstractValue.Make(RunStateBox(initial)))
        self._last_run_state = initial

    def prepare(self, context) -> None:
        """Make ``context``'s run state now: its first update would, inside the simulation loop's timing."""
        if self._run_state_index is not None:
            self.run_state(context)

    def run_state(self, context):
        """The run state held by ``context`` (and, from now on, the one the read-outs report)."""
        state = context.get_abstract_state(self._run_state_index).get_value().get()
        self._last_run_state = state
        return state

    @property
    def failed_reason(self) -> str:
        """Set when the planner cannot go on (the run then ends ``failed`` with this reason).

        A planner with a run state keeps it there (``RunState.failed_reason``), so each context has its own.
        """
        state = self._last_run_state
        return state.failed_reason if state is not None else self._failed_reason

    @failed_reason.setter
    def failed_reason(self, value: str) -> None:
        if self._last_run_state is not None:
            self._last_run_state.failed_reason = value
        else:
            self._failed_reason = value

    @property
    def last_run_state(self):
        """The run state of the context this planner last updated (before any simulation: the initial one).

        The read-outs (``footsteps``, ``events``, ``pattern``, ...) report it: after a run, that run's.
        """
        return self._last_run_state

    def _calc_footsteps(self, context, output):
        if self._run_state_index is not None:
            self.run_state(context)  # the footsteps of this context's run
        output.set_value(list(self.footsteps))

    def get_state_input_port(self):
        """The plant state input ``state``."""
        return self.state_input

    def get_references_output_port(self):
        """The references output (:mod:`drake_lipm.planners.references`)."""
        return self.GetOutputPort("references")

    def get_footsteps_output_port(self):
        """The current footstep list (abstract)."""
        return self.GetOutputPort("footsteps")

    @property
    def footsteps(self) -> list:
        """Footsteps as currently planned (the two initial stances first)."""
        raise NotImplementedError

    @property
    def steps_planned(self) -> int:
        """Steps the robot is to take."""
        raise NotImplementedError

    @property
    def duration_s(self) -> float:
        """Length of the run the plan needs, standing phases included, s."""
        raise NotImplementedError

    def report(self) -> dict:
        """What this planner adds to ``summary.json`` (keys of docs/outputs.md)."""
        return {}

    def initial_positions(self):
        """The generalized positions the simulation starts from, or None for the robot's nominal posture."""
        return None

    MEMORY: tuple = ()
    """The names of what :meth:`section_memory` reports, in its order (none by default)."""

    def section_memory(self, context, yaw_rad: float) -> np.ndarray:
        """The numbers this planner carries from one step to the next, for a return map (none by default).

        A return map of the closed loop is a map of the plant's state and of what the controllers remember: a
        quantity decided at one impact and used after a later one (a step's torso pitch, a stored heading).
        ``yaw_rad``: the robot's heading now (a stored heading is given relative to it, so that the memory is
        as blind to the heading as the plant's section coordinates). Planners whose memory is a whole plan
        (placement, MPC) report none: their maps are of the plant's state with the plan held.
        """
        return np.zeros(0)

    def set_section_memory(self, context, values, yaw_rad: float) -> None:
        """Replace the memory :meth:`section_memory` reports in ``context``'s run state (a perturbed start)."""
        if len(values):
            raise NotImplementedError(f"{type(self).__name__} reports no section memory")

    @property
    def finished(self) -> bool:
        """True when the planner's walk is over before ``duration_s`` (the run then ends)."""
        return False
