"""Vehicle.telemetry() is the status record now plus the latest sample, field by field; sensors_healthy
answers as its check table says, NaN and the bounds included."""

import dataclasses
import math
import pickle

import pytest

from firmware_sim.records import FilmMap, SensorSample
from firmware_sim.vehicle import PREARM_CHECKS, Vehicle, VehicleTelemetry


def _sample(t_s, alt=0.0, climb=0.0, dp=500.0, film_map=None, **kw):
    values = dict(time_us=int(t_s * 1e6), frame_seq=int(t_s * 10), p_atm_pa=101325.0, dp_pa=dp,
                  p_in_pa=101325.0 + dp, t_air_k=288.0, t_he_k=288.5, t_atm_k=288.15, altitude_m=alt,
                  climb_mps=climb, accel_up_mps2=0.01, lat_deg=39.9, lon_deg=116.4, ballonet_volume_m3=600.0,
                  film_t_min_k=280.0, film_t_mean_k=285.0, film_t_max_k=300.0, flags=0, film_map=film_map)
    values.update(kw)
    return SensorSample(**values)


def _expected(v: Vehicle) -> VehicleTelemetry:
    st, smp = v._status(), v.sample
    fm = smp.film_map
    return VehicleTelemetry(
        time_us=max(st.time_us, 0), phase=st.phase, armed=st.armed, alarms=st.alarms, altitude_m=smp.altitude_m,
        climb_mps=smp.climb_mps, climb_ref_mps=st.climb_ref_mps, dp_pa=smp.dp_pa, dp_ref_pa=st.dp_ref_pa,
        p_in_pa=smp.p_in_pa, p_atm_pa=smp.p_atm_pa, t_air_k=smp.t_air_k, t_he_k=smp.t_he_k, t_atm_k=smp.t_atm_k,
        film_t_min_k=smp.film_t_min_k, film_t_mean_k=smp.film_t_mean_k, film_t_max_k=smp.film_t_max_k,
        m_air_kg=st.m_air_kg, m_air_rate_kgps=st.m_air_rate_kgps, valve_opening=st.valve_opening,
        thrust_n=st.thrust_n, thrust_max_n=st.thrust_max_n, lat_deg=smp.lat_deg, lon_deg=smp.lon_deg,
        accel_up_mps2=smp.accel_up_mps2, sensors_healthy=v.sensors_healthy()[0],
        mission_seq_current=st.mission_seq_current, mission_seq_reached=st.mission_seq_reached,
        film_map_rows=fm.rows if fm else 0, film_map_cols=fm.cols if fm else 0,
        film_map_ck=fm.temperature_ck if fm else None, loop_overruns=st.loop_overruns,
        sensors_rejected=smp.rejected)


def _same(a: VehicleTelemetry, b: VehicleTelemetry) -> None:
    for f in dataclasses.fields(VehicleTelemetry):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y)), f.name
        assert type(x) is type(y), f.name


def test_telemetry_is_the_status_and_the_sample_through_a_flight():
    v = Vehicle()
    _same(v.telemetry(), _expected(v))  # before any frame
    v.observe(_sample(0.0))
    v.loop_overruns = 3
    assert v.arm()[0] and v.takeoff(2000.0)[0]
    h, t = 0.0, 0.0
    fm = FilmMap(8, 12, tuple(range(28000, 28096)))
    for k in range(3000):
        v.observe(_sample(t, alt=h, climb=v.r_v, dp=360.0, film_map=fm if k > 5 else None))
        v.step(v.sample, int(round(t * 1e6)))
        if k % 97 == 0:
            tel = v.telemetry()
            assert type(tel) is VehicleTelemetry
            _same(tel, _expected(v))
            assert tel == _expected(v) and hash(tel) == hash(_expected(v))
            assert list(vars(tel)) == [f.name for f in dataclasses.fields(VehicleTelemetry)]
            assert pickle.loads(pickle.dumps(tel)) == tel and dataclasses.replace(tel, phase=4).phase == 4
            with pytest.raises(dataclasses.FrozenInstanceError):
                tel.phase = 0
        h += v.r_v * 0.1
        t += 0.1
    v.observe(_sample(t, alt=h, dp=float("nan")))
    _same(v.telemetry(), _expected(v))
    assert v.telemetry().sensors_healthy is False


def _loop_verdict(smp) -> bool:
    return all(lo <= getattr(smp, field) <= hi for _, field, lo, hi in PREARM_CHECKS)


@pytest.mark.parametrize("field", [f for _, f, _, _ in PREARM_CHECKS])
def test_sensors_healthy_checks_every_bound(field):
    v = Vehicle()
    lo, hi = next((lo, hi) for _, f, lo, hi in PREARM_CHECKS if f == field)
    for value in (lo, hi, (lo + hi) / 2, lo - 1e-9 * max(1.0, abs(lo)) - 1e-12, hi * (1 + 1e-12) + 1e-12,
                  math.nan, math.inf, -math.inf):
        v.observe(_sample(1.0, **{field: value}))
        ok, why = v.sensors_healthy()
        assert ok == _loop_verdict(v.sample), (field, value)
        assert (why == "") == ok and (ok or "implausible" in why)
