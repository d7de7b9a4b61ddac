"""`fly` fails (non-zero) when the SITL dies early or the flight misses its criteria;
the summary's checks (ceiling, dP bands after/before 10 min) on synthetic flights."""

from __future__ import annotations

import json

import numpy as np

from gcs.cli import main
from gcs.flightdata import FlightData
from gcs.report import summarize
from mavlink_dialect import mavlink


def test_fly_reports_sitl_death(tmp_path, capsys):
    # The SITL stops itself after 60 simulated seconds, long before the ceiling.
    rc = main(["fly", "--out", str(tmp_path), "--no-progress", "--rerun", "off", "--no-report",
               "--sitl-arg=--max-sim-s", "--sitl-arg=60", "--timeout", "120"])
    out = capsys.readouterr().out
    assert rc == 1, out
    s = json.loads((tmp_path / "fly.json").read_text())
    assert not s["ok"] and any("not reached" in f or "HOLD" in f for f in s["failures"])
    assert (tmp_path / "flight.tlog").stat().st_size > 0


def _flight(dp, alt, phase, dt=1.0):
    n = len(dp)
    es = {f: np.zeros(n) for f in mavlink.MAVLink_envelope_status_message.fieldnames}
    es.update(dp_pa=np.asarray(dp, float), dp_ref_pa=np.full(n, 350.0), altitude_m=np.asarray(alt, float),
              phase=np.asarray(phase, float), t_air_k=np.full(n, 280.0), t_he_k=np.full(n, 285.0),
              t_atm_k=np.full(n, 288.0), p_atm_pa=np.full(n, 1e5), m_air_kg=np.linspace(840, 10, n))
    es["time_boot_ms"] = np.arange(n) * dt * 1000
    es["t_s"] = es["time_boot_ms"] / 1000
    return FlightData(es)


def test_summary_checks():
    n = 2000
    alt = np.linspace(0, 20000, n)
    phase = np.full(n, mavlink.AIRSHIP_PHASE_ASCENT)
    phase[-10:] = mavlink.AIRSHIP_PHASE_HOLD
    good = summarize(_flight(np.full(n, 380.0), alt, phase), ceiling_m=20000)
    # Time to ceiling as the SITL counts it: to the first sample within HOLD_TOL_M (10 m), not to HOLD.
    assert good["ok"] and good["time_to_ceiling_s"] == 1999 and good["thermal_regime"] == "supercool"
    dp = np.full(n, 380.0)
    dp[1500] = 430  # after 10 min: outside 340-420
    bad = summarize(_flight(dp, alt, phase), ceiling_m=20000)
    assert not bad["ok"] and "340-420" in bad["failures"][0]
    dp = np.full(n, 380.0)
    dp[100] = 450  # first 10 min: inside 300-600, fine
    assert summarize(_flight(dp, alt, phase), ceiling_m=20000)["ok"]
    low = summarize(_flight(np.full(n, 380.0), alt * 0.5, np.full(n, mavlink.AIRSHIP_PHASE_ASCENT)), ceiling_m=20000)
    assert not low["ok"] and "not reached" in low["failures"][0]


def test_fly_bad_scenario_exits_2(tmp_path, capsys):
    assert main(["fly", "--out", str(tmp_path), "--no-progress", "--scenario", str(tmp_path / "none.toml")]) == 2
    assert "SITL exited with code 2" in capsys.readouterr().out
