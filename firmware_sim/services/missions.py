"""Mission protocol: the ascent profile as a MAVLink mission.

Items (encoding and rules in :mod:`mavlink_dialect.ascent`, shared with the GCS; the item record
and its conversions in :mod:`firmware_sim.services.mission_items`): MAV_CMD_DO_CHANGE_SPEED
(param1 = 2 "climb", param2 = v m/s) followed by MAV_CMD_NAV_WAYPOINT (frame
GLOBAL_RELATIVE_ALT[_INT], z = segment top in m); each (speed, waypoint) pair is one
AscentSegment. A waypoint without a speed item of its own keeps the previous speed.
seq starts at 0 (no home item).

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(seq) ... MISSION_ITEM_INT (legacy
MISSION_ITEM accepted too) -> MISSION_ACK. Items may arrive out of order or
twice; every item with a valid seq is kept, and a new item is answered with a
request for the lowest missing seq unless that one is already requested (a
duplicate item gets no answer of its own, so a doubled request cannot double
every later exchange). Re-requests run on the injected monotonic clock (the GCS
lives in wall time, whatever the sim speed-up or lockstep). The wait ``rerequest_s()``
is ``RTT_FACTOR`` x this link's request -> item round trip, at least ``REREQUEST_S``
(PX4's 250 ms) and at most ``REREQUEST_MAX_S``, so a slow link gets no duplicate
requests when nothing is lost. The round trip is measured on exchanges without a
re-request only (Karn's rule: after one, which request an item answers is unknown),
rises at once and falls gradually; an exchange that needed a re-request doubles
the wait until the next clean one. The first ``FAST_RETRIES`` re-requests of an
item come one wait apart (MAVSDK gives up on an item once its sends of it and its
0.5 s silences add up to 5), later ones twice as far apart each time, at most
``REREQUEST_MAX_S``. After ``MAX_RETRIES`` re-requests without an item,
MISSION_ACK OPERATION_CANCELLED ends the upload (about 10 s after the last item,
15 s at most). A late duplicate after the end is answered with the same final
MISSION_ACK.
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
MISSION_SET_CURRENT: the current segment follows the altitude (a segment is a
climb speed up to a top altitude), so no other segment can be made current. A seq
within the current segment (its speed item or its waypoint) changes nothing and
is accepted as PX4 accepts: a MISSION_CURRENT with that seq at once (MAVSDK waits
for exactly that). Any other seq is refused with a STATUSTEXT and a MISSION_CURRENT
saying the current seq, at most once per ``SET_CURRENT_REFUSAL_S`` per link
(monotonic clock): MAVSDK repeats its request on every MISSION_CURRENT that does
not match, without limit, and an answer to each would make a loop. The 1 Hz
MISSION_CURRENT stream goes on regardless.
MISSION_CURRENT (stream) and MISSION_ITEM_REACHED carry the *item* seq of the
current / reached segment's waypoint. The vehicle reports
``mission_seq_current`` / ``mission_seq_reached`` in canonical item numbers
(segment i = items 2i, 2i+1); they are mapped back to the segment and then to the
seq of that segment's waypoint in the list as uploaded.
"""

from __future__ import annotations

import dataclasses
import logging

from firmware_sim.mission import AscentProfile
from firmware_sim.services.mission_items import Item, MissionError, items_from_profile, profile_from_items
from mavlink_dialect import mavlink

M = mavlink
log = logging.getLogger(__name__)

REREQUEST_S = 0.25
REREQUEST_MAX_S = 1.5
RTT_FACTOR = 2.0
RTT_GAIN = 0.25  # smoothing of the round-trip estimate (TCP's 1/8 adapts too slowly for one short upload)
FAST_RETRIES = 3
MAX_RETRIES = 9  # 3 x 0.25 + 0.5 + 1 + 5 x 1.5 = 9.75 s of silence at the shortest wait
SET_CURRENT_REFUSAL_S = 1.0
MAX_ITEMS = 128
FINAL_ACK_WINDOW_S = 20.0  # a GCS resending its last item for ~15 s (lossy link) still gets the ACK
_UPLOAD_TYPES = ("MISSION_ITEM_INT", "MISSION_ITEM")

__all__ = ["Item", "MissionError", "MissionService", "items_from_profile", "profile_from_items"]


@dataclasses.dataclass
class _Upload:
    src: tuple[int, int]
    count: int
    items: dict
    req_seq: int = -1  # the seq requested last
    req_count: int = 0  # how often it was requested
    req_first_s: float = 0.0  # when it was first requested
    req_last_s: float = 0.0  # when it was last (re-)requested
    retries: int = 0  # re-requests since the last item from the GCS


class MissionService:
    def __init__(self, gl):
        self.gl = gl
        self._items: list[Item] = []
        self._wp_seqs: list[int] = []
        self._items_profile = None
        self._upload: _Upload | None = None
        self._final: tuple | None = None  # (src, count, result, time_s) of the last finished upload
        self._reached = -1
        self._rtt_s: float | None = None  # request -> item round trip on this link, from clean exchanges
        self._wait_s = REREQUEST_S  # before the first re-request of an item (rerequest_s)
        self._refused_s: float | None = None  # when the last set-current refusal was answered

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

    def rerequest_s(self) -> float:
        """Wait before the first re-request of an item: a little over a round trip of this link."""
        return self._wait_s

    def service(self, tel) -> None:
        up = self._upload
        if up is not None:
            now = self.gl.clock.monotonic_s()
            backoff = 2 ** max(0, up.retries - FAST_RETRIES + 1)
            if now - up.req_last_s >= min(self._wait_s * backoff, REREQUEST_MAX_S):
                if up.retries >= MAX_RETRIES:
                    self._upload = None
                    self.gl.stats["mission_uploads_cancelled"] += 1
                    self._ack(up.src, M.MAV_MISSION_OPERATION_CANCELLED)
                    self.gl.statustext(M.MAV_SEVERITY_WARNING, "Mission upload timed out; old mission kept")
                else:
                    up.retries += 1
                    self.gl.stats["mission_rerequests"] += 1
                    self._request_next(up, now, again=True)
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

    def mission_current_msg(self, tel, make=None, seq: int | None = None):
        """MISSION_CURRENT now; ``make`` builds it from its fields (a stream's maker; default the class);
        ``seq`` instead of the current segment's waypoint (a set-current answer)."""
        items, wp = self._current_items()
        if seq is None:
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
            self._on_set_current(msg.seq)

    # --- set current ------------------------------------------------------------------
    def set_current(self, seq: int, tel=None) -> tuple[bool, str]:
        """Can item ``seq`` be made current? Only within the current segment, where it changes nothing."""
        items, wp = self._current_items()
        if not 0 <= seq < len(items):
            return False, f"Set-current {seq}: not in the mission ({len(items)} items)"
        tel = tel if tel is not None else self.gl.telemetry()
        cur = self._segment(getattr(tel, "mission_seq_current", 1))
        seg = next(i for i, w in enumerate(wp) if w >= seq)  # the list ends with a waypoint
        if seg == cur:
            return True, ""
        return False, f"Set-current {seq} refused: segments follow altitude"  # <= 50 bytes: one STATUSTEXT

    def _on_set_current(self, seq: int) -> None:
        tel = self.gl.telemetry()
        ok, reason = self.set_current(seq, tel)
        if ok:
            self.gl.send(self.mission_current_msg(tel, seq=seq))
            return
        now = self.gl.clock.monotonic_s()
        if self._refused_s is not None and now - self._refused_s < SET_CURRENT_REFUSAL_S:
            return  # a client repeating on every MISSION_CURRENT: the stream answers it
        self._refused_s = now
        self.gl.statustext(M.MAV_SEVERITY_WARNING, reason)
        self.gl.send(self.mission_current_msg(tel))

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
        self._upload = _Upload(src, count, {})
        self.gl.stats["mission_uploads_started"] += 1
        self._request_next(self._upload, self.gl.clock.monotonic_s())

    def _request_next(self, up: _Upload, now: float, again: bool = False) -> None:
        """Request the lowest missing seq; unless ``again``, not if it is the one requested last."""
        seq = next(i for i in range(up.count) if i not in up.items)
        if seq != up.req_seq:
            up.req_seq, up.req_count, up.req_first_s, up.retries = seq, 0, now, 0
        elif not again:
            return
        up.req_count += 1
        up.req_last_s = now
        self.gl.send(self.gl.mav.mission_request_int_encode(up.src[0], up.src[1], seq, M.MAV_MISSION_TYPE_MISSION))

    def _learn_wait(self, up: _Upload, now: float) -> None:
        """The item requested last arrived: adapt the wait before a re-request to the link (Karn's rule)."""
        if up.req_count > 1:  # answer to which request? The round trip is unknown: wait longer
            self._wait_s = min(2 * self._wait_s, REREQUEST_MAX_S)
            return
        sample, rtt = now - up.req_first_s, self._rtt_s
        # Up at once (a wait shorter than the round trip doubles every request), down gradually.
        self._rtt_s = sample if rtt is None or sample > rtt else rtt + RTT_GAIN * (sample - rtt)
        self._wait_s = min(max(RTT_FACTOR * self._rtt_s, REREQUEST_S), REREQUEST_MAX_S)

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
        now = self.gl.clock.monotonic_s()
        up.retries = 0  # the GCS is there: the wait for it starts again
        result = None
        if msg.seq == up.req_seq and msg.seq not in up.items:
            self._learn_wait(up, now)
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
                self._request_next(up, now)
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
