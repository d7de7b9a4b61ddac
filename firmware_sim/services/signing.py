"""MAVLink 2 message signing for the ground link.

With a key, every outgoing frame is signed and every incoming frame must carry a
valid signature with a fresh timestamp. Rejected frames are dropped before any
service sees them and counted in ``GroundLink.stats`` by why (``rejected_unsigned``,
``rejected_bad_signature``, ``rejected_replay``) and by what they tried
(``rejected_commands``, ``rejected_param_writes``, ``rejected_mission_uploads``,
``rejected_other``).

Policy (strict, like ArduPilot's): nothing unsigned is accepted except
RADIO_STATUS (injected by radios that cannot sign) and, only with
``allow_unsigned_heartbeat=True`` (CLI ``--allow-unsigned-heartbeat``), HEARTBEAT
so that a ground station that cannot sign still shows up as a link peer. Those
heartbeats do count for ``link_up``; commands still need signatures.

pymavlink's own ``check_signature`` records a stream's timestamp *before* it
compares the signature, so one forged frame with a far-future timestamp would
lock the real GCS out. The check here verifies the signature first.

Future bound: a correctly signed frame stamped more than ``MAX_AHEAD_S`` (60 s)
ahead of the vehicle's own clock is rejected (``rejected_future``) and moves no
timestamp. Without the bound, one frame from a key holder with a wrong clock
(stamped a year ahead) would advance the vehicle's timestamp by a year, and every
new, correctly timed stream would then read as a replay until that year had passed.
The vehicle's clock must therefore be within 60 s of the ground station's (SITL:
the same machine; hardware: GPS time).

Key file: exactly 32 raw bytes, or a text file holding 64 hex digits.
"""

from __future__ import annotations

import hashlib
import logging
import struct

from mavlink_dialect import mavlink
from mavlink_dialect.signing_key import check_key

log = logging.getLogger(__name__)

#: Signing timestamps count 10 µs since 2015-01-01T00:00:00Z.
_EPOCH_2015_US = 1_420_070_400_000_000
#: A new stream may start at most this far behind our timestamp (MAVLink spec: 1 minute).
_NEW_STREAM_SLACK = 6_000_000
#: Largest lead of a signed timestamp over the vehicle's clock.
MAX_AHEAD_S = 60.0
_MAX_AHEAD = int(MAX_AHEAD_S * 100_000)

_COMMANDS = {mavlink.MAVLINK_MSG_ID_COMMAND_LONG, mavlink.MAVLINK_MSG_ID_COMMAND_INT}
_PARAM_WRITES = {mavlink.MAVLINK_MSG_ID_PARAM_SET}
_MISSION_UPLOADS = {
    mavlink.MAVLINK_MSG_ID_MISSION_COUNT,
    mavlink.MAVLINK_MSG_ID_MISSION_ITEM,
    mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT,
    mavlink.MAVLINK_MSG_ID_MISSION_CLEAR_ALL,
    mavlink.MAVLINK_MSG_ID_MISSION_WRITE_PARTIAL_LIST,
    mavlink.MAVLINK_MSG_ID_MISSION_SET_CURRENT,
}

STAT_KEYS = (
    "rejected_unsigned",
    "rejected_bad_signature",
    "rejected_replay",
    "rejected_future",
    "rejected_commands",
    "rejected_param_writes",
    "rejected_mission_uploads",
    "rejected_other",
    "accepted_unsigned",
)


def signing_timestamp(unix_us: int) -> int:
    return max(0, (unix_us - _EPOCH_2015_US) // 10)


def _msg_id(msgbuf: bytearray) -> int:
    if msgbuf[0] == mavlink.PROTOCOL_MARKER_V2:
        return msgbuf[7] | (msgbuf[8] << 8) | (msgbuf[9] << 16)
    return msgbuf[5]


class SigningGuard:
    """Installs signing on a pymavlink codec and counts what it rejects."""

    def __init__(self, mav, key: bytes, *, stats: dict, unix_us: int, allow_unsigned_heartbeat: bool = False):
        self.key = check_key(key)
        self.mav = mav
        self.stats = stats
        for k in STAT_KEYS:
            stats.setdefault(k, 0)
        self.allow_unsigned_heartbeat = allow_unsigned_heartbeat
        self._streams: dict[tuple[int, int, int], int] = {}
        self._signed_frame_failed = False
        s = mav.signing
        s.secret_key = self.key
        s.sign_outgoing = True
        s.link_id = 0
        s.timestamp = self._clock_ts = signing_timestamp(unix_us)
        s.allow_unsigned_callback = self._allow_unsigned
        mav.check_signature = self._check  # instance attribute overrides the codec's method

    def tick(self, unix_us: int) -> None:
        """Keep the outgoing timestamp no earlier than the vehicle's clock."""
        self._clock_ts = signing_timestamp(unix_us)
        self.mav.signing.timestamp = max(self.mav.signing.timestamp, self._clock_ts)

    def _count(self, why: str, msg_id: int) -> None:
        self.stats[why] += 1
        if msg_id in _COMMANDS:
            self.stats["rejected_commands"] += 1
        elif msg_id in _PARAM_WRITES:
            self.stats["rejected_param_writes"] += 1
        elif msg_id in _MISSION_UPLOADS:
            self.stats["rejected_mission_uploads"] += 1
        else:
            self.stats["rejected_other"] += 1
        log.debug("signing: %s msg %d", why, msg_id)

    def _check(self, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        msg_id = _msg_id(msgbuf)
        h = hashlib.sha256()
        h.update(self.key)
        h.update(msgbuf[:-6])
        if h.digest()[:6] != bytes(msgbuf[-6:]):
            self._signed_frame_failed = True
            self._count("rejected_bad_signature", msg_id)
            return False
        tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
        timestamp = tlow + (thigh << 32)
        if timestamp > self._clock_ts + _MAX_AHEAD:
            self._signed_frame_failed = True
            self._count("rejected_future", msg_id)
            return False
        stream = (msgbuf[-13], src_system, src_component)
        last = self._streams.get(stream)
        stale = timestamp <= last if last is not None else timestamp + _NEW_STREAM_SLACK < self.mav.signing.timestamp
        if stale:
            self._signed_frame_failed = True
            self._count("rejected_replay", msg_id)
            return False
        self._streams[stream] = timestamp
        self.mav.signing.timestamp = max(self.mav.signing.timestamp, timestamp)
        return True

    def _allow_unsigned(self, _mav, msg_id: int) -> bool:
        # pymavlink also asks this callback after a *signed* frame failed _check.
        if self._signed_frame_failed:
            self._signed_frame_failed = False
            return False
        if msg_id == mavlink.MAVLINK_MSG_ID_RADIO_STATUS or (
            self.allow_unsigned_heartbeat and msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT
        ):
            self.stats["accepted_unsigned"] += 1
            return True
        self._count("rejected_unsigned", msg_id)
        return False
