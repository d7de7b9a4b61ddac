"""Lockstep paced to the ground station (GCS_PACE_S): TIMESYNC requests, their answers, and the wait."""

from __future__ import annotations

import socket
import threading
import time

import pytest

import firmware_sim.app as app
from firmware_sim.app import Sitl, SitlConfig
from mavlink_dialect import mavlink

M = mavlink


class SlowStation:
    """A ground station slower than the lockstep SITL: a small receive buffer, a pause after every datagram.
    It answers the vehicle's TIMESYNC requests (the first ``answers`` of them) and counts sequence gaps."""

    def __init__(self, *, answers: int | None = None, pause_s: float = 0.002, rcvbuf: int = 32 << 10):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.answers_left = answers
        self.pause_s = pause_s
        self.answered = 0
        self.gaps = 0
        self.last_seq: int | None = None
        self.max_time_boot_ms = 0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            except OSError:
                return
            for m in self.mav.parse_buffer(data) or []:
                self._on(m, addr)
            time.sleep(self.pause_s)

    def _on(self, m, addr) -> None:
        if (m.get_srcSystem(), m.get_srcComponent()) != (1, 1):
            return
        seq = m.get_seq()
        if self.last_seq is not None and seq != (self.last_seq + 1) & 0xFF:
            self.gaps += 1
        self.last_seq = seq
        self.max_time_boot_ms = max(self.max_time_boot_ms, getattr(m, "time_boot_ms", 0) or 0)
        if m.get_type() == "TIMESYNC" and m.tc1 == 0 and (self.answers_left is None or self.answers_left > 0):
            if self.answers_left is not None:
                self.answers_left -= 1
            self.answered += 1
            self.sock.sendto(self.mav.timesync_encode(1, m.ts1).pack(self.mav), addr)

    def close(self) -> None:
        self._stop.set()
        self._t.join(5)
        self.sock.close()


def _fly(station: SlowStation, sim_s: float, pace_s: float):
    cfg = SitlConfig(until_done=False, max_sim_s=sim_s, control_rate_hz=10.0, manual=False,
                     gcs_urls=[f"udpout:127.0.0.1:{station.port}"], param_overrides={"GCS_PACE_S": pace_s})
    return Sitl(cfg).run()


def test_lockstep_waits_for_a_slow_station_so_it_loses_nothing():
    station = SlowStation()
    try:
        r = _fly(station, 600.0, 10.0)
        time.sleep(0.3)  # the last datagrams
    finally:
        station.close()
    assert r.sim_s >= 600.0
    assert station.answered >= 600 / 10 * 4 * 0.5  # a request every quarter window (2.5 s sim)
    assert station.gaps == 0  # without the wait its 32 KB buffer overflows; paced, nothing is dropped
    assert station.max_time_boot_ms >= 590_000


def test_a_station_that_stops_answering_is_no_longer_waited_for(monkeypatch):
    monkeypatch.setattr(app, "PACE_GIVE_UP_S", 0.3)
    station = SlowStation(answers=2, pause_s=0.0, rcvbuf=1 << 20)
    try:
        r = _fly(station, 300.0, 5.0)
    finally:
        station.close()
    assert r.sim_s >= 300.0
    assert station.answered == 2
    assert any("lockstep no longer waits" in text for _, _, text in r.events)


def test_a_station_that_never_answers_is_not_waited_for():
    silent = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    silent.bind(("127.0.0.1", 0))
    try:
        cfg = SitlConfig(until_done=False, max_sim_s=120.0, control_rate_hz=10.0, manual=False,
                         gcs_urls=[f"udpout:127.0.0.1:{silent.getsockname()[1]}"], param_overrides={"GCS_PACE_S": 1.0})
        r = Sitl(cfg).run()
    finally:
        silent.close()
    assert r.sim_s >= 120.0 and not any("no longer waits" in text for _, _, text in r.events)


@pytest.mark.parametrize("ts1", [-1000, 7, 10**15, 2**63 - 1])
def test_answers_with_stamps_never_sent_do_not_count(ts1):
    from firmware_sim.services import GroundLink
    from svc_kit import FakeVehicle

    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))  # the request goes somewhere that exists
    g = GroundLink(f"udpout:127.0.0.1:{peer.getsockname()[1]}", FakeVehicle())
    try:
        g.time_us = 5_000_000
        g.request_timesync()
        answer = M.MAVLink_timesync_message(123, ts1)
        answer._header = M.MAVLink_header(answer.id, srcSystem=255, srcComponent=190)
        g._on_timesync(answer)
        assert g.gcs_answered_us is None
        good = M.MAVLink_timesync_message(123, 5_000_000_000)
        good._header = M.MAVLink_header(good.id, srcSystem=255, srcComponent=190)
        g._on_timesync(good)
        assert g.gcs_answered_us == 5_000_000
        g.forget_timesync()  # a plant reset restarts sim time
        assert g.gcs_answered_us is None
    finally:
        g.close()
        peer.close()
