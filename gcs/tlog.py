"""Telemetry logs (.tlog): every frame received and sent, as MAVProxy/QGC write them.

Record = big-endian uint64 µs since the Unix epoch + the raw MAVLink frame
(``msg.get_msgbuf()``). pymavlink's ``mavutil.mavlink_connection(path)`` and
mavlogdump read it (custom messages once the airship dialect is loaded).
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Iterator

from mavlink_dialect import mavlink

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append frames with wall-clock stamps.

    Flush policy: the buffer goes to the OS (which keeps it across a SIGKILL of this
    process) on the first record or tick at least ``flush_period_s`` after the last
    flush, so a kill loses at most the last ``2 * flush_period_s`` = 0.5 s of frames.
    """

    def __init__(self, path: Path, clock, *, flush_period_s: float = 0.25):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.clock = clock
        self.flush_period_s = flush_period_s
        self._f = open(self.path, "ab", buffering=1 << 20)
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


def iter_frames(path: Path) -> Iterator[tuple[int, bytes]]:
    """Yield (epoch µs, raw MAVLink frame) records; stops at a truncated tail (log still being written)."""
    data = Path(path).read_bytes()
    i, n = 0, len(data)
    unpack = _STAMP.unpack_from
    while i + 8 < n:
        (t_us,) = unpack(data, i)
        j = i + 8
        ln = _frame_len(data, j)
        if ln < 0 or j + ln > n:
            break
        yield t_us, data[j : j + ln]
        i = j + ln


def read_tlog(path: Path) -> Iterator[tuple[int, object]]:
    """Yield (epoch µs, message) for each decodable frame; much faster than mavutil for big logs."""
    from mavlink_dialect.fastcodec import LinkCodec

    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    fast = LinkCodec(mav).decode
    for t_us, frame in iter_frames(path):
        # The codec takes unsigned MAVLink 2 frames with known ids; pymavlink the rest.
        msg = fast(frame) if frame[0] == 0xFD and not frame[2] else NotImplemented
        if msg is NotImplemented:
            try:
                msg = mav.decode(bytearray(frame))
            except mavlink.MAVError:
                msg = None
        if msg is not None:
            yield t_us, msg
