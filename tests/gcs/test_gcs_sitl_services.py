"""Against the real vehicle services: the GCS client's param, mission, interval,
signing and command paths work with firmware_sim's GroundLink, not only with the fake vehicle."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from gcs_proc import stop_group

from gcs import mission, trajectory
from gcs.client import VehicleClient
from gcs.clock import WallClock
from gcs.commands import execute
from gcs.session import Session
from mavlink_dialect import mavlink
from mavlink_dialect.transport import open_link

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def sitl_client(tmp_path):
    link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    key = tmp_path / "key"
    key.write_bytes(bytes(range(1, 33)))
    # Free-running once in ASCENT (about 1000x while the client answers TIMESYNC, GCS_PACE_S, so that nothing
    # is lost while the test code runs): the sim-time limit (10 days, ~15 min of wall time) must outlast the
    # rest of the test however loaded the machine is; 12 h ran out under bench/suite_under_load.sh.
    cmd = [sys.executable, "-m", "firmware_sim", "--lockstep", "--max-sim-s", "864000",
           "--gcs", f"udpout:127.0.0.1:{link.address[1]}", "--param-file", str(tmp_path / "p.parm"),
           "--signing-key", str(key), "--allow-unsigned-heartbeat", "--set", "GCS_PACE_S=60"]
    log = open(tmp_path / "sitl.log", "wb")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    client = VehicleClient(link, WallClock(), command_timeout_s=5.0)
    try:
        yield client, key, proc
    finally:
        stop_group(proc)
        log.close()
        link.close()


def test_services_against_real_sitl(sitl_client, tmp_path):
    client, key, proc = sitl_client
    client.wait_heartbeat(60)
    s = Session(client, out=lambda t: None, signing_key_path=key)
    # Signing first: the vehicle rejects unsigned commands, parameter writes and missions.
    assert execute(s, "signing setup").ok
    ps = client.param_list(timeout_s=20)
    assert {"ASC_CEIL_M", "DP_BAND_MIN", "DP_BAND_MAX"} <= set(ps)
    assert len(ps) == client.param_count
    assert client.param_get("ASC_CEIL_M").value == 20000
    ok, pv = client.param_set("DP_BAND_MIN", 310)
    assert ok and pv.value == 310
    ok, pv = client.param_set("DP_BAND_MIN", -5)  # out of range: refused, unchanged
    assert not ok and pv.value == 310
    prof = trajectory.load_profile("paper")
    mission.upload(client, trajectory.to_mission(prof))
    assert trajectory.from_mission(mission.download(client)).segments == prof.segments
    assert client.set_message_interval(mavlink.MAVLINK_MSG_ID_ENVELOPE_STATUS, 10).ok
    r = execute(s, "wait dp>0 sim_timeout=60 timeout=300")
    assert r.ok, r.text
    assert client.command_long(42424).name == "UNSUPPORTED"
    assert client.takeoff(20000).name == "DENIED"  # not armed
    # phases as modes, by name, through DO_SET_MODE
    assert execute(s, "mode ARMED").ok and execute(s, "wait phase==ARMED timeout=60").ok
    assert execute(s, "mode ASCENT").ok and execute(s, "wait phase==ASCENT timeout=60").ok
    assert execute(s, "mode HOLD").ok
    r = execute(s, "wait phase==HOLD timeout=60")
    assert r.ok and r.text.endswith("phase = HOLD"), r.text
    r = execute(s, "mode DECELERATION")
    assert not r.ok, (r.text, client.statustexts)
    assert not execute(s, "mode NOSUCH").ok
    assert proc.poll() is None
    assert client.seq.lost == 0
