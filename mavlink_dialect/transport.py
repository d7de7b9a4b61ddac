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

``udpin`` answers at most ``MAX_PEERS`` peers, most recently heard first: an address becomes a peer only
once a datagram of its own held a decodable message, the least recently heard one makes room for a new
one, and one not heard during ``PEER_TTL_READS`` datagrams (+1/8) is forgotten (datagrams, not seconds: a
transport reads no clock), so a burst of one-shot senders cannot multiply every send for good. A serial
line that fails (the far end of a pty closed, a USB adapter pulled) raises :class:`LinkError`
("serial link lost: ...") from ``recv`` and ``send``.

A byte link URL may end in ``?OPTIONS`` that impair it (seeded loss, latency,
jitter, duplication, reordering, bandwidth; :mod:`mavlink_dialect.impair`). Time-based
options need ``open_link(..., clock=...)``: any object with ``monotonic_s()``.

UDP is parsed one datagram at a time: a frame never spans datagrams, so whatever
is left of a truncated frame at the end of a datagram is dropped (and counted in
``truncated``) instead of swallowing the start of the next datagram.
``recv(max_packets=N)`` reads at most N datagrams (serial: N reads' worth of bytes,
in-process: N messages); the rest waits in the kernel buffer, so a caller with a
time budget (the vehicle's control loop) bounds its own work. ``UdpLink.discard(N)``
drops up to N pending datagrams unparsed (a flood's excess). ``rx_reads`` counts the datagrams (serial:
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
import select
import socket
import struct
import time
from typing import Callable, Protocol

from mavlink_dialect.bindings import load
from mavlink_dialect.fastcodec import LinkCodec
from mavlink_dialect.impair import Impairer, Impairment, ImpairmentError, parse_impairment

log = logging.getLogger(__name__)
mavlink = load()

_MAX_DATAGRAM = 65535
#: A batch of messages is split into writes of at most this many bytes: one Ethernet MTU of UDP payload,
#: so a batched datagram is never fragmented on a real network.
MAX_BATCH_BYTES = 1472
_SERIAL_READ = 280  # bytes per "packet" of a serial read budget: one MAVLink 2 frame at most
#: UDP waits at least this long happen in the receive call itself (SO_RCVTIMEO): one system call per frame
#: instead of poll + recvfrom + poll. The kernel rounds such a wait up to its timer tick (a few ms), so
#: shorter waits go through poll(), which keeps to the millisecond.
KERNEL_WAIT_MIN_S = 0.01
LOCKSTEP_SPIN_S = 0.0003  # a lockstep peer's answer comes within ~50 µs; see UdpLink.spin_s
SPIN_MISSES = 4
SPIN_BACKOFF = 256
_DONTWAIT = socket.MSG_DONTWAIT
_spin_clock_s = time.perf_counter  # the spin budget is wall time by nature: it stands in for a wake-up
_TIMEVAL = struct.Struct("@ll").pack  # struct timeval {tv_sec; tv_usec}
MAX_PEERS = 8
PEER_TTL_READS = 512
BAUD_RANGE = (50, 4_000_000)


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
        self.bad_frames = 0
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


class UdpLink(_ByteLink):
    """``udpin`` (bind and answer whoever spoke last) or ``udpout`` (fixed peer)."""

    def __init__(self, mode: str, host: str, port: int, source_system: int, source_component: int):
        super().__init__(source_system, source_component)
        self.mode = mode
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
        try:
            if mode == "udpin":
                self.sock.bind((host, port))
                self.peers: dict[tuple[str, int], int] = {}  # address -> rx_reads when last heard, oldest first
            else:
                self.sock.bind(("127.0.0.1" if host.startswith("127.") else "", 0))
                self.peers = {(socket.gethostbyname(host), port): 0}
        except OSError as exc:
            self.sock.close()
            raise LinkError(f"{mode}:{host}:{port}: {exc.strerror or exc}") from None
        self.sock.setblocking(True)  # every call says itself whether it may wait (MSG_DONTWAIT, SO_RCVTIMEO)
        self._wait_s = -1.0  # the SO_RCVTIMEO set now
        #: Before a wait in the kernel, watch the socket this long (wall s) without sleeping: in lockstep the
        #: peer answers within tens of µs, and waking a sleeping process costs more than that on a virtual
        #: machine whose idle CPUs halt. 0 = never (the default); :func:`lockstep_spin_s` gives the budget.
        self.spin_s = 0.0
        self._spin_misses = 0  # watches in a row that ended without a datagram
        self._spin_skip = 0  # waits left that go straight to the kernel (see SPIN_MISSES)
        self._scratch = bytearray(_MAX_DATAGRAM)
        self._last_peer = None  # the newest peer: hearing it again needs no reordering
        self._peer_sweep = PEER_TTL_READS // 8  # rx_reads at which peers not heard for PEER_TTL_READS are dropped
        poller = select.poll()
        poller.register(self.sock, select.POLLIN)
        self._poll = poller.poll

    @property
    def address(self) -> tuple[str, int]:
        """Local (host, port); with ``udpin:...:0`` this is the ephemeral port."""
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def _heard(self, addr) -> None:
        """``addr`` sent a decodable message: it is (again) the newest peer (see the module docstring)."""
        peers, now = self.peers, self.rx_reads
        if addr != self._last_peer:
            if peers.pop(addr, None) is None and len(peers) >= MAX_PEERS:
                del peers[next(iter(peers))]  # the least recently heard
            self._last_peer = addr
        peers[addr] = now
        if now >= self._peer_sweep:
            self._peer_sweep = now + PEER_TTL_READS // 8  # O(MAX_PEERS) every 64 datagrams
            for a in [a for a, t in peers.items() if now - t > PEER_TTL_READS]:
                del peers[a]
            if self._last_peer not in peers:
                self._last_peer = None

    def _write(self, buf: bytes) -> None:
        sock = self.sock
        for peer in reversed(self.peers) if len(self.peers) > 1 else self.peers:  # newest first
            try:
                sock.sendto(buf, _DONTWAIT, peer)
            except (BlockingIOError, ConnectionRefusedError):
                # Nobody listening yet, or the kernel buffer is full: UDP semantics, drop.
                pass

    def _set_wait(self, timeout_s: float) -> None:
        sec = int(timeout_s)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                             _TIMEVAL(sec, max(1, int((timeout_s - sec) * 1e6))))
        self._wait_s = timeout_s

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        if self._imp_rx is not None:
            self._flush_tx()
            return self._recv_impaired(timeout_s, max_packets)
        out: list = []
        sock, poll = self.sock, self._poll
        if timeout_s >= KERNEL_WAIT_MIN_S:
            flags = 0
            spin = self.spin_s
            if spin > 0.0:
                if self._spin_skip:
                    self._spin_skip -= 1
                else:
                    end = _spin_clock_s() + (spin if spin < timeout_s else timeout_s)
                    while not poll(0):
                        if _spin_clock_s() >= end:
                            # A peer slower than the budget (real time, a loaded or shared CPU): watching only
                            # takes CPU from it, so after SPIN_MISSES misses the next SPIN_BACKOFF waits sleep.
                            self._spin_misses += 1
                            if self._spin_misses >= SPIN_MISSES:
                                self._spin_misses, self._spin_skip = 0, SPIN_BACKOFF
                            break
                    else:
                        flags = _DONTWAIT  # arrived while watching: read it without a wait
                        self._spin_misses = 0
            if not flags and timeout_s != self._wait_s:
                # The first read waits in the kernel: one system call to wait and read instead of poll + recvfrom.
                self._set_wait(timeout_s)
        elif poll(timeout_s * 1000.0 if timeout_s > 0 else 0):  # a registered poll object answers in ~0.5 us
            flags = _DONTWAIT
        else:
            return out
        budget = max_packets if max_packets is not None else -1
        udpin, mav = self.mode == "udpin", self.mav
        if self.on_bytes is None:
            parse, append, bad = self.codec.parse, out.append, self._bad
        else:
            parse = None
        while budget:
            try:
                if udpin:
                    data, addr = sock.recvfrom(_MAX_DATAGRAM, flags)
                    n_before = len(out)
                else:  # a fixed peer: the sender's address is not needed (no address object built)
                    data = sock.recv(_MAX_DATAGRAM, flags)
            except (BlockingIOError, ConnectionRefusedError):  # the wait timed out, or an ICMP error came back
                break
            self.rx_reads += 1
            if parse is not None:
                parse(data, append, bad)
            else:
                self._parse_into(data, out)
            if udpin and len(out) > n_before:
                self._heard(addr)
            if mav.buf_index < len(mav.buf):
                self._end_of_datagram()
            budget -= 1
            if not budget or not poll(0):
                break
            flags = _DONTWAIT
        return out

    def _recv_impaired(self, timeout_s: float, max_packets: int | None) -> list:
        out: list = []
        imp, sock, poll = self._imp_rx, self.sock, self._poll
        budget = max_packets if max_packets is not None else -1
        ready = poll(timeout_s * 1000.0 if timeout_s > 0 else 0)
        while ready:
            try:
                data, addr = sock.recvfrom(_MAX_DATAGRAM, _DONTWAIT)
            except (BlockingIOError, ConnectionRefusedError):
                break
            self.rx_reads += 1
            # Parsed only when the impairment releases it, so the frame is judged by its start and length here.
            if self.mode == "udpin" and len(data) >= 12 and data[0] in (0xFD, 0xFE):
                self._heard(addr)
            imp.push(data, self._now())
            budget -= 1
            ready = poll(0) if budget else None
        if len(imp):
            for data in imp.due(self._now()):
                self._parse_into(data, out)
                self._end_of_datagram()
        return out

    def discard(self, max_packets: int) -> int:
        """Read and drop up to ``max_packets`` pending datagrams unparsed (a flood's excess); returns how many."""
        sock, buf, poll = self.sock, self._scratch, self._poll
        n = 0
        while n < max_packets and poll(0):
            try:
                sock.recv_into(buf, 0, _DONTWAIT)
            except (BlockingIOError, ConnectionRefusedError):
                break
            n += 1
        return n

    def close(self) -> None:
        self.sock.close()


class SerialLink(_ByteLink):
    """A serial line (hardware plant, hardware flight computer, or a pty in tests)."""

    def __init__(self, device: str, baud: int, source_system: int, source_component: int):
        super().__init__(source_system, source_component)
        import serial  # pyserial

        self.device = device
        try:
            self.port = serial.Serial(device, baudrate=baud, timeout=0, write_timeout=2)
        except (serial.SerialException, OSError, ValueError, OverflowError) as exc:
            raise LinkError(f"serial:{device}: {str(exc).splitlines()[0] if str(exc) else exc!r}") from None

    def fileno(self) -> int:
        return self.port.fileno()

    def _lost(self, exc: Exception) -> LinkError:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return LinkError(f"serial link lost: {self.device}: {text}")

    def _write(self, buf: bytes) -> None:
        try:
            self.port.write(buf)
        except OSError as exc:  # pyserial's SerialException is an OSError: the line hung up or timed out
            raise self._lost(exc) from None

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        self._flush_tx()
        try:
            if timeout_s > 0:
                select.select([self.port.fileno()], [], [], timeout_s)
            n = self.port.in_waiting or 0
            if max_packets is not None:
                n = min(n, max_packets * _SERIAL_READ)
            data = self.port.read(n) if n else b""
        except (OSError, ValueError) as exc:  # EIO once the far end of a pty closes; ValueError: port closed
            raise self._lost(exc) from None
        if data:
            self.rx_reads += 1
        imp = self._imp_rx
        if imp is None:
            return self._parse(data) if data else []
        if data:
            imp.push(data, self._now())
        out: list = []
        for chunk in imp.due(self._now()):  # a serial line is a byte stream: frames may span chunks
            out.extend(self._parse(chunk))
        return out

    def close(self) -> None:
        self.port.close()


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
