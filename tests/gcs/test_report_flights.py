"""The tlog report judges the right flight: one vehicle, the mission's ceiling, every boot in the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gcs.flightdata import load_flight
from gcs.report import summarize, write_report
from gcs.tlog import TlogWriter
from mavlink_dialect import mavlink
from tlog_kit import TlogClock

IDLE, ARMED, ASCENT, DECEL, HOLD, ABORT = (mavlink.AIRSHIP_PHASE_IDLE, mavlink.AIRSHIP_PHASE_ARMED,
                                           mavlink.AIRSHIP_PHASE_ASCENT, mavlink.AIRSHIP_PHASE_DECELERATION,
                                           mavlink.AIRSHIP_PHASE_HOLD, mavlink.AIRSHIP_PHASE_ABORT)


class Log:
    """Frames from any vehicle into one tlog, in the order written."""

    def __init__(self, path: Path):
        self.path = path
        self.w = TlogWriter(path, TlogClock())
        self.mavs: dict[int, mavlink.MAVLink] = {}

    def send(self, sysid: int, msg) -> None:
        mav = self.mavs.setdefault(sysid, mavlink.MAVLink(None, sysid, 1))
        self.w.record(msg.pack(mav))

    def heartbeat(self, sysid: int = 1) -> None:
        self.send(sysid, mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC,
                                                           0, 0, 4, 3))

    def text(self, text: str, sysid: int = 1) -> None:
        self.send(sysid, mavlink.MAVLink_statustext_message(5, text.encode()))

    def row(self, t_s: float, alt_m: float, phase: int, sysid: int = 1, dp_pa: float = 352.0) -> None:
        self.send(sysid, mavlink.MAVLink_envelope_status_message(
            int(round(t_s * 1000)), dp_pa, 352.0, 1e5, 1e5 - 352, 285.0, 290.0, 288.0, 280.0, 290.0, 300.0, 800.0,
            -0.01, 0.1, 200.0, 1.0, 1.0, alt_m, 0, phase))

    def close(self) -> Path:
        self.w.close()
        return self.path


def fly(log: Log, ceiling_m: float, *, top_m: float, sysid: int = 1, rate_hz: float = 10.0,
        end_phase: int = HOLD) -> None:
    """A boot: idle 10 s, takeoff for ``ceiling_m`` (the vehicle's phase text), climb 1 m/s to ``top_m``.
    As the SITL flies a low ceiling, the phase says HOLD long before the altitude gets there."""
    log.heartbeat(sysid)
    for k in range(int(10 * rate_hz)):
        log.row(k / rate_hz, 0.0, IDLE, sysid)
    log.text(f"phase ARMED -> ASCENT: ceiling {ceiling_m:.0f} m", sysid)
    t_end = 10 + top_m + 30
    for k in range(int(10 * rate_hz), int(t_end * rate_hz)):
        t = k / rate_hz
        alt = min(t - 10, top_m)
        phase = ASCENT if t < 10.1 else DECEL if t < 10.2 else end_phase if ceiling_m < 1000 else ASCENT
        if alt >= top_m and end_phase != HOLD:
            phase = end_phase
        log.row(t, alt, phase, sysid)
        if k % int(rate_hz) == 0:
            log.heartbeat(sysid)


def test_time_to_ceiling_is_the_first_arrival_within_hold_tol_of_the_vehicles_ceiling(tmp_path):
    log = Log(tmp_path / "low.tlog")
    fly(log, 150, top_m=148)  # HOLD begins at 10.2 s; the altitude is within 10 m of 150 m at 150 s
    s = summarize(load_flight(log.close()))
    assert s["status"] == "OK", s["failures"]
    assert s["ceiling_m"] == 150
    assert abs(s["time_to_ceiling_s"] - 140.0) < 0.15  # takeoff at 10 s, 140 m at 150 s: not the 0.2 s HOLD began


def test_a_climb_that_steps_over_the_ceiling_band_between_two_samples_reached_it(tmp_path):
    """One sample at 135 m, the next at 171 m (a telemetry gap): the ceiling of 150 m was reached at the second."""
    log = Log(tmp_path / "gap.tlog")
    log.heartbeat()
    for k in range(10):
        log.row(k, 0.0, IDLE)
    log.text("phase ARMED -> ASCENT: ceiling 150 m")
    for t_s, alt_m in ((10, 0.0), (100, 90.0), (145, 135.0), (181, 171.0), (200, 171.0)):
        log.row(t_s, alt_m, ASCENT if alt_m < 150 else HOLD)
    s = summarize(load_flight(log.close()))
    assert s["time_to_ceiling_s"] == 171.0 and not any("not reached" in f for f in s["failures"]), s["failures"]


def test_a_log_cut_below_the_mission_ceiling_is_not_ok(tmp_path):
    log = Log(tmp_path / "cut.tlog")
    fly(log, 20000, top_m=84.3, rate_hz=1.0)
    s = summarize(load_flight(log.close()))
    assert s["status"] == "FAILED" and not s["ok"]
    assert s["ceiling_m"] == 20000
    assert any("ceiling 20000 m not reached" in f for f in s["failures"])
    assert s["time_to_ceiling_s"] is None


def test_an_unknown_ceiling_is_said_and_not_taken_from_the_highest_altitude(tmp_path):
    log = Log(tmp_path / "nodata.tlog")
    for k in range(300):
        log.row(k, min(float(k), 84.3), ASCENT)
    s = summarize(load_flight(log.close()))
    assert s["ceiling_m"] is None and not s["ok"]
    assert any(f.startswith("ceiling unknown") for f in s["failures"])
    assert summarize(load_flight(log.path), ceiling_m=80.0)["ok"]  # --ceiling still decides when given


def test_a_file_with_two_boots_is_not_ok_when_one_flight_failed(tmp_path):
    log = Log(tmp_path / "two.tlog")
    fly(log, 20000, top_m=2071, rate_hz=1.0, end_phase=ABORT)  # failed at 2071 m
    fly(log, 150, top_m=148, rate_hz=1.0)  # then a good short flight, appended
    out = tmp_path / "rep"
    s = write_report(log.close(), out)
    assert s["status"] == "FAILED" and not s["ok"]
    assert [f["status"] for f in s["flights"]] == ["FAILED", "OK"]
    assert any(f.startswith("flight 1 of 2 in this file FAILED") and "2071" in f for f in s["failures"])
    assert s["ceiling_m"] == 150 and s["max_altitude_m"] < 200  # the figures and numbers: the last flight only
    md = (out / "summary.md").read_text()
    assert "holds 2 boots" in md and "Result: **FAILED**" in md


def test_the_report_follows_one_vehicle_and_says_which(tmp_path):
    log = Log(tmp_path / "pair.tlog")
    log.heartbeat(1)
    for k in range(200):
        log.row(k, 0.0, IDLE, sysid=2, dp_pa=999.0)  # a second vehicle, heard after the first
        log.heartbeat(2)
    fly(log, 150, top_m=148)
    s = summarize(load_flight(log.close()))
    assert s["system"] == 1 and s["status"] == "OK", s["failures"]
    assert s["dp_first10min_max_pa"] < 999
    assert any("sysid 2" in n and "ignored" in n for n in s["notes"])
    s2 = summarize(load_flight(log.path, system=2))
    assert s2["system"] == 2 and s2["status"] == "NO FLIGHT"


def test_a_report_removes_its_own_stale_outputs_and_nothing_else(tmp_path):
    log = Log(tmp_path / "f.tlog")
    fly(log, 150, top_m=148, rate_hz=1.0)
    out = tmp_path / "rep"
    out.mkdir()
    for name in ("fig16b.png", "fig19.png", "mine.txt", "fig_mine.png", "fig16c.png"):
        (out / name).write_bytes(b"old")
    s = write_report(log.close(), out)
    written = {f"{k}.png" for k in s["figures"]}
    assert "fig16b.png" not in written
    assert not (out / "fig16b.png").exists()
    assert (out / "fig19.png").exists() == ("fig19.png" in written)
    assert all((out / n).read_bytes() == b"old" for n in ("mine.txt", "fig_mine.png", "fig16c.png"))
    assert all((out / n).stat().st_size > 100 for n in written)
    assert json.loads((out / "summary.json").read_text())["status"] == "OK"


def test_a_log_where_the_vehicle_never_flew_says_so(tmp_path):
    log = Log(tmp_path / "console.tlog")
    log.heartbeat()
    for k in range(120):
        log.row(k, 0.0, IDLE if k < 60 else ARMED)
    s = summarize(load_flight(log.close()))
    assert s["status"] == "NO FLIGHT" and not s["ok"]
    assert s["failures"] == [s["failures"][0]] and s["failures"][0].startswith("no flight in this log")
    assert "superheat" not in s["thermal_regime"] and "not reached" not in s["failures"][0]
    assert np.isfinite(s["max_altitude_m"])


def test_late_rows_are_one_flight_and_a_restart_is_a_new_boot():
    """A reordered or held-back ENVELOPE_STATUS (seconds late at lockstep speed, whole batches of rows) is sorted
    into the flight; a restarted vehicle's clock starting again near 0 is a new boot."""
    from gcs.flightdata import FlightRecorder
    from gcs.linkstats import SequenceTracker

    def row(t_s):
        return (int(t_s * 1000),) + (0.0,) * (len(mavlink.MAVLink_envelope_status_message.fieldnames) - 1)

    rec = FlightRecorder(SequenceTracker())
    times = [k * 0.5 for k in range(2000)]
    late = times[500:510]
    del times[500:510]
    times[540:540] = late  # a batch of ten rows arriving 20 s late ...
    times[700], times[701] = times[701], times[700]  # ... and one swapped pair
    for t in times:
        rec.add_envelope_row(row(t))
    fd = rec.flight()
    assert fd.earlier == [] and len(fd) == 2000 and list(fd.t_s) == sorted(times)
    for t in [k * 0.5 for k in range(400)]:  # the vehicle restarted: its clock runs from 0 again
        rec.add_envelope_row(row(t))
    fd = rec.flight()
    assert len(fd.earlier) == 1 and len(fd.earlier[0]) == 2000 and len(fd) == 400
