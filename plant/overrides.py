"""Scenario overrides by dotted key, for programs (campaigns, tests, notebooks).

``with_overrides(s, {"film.solar_absorptivity": 0.2, "sensors.dp_pa.noise_std": 1.0})``
returns a new :class:`~plant.scenario.Scenario`. The input values of ``s`` are
written back to the loader's raw form (:func:`scenario_to_dict`), the keys are
replaced there, and the result goes through :func:`scenario_from_dict` again:
one set of validation rules for files and programs, and the derived values
(hull volume, m_air(0), ...) are recomputed rather than copied stale.  An
unknown key, a derived key or a bad value is a one-line :class:`ScenarioError`.
"""
from __future__ import annotations

import copy
from dataclasses import fields
from typing import Any, Dict, Mapping

from plant.scenario import _SCHEMA, _SENSOR_KEYS, _TOP_KEYS, Scenario, ScenarioError, scenario_from_dict
from plant.state import SENSOR_NAMES


def scenario_to_dict(s: Scenario) -> Dict[str, Any]:
    """The loader's raw form of ``s``: ``scenario_from_dict(scenario_to_dict(s))`` flies identically."""
    raw: Dict[str, Any] = {key: getattr(s, key) for key in _TOP_KEYS}
    for section, schema in _SCHEMA.items():
        obj = getattr(s, section)
        raw[section] = {key: getattr(obj, key) for key in schema}
    if raw["masses"].get("helium_kg") is None or getattr(s.masses, "helium_given", True) is False:
        raw["masses"].pop("helium_kg", None)  # eq 9 decides m_He, as in the file
    raw["sensors"] = {name: {key: getattr(spec, key) for key in _SENSOR_KEYS} for name, spec in s.sensors.items()}
    extra = getattr(s, "faults", None)  # list-of-tables sections the loader may accept
    if extra:
        raw["faults"] = [_as_table(f) for f in extra]
    return raw


def _as_table(entry: Any) -> Any:
    if isinstance(entry, Mapping):
        return dict(entry)
    if hasattr(entry, "__dataclass_fields__"):
        return {f.name: getattr(entry, f.name) for f in fields(entry)}
    return entry


def override_keys() -> tuple[str, ...]:
    """Every dotted key :func:`with_overrides` accepts (sensor keys for every sensor channel)."""
    keys = list(_TOP_KEYS)
    keys += [f"{section}.{key}" for section, schema in _SCHEMA.items() for key in schema]
    keys += [f"sensors.{name}.{key}" for name in SENSOR_NAMES for key in _SENSOR_KEYS]
    return tuple(keys)


def check_key(key: str) -> None:
    """Raise a one-line ScenarioError unless ``key`` is an input key of the scenario."""
    if not isinstance(key, str):  # a mapping from a program may have any key (1, None, a tuple)
        raise ScenarioError(f"scenario key {key!r} is not valid; allowed a dotted key string such as "
                            "'film.solar_absorptivity'")
    if key == "faults":
        return
    parts = key.split(".")
    if len(parts) == 1 and key in _TOP_KEYS:
        return
    if len(parts) == 2 and parts[0] in _SCHEMA and parts[1] in _SCHEMA[parts[0]]:
        return
    if len(parts) == 3 and parts[0] == "sensors" and parts[1] in SENSOR_NAMES and parts[2] in _SENSOR_KEYS:
        return
    section = parts[0]
    if section in _SCHEMA:
        allowed = ", ".join(f"{section}.{k}" for k in _SCHEMA[section])
    elif section == "sensors":
        allowed = f"sensors.<{'|'.join(SENSOR_NAMES)}>.<{'|'.join(_SENSOR_KEYS)}>"
    else:
        allowed = "sections " + ", ".join(list(_TOP_KEYS) + list(_SCHEMA) + ["sensors"])
    raise ScenarioError(f"unknown scenario key {key!r}; allowed {allowed}")


def with_overrides(s: Scenario, overrides: Mapping[str, Any], label: str | None = None) -> Scenario:
    """A validated copy of ``s`` with each dotted key replaced; ``faults`` replaces the fault list."""
    if not overrides:
        return s
    raw = copy.deepcopy(scenario_to_dict(s))
    for key, value in overrides.items():
        check_key(key)
        parts = key.split(".")
        if len(parts) == 1:
            raw[key] = value
        elif len(parts) == 2:
            raw[parts[0]][parts[1]] = value
        else:
            raw["sensors"].setdefault(parts[1], {})[parts[2]] = value
    return scenario_from_dict(raw, label or f"{s.path or s.name} (overridden)")
