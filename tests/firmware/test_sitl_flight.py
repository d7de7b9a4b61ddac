"""Issue #3 sections 4-6: the SITL run — full default ascent in lockstep, determinism, CLI, paper.toml.

The default scenario must be feasible: 20 km within 8 h; ΔP in 340-420 Pa after
the first 10 min and in 300-600 Pa before; |v - r_v| <= 0.1 m/s after 10 min; no alarm.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim.app import SitlConfig, run_sitl
from firmware_sim.phases import ABORT, HOLD
from firmware_sim.summary import FIELDS

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "plant" / "scenarios" / "paper.toml"


@pytest.fixture(scope="module")
def default_flight():
    return run_sitl(SitlConfig(until_done=True, max_sim_s=10 * 3600.0))


def test_default_scenario_full_ascent_is_feasible(default_flight):
    r = default_flight
    s = r.summary
    assert list(s) == list(FIELDS)
    assert r.mission_done and r.phase == HOLD
    assert s["time_to_ceiling_s"] is not None and s["time_to_ceiling_s"] < 8 * 3600
    assert 340.0 <= s["dp_min_pa"] and s["dp_max_pa"] <= 420.0
    assert s["dp_out_of_band_s"] == 0.0
    assert s["v_error_max_mps"] <= 0.1 and s["v_error_rms_mps"] <= s["v_error_max_mps"]
    assert r.alarms_ever == 0 and r.alarms == 0
    assert s["ballonet_empty_at_m"] is None and s["loop_overruns"] == 0
    assert 0 < s["thrust_max_n"] <= 1000.0 and s["air_exhausted_kg"] > 0
    for key in ("t_air_k", "t_he_k", "t_atm_k"):
        assert set(s[key]) == {"1km", "7km", "11km", "19km"} and all(150 < v < 350 for v in s[key].values())
    assert r.hil_stats["lost"] == r.hil_stats["duplicates"] == r.hil_stats["resets"] == 0


def test_default_scenario_first_ten_minutes_within_safe_band(default_flight):
    """ΔP within 300-600 Pa from takeoff (the summary's out-of-band time counts the whole flight)."""
    assert default_flight.summary["dp_out_of_band_s"] == 0.0
    texts = [t for _, _, t in default_flight.events]
    assert texts[:2] == ["phase IDLE -> ARMED: armed", "phase ARMED -> ASCENT: ceiling 20000 m"]
    assert any("DECELERATION" in t for t in texts) and any("mission done" in t for t in texts)


def test_lockstep_is_deterministic():
    a = run_sitl(SitlConfig(until_done=False, max_sim_s=300.0, record_hz=2.0, seed=3))
    b = run_sitl(SitlConfig(until_done=False, max_sim_s=300.0, record_hz=2.0, seed=3))
    assert len(a.records) == 601
    assert a.records == b.records  # bit-identical telemetry (float equality, field by field)
    assert a.summary["dp_max_pa"] == b.summary["dp_max_pa"]


def _cli(tmp_path, *args, timeout=300):
    cmd = [sys.executable, "-m", "firmware_sim", "--gcs", "none", "--param-file", "none", "--auto", *args]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    import os

    env = {**os.environ, **env}
    return subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=timeout)


def test_cli_summary_and_human_report(tmp_path):
    out = tmp_path / "s.json"
    r = _cli(tmp_path, "--lockstep", "--max-sim-s", "60", "--summary", str(out), "--control-rate-hz", "5")
    assert r.returncode == 0, r.stderr
    s = json.loads(out.read_text())
    assert list(s) == list(FIELDS) and s["real_time_factor"] > 0 and s["wall_s"] > 0
    assert "airship-sitl: 60 s simulated" in r.stderr and "HIL frames" in r.stderr


def test_cli_bad_input_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[site]\nlatitude_deg = 500.0\n")
    for args in (["--scenario", str(bad)], ["--scenario", str(tmp_path / "missing.toml")],
                 ["--hil", "bogus:1"], ["--set", "ECS_N=99"], ["--speedup", "0"]):
        r = _cli(tmp_path, "--lockstep", "--max-sim-s", "1", *args)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.startswith("airship-sitl: ") and r.stderr.strip().count("\n") == 0, r.stderr


def test_gcs_none_imports_no_services(tmp_path):
    code = ("import sys; from firmware_sim.cli import main; rc = main(['--gcs', 'none', '--auto', '--lockstep', "
            "'--max-sim-s', '2', '--param-file', 'none']); print(rc, 'firmware_sim.services' in sys.modules)")
    import os

    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.stdout.split() == ["0", "False"], r.stderr


def test_real_time_mode_runs_paced(tmp_path):
    r = run_sitl(SitlConfig(lockstep=False, speedup=200.0, until_done=False, max_sim_s=20.0))
    assert r.sim_s == pytest.approx(20.0) and r.wall_s >= 20.0 / 200.0 * 0.9
    assert isinstance(r.summary["loop_overruns"], int)


def test_paper_scenario_runs_briefly():
    r = run_sitl(SitlConfig(scenario=PAPER, until_done=True, max_sim_s=120.0))
    assert r.sim_s == pytest.approx(120.0) and r.hil_stats["frames"] == 1201


@pytest.mark.slow
def test_paper_scenario_full_flight_reports_its_outcome():
    r = run_sitl(SitlConfig(scenario=PAPER, until_done=True, max_sim_s=10 * 3600.0))
    # Corrected physics (docs/model.md): either the mission completes, or alarms say why not.
    assert r.mission_done or r.alarms_ever
    if r.phase == ABORT:
        assert r.alarms_ever
