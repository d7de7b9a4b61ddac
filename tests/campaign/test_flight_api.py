"""run_flight(scenario, params, seed) -> Summary, and scenario overrides by dotted key."""

import ast
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim.app import SitlError
from firmware_sim.flight import Summary, run_flight
from firmware_sim.summary import FIELDS
from plant import DEFAULT_SCENARIO_PATH, PAPER_SCENARIO_PATH, ScenarioError, load_scenario
from plant.overrides import override_keys, scenario_to_dict, with_overrides
from plant.scenario import scenario_from_dict

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"ASC_CEIL_M": 300.0}  # a climb to 300 m and the hold settle: ~840 s of sim time
NONDETERMINISTIC = ("wall_s", "real_time_factor")


def _cli_auto_flag() -> list[str]:
    """The CLI flag that starts the mission at t = 0, when the CLI boots disarmed by default."""
    from firmware_sim.cli import build_parser

    opts = {o for a in build_parser()._actions for o in a.option_strings}
    return ["--auto"] if "--auto" in opts else []


def _strip(d: dict) -> dict:
    return {k: v for k, v in d.items() if k not in NONDETERMINISTIC}


def test_run_flight_equals_cli_summary(tmp_path):
    out = tmp_path / "summary.json"
    cmd = [sys.executable, "-m", "firmware_sim", "--lockstep", "--gcs", "none", "--param-file", "none",
           "--until-done", "--max-sim-s", "2000", "--scenario", str(DEFAULT_SCENARIO_PATH), "--set", "ASC_CEIL_M=300",
           "--summary", str(out), *_cli_auto_flag()]
    subprocess.run(cmd, check=True, cwd=tmp_path, capture_output=True, timeout=300)
    cli = json.loads(out.read_text())
    s = run_flight(Path(DEFAULT_SCENARIO_PATH), SHORT, 0, max_sim_s=2000)
    assert isinstance(s, Summary)
    assert s.time_to_ceiling_s is not None and s.mission_done and s.phase == "HOLD" and not s.aborted
    assert _strip(json.loads(json.dumps(s.summary_dict()))) == _strip(cli)
    assert set(FIELDS) <= {f for f in Summary.__dataclass_fields__}
    assert not list(tmp_path.glob("*.parm")), "run_flight and the CLI with --param-file none write no files"


def test_scenario_object_and_path_fly_identically():
    by_path = run_flight(DEFAULT_SCENARIO_PATH, SHORT, 3, max_sim_s=900, track_period_s=60.0)
    obj = load_scenario(DEFAULT_SCENARIO_PATH)
    rebuilt = scenario_from_dict(scenario_to_dict(obj), "rebuilt")
    by_obj = run_flight(rebuilt, SHORT, 3, max_sim_s=900, track_period_s=60.0)
    assert _strip(by_obj.summary_dict()) == _strip(by_path.summary_dict())
    assert by_obj.track == by_path.track and len(by_obj.track.time_s) == 16  # t = 0, 60, ..., 900 s
    assert by_obj.gas_superheat_max_k == max(h - a for h, a in zip(by_obj.track.t_he_k, by_obj.track.t_atm_k))


@pytest.mark.parametrize("path", [DEFAULT_SCENARIO_PATH, PAPER_SCENARIO_PATH])
def test_round_trip_is_exact(path):
    s = load_scenario(path)
    assert scenario_from_dict(scenario_to_dict(s), s.path) == s


def test_overrides_recompute_derived_values():
    s = load_scenario(None)
    t = with_overrides(s, {"masses.helium_kg": 4.0, "hull.b_m": 3.8, "sensors.dp_pa.noise_std": 0.5})
    assert t.masses.helium_kg == 4.0 and t.hull.b_m == 3.8 and t.sensors["dp_pa"].noise_std == 0.5
    assert t.hull.volume_m3 > s.hull.volume_m3 and t.air_initial_kg != s.air_initial_kg
    back = with_overrides(t, {"masses.helium_kg": 4.4, "hull.b_m": 3.75})
    assert dataclasses.replace(back, path=s.path, sensors=s.sensors) == s  # nothing stale left behind
    assert "film.solar_absorptivity" in override_keys() and "sensors.dp_pa.bias" in override_keys()


@pytest.mark.parametrize("overrides, words", [
    ({"film.nope": 0.1}, "unknown scenario key 'film.nope'"),
    ({"nope.x": 1}, "unknown scenario key 'nope.x'"),
    ({"masses.air_initial_kg": 3.0}, "unknown scenario key 'masses.air_initial_kg'"),
    ({"film.solar_absorptivity": 1.5}, "film.solar_absorptivity = 1.5 is out of range"),
    ({"membrane.rows": 4.5}, "membrane.rows = 4.5 has the wrong type"),
    ({"thrust.min_n": 2000.0}, "exceeds thrust.max_n"),
])
def test_bad_override_is_one_line(overrides, words):
    with pytest.raises(ScenarioError) as e:
        with_overrides(load_scenario(None), overrides)
    assert words in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(SitlError) as e2:  # and through run_flight, before anything flies
        run_flight(None, SHORT, 0, overrides=overrides)
    assert words in str(e2.value)


def test_bad_param_is_one_line():
    with pytest.raises(SitlError, match="unknown parameter NOPE"):
        run_flight(None, {"NOPE": 1.0}, 0, max_sim_s=10)
    with pytest.raises(SitlError, match="ECS_KP"):
        run_flight(None, {"ECS_KP": 5.0}, 0, max_sim_s=10)


@pytest.mark.parametrize("kwargs,words", [
    ({"params": [("ASC_VMAX_MPS", 1.0)]}, "params"), ({"overrides": 5}, "overrides"), ({"scenario": 123}, "scenario"),
    ({"seed": -1}, "seed -1"), ({"seed": 1.5}, "seed 1.5"), ({"max_sim_s": float("nan")}, "max_sim_s nan"),
    ({"plant_dt_s": 0.0}, "plant_dt_s"),
])
def test_bad_arguments_are_one_line_errors_before_anything_flies(kwargs, words):
    with pytest.raises(SitlError) as e:
        run_flight(**kwargs)
    assert str(e.value).startswith(words) and "\n" not in str(e.value)


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_campaign_package_import_direction():
    """firmware_sim reaches plant only through inproc_plant; nothing outside campaign/ imports campaign."""
    for py in (ROOT / "firmware_sim").rglob("*.py"):
        if py.name != "inproc_plant.py":
            assert "plant" not in _imports(py), py
    for pkg in ("plant", "firmware_sim", "gcs", "mavlink_dialect"):
        for py in (ROOT / pkg).rglob("*.py"):
            assert "campaign" not in _imports(py), py
