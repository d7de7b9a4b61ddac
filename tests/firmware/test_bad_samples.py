"""Short lockstep flights with the bad samples measured against the firmware before it validated
its input (one NaN ΔP, one NaN zacc, time_usec 600 s behind, frame_seq = 0 without the reset flag,
T_air = 0 K for 10 s): each must now be rejected, counted and survived.

The faults are injected between the in-process plant and the firmware, on the HIL messages
themselves, so the firmware sees exactly what a faulty external plant would send.
"""

import math

import pytest

from firmware_sim import phases
from firmware_sim.app import Sitl, SitlConfig
from mavlink_dialect import mavlink
from mavlink_dialect.contract import Alarm

AT_S = 300.0  # onset, in ASCENT
END_S = 400.0


def fly(mutate, answer_time=None, end_s=END_S):
    """Fly to end_s; mutate(msgs, t_s) may change each frame's messages from AT_S on."""
    sitl = Sitl(SitlConfig(max_sim_s=end_s, record_hz=1.0))
    bridge = sitl.plant.bridge
    send, handle = bridge._send_many, bridge.handle
    true_dp = []

    def send_many(msgs):
        t_s = msgs[-1].time_usec * 1e-6
        true_dp.append(bridge.plant.sensors().dp_pa)
        if t_s >= AT_S:
            msgs = [m.__class__(*[getattr(m, f) for f in m.fieldnames]) for m in msgs]  # copies
            mutate(msgs, t_s)
        send(msgs)

    def handle_answer(msgs):
        if answer_time is not None:
            for m in msgs:
                if m.__class__ is mavlink.MAVLink_hil_actuator_controls_message:
                    m.time_usec = answer_time(m.time_usec, bridge.time_us)
        return handle(msgs)

    bridge._send_many = send_many
    sitl.plant._handle = handle_answer
    r = sitl.run()
    return sitl, r, true_dp


def once(at_s=AT_S):
    done = []

    def gate(t_s):
        if t_s >= at_s and not done:
            done.append(t_s)
            return True
        return False

    return gate


def of(msgs, type_name):
    return next(m for m in msgs if m.get_type() == type_name)


def assert_survived(sitl, r, true_dp):
    v = sitl.vehicle
    assert r.sim_s >= END_S - 0.2 and v.phase == phases.ASCENT
    assert all(math.isfinite(x.valve_opening) and 0.0 <= x.valve_opening <= 1.0 for x in r.records)
    assert all(math.isfinite(x.thrust_n) and 0.0 <= x.thrust_n <= x.thrust_max_n for x in r.records)
    assert all(math.isfinite(f) for f in v.status[5:18] if isinstance(f, float))
    assert 300.0 <= min(true_dp[int(AT_S * 10):]) and max(true_dp[int(AT_S * 10):]) <= 600.0
    assert r.records[-1].altitude_m > r.records[int(AT_S) - 1].altitude_m + 20  # still climbing


def test_one_nan_diff_pressure():
    gate = once()
    sitl, r, dp = fly(lambda msgs, t: gate(t) and setattr(of(msgs, "HIL_SENSOR"), "diff_pressure", math.nan))
    assert sitl.hil.rejections["DP"] == 1 and sitl.vehicle.ecs.refused == 0
    assert_survived(sitl, r, dp)


def test_two_inf_diff_pressure():
    n = []

    def mutate(msgs, t):
        if len(n) < 2:
            n.append(t)
            of(msgs, "HIL_SENSOR").diff_pressure = math.inf

    sitl, r, dp = fly(mutate)
    assert sitl.hil.rejections["DP"] == 2
    assert_survived(sitl, r, dp)


def test_one_nan_zacc():
    gate = once()
    sitl, r, dp = fly(lambda msgs, t: gate(t) and setattr(of(msgs, "HIL_SENSOR"), "zacc", math.nan))
    assert sitl.hil.rejections["ACCEL_UP"] == 1
    assert math.isfinite(sitl.vehicle.est.bd_n)
    assert_survived(sitl, r, dp)
    assert max(abs(x.climb_mps - x.climb_ref_mps) for x in r.records[int(AT_S):]) < 0.05


def test_time_usec_600_s_behind_persistently():
    def mutate(msgs, t):
        for m in msgs:
            if hasattr(m, "time_usec"):
                m.time_usec -= 600_000_000

    # the faulty plant matches the answers against the time it sent
    sitl, r, dp = fly(mutate, answer_time=lambda t_us, expect: expect if t_us + 600_000_000 == expect else t_us)
    assert sitl.hil.stats["time_rejected"] == int((END_S - AT_S) * 10) + 1
    assert r.records[-1].time_us >= (END_S - 1) * 1e6  # control, alarms and telemetry kept going
    assert r.alarms & Alarm.SENSOR_REJECTED
    assert any("sensor rejected (TIME)" in text for _, _, text in r.events)
    assert_survived(sitl, r, dp)


def test_frame_seq_zero_without_reset_flag():
    gate = once()
    sitl, r, dp = fly(lambda msgs, t: gate(t) and setattr(of(msgs, "ENVELOPE_SENSORS"), "frame_seq", 0))
    assert sitl.hil.stats["resets"] == 0 and sitl.hil.stats["seq_errors"] == 1 and sitl.hil.stats["lost"] == 0
    assert not any("plant reset" in text for _, _, text in r.events)
    assert_survived(sitl, r, dp)


def test_t_air_zero_kelvin_for_10_s():
    def mutate(msgs, t):
        if t < AT_S + 10.0 - 1e-6:
            of(msgs, "ENVELOPE_SENSORS").t_air_k = 0.0

    sitl, r, dp = fly(mutate)
    assert sitl.hil.rejections["T_AIR"] == 100
    assert r.alarms_ever & Alarm.SENSOR_REJECTED and not r.alarms & Alarm.SENSOR_REJECTED  # raised, then cleared
    assert_survived(sitl, r, dp)


@pytest.mark.parametrize("attr", ["diff_pressure", "zacc"])
def test_nan_with_a_ground_link_open_keeps_the_process_alive(attr, tmp_path):
    import socket

    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.setblocking(False)
    port = gcs.getsockname()[1]
    try:
        gate = once()
        sitl = Sitl(SitlConfig(max_sim_s=AT_S + 20.0, gcs_urls=[f"udpout:127.0.0.1:{port}"], param_file=None))
        bridge = sitl.plant.bridge
        send = bridge._send_many

        def send_many(msgs):
            if gate(msgs[-1].time_usec * 1e-6):
                msgs = [m.__class__(*[getattr(m, f) for f in m.fieldnames]) for m in msgs]
                setattr(of(msgs, "HIL_SENSOR"), attr, math.nan)
            send(msgs)

        bridge._send_many = send_many
        r = sitl.run()
        assert r.sim_s >= AT_S + 19.9 and r.phase == phases.ASCENT
        got = 0
        while True:
            try:
                got += len(gcs.recv(65535))
            except BlockingIOError:
                break
        assert got > 0
    finally:
        gcs.close()
