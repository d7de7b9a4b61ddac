"""What every byte transport shares: the link interface, its one-line error and the parse/send logic.

:class:`_ByteLink` parses what a UDP datagram or a serial read brought (one datagram at a time: a
truncated one never eats the next) and encodes through :mod:`mavlink_dialect.fastcodec`; the
transports themselves are :mod:`mavlink_dialect.udp` and :mod:`mavlink_dialect.serial_link`, picked by
URL in :mod:`mavlink_dialect.transport`.
"""

from __future__ import annotations

from typing import Callable, Protocol

from mavlink_dialect.bindings import load
from mavlink_dialect.fastcodec import LinkCodec
from mavlink_dialect.impair import Impairer, Impairment, ImpairmentError

mavlink = load()

#: A batch of messages is split into writes of at most this many bytes: one Ethernet MTU of UDP payload,
#: so a batched datagram is never fragmented on a real network.
MAX_BATCH_BYTES = 1472
FLOOD_READS = 64  # datagrams that answered nothing since the last idle wait: a flood past this (FloodGuard)
FLOOD_DISCARD = 4096  # datagrams discarded per call at most (a few ms), so the caller's checks still run
FLOOD_WARN_S = 5.0  # one flood warning per this many seconds of the caller's clock at most


class LinkError(ValueError):
    """Bad URL or unreachable peer; the message is one line meant for the user."""


class Link(Protocol):
    mav: "mavlink.MAVLink"

    def send(self, msg) -> None: ...

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list: ...

    def close(self) -> None: ...


def _codec(source_system: int, source_component: int) -> "mavlink.MAVLink":
    mav = mavlink.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
    mav.robust_parsing = True  # skip garbage instead of raising on a noisy serial line
    return mav


class _ByteLink:
    """Shared parse/send logic for links that carry bytes."""

    def __init__(self, source_system: int, source_component: int):
        self.mav = _codec(source_system, source_component)
        self.codec = LinkCodec(self.mav)
        self.codec.on_unknown = self._unknown
        self.bad_frames = 0  # corrupt frames, frames cut by a datagram's end, frames of unknown ids
        self.unknown_frames = 0  # frames of ids the dialect does not know (CRC unchecked): dropped
        self.truncated = 0  # datagrams that ended inside a frame
        self.rx_reads = 0  # datagrams (UDP) or non-empty reads (serial) taken in, messages or not
        #: Optional hook(msg_bytes, direction) for tlog recording; direction is "in" or "out".
        self.on_bytes: Callable[[bytes, str], None] | None = None
        self.impairment: Impairment | None = None
        self._imp_tx: Impairer | None = None
        self._imp_rx: Impairer | None = None
        self._clock = None

    def impair(self, imp: Impairment, clock=None) -> None:
        """Impair both directions of this end (see :mod:`mavlink_dialect.impair`)."""
        if imp.needs_clock and clock is None:
            raise ImpairmentError("time-based link options (latency_ms, jitter_ms, bw_bps, reorder) need a clock")
        self.impairment, self._clock = imp, clock
        self._imp_tx, self._imp_rx = Impairer(imp, "tx"), Impairer(imp, "rx")

    @property
    def impair_stats(self) -> dict:
        """Per direction: packets, dropped, duplicated, reordered, overflow (empty when not impaired)."""
        if self._imp_tx is None:
            return {}
        return {"tx": dict(self._imp_tx.stats), "rx": dict(self._imp_rx.stats)}

    def _now(self) -> float:
        return self._clock.monotonic_s() if self._clock is not None else 0.0

    def _out(self, buf: bytes) -> None:
        imp = self._imp_tx
        if imp is None:
            self._write(buf)
            return
        now = self._now()
        imp.push(buf, now)
        for b in imp.due(now):
            self._write(b)

    def _flush_tx(self) -> None:
        imp = self._imp_tx
        if imp is not None and len(imp):
            for b in imp.due(self._now()):
                self._write(b)

    def _bad(self) -> None:  # a corrupt frame must not kill the link
        self.bad_frames += 1

    def _unknown(self, m) -> None:
        """A frame of an unknown id: no message (random bytes pass as one), but a tlog still records it."""
        self.bad_frames += 1
        self.unknown_frames += 1
        if self.on_bytes is not None:
            self.on_bytes(m.get_msgbuf(), "in")

    def _end_of_datagram(self) -> None:
        """Drop a partial frame left at a datagram's end: the next datagram starts a new frame."""
        mav = self.mav
        if mav.buf_index < len(mav.buf):
            self.truncated += 1
            self.bad_frames += 1
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink.HEADER_LEN_V1 + 2
            mav.have_prefix_error = False

    def _parse(self, data: bytes) -> list:
        out: list = []
        self._parse_into(data, out)
        return out

    def _parse_into(self, data: bytes, out: list) -> None:
        hook = self.on_bytes
        if hook is None:
            self.codec.parse(data, out.append, self._bad)
        else:
            def keep(m):
                hook(m.get_msgbuf(), "in")
                out.append(m)
            self.codec.parse(data, keep, self._bad)

    def send(self, msg) -> None:
        buf = self.codec.encode(msg)
        self._out(buf)
        if self.on_bytes is not None:
            self.on_bytes(buf, "out")

    def send_many(self, msgs) -> None:
        """Several messages in one write (one datagram on UDP, split at MAX_BATCH_BYTES); the hook sees each.
        The messages are not marked as packed (:meth:`LinkCodec.encode_batch`): they are sent, not kept."""
        bufs = self.codec.encode_batch(msgs)
        if not bufs:
            return
        if len(bufs) == 1:
            self._out(bufs[0])
        else:
            data = b"".join(bufs)
            if len(data) <= MAX_BATCH_BYTES:
                self._out(data)
            else:
                start, size = 0, 0
                for i, b in enumerate(bufs):
                    if size + len(b) > MAX_BATCH_BYTES and i > start:
                        self._out(b"".join(bufs[start:i]))
                        start, size = i, 0
                    size += len(b)
                self._out(b"".join(bufs[start:]))
        hook = self.on_bytes
        if hook is not None:
            for b in bufs:
                hook(b, "out")


class FloodGuard:
    """Keeps a flood from queueing a lockstep peer's datagrams behind it, for a loop that reads one datagram
    per receive (the HIL loops). Call :meth:`unanswered` after each receive that brought nothing the loop
    waited for. Once FLOOD_READS datagrams like that have come since a wait last timed out (a peer in
    lockstep sends a few in a whole flight; frames do not reset the count, as a flood interleaves with
    them), each further one is followed by ``link.discard(FLOOD_DISCARD, keep_frames=True)``: pending
    datagrams that do not begin with a valid frame are dropped unparsed (a fraction of the cost of parsing
    junk), the first one that does is kept, so no frame is lost to it. ``link.discarded`` counts them; a
    one-line warning goes to ``log`` every FLOOD_WARN_S at most. Links without ``discard`` (serial: the
    line rate bounds a flood) are only counted.
    """

    def __init__(self, link, what: str, log):
        self.link, self.what, self.log = link, what, log
        self._discard = getattr(link, "discard", None)
        self._reads = -1  # link.rx_reads at the last call (stale after reads that answered: one counts extra)
        self.idle_reads = 0
        self._pending, self._warn_at = 0, float("-inf")

    def unanswered(self, now: float) -> bool:
        """After a receive that answered nothing: True if it read a datagram, False if its wait timed out."""
        reads = self.link.rx_reads
        if reads == self._reads:
            self.idle_reads = 0  # nothing came for a whole wait: no flood
            return False
        self._reads = reads
        self.idle_reads += 1
        if self.idle_reads >= FLOOD_READS and self._discard is not None:
            self._pending += self._discard(FLOOD_DISCARD, True)
            if self._pending and now >= self._warn_at:
                self.log.warning("%s flooded: %d datagram(s) without a valid frame dropped unread (%d in all)",
                                 self.what, self._pending, self.link.discarded)
                self._pending, self._warn_at = 0, now + FLOOD_WARN_S
        return True
