"""`airship-plant hil`'s serving loop counts firmware silence only in waits that timed out."""

import argparse

from plant.hil import _serve


class _GarbageThenSilence:
    """A byte link that takes in ``garbage`` datagrams without a message, then stays silent."""

    def __init__(self, garbage: int):
        self.garbage = garbage
        self.rx_reads = 0
        self.calls = 0

    def recv(self, timeout_s: float = 0.0, max_packets: int | None = None) -> list:
        self.calls += 1
        if self.rx_reads < self.garbage:
            self.rx_reads += 1  # read, but nothing in it parsed
        return []


class _Bridge:
    started = False

    def __init__(self):
        self.heartbeats = 0

    def send_heartbeat(self) -> None:
        self.heartbeats += 1

    def handle(self, msgs) -> int:
        raise AssertionError("no message was received")


def _args(**kw):
    base = dict(url="udpin:127.0.0.1:0", duration_s=None, wait_timeout_s=0.19, idle_timeout_s=5.0, resend_s=0.5)
    return argparse.Namespace(**{**base, **kw})


def test_garbage_datagrams_are_not_firmware_silence():
    link, bridge = _GarbageThenSilence(garbage=500), _Bridge()
    assert _serve(bridge, link, _args()) == 2  # "no firmware": after 10 waits that timed out, not before
    assert link.calls == 500 + 10 and bridge.heartbeats == 1
