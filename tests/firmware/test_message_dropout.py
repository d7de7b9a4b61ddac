"""A sensor whose channels all drop out makes the plant omit its HIL message: the firmware must judge the
missing message as it judges a channel reading NaN (rejected, then SENSOR_REJECTED and FS_SENS_ACTION),
not fly on the last values for as long as the message stays away."""

from dataclasses import replace

import pytest

from firmware_sim.alarms import SENSOR_REJECTED
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.phases import ABORT, ASCENT, NAMES
from plant import load_scenario
from plant.faults import parse_faults

AT_S = 100.0


def _fly(channels, sim_s=AT_S + 30.0, params=None):
    faults = [{"target": ch, "kind": "dropout", "at_s": AT_S, "duration_s": 60.0} for ch in channels]
    sc = replace(load_scenario(), faults=parse_faults(faults))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=sim_s, until_done=False, param_file=None,
                           param_overrides=params or {}))
    return sitl, sitl.run()


@pytest.mark.parametrize("channels, named", [
    (["gps_altitude_m", "gps_climb_mps"], ("ALTITUDE", "CLIMB")),  # HIL_GPS omitted
    (["p_atm_pa", "dp_pa", "accel_up_mps2"], ("P_ATM", "DP", "ACCEL_UP")),  # HIL_SENSOR omitted
])
def test_a_missing_hil_message_is_a_rejected_sensor_and_the_failsafe_acts(channels, named):
    sitl, r = _fly(channels)
    assert sitl.hil.stats["partial"] > 0  # the message really was missing
    assert r.alarms_ever & SENSOR_REJECTED
    texts = [text for _, _, text in r.events]
    alarm = next(t for t in texts if "ALARM" in t and "sensor rejected" in t)
    assert all(name in alarm for name in named), alarm
    when = next(t for t, _, text in r.events if "ALARM" in text and "sensor rejected" in text)
    assert AT_S < when <= AT_S + 2.0 + 0.5  # after FS_SENS_REJ_S (2 s)
    assert NAMES[r.phase] == NAMES[ABORT]  # FS_SENS_ACTION's default


def test_with_the_failsafe_off_it_is_reported_and_the_flight_goes_on():
    sitl, r = _fly(["gps_altitude_m", "gps_climb_mps"], params={"FS_SENS_ACTION": 0})
    assert r.alarms_ever & SENSOR_REJECTED and NAMES[r.phase] == NAMES[ASCENT]
