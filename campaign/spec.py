"""The campaign file: a validated TOML description of many flights.

Top-level keys (all optional except ``name``)::

    name, description
    scenario = "default"        # default | paper | a scenario TOML path (relative to this file)
    seed = 0                    # sampler and per-flight sensor-noise seeds derive from it
    samples = 16                # flights (random, lhs); base count N for sobol (N (d + 2) flights); at most
                                # MAX_FLIGHTS flights, and above WARN_FLIGHTS size_note says what they cost
    sampler = "lhs"             # random | lhs | sobol
    vehicle_config = "nominal"  # nominal: the firmware's vehicle constants come from the base scenario
                                # (the crew does not know the drawn truth); drawn: from the flown scenario
    max_sim_s = 43200.0         # stop a flight that never settles
    track_period_s = 60.0       # decimated time series kept per flight (sim s)
    control_rate_hz, plant_dt_s # as the airship-sitl options (default: theirs)
    [overrides]                 # fixed scenario keys for every flight, dotted: "membrane.rows" = 8
    [params]                    # fixed firmware parameters: ASC_CEIL_M = 3000 (judged together with the
                                # vehicle constants, as the SITL sets them: THR_MIN_N <= THR_MAX_N on the result)
    [success]                   # ceiling_within_h, dp_band_pa = [lo, hi] (after the first 10 min), no_abort,
                                # climb_error_max_mps (after the first 10 min); each optional
    [[inputs]]                  # key = "film.solar_absorptivity" (scenario) or param = "VALVE_CD",
                                # name (optional), dist + its keys (campaign.distributions)
    [[faults]]                  # name, probability, entry = {...} (one scenario [[faults]] table) and/or
                                # params = {NAME = value}: applied to a flight when its draw < probability

Every error is one line naming the file and the key.
"""

from __future__ import annotations

import hashlib
import json
import math
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from campaign.distributions import Distribution, DistributionError, parse_distribution
from campaign.records import (WARN_FLIGHTS, CampaignError, CampaignSpec, Draw, FaultDraw, Input, Success, _plain,
                              size_note)
from campaign.sampling import SAMPLERS, rows_for
from firmware_sim.inproc_plant import vehicle_config as _vehicle_config
from firmware_sim.params import PARAM_ORDER, ParamTable, default_table
from plant import DEFAULT_SCENARIO_PATH, PAPER_SCENARIO_PATH, Scenario, ScenarioError, load_scenario
from plant.overrides import check_key, scenario_to_dict, with_overrides
from plant.tomlfile import TomlFileError, read_toml

EXAMPLES_DIR = Path(__file__).resolve().parent / "examples"
FORMAT_VERSION = 1
_TOP = ("name", "description", "scenario", "seed", "samples", "sampler", "vehicle_config", "max_sim_s",
        "track_period_s", "control_rate_hz", "plant_dt_s", "overrides", "params", "success", "inputs", "faults")
_SUCCESS = ("ceiling_within_h", "dp_band_pa", "no_abort", "climb_error_max_mps")
#: campaign files are a few kB; the cap stops a huge file eating memory before it is parsed
MAX_CAMPAIGN_BYTES = 16 << 20
#: flights of one campaign (samples, times inputs + faults + 2 for sobol): a resumed run reads every row back
MAX_FLIGHTS = 1_000_000


def _fail(src: str, msg: str) -> CampaignError:
    return CampaignError(f"{src}: {msg}".replace("\n", " "))


def resolve(name_or_path: str | Path) -> Path:
    """A campaign file path, or a built-in example by name (``quick``, ``paper-claims``)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    if p.exists():  # a folder, a device such as /dev/zero, a FIFO: reading it would fail or never end
        raise CampaignError(f"{name_or_path}: not a regular file; allowed a campaign TOML file")
    ex = EXAMPLES_DIR / f"{name_or_path}.toml"
    if ex.is_file():
        return ex
    names = ", ".join(sorted(f.stem for f in EXAMPLES_DIR.glob("*.toml")))
    raise CampaignError(f"{name_or_path}: no such campaign file and no built-in example of that name; "
                        f"built-in: {names}")


def load_campaign(name_or_path: str | Path) -> CampaignSpec:
    path = resolve(name_or_path)
    src = str(path)
    try:
        raw = read_toml(path, MAX_CAMPAIGN_BYTES)
    except TomlFileError as exc:
        raise _fail(src, f"{exc}; not a campaign file") from None
    return campaign_from_dict(raw, src, path.parent)


#: The longest plant frame the firmware's checks accept (its plausibility monitor integrates the commanded
#: valve flow over at most 1 s steps; the SITL refuses more, and PLS_TJUMP_S / SENS_TIMEOUT_S may cap it lower).
PLANT_DT_MAX_S = 1.0


def _track_period_s(src: str, raw: dict) -> float:
    """0 (no track) or at least the plant frame period: a track entry needs a new frame."""
    track = _get(src, raw, "track_period_s", float, 60.0, 0.0, 86400.0)
    plant_dt = raw.get("plant_dt_s")
    frame = plant_dt if isinstance(plant_dt, (int, float)) and not isinstance(plant_dt, bool) else 1e-3
    if 0.0 < track < frame:
        raise _fail(src, f"track_period_s = {track!r} is shorter than the plant frame period ({frame:g} s); "
                         "allowed 0 (no track) or at least the frame period")
    return track


def _get(src: str, raw: dict, key: str, typ, default, lo=None, hi=None):
    v = raw.get(key, default)
    if v is None:
        return None
    if typ is str:
        if not isinstance(v, str) or (lo is not None and v not in lo):
            allowed = "|".join(lo) if lo is not None else "a string"
            raise _fail(src, f"{key} = {v!r} is not valid; allowed {allowed}")
        return v
    ok = isinstance(v, int) if typ is int else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or (typ is float and not math.isfinite(v)):
        raise _fail(src, f"{key} = {v!r} has the wrong type; allowed {typ.__name__} in [{lo:g}, {hi:g}]")
    if not lo <= v <= hi:
        raise _fail(src, f"{key} = {v!r} is out of range; allowed {typ.__name__} in [{lo:g}, {hi:g}]")
    return typ(v)


def _table(src: str, raw: dict, key: str, where: str = "") -> dict:
    v = raw.get(key, {})
    if not isinstance(v, dict):
        raise _fail(src, f"{where}{key} = {v!r} must be a table")
    return v


def _scenario(src: str, ref: str, here: Path) -> Scenario:
    path = {"default": DEFAULT_SCENARIO_PATH, "paper": PAPER_SCENARIO_PATH}.get(ref) or (here / ref)
    try:
        return load_scenario(path)
    except ScenarioError as exc:
        raise _fail(src, f"scenario = {ref!r}: {str(exc).splitlines()[0]}") from None


def _check_params(src: str, where: str, params: dict, table) -> dict:
    out = {}
    for name, value in params.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(src, f"{where}.{name} = {value!r} must be a number")
        ok, why = table.check(name, value)
        if not ok:
            raise _fail(src, f"{where}.{name} = {value!r}: {why}")
        out[name] = float(value)
    return out


def _parse_input(src: str, i: int, t: Any, base: Scenario, table) -> Input:
    where = f"inputs[{i}]"
    if not isinstance(t, dict):
        raise _fail(src, f"{where} = {t!r} must be a table")
    allowed = {"name", "key", "param", "dist", "low", "high", "mean", "std", "median", "sigma", "values",
               "weights", "start", "end", "daily_window_h"}
    for k in t:
        if k not in allowed:
            raise _fail(src, f"unknown key {where}.{k}; allowed {', '.join(sorted(allowed))}")
    key, param = t.get("key"), t.get("param")
    if (key is None) == (param is None):
        raise _fail(src, f"{where}: give exactly one of key (scenario) or param (firmware parameter)")
    try:
        dist = parse_distribution(f"{src}: {where}", t)
        if key is not None:
            check_key(key)
    except DistributionError as exc:
        raise CampaignError(str(exc)) from None
    except ScenarioError as exc:
        raise _fail(src, f"{where}.key: {exc}") from None
    if param is not None and (not isinstance(param, str) or param not in table.names()):
        raise _fail(src, f"{where}.param = {param!r} is not a firmware parameter")
    name = t.get("name", key or param)
    if not isinstance(name, str) or not name:
        raise _fail(src, f"{where}.name = {name!r} must be a non-empty string")
    for v in _probes(dist):  # the range of the target holds the distribution's bulk and tails
        if param is not None:
            ok, why = table.check(param, v)
            if not ok:
                raise _fail(src, f"{where} ({name}): the distribution reaches {v!r}, out of range: {why}")
        else:
            try:
                with_overrides(base, {key: _plain(v)})
            except ScenarioError as exc:
                raise _fail(src, f"{where} ({name}): the distribution reaches {v!r}, which the scenario "
                                 f"refuses: {str(exc).split(': ', 1)[-1]}") from None
    return Input(name, key, param, dist)


def _probes(dist: Distribution) -> list:
    """Values a distribution is checked at: its bulk and both tails; every value a choice can draw."""
    if dist.kind == "choice":
        w = dist.arg("weights")
        return [v for j, v in enumerate(dist.arg("values")) if w is None or w[j] > 0]
    return [dist.ppf(u) for u in (1e-6, 0.5, 1.0 - 1e-6)]


def _flight_table(src: str, base: Scenario) -> ParamTable:
    """The firmware's parameters as a flight of ``base`` starts: defaults, then the vehicle's constants."""
    table = default_table()
    ok, why = table.set_many(_vehicle_config(base).items())
    if not ok:
        raise _fail(src, f"the scenario's vehicle constants are refused by the firmware ({why}): every flight "
                         "would fail")
    return table


def _refused_together(table: ParamTable, items: dict, loose: set[str]) -> str:
    """Why the SITL would refuse ``items`` set at once on ``table`` (``check_many``, pairs LOW <= HIGH judged
    on the result), or ''. Parameters in ``loose`` change from flight to flight: a pair with one of them
    is judged at the loose one's most forgiving value (LOW at its minimum, HIGH at its maximum)."""
    relax = {}
    for lo, hi in PARAM_ORDER:
        if lo in loose and lo not in items:
            relax[lo] = table.definition(lo).min
        if hi in loose and hi not in items:
            relax[hi] = table.definition(hi).max
    ok, why = table.check_many(list(items.items()) + list(relax.items()))
    return "" if ok else why


def _judge_params(src: str, base: Scenario, vehicle_mode: str, params: dict, inputs: tuple, faults: tuple) -> None:
    """Refuse a campaign whose firmware parameters the SITL would refuse together, as it sets them
    (``set_many`` of the vehicle constants, then of the flight's parameters): the fixed ones in every
    flight, a drawn one at its bulk and tails, a fault's in every flight that draws it."""
    table = _flight_table(src, base)
    drawn = {i.param for i in inputs if i.param is not None}
    loose = set(drawn)
    if vehicle_mode == "drawn" and any(i.scenario_key is not None for i in inputs):
        loose |= set(_vehicle_config(base))  # the firmware is told each flight's drawn vehicle
    fixed = {k: v for k, v in params.items() if k not in drawn}  # an input replaces a fixed value every flight
    why = _refused_together(table, fixed, loose)
    if why:
        raise _fail(src, f"params: the firmware refuses them together ({why}): every flight would fail")
    for i, inp in enumerate(inputs):
        if inp.param is None:
            continue
        for v in _probes(inp.dist):
            why = _refused_together(table, {**fixed, inp.param: _plain(v)}, loose - {inp.param})
            if why:
                raise _fail(src, f"inputs[{i}] ({inp.name}): the distribution reaches {v!r}, which the firmware "
                                 f"refuses with the fixed params: {why}")
    for i, f in enumerate(faults):
        others = {k for g in faults if g is not f for k in g.params}
        why = _refused_together(table, {**{k: v for k, v in fixed.items() if k not in f.params}, **f.params},
                                (loose | others) - set(f.params))
        if why:
            raise _fail(src, f"faults[{i}] ({f.name}).params: the firmware refuses them with the fixed params "
                             f"({why}): every flight that draws the fault would fail")


def _parse_fault(src: str, i: int, t: Any, base: Scenario, table) -> FaultDraw:
    where = f"faults[{i}]"
    if not isinstance(t, dict):
        raise _fail(src, f"{where} = {t!r} must be a table")
    for k in t:
        if k not in ("name", "probability", "entry", "params"):
            raise _fail(src, f"unknown key {where}.{k}; allowed name, probability, entry, params")
    name = t.get("name")
    if not isinstance(name, str) or not name:
        raise _fail(src, f"{where}.name = {name!r} must be a non-empty string")
    p = _get(src, t, "probability", float, None, 0.0, 1.0)
    if p is None:
        raise _fail(src, f"missing key {where}.probability; allowed float in [0, 1]")
    entry = t.get("entry")
    if entry is not None:
        if not isinstance(entry, dict):
            raise _fail(src, f"{where}.entry = {entry!r} must be a table (one scenario [[faults]] entry)")
        existing = list(scenario_to_dict(base).get("faults", []))
        try:
            with_overrides(base, {"faults": existing + [entry]})
        except ScenarioError as exc:
            raise _fail(src, f"{where}.entry refused by the scenario: {str(exc).split(': ', 1)[-1]}") from None
    params = _check_params(src, f"{where}.params", _table(src, t, "params", f"{where}."), table)
    if entry is None and not params:
        raise _fail(src, f"{where} ({name}) changes nothing; give entry and/or params")
    return FaultDraw(name, p, entry, params)


def _success(src: str, raw: dict) -> Success:
    t = _table(src, raw, "success")
    for k in t:
        if k not in _SUCCESS:
            raise _fail(src, f"unknown key success.{k}; allowed {', '.join(_SUCCESS)}")
    h = _get(src, t, "ceiling_within_h", float, None, 0.0, 1000.0)
    band = t.get("dp_band_pa")
    if band is not None:
        if not (isinstance(band, list) and len(band) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in band) and band[0] < band[1]):
            raise _fail(src, f"success.dp_band_pa = {band!r} must be [low, high] in Pa with low < high")
        band = (float(band[0]), float(band[1]))
    no_abort = t.get("no_abort", True)
    if not isinstance(no_abort, bool):
        raise _fail(src, f"success.no_abort = {no_abort!r} must be true or false")
    v_err = _get(src, t, "climb_error_max_mps", float, None, 0.0, 100.0)
    return Success(h * 3600.0 if h is not None else None, band, no_abort, v_err)


def _canonical(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _canonical(v) for k, v in sorted(x.items())}
    if isinstance(x, (list, tuple)):
        return [_canonical(v) for v in x]
    if isinstance(x, datetime):
        return x.isoformat()
    return x


#: the name is the default results folder (campaign-out/NAME): one plain path component, nothing that escapes
NAME_MAX = 100


def _check_name(src: str, name: str) -> None:
    bad = ("is longer than 100 characters" if len(name) > NAME_MAX
           else "contains a path separator" if "/" in name or "\\" in name
           else "starts with '.'" if name.startswith(".")
           else "contains a control character" if any(ord(c) < 32 or ord(c) == 127 for c in name)
           else None)
    if bad:
        raise _fail(src, f"name = {name!r} {bad}; allowed 1-{NAME_MAX} characters without '/', '\\', "
                         "control characters or a leading '.' (it names the results folder)")


def campaign_from_dict(raw: dict, src: str = "<dict>", here: Path = Path(".")) -> CampaignSpec:
    if not isinstance(raw, dict):
        raise _fail(src, f"a campaign is a table of keys, not {type(raw).__name__} {raw!r:.60}; allowed keys "
                         f"{', '.join(_TOP)}")
    for k in raw:
        if k not in _TOP:
            raise _fail(src, f"unknown key {k}; allowed keys {', '.join(_TOP)}")
    name = _get(src, raw, "name", str, None)
    if not name:
        raise _fail(src, "missing key name; allowed a non-empty string")
    _check_name(src, name)
    ref = _get(src, raw, "scenario", str, "default")
    nominal = _scenario(src, ref, here)
    overrides = _table(src, raw, "overrides")
    try:
        base = with_overrides(nominal, overrides, label=f"{ref} scenario + campaign overrides")
    except ScenarioError as exc:
        raise _fail(src, f"overrides: {str(exc).split(': ', 1)[-1]}") from None
    table = default_table()
    params = _check_params(src, "params", _table(src, raw, "params"), table)
    inputs_raw, faults_raw = raw.get("inputs", []), raw.get("faults", [])
    for key, v in (("inputs", inputs_raw), ("faults", faults_raw)):
        if not isinstance(v, list):
            raise _fail(src, f"{key} must be an array of tables ([[{key}]])")
    inputs = tuple(_parse_input(src, i, t, base, table) for i, t in enumerate(inputs_raw))
    faults = tuple(_parse_fault(src, i, t, base, table) for i, t in enumerate(faults_raw))
    names = [x.name for x in inputs] + [f.name for f in faults]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise _fail(src, f"input/fault names must be unique; repeated: {', '.join(sorted(dup))}")
    sampler = _get(src, raw, "sampler", str, "lhs", SAMPLERS)
    if sampler == "sobol" and not names:
        raise _fail(src, "sampler = 'sobol' needs at least one input or fault")
    samples = _get(src, raw, "samples", int, 16, 1, MAX_FLIGHTS)
    flights = rows_for(sampler, samples, len(names))
    if flights > MAX_FLIGHTS:
        raise _fail(src, f"samples = {samples} makes {flights} flights (sobol: samples x ({len(names)} inputs and "
                         f"faults + 2)); allowed at most {MAX_FLIGHTS} flights per campaign")
    vehicle_mode = _get(src, raw, "vehicle_config", str, "nominal", ("nominal", "drawn"))
    _judge_params(src, base, vehicle_mode, params, inputs, faults)
    spec = dict(
        name=name, description=_get(src, raw, "description", str, ""), source=src, scenario=base, nominal=nominal,
        overrides=dict(overrides), params=params, inputs=inputs, faults=faults,
        samples=samples, sampler=sampler, seed=_get(src, raw, "seed", int, 0, 0, 2**63 - 1),
        vehicle_config=vehicle_mode,
        max_sim_s=_get(src, raw, "max_sim_s", float, 12 * 3600.0, 1.0, 30 * 86400.0),
        track_period_s=_track_period_s(src, raw),
        control_rate_hz=_get(src, raw, "control_rate_hz", float, None, 0.5, 100.0),
        plant_dt_s=_get(src, raw, "plant_dt_s", float, None, 1e-3, PLANT_DT_MAX_S),
        success=_success(src, raw),
    )
    hashed = {k: v for k, v in raw.items() if k not in ("name", "description", "scenario")}
    blob = json.dumps(_canonical({"format": FORMAT_VERSION, "campaign": hashed,
                                  "scenario": {k: v for k, v in scenario_to_dict(nominal).items()
                                               if k not in ("name", "description")}}),
                      sort_keys=True, default=str)
    return CampaignSpec(**spec, digest=hashlib.sha256(blob.encode()).hexdigest()[:16])
