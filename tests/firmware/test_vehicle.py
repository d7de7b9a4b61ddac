"""Mission phases as an explicit state machine, and the Vehicle API the ground services use."""

import math

import pytest

from firmware_sim import alarms, phases
from firmware_sim.mission import AscentProfile, AscentSegment
from firmware_sim.phases import ABORT, ARMED, ASCENT, DECELERATION, HOLD, IDLE, PhaseMachine
from firmware_sim.records import ActuatorCommand, SensorSample, VehicleStatus
from firmware_sim.vehicle import Vehicle


def sample(t_s, alt=0.0, climb=0.0, dp=500.0, v_bal=600.0, accel=0.0, flags=0):
    return SensorSample(time_us=int(t_s * 1e6), frame_seq=int(t_s * 10), p_atm_pa=101325.0, dp_pa=dp,
                        p_in_pa=101325.0 + dp, t_air_k=288.0, t_he_k=288.0, t_atm_k=288.0, altitude_m=alt,
                        climb_mps=climb, accel_up_mps2=accel, lat_deg=0.0, lon_deg=0.0, ballonet_volume_m3=v_bal,
                        film_t_min_k=280.0, film_t_mean_k=285.0, film_t_max_k=300.0, flags=flags)


def feed(v, t_s, **kw):
    v.observe(sample(t_s, **kw))


def tick(v, now_us):
    return v.step(v.sample, now_us)


def test_transition_table_is_explicit():
    m = PhaseMachine()
    assert not m.go(ASCENT)[0] and m.phase == IDLE
    assert m.go(ARMED)[0] and m.go(ASCENT)[0] and m.go(DECELERATION)[0]
    assert not m.go(ARMED)[0] and not m.go(IDLE)[0]
    assert m.go(HOLD)[0] and m.go(ABORT)[0]
    assert not m.go(ASCENT)[0]
    assert m.go(IDLE)[0]
    for src, dsts in phases.TRANSITIONS.items():
        assert src not in dsts


def test_arm_needs_healthy_sensors():
    v = Vehicle()
    ok, why = v.arm()
    assert not ok and "sensor" in why
    feed(v, 0.0, dp=float("nan"))
    assert not v.arm()[0]
    feed(v, 0.0)
    assert v.arm() == (True, "") and v.phase == ARMED and v.armed


def test_arm_is_refused_on_a_stand_in_value_an_empty_ballonet_or_an_active_failsafe():
    from firmware_sim.records import SensorChannel

    v = Vehicle()
    v.observe(sample(0.0)._replace(rejected=int(SensorChannel.BALLONET_VOLUME)))  # a substituted value
    ok, why = v.arm()
    assert not ok and "BALLONET_VOLUME" in why
    v.observe(sample(0.1)._replace(rejected=int(SensorChannel.FRAME_SEQ)))  # no measured value in doubt
    assert v.arm()[0] and v.disarm()[0]
    feed(v, 0.2, v_bal=0.0)
    ok, why = v.arm()
    assert not ok and "ballonet empty" in why
    feed(v, 0.3)
    v.alarms.set_external(alarms.FAILSAFE, alarms.FAILSAFE, 0.0, 0.3)
    ok, why = v.arm()
    assert not ok and "failsafe active" in why
    v.alarms.set_external(alarms.FAILSAFE, 0, 0.0, 0.4)
    assert v.arm() == (True, "")


def test_a_stand_in_ballonet_volume_does_not_latch_ballonet_empty():
    """Frame 0 with its volume rejected is substituted by 0 m3 (no good value yet): that is no measurement."""
    from firmware_sim.records import SensorChannel

    v = Vehicle()
    v.observe(sample(0.0, v_bal=0.0)._replace(rejected=int(SensorChannel.BALLONET_VOLUME)))
    tick(v, 0)
    assert not v.alarms.ballonet_empty
    feed(v, 0.1, v_bal=0.0)  # measured empty
    tick(v, 100_000)
    assert v.alarms.ballonet_empty


def test_takeoff_hold_resume_abort_disarm():
    v = Vehicle()
    events = []
    v.add_event_listener(lambda sev, text: events.append(text))
    feed(v, 0.0)
    assert not v.takeoff()[0]  # needs ARMED
    v.arm()
    assert not v.takeoff(30000.0)[0]  # above ASC_CEIL_MAX_M
    assert v.takeoff(float("nan")) == (True, "")
    assert v.profile.ceiling_m == 20000.0 and v.phase == ASCENT
    assert not v.disarm()[0]
    tick(v, 0)
    feed(v, 100.0, alt=50.0, climb=0.2)
    tick(v, 100_000_000)
    assert v.r_v > 0
    assert v.hold() == (True, "") and v.phase == HOLD and v.hold_alt_m == 50.0
    assert v.takeoff(12000.0)[0] and v.phase == ASCENT and v.profile.ceiling_m == 12000.0
    assert v.profile.segments == (AscentSegment(7000.0, 0.5), AscentSegment(12000.0, 1.0))
    assert v.abort() == (True, "") and v.phase == ABORT
    assert not v.disarm()[0]  # in the air
    feed(v, 200.0, alt=0.5)
    assert v.disarm() == (True, "") and v.phase == IDLE
    assert any("ASCENT -> HOLD" in e for e in events) and any("ABORT" in e for e in events)


def test_commands_validate_their_arguments():
    v = Vehicle()
    feed(v, 0.0)
    assert not v.set_climb_speed(50.0)[0]
    assert v.set_climb_speed(0.7)[0] and all(s.climb_mps == 0.7 for s in v.profile.segments)
    assert not v.set_dp_target(900.0)[0] and not v.set_dp_target(400.0, -1)[0]
    assert v.set_dp_target(400.0, 30.0)[0] and v.set_dp_target(0.0)[0]
    assert not v.abort()[0]  # not armed
    bad = AscentProfile((AscentSegment(5000, 0.5), AscentSegment(4000, 0.5)))
    assert not v.set_profile(bad)[0]
    good = AscentProfile((AscentSegment(5000, 0.5), AscentSegment(9000, 0.8)))
    assert v.set_profile(good) == (True, "") and v.profile == good


def test_full_phase_sequence_on_a_synthetic_climb():
    """Kinematic stand-in: the vehicle follows r_v exactly; phases run to HOLD and the mission ends."""
    v = Vehicle()
    v.params.set("HOLD_SETTLE_S", 10)
    feed(v, 0.0)
    v.arm()
    v.takeoff(3000.0)
    assert v.profile.segments == (AscentSegment(3000.0, 0.5),)
    seen = [v.phase]
    h, t, dt = 0.0, 0.0, 0.1
    while not v.mission_done and t < 20000:
        feed(v, t, alt=h, climb=v.r_v, dp=360.0)
        tick(v, int(round(t * 1e6)))
        if v.phase != seen[-1]:
            seen.append(v.phase)
        h += v.r_v * dt
        t += dt
    assert seen == [ASCENT, DECELERATION, HOLD]
    assert v.mission_done and abs(h - 3000.0) < v.params.get("HOLD_TOL_M")
    tel = v.telemetry()
    assert tel.phase == HOLD and tel.mission_seq_reached == 1 and tel.alarms == 0


def test_empty_ballonet_alarm_aborts():
    v = Vehicle()
    feed(v, 0.0)
    v.arm()
    v.takeoff()
    feed(v, 1.0, alt=18000.0, v_bal=0.0, dp=360.0)
    tick(v, 1_000_000)
    assert v.alarms.flags & alarms.BALLONET_EMPTY and v.phase == ABORT and v.mission_done
    assert v.alarms.ballonet_empty_at_m == 18000.0


def test_dp_band_alarm_raises_and_clears():
    v = Vehicle()
    texts = []
    v.add_event_listener(lambda sev, text: texts.append((sev, text)))
    feed(v, 0.0, dp=650.0)
    tick(v, 0)
    assert v.alarms.flags == alarms.DP_OUT_OF_BAND and v.telemetry().alarms == alarms.DP_OUT_OF_BAND
    feed(v, 0.1, dp=450.0)
    tick(v, 100_000)
    assert v.alarms.flags == 0 and v.alarms.ever == alarms.DP_OUT_OF_BAND
    assert texts[0][0] == 4 and "dP out of band" in texts[0][1] and texts[1][0] == 6


def test_telemetry_fields_match_the_contract():
    fields = ("time_us phase armed alarms altitude_m climb_mps climb_ref_mps dp_pa dp_ref_pa p_in_pa p_atm_pa t_air_k "
              "t_he_k t_atm_k film_t_min_k film_t_mean_k film_t_max_k m_air_kg m_air_rate_kgps valve_opening thrust_n "
              "thrust_max_n lat_deg lon_deg accel_up_mps2 sensors_healthy mission_seq_current mission_seq_reached "
              "film_map_rows film_map_cols film_map_ck loop_overruns sensors_rejected").split()
    tel = Vehicle().telemetry()
    assert list(tel.__dataclass_fields__) == fields
    assert tel.sensors_healthy is False and tel.mission_seq_reached == -1 and math.isfinite(tel.thrust_max_n)


def test_persistent_alarms_debounce_both_ways():
    v = Vehicle()
    v.params.set("ALM_DELAY_S", 5)
    feed(v, 0.0, dp=360.0)
    v.arm()
    v.takeoff()
    t = 0.0
    raised_at = cleared_at = None
    while t < 40.0:
        # climbing 1 m/s above a near-zero reference with thrust pinned at 0 for 20 s, then on track
        over = t < 20.0
        feed(v, t, alt=10.0, climb=v.r_v + (1.0 if over else 0.0), dp=360.0, accel=0.5 if over else 0.0)
        tick(v, int(round(t * 1e6)))
        if v.alarms.flags & alarms.CLIMB_RUNAWAY and raised_at is None:
            raised_at = t
        if raised_at is not None and cleared_at is None and not v.alarms.flags & alarms.CLIMB_RUNAWAY:
            cleared_at = t
        t += 0.1
    assert raised_at == pytest.approx(5.0, abs=0.25)
    assert cleared_at == pytest.approx(25.0, abs=0.25)


def test_ecs_protects_the_envelope_while_disarmed():
    """The valve is a safety function; in IDLE on a sunny field ΔP must not climb past the band."""
    v = Vehicle()
    feed(v, 0.0, dp=580.0)  # gas warmed on the field, far above the 500 Pa start of eq 34
    tick(v, 0)
    feed(v, 0.1, dp=580.0)
    tick(v, 100_000)
    assert v.phase == IDLE and not v.armed
    assert v.valve_opening > 0.0  # exhausting although disarmed
    assert v.thrust_n == 0.0  # thrust stays off until armed and flying
    feed(v, 0.2, dp=450.0)
    tick(v, 200_000)
    assert v.valve_opening == 0.0  # below the reference: closed
