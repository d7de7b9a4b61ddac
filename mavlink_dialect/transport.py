"""One MAVLink link interface, several transports, picked by URL.

The idea is pymavlink's ``mavlink_connection`` (``udpin:``, ``udpout:``,
``serial:``), without its module globals or wall-clock reads:

=====================================  ==========================================
URL                                    transport
=====================================  ==========================================
``inproc:NAME``                        in-process pair; messages pass as objects,
                                       never serialised (for speed). Both ends use
                                       the same NAME within one ``InprocHub``.
``udpin:HOST:PORT``                    bind HOST:PORT, reply to the peers heard
                                       (port 0 binds an ephemeral port; see below)
``udpout:HOST:PORT``                   send to HOST:PORT, receive its replies
``serial:DEVICE[:BAUD]``               pyserial (default 57600 baud, 50-4000000)
=====================================  ==========================================

The byte transports live in :mod:`mavlink_dialect.udp` (bounded ``udpin`` peers) and
:mod:`mavlink_dialect.serial_link` (a hang-up is a :class:`LinkError`), on :mod:`mavlink_dialect.bytelink`.

A byte link URL may end in ``?OPTIONS`` that impair it (seeded loss, latency,
jitter, duplication, reordering, bandwidth; :mod:`mavlink_dialect.impair`). Time-based
options need ``open_link(..., clock=...)``: any object with ``monotonic_s()``.

UDP is parsed one datagram at a time: a frame never spans datagrams, so whatever
is left of a truncated frame at the end of a datagram is dropped (and counted in
``truncated``) instead of swallowing the start of the next datagram.
``recv(max_packets=N)`` reads at most N datagrams (serial: N reads' worth of bytes,
in-process: N messages); the rest waits in the kernel buffer, so a caller with a
time budget (the vehicle's control loop) bounds its own work. ``UdpLink.discard(N)``
drops up to N pending datagrams unparsed (a flood's excess; ``keep_frames=True`` stops at the first
datagram that begins with a valid frame). A frame of an unknown message id is never returned. ``rx_reads`` counts the datagrams (serial:
non-empty reads) taken in, so a caller can tell a wait that timed out from a read that held no message.

Lockstep HIL over UDP costs two system calls a frame on each side: the receive that waits for the
peer's datagram also reads it (``recv(timeout_s >= KERNEL_WAIT_MIN_S, max_packets=1)``, SO_RCVTIMEO on a
blocking socket), and one ``sendto``. Every other call says it must not wait (MSG_DONTWAIT), so a link
never blocks where the caller did not ask it to.

Every link has ``send(msg)``, ``recv()`` (all complete messages now pending,
never blocking unless ``timeout_s`` is given), ``fileno()`` where there is one,
and ``close()``. ``link.mav`` is the pymavlink ``MAVLink`` codec (sequence
numbers, signing). Byte links encode and decode through
:mod:`mavlink_dialect.fastcodec` (pymavlink's bytes, a fraction of the cost;
pymavlink itself for signing and anything unusual) and advance ``mav.seq`` per
message sent, as ``MAVLink.send`` does; ``send_many`` writes several messages at once.
"""

from __future__ import annotations

import collections
import logging
import os

from mavlink_dialect.bytelink import MAX_BATCH_BYTES, Link, LinkError, _ByteLink, _codec, mavlink  # noqa: F401
from mavlink_dialect.impair import ImpairmentError, parse_impairment
from mavlink_dialect.serial_link import BAUD_RANGE, SerialLink  # noqa: F401
from mavlink_dialect.udp import (KERNEL_WAIT_MIN_S, LOCKSTEP_SPIN_S, MAX_PEERS, PEER_TTL_READS,  # noqa: F401
                                 SPIN_BACKOFF, SPIN_MISSES, UdpLink)

log = logging.getLogger(__name__)


class InprocLink:
    """One end of an in-process pair: message objects are handed over unserialised."""

    def __init__(self, source_system: int, source_component: int):
        self.mav = _codec(source_system, source_component)
        self.inbox: collections.deque = collections.deque()
        self.peer: InprocLink | None = None
        self.on_bytes = None
        self._headers: dict[type, object] = {}

    def send(self, msg) -> None:
        if self.peer is not None:
            # Stamp the header as a real link would, so get_srcSystem()/get_msgId() work on the far
            # side. The id comes from the class: HIL_SENSOR and HIL_GPS have a field named `id` that
            # shadows it on the instance. Headers are immutable once built, so one per type is shared.
            cls = type(msg)
            header = self._headers.get(cls)
            if header is None:
                header = self._headers[cls] = mavlink.MAVLink_header(
                    cls.id, srcSystem=self.mav.srcSystem, srcComponent=self.mav.srcComponent
                )
            msg._header = header
            self.peer.inbox.append(msg)

    def send_many(self, msgs) -> None:
        for m in msgs:
            self.send(m)

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        inbox = self.inbox
        if not inbox:
            return []
        if max_packets is not None and len(inbox) > max_packets:
            return [inbox.popleft() for _ in range(max_packets)]
        out = list(inbox)
        inbox.clear()
        return out

    def close(self) -> None:
        self.peer = None


class InprocHub:
    """Pairs ``inproc:NAME`` ends within one process; pass one hub to both sides."""

    def __init__(self):
        self._waiting: dict[str, InprocLink] = {}

    def open(self, name: str, source_system: int, source_component: int) -> InprocLink:
        end = InprocLink(source_system, source_component)
        other = self._waiting.pop(name, None)
        if other is None:
            self._waiting[name] = end
        else:
            end.peer, other.peer = other, end
        return end


SCHEMES = ("inproc", "udpin", "udpout", "serial")


def lockstep_spin_s() -> float:
    """The watch budget for a lockstep UDP link (:attr:`UdpLink.spin_s`): LOCKSTEP_SPIN_S, or 0 when this process
    may run on one CPU only (``taskset -c N``): the peer then needs the very CPU that the watcher holds."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cpus = os.cpu_count() or 1
    return LOCKSTEP_SPIN_S if cpus > 1 else 0.0


def watch_for_lockstep(link) -> None:
    """Let ``link`` watch its socket before each wait (:attr:`UdpLink.spin_s`) if it is a link that can."""
    if isinstance(link, UdpLink):
        link.spin_s = lockstep_spin_s()


def open_link(
    url: str,
    *,
    source_system: int = 1,
    source_component: int = 1,
    hub: InprocHub | None = None,
    clock=None,
):
    """Open a link from a URL (see module docstring). Raises :class:`LinkError`.

    ``clock`` (``monotonic_s()``) times the URL's latency/jitter/bandwidth/reorder options.
    """
    base, qmark, query = url.partition("?")
    imp = None
    if qmark:
        try:
            imp = parse_impairment(query)
        except ImpairmentError as exc:
            raise LinkError(f"{url}: {exc}") from None
        if imp.needs_clock and clock is None:
            raise LinkError(f"{url}: time-based link options need a clock (sim or wall time) from the caller")
    link = _open(base, url, source_system, source_component, hub)
    if imp is not None:
        if not isinstance(link, _ByteLink):
            link.close()
            raise LinkError(f"{url}: impairment options need a byte link (udpin, udpout, serial)")
        link.impair(imp, clock)
    return link


def _open(base: str, url: str, source_system: int, source_component: int, hub):
    scheme, sep, rest = base.partition(":")
    if not sep or scheme not in SCHEMES:
        raise LinkError(f"unknown link URL {url!r}: expected one of {', '.join(s + ':' for s in SCHEMES)}")
    if scheme == "inproc":
        if hub is None:
            raise LinkError(f"{url}: an in-process link needs an InprocHub")
        return hub.open(rest, source_system, source_component)
    if scheme in ("udpin", "udpout"):
        host, _, port = rest.rpartition(":")
        if not host or not (port.isascii() and port.isdigit() and len(port) <= 5) or not 0 <= int(port) <= 65535:
            raise LinkError(f"bad {scheme} URL {url!r}: expected {scheme}:HOST:PORT")
        if scheme == "udpout" and int(port) == 0:  # udpin:HOST:0 binds an ephemeral port; nothing listens on 0
            raise LinkError(f"bad udpout URL {url!r}: port 0 is not a destination (1-65535)")
        return UdpLink(scheme, host, int(port), source_system, source_component)
    device, _, baud = rest.partition(":") if rest.count(":") == 1 else (rest, "", "")
    if "," in device:  # also accept pymavlink's DEVICE,BAUD
        device, baud = device.split(",", 1)
    if not device or (baud and not (baud.isascii() and baud.isdigit())):
        raise LinkError(f"bad serial URL {url!r}: expected serial:DEVICE[:BAUD]")
    lo, hi = BAUD_RANGE
    if baud and not (len(baud) <= 8 and lo <= int(baud) <= hi):  # a 5000-digit baud must not reach int()
        raise LinkError(f"bad serial URL {url!r}: baud {baud[:12]}{'...' if len(baud) > 12 else ''} outside {lo}-{hi}")
    return SerialLink(device, int(baud or 57600), source_system, source_component)
