"""Latest vehicle state as named fields, for the status line, `status` and script waits.

Field names are the console's vocabulary (``wait altitude>=20000``). Each maps to one or
more message attributes; a field takes its value from whichever of its messages arrived
last, so a stream turned off (``interval ENVELOPE_STATUS 0``) leaves the standard messages
in charge instead of freezing the field at its last envelope sample.

The state follows one vehicle: the given system id, else the first that sends an autopilot
HEARTBEAT (not a ground station's). Messages from other systems never mix into it.
"""

from __future__ import annotations

from types import MappingProxyType

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass

from mavlink_dialect import mavlink, modes
from mavlink_dialect.contract import Phase

log = logging.getLogger(__name__)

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
    "time": (FieldDef(ES, "time_boot_ms", 1e-3, "s"), FieldDef("SYSTEM_TIME", "time_boot_ms", 1e-3, "s"),
             FieldDef("GLOBAL_POSITION_INT", "time_boot_ms", 1e-3, "s"),
             FieldDef("SCALED_PRESSURE", "time_boot_ms", 1e-3, "s")),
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


def is_vehicle_heartbeat(msg) -> bool:
    """An autopilot's HEARTBEAT (mavutil's rule): not a ground station's, not MAV_AUTOPILOT_INVALID."""
    return (msg.get_type() == "HEARTBEAT" and msg.type != mavlink.MAV_TYPE_GCS
            and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID)


class TelemetryState:
    """Keeps the newest message of each type from one vehicle; fields are read lazily (cheap per message).

    ``system`` 0 locks onto the first vehicle heartbeat; until then each sender's messages are kept
    apart, so the chosen vehicle's earlier frames count and nobody else's do.
    """

    def __init__(self, system: int = 0):
        self.system = system
        self._by_system: dict[int, dict[str, object]] = {}
        #: Arrival number of each kept message type (the newest source of a field wins).
        self._arrival: dict[int, dict[str, int]] = {}
        self._n = 0
        #: The messages shown: the locked vehicle's, or before the lock the first sender's.
        self.latest: dict[str, object] = self._by_system.setdefault(system, {}) if system else {}
        self._shown = system
        self._shown_arrival: dict[str, int] = self._arrival.setdefault(system, {}) if system else {}
        #: Other vehicles heard (autopilot heartbeats) and ignored: sysid -> messages dropped.
        self.ignored: dict[int, int] = {}

    def update(self, msg) -> None:
        t = msg.get_type()
        sysid = msg.get_srcSystem()
        if t == "HEARTBEAT":
            if not is_vehicle_heartbeat(msg):
                return  # a ground station's, not the vehicle's
            if not self.system:
                self._lock(sysid)
        if sysid == self._shown:  # the hot path: the vehicle's own stream
            self._n += 1
            self.latest[t] = msg
            self._shown_arrival[t] = self._n
        elif self.system:
            if t == "HEARTBEAT" or sysid in self.ignored:
                if sysid not in self.ignored:
                    log.warning("another vehicle (sysid %d) ignored: following sysid %d", sysid, self.system)
                    self.ignored[sysid] = 0
                self.ignored[sysid] += 1
        else:  # no vehicle heartbeat yet: kept per sender, the first one shown meanwhile
            self._keep(sysid, t, msg)
            if not self._shown:
                self._show(sysid)

    def _keep(self, sysid: int, t: str, msg) -> None:
        self._n += 1
        self._by_system.setdefault(sysid, {})[t] = msg
        self._arrival.setdefault(sysid, {})[t] = self._n

    def _show(self, sysid: int) -> None:
        self._shown = sysid
        self.latest = self._by_system.setdefault(sysid, {})
        self._shown_arrival = self._arrival.setdefault(sysid, {})

    def _lock(self, sysid: int) -> None:
        self.system = sysid
        self._show(sysid)
        for other in [k for k in self._by_system if k != sysid]:
            del self._by_system[other]
            self._arrival.pop(other, None)

    def get(self, name: str) -> float:
        """Value of a field from the newest message carrying it; NaN when none has arrived."""
        if name == "armed":
            hb = self.latest.get("HEARTBEAT")
            if hb is None:
                return math.nan
            return float(bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
        arrival = self._shown_arrival
        best, best_n = None, -1
        for fd in FIELDS[name]:
            n = arrival.get(fd.msg_type, -1)
            if n > best_n and fd.msg_type in self.latest:
                best, best_n = fd, n
        if best is None:
            return math.nan
        msg = self.latest[best.msg_type]
        if best.attr == "custom_mode":  # the phase, in the layout of mavlink_dialect.modes
            phase = modes.phase_of_custom_mode(msg.custom_mode)
            return math.nan if phase is None else float(phase)
        return float(getattr(msg, best.attr)) * best.scale

    @property
    def phase_name(self) -> str:
        p = self.get("phase")
        return "?" if math.isnan(p) else PHASE_NAMES.get(int(p), str(int(p)))

    def snapshot(self) -> dict[str, float]:
        return {name: self.get(name) for name in FIELDS}
