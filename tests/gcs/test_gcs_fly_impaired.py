"""`airship-gcs fly --link-impair loss=0.3,latency_ms=200`: the flight still reaches HOLD with dP in band,
and the report counts the gaps. The default case flies a short profile; the full ascent is slow."""

from __future__ import annotations

import json

import pytest

from gcs.cli import main


def _fly(tmp_path, capsys, *extra):
    rc = main(["fly", "--out", str(tmp_path), "--no-progress", "--rerun", "off", "--no-report",
               "--link-impair", "loss=0.3,latency_ms=200,seed=2", "--timeout", "900", *extra])
    out = capsys.readouterr().out
    return rc, out, json.loads((tmp_path / "fly.json").read_text())


def _check(rc, out, s):
    assert rc == 0, out
    assert s["ok"], s.get("failures")
    imp = s["link_impairment"]
    assert imp["options"].startswith("loss=0.3") and imp["rx"]["dropped"] > 0 and imp["tx"]["packets"] > 0
    assert s["live_link"]["lost"] > 0 or s["live_link"]["envelope_missing"] > 0  # the gaps are counted
    assert "link impairment loss=0.3" in out and "lost" in out


def test_short_flight_under_30_percent_loss_and_200_ms_reaches_hold(tmp_path, capsys):
    profile = tmp_path / "short.toml"
    profile.write_text('name = "short"\n[[segment]]\ntop_altitude_m = 2000\nclimb_mps = 1.0\n')
    rc, out, s = _fly(tmp_path, capsys, "--profile", str(profile))
    _check(rc, out, s)


@pytest.mark.slow
def test_full_ascent_under_30_percent_loss_and_200_ms_reaches_hold_with_dp_in_band(tmp_path, capsys):
    rc, out, s = _fly(tmp_path, capsys)
    _check(rc, out, s)
    assert 340 <= s["dp_min_pa"] and s["dp_max_pa"] <= 420  # after the first 10 min (summarize checks the bands too)
