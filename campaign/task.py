"""One campaign flight as a Dask task: a draw in, one table row (+ its track) out.

Runs on a worker. It never raises: a flight whose scenario the loader refuses,
or whose SITL raises, comes back as a row with ``status = "error"`` and the
error's first line, so one bad draw never stops a campaign. A flight whose plant
was lost (its simulation failed, or a HIL loss outlasted ``hil_timeout_s``) is an
error row too, with the summary of what it flew up to the loss.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, fields

from campaign.spec import CampaignSpec, Draw
from firmware_sim.flight import Summary, Track, run_flight

ALTS = ("1km", "7km", "11km", "19km")
_MAPS = ("t_air_k", "t_he_k", "t_atm_k")
_SCALARS = tuple(f.name for f in fields(Summary) if f.name not in _MAPS + ("track", "wall_s"))
#: summary columns of a row, in order (a flight's own wall time is flight_wall_s)
SUMMARY_COLUMNS = _SCALARS + tuple(f"{m}_{a}" for m in _MAPS for a in ALTS) + ("flight_wall_s",)
OUTCOME_COLUMNS = ("status", "error", "reached_ceiling", "dp_in_band", "no_abort", "climb_ok", "success")
TRACK_COLUMNS = tuple(f.name for f in fields(Track))
#: columns that differ between two runs of the same campaign
NONDETERMINISTIC = ("wall_s", "flight_wall_s", "real_time_factor")


@dataclass(frozen=True)
class FlightResult:
    row: dict
    track: dict | None  # column -> list, TRACK_COLUMNS (+ sample_index)


def key_columns(spec: CampaignSpec, draw: Draw) -> dict:
    row = {"campaign_hash": spec.digest, "sample_index": draw.index, "flight_seed": draw.seed}
    row.update({f"x.{k}": v for k, v in draw.inputs.items()})
    row.update({f"fault.{k}": v for k, v in draw.faults.items()})
    return row


def outcome(spec: CampaignSpec, s: Summary) -> dict:
    if s.plant_lost:  # the flight ended without a result: an error row, keeping what happened up to the loss
        return {"status": "error", "error": f"plant lost: {s.plant_lost_reason}", "reached_ceiling": False,
                "dp_in_band": False, "no_abort": False, "climb_ok": False, "success": False}
    ok = spec.success
    ttc = s.time_to_ceiling_s
    reached = ttc is not None and (ok.ceiling_within_s is None or ttc <= ok.ceiling_within_s)
    band = ok.dp_band_pa
    in_band = band is None or (s.dp_min_pa is not None and s.dp_max_pa is not None
                               and band[0] <= s.dp_min_pa and s.dp_max_pa <= band[1])
    no_abort = not s.aborted
    v_max = ok.climb_error_max_mps
    climb_ok = v_max is None or (s.v_error_max_mps is not None and s.v_error_max_mps <= v_max)
    return {"status": "ok", "error": None, "reached_ceiling": reached, "dp_in_band": in_band,
            "no_abort": no_abort, "climb_ok": climb_ok,
            "success": reached and in_band and climb_ok and (no_abort or not ok.no_abort)}


def failed_row(spec: CampaignSpec, draw: Draw, status: str, error: str, wall_s: float) -> dict:
    row = key_columns(spec, draw)
    row.update({c: None for c in SUMMARY_COLUMNS})
    row.update({c: False for c in OUTCOME_COLUMNS})
    row.update({"status": status, "error": error, "wall_s": wall_s})
    return row


def fly(spec: CampaignSpec, draw: Draw) -> FlightResult:
    t0 = time.perf_counter()
    # the firmware's alarm lines would interleave on the worker's console; the row keeps alarms_ever.
    # The level is put back afterwards: a flight run in the caller's own process must not silence it.
    firmware_log = logging.getLogger("firmware_sim")
    level = firmware_log.level
    firmware_log.setLevel(logging.ERROR)
    try:
        s = run_flight(spec.scenario, draw.params, draw.seed, overrides=draw.overrides,
                       vehicle_scenario=spec.scenario if spec.vehicle_config == "nominal" else None,
                       max_sim_s=spec.max_sim_s, control_rate_hz=spec.control_rate_hz,
                       plant_dt_s=spec.plant_dt_s, track_period_s=spec.track_period_s)
    except Exception as exc:  # noqa: BLE001 - recorded in the table, never raised
        text = str(exc).splitlines()[0] if str(exc) else ""
        return FlightResult(failed_row(spec, draw, "error", f"{type(exc).__name__}: {text}",
                                       time.perf_counter() - t0), None)
    finally:
        firmware_log.setLevel(level)
    row = key_columns(spec, draw)
    row.update({name: getattr(s, name) for name in _SCALARS})
    for m in _MAPS:
        temps = getattr(s, m)
        row.update({f"{m}_{a}": temps.get(a) for a in ALTS})
    row["flight_wall_s"] = s.wall_s
    row.update(outcome(spec, s))
    track = None
    if s.track is not None:
        track = {c: list(getattr(s.track, c)) for c in TRACK_COLUMNS}
        track["sample_index"] = [draw.index] * len(s.track.time_s)
    row["wall_s"] = time.perf_counter() - t0
    return FlightResult(row, track)
