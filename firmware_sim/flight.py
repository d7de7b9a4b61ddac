"""One flight as a function call: ``run_flight(scenario, params, seed) -> Summary``.

For programs (a campaign, a test, a notebook): the in-process plant in lockstep,
no ground link, no parameter file, nothing written to disk. The mission starts
by itself at t = 0 (arm + takeoff on the first control tick, as ``airship-sitl``
does with ``--auto``). The scenario may be a path, None (default scenario)
or a :class:`plant.Scenario` object; ``overrides`` replaces scenario keys by
dotted name first (:func:`firmware_sim.inproc_plant.apply_overrides`).

The plant is reached only through :mod:`firmware_sim.inproc_plant`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from firmware_sim import phases
from firmware_sim.app import SitlConfig, SitlError, run_sitl
from firmware_sim.inproc_plant import ConfigError, apply_overrides, load, vehicle_config
from firmware_sim.summary import FIELDS

DEFAULT_MAX_SIM_S = 12 * 3600.0


@dataclass(frozen=True)
class Track:
    """Decimated time series of one flight (firmware view), one entry per ``track_period_s`` of sim time."""

    time_s: tuple[float, ...]
    altitude_m: tuple[float, ...]
    climb_mps: tuple[float, ...]
    dp_pa: tuple[float, ...]
    thrust_n: tuple[float, ...]
    t_air_k: tuple[float, ...]
    t_he_k: tuple[float, ...]
    t_atm_k: tuple[float, ...]
    m_air_kg: tuple[float, ...]

    @classmethod
    def from_telemetry(cls, records) -> "Track":
        names = [f.name for f in fields(cls)]
        cols: dict[str, list[float]] = {n: [] for n in names}
        for r in records:
            cols["time_s"].append(r.time_us * 1e-6)
            for n in names[1:]:
                cols[n].append(getattr(r, n))
        return cls(**{n: tuple(v) for n, v in cols.items()})


@dataclass(frozen=True)
class Summary:
    """The flight summary of :mod:`firmware_sim.summary` (same names and units) plus the outcome."""

    time_to_ceiling_s: float | None
    dp_min_pa: float | None
    dp_max_pa: float | None
    dp_out_of_band_s: float
    v_error_rms_mps: float | None
    v_error_max_mps: float | None
    thrust_max_n: float
    air_exhausted_kg: float
    ballonet_empty_at_m: float | None
    t_air_k: Mapping[str, float | None]  # "1km", "7km", "11km", "19km" -> K at the first crossing
    t_he_k: Mapping[str, float | None]
    t_atm_k: Mapping[str, float | None]
    wall_s: float
    real_time_factor: float | None
    loop_overruns: int
    # outcome
    sim_s: float
    phase: str  # phases.NAMES at the end
    mission_done: bool
    aborted: bool
    alarms_ever: int
    gas_superheat_max_k: float | None  # max over the track of T_He - T_atm (None without a track)
    track: Track | None = None

    def summary_dict(self) -> dict:
        """Exactly the ``--summary FILE.json`` mapping of ``airship-sitl``."""
        return {name: getattr(self, name) for name in FIELDS}


def run_flight(scenario: "Path | str | Any | None" = None, params: Mapping[str, float] | None = None,
               seed: int = 0, *, overrides: Mapping[str, Any] | None = None,
               vehicle_scenario: "Path | str | Any | None" = None, max_sim_s: float | None = DEFAULT_MAX_SIM_S,
               until_done: bool = True, control_rate_hz: float | None = None, plant_dt_s: float | None = None,
               track_period_s: float = 0.0) -> Summary:
    """Fly one lockstep mission in process and return its summary.

    ``params``: firmware parameters by name (checked against their ranges).
    ``vehicle_scenario``: where the firmware's vehicle constants come from (default: the flown scenario).
    ``track_period_s`` > 0 keeps a decimated :class:`Track`. Bad input raises :class:`SitlError` (one line).
    """
    for name, given in (("params", params), ("overrides", overrides)):
        if given is not None and not isinstance(given, Mapping):
            raise SitlError(f"{name} {given!r}: expected a mapping NAME -> value")
    try:
        flown = load(scenario)
        if overrides:
            flown = apply_overrides(flown, overrides)
        # the crew's constants override the flown scenario's; explicit params override both
        fw_params = {**(vehicle_config(vehicle_scenario) if vehicle_scenario is not None else {}), **(params or {})}
    except ConfigError as exc:
        raise SitlError(str(exc)) from None
    if not (track_period_s >= 0 and math.isfinite(track_period_s)):
        raise SitlError(f"track_period_s must be >= 0 (got {track_period_s})")
    cfg = SitlConfig(scenario=flown, seed=seed, lockstep=True, until_done=until_done,
                     max_sim_s=max_sim_s, control_rate_hz=control_rate_hz, plant_dt_s=plant_dt_s, manual=False,
                     gcs_urls=[], param_file=None, record_hz=1.0 / track_period_s if track_period_s > 0 else 0.0,
                     param_overrides=fw_params)
    result = run_sitl(cfg)
    track = Track.from_telemetry(result.records) if track_period_s > 0 else None
    superheat = None
    if track is not None and track.time_s:
        superheat = max(he - atm for he, atm in zip(track.t_he_k, track.t_atm_k))
    s = result.summary
    return Summary(**{name: s[name] for name in FIELDS}, sim_s=result.sim_s, phase=phases.NAMES[result.phase],
                   mission_done=result.mission_done, aborted=result.phase == phases.ABORT,
                   alarms_ever=result.alarms_ever, gas_superheat_max_k=superheat, track=track)
