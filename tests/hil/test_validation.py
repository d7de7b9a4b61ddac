"""Validation where samples enter the firmware: every HIL frame becomes one checked SensorSample.

A value that is not finite or outside its physical range is replaced by the last
good one and counted per channel; time must move forward; a channel rejected for
longer than FS_SENS_REJ_S is reported as failed (the SENSOR_REJECTED alarm).
"""

import math

import pytest

from firmware_sim.hil_link import FIELDS, RANGES, HilLink
from firmware_sim.params import default_table
from firmware_sim.records import ActuatorCommand, SensorChannel, SensorSample
from mavlink_dialect import HIL_GRAVITY_MPS2 as G0
from mavlink_dialect import mavlink
from mavlink_dialect.transport import InprocHub, open_link

GOOD = dict(p_atm_pa=95_000.0, dp_pa=355.0, p_in_pa=95_355.0, t_air_k=285.0, t_he_k=286.0, t_atm_k=284.0,
            altitude_m=521.0, climb_mps=0.5, accel_up_mps2=0.01, lat_deg=24.4, lon_deg=118.1,
            ballonet_volume_m3=480.0, film_t_min_k=280.0, film_t_mean_k=290.0, film_t_max_k=300.0)


def frame(seq, t_us, flags=0, **over):
    v = {**GOOD, **over}
    return [
        mavlink.MAVLink_hil_sensor_message(t_us, 0, 0, -(G0 + v["accel_up_mps2"]), 0, 0, 0, 0, 0, 0,
                                           v["p_atm_pa"] / 100.0, v["dp_pa"] / 100.0, 0, 0, 0, 0),
        mavlink.MAVLink_hil_gps_message(t_us, 3, round(v["lat_deg"] * 1e7), round(v["lon_deg"] * 1e7),
                                        round(v["altitude_m"] * 1000), 0, 0, 0, 0, 0, round(-v["climb_mps"] * 100),
                                        0, 10),
        mavlink.MAVLink_envelope_sensors_message(t_us, seq, v["t_air_k"], v["t_he_k"], v["t_atm_k"], v["p_in_pa"],
                                                 v["ballonet_volume_m3"], v["film_t_min_k"], v["film_t_mean_k"],
                                                 v["film_t_max_k"], flags),
    ]


def raw(seq, t_us, **fields):
    """A frame whose values are set after construction (so NaN/inf reach the decoder as a plant would send them)."""
    msgs = frame(seq, t_us)
    hs, gps, env = msgs
    for name, value in fields.items():
        target = {"diff_pressure": hs, "abs_pressure": hs, "zacc": hs, "alt": gps, "vd": gps}.get(name, env)
        setattr(target, name, value)
    return msgs


@pytest.fixture
def link():
    hub = InprocHub()
    fw_end = open_link("inproc:hil", hub=hub)
    plant_end = open_link("inproc:hil", hub=hub, source_component=200)
    samples = []
    params = default_table()

    def on_frame(sample):
        samples.append(sample)
        hil.send_actuators(ActuatorCommand(0.1, 100.0, 0.1, True))

    hil = HilLink(fw_end, on_frame, params=params)
    hil.plant_end, hil.params, hil.samples = plant_end, params, samples
    return hil


def fly(hil, n, t0_s=0.0, seq0=0, **bad):
    for k in range(n):
        hil.handle(raw(seq0 + k, int(round((t0_s + 0.1 * k) * 1e6)), **bad) if bad else
                   frame(seq0 + k, int(round((t0_s + 0.1 * k) * 1e6))))


def test_good_frames_give_the_converted_values_by_name(link):
    fly(link, 2)
    s = link.samples[-1]
    for name, value in GOOD.items():
        assert getattr(s, name) == pytest.approx(value, abs=1e-6), name
    assert (s.time_us, s.frame_seq, s.rejected, s.failed, s.stale) == (100_000, 1, 0, 0, False)
    assert s == SensorSample(**s._asdict())  # the decoder's positional build matches the named fields
    assert sum(link.rejections.values()) == 0


@pytest.mark.parametrize("field,channel", [("diff_pressure", SensorChannel.DP), ("zacc", SensorChannel.ACCEL_UP),
                                           ("t_air_k", SensorChannel.T_AIR), ("p_in_pa", SensorChannel.P_IN)])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_value_is_replaced_by_the_last_good_and_counted(link, field, channel, bad):
    fly(link, 3)
    good = link.samples[-1]
    link.handle(raw(3, 300_000, **{field: bad}))
    s = link.samples[-1]
    assert s.rejected == channel and link.rejections[channel.name] == 1 and link.stats["values_rejected"] == 1
    assert getattr(s, FIELDS[channel]) == getattr(good, FIELDS[channel])
    assert all(math.isfinite(x) for x in s[2:17])
    assert not s.failed  # one frame is not a failure


def test_t_air_zero_kelvin_for_10_s_is_rejected_then_reported(link):
    fly(link, 10)
    fly(link, 100, t0_s=1.0, seq0=10, t_air_k=0.0)
    s = link.samples[-1]
    assert s.t_air_k == GOOD["t_air_k"] and link.rejections["T_AIR"] == 100
    assert s.failed == SensorChannel.T_AIR  # rejected longer than FS_SENS_REJ_S = 2 s
    fly(link, 1, t0_s=11.0, seq0=110)
    assert link.samples[-1].failed == 0 and link.samples[-1].rejected == 0


def test_time_600_s_behind_is_rejected_and_extrapolated_and_the_answer_keeps_the_plant_time(link):
    fly(link, 12000)  # 1200 s
    t_true = 1_200_000_000
    for k in range(50):
        link.handle(frame(12000 + k, t_true + k * 100_000 - 600_000_000))
    s = link.samples[-1]
    assert s.time_us == t_true + 49 * 100_000  # the firmware's clock kept going
    assert s.rejected == SensorChannel.TIME and s.failed == SensorChannel.TIME  # 5 s > FS_SENS_REJ_S
    assert link.stats["time_rejected"] == 50
    answers = [m for m in link.plant_end.recv() if m.get_type() == "HIL_ACTUATOR_CONTROLS"]
    assert answers[-1].time_usec == t_true + 49 * 100_000 - 600_000_000  # the plant matches its own time
    link.handle(frame(12050, t_true + 50 * 100_000))  # the plant's clock is right again
    assert link.samples[-1].rejected == 0 and link.samples[-1].time_us == t_true + 50 * 100_000


def test_time_jump_far_ahead_is_rejected(link):
    fly(link, 5)
    link.handle(frame(5, 400_000 + 3600 * 1_000_000))
    s = link.samples[-1]
    assert s.rejected == SensorChannel.TIME and s.time_us == 500_000 and not s.stale


def test_inline_range_checks_equal_the_documented_ranges(link):
    """The decoder's fast path spells the ranges out; each bound must agree with RANGES."""
    msg_field = {SensorChannel.DP: ("diff_pressure", 0.01), SensorChannel.P_ATM: ("abs_pressure", 0.01)}
    seq = 0
    fly(link, 1)
    for ch, (lo, hi) in RANGES.items():
        name = FIELDS[ch]
        for value, ok in ((lo, True), (hi, True), (lo - abs(lo) * 1e-3 - 1e-3, False), (hi + abs(hi) * 1e-3 + 1e-3, False)):
            seq += 1
            over = {name: value}
            if ch in (SensorChannel.ALTITUDE, SensorChannel.CLIMB, SensorChannel.LAT, SensorChannel.LON,
                      SensorChannel.ACCEL_UP) and not ok:
                msgs = frame(seq, seq * 100_000)  # integer GPS fields: set the decoded value's source directly
                hs, gps, env = msgs
                if ch == SensorChannel.ALTITUDE:
                    gps.alt = round(value * 1000)
                elif ch == SensorChannel.CLIMB:
                    gps.vd = round(-value * 100)
                elif ch == SensorChannel.LAT:
                    gps.lat = round(value * 1e7)
                elif ch == SensorChannel.LON:
                    gps.lon = round(value * 1e7)
                else:
                    hs.zacc = -(G0 + value)
                link.handle(msgs)
            elif ch in msg_field:
                msgs = frame(seq, seq * 100_000)
                setattr(msgs[0], msg_field[ch][0], value * msg_field[ch][1])
                link.handle(msgs)
            else:
                link.handle(frame(seq, seq * 100_000, **over))
            assert bool(link.samples[-1].rejected & ch) != ok, (ch, value)


def test_film_map_larger_than_the_message_is_ignored(link):
    fly(link, 1)
    link.handle([mavlink.MAVLink_film_temperature_map_message(time_boot_ms=0, temperature_ck=[29000] * 96, rows=10, cols=12)])
    assert link.film_map is None and link.stats["film_rejected"] == 1
    link.handle([mavlink.MAVLink_film_temperature_map_message(time_boot_ms=0, temperature_ck=[29000] * 96, rows=8, cols=12)])
    fly(link, 1, t0_s=0.1, seq0=1)
    assert link.samples[-1].film_map.rows == 8
