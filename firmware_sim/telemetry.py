"""The vehicle's telemetry snapshot for the ground link, and how it is built without dataclass overhead.

:meth:`firmware_sim.vehicle.Vehicle.telemetry` appends its own values (:data:`OWN_FIELDS`, in that order)
to the latest :class:`~firmware_sim.records.SensorSample`; :data:`pick_fields` puts that tuple into
:class:`VehicleTelemetry`'s field order and :func:`snapshot` makes the record of it. It is built once per
due stream tick, so both are compiled from the field lists at import.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from operator import itemgetter
from typing import Callable

from firmware_sim.records import SensorSample


@dataclass(frozen=True)
class VehicleTelemetry:
    """Snapshot for the ground link. mission_seq_* are mission item seq numbers:
    segment i is items (2i: DO_CHANGE_SPEED, 2i+1: NAV_WAYPOINT); the current
    item is the current segment's waypoint, -1 when nothing has been reached."""

    time_us: int
    phase: int
    armed: bool
    alarms: int
    altitude_m: float
    climb_mps: float
    climb_ref_mps: float
    dp_pa: float
    dp_ref_pa: float
    p_in_pa: float
    p_atm_pa: float
    t_air_k: float
    t_he_k: float
    t_atm_k: float
    film_t_min_k: float
    film_t_mean_k: float
    film_t_max_k: float
    m_air_kg: float
    m_air_rate_kgps: float
    valve_opening: float
    thrust_n: float
    thrust_max_n: float
    lat_deg: float
    lon_deg: float
    accel_up_mps2: float
    sensors_healthy: bool
    mission_seq_current: int
    mission_seq_reached: int
    film_map_rows: int
    film_map_cols: int
    film_map_ck: tuple | None
    loop_overruns: int
    sensors_rejected: int = 0  # SensorChannel bits whose value this sample is a stand-in (SensorSample.rejected)


#: What the vehicle appends to the sample's fields, in this order (the rest of the telemetry is the sample's).
OWN_FIELDS = ("time_us", "phase", "armed", "alarms", "climb_ref_mps", "dp_ref_pa", "m_air_kg", "m_air_rate_kgps",
              "valve_opening", "thrust_n", "thrust_max_n", "sensors_healthy", "mission_seq_current",
              "mission_seq_reached", "film_map_rows", "film_map_cols", "film_map_ck", "loop_overruns",
              "sensors_rejected")
_KEYS = tuple(f.name for f in fields(VehicleTelemetry))
#: sample + own values -> the values in VehicleTelemetry's field order (picked in C).
pick_fields = itemgetter(*(len(SensorSample._fields) + OWN_FIELDS.index(k) if k in OWN_FIELDS
                           else SensorSample._fields.index(k) for k in _KEYS))


class _TelemetryDraft:
    """VehicleTelemetry's layout without its frozen ``__setattr__``: see _compile_snapshot."""


def _compile_snapshot() -> Callable:
    """values (VehicleTelemetry field order) -> VehicleTelemetry. The fields are filled in with plain attribute
    stores on a draft, which then becomes the frozen dataclass (its __init__ would make 32 object.__setattr__
    calls, and building its __dict__ from the values costs half again as much as these stores)."""
    names = [f"v{i}" for i in range(len(_KEYS))]
    src = (f"def snapshot(values):\n    {', '.join(names)}, = values\n    t = new__(draft__)\n"
           + "".join(f"    t.{k} = {v}\n" for k, v in zip(_KEYS, names))
           + "    t.__class__ = cls__\n    return t\n")
    ns = {"new__": object.__new__, "draft__": _TelemetryDraft, "cls__": VehicleTelemetry}
    exec(src, ns)  # noqa: S102 - from the dataclass's own fields
    return ns["snapshot"]


snapshot = _compile_snapshot()
