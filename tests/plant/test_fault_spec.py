"""A fault entry (scenario [[faults]] table, campaign fault entry, program mapping): every field's type is
checked, so a wrong one is a one-line FaultError / ScenarioError, never a TypeError from a lookup."""

import pytest

from plant import DEFAULT_SCENARIO_PATH, ScenarioError, load_scenario
from plant.faults import FaultError, check_fault
from plant.overrides import check_key, with_overrides

GOOD = {"target": "dp_pa", "kind": "bias", "magnitude": 5.0, "at_s": 10.0, "duration_s": 20.0}
WRONG = [["dp_pa"], {"a": 1}, {}, (1, 2), b"dp_pa", "text", True, float("nan"), float("inf"), 1 + 2j]


@pytest.mark.parametrize("key", ["target", "kind", "at_s", "at_altitude_m", "duration_s", "magnitude"])
@pytest.mark.parametrize("value", WRONG, ids=repr)
def test_every_field_of_a_wrong_type_is_one_line(key, value):
    raw = dict(GOOD)
    if key == "at_altitude_m":
        raw.pop("at_s")
    raw[key] = value
    with pytest.raises(FaultError) as e:
        check_fault(raw, "faults[0]")
    msg = str(e.value)
    assert f"faults[0].{key} = " in msg and "\n" not in msg


@pytest.mark.parametrize("target", [["dp_pa"], {"dp_pa": 1}, ["valve"]])
def test_a_target_given_as_a_list_or_table_names_the_targets(target):
    with pytest.raises(FaultError, match=r"faults\.target = .* is not valid; allowed one of .*dp_pa"):
        check_fault({"target": target, "kind": "bias"})


def test_a_scenario_file_with_a_list_target_is_one_line(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(DEFAULT_SCENARIO_PATH.read_text() + '\n[[faults]]\ntarget = ["dp_pa"]\nkind = "bias"\n'
                 "magnitude = 1.0\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert "faults[0].target = ['dp_pa'] is not valid" in msg and "\n" not in msg


def test_the_good_entry_still_loads():
    spec = check_fault(GOOD)
    assert (spec.target, spec.kind, spec.magnitude, spec.at_s, spec.duration_s) == ("dp_pa", "bias", 5.0, 10.0, 20.0)


@pytest.mark.parametrize("key", [1, None, ("film", "solar_absorptivity"), 2.5])
def test_an_override_key_that_is_not_a_string_is_one_line(key):
    with pytest.raises(ScenarioError) as e:
        check_key(key)
    assert f"scenario key {key!r} is not valid" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(ScenarioError):
        with_overrides(load_scenario(), {key: 2})
