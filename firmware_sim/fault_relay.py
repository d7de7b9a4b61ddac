"""Relay of run-time fault-injection requests: ground station -> vehicle -> plant, and the plant's answers back.

MAV_CMD_AIRSHIP_FAULT (params: action, target or fault id, kind, magnitude, duration_s,
start delay s, onset altitude m with 0 = none) is checked against the fault contract
(:mod:`mavlink_dialect.faults`: the kinds of each target, the magnitude range of each kind,
the limits of duration, delay and onset altitude), so a request the plant would reject is
DENIED here with its reason instead of ACCEPTED and refused later. A valid one is forwarded
to the plant over the HIL link as AIRSHIP_FAULT and ACCEPTED. The plant's STATUSTEXT answers
come back over the HIL link and go to every ground link as vehicle events prefixed "plant: ".
The plant owns the faults, so this works the same for the in-process plant and an external
``airship-plant hil`` process.
"""

from __future__ import annotations

import math

from mavlink_dialect import mavlink
from mavlink_dialect.faults import check_command, onset_altitude

M = mavlink
_CHUNKS_MAX = 8  # the longest plant answer joined (400 bytes)


class FaultRelay:
    def __init__(self, link, emit):
        self.link = link  # the HIL link (mavlink_dialect.transport)
        self.emit = emit  # (severity, text) -> vehicle event
        self.forwarded = 0
        self._chunks: tuple | None = None  # (id, severity, parts) of a chunked plant answer being joined

    def request(self, params: tuple) -> tuple[bool, str]:
        """COMMAND_LONG params p1..p7 of MAV_CMD_AIRSHIP_FAULT; (accepted, reason)."""
        why = check_command(params)
        if why:
            return False, why
        action, p2, kind, mag, dur, delay, alt = params
        if action == M.AIRSHIP_FAULT_ACTION_INJECT:
            alt = onset_altitude(alt)
            msg = M.MAVLink_airship_fault_message(int(action), int(p2), int(kind), 0, mag, dur, delay,
                                                  math.nan if alt is None else alt)
        elif action == M.AIRSHIP_FAULT_ACTION_CLEAR:
            msg = M.MAVLink_airship_fault_message(int(action), 0, 0, int(p2), 0.0, 0.0, 0.0, math.nan)
        else:  # list
            msg = M.MAVLink_airship_fault_message(int(action), 0, 0, 0, 0.0, 0.0, 0.0, math.nan)
        self.link.send(msg)
        self.forwarded += 1
        return True, ""

    def on_plant_text(self, msg) -> None:
        """One STATUSTEXT of the plant; MAVLink 2 chunks (id != 0) are joined until a chunk shorter than 50
        bytes ends the text (at most _CHUNKS_MAX chunks; a new id flushes an unfinished text)."""
        raw = msg.text if isinstance(msg.text, (bytes, bytearray)) else str(msg.text).encode("utf-8", "replace")
        raw = bytes(raw).split(b"\x00", 1)[0]
        text_id = getattr(msg, "id", 0) or 0
        if not text_id:
            self._flush_chunks()
            self._say(int(msg.severity), raw)
            return
        if self._chunks is not None and self._chunks[0] != text_id:
            self._flush_chunks()
        if self._chunks is None:
            self._chunks = (text_id, int(msg.severity), [])
        parts = self._chunks[2]
        parts.append(raw)
        if len(raw) < 50 or len(parts) >= _CHUNKS_MAX:
            self._flush_chunks()

    def _flush_chunks(self) -> None:
        if self._chunks is not None:
            _, severity, parts = self._chunks
            self._chunks = None
            self._say(severity, b"".join(parts))

    def _say(self, severity: int, raw: bytes) -> None:
        self.emit(severity, "plant: " + raw.decode("utf-8", "replace"))
