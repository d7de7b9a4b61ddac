"""Failsafes: GCS link loss (enable, timeout, action), the lockstep wall-clock floor, the ground-link reports,
the ΔP-band timer, and which sensor faults may (and may not) trigger an action."""

import types
from dataclasses import replace

import pytest

from firmware_sim import alarms as A
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.failsafe import FailsafeManager
from firmware_sim.params import default_table
from firmware_sim.phases import ABORT, ASCENT, HOLD
from firmware_sim.services.streams import sensor_health, system_status
from mavlink_dialect import mavlink as M
from plant import load_scenario
from plant.faults import parse_faults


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


def _faulted(faults, params=None, sim_s=420.0):
    """A lockstep flight of the default scenario with [[faults]] (onsets at 300 s: ASCENT, ΔP settled)."""
    sc = replace(load_scenario(), faults=parse_faults(list(faults)))
    sitl = Sitl(SitlConfig(scenario=sc, until_done=False, max_sim_s=sim_s, param_overrides=dict(params or {})))
    return sitl, sitl.run()


def _fault(target, kind, at_s=300.0, **kw):
    return {"target": target, "kind": kind, "at_s": at_s, **kw}


def _stub_vehicle():
    """What FailsafeManager reads and writes of the vehicle; set_external keeps the FAILSAFE bit as the alarms do."""
    v = types.SimpleNamespace(phase=ASCENT, hold_alt_m=0.0, hold_at_ceiling=False, texts=[])
    alarms = types.SimpleNamespace(flags=0)
    alarms.set_external = lambda mask, bits, alt, t: setattr(alarms, "flags", (alarms.flags & ~mask) | (bits & mask))
    v.alarms, v.status, v.sample = alarms, types.SimpleNamespace(sensors_failed=0), types.SimpleNamespace(altitude_m=80.0)
    v._emit = lambda severity, text: v.texts.append(text)
    v.machine = types.SimpleNamespace(go=lambda phase, why: setattr(v, "phase", phase))
    return v


@pytest.mark.parametrize("gcs_enable", [0, 1])
def test_dp_timeout_counts_one_excursion_at_a_time(gcs_enable):
    """FS_DP_TIMEOUT (20 s) times each excursion from its start, whichever path the manager takes in band."""
    params = default_table()
    params.set("FS_GCS_ENABLE", gcs_enable)
    v = _stub_vehicle()
    fs = FailsafeManager(params, v)
    out_of_band = [(10.0, 10.1), (50.0, 69.9), (80.0, 101.0)]  # one frame, 19.9 s, then more than 20 s
    for k in range(1100):  # 10 Hz to 110 s
        t = round(k * 0.1, 1)
        band = A.DP_OUT_OF_BAND if any(a <= t < b for a, b in out_of_band) else 0
        v.alarms.flags = (v.alarms.flags & ~A.DP_OUT_OF_BAND) | band
        fs.update(t)
    assert [(round(t, 1), source, action) for t, source, action in fs.log] == [(100.0, "dP out of band", 1)]
    assert v.phase == HOLD


def test_two_short_dp_spikes_trigger_no_dp_failsafe():
    """Two one-frame ΔP spikes 100 s apart, each 0.1 s out of band against a 20 s FS_DP_TIMEOUT: no failsafe."""
    spike = dict(kind="spike", magnitude=2000.0)
    sitl, r = _faulted([_fault("dp_pa", at_s=300.0, **spike), _fault("dp_pa", at_s=400.0, **spike)], sim_s=410.0)
    assert r.alarms_ever & A.DP_OUT_OF_BAND
    assert not sitl.failsafe.log and r.phase == ASCENT


@pytest.mark.parametrize("kind", ["nan", "dropout"])
def test_accelerometer_failure_holds_as_configured_without_a_thrust_verdict(kind):
    """FS_SENS_ACTION = 1 on a dead accelerometer: HOLD, and it stays there. The thrust check weighs the thrust
    against the measured acceleration; on the held stand-in value it would condemn the healthy thrust (abort)."""
    sitl, r = _faulted([_fault("accel_up_mps2", kind)], {"FS_SENS_ACTION": 1})
    assert [source for _, source, _ in sitl.failsafe.log] == ["sensor loss"]
    assert not r.alarms_ever & A.THRUST_INEFFECTIVE and r.phase == HOLD


def test_thrust_loss_after_an_accelerometer_glitch_is_still_found():
    sitl, r = _faulted([_fault("accel_up_mps2", "nan", duration_s=1.0), _fault("thrust", "lost", at_s=330.0)])
    assert r.alarms_ever & A.THRUST_INEFFECTIVE and r.phase == ABORT
    assert ("thrust fault", 2) in [(source, action) for _, source, action in sitl.failsafe.log]


@pytest.mark.parametrize("fault, reported", [
    (_fault("film_t_mean_k", "nan", duration_s=0.1), None),
    (_fault("film_t_max_k", "spike", magnitude=500.0), None),
    (_fault("film_t_mean_k", "dropout", duration_s=10.0), "FILM_MEAN"),
    (_fault("t_atm_k", "nan", duration_s=10.0), "T_ATM"),
], ids=["film NaN frame", "film spike", "film dropout 10 s", "T_atm NaN 10 s"])
def test_telemetry_channel_faults_are_reported_but_fly_on(fault, reported):
    """Film temperatures and T_atm feed no controller, estimator or check: a rejected reading raises no
    TEMP_IMPLAUSIBLE and no sensor-loss action; one rejected for FS_SENS_REJ_S is still SENSOR_REJECTED."""
    sitl, r = _faulted([fault], sim_s=330.0)
    assert not sitl.failsafe.log and r.phase == ASCENT
    assert not r.alarms_ever & (A.TEMP_IMPLAUSIBLE | A.FAILSAFE)
    if reported:
        assert any(text.startswith(f"ALARM sensor rejected ({reported})") for _, _, text in r.events)


def test_an_implausible_but_valid_film_temperature_is_still_implausible():
    """Within frame validation's range, beyond PLS_T_MAX_K: TEMP_IMPLAUSIBLE and FS_PLS_ACTION, as documented."""
    sitl, r = _faulted([_fault("film_t_max_k", "bias", magnitude=60.0, duration_s=10.0)], {"PLS_T_MAX_K": 350},
                       sim_s=320.0)
    assert r.alarms_ever & A.TEMP_IMPLAUSIBLE and [s for _, s, _ in sitl.failsafe.log] == ["bad sensor data"]


def test_a_lasting_telemetry_dropout_leaves_the_valve_check_watching():
    """A film temperature out for good must not blind VALVE_INEFFECTIVE: a stuck valve is found as without it."""
    sitl, r = _faulted([_fault("film_t_mean_k", "dropout"), _fault("valve", "stuck_closed", at_s=320.0)],
                       sim_s=340.0)
    assert r.alarms_ever & A.VALVE_INEFFECTIVE and r.phase == ABORT


@pytest.mark.parametrize("offset_s, duration_s, aborts", [(3.0, 0.1, False), (30.0, 0.1, False), (3.0, 5.0, True)])
def test_one_corrupt_frame_stamp_is_no_sensor_loss_but_a_real_clock_jump_is(offset_s, duration_s, aborts):
    """One frame stamped 3 s or 30 s late (beyond SENS_TIMEOUT_S) is an outlier: the ascent goes on. A plant
    whose clock stays 3 s ahead for 5 s has really left a gap: SENSOR_TIMEOUT and FS_SENS_ACTION (abort)."""
    from firmware_sim.flight import run_flight

    fault = {"target": "hil", "kind": "time_offset", "magnitude": offset_s, "at_s": 300.0, "duration_s": duration_s}
    s = run_flight(None, max_sim_s=360.0, until_done=False, overrides={"faults": [fault]})
    assert s.aborted is aborts and s.phase == ("ABORT" if aborts else "ASCENT")
    assert bool(s.alarms_ever & A.SENSOR_TIMEOUT) is aborts
