"""`airship-gcs run` against a vehicle that goes silent: the link is said down and a wait fails promptly."""

from __future__ import annotations

import socket

from gcs.cli import main

from fake_vehicle import FakeVehicle


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_wait_fails_with_link_lost_after_the_vehicle_stops(tmp_path, capsys, monkeypatch):
    import gcs.script

    script = tmp_path / "s.txt"
    script.write_text("wait altitude>=0 timeout=120\nwait altitude>100000 sim_timeout=1000000\n")
    port = _free_udp_port()
    v = FakeVehicle(port, speedup=10.0).start()
    real_execute = gcs.script.execute
    ran: list[str] = []

    def execute_then_silence(s, line):
        res = real_execute(s, line)
        ran.append(line)
        if len(ran) == 1:  # line 1 has its result: the vehicle goes silent, as a killed SITL does
            v.stop()
        return res

    monkeypatch.setattr(gcs.script, "execute", execute_then_silence)
    try:
        rc = main(["run", str(script), "--connect", f"udpin:127.0.0.1:{port}", "--link-timeout", "1"])
    finally:
        v.stop()
    out = capsys.readouterr().out
    assert rc == 1, out
    assert "line 1: FAILED" not in out, out
    assert "link 1 down" in out
    assert "link lost" in out and "line 2: FAILED" in out
