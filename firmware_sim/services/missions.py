"""Mission protocol: the ascent profile as a MAVLink mission.

Items (encoding and rules in :mod:`mavlink_dialect.ascent`, shared with the GCS): MAV_CMD_DO_CHANGE_SPEED (param1 = 2 "climb", param2 = v m/s)
followed by MAV_CMD_NAV_WAYPOINT (frame GLOBAL_RELATIVE_ALT[_INT], z = segment top
in m); each (speed, waypoint) pair is one AscentSegment. A waypoint without a
speed item of its own keeps the previous speed. seq starts at 0 (no home item).

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(seq) ... MISSION_ITEM_INT (legacy
MISSION_ITEM accepted too) -> MISSION_ACK. Items may arrive out of order or
twice; every item with a valid seq is kept, and the next request is for the
lowest missing seq. Without an item for ``ITEM_TIMEOUT_S`` (monotonic clock: the
GCS lives in wall time, whatever the sim speed-up) the request is repeated, up
to ``MAX_RETRIES`` times, each ``ITEM_TIMEOUT_S`` after the last; then MISSION_ACK
OPERATION_CANCELLED ends the upload (1.5 s x 6 = 9 s after the last item).
A late duplicate after the end is answered with the same final MISSION_ACK.
Validation, first failure wins, the old mission is kept:

=====================================================  ===============================
problem                                                MISSION_ACK type
=====================================================  ===============================
speed type not 2 (climb)                               MAV_MISSION_INVALID_PARAM1
climb speed outside [ASC_VMIN_MPS, ASC_VMAX_MPS]       MAV_MISSION_INVALID_PARAM2
altitude not above the previous one (non-monotonic)    MAV_MISSION_INVALID_PARAM7
altitude above ASC_CEIL_MAX_M, or not finite/positive  MAV_MISSION_INVALID_PARAM7
waypoint before any speed, speed with no waypoint      MAV_MISSION_INVALID_SEQUENCE
latitude not finite or beyond +-90 deg                 MAV_MISSION_INVALID_PARAM5_X
longitude not finite or beyond +-180 deg               MAV_MISSION_INVALID_PARAM6_Y
waypoint frame other than GLOBAL_RELATIVE_ALT[_INT]    MAV_MISSION_UNSUPPORTED_FRAME
other commands; fence/rally mission types              MAV_MISSION_UNSUPPORTED
more than MAX_ITEMS items                              MAV_MISSION_NO_SPACE
vehicle refuses the profile (e.g. in flight)           MAV_MISSION_DENIED
=====================================================  ===============================

Download: MISSION_REQUEST_LIST -> MISSION_COUNT, then MISSION_REQUEST_INT
answered with MISSION_ITEM_INT (legacy MISSION_REQUEST with MISSION_ITEM). The
items read back are those uploaded, or the canonical pairs of the vehicle's
profile when it was changed some other way.
CLEAR_ALL: the vehicle always flies some profile, so clearing restores the
default (``AscentProfile.paper()``) and the list reads back as that profile.
MISSION_CURRENT (stream) and MISSION_ITEM_REACHED carry the *item* seq of the
current / reached segment's waypoint. The vehicle reports
``mission_seq_current`` / ``mission_seq_reached`` in canonical item numbers
(segment i = items 2i, 2i+1); they are mapped back to the segment and then to the
seq of that segment's waypoint in the list as uploaded.
"""

from __future__ import annotations

import dataclasses
import logging
import math

from firmware_sim.mission import AscentProfile
from firmware_sim.services.params import float32_decimal
from mavlink_dialect import ascent, mavlink
from mavlink_dialect.ascent import ProfileError

M = mavlink
log = logging.getLogger(__name__)

ITEM_TIMEOUT_S = 1.5
MAX_RETRIES = 5
MAX_ITEMS = 128
FINAL_ACK_WINDOW_S = 20.0  # a GCS resending its last item for ~15 s (lossy link) still gets the ACK
_UPLOAD_TYPES = ("MISSION_ITEM_INT", "MISSION_ITEM")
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


@dataclasses.dataclass
class _Upload:
    src: tuple[int, int]
    count: int
    items: dict
    last_s: float
    retries: int = 0


class MissionService:
    def __init__(self, gl):
        self.gl = gl
        self._items: list[Item] = []
        self._wp_seqs: list[int] = []
        self._items_profile = None
        self._upload: _Upload | None = None
        self._final: tuple | None = None  # (src, count, result, time_s) of the last finished upload
        self._reached = -1

    # --- the stored list --------------------------------------------------------------
    def _current_items(self) -> tuple[list[Item], list[int]]:
        profile = self.gl.vehicle.profile
        if profile != self._items_profile:
            self._items, self._wp_seqs = items_from_profile(profile)
            self._items_profile = profile
        return self._items, self._wp_seqs

    def _limits(self) -> tuple[float, float, float]:
        p = self.gl.vehicle.params
        return p.get("ASC_VMIN_MPS"), p.get("ASC_VMAX_MPS"), p.get("ASC_CEIL_MAX_M")

    def _ack(self, src, result: int, mission_type: int = M.MAV_MISSION_TYPE_MISSION) -> None:
        self.gl.send(self.gl.mav.mission_ack_encode(src[0], src[1], result, mission_type))

    # --- per tick ---------------------------------------------------------------------
    @property
    def uploading(self) -> bool:
        """An upload is in progress (its items are re-requested on a timeout by ``service``)."""
        return self._upload is not None

    def service(self, tel) -> None:
        up = self._upload
        if up is not None and self.gl.clock.monotonic_s() - up.last_s >= ITEM_TIMEOUT_S:
            if up.retries >= MAX_RETRIES:
                self._upload = None
                self.gl.stats["mission_uploads_cancelled"] += 1
                self._ack(up.src, M.MAV_MISSION_OPERATION_CANCELLED)
                self.gl.statustext(M.MAV_SEVERITY_WARNING, "Mission upload timed out; old mission kept")
            else:
                up.retries += 1
                up.last_s = self.gl.clock.monotonic_s()  # the next re-request is ITEM_TIMEOUT_S from this one
                self.gl.stats["mission_rerequests"] += 1
                self._request_next(up)
        if tel is not None:
            self._check_reached(tel)

    @staticmethod
    def _segment(canonical_seq: int) -> int:
        return (int(canonical_seq) - 1) // 2  # -1 -> -1 (none), 1 -> 0, 3 -> 1 ...

    def _resync_reached(self) -> None:
        # A new list (in flight too) must not re-announce what the vehicle reached before it.
        self._reached = self._segment(getattr(self.gl.telemetry(), "mission_seq_reached", -1))

    def _check_reached(self, tel) -> None:
        reached = self._segment(getattr(tel, "mission_seq_reached", -1))
        if reached < self._reached:
            self._reached = reached  # new flight / new mission
        _, wp = self._current_items()
        while self._reached < reached:
            self._reached += 1
            if 0 <= self._reached < len(wp):
                self.gl.send(self.gl.mav.mission_item_reached_encode(wp[self._reached]))

    def mission_current_msg(self, tel, make=None):
        """MISSION_CURRENT now; ``make`` builds it from its fields (a stream's maker; default the class)."""
        items, wp = self._current_items()
        cur = self._segment(getattr(tel, "mission_seq_current", 1))
        seq = wp[cur] if 0 <= cur < len(wp) else 0
        done = self._segment(getattr(tel, "mission_seq_reached", -1)) >= len(wp) - 1
        if tel.phase in (M.AIRSHIP_PHASE_IDLE, M.AIRSHIP_PHASE_ARMED):
            state = M.MISSION_STATE_NOT_STARTED
        elif tel.phase == M.AIRSHIP_PHASE_HOLD and done:
            state = M.MISSION_STATE_COMPLETE
        elif tel.phase == M.AIRSHIP_PHASE_HOLD:
            state = M.MISSION_STATE_PAUSED
        else:
            state = M.MISSION_STATE_ACTIVE
        return (make or self.gl.mav.mission_current_encode)(seq, len(items), state, 0)

    # --- messages ---------------------------------------------------------------------
    def handle(self, msg) -> None:
        if not self.gl.addressed_to_me(msg):
            return
        t = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", M.MAV_MISSION_TYPE_MISSION)
        if t == "MISSION_COUNT":
            self._on_count(src, msg.count, mtype)
        elif t in _UPLOAD_TYPES:
            self._on_item(src, msg)
        elif t == "MISSION_REQUEST_LIST":
            n = len(self._current_items()[0]) if mtype == M.MAV_MISSION_TYPE_MISSION else 0
            self.gl.send(self.gl.mav.mission_count_encode(src[0], src[1], n, mtype))
        elif t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._on_request(src, msg, mtype)
        elif t == "MISSION_CLEAR_ALL":
            self._on_clear(src, mtype)
        elif t == "MISSION_ACK":
            up = self._upload
            if up is not None and up.src == src:
                self._upload = None  # the GCS cancelled its upload
                self.gl.stats["mission_uploads_cancelled"] += 1
        elif t == "MISSION_SET_CURRENT":
            self.gl.statustext(M.MAV_SEVERITY_WARNING, "Mission set-current unsupported: segments follow altitude")
            self.gl.send(self.mission_current_msg(self.gl.vehicle.telemetry()))

    def _on_count(self, src, count: int, mtype: int) -> None:
        if mtype != M.MAV_MISSION_TYPE_MISSION:
            self._ack(src, M.MAV_MISSION_UNSUPPORTED, mtype)
            return
        up = self._upload
        if up is not None and up.src != src:
            self._ack(src, M.MAV_MISSION_DENIED)  # another GCS is uploading
            self.gl.statustext(M.MAV_SEVERITY_WARNING, "Mission upload denied: another upload in progress")
            return
        if count == 0:
            self._upload = None
            self._on_clear(src, mtype)
            return
        if count > MAX_ITEMS:
            if up is not None:  # this GCS's own upload in progress ends with the refusal (old mission kept)
                self._upload = self._final = None
                self.gl.stats["mission_uploads_rejected"] += 1
            self._ack(src, M.MAV_MISSION_NO_SPACE)
            self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Mission rejected: {count} items, at most {MAX_ITEMS}")
            return
        self._final = None
        self._upload = _Upload(src, count, {}, self.gl.clock.monotonic_s())
        self.gl.stats["mission_uploads_started"] += 1
        self._request_next(self._upload)

    def _request_next(self, up: _Upload) -> None:
        seq = next(i for i in range(up.count) if i not in up.items)
        self.gl.send(self.gl.mav.mission_request_int_encode(up.src[0], up.src[1], seq, M.MAV_MISSION_TYPE_MISSION))

    def _on_item(self, src, msg) -> None:
        up = self._upload
        if up is None or up.src != src:
            fin = self._final
            if fin is not None and fin[0] == src and msg.seq < fin[1] and \
                    self.gl.clock.monotonic_s() - fin[3] < FINAL_ACK_WINDOW_S:
                self._ack(src, fin[2])  # our final ACK was lost: say it again
            return
        if getattr(msg, "mission_type", 0) != M.MAV_MISSION_TYPE_MISSION:
            return
        up.last_s = self.gl.clock.monotonic_s()
        up.retries = 0
        result = None
        if 0 <= msg.seq < up.count:
            if msg.seq in up.items:
                self.gl.stats["mission_items_duplicate"] += 1
            elif msg.seq != len(up.items) or any(i not in up.items for i in range(msg.seq)):
                self.gl.stats["mission_items_out_of_order"] += 1
            try:
                if msg.seq not in up.items:
                    up.items[msg.seq] = Item.from_msg(msg)
            except MissionError as exc:  # a bad item ends the upload with its error; the old mission stays
                self.gl.stats["mission_uploads_rejected"] += 1
                self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Mission rejected: {exc}")
                result = exc.result
        if result is None:
            if len(up.items) < up.count:
                self._request_next(up)
                return
            result = self._accept([up.items[i] for i in range(up.count)])
        self._upload = None
        self._final = (src, up.count, result, self.gl.clock.monotonic_s())
        self._ack(src, result)

    def _accept(self, items: list[Item]) -> int:
        try:
            profile, wp = profile_from_items(items, *self._limits())
            ok, reason = self.gl.vehicle.set_profile(profile)
            if not ok:
                raise MissionError(M.MAV_MISSION_DENIED, reason)
        except MissionError as exc:
            self.gl.stats["mission_uploads_rejected"] += 1
            self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Mission rejected: {exc}")
            return exc.result
        self._items, self._wp_seqs, self._items_profile = items, wp, self.gl.vehicle.profile
        self._resync_reached()
        self.gl.stats["mission_uploads_accepted"] += 1
        self.gl.statustext(M.MAV_SEVERITY_INFO, f"Mission accepted: {len(wp)} segments, top {profile.ceiling_m:.0f} m")
        return M.MAV_MISSION_ACCEPTED

    def _on_request(self, src, msg, mtype: int) -> None:
        items, _ = self._current_items()
        if mtype != M.MAV_MISSION_TYPE_MISSION or not 0 <= msg.seq < len(items):
            self._ack(src, M.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        it = items[msg.seq]
        current = 1 if msg.seq == 0 else 0
        if msg.get_type() == "MISSION_REQUEST":
            out = self.gl.mav.mission_item_encode(src[0], src[1], msg.seq, it.frame, it.command, current, 1,
                                                  it.param1, it.param2, it.param3, it.param4,
                                                  it.x / 1e7, it.y / 1e7, it.z, mtype)
        else:
            out = self.gl.mav.mission_item_int_encode(src[0], src[1], msg.seq, it.frame, it.command, current, 1,
                                                      it.param1, it.param2, it.param3, it.param4,
                                                      it.x, it.y, it.z, mtype)
        self.gl.send(out)

    def _on_clear(self, src, mtype: int) -> None:
        if mtype not in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_ALL):
            self._ack(src, M.MAV_MISSION_UNSUPPORTED, mtype)
            return
        ok, reason = self.gl.vehicle.set_profile(AscentProfile.paper())
        if not ok:
            self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Mission clear denied: {reason}")
            self._ack(src, M.MAV_MISSION_DENIED, mtype)
            return
        self._resync_reached()
        self.gl.statustext(M.MAV_SEVERITY_INFO, "Mission cleared: default profile restored")
        self._ack(src, M.MAV_MISSION_ACCEPTED, mtype)
