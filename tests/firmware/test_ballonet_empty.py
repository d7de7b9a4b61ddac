"""BALLONET_EMPTY latches (the ballonet cannot refill) and aborts the ascent, so one glitched fill reading
must not raise it: a volume that falls to empty faster than the valve can drain it is believed only once
it has read empty for ALM_DELAY_S. A volume that gets there at a possible rate latches at once."""

from dataclasses import replace

from firmware_sim.alarms import BALLONET_EMPTY
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.phases import ABORT, ASCENT, NAMES
from plant import load_scenario
from plant.faults import parse_faults

AT_S = 60.0


def _fly(fault, sim_s=AT_S + 30.0):
    sc = replace(load_scenario(), faults=parse_faults([{"target": "ballonet_volume_m3", "at_s": AT_S, **fault}]))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=sim_s, until_done=False, param_file=None))
    r = sitl.run()
    return r, [(t, text) for t, _, text in r.events]


def _volume_at_onset_m3() -> float:
    sitl = Sitl(SitlConfig(max_sim_s=AT_S, until_done=False, param_file=None))
    sitl.run()
    return sitl.vehicle.sample.ballonet_volume_m3


def test_one_frame_of_an_empty_reading_is_a_glitch_and_the_ascent_goes_on():
    r, events = _fly({"kind": "spike", "magnitude": 0.1 - _volume_at_onset_m3()})  # one frame at 0.1 m3
    assert NAMES[r.phase] == NAMES[ASCENT] and not r.alarms_ever & BALLONET_EMPTY, events[-4:]
    assert any("too sudden" in text for _, text in events)


def test_an_empty_reading_that_lasts_is_believed_after_the_alarm_delay():
    v0 = _volume_at_onset_m3()
    r, events = _fly({"kind": "bias", "magnitude": 0.1 - v0})  # reads about 0.1 m3 from AT_S on
    assert r.alarms_ever & BALLONET_EMPTY and NAMES[r.phase] == NAMES[ABORT]
    abort_t = next(t for t, text in events if "ABORT: ballonet empty" in text)
    assert AT_S + 10.0 - 0.2 <= abort_t <= AT_S + 10.0 + 0.3  # ALM_DELAY_S (10 s) after the first empty reading


def test_a_volume_that_drains_at_a_possible_rate_latches_at_once():
    from firmware_sim.alarms import AlarmMonitor

    events = []
    mon = AlarmMonitor(lambda sev, text: events.append(text))

    class S:  # the sample fields the ballonet test reads
        flags = rejected = failed = 0
        time_us, altitude_m, dp_pa, climb_mps = 0, 100.0, 350.0, 0.0

    class St:
        phase, valve_saturated = 0, False

    for k, vol in enumerate((3.0, 2.0, 1.0, 0.4)):  # 10 m3/s: a fast but possible drain
        S.ballonet_volume_m3, S.time_us = vol, k * 100_000
        mon.update(k * 0.1, S, St)
    assert mon.ballonet_empty and not any("too sudden" in e for e in events)


def test_a_fault_on_the_volume_reading_leaves_the_fill_switch_alone():
    """The plant's fill switch (ENVELOPE_SENSORS flag) senses the ballonet itself, not the faulty reading:
    a reading spiked below zero is rejected as out of range, and nothing reads empty."""
    r, events = _fly({"kind": "spike", "magnitude": -1e4})
    assert NAMES[r.phase] == NAMES[ASCENT] and not r.alarms_ever & BALLONET_EMPTY, events[-4:]
