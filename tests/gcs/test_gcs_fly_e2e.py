"""`airship-gcs fly` flies the real SITL (child process, UDP lockstep) through a full
ascent; checked through the tlog, the .rrd (values + blueprint) and the report. Takes the SITL's
full-ascent wall time (~1-3 min on a shared 2-core machine)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from gcs.flightdata import load_flight
from mavlink_dialect import mavlink

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs", "fly", "--out", str(out), "--no-progress", "--timeout", "800"],
        cwd=out, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    try:
        text, _ = proc.communicate(timeout=900)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
            proc.wait()
    return out, proc.returncode, text


def test_fly_succeeds(flight):
    out, rc, text = flight
    assert rc == 0, text[-3000:]
    summary = json.loads((out / "fly.json").read_text())
    assert summary["ok"], summary["failures"]
    assert summary["sitl_exit_code"] == 0
    assert summary["time_to_ceiling_s"] < 8 * 3600
    assert summary["status"] == "OK" and summary["telemetry_gaps"] == []
    assert summary["system"] == 1  # the vehicle the station followed
    # take-off at a set simulated time, whatever the wall clock: the flight repeats
    assert summary["ascent_start_s"] == pytest.approx(10.0, abs=0.05)
    assert "flight OK" in text
    assert summary["live_link"]["lost"] == 0, "telemetry lost at full lockstep speed"
    assert summary["live_link"]["envelope_missing"] == 0


def test_tlog_has_the_whole_flight(flight):
    out, _, _ = flight
    fd = load_flight(out / "flight.tlog")
    es = fd.es
    assert fd.seq.lost == 0
    assert es["altitude_m"].max() >= 0.99 * 20000
    assert es["phase"][-1] == mavlink.AIRSHIP_PHASE_HOLD
    asc = es["phase"] >= mavlink.AIRSHIP_PHASE_ASCENT
    dt = np.diff(es["t_s"][asc])
    assert np.median(dt) == pytest.approx(0.1, abs=1e-3), "ENVELOPE_STATUS at 10 Hz sim time"
    t0 = es["t_s"][asc][0]
    late = asc & (es["t_s"] > t0 + 600)
    assert 340 <= es["dp_pa"][late].min() and es["dp_pa"][late].max() <= 420


def test_rrd_matches_tlog_and_has_blueprint(flight):
    out, _, _ = flight
    fd = load_flight(out / "flight.tlog")
    ts, vs, names = [], [], []
    r = RrdReader(str(out / "flight.rrd"))
    for c in r.stream():
        if c.entity_path == "/envelope/dp" and not c.is_static:
            d = c.to_record_batch().to_pydict()
            ts += [x.total_seconds() for x in d["sim_time"]]
            vs += [v[0] for v in d["Scalars:scalars"]]
    for store in r.blueprints():
        for c in r.stream(store=store):
            names += [x[0] for x in c.to_record_batch().to_pydict().get("ViewBlueprint:display_name", []) if x]
    o = np.argsort(ts, kind="stable")
    ts, vs = np.asarray(ts)[o], np.asarray(vs)[o]
    # Rerun holds ENVELOPE_STATUS at 1 Hz of sim time (the tlog every sample): each value is the tlog's
    assert len(fd) / 12 < len(vs) < len(fd) / 8
    i = np.searchsorted(fd.t_s, ts)
    assert np.allclose(fd.t_s[i], ts, atol=1e-6) and np.allclose(vs, fd.es["dp_pa"][i], atol=1e-3)
    assert ts[0] <= fd.t_s[0] + 1 and ts[-1] >= fd.t_s[-1] - 1
    assert all(any(n.startswith(f"Fig {k} ") for n in names) for k in range(6, 17))


def test_rrd_is_compact_and_complete(flight):
    """A full flight opens in a viewer: compacted at close, footer written, hull coloured over time."""
    from gcs import rrd_file

    out, _, _ = flight
    path = out / "flight.rrd"
    assert path.stat().st_size <= 40e6
    chunks = list(RrdReader(str(path)).stream())
    assert len(chunks) <= 400
    assert rrd_file.verify(path)[0]
    colours = [c for c in chunks if c.entity_path == "/hull/mesh" and not c.is_static]
    rows = sum(c.to_record_batch().num_rows for c in colours)
    assert rows > 27000 / 10 * 0.9  # every film map (one per 10 s of the 7.6 h flight)


def test_report_written(flight):
    out, _, _ = flight
    rep = out / "report"
    assert sorted(p.name for p in rep.glob("fig*.png")) == sorted([f"fig{n:02d}.png" for n in range(6, 20)] + ["fig09b.png"])
    s = json.loads((rep / "summary.json").read_text())
    assert s["ok"] and s["thermal_regime"] in ("supercool", "superheat", "mixed")
    assert s["link"]["envelope_missing"] == 0


def test_first_arm_is_accepted_and_no_command_is_denied(flight):
    """The SITL boots disarmed and waits; the GCS's first ARM (before or after its first heartbeat) is accepted."""
    from gcs.tlog import read_tlog

    out, _, _ = flight
    acks = [m for _, m in read_tlog(out / "flight.tlog") if m.get_type() == "COMMAND_ACK"]
    arm = [m.result for m in acks if m.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM]
    assert arm and arm[0] == mavlink.MAV_RESULT_ACCEPTED
    assert all(m.result == mavlink.MAV_RESULT_ACCEPTED for m in acks), [(m.command, m.result) for m in acks]


@pytest.mark.slow
def test_two_flights_are_identical(tmp_path):
    """Two `fly` runs to 300 m give the same ENVELOPE_STATUS rows, take-off included."""
    prof = tmp_path / "p.csv"
    prof.write_text("top_altitude_m,climb_mps\n300,1.0\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    rows = []
    for k in range(2):
        out = tmp_path / f"f{k}"
        r = subprocess.run([sys.executable, "-m", "gcs", "fly", "--out", str(out), "--no-progress", "--profile", str(prof),
                            "--rerun", "off", "--no-report"], env=env, capture_output=True, text=True, timeout=600)
        assert "phase==HOLD: phase = HOLD" in r.stdout + r.stderr, r.stdout[-2000:] + r.stderr[-2000:]  # reached HOLD
        es = load_flight(out / "flight.tlog").es
        asc = es["phase"] >= mavlink.AIRSHIP_PHASE_ASCENT
        rows.append(np.column_stack([es["t_s"][asc], es["altitude_m"][asc], es["thrust_n"][asc], es["dp_pa"][asc]]))
    n = min(len(rows[0]), len(rows[1]))
    assert n > 100 and np.array_equal(rows[0][:n], rows[1][:n])
