"""A faster receive path for the GCS's UDP link (issue #5 §7: keep up at ~20k msg/s).

pymavlink's ``parse_buffer`` costs ~20 µs per message (byte-wise state machine,
generic decode); at full lockstep speed that alone is half a core. Over UDP
each datagram holds whole frames, so the common case (MAVLink 2, unsigned,
message without arrays or strings) is decoded here directly: header fields by
index, the same X.25 CRC with CRC_EXTRA, one ``struct`` unpack, and the same
pymavlink message class, so listeners cannot tell the difference. Anything
else (signed frames, signing enabled, arrays/strings, MAVLink 1, garbage) goes
to pymavlink's own parser, frame by frame.
"""

from __future__ import annotations

import logging
import operator
import select

from mavlink_dialect import mavlink

log = logging.getLogger(__name__)
SLOW = object()
_mcrf4xx = getattr(mavlink, "mcrf4xx", None)  # None when pymavlink fell back to its pure-Python CRC


class FastDecoder:
    """Decodes one complete MAVLink 2 frame; returns SLOW when pymavlink must do it."""

    def __init__(self):
        self.specs: dict[int, tuple] = {}
        for msgid, cls in mavlink.mavlink_map.items():
            if any(cls.array_lengths) or "char" in cls.fieldtypes:
                continue  # arrays / strings: leave to pymavlink
            # What MAVLink_message.__init__ would set; copied per message instead of calling it (7 µs -> 1 µs).
            base = {
                "_fieldnames": cls.fieldnames, "_instance_field": cls.instance_field,
                "_instance_offset": cls.instance_offset, "_type": cls.msgname, "_signed": False,
                "_link_id": None, "_instances": None,
            }
            getter = operator.itemgetter(*cls.orders) if len(cls.orders) > 1 else (lambda t, o=cls.orders[0]: (t[o],))
            self.specs[msgid] = (cls, bytes((cls.crc_extra,)), cls.unpacker, cls.unpacker.size, getter, tuple(cls.fieldnames), base)

    def decode(self, buf: bytes):
        n = len(buf)
        if n < 12 or buf[0] != 0xFD or buf[2] != 0:
            return SLOW
        mlen = buf[1]
        if n != 12 + mlen:
            return SLOW
        msgid = buf[7] | (buf[8] << 8) | (buf[9] << 16)
        spec = self.specs.get(msgid)
        if spec is None:
            return SLOW
        cls, extra, unpacker, size, getter, names, base = spec
        if _mcrf4xx is not None:  # fastcrc, as pymavlink itself uses when installed
            crc = _mcrf4xx(extra, _mcrf4xx(buf[1 : 10 + mlen], 0xFFFF))
        else:
            x = mavlink.x25crc(buf[1 : 10 + mlen])
            x.accumulate(extra)
            crc = x.crc
        if crc != buf[10 + mlen] | (buf[11 + mlen] << 8):
            return None  # corrupt frame
        payload = buf[10 : 10 + mlen]
        if mlen < size:
            payload += bytes(size - mlen)  # MAVLink 2 trims trailing zeros
        values = getter(unpacker.unpack_from(payload))
        d = dict(zip(names, values))
        d.update(base)
        d["_values"] = values  # field values in fieldnames order, for listeners that batch rows
        d["_msgbuf"] = bytearray(buf)
        d["_payload"] = payload
        d["_crc"] = crc
        d["_header"] = mavlink.MAVLink_header(msgid, 0, buf[3], mlen, buf[4], buf[5], buf[6])
        m = cls.__new__(cls)
        m.__dict__ = d
        return m


def _frame_len(buf: bytes, i: int) -> int:
    if buf[i] == 0xFD and i + 3 <= len(buf):
        return 12 + buf[i + 1] + (13 if buf[i + 2] & 1 else 0)
    if buf[i] == 0xFE and i + 2 <= len(buf):
        return 8 + buf[i + 1]
    return -1


class FastUdpLink:
    """Wraps a ``mavlink_dialect.transport`` UdpLink: same interface, faster ``recv``."""

    def __init__(self, inner):
        self.inner = inner
        self.mav = inner.mav
        self.decoder = FastDecoder()
        self.fast = 0
        self.slow = 0

    # Delegation: sending, hooks, addresses stay the transport's.
    on_bytes = property(lambda self: self.inner.on_bytes, lambda self, v: setattr(self.inner, "on_bytes", v))
    bad_frames = property(lambda self: self.inner.bad_frames)
    address = property(lambda self: self.inner.address)

    def send(self, msg) -> None:
        self.inner.send(msg)

    def fileno(self) -> int:
        return self.inner.fileno()

    def close(self) -> None:
        self.inner.close()

    def recv(self, timeout_s: float = 0.0) -> list:
        inner = self.inner
        sock = inner.sock
        if timeout_s > 0:
            select.select([sock], [], [], timeout_s)
        out: list = []
        decode = self.decoder.decode
        signing = self.mav.signing
        while True:
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, ConnectionRefusedError):
                break
            if inner.mode == "udpin" and addr not in inner.peers:
                inner.peers.append(addr)
            if signing.secret_key is not None:
                out.extend(inner._parse(data))
                continue
            hook = inner.on_bytes
            i, n = 0, len(data)
            while i < n:
                ln = _frame_len(data, i)
                if ln < 0 or i + ln > n:
                    out.extend(inner._parse(data[i:]))  # let pymavlink resync on garbage
                    self.slow += 1
                    break
                frame = data[i : i + ln] if (i or ln != n) else data
                m = decode(frame)
                if m is SLOW:
                    self.slow += 1
                    out.extend(inner._parse(frame))
                elif m is None:
                    inner.bad_frames += 1
                else:
                    self.fast += 1
                    if hook is not None:
                        hook(m._msgbuf, "in")
                    out.append(m)
                i += ln
        return out


def wrap(link):
    """FastUdpLink for UDP links, the link itself otherwise."""
    return FastUdpLink(link) if hasattr(link, "sock") and hasattr(link, "mode") else link
