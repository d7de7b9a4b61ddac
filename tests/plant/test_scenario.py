"""Scenario loading, validation and derived quantities."""
import re

import pytest

from plant import DEFAULT_SCENARIO_PATH, PAPER_SCENARIO_PATH, ScenarioError, load_scenario


def test_paper_scenario_derived_values():
    """V from eq 2, m_He from eq 9 (~9 kg), m_air(0) from eq 10 (~840.9 kg at dP0 = 500 Pa)."""
    sc = load_scenario(PAPER_SCENARIO_PATH)
    assert sc.volume_m3 == pytest.approx(736.0, abs=0.05)
    assert not sc.helium_given
    assert sc.helium_kg == pytest.approx(9.0, abs=0.01)
    assert sc.air_initial_kg == pytest.approx(840.9, abs=0.1)
    assert sc.total_initial_kg == pytest.approx(sc.air_initial_kg + sc.helium_kg + 52.0)
    assert sc.film.areal_density_kgm2 == 0.1 and sc.film_mass_kg < sc.masses.structure_kg
    assert sc.atmosphere.model == "paper"


def test_default_scenario_contract_fields():
    """The fields the firmware copies into its parameters exist."""
    sc = load_scenario()
    assert sc.name == "default" and load_scenario(None) == load_scenario(DEFAULT_SCENARIO_PATH)
    assert (sc.thrust.min_n, sc.thrust.max_n) == (0.0, 1000.0)
    assert sc.valve.diameter_m > 0 and 0 < sc.valve.flow_coefficient <= 1
    assert sc.masses.structure_kg == 52.0 and sc.masses.helium_kg == sc.helium_kg == 4.4
    assert sc.initial.dp_pa == 500.0 and sc.volume_m3 == sc.hull.volume_m3
    assert sc.site.latitude_deg == pytest.approx(24 + 26 / 60 + 46 / 3600, abs=1e-5)
    assert sc.site.longitude_deg == pytest.approx(118 + 4 / 60 + 4 / 3600, abs=1e-5)
    assert sc.site.launch_time.isoformat() == "2026-09-23T08:00:00+08:00"
    assert sc.site.launch_time_utc.hour == 0
    assert sc.atmosphere.model == "isa1976"


def _write(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def _mutate(old, new):
    return DEFAULT_SCENARIO_PATH.read_text().replace(old, new, 1)


@pytest.mark.parametrize("old,new,key", [
    ("b_m = 3.75", "b_m = -3.75", "hull.b_m"),
    ("b_m = 3.75", "b_m = \"big\"", "hull.b_m"),
    ("b_m = 3.75", "b_m = 3.75\nwidth_m = 2.0", "hull.width_m"),
    ("diameter_m = 0.16", "", "valve.diameter_m"),
    ('model = "isa1976"', 'model = "mars"', "atmosphere.model"),
    ("rows = 24", "rows = 2.5", "membrane.rows"),
    ("launch_time = 2026-09-23T08:00:00+08:00", 'launch_time = "2026-09-23T08:00:00"', "site.launch_time"),
    ("dp_pa = 500.0", "dp_pa = 1e9", "initial.dp_pa"),
])
def test_validation_errors_are_one_line_and_named(tmp_path, old, new, key):
    """Unknown/missing/wrong-type/out-of-range -> one line naming file, key, value, range."""
    p = _write(tmp_path, _mutate(old, new))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(p) in msg and key in msg and "allowed" in msg


def test_sensor_table_and_unknown_sensor(tmp_path):
    """[sensors.<name>] sets noise/bias/quantum; unknown sensor names are rejected."""
    p = _write(tmp_path, DEFAULT_SCENARIO_PATH.read_text() + "\n[sensors.dp_pa]\nnoise_std = 2.0\nquantum = 0.5\n")
    sc = load_scenario(p)
    assert sc.sensors["dp_pa"].noise_std == 2.0 and sc.sensors["dp_pa"].quantum == 0.5
    p2 = _write(tmp_path, DEFAULT_SCENARIO_PATH.read_text() + "\n[sensors.magic_pa]\nbias = 1.0\n")
    with pytest.raises(ScenarioError, match=re.escape("sensors.magic_pa")):
        load_scenario(p2)


def test_missing_file_and_bad_toml(tmp_path):
    """Unreadable files fail with one ScenarioError line too."""
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="TOML"):
        load_scenario(_write(tmp_path, "name = [unclosed"))


def test_helium_override_and_eq9(tmp_path):
    """m_He comes from eq 9 unless given; the eq 9 value is kept for reference."""
    sc = load_scenario()
    assert sc.helium_given and sc.helium_kg == 4.4
    assert sc.helium_eq9_kg == pytest.approx(9.0, abs=0.01)
    text = _mutate("helium_kg = 4.4", "")
    sc2 = load_scenario(_write(tmp_path, text))
    assert sc2.helium_kg == pytest.approx(sc.helium_eq9_kg)
