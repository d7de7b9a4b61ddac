"""An external plant that falls silent: the GCS is told (STATUSTEXT, HEARTBEAT EMERGENCY) before the firmware stops."""

import json
import socket

import subprocess
import sys

from _hilutil import env, wait_for_file

from mavlink_dialect import mavlink


def _drain(sock) -> list:
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    msgs = []
    while True:
        try:
            data = sock.recv(65536)
        except (BlockingIOError, socket.timeout):
            return msgs
        msgs += [m for m in (mav.parse_buffer(data) or []) if m is not None]
        mav.buf, mav.buf_index = bytearray(), 0  # one datagram, whole frames


def test_plant_lost_tells_the_gcs_and_writes_the_summary(tmp_path, plant_proc):
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    try:
        port_file = tmp_path / "port"
        plant = plant_proc("udpin:127.0.0.1:0", "--port-file", str(port_file), "--duration-s", "20")
        port = wait_for_file(port_file, plant)
        summary = tmp_path / "summary.json"
        cmd = [sys.executable, "-m", "firmware_sim", "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}",
               "--param-file", "none", "--auto", "--hil", f"udpout:127.0.0.1:{port}", "--lockstep", "--hil-timeout-s", "3",
               "--max-sim-s", "600", "--summary", str(summary)]
        fw = subprocess.run(cmd, cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=300)
        msgs = _drain(gcs)
    finally:
        gcs.close()
    assert fw.returncode == 1, fw.stderr
    assert json.loads(summary.read_text())["time_to_ceiling_s"] is None
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert any("FAILSAFE sensor loss: abort" in t for t in texts), (texts, fw.stderr[-1500:])
    assert any(t.startswith("plant lost") for t in texts), texts
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert beats and beats[-1].system_status == mavlink.MAV_STATE_EMERGENCY, [
        (b.custom_mode, b.system_status) for b in beats[-5:]] + texts[-6:]
    sensors = mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    assert any(m.get_type() == "SYS_STATUS" and not m.onboard_control_sensors_health & sensors for m in msgs)



#: A plant process: 20 lockstep frames (one per datagram of the firmware), then only HEARTBEATs, ~500 a second.
_FLOODING_PLANT = """
import socket, sys, time
sys.path.insert(0, sys.argv[1])
from test_validation import frame
from mavlink_dialect import mavlink
mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=200)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
for k in range(20):
    _, peer = s.recvfrom(65536)
    s.sendto(b"".join(m.pack(mav) for m in frame(k, k * 100_000)), peer)
beat = mavlink.MAVLink_heartbeat_message(0, 8, 0, 0, 3, 3).pack(mav)
t_end = time.monotonic() + 120
while time.monotonic() < t_end:
    s.sendto(beat, peer)
    time.sleep(0.002)
"""


def test_traffic_that_completes_no_frame_does_not_hide_a_lost_plant():
    """A plant that stops sending frames but floods heartbeats: SENSOR_TIMEOUT, the GCS kept served, plant lost."""
    from pathlib import Path

    from firmware_sim.app import Sitl, SitlConfig
    from firmware_sim.records import Alarm

    plant = subprocess.Popen([sys.executable, "-c", _FLOODING_PLANT, str(Path(__file__).parent)], env=env(),
                             stdout=subprocess.PIPE, text=True)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    try:
        port = int(plant.stdout.readline())
        sitl = Sitl(SitlConfig(hil_url=f"udpout:127.0.0.1:{port}", hil_timeout_s=3.0, param_file=None, manual=True,
                               gcs_urls=[f"udpout:127.0.0.1:{gcs.getsockname()[1]}"], max_sim_s=600.0))
        r = sitl.run()  # returns: the flood must not keep the plant-loss check from running
        msgs = _drain(gcs)
    finally:
        plant.kill()
        plant.wait()
        gcs.close()
    assert sitl.plant_lost and sitl.hil.stats["frames"] == 20
    assert r.alarms & Alarm.SENSOR_TIMEOUT
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert any(t.startswith("plant lost") for t in texts), texts
    assert any(m.get_type() == "HEARTBEAT" for m in msgs)


def test_a_link_that_fails_ends_the_flight_as_a_lost_plant():
    """A transport error (e.g. a serial line that hung up) on the plant link: one error line, the GCS told."""
    from firmware_sim.app import Sitl, SitlConfig
    from mavlink_dialect.transport import LinkError

    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    try:
        sitl = Sitl(SitlConfig(hil_url=f"udpout:127.0.0.1:{peer.getsockname()[1]}", param_file=None, manual=True))

        def broken(*a, **k):
            raise LinkError("serial link lost: [Errno 5] Input/output error")

        sitl.link.recv = broken
        r = sitl.run()
    finally:
        peer.close()
    assert r.plant_lost
    assert any("plant lost: link failed (serial link lost" in text for _, _, text in r.events)
