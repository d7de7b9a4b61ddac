"""The records at the firmware's boundaries: built fast (positionally) in the hot path, read by name.

The decoder and the vehicle build their records with tuple.__new__ for speed; these tests pin
each positional build to the record's named fields, so a field added or reordered cannot
silently shift the values.
"""

import math

from firmware_sim import phases
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.records import ActuatorCommand, SensorSample, VehicleStatus
from mavlink_dialect.contract import Alarm, Phase


def flown(sim_s=120.0):
    sitl = Sitl(SitlConfig(max_sim_s=sim_s, until_done=False))
    sitl.run()
    return sitl


def test_status_fields_are_what_their_names_say():
    sitl = flown()
    v = sitl.vehicle
    st = v.status
    assert isinstance(st, VehicleStatus) and st == VehicleStatus(**st._asdict())
    expected = dict(
        time_us=v.sample.time_us, phase=v.phase, armed=v.armed, alarms=v.alarms.flags, alarms_ever=v.alarms.ever,
        climb_ref_mps=v.r_v, climb_ref_rate_mps2=v.rdot_v, dp_ref_pa=v.r_dp, mass_kg=v.est.mass_kg,
        m_air_kg=v.est.m_air_kg, bd_n=v.est.bd_n, m_air_rate_kgps=v.ecs.mdot, valve_opening=v.valve_opening,
        valve_saturated=v.ecs.saturated, thrust_n=v.thrust_n, thrust_demand_n=v.fcs.demand_n,
        thrust_min_n=v.params.get("THR_MIN_N"), thrust_max_n=v.params.get("THR_MAX_N"),
        sensor_timeout=v.sensor_timeout, sensors_rejected=v.sample.rejected, sensors_failed=v.sample.failed,
        ballonet_empty=v.alarms.ballonet_empty, ballonet_empty_at_m=v.alarms.ballonet_empty_at_m,
        t_takeoff_s=v.t_takeoff_s, ceiling_reached_s=v.ceiling_reached_s, hold_alt_m=v.hold_alt_m,
        mission_done=v.mission_done, mission_seq_current=2 * v.climb.segment + 1,
        mission_seq_reached=v.seq_reached, loop_overruns=st.loop_overruns)
    assert set(expected) == set(VehicleStatus._fields)
    assert st._asdict() == expected
    assert st.phase == Phase.ASCENT and st.armed and st.t_takeoff_s == 0.0 and st.time_us == 120_000_000


def test_command_is_finite_in_range_and_armed_follows_arming():
    sitl = flown()
    v = sitl.vehicle
    cmd = v.command
    assert isinstance(cmd, ActuatorCommand) and cmd == ActuatorCommand(**cmd._asdict())
    assert cmd.valve_opening == v.valve_opening and cmd.thrust_n == v.thrust_n and cmd.armed
    assert cmd.thrust_fraction == v.thrust_n / v.params.get("THR_MAX_N")
    assert all(math.isfinite(x) for x in cmd[:3]) and 0 <= cmd.valve_opening <= 1 and 0 <= cmd.thrust_fraction <= 1


def test_armed_is_a_state_of_its_own():
    from test_vehicle import feed, tick

    from firmware_sim.vehicle import Vehicle

    v = Vehicle()
    feed(v, 0.0)
    assert not v.armed and not tick(v, 0)[0].armed
    v.arm()
    cmd, st = tick(v, 100_000)
    assert v.armed and cmd.armed and st.armed and st.phase == phases.ARMED
    v.disarm()
    cmd, st = tick(v, 200_000)
    assert not v.armed and not cmd.armed and not st.armed
    v.arm()
    v.takeoff()
    v.on_plant_reset()
    assert not v.armed and v.phase == phases.IDLE and not v.command.armed


def test_sample_flags_and_alarm_bits_are_the_dialects():
    s = SensorSample(**{f: 0 for f in SensorSample._fields})
    assert not s.ballonet_flagged_empty
    assert s._replace(flags=1).ballonet_flagged_empty
    from firmware_sim import alarms

    assert alarms.SENSOR_REJECTED == Alarm.SENSOR_REJECTED and alarms.BALLONET_EMPTY == Alarm.BALLONET_EMPTY
