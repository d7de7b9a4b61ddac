"""Failsafes: GCS link loss (enable, timeout, action), the lockstep wall-clock floor, and the ground-link reports."""

import types

from firmware_sim import alarms as A
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.phases import ASCENT, HOLD
from firmware_sim.services.streams import sensor_health, system_status
from mavlink_dialect import mavlink as M


def _flight(enable: int, action: int = 1):
    sitl = Sitl(SitlConfig(until_done=False, max_sim_s=200.0,
                           param_overrides={"FS_GCS_ENABLE": enable, "FS_GCS_ACTION": action, "FS_GCS_TIMEOUT": 10}))
    # a GCS heard until t = 100 s of sim time, silent afterwards (on the wall clock too)
    sitl._gcs_silence_s = lambda: max(0.0, sitl.clock.now_us * 1e-6 - 100.0)
    return sitl, sitl.run()


def test_gcs_loss_holds_after_the_timeout_when_enabled():
    sitl, r = _flight(1)
    assert r.phase == HOLD
    t, source, action = sitl.failsafe.log[0]
    assert source == "GCS link lost" and action == 1 and 110.0 <= t <= 110.2
    assert r.alarms & A.GCS_LINK_LOST and r.alarms & A.FAILSAFE
    assert any(text.startswith("FAILSAFE GCS link lost: hold") for _, _, text in r.events)


def test_gcs_loss_is_ignored_when_disabled():
    sitl, r = _flight(0)
    assert r.phase == ASCENT and not r.alarms_ever & (A.GCS_LINK_LOST | A.FAILSAFE)


def test_gcs_silence_needs_the_wall_clock_to_agree_in_lockstep():
    sitl = Sitl(SitlConfig(until_done=False, max_sim_s=1.0))
    now = sitl.wall.monotonic_s()
    sitl.ground = [types.SimpleNamespace(gcs_last_seen=lambda: (0, now))]
    sitl.clock.now_us = 500_000_000  # 500 s of sim since the heartbeat, but only just now on the wall
    assert sitl._gcs_silence_s() < 1.0
    sitl.ground = [types.SimpleNamespace(gcs_last_seen=lambda: (0, now - 10.0))]
    assert sitl._gcs_silence_s() == 500.0
    sitl.ground = [types.SimpleNamespace(gcs_last_seen=lambda: (None, None))]
    assert sitl._gcs_silence_s() is None
    sitl.ground = []
    sitl.close()


def test_heartbeat_and_sys_status_show_a_failsafe():
    assert system_status(M.AIRSHIP_PHASE_ASCENT, A.FAILSAFE) == M.MAV_STATE_CRITICAL
    assert system_status(M.AIRSHIP_PHASE_ABORT, A.FAILSAFE) == M.MAV_STATE_EMERGENCY
    assert system_status(M.AIRSHIP_PHASE_ASCENT, 0) == M.MAV_STATE_ACTIVE
    tel = types.SimpleNamespace(sensors_healthy=True, alarms=A.DP_SENSOR_FAULT)
    health = sensor_health(tel)
    assert not health & M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE and health & M.MAV_SYS_STATUS_SENSOR_GPS
