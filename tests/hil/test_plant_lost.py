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
