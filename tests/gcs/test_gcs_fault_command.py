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
    r = execute(session, "fault clear 1")
    assert r.ok and "cleared 1" in r.text, r.text
    r = execute(session, "fault rudder stuck")
    assert not r.ok and "usage: fault" in r.text
    r = execute(session, "fault valve stuck_partial 2")
    assert not r.ok and "magnitude" in r.text, r.text
