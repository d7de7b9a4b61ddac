"""The station's live view: one vehicle only, the newest source of each field, and a lost link noticed."""

from __future__ import annotations

import logging

import pytest

from gcs.client import VehicleClient
from gcs.commands import execute
from gcs.session import Session
from gcs.telemetry import TelemetryState
from mavlink_dialect import mavlink
from mavlink_dialect.contract import Phase
from mavlink_dialect.modes import custom_mode

_MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def frame(sysid: int, msg):
    """``msg`` as received from ``sysid`` (packed and decoded, so its header is real)."""
    _MAV.srcSystem = sysid
    return _MAV.decode(bytearray(msg.pack(_MAV)))


def heartbeat(phase: int = int(Phase.IDLE), gcs: bool = False):
    if gcs:
        return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC,
                                             mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode(phase), 4, 3)


def envelope(t_ms: int, alt_m: float, phase: int):
    return mavlink.MAVLink_envelope_status_message(t_ms, 380, 380, 90000, 89620, 280, 281, 279, 275, 280, 300, 800,
                                                   0, 0.2, 100, 1.0, 1.0, alt_m, 0, phase)


def position(t_ms: int, alt_m: float):
    return mavlink.MAVLink_global_position_int_message(t_ms, 0, 0, int(alt_m * 1000), int(alt_m * 1000), 0, 0, 0, 0)


def test_two_vehicles_are_never_mixed_the_first_heard_is_followed(caplog):
    ts = TelemetryState()
    ts.update(frame(255, heartbeat(gcs=True)))  # another ground station locks nothing
    ts.update(frame(1, heartbeat(int(Phase.ASCENT))))
    with caplog.at_level(logging.WARNING, logger="gcs.telemetry"):
        for k in range(3):
            ts.update(frame(2, heartbeat(int(Phase.HOLD))))
            ts.update(frame(2, envelope(1000 * k, 5000.0, int(Phase.HOLD))))
    ts.update(frame(1, envelope(500, 120.0, int(Phase.ASCENT))))
    assert ts.system == 1
    assert ts.get("altitude") == 120.0
    assert ts.phase_name == "ASCENT"
    assert ts.ignored == {2: 6}
    said = [r.getMessage() for r in caplog.records if "another vehicle" in r.getMessage()]
    assert len(said) == 1 and "sysid 2" in said[0]


def test_the_target_system_given_is_followed_even_when_another_is_heard_first():
    ts = TelemetryState(2)
    ts.update(frame(1, heartbeat(int(Phase.HOLD))))
    ts.update(frame(1, envelope(100, 7000.0, int(Phase.HOLD))))
    ts.update(frame(2, heartbeat(int(Phase.ARMED))))
    ts.update(frame(2, envelope(100, 3.0, int(Phase.ARMED))))
    assert (ts.get("altitude"), ts.phase_name) == (3.0, "ARMED")
    assert 1 in ts.ignored


def test_a_vehicle_before_its_heartbeat_is_shown_and_kept_once_it_locks():
    ts = TelemetryState()
    ts.update(frame(1, envelope(100, 42.0, int(Phase.IDLE))))
    assert ts.get("altitude") == 42.0
    ts.update(frame(1, heartbeat()))
    assert ts.get("altitude") == 42.0


def test_a_stream_turned_off_hands_the_field_to_the_newer_standard_message():
    ts = TelemetryState()
    ts.update(frame(1, heartbeat(int(Phase.ASCENT))))
    ts.update(frame(1, envelope(1000, 5.0, int(Phase.ASCENT))))
    ts.update(frame(1, position(900, 4.9)))
    ts.update(frame(1, envelope(1100, 5.1, int(Phase.ASCENT))))
    assert ts.get("altitude") == pytest.approx(5.1)
    for k in range(5):  # interval ENVELOPE_STATUS 0: only the standard stream goes on
        ts.update(frame(1, position(2000 + 1000 * k, 6.0 + k)))
    assert ts.get("altitude") == pytest.approx(10.0)
    assert ts.get("time") == pytest.approx(6.0)  # sim time goes on too, so sim_timeout= still counts
    ts.update(frame(1, heartbeat(int(Phase.HOLD))))
    assert ts.phase_name == "HOLD"  # the heartbeat's mode is newer than the last ENVELOPE_STATUS phase


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def monotonic_s(self) -> float:
        return self.t

    def epoch_us(self) -> int:
        return int((1.8e9 + self.t) * 1e6)

    def sleep_s(self, s: float) -> None:
        self.t += s


class ScriptedLink:
    """recv() hands out queued frames, then nothing; every call advances the fake clock (no wall waits)."""

    def __init__(self, clock: FakeClock):
        self.clock = clock
        self.queue: list = []
        self.sent: list = []
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.on_bytes = None

    def recv(self, timeout_s: float):
        self.clock.t += max(timeout_s, 0.01)
        out, self.queue = self.queue, []
        return out

    def send(self, msg) -> None:
        self.sent.append(msg)


def _session(target_system: int = 0):
    clock = FakeClock()
    link = ScriptedLink(clock)
    said: list[str] = []
    s = Session(VehicleClient(link, clock, target_system=target_system, link_timeout_s=5.0), out=said.append)
    s.client.link_listeners.append(said.append)
    return s, link, clock, said


def test_no_link_yet_then_down_once_then_ok_again():
    s, link, clock, said = _session()
    c = s.client
    c.pump()
    assert c.link_up is None and c.link_text().startswith("no link yet")
    link.queue = [frame(1, heartbeat()), frame(1, envelope(100, 1.0, int(Phase.IDLE)))]
    c.pump()
    assert c.link_up is True and c.link_text().startswith("link 100.00 %")
    for _ in range(100):  # 10 s of silence
        c.pump(0.1)
    assert c.link_up is False and c.link_text().startswith("link DOWN")
    assert c.link_lost().startswith("link lost")
    assert [t for t in said if t.startswith("link 1")] == [said[0]] and said[0].startswith("link 1 down")
    link.queue = [frame(1, heartbeat())]
    c.pump()
    assert c.link_up is True and c.link_lost() is None
    assert said[-1] == "link 1 OK"


def test_a_wait_fails_with_link_lost_when_the_vehicle_goes_silent():
    s, link, clock, said = _session()
    link.queue = [frame(1, heartbeat(int(Phase.ASCENT))), frame(1, envelope(100, 50.0, int(Phase.ASCENT)))]
    s.client.pump()
    res = execute(s, "wait altitude>100 sim_timeout=60")
    assert not res.ok
    assert "link lost" in res.text and "\n" not in res.text
    assert clock.t < 10.0  # the link timeout (5 s) plus a check interval, not the wait's 3600 s limit


def test_the_own_health_check_still_wins_over_link_lost():
    s, link, clock, said = _session()
    s.stop_check = lambda: "SITL died"
    link.queue = [frame(1, heartbeat())]
    s.client.pump()
    assert s.health_check() == "SITL died"
    s.stop_check = lambda: None
    for _ in range(60):
        s.client.pump(0.1)
    assert s.health_check().startswith("link lost")


def test_a_session_copied_for_another_client_checks_that_clients_link():
    import dataclasses

    s, link, clock, said = _session()
    link.queue = [frame(1, heartbeat())]
    s.client.pump()
    for _ in range(60):
        s.client.pump(0.1)
    assert s.health_check().startswith("link lost")
    other, *_ = _session()
    copy = dataclasses.replace(s, client=other.client)
    assert copy.health_check() is None  # the new client's link (none yet), not the old one's
    s.stop_check = lambda: "SITL died"
    assert dataclasses.replace(s, client=other.client).health_check() == "SITL died"


def test_a_given_target_system_has_no_link_until_it_is_heard():
    s, link, clock, said = _session(target_system=2)
    for _ in range(100):
        s.client.pump(0.1)
    assert s.client.link_up is None and s.client.link_lost() is None
    link.queue = [frame(1, heartbeat())]  # another vehicle is not the link
    s.client.pump()
    assert s.client.link_up is None
    link.queue = [frame(2, envelope(100, 1.0, int(Phase.IDLE)))]
    s.client.pump()
    assert s.client.link_up is True


def test_the_status_command_shows_the_link_as_it_is():
    from gcs.commands import status_text

    s, link, clock, said = _session()
    s.client.pump()
    assert status_text(s).splitlines()[-1].startswith("no link yet")  # not "link 100.00 %" before any frame
    link.queue = [frame(1, heartbeat()), frame(1, envelope(100, 1.0, int(Phase.IDLE)))]
    s.client.pump()
    assert status_text(s).splitlines()[-1].startswith("link 100.00 %")
    for _ in range(100):
        s.client.pump(0.1)
    assert status_text(s).splitlines()[-1].startswith("link DOWN")
