"""Plant API, invariants and sealed-envelope energy balance."""
import dataclasses
import logging
import math

import numpy as np
import pytest

from plant_helpers import coarse, default_coarse
from plant import ActuatorInput, DEFAULT_SCENARIO_PATH, Plant, SensorFrame, TrueState, load_scenario


@pytest.fixture(scope="module")
def plant_after_10min():
    p = Plant(default_coarse(), seed=3)
    for _ in range(6000):
        p.step(0.1, ActuatorInput(0.3, 300.0))
    return p


def test_contract_fields(plant_after_10min):
    """TrueState / SensorFrame / Plant expose the contract names."""
    p = plant_after_10min
    s = p.state
    assert isinstance(s, TrueState) and isinstance(p.sensors(), SensorFrame)
    assert p.time_s == pytest.approx(600.0) and s.time_s == pytest.approx(600.0)
    assert s.utc.isoformat().startswith("2026-09-23T00:10:00")
    assert s.mass_kg == pytest.approx(s.m_air_kg + s.m_he_kg + 52.0)
    assert s.dp_pa == pytest.approx(s.p_in_pa - s.p_atm_pa)
    assert s.v_air_m3 + s.v_he_m3 == pytest.approx(736.016, abs=1e-3)
    assert s.film_t_min_k <= s.film_t_mean_k <= s.film_t_max_k
    assert s.m_air_rate_kgps <= 0.0 and not s.ballonet_empty
    assert s.accel_mps2 == pytest.approx((s.buoyancy_n - s.drag_n + s.thrust_n) / s.mass_kg)


def test_ideal_gas_consistency(plant_after_10min):
    """P_in V = m_air R_air T_air + m_He R_He T_He; each gas fills its own volume."""
    s = plant_after_10min.state
    v = 736.0162538738336
    assert s.p_in_pa * v == pytest.approx(s.m_air_kg * 287.0 * s.t_air_k + s.m_he_kg * 2078.0 * s.t_he_k, rel=1e-12)
    assert s.p_in_pa * s.v_he_m3 == pytest.approx(s.m_he_kg * 2078.0 * s.t_he_k, rel=1e-9)


def test_ideal_sensors_equal_truth(plant_after_10min):
    """Sensors are ideal by default: every channel by name (Plant.sensors builds the frame positionally)."""
    p = plant_after_10min
    s, m = p.state, p.sensors()
    truth = dict(p_atm_pa=s.p_atm_pa, dp_pa=s.dp_pa, t_air_k=s.t_air_k, t_he_k=s.t_he_k, t_atm_k=s.t_atm_k,
                 gps_altitude_m=s.altitude_m, gps_climb_mps=s.climb_mps, accel_up_mps2=s.accel_mps2,
                 ballonet_volume_m3=s.v_air_m3, film_t_min_k=s.film_t_min_k, film_t_mean_k=s.film_t_mean_k,
                 film_t_max_k=s.film_t_max_k)
    assert set(truth) == {f.name for f in dataclasses.fields(m)} - {"time_s"}
    assert {k: getattr(m, k) for k in truth} == truth
    assert s.film_t_min_k < s.film_t_mean_k < s.film_t_max_k  # the check tells the film channels apart


def test_actuators_are_clipped():
    """Valve clipped to [0, 1], thrust to the scenario range."""
    p = Plant(default_coarse())
    p.step(0.1, ActuatorInput(1.7, 5000.0))
    assert (p.state.valve_opening, p.state.thrust_n) == (1.0, 1000.0)
    p.step(0.1, ActuatorInput(-0.3, -20.0))
    assert (p.state.valve_opening, p.state.thrust_n) == (0.0, 0.0)


def test_film_temperature_map(plant_after_10min):
    """Coarse area-weighted map; a 1x1 map is the area-weighted mean."""
    p = plant_after_10min
    m = p.film_temperature_map()
    assert m.shape == (8, 12)
    assert p.film_temperature_map(1, 1)[0, 0] == pytest.approx(p.state.film_t_mean_k)
    assert p.film_temperature_map(3, 5).shape == (3, 5)
    assert p.film_temperature_map(20, 30).shape == (20, 30)
    # Sun in the east in the morning: the sunlit side is warmer than the other.
    assert m.max() - m.min() > 1.0


def test_sun_heats_the_film_in_daytime(plant_after_10min):
    """Corrected eq 24 lets daytime sun warm the film above the atmosphere (docs/model.md#eq-24)."""
    s = plant_after_10min.state
    assert s.sun_elevation_deg > 20.0
    assert s.film_t_mean_k > s.t_atm_k


def test_seeded_noise_is_reproducible(tmp_path):
    """Sensor noise/bias/quantisation from a generator seeded per run."""
    text = DEFAULT_SCENARIO_PATH.read_text() + (
        "\n[sensors.dp_pa]\nnoise_std = 3.0\nbias = 10.0\nquantum = 0.5\n[sensors.gps_altitude_m]\nnoise_std = 2.0\n")
    path = tmp_path / "noisy.toml"
    path.write_text(text)
    sc = coarse(load_scenario(path))
    a, b, c = Plant(sc, seed=7), Plant(sc, seed=7), Plant(sc, seed=8)
    fa = [a.sensors() for _ in range(50)]
    fb = [b.sensors() for _ in range(50)]
    fc = [c.sensors() for _ in range(50)]
    assert fa == fb and fa != fc
    dps = np.array([f.dp_pa for f in fa])
    assert np.allclose(dps / 0.5, np.round(dps / 0.5))
    assert abs(dps.mean() - (a.state.dp_pa + 10.0)) < 3.0
    assert fa[0].t_air_k == a.state.t_air_k  # channels without a spec stay ideal


def _sealed_scenario(tmp_path):
    text = DEFAULT_SCENARIO_PATH.read_text()
    for old, new in [('outer_forced = "whitaker"', 'outer_forced = "adiabatic"'),
                     ('outer_natural = "farley2005"', 'outer_natural = "adiabatic"'),
                     ("emissivity_outer = 0.43", "emissivity_outer = 0.0"),
                     ("2026-09-23T08:00:00+08:00", "2026-09-23T00:30:00+08:00"),
                     ("film_superheat_k = 0.0", "film_superheat_k = 20.0")]:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "sealed.toml"
    path.write_text(text)
    return coarse(load_scenario(path))


def test_sealed_envelope_energy_is_conserved(tmp_path):
    """Sealed (valve shut), insulated, unlit envelope: film + gas internal energy is constant."""
    sc = _sealed_scenario(tmp_path)
    p = Plant(sc)
    g = sc.gas
    c_film = sc.film.areal_density_kgm2 * sc.film.specific_heat_jkgk * p.membrane.mesh.area_m2

    def energy():
        s = p.state
        film = p.film_temperatures_k().reshape(-1)
        return (s.m_air_kg * (g.cp_air_jkgk - g.r_air_jkgk) * s.t_air_k
                + s.m_he_kg * (g.cp_he_jkgk - g.r_he_jkgk) * s.t_he_k + float(c_film @ film))

    e0 = energy()
    film0 = float(c_film @ p.film_temperatures_k().reshape(-1))
    for _ in range(18_000):
        p.step(0.1, ActuatorInput(0.0, 286.0))
    assert p.state.sun_elevation_deg < 0
    transferred = film0 - float(c_film @ p.film_temperatures_k().reshape(-1))
    assert transferred > 1e5  # the warm film really heated the gas
    assert abs(energy() - e0) < 2e-3 * transferred


def test_empty_ballonet_detected_and_never_negative(caplog):
    """Climbing with the valve open empties the ballonet: reported once, V_air stays >= 0."""
    sc = coarse(load_scenario(), 6, 8, thermal_step_s=10.0)
    p = Plant(sc)
    with caplog.at_level(logging.WARNING, logger="plant.plant"):
        for _ in range(int(3 * 3600 / 0.5)):
            p.step(0.5, ActuatorInput(0.6, 330.0))
    s = p.state
    assert s.ballonet_empty and s.v_air_m3 >= 0.0 and s.m_air_kg >= 0.0
    assert math.isfinite(s.t_air_k) and math.isfinite(s.dp_pa)
    assert sum("ballonet empty" in r.getMessage() for r in caplog.records) == 1
    assert s.dp_pa > 0.0


def test_step_rejects_bad_dt():
    """dt must be positive."""
    with pytest.raises(ValueError):
        Plant(default_coarse()).step(0.0, ActuatorInput())


def test_large_steps_are_split():
    """A 1 s request equals ten 0.1 s steps closely (internal sub-stepping)."""
    a, b = Plant(default_coarse()), Plant(default_coarse())
    for _ in range(60):
        a.step(1.0, ActuatorInput(0.2, 300.0))
    for _ in range(600):
        b.step(0.1, ActuatorInput(0.2, 300.0))
    assert a.state.altitude_m == pytest.approx(b.state.altitude_m, abs=0.01)


def test_paper_scenario_runs_with_paper_atmosphere():
    """paper.toml (eq 11-15 atmosphere, eq 9 helium) runs and climbs with thrust."""
    from plant import PAPER_SCENARIO_PATH
    p = Plant(coarse(load_scenario(PAPER_SCENARIO_PATH)))
    for _ in range(1200):
        p.step(0.1, ActuatorInput(0.3, 50.0))
    s = p.state
    assert s.altitude_m > 10.0 and s.dp_pa > 0.0
    assert s.t_atm_k == pytest.approx(288.15 - 0.0065 * s.altitude_m)


def test_ground_carries_a_heavy_airship_until_thrust_lifts_it():
    """Before takeoff the hull rests on the field, it does not sink."""
    from plant import ActuatorInput, Plant, load_scenario

    p = Plant(load_scenario())
    for _ in range(300):
        p.step(0.1, ActuatorInput(valve_opening=0.0, thrust_n=0.0))
    s = p.state
    assert s.buoyancy_n < 0.0  # heavier than air: only the ground holds it
    assert s.altitude_m == p.scenario.site.altitude_m and s.climb_mps == 0.0
    for _ in range(300):
        p.step(0.1, ActuatorInput(valve_opening=0.0, thrust_n=1000.0))
    assert p.state.altitude_m > 10.0 and p.state.climb_mps > 0.0
