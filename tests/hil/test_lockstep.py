"""PX4-style lockstep over the HIL boundary.

A scripted plant on the far end of an inproc link sends frames with chosen
frame_seq values; the firmware's HilLink must answer each new frame once, count
lost frames, answer duplicates again without re-running control, drop stale
frames and detect a plant reset (by its flag only). Also: the plant bridge steps
only on the actuator message of its current frame, and the mapping documented in
firmware_sim/hil_link.py holds.
"""

import math

import numpy as np
import pytest

from firmware_sim.hil_link import HilLink
from firmware_sim.records import ActuatorCommand, SensorChannel
from mavlink_dialect import mavlink
from mavlink_dialect.transport import InprocHub, open_link
from plant.hil import HilBridge
from plant.state import SensorFrame

G0 = 9.80665


class FakePlant:
    """Records the actuators it was stepped with; sensors follow a simple known law."""

    def __init__(self):
        self.t = 0.0
        self.inputs = []

    def step(self, dt, act):
        self.t += dt
        self.inputs.append((act.valve_opening, act.thrust_n))

    def sensors(self):
        return SensorFrame(self.t, 100_000.0 - self.t, 420.0, 287.0, 289.0, 288.0, 12.345 + self.t, 0.25, 0.125,
                           321.5, 280.0, 290.0, 300.0)

    def film_temperature_map(self, rows=8, cols=12):
        return np.arange(rows * cols, dtype=float).reshape(rows, cols) + 250.0


def env(seq, t_us, flags=0):
    return mavlink.MAVLink_envelope_sensors_message(t_us, seq, 287.0, 289.0, 288.0, 100_420.0, 321.5, 280.0, 290.0,
                                                    300.0, flags)


@pytest.fixture
def pair():
    hub = InprocHub()
    fw_end = open_link("inproc:hil", hub=hub)
    plant_end = open_link("inproc:hil", hub=hub, source_component=200)
    ticks = []
    resets = []

    def on_frame(sample):
        ticks.append(sample.time_us)
        hil.send_actuators(ActuatorCommand(0.0, 0.0, 0.0, False))

    hil = HilLink(fw_end, on_frame, on_reset=lambda: resets.append(True))
    return hil, plant_end, ticks, resets


def answers(plant_end):
    return [m for m in plant_end.recv() if m.get_type() == "HIL_ACTUATOR_CONTROLS"]


def test_loss_duplicate_stale_reset_are_counted(pair, caplog):
    hil, plant_end, ticks, resets = pair
    hil.handle([env(0, 0), env(1, 100_000)])
    assert ticks == [0, 100_000] and [a.time_usec for a in answers(plant_end)] == [0, 100_000]
    hil.handle([env(4, 400_000)])  # frames 2 and 3 lost
    assert hil.stats["lost"] == 2 and ticks[-1] == 400_000
    answers(plant_end)
    hil.handle([env(4, 400_000)])  # duplicate: the same answer again, control not re-run
    assert hil.stats["duplicates"] == 1 and ticks[-1] == 400_000 and len(ticks) == 3
    again = answers(plant_end)
    assert len(again) == 1 and again[0].time_usec == 400_000
    hil.handle([env(3, 300_000)])  # late, reordered: dropped
    assert hil.stats["stale"] == 1 and len(ticks) == 3 and answers(plant_end) == []
    hil.handle([env(0, 0, flags=mavlink.ENVELOPE_SENSOR_FLAGS_RESET)])  # plant restarted (or a late copy)
    safe = answers(plant_end)  # answered safe, the flight not yet restarted: the next frame decides
    assert [(a.time_usec, a.controls[0], a.controls[1], a.mode) for a in safe] == [(0, 0.0, 0.0, 0)]
    assert hil.stats["resets"] == 0 and resets == [] and len(ticks) == 3
    hil.handle([env(1, 100_000)])  # frame 1 follows: a restarted plant, a new flight
    assert hil.stats["resets"] == 1 and resets == [True] and ticks[-1] == 100_000
    assert hil.stats["lost"] == 2 and hil.stats["frames"] == 4
    assert "lost 2 plant frame" in caplog.text and "plant reset" in caplog.text


def test_seq_back_to_zero_without_the_flag_is_not_a_reset(pair):
    hil, plant_end, ticks, resets = pair
    hil.handle([env(0, 0), env(1, 100_000), env(2, 200_000)])
    hil.handle([env(0, 0)])  # an old frame: stale, dropped
    assert hil.stats["resets"] == 0 and resets == [] and hil.stats["stale"] == 1 and len(ticks) == 3
    answers(plant_end)
    hil.handle([env(0, 300_000)])  # a later frame with a broken sequence number: used as frame 3
    assert hil.stats["resets"] == 0 and hil.stats["seq_errors"] == 1 and ticks[-1] == 300_000
    assert hil.sample.frame_seq == 3 and hil.sample.rejected & SensorChannel.FRAME_SEQ
    assert [a.time_usec for a in answers(plant_end)] == [300_000]
    hil.handle([env(4, 400_000)])
    assert hil.stats["lost"] == 0 and not hil.sample.rejected & SensorChannel.FRAME_SEQ


def _frames(hil, plant_end, seqs_and_times):
    for seq, t, *flags in seqs_and_times:
        hil.handle([env(seq, t, *flags)])
    return answers(plant_end)


def test_one_corrupt_frame_seq_costs_one_frame_and_duplicates_still_answer(pair):
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(5)])
    hil.handle([env(4 + 1000, 500_000)])  # one period later, numbered 1000 ahead: a corrupt number, not 999 lost
    assert hil.stats["seq_errors"] == 1 and hil.stats["lost"] == 0
    assert hil.sample.frame_seq == 5 and hil.sample.rejected & SensorChannel.FRAME_SEQ
    assert [a.time_usec for a in answers(plant_end)] == [500_000]
    for k in range(6, 9):  # the plant's numbering goes on as before
        hil.handle([env(k, k * 100_000)])
        assert not hil.sample.rejected & SensorChannel.FRAME_SEQ
    assert hil.stats["seq_errors"] == 1 and hil.stats["lost"] == 0 and hil.sample.frame_seq == 8
    answers(plant_end)
    hil.handle([env(8, 800_000)])  # the plant lost our answer and re-sent: answered again
    assert hil.stats["duplicates"] == 1 and [a.time_usec for a in answers(plant_end)] == [800_000]
    assert len(ticks) == 9


def test_a_renumbered_plant_is_followed_after_one_frame(pair):
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(3)])
    _frames(hil, plant_end, [(500 + k, k * 100_000) for k in range(3, 8)])  # an offset that stays
    assert hil.stats["seq_errors"] == 1 and hil.stats["lost"] == 0 and hil.stats["resets"] == 0
    assert hil.sample.frame_seq == 7 and not hil.sample.rejected & SensorChannel.FRAME_SEQ
    hil.handle([env(507, 700_000)])
    assert hil.stats["duplicates"] == 1


def test_frame_seq_wraps_at_2_to_the_32(pair):
    hil, plant_end, ticks, resets = pair
    top = 2**32 - 3
    _frames(hil, plant_end, [((top + k) & 0xFFFFFFFF, k * 100_000) for k in range(6)])
    assert len(ticks) == 6 and hil.stats["seq_errors"] == 0 and hil.stats["lost"] == 0
    assert hil.stats["stale"] == 0 and hil.sample.frame_seq == top + 5
    hil.handle([env(5, 800_000)])  # 2 frames lost across the wrap (seq 3 and 4)
    assert hil.stats["lost"] == 2 and not hil.sample.rejected & SensorChannel.FRAME_SEQ


def test_a_reset_frame_sent_again_is_a_duplicate_not_a_second_reset(pair):
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(3)])
    reset = env(0, 0, flags=mavlink.ENVELOPE_SENSOR_FLAGS_RESET)
    hil.handle([reset])
    hil.handle([reset])
    assert len(answers(plant_end)) == 2  # the safe answer again
    hil.handle([env(1, 100_000)])
    assert hil.stats["resets"] == 1 and hil.stats["duplicates"] == 1 and resets == [True]


def test_a_late_copy_of_frame_0_amid_the_flight_is_dropped_not_a_restart(pair):
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000, mavlink.ENVELOPE_SENSOR_FLAGS_RESET if k == 0 else 0)
                             for k in range(100)])
    hil.handle([env(0, 0, flags=mavlink.ENVELOPE_SENSOR_FLAGS_RESET)])  # replayed frame 0
    hil.handle([env(100, 10_000_000)])  # the flight goes on
    assert hil.stats["resets"] == 0 and resets == [] and hil.stats["stale"] == 1 and hil.stats["lost"] == 0
    assert hil.sample.frame_seq == 100 and ticks[-1] == 10_000_000 and len(ticks) == 101


def test_a_reset_flag_on_a_frame_other_than_0_is_not_a_restart(pair):
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000, mavlink.ENVELOPE_SENSOR_FLAGS_RESET) for k in range(50)])
    assert hil.stats["resets"] == 0 and resets == [] and len(ticks) == 50 and hil.sample.frame_seq == 49


def test_one_forward_time_glitch_costs_one_frame_not_the_clock(pair):
    hil, plant_end, ticks, resets = pair
    times = [k * 100_000 for k in range(200)]
    times[100] += 250_000  # frame 100 stamped 0.25 s late
    _frames(hil, plant_end, list(enumerate(times)))
    assert ticks[99] == 9_900_000 and ticks[100] == 10_250_000  # taken as it came ...
    assert ticks[101:] == times[101:]  # ... and the next frame shows it was the outlier: the plant's clock again
    assert hil.period_us == 100_000 and hil.stats["time_rejected"] == 1


def test_one_frame_whose_number_and_time_jump_together_costs_one_frame(pair):
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(100)])
    hil.handle([env(200, 20_000_000)])  # counted as 100 lost frames, for now
    assert hil.stats["lost"] == 100
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(100, 150)])  # the plant's own numbering goes on
    assert hil.stats["lost"] == 0 and hil.stats["seq_errors"] == 1 and hil.stats["stale"] == 0
    assert ticks[-50:] == [k * 100_000 for k in range(100, 150)] and hil.sample.frame_seq == 149


def test_a_corrupt_copy_of_a_frame_whose_number_and_time_jump_costs_that_frame(pair):
    """Frame 100 arrives with its number and time both 100 frames on (the answer to it was taken); frame
    101 follows: frame 100 itself is what the jump replaced, and nothing else is lost."""
    hil, plant_end, ticks, resets = pair
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(100)])
    hil.handle([env(200, 20_000_000)])
    _frames(hil, plant_end, [(k, k * 100_000) for k in range(101, 150)])
    assert hil.stats["lost"] == 1 and hil.stats["seq_errors"] == 1 and hil.stats["stale"] == 0
    assert ticks[-49:] == [k * 100_000 for k in range(101, 150)] and hil.sample.frame_seq == 149


def test_time_gap_marks_the_sample_stale(pair):
    hil, plant_end, ticks, resets = pair
    hil.handle([env(0, 0), env(1, 5_000_000)])  # not yet believed: the next frame decides
    assert not hil.sample.stale and hil.stats["gaps"] == 0
    hil.handle([env(2, 5_100_000)])  # continues it: the gap was real
    assert hil.sample.stale and hil.stats["gaps"] == 1
    hil.handle([env(3, 5_200_000)])
    assert not hil.sample.stale


def test_bridge_steps_only_on_the_answer_for_its_frame_and_maps_fields():
    hub = InprocHub()
    fw_end = open_link("inproc:hil", hub=hub)
    plant_end = open_link("inproc:hil", hub=hub, source_component=200)
    plant = FakePlant()
    bridge = HilBridge(plant, plant_end, dt_s=0.1, film_every=10, lat_deg=24.446111, lon_deg=118.067778,
                       thrust_max_n=1000.0)
    act = mavlink.MAVLink_hil_actuator_controls_message
    bridge.handle([act(0, [0.5, 0.5] + [0.0] * 14, 0, 1)])
    assert plant.inputs == []  # not started: the firmware has not spoken
    bridge.handle([mavlink.MAVLink_heartbeat_message(7, 0, 0, 0, 3, 3)])
    frame = fw_end.recv()
    assert [m.get_type() for m in frame] == ["HIL_SENSOR", "HIL_GPS", "FILM_TEMPERATURE_MAP", "ENVELOPE_SENSORS"]
    hs, gps, film, es = frame
    assert hs.abs_pressure == pytest.approx(1000.0) and hs.diff_pressure == pytest.approx(4.2)
    assert hs.temperature == pytest.approx(288.0 - 273.15) and hs.zacc == pytest.approx(-(G0 + 0.125))
    assert gps.alt == 12345 and gps.vd == -25 and gps.fix_type == 3 and gps.lat == 244461110
    assert es.frame_seq == 0 and es.p_in_pa == pytest.approx(100_420.0) and es.ballonet_volume_m3 == 321.5
    assert film.rows == 8 and film.cols == 12 and film.temperature_ck[0] == 25000 and film.temperature_ck[95] == 34500
    bridge.handle([act(100_000, [0.5, 0.5] + [0.0] * 14, 0, 1)])  # wrong frame time: ignored
    assert plant.inputs == []
    bridge.handle([act(0, [0.25, 0.3] + [0.0] * 14, 128, 1)])
    assert plant.inputs == [(0.25, pytest.approx(300.0))]
    nxt = fw_end.recv()
    assert [m.get_type() for m in nxt] == ["HIL_SENSOR", "HIL_GPS", "ENVELOPE_SENSORS"]
    assert nxt[-1].frame_seq == 1 and nxt[-1].time_usec == 100_000
    bridge.handle([act(100_000, [math.nan, 7.0] + [0.0] * 14, 128, 1)])  # NaN valve -> closed; thrust clipped
    assert plant.inputs[-1] == (0.0, 1000.0)
    bridge.resend()
    assert fw_end.recv()[-1].frame_seq == 2 and bridge.resends == 1


def test_firmware_answer_follows_the_mapping(pair):
    hil, plant_end, ticks, resets = pair
    hil.handle([env(0, 1_234_000)])
    answers(plant_end)
    hil.send_actuators(ActuatorCommand(valve_opening=0.3, thrust_n=250.0, thrust_fraction=0.25, armed=False))
    (a,) = answers(plant_end)
    assert a.time_usec == 1_234_000 and a.controls[0] == 0.3 and a.controls[1] == pytest.approx(0.25)
    assert a.flags == mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP and a.mode == 0
    assert len(a.controls) == 16
    hil.send_actuators(ActuatorCommand(0.0, 0.0, 0.0, armed=True))
    assert answers(plant_end)[0].mode == mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def test_one_frame_stamped_beyond_the_sensor_timeout_is_no_gap(pair):
    """A single corrupt stamp 3 s late (SENS_TIMEOUT_S 2 s) is not believed until the next frame continues
    it; the next frame continues the frame before, so no sample is stale and the firmware's clock never jumps."""
    hil, plant_end, ticks, resets = pair
    times = [k * 100_000 for k in range(200)]
    times[100] += 3_000_000
    _frames(hil, plant_end, list(enumerate(times)))
    assert hil.stats["gaps"] == 0 and hil.stats["time_rejected"] == 1
    assert ticks == [k * 100_000 for k in range(200)]  # frame 100 at one period after frame 99: its true time
    assert hil.period_us == 100_000 and not hil.sample.stale


def test_a_time_gap_is_believed_when_the_next_frame_continues_it(pair):
    """The plant's time really moved 3 s in one frame: the frame after the jump confirms it, and that frame
    is stale (SENSOR_TIMEOUT), one frame later than the jump."""
    hil, plant_end, ticks, resets = pair
    stale = []
    on_frame = hil.on_frame
    hil.on_frame = lambda sample: (stale.append(sample.stale), on_frame(sample))
    times = [k * 100_000 + (3_000_000 if k >= 100 else 0) for k in range(200)]
    _frames(hil, plant_end, list(enumerate(times)))
    assert hil.stats["gaps"] == 1 and hil.stats["time_rejected"] == 1
    assert [k for k, s in enumerate(stale) if s] == [101]
    assert ticks[100] == 10_000_000 and ticks[101:] == times[101:]
