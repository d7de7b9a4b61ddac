"""SYS_STATUS health condemns the sensor whose channels are rejected, not every sensor: an accelerometer
failure must leave the GPS healthy (GPS_RAW_INT keeps its fix) and the pressures too."""

import types
from dataclasses import replace

import pytest

from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.records import SensorChannel as C
from firmware_sim.services.vehicle_state import SYS_PRESENT, sensor_health
from mavlink_dialect import mavlink as M
from plant import load_scenario
from plant.faults import parse_faults

ACCEL, GPS = M.MAV_SYS_STATUS_SENSOR_3D_ACCEL, M.MAV_SYS_STATUS_SENSOR_GPS
ABS, DIFF, PREARM = (M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE, M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE,
                     M.MAV_SYS_STATUS_PREARM_CHECK)


def _tel(healthy=True, rejected=0, alarms=0):
    return types.SimpleNamespace(sensors_healthy=healthy, sensors_rejected=rejected, alarms=alarms)


@pytest.mark.parametrize("rejected, condemned", [
    (C.ACCEL_UP, ACCEL), (C.ALTITUDE, GPS), (C.CLIMB | C.LON, GPS), (C.DP, DIFF), (C.P_ATM, ABS),
    (C.P_IN, ABS | DIFF), (C.T_AIR, 0), (C.BALLONET_VOLUME | C.FILM_MEAN, 0), (C.ACCEL_UP | C.ALTITUDE, ACCEL | GPS),
])
def test_a_rejected_channel_condemns_its_own_sensor_and_the_prearm_check(rejected, condemned):
    assert sensor_health(_tel(False, rejected.value)) == SYS_PRESENT & ~(condemned | PREARM)


def test_no_channel_to_blame_condemns_every_sensor_and_a_healthy_sample_none():
    assert sensor_health(_tel(False, 0)) == 0  # no frame yet, stale frames
    assert sensor_health(_tel(False, C.TIME.value)) == 0  # a time fault: every channel's timing is in doubt
    assert sensor_health(_tel(True, 0)) == SYS_PRESENT


def test_an_accelerometer_failure_in_flight_leaves_the_gps_and_the_pressures_healthy():
    sc = replace(load_scenario(), faults=parse_faults([{"target": "accel_up_mps2", "kind": "nan", "at_s": 30.0}]))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=31.0, until_done=False, param_file=None, record_hz=10.0))
    sitl.run()
    health = sensor_health(sitl.records[-1])
    assert not health & ACCEL and not health & PREARM
    assert health & GPS and health & ABS and health & DIFF
