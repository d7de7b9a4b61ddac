"""Telemetry in sim time, SET/GET_MESSAGE_INTERVAL, REQUEST_MESSAGE."""

import pytest

from svc_kit import M

SIM_S = 100  # ticks of 10 ms per sim second


@pytest.mark.parametrize("wall_per_tick_s", [0.01, 1e-5])  # real time and 1000x
def test_default_rates_are_sim_time(harness, wall_per_tick_s):
    h = harness
    h.gcs.take()
    h.step(10 * SIM_S, wall_per_tick_s=wall_per_tick_s)
    counts = {}
    for m in h.gcs.take():
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    for name, n in (("HEARTBEAT", 10), ("SYS_STATUS", 10), ("GLOBAL_POSITION_INT", 20), ("VFR_HUD", 20),
                    ("SCALED_PRESSURE", 20), ("ALTITUDE", 20), ("ENVELOPE_STATUS", 20), ("MISSION_CURRENT", 10)):
        assert abs(counts.get(name, 0) - n) <= 1, (name, counts)
    assert "FILM_TEMPERATURE_MAP" not in counts  # the double has no map


def test_message_contents(harness):
    h = harness
    env = h.wait_for("ENVELOPE_STATUS")
    assert env.dp_pa == pytest.approx(480.0) and env.dp_ref_pa == pytest.approx(500.0) and env.phase == 0
    sp = h.wait_for("SCALED_PRESSURE")
    assert sp.press_abs == pytest.approx(1013.25) and sp.press_diff == pytest.approx(4.8)
    assert sp.temperature == 1500
    gp = h.wait_for("GLOBAL_POSITION_INT")
    assert gp.lat == 399000000 and gp.vz == -40
    assert h.wait_for("VFR_HUD").climb == pytest.approx(0.4)


def test_gps_raw_int_reports_the_fix_a_gps_indicator_reads(harness):
    h = harness
    gps = h.wait_for("GPS_RAW_INT")
    assert (gps.fix_type, gps.lat, gps.lon, gps.alt) == (M.GPS_FIX_TYPE_3D_FIX, 399000000, 1164000000,
                                                         round(h.vehicle.altitude_m * 1000))
    assert (gps.eph, gps.epv, gps.vel, gps.cog, gps.satellites_visible) == (0xFFFF, 0xFFFF, 0xFFFF, 0xFFFF, 0xFF)
    first = h.gcs.take("GPS_RAW_INT")
    h.step(100)  # 1 s of sim time at the 1 Hz default
    assert len(h.gcs.take("GPS_RAW_INT")) + len(first) in (1, 2)
    h.vehicle.sensors_ok = False  # the vehicle condemns its sensors: no fix
    assert h.wait_for("GPS_RAW_INT").fix_type == M.GPS_FIX_TYPE_NO_FIX


def test_set_get_interval_and_one_shot(harness):
    h = harness
    h.vehicle.film_map = (8, 12, tuple(range(28000, 28096)))
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ENVELOPE_STATUS, 100_000)  # 10 Hz
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, -1)
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED
    h.gcs.take()
    h.step(10 * SIM_S, wall_per_tick_s=1e-5)
    h.step()  # a real-time tick sends what the fast ticks held for one datagram (at most HOLD_SIM_US)
    got = h.gcs.take()
    assert abs(sum(m.get_type() == "ENVELOPE_STATUS" for m in got) - 100) <= 1
    assert not any(m.get_type() == "VFR_HUD" for m in got)
    assert sum(m.get_type() == "FILM_TEMPERATURE_MAP" for m in got) == 1
    fm = next(m for m in got if m.get_type() == "FILM_TEMPERATURE_MAP")
    assert (fm.rows, fm.cols, fm.temperature_ck[0]) == (8, 12, 28000)

    h.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ENVELOPE_STATUS)
    assert h.ack(M.MAV_CMD_GET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED
    mi = h.wait_for("MESSAGE_INTERVAL", 5)
    assert (mi.message_id, mi.interval_us) == (M.MAVLINK_MSG_ID_ENVELOPE_STATUS, 100_000)
    h.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD)
    assert h.wait_for("MESSAGE_INTERVAL", 5).interval_us == -1
    h.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 4242)  # unknown: 0 = not available
    assert h.wait_for("MESSAGE_INTERVAL", 5).interval_us == 0

    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, 0)  # back to default
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED
    h.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD)
    assert h.wait_for("MESSAGE_INTERVAL", 5).interval_us == 500_000
    for bad in ((4242, 100_000), (M.MAVLINK_MSG_ID_VFR_HUD, 10), (M.MAVLINK_MSG_ID_VFR_HUD, -7)):
        h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, *bad)
        assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_DENIED

    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_SCALED_PRESSURE)
    assert h.ack(M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_ACCEPTED
    assert h.wait_for("SCALED_PRESSURE", 1)
    h.command(M.MAV_CMD_REQUEST_MESSAGE, 4242)
    assert h.ack(M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_DENIED


def test_a_builder_that_fails_drops_only_its_message(harness):
    import dataclasses

    h = harness
    real = h.vehicle.telemetry
    h.vehicle.telemetry = lambda: dataclasses.replace(real(), thrust_n=float("nan"))  # int(round(nan)) in VFR_HUD
    h.gcs.take()
    h.step(2 * SIM_S, wall_per_tick_s=1e-5)
    got = {m.get_type() for m in h.gcs.take()}
    assert "VFR_HUD" not in got and {"HEARTBEAT", "ENVELOPE_STATUS", "GLOBAL_POSITION_INT"} <= got
    assert h.link.stats["tx_build_failed"] >= 3


@pytest.mark.parametrize("interval_us", [0.5, 1e-3, -0.5, -1.5])
def test_fractional_interval_is_denied_not_default(harness, interval_us):
    h = harness
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, 100_000)
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, interval_us)
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_DENIED
    h.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD)
    assert h.wait_for("MESSAGE_INTERVAL", 5).interval_us == 100_000  # unchanged
