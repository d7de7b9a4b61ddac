"""UDP transport (``udpin:`` / ``udpout:``): one datagram per write, parsed one datagram at a time.

``udpin`` answers at most ``MAX_PEERS`` peers, most recently heard first: an address becomes a peer only
once a datagram of its own held a decodable message (a frame of an unknown id is none: its CRC cannot be
checked, so random bytes would pass), the least recently heard one makes room for a new one, and one not
heard during ``PEER_TTL_READS`` datagrams (+1/8) is forgotten (datagrams, not seconds: a transport reads
no clock), so a burst of one-shot senders cannot multiply every send for good.
"""

from __future__ import annotations

import select
import socket
import struct
import time

from mavlink_dialect.bytelink import LinkError, _ByteLink
from mavlink_dialect.fastcodec import crc16, mavlink

_MAX_DATAGRAM = 65535
#: UDP waits at least this long happen in the receive call itself (SO_RCVTIMEO): one system call per frame
#: instead of poll + recvfrom + poll. The kernel rounds such a wait up to its timer tick (a few ms), so
#: shorter waits go through poll(), which keeps to the millisecond.
KERNEL_WAIT_MIN_S = 0.01
LOCKSTEP_SPIN_S = 0.0003  # a lockstep peer's answer comes within ~50 µs; see UdpLink.spin_s
SPIN_MISSES = 4
SPIN_BACKOFF = 256
_DONTWAIT = socket.MSG_DONTWAIT
_PEEK = socket.MSG_PEEK | socket.MSG_DONTWAIT
_spin_clock_s = time.perf_counter  # the spin budget is wall time by nature: it stands in for a wake-up
_TIMEVAL = struct.Struct("@ll").pack  # struct timeval {tv_sec; tv_usec}
MAX_PEERS = 8
PEER_TTL_READS = 512


#: The longest MAVLink frame: a MAVLink 2 header, 255 payload bytes, CRC and signature.
MAX_FRAME_LEN = 10 + 255 + 2 + 13


def starts_with_frame(data, n: int | None = None) -> bool:
    """``data[:n]`` (a datagram) begins with a whole MAVLink 2 or 1 frame of a known id whose CRC checks out:
    what a link may judge a sender by without decoding (no parse state is touched, signatures are not checked)."""
    if n is None:
        n = len(data)
    if n >= 12 and data[0] == 0xFD:
        end, msgid = 10 + data[1], data[7] | (data[8] << 8) | (data[9] << 16)
    elif n >= 8 and data[0] == 0xFE:
        end, msgid = 6 + data[1], data[5]
    else:
        return False
    cls = mavlink.mavlink_map.get(msgid)
    return cls is not None and end + 2 <= n and crc16(data[1:end], cls.crc_extra) == data[end] | (data[end + 1] << 8)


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
        self.discarded = 0  # datagrams dropped unparsed by discard()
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
            # Parsed only when the impairment releases it, so the sender is judged by its first frame here.
            if self.mode == "udpin" and starts_with_frame(data):
                self._heard(addr)
            imp.push(data, self._now())
            budget -= 1
            ready = poll(0) if budget else None
        if len(imp):
            for data in imp.due(self._now()):
                self._parse_into(data, out)
                self._end_of_datagram()
        return out

    def discard(self, max_packets: int, keep_frames: bool = False) -> int:
        """Read and drop up to ``max_packets`` pending datagrams unparsed (a flood's excess); returns how many.

        ``keep_frames``: stop at the first datagram that begins with a valid frame (a known id, its CRC right:
        :func:`starts_with_frame`), which is left for the next :meth:`recv`. Junk is then dropped at two system
        calls a datagram (a few µs, where parsing it costs 3 to 60 times that, by its length), and no datagram
        that starts with a frame is lost to it.
        """
        sock, buf = self.sock, self._scratch
        n = 0
        try:
            if keep_frames:
                head = memoryview(buf)
                while n < max_packets:
                    if starts_with_frame(head, sock.recv_into(buf, MAX_FRAME_LEN, _PEEK)):
                        break
                    sock.recv_into(buf, 1, _DONTWAIT)  # a datagram is read whole: the rest of it is dropped
                    n += 1
            else:
                poll = self._poll
                while n < max_packets and poll(0):
                    sock.recv_into(buf, 0, _DONTWAIT)
                    n += 1
        except (BlockingIOError, ConnectionRefusedError):  # nothing pending, or an ICMP error came back
            pass
        self.discarded += n
        return n

    def close(self) -> None:
        self.sock.close()
