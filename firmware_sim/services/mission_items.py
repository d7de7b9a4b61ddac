"""Mission items in MISSION_ITEM_INT units and their conversion to and from the ascent profile.

The mission service (:mod:`firmware_sim.services.missions`) keeps the list as uploaded in these
units; the encoding and its rules are the dialect's (:mod:`mavlink_dialect.ascent`).
"""

from __future__ import annotations

import dataclasses
import math

from firmware_sim.mission import AscentProfile
from firmware_sim.services.params import float32_decimal
from mavlink_dialect import ascent, mavlink
from mavlink_dialect.ascent import ProfileError

M = mavlink

_LAT_MAX_E7 = 900_000_000
_LON_MAX_E7 = 1_800_000_000


#: Raised for a mission that breaks a rule; ``result`` is the MISSION_ACK type.
MissionError = ProfileError


@dataclasses.dataclass(frozen=True)
class Item:
    """One mission item in MISSION_ITEM_INT units (x, y = deg * 1e7)."""

    frame: int
    command: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float

    @classmethod
    def from_msg(cls, m) -> "Item":
        """Raises MissionError for a latitude/longitude that is not a finite angle in range."""
        if m.get_type() == "MISSION_ITEM":  # float lat/lon: check before any conversion (NaN, inf, 1e30)
            if not (math.isfinite(m.x) and abs(m.x) <= 90.0):
                raise MissionError(M.MAV_MISSION_INVALID_PARAM5_X, f"item {m.seq}: latitude {m.x:g} invalid")
            if not (math.isfinite(m.y) and abs(m.y) <= 180.0):
                raise MissionError(M.MAV_MISSION_INVALID_PARAM6_Y, f"item {m.seq}: longitude {m.y:g} invalid")
            x, y = int(round(m.x * 1e7)), int(round(m.y * 1e7))
        else:
            x, y = m.x, m.y
            if abs(x) > _LAT_MAX_E7:
                raise MissionError(M.MAV_MISSION_INVALID_PARAM5_X, f"item {m.seq}: latitude {x / 1e7:g} invalid")
            if abs(y) > _LON_MAX_E7:
                raise MissionError(M.MAV_MISSION_INVALID_PARAM6_Y, f"item {m.seq}: longitude {y / 1e7:g} invalid")
        f = [float32_decimal(v) if math.isfinite(v) else v for v in (m.param1, m.param2, m.param3, m.param4, m.z)]
        return cls(m.frame, m.command, f[0], f[1], f[2], f[3], x, y, f[4])


def profile_from_items(items: list[Item], vmin: float, vmax: float, ceil_max: float):
    """Items -> (AscentProfile, waypoint item seqs) by the dialect's rules; raises MissionError."""
    segments, wp_seqs = ascent.decode(items, ascent.Limits(vmin, vmax, ceil_max))
    return AscentProfile(segments), wp_seqs


def items_from_profile(profile: AscentProfile) -> tuple[list[Item], list[int]]:
    items = [Item(e.frame, e.command, e.param1, e.param2, e.param3, 0.0, 0, 0, e.z)
             for e in ascent.encode(profile.segments)]
    return items, [i for i, it in enumerate(items) if it.command == M.MAV_CMD_NAV_WAYPOINT]
