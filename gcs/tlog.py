"""Telemetry logs (.tlog): every frame received and sent, as MAVProxy/QGC write them.

Record = big-endian uint64 µs since the Unix epoch + the raw MAVLink frame
(``msg.get_msgbuf()``). pymavlink's ``mavutil.mavlink_connection(path)`` and
mavlogdump read it (custom messages once the airship dialect is loaded).
"""

from __future__ import annotations

import logging
import struct
from pathlib import Path
from typing import Iterator

from fastcrc.crc16 import mcrf4xx  # MAVLink's X.25 CRC (a declared dependency; pymavlink uses it too)

from mavlink_dialect import mavlink

log = logging.getLogger(__name__)

_STAMP = struct.Struct(">Q")
#: Bytes a frame needs before its length can be read (magic, length, MAVLink 2 flags).
_HEAD = 3
#: How far from the last good stamp a record with an unknown message id may be and still count as one.
_DAY_US = 86_400_000_000


class TlogWriter:
    """Write frames with wall-clock stamps.

    ``append=False`` (``fly``: one log per flight) starts a new file; the console's
    ``--tlog`` and ``log start`` append, as MAVProxy's ``--append-log`` does.

    Flush policy: the buffer goes to the OS (which keeps it across a SIGKILL of this
    process) on the first record or tick at least ``flush_period_s`` after the last
    flush, so a kill loses at most the last ``2 * flush_period_s`` = 0.5 s of frames.
    """

    def __init__(self, path: Path, clock, *, flush_period_s: float = 0.25, append: bool = True):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.clock = clock
        self.flush_period_s = flush_period_s
        self._f = open(self.path, "ab" if append else "wb", buffering=1 << 20)
        self._next_flush_s = clock.monotonic_s() + flush_period_s
        self.frames = 0

    def record(self, buf: bytes, direction: str = "in") -> None:
        self._f.write(_STAMP.pack(self.clock.epoch_us()) + bytes(buf))
        self.frames += 1
        now_s = self.clock.monotonic_s()
        if now_s >= self._next_flush_s:
            self._next_flush_s = now_s + self.flush_period_s
            self._f.flush()

    def tick(self, now_s: float) -> None:
        if now_s >= self._next_flush_s:
            self._next_flush_s = now_s + self.flush_period_s
            self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()


def attach(link, writer: TlogWriter) -> None:
    """Record everything ``link`` sends and receives (chains an existing on_bytes hook)."""
    prev = getattr(link, "on_bytes", None)
    if prev is None:
        link.on_bytes = writer.record
    else:
        def both(buf, direction):
            prev(buf, direction)
            writer.record(buf, direction)

        link.on_bytes = both


def _frame_len(buf: bytes, i: int) -> int:
    magic = buf[i]
    if magic == 0xFD:  # MAVLink 2: 10-byte header, payload, crc, optional 13-byte signature
        return 12 + buf[i + 1] + (13 if buf[i + 2] & 0x01 else 0)
    if magic == 0xFE:  # MAVLink 1
        return 8 + buf[i + 1]
    return -1


def _crc_ok(frame: bytes) -> bool | None:
    """The frame's X.25 CRC checks out (None: unknown message id, so it cannot be checked)."""
    if frame[0] == 0xFD:
        msgid, body_end = frame[7] | frame[8] << 8 | frame[9] << 16, 10 + frame[1]
    else:
        msgid, body_end = frame[5], 6 + frame[1]
    extra = _CRC_EXTRA.get(msgid)
    if extra is None:
        return None
    return mcrf4xx(extra, mcrf4xx(frame[1:body_end], 0xFFFF)) == frame[body_end] | frame[body_end + 1] << 8


#: CRC_EXTRA by message id, as the byte the CRC ends with (checked for every record read).
_CRC_EXTRA = {msgid: bytes((cls.crc_extra,)) for msgid, cls in mavlink.mavlink_map.items()}


def _resync(data: bytes, i: int, last_t_us: int | None) -> int:
    """The next record start after ``i``: a frame magic 8 bytes on whose frame has a valid CRC (or, for an
    unknown message id, whose stamp is within a day of the last good one); ``len(data)`` if none."""
    n = len(data)
    k = i + 1
    while True:
        m = min((x for x in (data.find(b"\xfd", k + 8), data.find(b"\xfe", k + 8)) if x >= 0), default=-1)
        if m < 0 or m + _HEAD > n:
            return n
        k = m - 8
        ln = _frame_len(data, m)
        if m + ln <= n:
            ok = _crc_ok(data[m : m + ln])
            if ok is None and last_t_us is not None:
                ok = abs(_STAMP.unpack_from(data, k)[0] - last_t_us) < _DAY_US
            if ok:
                return k
        k += 1


def _unknown_ok(data: bytes, i: int, end: int, last_t_us: int | None) -> bool:
    """Whether a record at ``i`` whose message id is unknown (so its CRC cannot be checked) is whole: its
    stamp is near the last good one and, unless a record start follows at ``end``, no valid record
    starts inside it (else its length byte was corrupt)."""
    if last_t_us is not None and abs(_STAMP.unpack_from(data, i)[0] - last_t_us) >= _DAY_US:
        return False
    if end + 8 + _HEAD > len(data) or data[end + 8] in (0xFD, 0xFE):
        return True
    return _resync(data, i, last_t_us) >= end


class TlogReader:
    """One read of a tlog: the file's bytes, read once at construction, and what iterating them found.

    Bytes that are not a record (a corrupt stretch) are skipped up to the next record whose frame checks
    out; ``skipped_bytes`` says how many (final once :meth:`frames` or :meth:`messages` has run to the
    end) and the count is logged once per pass. Each reader keeps its own count, so readers of the same
    file, or in other threads, do not see each other's.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self._data = self.path.read_bytes()
        self.skipped_bytes = 0

    def frames(self) -> Iterator[tuple[int, bytes]]:
        """Yield (epoch µs, raw MAVLink frame) records; stops at a truncated tail (log still being written).

        A record is kept only if its frame's CRC checks out (the CRC covers the length byte, so a corrupt
        length fails it too). After a bad record the search for the next one starts at the byte after the
        bad record's start, not at where its length says it ends: exactly the bad record is lost."""
        data = self._data
        i, n = 0, len(data)
        unpack = _STAMP.unpack_from
        skipped, last_t = 0, None
        try:
            while i + 8 + _HEAD <= n:
                j = i + 8
                ln = _frame_len(data, j)
                end = j + ln
                if ln >= 0 and end <= n:
                    frame = data[j:end]
                    ok = _crc_ok(frame)
                    if ok is None:  # unknown id, no CRC to check: a valid record must not start inside it
                        ok = _unknown_ok(data, i, end, last_t)
                    if ok:
                        (t_us,) = unpack(data, i)
                        last_t = t_us
                        yield t_us, frame
                        i = end
                        continue
                k = _resync(data, i, last_t)
                if k == n and ln >= 0 and end > n:
                    break  # the last record, cut short by the end of the file: not corrupt, just unfinished
                skipped += k - i
                i = k
        finally:
            self.skipped_bytes = skipped
            if skipped:
                log.warning("%s: skipped %d corrupt bytes (not MAVLink records)", self.path, skipped)

    def messages(self) -> Iterator[tuple[int, object]]:
        """Yield (epoch µs, message) for each decodable frame; much faster than mavutil for big logs."""
        from mavlink_dialect.fastcodec import LinkCodec

        mav = mavlink.MAVLink(None)
        mav.robust_parsing = True
        fast = LinkCodec(mav).decode
        for t_us, frame in self.frames():
            # The codec takes unsigned MAVLink 2 frames with known ids; pymavlink the rest.
            msg = fast(frame) if frame[0] == 0xFD and not frame[2] else NotImplemented
            if msg is NotImplemented:
                try:
                    msg = mav.decode(bytearray(frame))
                except mavlink.MAVError:
                    msg = None
            if msg is not None:
                yield t_us, msg


def iter_frames(path: Path) -> Iterator[tuple[int, bytes]]:
    """:meth:`TlogReader.frames` of a fresh reader (for callers that do not need the skipped count)."""
    return TlogReader(path).frames()


def read_tlog(path: Path) -> Iterator[tuple[int, object]]:
    """:meth:`TlogReader.messages` of a fresh reader (for callers that do not need the skipped count)."""
    return TlogReader(path).messages()
