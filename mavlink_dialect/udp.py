"""UDP transport (``udpin:`` / ``udpout:``): one datagram per write, parsed one datagram at a time.

``udpin`` answers at most ``MAX_PEERS`` peers, most recently heard first: an address becomes a peer only
once a datagram of its own held a decodable message, the least recently heard one makes room for a new
one, and one not heard during ``PEER_TTL_READS`` datagrams (+1/8) is forgotten (datagrams, not seconds: a
transport reads no clock), so a burst of one-shot senders cannot multiply every send for good.
"""

from __future__ import annotations

import select
import socket
import struct
import time

from mavlink_dialect.bytelink import LinkError, _ByteLink

_MAX_DATAGRAM = 65535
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
