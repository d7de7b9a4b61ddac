"""Latest vehicle state as named fields, for the status line, `status` and script waits.

Field names are the console's vocabulary (``wait altitude>=20000``). Each maps to a
message attribute; the envelope stream (ENVELOPE_STATUS) is preferred and the
standard messages fill in when it is absent (e.g. a non-airship vehicle).
"""

from __future__ import annotations

from types import MappingProxyType

import math
from collections.abc import Mapping
from dataclasses import dataclass

from mavlink_dialect import mavlink, modes
from mavlink_dialect.contract import Phase

PHASE_NAMES = MappingProxyType({p.value: p.name for p in Phase})  # from the dialect (mavlink_dialect.contract)
PHASE_VALUES = MappingProxyType({v: k for k, v in PHASE_NAMES.items()})

#: Every AIRSHIP_ALARM bit of the dialect, named as in the XML (new bits need no edit here).
ALARM_NAMES = MappingProxyType({
    value: e.name[len("AIRSHIP_ALARM_"):] for value, e in sorted(mavlink.enums["AIRSHIP_ALARM"].items())
    if not e.name.endswith("_ENUM_END")})


def alarm_text(mask: int) -> str:
    names = [n for bit, n in ALARM_NAMES.items() if mask & bit]
    return "|".join(names) if names else "none"


@dataclass(frozen=True)
class FieldDef:
    msg_type: str
    attr: str
    scale: float = 1.0
    units: str = ""


ES = "ENVELOPE_STATUS"
#: name -> where it comes from. Order = order in `status`.
FIELDS: Mapping[str, tuple[FieldDef, ...]] = MappingProxyType({
    "time": (FieldDef(ES, "time_boot_ms", 1e-3, "s"), FieldDef("SYSTEM_TIME", "time_boot_ms", 1e-3, "s")),
    "phase": (FieldDef(ES, "phase"), FieldDef("HEARTBEAT", "custom_mode")),
    "altitude": (FieldDef(ES, "altitude_m", 1.0, "m"), FieldDef("GLOBAL_POSITION_INT", "relative_alt", 1e-3, "m")),
    "climb": (FieldDef(ES, "climb_mps", 1.0, "m/s"), FieldDef("VFR_HUD", "climb", 1.0, "m/s")),
    "climb_ref": (FieldDef(ES, "climb_ref_mps", 1.0, "m/s"),),
    "dp": (FieldDef(ES, "dp_pa", 1.0, "Pa"), FieldDef("SCALED_PRESSURE", "press_diff", 100.0, "Pa")),
    "dp_ref": (FieldDef(ES, "dp_ref_pa", 1.0, "Pa"),),
    "p_in": (FieldDef(ES, "p_in_pa", 1.0, "Pa"),),
    "p_atm": (FieldDef(ES, "p_atm_pa", 1.0, "Pa"), FieldDef("SCALED_PRESSURE", "press_abs", 100.0, "Pa")),
    "t_air": (FieldDef(ES, "t_air_k", 1.0, "K"),),
    "t_he": (FieldDef(ES, "t_he_k", 1.0, "K"),),
    "t_atm": (FieldDef(ES, "t_atm_k", 1.0, "K"),),
    "film_t_min": (FieldDef(ES, "film_t_min_k", 1.0, "K"),),
    "film_t_mean": (FieldDef(ES, "film_t_mean_k", 1.0, "K"),),
    "film_t_max": (FieldDef(ES, "film_t_max_k", 1.0, "K"),),
    "air_mass": (FieldDef(ES, "m_air_kg", 1.0, "kg"),),
    "air_mass_rate": (FieldDef(ES, "m_air_rate_kgps", 1.0, "kg/s"),),
    "valve": (FieldDef(ES, "valve_opening"),),
    "thrust": (FieldDef(ES, "thrust_n", 1.0, "N"),),
    "alarms": (FieldDef(ES, "alarms"),),
    "mission_seq": (FieldDef("MISSION_CURRENT", "seq"),),
    "mission_reached": (FieldDef("MISSION_ITEM_REACHED", "seq"),),
})
#: Fields computed from the client rather than from one message.
DERIVED = ("armed", "link_quality", "lost", "received")
FIELD_NAMES = tuple(FIELDS) + DERIVED


class TelemetryState:
    """Keeps the newest message of each type; fields are read lazily (cheap per message)."""

    def __init__(self):
        self.latest: dict[str, object] = {}

    def update(self, msg) -> None:
        t = msg.get_type()
        if t == "HEARTBEAT" and msg.type == mavlink.MAV_TYPE_GCS:
            return  # another ground station, not the vehicle
        self.latest[t] = msg

    def get(self, name: str) -> float:
        """Value of a field, NaN when no message carrying it has arrived."""
        if name == "armed":
            hb = self.latest.get("HEARTBEAT")
            if hb is None:
                return math.nan
            return float(bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
        for fd in FIELDS[name]:
            msg = self.latest.get(fd.msg_type)
            if msg is not None:
                if fd.attr == "custom_mode":  # the phase, in the layout of mavlink_dialect.modes
                    phase = modes.phase_of_custom_mode(msg.custom_mode)
                    return math.nan if phase is None else float(phase)
                return float(getattr(msg, fd.attr)) * fd.scale
        return math.nan

    @property
    def phase_name(self) -> str:
        p = self.get("phase")
        return "?" if math.isnan(p) else PHASE_NAMES.get(int(p), str(int(p)))

    def snapshot(self) -> dict[str, float]:
        return {name: self.get(name) for name in FIELDS}
