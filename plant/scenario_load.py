"""Loading a scenario: TOML (or a dict) in, a validated :class:`plant.scenario.Scenario` out.

Every key is checked against the schema of :mod:`plant.scenario` (type, range, required); the first
problem is ONE line naming the file, the key, the value and what is allowed. A file that is not a
regular file, is over ``MAX_SCENARIO_BYTES``, is not UTF-8 or is nested too deeply is refused the same
way. A :class:`Scenario` object built in memory (``dataclasses.replace``) is held to the same rules by
:func:`check_scenario`: its input values go back to this raw form and through :func:`scenario_from_dict`.
``plant.scenario`` re-exports :func:`load_scenario`, :func:`scenario_from_dict` and :func:`check_scenario`.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import fields, replace
from datetime import datetime
from pathlib import Path
from typing import Any, Dict, Union

from plant.gas import GasProperties
from plant.scenario import (_REQ, _SCHEMA, _SENSOR_KEYS, _TOP_KEYS, DEFAULT_SCENARIO_PATH, AtmosphereConfig,
                            Dynamics, Film, HeatTransfer, Hull, Initial, Masses, Membrane, ModelConfig, Scenario,
                            ScenarioError, SensorSpec, Site, SunConfig, Thrust, Valve)
from plant.state import SENSOR_NAMES
from plant.sun import VALID_TEXT, in_valid_range
from plant.tomlfile import TomlFileError, read_toml


def _fail(path: str, msg: str) -> ScenarioError:
    return ScenarioError(f"{path}: {msg}".replace("\n", " "))


def _range_text(spec: tuple) -> str:
    typ, lo, hi, _ = spec
    if typ is str:
        return "one of " + "|".join(lo) if lo else "any string"
    if typ is datetime:
        return f"an ISO-8601 date-time with UTC offset, {VALID_TEXT} (the sun model's range)"
    return f"{typ.__name__} in [{lo:g}, {hi:g}]"


def _check(path: str, key: str, value: Any, spec: tuple) -> Any:
    typ, lo, hi, _ = spec
    if typ is datetime:
        if isinstance(value, str):
            try:
                value = datetime.fromisoformat(value)
            except ValueError:
                raise _fail(path, f"{key} = {value!r} is not valid; allowed {_range_text(spec)}") from None
        if not isinstance(value, datetime) or value.tzinfo is None:
            raise _fail(path, f"{key} = {value!r} is not valid; allowed {_range_text(spec)}")
        if not in_valid_range(value):
            raise _fail(path, f"{key} = {value.isoformat()} is out of range; allowed {_range_text(spec)}")
        return value
    if typ is str:
        if not isinstance(value, str) or (lo is not None and value not in lo):
            raise _fail(path, f"{key} = {value!r} is not valid; allowed {_range_text(spec)}")
        return value
    # numbers' ABCs: NumPy scalars (a value drawn by a program) count as the Python number they stand for
    ok_type = isinstance(value, numbers.Integral) if typ is int else isinstance(value, numbers.Real)
    if isinstance(value, bool) or not ok_type:
        raise _fail(path, f"{key} = {value!r} has the wrong type ({type(value).__name__}); "
                          f"allowed {_range_text(spec)}")
    if not (lo <= value <= hi) or (typ is float and not math.isfinite(value)):
        raise _fail(path, f"{key} = {value!r} is out of range; allowed {_range_text(spec)}")
    return typ(value)


def _section(path: str, name: str, raw: Any, schema: Dict[str, tuple]) -> Dict[str, Any]:
    prefix = f"{name}." if name else ""
    if not isinstance(raw, dict):
        raise _fail(path, f"{name} = {raw!r} must be a table; allowed keys {', '.join(schema)}")
    for key, value in raw.items():
        if key not in schema:
            raise _fail(path, f"unknown key {prefix}{key} = {value!r}; allowed keys {', '.join(schema)}")
    out = {}
    for key, spec in schema.items():
        if key in raw:
            out[key] = _check(path, prefix + key, raw[key], spec)
        elif spec[3] is _REQ:
            raise _fail(path, f"missing key {prefix}{key} (value: none); allowed {_range_text(spec)}")
        else:
            out[key] = spec[3]
    return out


#: Real scenarios are a few kB; the cap only stops a device such as /dev/zero or a huge file eating memory.
MAX_SCENARIO_BYTES = 16 << 20


def load_scenario(path: Union[str, Path, None] = None) -> Scenario:
    """Load and validate a scenario TOML file (None -> plant/scenarios/default.toml)."""
    p = Path(path) if path is not None else DEFAULT_SCENARIO_PATH
    try:
        raw = read_toml(p, MAX_SCENARIO_BYTES)
    except TomlFileError as exc:
        raise _fail(str(p), f"{exc}; allowed a readable UTF-8 TOML scenario file") from None
    return scenario_from_dict(raw, str(p))


def scenario_from_dict(raw: Dict[str, Any], path: str = "<dict>") -> Scenario:
    allowed = list(_TOP_KEYS) + list(_SCHEMA) + ["sensors", "faults"]
    for key, value in raw.items():
        if key not in allowed:
            raise _fail(path, f"unknown key {key} = {value!r}; allowed keys {', '.join(allowed)}")
    top = _section(path, "", {k: v for k, v in raw.items() if k in _TOP_KEYS}, _TOP_KEYS)
    s = {name: _section(path, name, raw.get(name, {}), spec) for name, spec in _SCHEMA.items()}
    sensors_raw = raw.get("sensors", {})
    if not isinstance(sensors_raw, dict):
        raise _fail(path, f"sensors = {sensors_raw!r} must be a table; allowed keys {', '.join(SENSOR_NAMES)}")
    sensors = {}
    for name, spec in sensors_raw.items():
        if name not in SENSOR_NAMES:
            raise _fail(path, f"unknown key sensors.{name} = {spec!r}; allowed keys {', '.join(SENSOR_NAMES)}")
        sensors[name] = SensorSpec(**_section(path, f"sensors.{name}", spec, _SENSOR_KEYS))
    from plant.faults import FaultError, parse_faults

    try:
        faults = parse_faults(raw.get("faults", []))
    except FaultError as exc:
        raise _fail(path, str(exc)) from None
    sc = _build(path, top, s, sensors)
    return replace(sc, faults=faults) if faults else sc


#: section -> the record it is built into (as _build does)
_RECORDS = {"site": Site, "hull": Hull, "masses": Masses, "gas": GasProperties, "film": Film,
            "heat_transfer": HeatTransfer, "sun": SunConfig, "valve": Valve, "thrust": Thrust,
            "atmosphere": AtmosphereConfig, "membrane": Membrane, "initial": Initial, "dynamics": Dynamics,
            "model": ModelConfig}


def check_scenario(s: Scenario, label: str | None = None) -> Scenario:
    """``s`` validated with the rules of a file: a Scenario object may have been built or changed in memory
    (``dataclasses.replace``) past every check. Its input values are written back to the loader's raw form
    and go through :func:`scenario_from_dict`; the first problem is the same one-line ScenarioError, named
    ``label`` (default: the scenario's path or name). Returns the rebuilt scenario, equal to ``s`` when
    ``s`` was valid (its ``path`` kept)."""
    if not isinstance(s, Scenario):
        raise _fail(label or "<scenario>", f"{s!r} is not a plant.Scenario")
    path = s.path if s.path is None or isinstance(s.path, str) else None
    where = label or f"{path or s.name!s} (Scenario object)"
    sc = scenario_from_dict(_raw_form(s), where)
    return replace(sc, path=path)


def _raw_form(s: Scenario) -> Dict[str, Any]:
    """The raw (file) form of ``s``'s input values. A part that is not the record it should be is passed on
    as it is, for :func:`scenario_from_dict` to refuse with its own message."""
    raw: Dict[str, Any] = {key: getattr(s, key) for key in _TOP_KEYS}
    for section, schema in _SCHEMA.items():
        obj = getattr(s, section)
        raw[section] = {key: getattr(obj, key) for key in schema} if isinstance(obj, _RECORDS[section]) else obj
    if isinstance(raw["masses"], dict) and raw["masses"].get("helium_kg") is None:
        del raw["masses"]["helium_kg"]  # eq 9 decides m_He, as in a file without the key
    sensors = s.sensors
    if isinstance(sensors, dict):
        sensors = {name: ({key: getattr(spec, key) for key in _SENSOR_KEYS} if isinstance(spec, SensorSpec)
                          else spec) for name, spec in sensors.items()}
    raw["sensors"] = sensors
    faults = s.faults
    if isinstance(faults, (tuple, list)):
        from plant.faults import FaultSpec

        faults = [{f.name: getattr(entry, f.name) for f in fields(FaultSpec)} if isinstance(entry, FaultSpec)
                  else entry for entry in faults]
    raw["faults"] = faults
    return raw


def _build(path: str, top: dict, s: dict, sensors: dict) -> Scenario:
    if s["thrust"]["min_n"] > s["thrust"]["max_n"]:
        raise _fail(path, f"thrust.min_n = {s['thrust']['min_n']!r} exceeds thrust.max_n; "
                          f"allowed min_n <= max_n = {s['thrust']['max_n']:g}")
    sc = Scenario(
        name=top["name"], description=top["description"], path=path, site=Site(**s["site"]),
        hull=Hull(**s["hull"]), masses=Masses(**s["masses"]), gas=GasProperties(**s["gas"]), film=Film(**s["film"]),
        heat_transfer=HeatTransfer(**s["heat_transfer"]), sun=SunConfig(**s["sun"]), valve=Valve(**s["valve"]),
        thrust=Thrust(**s["thrust"]), atmosphere=AtmosphereConfig(**s["atmosphere"]),
        membrane=Membrane(**s["membrane"]), initial=Initial(**s["initial"]), dynamics=Dynamics(**s["dynamics"]),
        sensors=sensors, model=ModelConfig(**s["model"]))
    he = sc.helium_kg
    if he <= 0.0:
        raise _fail(path, f"masses.helium_kg = {he:.6g} (from eq 9) is not positive; "
                          "allowed a structure mass the hull can lift")
    air0 = sc.air_initial_kg
    if air0 <= 0.0:
        raise _fail(path, f"masses.helium_kg = {he:.6g} fills the hull at launch (eq 10 gives "
                          f"m_air(0) = {air0:.4g} kg); allowed m_He < (P0+dP0) V / (R_He T0)")
    return sc
