"""The "as printed" model variant, the Environment the plant asks, and configuration that tells the truth."""
import dataclasses
import math

import numpy as np
import pytest

from plant import (DEFAULT_SCENARIO_PATH, PAPER_SCENARIO_PATH, ActuatorInput, Plant, ScenarioError, gas, load_scenario,
                   membrane as mem)
from plant.environment import CALM, Environment, Wind, environment_for_scenario
from plant.scenario import SCENARIO_DIR, ModelConfig
from plant_helpers import default_coarse


def _moored(variant: str, seconds: float = 1800.0, **env) -> Plant:
    """On the field in the morning sun, valve closed: only the thermal model acts."""
    sc = dataclasses.replace(default_coarse(), model=ModelConfig(variant))
    p = Plant(sc, environment=environment_for_scenario(sc, **env) if env else None)
    for _ in range(int(seconds)):
        p.step(1.0, ActuatorInput(0.0, 0.0))
    return p


def test_corrected_is_the_default_variant():
    for sc in (load_scenario(), load_scenario(PAPER_SCENARIO_PATH)):
        assert sc.model.variant == "corrected"
    assert Plant(default_coarse())._p.as_printed is False


def test_as_printed_supercools_the_gas():
    """Printed eq 24 emits the outer surface twice: film and gases end below the atmosphere
    (the paper's "supercool" result); the corrected balance lets the sun warm them above it."""
    good, printed = _moored("corrected").state, _moored("as_printed").state
    assert good.t_he_k > good.t_atm_k and good.t_air_k > good.t_atm_k
    assert printed.t_he_k < printed.t_atm_k - 5.0 and printed.t_air_k < printed.t_atm_k - 5.0
    assert printed.film_t_mean_k < good.film_t_mean_k - 10.0 and printed.dp_pa < good.dp_pa


def test_as_printed_film_balance_is_eq_24_as_printed():
    sc = default_coarse()
    p = Plant(sc)
    m = p.membrane
    printed = dataclasses.replace(m, emission_as_printed=True)
    film = np.linspace(250.0, 320.0, m.mesh.count)
    q = np.full(m.mesh.count, 20.0)
    args = (film, p._coupling, 280.0, 281.0, 260.0, 60_000.0, 2.0, q)
    _, out_c, lam_c = mem.film_rates(m, *args)
    _, out_p, lam_p = mem.film_rates(printed, *args)
    eb = 5.670374419e-8 * film ** 4
    assert np.allclose(out_c - out_p, m.emissivity_outer * eb, rtol=1e-9)
    assert np.all(lam_p > lam_c)


def test_as_printed_gas_rates_are_the_printed_eq_32():
    qa, qh, mdot_air, ta, ma, mh, va, vh, v = 500.0, -300.0, -0.05, 280.0, 600.0, 4.4, 450.0, 286.0, 736.0
    ra, rh, ca, ch = 287.0, 2078.0, 1011.0, 5225.0
    md = -mdot_air  # the printed equations' mdot: the outflow, as printed eq 33 gives it
    d = ch * ra * va + ca * rh * vh - ch * ca * v
    ta_dot = (qa * rh * vh - qh * rh * va - ch * qa * v + ch * ra * ta * va * md - ca * rh * ta * vh * md
              + ch * ca * ta * v * md) / (ma * d)
    th_dot = (qh * ra * va - qa * ra * vh - ca * qh * v + 2 * ca * ra * ta * vh * md) / (mh * d)
    p_dot = -(ch * qa * ra + ca * qh * rh - 2 * ch * ca * ra * ta * md) / d
    got = gas.gas_rates_as_printed(qa, qh, mdot_air, ta, ma, mh, va, vh, v, ra, rh, ca, ch)
    assert got == pytest.approx((ta_dot, th_dot, p_dot), rel=1e-12)
    corrected = gas.gas_rates(qa, qh, mdot_air, ta, ma, mh, va, vh, v, ra, rh, ca, ch)
    assert got[0] < corrected[0] and got[2] < corrected[2]  # exhausting cools the air and lowers P_in more
    assert gas.gas_rates(qa, qh, 0.0, ta, ma, mh, va, vh, v, ra, rh, ca, ch) == pytest.approx(
        gas.gas_rates_as_printed(qa, qh, 0.0, ta, ma, mh, va, vh, v, ra, rh, ca, ch), rel=1e-15)


def test_environment_answers_air_sun_and_wind():
    sc = load_scenario()
    env = environment_for_scenario(sc)
    assert env.air(1000.0) == sc.atmosphere.function(1000.0)
    assert env.wind(5000.0, 100.0) == CALM == Wind(0.0, 0.0, 0.0)
    noon = env.sun_position(4 * 3600.0)  # 12:00 local at Xiamen on the equinox
    assert noon.elevation_deg > 60.0 and env.solar_fluxes(noon.elevation_deg, 101_325.0).direct_wm2 > 800.0
    assert env.solar_fluxes(-5.0, 101_325.0).total_wm2 == 0.0
    assert isinstance(Plant(default_coarse()).environment, Environment)


def test_a_horizontal_wind_profile_plugs_in():
    """Wind over the hull cools the sun-warmed film through the outer forced convection."""
    def sea_breeze(altitude_m, time_s):
        return Wind(east_mps=3.0, north_mps=4.0)

    assert sea_breeze(0.0, 0.0).horizontal_mps == 5.0
    calm, windy = _moored("corrected", 600.0).state, _moored("corrected", 600.0, wind_profile=sea_breeze).state
    assert windy.film_t_mean_k < calm.film_t_mean_k and windy.altitude_m == calm.altitude_m == 0.0


def test_derived_values_follow_replace():
    sc = load_scenario()
    lighter = dataclasses.replace(sc, masses=dataclasses.replace(sc.masses, helium_kg=3.0))
    assert lighter.helium_kg == 3.0 and lighter.air_initial_kg > sc.air_initial_kg
    assert lighter.total_initial_kg == pytest.approx(lighter.air_initial_kg + 3.0 + sc.masses.structure_kg)
    eq9 = dataclasses.replace(sc, masses=dataclasses.replace(sc.masses, helium_kg=None))
    assert eq9.helium_kg == eq9.helium_eq9_kg == pytest.approx(9.0, abs=0.01) and not eq9.helium_given
    bigger = dataclasses.replace(sc, hull=dataclasses.replace(sc.hull, b_m=4.0))
    assert bigger.volume_m3 > sc.volume_m3 and bigger.air_initial_kg > sc.air_initial_kg
    assert bigger.hull.area_m2 > sc.hull.area_m2 and bigger.film_mass_kg > sc.film_mass_kg
    wider = dataclasses.replace(sc, valve=dataclasses.replace(sc.valve, diameter_m=0.32))
    assert wider.valve.area_m2 == pytest.approx(4.0 * sc.valve.area_m2)
    warm = dataclasses.replace(sc, initial=dataclasses.replace(sc.initial, gas_superheat_k=10.0))
    assert warm.air_initial_kg < sc.air_initial_kg


def test_outer_convection_reads_the_outside_air_keys(tmp_path):
    """heat_transfer.outer_air_cp_jkgk / outer_air_r_jkgk reach the outer correlation (1005 / 287 by default)."""
    sc = load_scenario()
    assert (sc.heat_transfer.outer_air_cp_jkgk, sc.heat_transfer.outer_air_r_jkgk) == (1005.0, 287.0)
    m = Plant(default_coarse()).membrane
    assert (m.outer_air_cp_jkgk, m.outer_air_r_jkgk, m.inner_natural) == (1005.0, 287.0, "carlson_horn")
    text = DEFAULT_SCENARIO_PATH.read_text()
    text = text.replace("wind_speed_mps = 0.0", "wind_speed_mps = 0.0\nouter_air_cp_jkgk = 1500.0")
    path = tmp_path / "cp.toml"
    path.write_text(text)
    other = load_scenario(path)
    assert Plant(dataclasses.replace(other, membrane=default_coarse().membrane)).membrane.outer_air_cp_jkgk == 1500.0


@pytest.mark.parametrize("line, key", [("[model]\nvariant = 'printed'", "model.variant"),
                                       ("[model]\nversion = 1", "model.version")])
def test_model_section_is_checked(tmp_path, line, key):
    path = tmp_path / "bad.toml"
    path.write_text(DEFAULT_SCENARIO_PATH.read_text() + "\n" + line + "\n")
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")) as exc:
        load_scenario(path)
    assert "\n" not in str(exc.value)


def test_as_printed_is_selectable_in_the_file(tmp_path):
    path = tmp_path / "printed.toml"
    path.write_text(DEFAULT_SCENARIO_PATH.read_text()
                    + '\n[model]\nvariant = "as_printed"\n')
    sc = load_scenario(path)
    assert sc.model.variant == "as_printed" and math.isfinite(sc.air_initial_kg)


def test_the_as_printed_scenario_is_the_paper_scenario_with_the_printed_equations():
    printed = load_scenario(SCENARIO_DIR / "paper_as_printed.toml")
    assert printed.model.variant == "as_printed"
    paper = load_scenario(PAPER_SCENARIO_PATH)
    assert dataclasses.replace(printed, name=paper.name, description=paper.description, path=paper.path,
                               model=ModelConfig()) == paper
