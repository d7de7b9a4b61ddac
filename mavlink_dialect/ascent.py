"""The ascent profile and its MAVLink mission form: one encoding, one set of rules.

Both the vehicle (``firmware_sim.mission`` / the mission service) and the ground
station (``gcs.trajectory``) use these functions, so a mission one side accepts
the other side accepts too, with the same reason when it does not.

Mission form: each segment is the item pair
``MAV_CMD_DO_CHANGE_SPEED(frame MISSION, param1 = 2 "climb", param2 = v m/s, param3 = -1)``
then ``MAV_CMD_NAV_WAYPOINT(frame GLOBAL_RELATIVE_ALT[_INT], z = segment top in m)``;
seq starts at 0 (no home item). A waypoint without a speed item of its own keeps
the previous speed.

Rules, first failure wins (MAV_MISSION_RESULT in brackets):

* speed type not 2 (climb) [INVALID_PARAM1];
* climb speed not finite, not > 0, or outside the limits [INVALID_PARAM2];
* altitude not finite or not > 0, above the ceiling limit, or not above the
  previous segment's [INVALID_PARAM7];
* waypoint before any speed, trailing speed item, no waypoint at all [INVALID_SEQUENCE];
* waypoint frame other than GLOBAL_RELATIVE_ALT[_INT] [UNSUPPORTED_FRAME];
* any other command [UNSUPPORTED].

The limits (climb speed range, ceiling) are the vehicle's parameters
ASC_VMIN_MPS, ASC_VMAX_MPS and ASC_CEIL_MAX_M; without them only the
structural rules apply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple, Protocol

from mavlink_dialect.bindings import load

_M = load()

SPEED_TYPE_CLIMB = 2
WAYPOINT_FRAMES = (_M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, _M.MAV_FRAME_GLOBAL_RELATIVE_ALT)


@dataclass(frozen=True)
class Segment:
    """Climb at ``climb_mps`` up to ``top_altitude_m``."""

    top_altitude_m: float
    climb_mps: float


@dataclass(frozen=True)
class Limits:
    climb_min_mps: float
    climb_max_mps: float
    ceiling_max_m: float


class ProfileError(ValueError):
    """A profile or mission that breaks a rule; ``result`` is the MAV_MISSION_RESULT to answer with."""

    def __init__(self, result: int, text: str):
        super().__init__(text)
        self.result = result


class MissionItemLike(Protocol):
    frame: int
    command: int
    param1: float
    param2: float
    z: float


class EncodedItem(NamedTuple):
    """The MISSION_ITEM_INT fields of one encoded item (x, y unused: 0)."""

    frame: int
    command: int
    param1: float
    param2: float
    param3: float
    z: float


def check_segments(segments: Iterable[Segment], limits: Limits | None = None, where: str = "segment") -> None:
    """Raise ProfileError at the first segment that breaks a rule."""
    segments = tuple(segments)
    if not segments:
        raise ProfileError(_M.MAV_MISSION_INVALID_SEQUENCE, "profile has no segments")
    prev = 0.0
    for i, s in enumerate(segments):
        _check_climb(f"{where} {i}", s.climb_mps, limits)
        _check_altitude(f"{where} {i}", s.top_altitude_m, prev, limits)
        prev = s.top_altitude_m


def _check_climb(label: str, v: float, limits: Limits | None) -> None:
    if not (math.isfinite(v) and v > 0):
        raise ProfileError(_M.MAV_MISSION_INVALID_PARAM2, f"{label}: climb {v:g} m/s must be finite and > 0")
    if limits is not None and not limits.climb_min_mps <= v <= limits.climb_max_mps:
        raise ProfileError(_M.MAV_MISSION_INVALID_PARAM2,
                           f"{label}: climb {v:g} m/s outside [{limits.climb_min_mps:g}, {limits.climb_max_mps:g}]")


def _check_altitude(label: str, alt: float, prev: float, limits: Limits | None) -> None:
    if not (math.isfinite(alt) and alt > 0):
        raise ProfileError(_M.MAV_MISSION_INVALID_PARAM7, f"{label}: altitude {alt:g} m invalid")
    if limits is not None and alt > limits.ceiling_max_m:
        raise ProfileError(_M.MAV_MISSION_INVALID_PARAM7,
                           f"{label}: altitude {alt:g} m above the limit {limits.ceiling_max_m:g} m")
    if alt <= prev:
        raise ProfileError(_M.MAV_MISSION_INVALID_PARAM7,
                           f"{label}: altitude {alt:g} m must increase (previous {prev:g} m)")


def encode(segments: Iterable[Segment]) -> list[EncodedItem]:
    items = []
    for s in segments:
        items.append(EncodedItem(_M.MAV_FRAME_MISSION, _M.MAV_CMD_DO_CHANGE_SPEED, float(SPEED_TYPE_CLIMB),
                                 float(s.climb_mps), -1.0, 0.0))
        items.append(EncodedItem(_M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, _M.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0,
                                 float(s.top_altitude_m)))
    return items


def decode(items: Iterable[MissionItemLike], limits: Limits | None = None) -> tuple[tuple[Segment, ...], list[int]]:
    """Items -> (segments, seq of each segment's waypoint); raises ProfileError."""
    segments: list[Segment] = []
    wp_seqs: list[int] = []
    speed = None
    speed_unused = False
    prev_alt = 0.0
    for seq, it in enumerate(items):
        label = f"item {seq}"
        if it.command == _M.MAV_CMD_DO_CHANGE_SPEED:
            if it.param1 != SPEED_TYPE_CLIMB:
                raise ProfileError(_M.MAV_MISSION_INVALID_PARAM1,
                                   f"{label}: speed type {it.param1:g}, expected {SPEED_TYPE_CLIMB} (climb)")
            _check_climb(label, it.param2, limits)
            speed, speed_unused = float(it.param2), True
        elif it.command == _M.MAV_CMD_NAV_WAYPOINT:
            if it.frame not in WAYPOINT_FRAMES:
                raise ProfileError(_M.MAV_MISSION_UNSUPPORTED_FRAME, f"{label}: frame {it.frame} unsupported")
            alt = float(it.z)
            _check_altitude(label, alt, prev_alt, limits)
            if speed is None:
                raise ProfileError(_M.MAV_MISSION_INVALID_SEQUENCE, f"{label}: waypoint before any climb speed")
            segments.append(Segment(alt, speed))
            wp_seqs.append(seq)
            prev_alt, speed_unused = alt, False
        else:
            raise ProfileError(_M.MAV_MISSION_UNSUPPORTED, f"{label}: command {it.command} unsupported")
    if speed_unused or not segments:
        raise ProfileError(_M.MAV_MISSION_INVALID_SEQUENCE, "mission must end with a waypoint")
    return tuple(segments), wp_seqs
