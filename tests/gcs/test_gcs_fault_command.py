"""The console's `fault` command against the real SITL: the request goes GCS -> vehicle -> plant, the answer back."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from gcs_proc import stop_group

from gcs.client import VehicleClient
from gcs.clock import WallClock
from gcs.commands import execute
from gcs.session import Session
from mavlink_dialect import mavlink as M
from mavlink_dialect.transport import open_link

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def session(tmp_path):
    link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    cmd = [sys.executable, "-m", "firmware_sim", "--lockstep", "--max-sim-s", "300",
           "--gcs", f"udpout:127.0.0.1:{link.address[1]}", "--param-file", "none"]
    log = open(tmp_path / "sitl.log", "wb")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    client = VehicleClient(link, WallClock(), command_timeout_s=1.0)
    try:
        client.wait_heartbeat(60)
        yield Session(client, out=lambda t: None)
    finally:
        stop_group(proc)
        log.close()
        link.close()


def test_fault_inject_list_clear(session):
    r = execute(session, "fault dp_pa bias 20 60")
    assert r.ok and r.text.startswith("fault #1 dp_pa bias 20"), r.text
    r = execute(session, "fault valve stuck_closed in=30")
    assert r.ok and "valve stuck_closed" in r.text, r.text
    r = execute(session, "fault list")
    assert r.ok and r.text.splitlines()[0] == "faults: 2" and len(r.text.splitlines()) == 3, r.text
    c = session.client
    for i in range(c.statustexts.maxlen):  # a long-running station: its STATUSTEXT history (200 kept) is full
        c.statustexts.append((6, f"old text {i}"))
        c.statustext_count += 1
    r = execute(session, "fault list")
    assert r.ok and r.text.splitlines()[0] == "faults: 2", r.text  # the plant's answer is still seen
    r = execute(session, "fault clear 1")
    assert r.ok and "cleared 1" in r.text, r.text
    r = execute(session, "fault rudder stuck")
    assert not r.ok and "usage: fault" in r.text
    r = execute(session, "fault valve stuck_partial 2")
    assert not r.ok and "magnitude" in r.text, r.text


@pytest.mark.parametrize("line, reason", [
    ("fault valve stuck_partial 2", "fault: magnitude 2 outside [0, 1] for stuck_partial"),
    ("fault helium bias 1", "fault: kind 'bias' is not valid for target helium; allowed leak"),
    ("fault hil seq_jump 2.5", "fault: magnitude 2.5 is not a non-zero integer for seq_jump"),
    ("fault dp_pa bias 5 in=10 at=1000", "fault: both a start delay and an onset altitude given; allowed one onset"),
    ("fault clear 70000", "fault: clear: fault id 70000 invalid; allowed 0 (all) to 65535"),
])
def test_the_console_refuses_what_the_vehicle_would_deny_before_sending(line, reason):
    from gcs.client import ClientError
    from gcs.cmdargs import fault_params

    with pytest.raises(ClientError) as exc:
        fault_params(line.split()[1:])
    assert str(exc.value) == reason
    assert fault_params("helium leak 0.01 60 in=5".split()) == (
        M.AIRSHIP_FAULT_ACTION_INJECT, M.AIRSHIP_FAULT_TARGET_HELIUM, M.AIRSHIP_FAULT_KIND_LEAK, 0.01, 60.0, 5.0, 0.0)


def test_the_vehicle_denies_a_bad_request_with_its_reason(session):
    """A ground station that does not check (MAVSDK, QGC, pymavlink) gets DENIED and the reason, not ACCEPTED."""
    c = session.client
    before = len(c.statustexts)
    r = c.command_long(M.MAV_CMD_AIRSHIP_FAULT, M.AIRSHIP_FAULT_ACTION_INJECT, M.AIRSHIP_FAULT_TARGET_HELIUM,
                       M.AIRSHIP_FAULT_KIND_BIAS, 1.0)
    assert r.result == M.MAV_RESULT_DENIED
    c.pump(0.2)
    texts = [t for _, t in list(c.statustexts)[before:]]
    assert "Fault denied: kind 'bias' is not valid for target helium; allowed leak" in texts, texts
    r = c.command_long(M.MAV_CMD_AIRSHIP_FAULT, M.AIRSHIP_FAULT_ACTION_INJECT, M.AIRSHIP_FAULT_TARGET_VALVE,
                       M.AIRSHIP_FAULT_KIND_STUCK_PARTIAL, 0.25)
    assert r.result == M.MAV_RESULT_ACCEPTED
    for _ in range(40):  # the plant's answer follows the ACK
        c.pump(0.05)
        texts = [t for _, t in list(c.statustexts)[before:] if t.startswith("plant: ")]
        if texts:
            break
    assert texts == ["plant: fault #1 valve stuck_partial 0.25 now"], texts
    # the console judges a number as the float32 the vehicle receives: a leak of 1e-50 kg/s is 0 there
    r = execute(session, "fault helium leak 1e-50")
    assert not r.ok and r.text == "fault: magnitude 0 outside (0, 100] for leak", r.text


def test_the_console_shows_the_vehicles_reason_for_a_denied_fault(session, monkeypatch):
    # a console whose own check passes what this vehicle denies (an older or another contract)
    import gcs.cmdargs

    monkeypatch.setattr(gcs.cmdargs.fault_contract, "check_command", lambda params: "")
    r = execute(session, "fault helium leak 500")
    assert not r.ok and r.text == "DENIED: Fault denied: magnitude 500 outside [0, 100] for leak", r.text
