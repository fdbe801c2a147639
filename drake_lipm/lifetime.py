"""Lifetime of Python systems in a pydrake diagram: what it takes for a finished run to be freed.

Measured with pydrake 1.51.1 (a loop that builds, simulates and drops a diagram, then
``gc.collect()``): every Python ``LeafSystem`` survived, and with it everything it refers to (its
own MultibodyPlant, buffers, recorded data; the whole diagram), for two reasons:

1. each system and each of its ports keeps a set of "reference-cycle peers"
   (``_pydrake_internal_ref_cycle_peers``) that the garbage collector cannot see through;
   :func:`release_diagram` drops those sets once the simulation is over;
2. an output port whose calc callback is a bound method holds the method, and so the system, from
   C++, where the collector cannot see it either; :func:`weak_callback` gives such a port a
   callback that refers to its system only weakly.

With both, a finished diagram is freed as soon as the caller drops it (``tests/test_lifetime.py``
checks that repeated runs leave no controller or plant behind, and that pydrake still needs both measures).
Keeping the planners' changing state in the Context (:meth:`drake_lipm.planners.base.Planner.declare_run_state`)
does not remove the need: the leak is of the Python systems themselves, whatever state they hold.
"""

from __future__ import annotations

import weakref

REF_CYCLE_PEERS = "_pydrake_internal_ref_cycle_peers"


def weak_callback(method):
    """A port callback calling the bound ``method`` without keeping its object alive."""
    ref = weakref.WeakMethod(method)

    def call(*args):
        return ref()(*args)

    return call


def release_diagram(diagram) -> None:
    """Drop the reference-cycle peers of ``diagram``, its systems and all their ports.

    Call it when the simulation is over. The Python objects stay usable for as long as the caller
    refers to them; the diagram should not be simulated again afterwards.
    """
    for system in [diagram, *diagram.GetSystems()]:
        ports = [system.get_input_port(i) for i in range(system.num_input_ports())]
        ports += [system.get_output_port(i) for i in range(system.num_output_ports())]
        for obj in [system, *ports]:
            getattr(obj, "__dict__", {}).pop(REF_CYCLE_PEERS, None)
