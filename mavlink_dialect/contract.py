"""The contract in code: enums, limits and conventions both ends of a link import.

Everything here is derived from the generated dialect (``airship.xml``), so the
vehicle and the ground station cannot disagree on a phase number, an alarm bit or
a severity: adding an entry to the XML is the one edit.

* :class:`Phase` — AIRSHIP_PHASE (HEARTBEAT.custom_mode, ENVELOPE_STATUS.phase);
* :class:`Alarm` — AIRSHIP_ALARM bits (ENVELOPE_STATUS.alarms);
* :class:`EnvelopeFlags` — ENVELOPE_SENSOR_FLAGS bits (plant -> firmware);
* :class:`Severity` — MAV_SEVERITY (STATUSTEXT);
* :data:`FILM_MAP_CELLS` — the FILM_TEMPERATURE_MAP payload size;
* :data:`HIL_GRAVITY_MPS2` — the HIL_SENSOR.zacc convention;
* :func:`as_float32` — a number as a float field carries it (COMMAND_LONG params, PARAM_VALUE/SET).
"""

from __future__ import annotations

import enum
import struct

from mavlink_dialect.bindings import load

_mav = load()


def _members(enum_name: str, prefix: str) -> dict[str, int]:
    """The dialect's entries of ``enum_name`` without ``prefix`` and without the generated *_ENUM_END."""
    return {e.name[len(prefix):]: value for value, e in sorted(_mav.enums[enum_name].items())
            if not e.name.endswith("_ENUM_END")}


#: Mission phase; values and names from AIRSHIP_PHASE.
Phase = enum.IntEnum("Phase", _members("AIRSHIP_PHASE", "AIRSHIP_PHASE_"), module=__name__)
#: Alarm bits of ENVELOPE_STATUS.alarms; from AIRSHIP_ALARM.
Alarm = enum.IntFlag("Alarm", _members("AIRSHIP_ALARM", "AIRSHIP_ALARM_"), module=__name__)
#: Bits of ENVELOPE_SENSORS.flags; from ENVELOPE_SENSOR_FLAGS.
EnvelopeFlags = enum.IntFlag("EnvelopeFlags", _members("ENVELOPE_SENSOR_FLAGS", "ENVELOPE_SENSOR_FLAGS_"),
                             module=__name__)
#: STATUSTEXT severities; from MAV_SEVERITY.
Severity = enum.IntEnum("Severity", _members("MAV_SEVERITY", "MAV_SEVERITY_"), module=__name__)

#: Cells of FILM_TEMPERATURE_MAP.temperature_ck (rows * cols must not exceed it).
_FILM = _mav.MAVLink_film_temperature_map_message
FILM_MAP_CELLS = _FILM.array_lengths[_FILM.ordered_fieldnames.index("temperature_ck")]

#: The HIL_SENSOR acceleration convention both ends of the HIL boundary use: the plant sends the
#: FRD specific force zacc = -(HIL_GRAVITY_MPS2 + a_up), the firmware recovers a_up = -zacc - HIL_GRAVITY_MPS2.
HIL_GRAVITY_MPS2 = 9.80665


def phase_name(value: int) -> str:
    """Name of a phase value, or ``PHASE_<n>`` for one the dialect does not know."""
    try:
        return Phase(value).name
    except ValueError:
        return f"PHASE_{value}"


def alarm_names(mask: int) -> list[str]:
    """Names of the alarm bits set in ``mask``, in bit order (unknown bits as ``BIT<n>``)."""
    names = [a.name for a in Alarm if mask & a.value]
    known = 0
    for a in Alarm:
        known |= a.value
    names += [f"BIT{i}" for i in range(32) if mask & ~known & (1 << i)]
    return names


_F32 = struct.Struct("<f")


def as_float32(x: float) -> float:
    """``x`` as a MAVLink float field carries it (rounded to float32; the caller has refused what float32
    cannot hold: a value beyond its range raises OverflowError)."""
    return _F32.unpack(_F32.pack(x))[0]
