"""MAVSDK-Python against the real airship-sitl process: connects,
reads all parameters, sets one, arms."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim.params import PARAM_DEFS
from sitl_proc import env, free_udp_port, sitl, stop

pytest.importorskip("mavsdk")
CLIENT = Path(__file__).with_name("mavsdk_client.py")


def test_mavsdk_session(tmp_path):
    port = free_udp_port()
    client = subprocess.Popen([sys.executable, str(CLIENT), str(port)], cwd=tmp_path, env=env(),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with sitl(tmp_path, port):
            out, err = client.communicate(timeout=60)
    finally:
        stop(client)
    assert client.returncode == 0, err[-3000:]
    res = json.loads(out.strip().splitlines()[-1])
    assert res["found"]
    names = set(res["float_params"]) | set(res["int_params"])
    assert names == {d.name for d in PARAM_DEFS}
    assert res["float_params"]["ECS_KP"] == pytest.approx(0.01)
    assert res["dp_ref_after_set"] == pytest.approx(360.0)
    assert res.get("armed"), res.get("arm_denials")
    assert "DP_REF_PA 360" in (tmp_path / "airship-sitl.parm").read_text()


def test_mavsdk_flight_conventions(tmp_path):
    """Flight mode, in_air, health, home and battery as MAVSDK reads them; mission_raw upload,
    download and start; set_current_speed and hold() during the climb."""
    port = free_udp_port()
    client = subprocess.Popen([sys.executable, str(CLIENT.with_name("mavsdk_flight_client.py")), str(port)],
                              cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with sitl(tmp_path, port):
            out, err = client.communicate(timeout=120)
    finally:
        stop(client)
    assert client.returncode == 0, err[-3000:]
    res = json.loads(out.strip().splitlines()[-1])
    assert res["mode_on_ground"] == "READY" and res["in_air_on_ground"] is False
    h = res["health"]
    assert h["is_armable"] and h["is_global_position_ok"] and h["is_home_position_ok"]
    assert h["is_accelerometer_calibration_ok"]
    # no gyro, no magnetometer on this vehicle: MAVSDK's all-ok stays False, truthfully
    assert not h["is_gyrometer_calibration_ok"] and res["health_all_ok"] is False
    assert res["battery"] == [0.0, -1.0]  # no cell voltage, remaining unknown: not 65.535 V
    assert res["home"] == pytest.approx([24.446111, 118.067778], abs=1e-6)
    assert [(c, round(v, 3), z) for c, v, z in res["downloaded"]] == [
        (178, 1.0, 0.0), (16, 0.0, 300.0), (178, 0.8, 0.0), (16, 0.0, 600.0)]
    assert res["armed"] and res["mode_climbing"] == "MISSION" and res["in_air_climbing"] is True
    assert res["landed_state_climbing"] == "IN_AIR" and res["speed_set"]
    assert res["mode_after_hold"] == "HOLD"
    assert "cannot be streamed" not in err and "denied" not in err  # MAVSDK logs the vehicle's STATUSTEXTs


def _mission_client(tmp_path, port, *args, timeout_s, **sitl_kw):
    client = subprocess.Popen([sys.executable, str(CLIENT.with_name("mavsdk_mission_client.py")), *args],
                              cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with sitl(tmp_path, port, "-v", **sitl_kw):
            out, err = client.communicate(timeout=timeout_s)
    finally:
        stop(client)
    assert client.returncode == 0, err[-3000:]
    texts = [line for line in (tmp_path / "sitl.log").read_text().splitlines() if "STATUSTEXT" in line]
    return json.loads(out.strip().splitlines()[-1]), texts


def test_mavsdk_set_current_is_echoed_or_refused_without_a_storm(tmp_path):
    """MAVSDK repeats MISSION_SET_CURRENT on every MISSION_CURRENT of another seq, with no limit: the
    vehicle answered each one at once, thousands a second."""
    port = free_udp_port()
    res, texts = _mission_client(tmp_path, port, "set-current", str(port), timeout_s=90)
    assert res["downloaded"] == 4 and res["set_current_1"] == "SUCCESS"  # item 1 is in the current segment
    assert res["set_current_3_returned"] is False  # refused; MAVSDK never gives up
    refusals = [t for t in texts if "Set-current 3 refused" in t]
    assert 1 <= len(refusals) <= res["watched_s"] + 2  # at most one a second


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_mavsdk_uploads_complete_under_5_percent_loss(tmp_path):
    """Ten uploads of 8 items with 5 % loss each way. Every mission reaches the vehicle: a lost item is
    requested again within MAVSDK's patience (it gives up ~2.5 s after its last item). MAVSDK itself may
    still report a timeout when the final MISSION_ACK is lost (it never sends the last item again)."""
    port = free_udp_port()
    res, texts = _mission_client(tmp_path, port, "uploads", str(port), "10", timeout_s=240,
                                 gcs_options="?loss=0.05&seed=5")
    assert sum("Mission accepted" in t for t in texts) == 10, res
    assert res["ok"] >= 7, res
