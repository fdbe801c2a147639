"""Scenarios: YAML files in ``sims/scenarios/`` that fill the configuration tree, plus ``--set`` overrides."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_lipm.config import field_names, normalize_config
from drake_lipm.errors import ConfigError, UnknownScenarioError
from sims.settings import RunConfig, contact_approximation, validate_config

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A scenario as read from its YAML file."""

    name: str
    description: str
    goal: str
    config: dict
    robot_config: dict
    """Per-robot overrides: robot name -> partial configuration mapping."""
    runner: str = "walk"
    """``walk`` (the closed-loop simulation) or ``plan`` (a paper's gait plan reproduced, sims/plan.py)."""


def list_scenarios() -> list[str]:
    """Names of the scenarios."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(name: str) -> Scenario:
    """Read ``sims/scenarios/<name>.yaml``; raise :class:`UnknownScenarioError` for an unknown name."""
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.exists():
        raise UnknownScenarioError(f"unknown scenario {name!r} (known: {', '.join(list_scenarios())})")
    data = yaml.safe_load(path.read_text()) or {}
    return Scenario(
        name=name,
        description=str(data.get("description", "")),
        goal=str(data.get("goal", "")),
        config=data.get("config") or {},
        robot_config=data.get("robots") or {},
        runner=str(data.get("runner", "walk")),
    )


def parse_override(text: str) -> tuple[str, object]:
    """Split ``KEY=VALUE``; the value is parsed as a YAML scalar. Raises :class:`ConfigError`."""
    if "=" not in text:
        raise ConfigError(f"--set expects KEY=VALUE, got {text!r}")
    key, raw = text.split("=", 1)
    key = key.strip()
    if key not in field_names(RunConfig):
        raise ConfigError(f"unknown configuration key {key!r} (the keys: docs/configuration.md)", key=key)
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        raise ConfigError(f"cannot parse the value {raw!r} of {key}", key=key) from None
    if isinstance(value, (dict, list)):
        raise ConfigError(f"the value of {key} must be a scalar, got {raw!r}", key=key)
    return key, value


def _nest(key: str, value) -> dict:
    section, name = key.split(".", 1)
    return {section: {name: value}}


def _apply(config: RunConfig, mapping: dict, where: str) -> RunConfig:
    try:
        return yaml_load_typed(schema=RunConfig, data=yaml.safe_dump(mapping), defaults=config)
    except (RuntimeError, ValueError, TypeError) as err:
        message = str(err).strip().splitlines()[0]
        raise ConfigError(f"invalid configuration in {where}: {message}") from None


def resolve_config(scenario: Scenario, robot_name: str, overrides: list[str]) -> RunConfig:
    """Defaults, then the scenario's ``config``, its per-robot block, then each ``--set``; validated."""
    config = _apply(RunConfig(), scenario.config, f"scenario {scenario.name}")
    if robot_name in scenario.robot_config:
        config = _apply(config, scenario.robot_config[robot_name], f"scenario {scenario.name} for {robot_name}")
    for text in overrides:
        key, value = parse_override(text)
        expected = _field_type(key)
        if value is None and "Optional" not in expected:
            raise ConfigError(f"{key} needs a value", key=key)
        if isinstance(value, bool) and "bool" not in expected:
            raise ConfigError(f"invalid value {value!r} for {key}: expected {expected}", key=key)
        if "float" in expected and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if "str" in expected and not isinstance(value, str):
            raise ConfigError(f"invalid value {value!r} for {key}: expected a word", key=key)
        config = _apply(config, _nest(key, value), f"--set {text}")
    config = normalize_config(config)
    validate_config(config)
    # the default contact approximation depends on the controller: the run's files name the one used
    sim = dataclasses.replace(config.sim, contact_approximation=contact_approximation(config))
    return dataclasses.replace(config, sim=sim)


def _field_type(key: str) -> str:
    import typing

    section, name = key.split(".", 1)
    section_type = typing.get_type_hints(RunConfig)[section]
    return str(typing.get_type_hints(section_type)[name])
