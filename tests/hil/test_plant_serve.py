"""`airship-plant hil`'s serving loop times silence and re-sends on the clock it is given, whatever arrives."""

import argparse

from mavlink_dialect import mavlink
from plant.hil_serve import _serve


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class _Link:
    """A link that delivers ``script`` items one per read (1 ms each): "garbage" (bytes without a message),
    or a message; then stays silent (each read waits its whole timeout)."""

    def __init__(self, clock: _Clock, script: list):
        self.clock, self.script, self.calls = clock, list(script), 0

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        self.calls += 1
        if not self.script:
            self.clock.t += timeout_s
            return []
        self.clock.t += 0.001
        item = self.script.pop(0)
        return [] if item == "garbage" else [item]


class _Bridge:
    def __init__(self, started: bool = False):
        self.started = started
        self.heartbeats = self.resends = self.steps = self.frame_seq = self.time_us = 0

    def send_heartbeat(self) -> None:
        self.heartbeats += 1

    def resend(self) -> None:
        self.resends += 1

    def handle(self, msgs) -> int:
        return 0  # nothing answers the current frame


def _args(**kw):
    base = dict(url="udpin:127.0.0.1:0", duration_s=None, wait_timeout_s=2.0, idle_timeout_s=5.0, resend_s=0.5)
    return argparse.Namespace(**{**base, **kw})


def test_garbage_is_not_the_firmware_speaking_but_does_not_end_the_wait_early():
    clock = _Clock()
    link, bridge = _Link(clock, ["garbage"] * 500), _Bridge()
    assert _serve(bridge, link, _args(), clock) == 2  # "no firmware" after 2 s of the clock
    assert 2.0 <= clock.t < 2.05 and bridge.heartbeats == 4  # at 0, 0.5, 1 and 1.5 s while waiting


def test_a_heartbeat_flood_neither_stops_the_re_sends_nor_is_the_firmware_speaking(caplog):
    clock = _Clock()
    beat = mavlink.MAVLink_heartbeat_message(0, 8, 0, 0, 3, 3)
    link, bridge = _Link(clock, [beat] * 8000), _Bridge(started=True)  # 8 s of a 1 kHz heartbeat flood
    assert _serve(bridge, link, _args(), clock) == 0  # silent 5 s after the flood's first CHATTER_BURST
    assert 5.0 <= clock.t < 5.1 and link.script  # ended during the flood
    assert bridge.resends == 10 and "answer nothing" in caplog.text  # every 0.5 s


def test_heartbeats_at_the_rate_of_a_waiting_firmware_keep_it_speaking():
    clock = _Clock()
    beat = mavlink.MAVLink_heartbeat_message(0, 8, 0, 0, 3, 3)
    link, bridge = _Link(clock, ([beat] + ["garbage"] * 499) * 20), _Bridge(started=True)  # 2 Hz for 10 s
    assert _serve(bridge, link, _args(), clock) == 0
    assert 14.5 <= clock.t < 14.6  # 5 s after the last heartbeat (at 9.5 s)


def test_random_bytes_on_a_real_link_are_not_the_firmware_speaking():
    """Junk through the real codec: about one random datagram in 250 holds a frame of an unknown id."""
    import random
    import socket

    from mavlink_dialect.transport import open_link

    clock, rnd = _Clock(), random.Random(3)
    udp = open_link("udpin:127.0.0.1:0")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    class JunkLink:
        """One random datagram per read (1 ms each) for 20 s, then silence."""

        def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
            if clock.t >= 20.0:
                clock.t += timeout_s
                return []
            sender.sendto(bytes(rnd.randrange(256) for _ in range(40)), udp.address)
            clock.t += 0.001
            return udp.recv(1.0, max_packets)

    try:
        assert _serve(_Bridge(started=True), JunkLink(), _args(), clock) == 0
        assert 5.0 <= clock.t < 5.01 and udp.rx_reads >= 4900 and not udp.peers
    finally:
        sender.close()
        udp.close()


def test_a_garbage_flood_after_the_start_is_silence():
    clock = _Clock()
    link, bridge = _Link(clock, ["garbage"] * 20000), _Bridge(started=True)  # 20 s of garbage
    assert _serve(bridge, link, _args(), clock) == 0
    assert 5.0 <= clock.t < 5.01 and link.script  # the idle time-out ended it during the garbage


class _StartingBridge(_Bridge):
    """Starts on the first message (the firmware's HEARTBEAT), then answers nothing."""

    def handle(self, msgs) -> int:
        self.started = True
        return 0


def test_frame_0_is_not_re_sent_before_resend_s_after_the_start():
    clock = _Clock()
    beat = mavlink.MAVLink_heartbeat_message(0, 8, 0, 0, 3, 3)
    link, bridge = _Link(clock, ["garbage"] * 1500 + [beat]), _StartingBridge()  # the firmware speaks after 1.5 s
    assert _serve(bridge, link, _args(idle_timeout_s=0.7), clock) == 0
    assert bridge.resends == 1  # at 0.5 s after the start, not at once (the wait before it does not count)


def test_a_backlog_of_junk_past_the_flood_budget_is_discarded_unread(caplog):
    import socket

    from mavlink_dialect.bytelink import FLOOD_READS
    from mavlink_dialect.transport import open_link

    clock = _Clock()
    udp = open_link("udpin:127.0.0.1:0")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    class ClockedLink:
        """The real link, read without waits; each read takes 1 ms of the clock, a read of nothing its timeout."""

        def __getattr__(self, name):
            return getattr(udp, name)

        def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
            clock.t += 0.001 if udp._poll(0) else timeout_s
            return udp.recv(0.0, max_packets)

    try:
        for k in range(200):  # a backlog the smallest socket buffer holds
            sender.sendto(b"\x00junk %d" % k, udp.address)
        assert _serve(_Bridge(started=True), ClockedLink(), _args(), clock) == 0
        assert udp.discarded > 0 and udp.rx_reads <= FLOOD_READS and udp.rx_reads + udp.discarded == 200
        assert "flooded" in caplog.text
    finally:
        sender.close()
        udp.close()
