"""Walking-pattern generators: Drake LeafSystems behind one interface.

The interface is :mod:`.base`; ``planner.kind`` picks a planner from :mod:`.registry`. The parts the
planners share: the references layout, the walking pattern, touchdown detection and swing curves.
"""
