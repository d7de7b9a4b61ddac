"""One MAVLink link interface, several transports, picked by URL.

The idea is pymavlink's ``mavlink_connection`` (``udpin:``, ``udpout:``,
``serial:``), without its module globals or wall-clock reads:

=====================================  ==========================================
URL                                    transport
=====================================  ==========================================
``inproc:NAME``                        in-process pair; messages pass as objects,
                                       never serialised (for speed). Both ends use
                                       the same NAME within one ``InprocHub``.
``udpin:HOST:PORT``                    bind HOST:PORT, reply to every peer heard
                                       (port 0 binds an ephemeral port)
``udpout:HOST:PORT``                   send to HOST:PORT, receive its replies
``serial:DEVICE[:BAUD]``               pyserial (default 57600 baud)
=====================================  ==========================================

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
import select
import socket
from typing import Callable, Protocol

from mavlink_dialect.bindings import load
from mavlink_dialect.fastcodec import LinkCodec

log = logging.getLogger(__name__)
mavlink = load()

_MAX_DATAGRAM = 65535


class LinkError(ValueError):
    """Bad URL or unreachable peer; the message is one line meant for the user."""


class Link(Protocol):
    mav: "mavlink.MAVLink"

    def send(self, msg) -> None: ...

    def recv(self, timeout_s: float = 0.0) -> list: ...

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
        #: Optional hook(msg_bytes, direction) for tlog recording; direction is "in" or "out".
        self.on_bytes: Callable[[bytes, str], None] | None = None

    def _bad(self) -> None:  # a corrupt frame must not kill the link
        self.bad_frames += 1

    def _parse(self, data: bytes) -> list:
        out: list = []
        hook = self.on_bytes
        if hook is None:
            self.codec.parse(data, out.append, self._bad)
        else:
            def keep(m):
                hook(m.get_msgbuf(), "in")
                out.append(m)
            self.codec.parse(data, keep, self._bad)
        return out

    def send(self, msg) -> None:
        buf = self.codec.encode(msg)
        self._write(buf)
        if self.on_bytes is not None:
            self.on_bytes(buf, "out")

    def send_many(self, msgs) -> None:
        """Several messages in one write (one datagram on UDP); the hook still sees each message."""
        encode = self.codec.encode
        bufs = [encode(m) for m in msgs]
        self._write(b"".join(bufs))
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
                self.peers: list[tuple[str, int]] = []
            else:
                self.sock.bind(("127.0.0.1" if host.startswith("127.") else "", 0))
                self.peers = [(socket.gethostbyname(host), port)]
        except OSError as exc:
            self.sock.close()
            raise LinkError(f"{mode}:{host}:{port}: {exc.strerror or exc}") from None
        self.sock.setblocking(False)
        poller = select.poll()
        poller.register(self.sock, select.POLLIN)
        self._poll = poller.poll

    @property
    def address(self) -> tuple[str, int]:
        """Local (host, port); with ``udpin:...:0`` this is the ephemeral port."""
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def _write(self, buf: bytes) -> None:
        for peer in self.peers:
            try:
                self.sock.sendto(buf, peer)
            except (BlockingIOError, ConnectionRefusedError):
                # Nobody listening yet, or the kernel buffer is full: UDP semantics, drop.
                pass

    def recv(self, timeout_s: float = 0.0) -> list:
        out: list = []
        # A registered poll object answers "anything pending?" in ~0.6 us; a failing recvfrom costs ~2.3 us
        # and select.select ~1.5 us. Lockstep asks twice per frame on each side.
        poll = self._poll
        ready = poll(timeout_s * 1000.0 if timeout_s > 0 else 0)
        sock = self.sock
        while ready:
            try:
                data, addr = sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, ConnectionRefusedError):
                return out
            if self.mode == "udpin" and addr not in self.peers:
                self.peers.append(addr)
            out.extend(self._parse(data))
            ready = poll(0)
        return out

    def close(self) -> None:
        self.sock.close()


class SerialLink(_ByteLink):
    """A serial line (hardware plant, hardware flight computer, or a pty in tests)."""

    def __init__(self, device: str, baud: int, source_system: int, source_component: int):
        super().__init__(source_system, source_component)
        import serial  # pyserial

        try:
            self.port = serial.Serial(device, baudrate=baud, timeout=0, write_timeout=2)
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f"serial:{device}: {exc}") from None

    def fileno(self) -> int:
        return self.port.fileno()

    def _write(self, buf: bytes) -> None:
        self.port.write(buf)

    def recv(self, timeout_s: float = 0.0) -> list:
        if timeout_s > 0:
            select.select([self.port.fileno()], [], [], timeout_s)
        data = self.port.read(self.port.in_waiting or 0)
        return self._parse(data) if data else []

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

    def recv(self, timeout_s: float = 0.0) -> list:
        if not self.inbox:
            return []
        out = list(self.inbox)
        self.inbox.clear()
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


def open_link(
    url: str,
    *,
    source_system: int = 1,
    source_component: int = 1,
    hub: InprocHub | None = None,
):
    """Open a link from a URL (see module docstring). Raises :class:`LinkError`."""
    scheme, sep, rest = url.partition(":")
    if not sep or scheme not in SCHEMES:
        raise LinkError(f"unknown link URL {url!r}: expected one of {', '.join(s + ':' for s in SCHEMES)}")
    if scheme == "inproc":
        if hub is None:
            raise LinkError(f"{url}: an in-process link needs an InprocHub")
        return hub.open(rest, source_system, source_component)
    if scheme in ("udpin", "udpout"):
        host, _, port = rest.rpartition(":")
        if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
            raise LinkError(f"bad {scheme} URL {url!r}: expected {scheme}:HOST:PORT")
        return UdpLink(scheme, host, int(port), source_system, source_component)
    device, _, baud = rest.partition(":") if rest.count(":") == 1 else (rest, "", "")
    if "," in device:  # also accept pymavlink's DEVICE,BAUD
        device, baud = device.split(",", 1)
    if not device or (baud and not baud.isdigit()):
        raise LinkError(f"bad serial URL {url!r}: expected serial:DEVICE[:BAUD]")
    return SerialLink(device, int(baud or 57600), source_system, source_component)
