"""The planners by ``planner.kind``: one line per planner, imported only when a run asks for it.

A user's planner is registered with :func:`register_planner` (a class, or ``"module:Class"``) and is
then a valid ``planner.kind`` for the configuration, the CLI and the run pipeline.
"""

from __future__ import annotations

import importlib

from drake_lipm.errors import ConfigError

_PLANNERS: dict = {
    "placement": "drake_lipm.planners.placement:PlacementPlanner",
    "mpc": "drake_lipm.planners.mpc:MpcPlanner",
    "energy": "drake_lipm.planners.energy:EnergyStepPlanner",
    "invariant": "drake_lipm.planners.invariant:InvariantPlanner",
    "alip": "drake_lipm.planners.alip:AlipPlanner",
}


def register_planner(kind: str, planner) -> None:
    """Make ``planner`` (a :class:`~drake_lipm.planners.base.Planner` subclass or ``"module:Class"``) ``kind``."""
    if not kind or not isinstance(kind, str):
        raise ConfigError(f"a planner kind must be a non-empty word, got {kind!r}")
    _PLANNERS[kind] = planner


def unregister_planner(kind: str) -> None:
    """Remove a planner registered with :func:`register_planner`."""
    _PLANNERS.pop(kind, None)


def planner_kinds() -> tuple:
    """The registered kinds, in registration order."""
    return tuple(_PLANNERS)


def planner_class(kind: str) -> type:
    """The planner class of ``kind``; :class:`~drake_lipm.errors.ConfigError` for an unknown kind."""
    if kind not in _PLANNERS:
        raise ConfigError(
            f"invalid value {kind!r} for planner.kind: must be one of {', '.join(_PLANNERS)}", key="planner.kind"
        )
    entry = _PLANNERS[kind]
    if isinstance(entry, str):
        module, name = entry.split(":")
        entry = getattr(importlib.import_module(module), name)
        _PLANNERS[kind] = entry
    return entry


def make_planner(robot, config):
    """The planner of ``config.planner.kind`` for ``robot``, named ``planner``."""
    cls = planner_class(config.planner.kind)
    if robot.foot_type not in cls.foot_types:
        walks = " or ".join(sorted(k for k in planner_kinds() if robot.foot_type in planner_class(k).foot_types))
        raise ConfigError(
            f"invalid value {config.planner.kind!r} for planner.kind: {robot.name} has {robot.foot_type} feet, "
            f"which it cannot walk (it walks {' or '.join(cls.foot_types)} feet); use {walks or 'another robot'}",
            key="planner.kind",
        )
    planner = cls(robot, config)
    planner.set_name("planner")
    return planner
