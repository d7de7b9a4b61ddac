"""One flight as a function call: ``run_flight(scenario, params, seed) -> Summary``.

For programs (a campaign, a test, a notebook): the in-process plant in lockstep,
no ground link, no parameter file, nothing written to disk. The mission starts
by itself at t = 0 (arm + takeoff on the first control tick, as ``airship-sitl``
does with ``--auto``). The scenario may be a path, None (default scenario)
or a :class:`plant.Scenario` object; ``overrides`` replaces scenario keys by
dotted name first (:func:`firmware_sim.inproc_plant.apply_overrides`).

A Scenario object is validated with the rules of a file (:func:`plant.scenario_load.check_scenario`), so
``dataclasses.replace`` cannot fly a negative hull. A plant that fails (its simulation raises) or falls
silent (a HIL loss fault taking every frame for ``hil_timeout_s`` of sim time) ends the flight with
``Summary.plant_lost`` set and ``plant_lost_reason`` saying why: the flight is no normal outcome, and a
campaign records it per flight (its summary up to then is kept, rather than an exception losing it).

The plant is reached only through :mod:`firmware_sim.inproc_plant`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from firmware_sim import phases
from firmware_sim.app import Sitl, SitlConfig, SitlError
from firmware_sim.config_check import PLANT_DT_RANGE_S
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
    plant_lost: bool  # the plant failed or fell silent: the flight ended there, no normal outcome
    plant_lost_reason: str | None  # one line, e.g. "plant failed at t=0.0 s: ZeroDivisionError: ..." (None if not)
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
               track_period_s: float = 0.0, hil_timeout_s: float = 10.0, wind_profile=None) -> Summary:
    """Fly one lockstep mission in process and return its summary.

    ``params``: firmware parameters by name, numbers (not bool or str), checked against their ranges.
    ``vehicle_scenario``: where the firmware's vehicle constants come from (default: the flown scenario).
    ``track_period_s`` > 0 keeps a decimated :class:`Track`, one entry per period (at least the plant frame
    period: plant_dt_s, default min(0.1 s, 1/CTRL_RATE_HZ)). ``hil_timeout_s``: sim seconds without a plant
    frame (HIL loss) after which the plant is lost. ``wind_profile``: ``(altitude_m, time_s) -> Wind``
    (``plant.environment.Wind``, ENU m/s) of the plant's environment, default calm; a profile that raises or
    gives a non-finite wind loses the plant (``plant_lost_reason`` says why). Bad input raises
    :class:`SitlError` (one line).
    """
    if wind_profile is not None and not callable(wind_profile):
        raise SitlError(f"wind_profile {wind_profile!r}: expected a function (altitude_m, time_s) -> Wind")
    for name, given in (("params", params), ("overrides", overrides)):
        if given is not None and not isinstance(given, Mapping):
            raise SitlError(f"{name} {given!r}: expected a mapping NAME -> value")
    for name, value in (params or {}).items():
        if not _number(value):
            raise SitlError(f"params[{name!r}] = {value!r}: expected a number ({type(value).__name__} given)")
    if not (_number(track_period_s) and math.isfinite(track_period_s) and track_period_s >= 0):
        raise SitlError(f"track_period_s {track_period_s!r}: must be a finite number >= 0 s (0: no track)")
    if 0 < track_period_s < PLANT_DT_RANGE_S[0]:
        raise SitlError(f"track_period_s {track_period_s!r}: shorter than any plant frame period; allowed 0 "
                        f"(no track) or >= the frame period (plant_dt_s, at least {PLANT_DT_RANGE_S[0]:g} s)")
    try:
        flown = load(scenario)
        if overrides:
            flown = apply_overrides(flown, overrides)
        # the crew's constants override the flown scenario's; explicit params override both
        fw_params = {**(vehicle_config(vehicle_scenario) if vehicle_scenario is not None else {}), **(params or {})}
    except ConfigError as exc:
        raise SitlError(str(exc)) from None
    cfg = SitlConfig(scenario=flown, seed=seed, lockstep=True, until_done=until_done,
                     max_sim_s=max_sim_s, control_rate_hz=control_rate_hz, plant_dt_s=plant_dt_s, manual=False,
                     gcs_urls=[], param_file=None, record_hz=1.0 / track_period_s if track_period_s > 0 else 0.0,
                     hil_timeout_s=hil_timeout_s, param_overrides=fw_params, wind_profile=wind_profile)
    sitl = Sitl(cfg)  # checks the configuration and the parameters; knows the plant's frame period
    frame_s = sitl.frame_period_s
    if cfg.record_hz and int(round(1e6 / cfg.record_hz)) < int(round(frame_s * 1e6)):  # in µs, as scheduled
        sitl.close()
        raise SitlError(f"track_period_s {track_period_s!r}: shorter than the plant frame period {frame_s:g} s "
                        f"(a track entry needs a frame); allowed 0 (no track) or >= {frame_s:g} s")
    result = sitl.run()
    track = Track.from_telemetry(result.records) if track_period_s > 0 else None
    superheat = None
    if track is not None and track.time_s:
        superheat = max(he - atm for he, atm in zip(track.t_he_k, track.t_atm_k))
    s = result.summary
    return Summary(**{name: s[name] for name in FIELDS}, sim_s=result.sim_s, phase=phases.NAMES[result.phase],
                   mission_done=result.mission_done, aborted=result.phase == phases.ABORT,
                   plant_lost=result.plant_lost, plant_lost_reason=result.plant_lost_reason,
                   alarms_ever=result.alarms_ever, gas_superheat_max_k=superheat, track=track)


def _number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)
