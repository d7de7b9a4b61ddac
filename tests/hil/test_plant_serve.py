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


def test_messages_that_answer_nothing_do_not_stop_the_re_sends(caplog):
    clock = _Clock()
    beat = mavlink.MAVLink_heartbeat_message(0, 8, 0, 0, 3, 3)
    link, bridge = _Link(clock, [beat] * 3000), _Bridge(started=True)  # 3 s of a 1 kHz heartbeat flood
    assert _serve(bridge, link, _args(), clock) == 0  # then silence: done after 5 s without a message
    assert bridge.resends == 2 * 3 + 9  # every 0.5 s during the flood and the 5 s of silence after it
    assert "answer nothing" in caplog.text
    assert 8.0 <= clock.t < 8.1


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
