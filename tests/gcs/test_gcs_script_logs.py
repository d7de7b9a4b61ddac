"""issue #5 §2, §4, §5: scripts over the shared command table, tlogs, Rerun .rrd (values + blueprint), report."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pymavlink import mavutil
from rerun.chunk import RrdReader

from gcs.commands import execute, parse_condition
from gcs.flightdata import load_flight
from gcs.report import write_report
from gcs.rerun_log import TelemetryLogger, open_recording
from gcs.script import run_lines
from gcs.session import Session
from mavlink_dialect import mavlink


def read_scalars(path, entity):
    """(t, v) of one scalar entity from an .rrd, concatenated over chunks and sorted in time."""
    ts, vs = [], []
    for c in RrdReader(str(path)).stream():
        if c.entity_path != entity or c.is_static:
            continue
        d = c.to_record_batch().to_pydict()
        if "Scalars:scalars" not in d:
            continue
        ts += [x.total_seconds() if hasattr(x, "total_seconds") else x / 1e9 for x in d["sim_time"]]
        vs += [v[0] for v in d["Scalars:scalars"]]
    o = np.argsort(ts)
    return np.asarray(ts)[o], np.asarray(vs)[o]


def blueprint_names(path):
    r = RrdReader(str(path))
    names, contents = [], []
    for store in r.blueprints():
        for c in r.stream(store=store):
            d = c.to_record_batch().to_pydict()
            names += [x[0] for x in d.get("ViewBlueprint:display_name", []) if x]
            contents += [q for x in d.get("ViewContents:query", []) if x for q in x]
    return names, contents


@pytest.fixture
def session(client, tmp_path):
    s = Session(client, out=lambda text: None)
    s.start_tlog(tmp_path / "t.tlog")
    s.attach_rerun(TelemetryLogger(open_recording("save", str(tmp_path / "t.rrd")), envelope_rate_hz=0))  # every row
    yield s
    s.close()


def test_condition_parser():
    name, op, v = parse_condition("phase==HOLD")
    assert name == "phase" and v == mavlink.AIRSHIP_PHASE_HOLD and op(4, 4)
    name, op, v = parse_condition("altitude >= 20000")
    assert op(20000, v) and not op(19999, v)


def test_script_flight_logs_tlog_rrd_and_report(session, make_vehicle, tmp_path):
    make_vehicle(speedup=400, ceiling_m=1500)
    session.client.wait_heartbeat(5)
    prof = tmp_path / "p.csv"
    prof.write_text("top_altitude_m,climb_mps\n500,2.0\n1500,3.0\n")
    script = [
        "interval ENVELOPE_STATUS 10",
        f"mission upload {prof}",
        "param set DP_BAND_MIN 310",
        "arm", "ascend 1500",
        "wait altitude>=500 sim_timeout=1000 timeout=300",
        "wait phase==HOLD sim_timeout=1000 timeout=300",
        "status",
    ]
    assert run_lines(session, script) == 0
    assert execute(session, "wait altitude>=99999 sim_timeout=20 timeout=300").ok is False
    assert execute(session, "bogus").ok is False
    session.close()

    # tlog: readable by pymavlink's own reader, custom messages included, both directions.
    conn = mavutil.mavlink_connection(str(tmp_path / "t.tlog"), dialect="airship")
    types = set()
    while (m := conn.recv_match()) is not None:
        types.add(m.get_type())
    assert {"ENVELOPE_STATUS", "HEARTBEAT", "COMMAND_LONG", "COMMAND_ACK", "MISSION_ITEM_INT", "PARAM_SET"} <= types
    fd = load_flight(tmp_path / "t.tlog")
    assert fd.es["altitude_m"].max() == pytest.approx(1500)
    assert fd.seq.lost == 0

    # .rrd: values on the sim-time timeline equal the tlog's, and the blueprint has the paper views.
    t, alt = read_scalars(tmp_path / "t.rrd", "/flight/altitude")
    assert len(alt) == len(fd) and alt.max() == pytest.approx(1500)
    assert np.allclose(t, fd.t_s, atol=1e-6)
    _, dp = read_scalars(tmp_path / "t.rrd", "/envelope/dp")
    assert np.allclose(dp, fd.es["dp_pa"])
    _, band = read_scalars(tmp_path / "t.rrd", "/envelope/band/target_max")
    assert set(band) == {420.0}
    _, d = read_scalars(tmp_path / "t.rrd", "/thermal/diff/he_minus_atm")
    assert np.allclose(d, fd.es["t_he_k"] - fd.es["t_atm_k"], atol=1e-4)
    names, contents = blueprint_names(tmp_path / "t.rrd")
    for fig in range(6, 17):
        assert any(n.startswith(f"Fig {fig} ") for n in names), fig
    assert "Hull film temperature" in names
    assert {"/envelope/dp", "/envelope/dp_ref", "/envelope/band/safe_min", "/actuators/power"} <= set(contents)
    hull = [c for c in RrdReader(str(tmp_path / "t.rrd")).stream() if c.entity_path == "/hull/mesh"]
    assert any(c.is_static for c in hull) and any(not c.is_static for c in hull)

    # report: 11 PNGs + summary with the headline numbers.
    s = write_report(tmp_path / "t.tlog", tmp_path / "rep", ceiling_m=1500)
    pngs = sorted(p.name for p in (tmp_path / "rep").glob("*.png"))
    assert pngs == sorted([f"fig{n:02d}.png" for n in range(6, 19)] + ["fig09b.png"])  # no params: no fig19
    j = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert j["time_to_ceiling_s"] > 0 and j["thermal_regime"] in ("supercool", "superheat", "mixed")
    assert "Time to ceiling" in (tmp_path / "rep" / "summary.md").read_text()
    assert s["max_altitude_m"] == pytest.approx(1500)


def test_script_failure_stops(session, make_vehicle):
    make_vehicle()
    session.client.wait_heartbeat(5)
    assert run_lines(session, ["arm", "ascend", "disarm", "status"]) == 1  # disarm denied in flight


def test_log_start_stop_and_param_files(session, make_vehicle, tmp_path):
    make_vehicle()
    session.client.wait_heartbeat(5)
    assert execute(session, f"param save {tmp_path / 'p.parm'}").ok
    text = (tmp_path / "p.parm").read_text()
    assert "ASC_CEIL_M" in text
    (tmp_path / "q.parm").write_text("ASC_CEIL_M 15000\nDP_BAND_MAX 9999\n")
    r = execute(session, f"param load {tmp_path / 'q.parm'}")
    assert not r.ok and "DP_BAND_MAX" in r.text
    assert execute(session, "param get ASC_CEIL_M").text == "ASC_CEIL_M = 15000"
    assert execute(session, f"log start {tmp_path / 'x.tlog'}").ok
    execute(session, "sleep 0.3")
    assert execute(session, "log stop").ok
    assert (tmp_path / "x.tlog").stat().st_size > 0
