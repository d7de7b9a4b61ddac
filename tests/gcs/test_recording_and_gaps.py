"""Link accounting (restart vs loss, gaps, DEGRADED) and the Rerun recording (decimation, film maps in
batches, link quality across gaps, a file that survives SIGKILL)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from gcs.linkstats import SequenceTracker, TimeGapTracker, gaps_from_times
from gcs.rerun_log import TelemetryLogger, open_recording
from mavlink_dialect import mavlink as M
from test_gcs_script_logs import read_scalars

ROOT = Path(__file__).resolve().parents[2]


def _es(t_ms, phase=2, dp=352.0):
    return M.MAVLink_envelope_status_message(t_ms, dp, 352.0, 1e5, 1e5 - 352, 290.0, 291.0, 288.0, 280.0, 290.0,
                                             300.0, 400.0, -0.01, 0.1, 200.0, 0.75, 0.75, t_ms * 1e-3, 0, phase)


def test_sequence_jump_is_loss_and_a_boot_time_reset_is_a_restart():
    s = SequenceTracker()
    for i, seq in enumerate(range(60, 72)):
        s.update(1, 1, seq, 1_846_000 + i * 100)
    s.update(1, 1, 32, 2_148_200)  # 301 s of telemetry later: a big backwards sequence jump, boot time onwards
    assert s.lost == (32 - 71) % 256 - 1 and s.restarts == 0  # loss, not a "restarted sender"
    lost_before = s.lost
    s.update(1, 1, 0)  # the vehicle rebooted: a HEARTBEAT (no time) with a fresh sequence ...
    s.update(1, 1, 1, 1_000)  # ... then its boot time starts again
    assert s.restarts == 1 and s.lost == lost_before  # the jump into the new boot is not loss
    s.update(1, 1, 3, 1_100)
    assert s.lost == lost_before + 1
    s.update(1, 1, 2, 1_050)  # one late frame: reordering, not 254 lost, and not lost at all
    assert s.lost == lost_before and s.senders[(1, 1)].reordered == 1


def test_late_frames_are_taken_back_from_the_loss_and_a_late_envelope_is_no_restart():
    """A reordered link (each message its own datagram, some held back): frames skipped and then arrived are
    not lost, however late (within 128 numbers); a late ENVELOPE_STATUS seconds old is no restart, and the
    time-gap count stays 0."""
    s, g = SequenceTracker(), TimeGapTracker()
    order = list(range(600))
    for k in range(40, 560, 50):  # every 50th frame arrives 30 frames late
        order.remove(k)
        order.insert(order.index(k + 30) + 1, k)
    for n in order:
        t_ms = 600_000 + n * 100
        s.update(1, 1, n & 0xFF, t_ms)
        g.update(t_ms)
    st = s.senders[(1, 1)]
    assert (s.lost, st.reordered, s.restarts) == (0, 11, 0)
    assert (g.gaps, g.missing, g.restarts) == (0, 0, 0)
    s.update(1, 1, 200)  # a burst of lost frames, no time on the next: still loss
    assert s.lost == (200 - (599 & 0xFF)) % 256 - 1


def test_time_gaps_are_listed_and_make_a_flight_degraded():
    g = TimeGapTracker()
    for t in [*range(0, 10_000, 100), *range(311_000, 312_000, 100)]:
        g.update(t)
    assert g.gaps == 1 and g.missing == 3010
    (gap,) = g.degraded(5.0)
    assert (gap.start_s, gap.end_s) == (9.9, 311.0)
    t = np.r_[np.arange(0, 10, 0.1), np.arange(311, 312, 0.1)]
    assert [(x.start_s, x.end_s, x.missing) for x in gaps_from_times(t)] == [(9.9, 311.0, 3010)]
    g.update(500)  # the vehicle restarted
    assert g.restarts == 1 and g.gaps == 1


def test_summary_says_degraded_with_the_gap_list():
    from gcs.flightdata import FlightRecorder
    from gcs.report import _markdown, summarize

    rec = FlightRecorder(SequenceTracker())
    times = [*range(0, 1_000_000, 100), *range(1_301_000, 2_000_000, 100)]
    for t in times:
        rec.on_message(_es(t, phase=2 if t < 1_900_000 else 4, dp=352.0))
    s = summarize(rec.flight(), ceiling_m=1.0)
    assert s["status"] == "DEGRADED" and not s["ok"] and not s["failures"]
    assert [round(g["duration_s"]) for g in s["telemetry_gaps"]] == [301]
    assert "DEGRADED" in _markdown(s) and "telemetry gap" in _markdown(s)


def test_logger_decimates_keeps_phase_changes_and_drops_quality_in_gaps(tmp_path):
    path = tmp_path / "t.rrd"
    lg = TelemetryLogger(open_recording("save", str(path)), envelope_rate_hz=1.0, save_path=path)
    received = 0
    lg.link_source = lambda: (received, 0)
    for t in range(0, 60_000, 100):
        lg.on_message(_es(t, phase=2 if t != 30_050 else 4))
        received += 1
        if t == 20_000:
            lg.flush()
    for t in range(90_000, 100_000, 100):  # 30 s with nothing
        lg.on_message(_es(t))
        received += 1
    lg.close()
    t, _ = read_scalars(path, "/envelope/dp")
    assert 65 <= len(t) <= 75  # 1 Hz of 70 s of data
    tq, q = read_scalars(path, "/link/quality")
    inside = (tq > 59.9) & (tq < 90.0)
    assert inside.any() and (q[inside] == 0).all()
    assert (q[~inside] == 1).all()


def test_film_maps_go_in_batches_and_colour_the_hull(tmp_path):
    path = tmp_path / "t.rrd"
    lg = TelemetryLogger(open_recording("save", str(path)), save_path=path)
    for k in range(50):
        lg.on_message(M.MAVLink_film_temperature_map_message(k * 10_000, 8, 12, [19000 + 280 * k % 14000] * 96))
    lg.close()
    chunks = [c for c in RrdReader(str(path)).stream() if c.entity_path == "/hull/mesh" and not c.is_static]
    batch = chunks[0].to_record_batch().to_pydict()
    col = next(k for k in batch if k.endswith("vertex_colors"))
    rows = [np.asarray(r, dtype=np.uint32) for c in chunks for r in c.to_record_batch().to_pydict()[col]]
    assert len(rows) == 50 and len({int(r[0]) for r in rows}) > 10  # colours follow the temperatures
    assert rows[0][0] & 0xFF == 0xFF  # opaque RGBA, 0xRRGGBBAA
    images = [c for c in RrdReader(str(path)).stream() if c.entity_path == "/hull/film_map_k" and not c.is_static]
    assert sum(c.to_record_batch().num_rows for c in images) == 50


def test_recording_is_readable_after_sigkill(tmp_path):
    """The GCS flushes the .rrd every second; killed with SIGKILL it leaves a file RrdReader reads up to
    the last flush, and `airship-gcs view`'s repair (rerun rrd optimize) makes `rerun rrd verify` accept it."""
    from gcs import rrd_file

    path = tmp_path / "flight.rrd"
    script = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_recording_and_gaps import _es
        from gcs.rerun_log import TelemetryLogger, open_recording
        lg = TelemetryLogger(open_recording("save", {str(path)!r}), envelope_rate_hz=0)
        for t in range(0, 50_000, 100):
            lg.on_message(_es(t))
        lg.tick(1e9)  # the periodic flush
        print("flushed", flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == -signal.SIGKILL and "flushed" in r.stdout, r.stderr[-2000:]
    with pytest.warns(Warning):  # no footer: RrdReader falls back to a scan
        t, dp = read_scalars(path, "/envelope/dp")
    assert len(t) == 500
    assert not rrd_file.verify(path)[0]
    assert rrd_file.optimize(path) and rrd_file.verify(path)[0]
    assert len(read_scalars(path, "/envelope/dp")[0]) == 500


def test_view_finds_the_recording(tmp_path):
    from gcs import rrd_file

    with pytest.raises(FileNotFoundError):
        rrd_file.find_recording(tmp_path)
    (tmp_path / "flight.rrd").write_bytes(b"")
    assert rrd_file.find_recording(tmp_path) == tmp_path / "flight.rrd"
    cmd = rrd_file.view_command(tmp_path / "flight.rrd", web=True, port=0)
    assert "--web-viewer" in cmd and Path(cmd[0]).name.startswith("rerun")


def test_view_without_a_display_says_so_instead_of_starting_the_native_viewer(tmp_path, monkeypatch, capsys):
    from gcs import rrd_file

    (tmp_path / "flight.rrd").write_bytes(b"")
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(rrd_file.subprocess, "call", lambda *a, **k: pytest.fail("viewer started"))
    monkeypatch.setattr(rrd_file.sys, "platform", "linux")
    assert rrd_file.view(tmp_path) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--web" in err and "\n" not in err.strip()
    assert rrd_file.has_display({"DISPLAY": ":0"}) and not rrd_file.has_display({})


def test_chunked_statustext_is_joined_and_named():
    from gcs.statustext import StatusTextAssembler, severity_name

    mav = M.MAVLink(None, 1, 1)
    a = StatusTextAssembler()
    text = "dP out of band at 13243 m: valve saturated open, thrust at its limit, ballonet nearly empty"
    parts = [text[i:i + 50] for i in range(0, len(text), 50)]
    got = []
    for k, p in enumerate(parts):
        m = M.MAVLink_statustext_message(M.MAV_SEVERITY_WARNING, p.encode(), 7, k)
        got += a.feed(mav.decode(bytearray(m.pack(mav))))
    assert [(x.text, str(x).split("]")[0]) for x in got] == [(text, "[WARNING")]
    single = M.MAVLink_statustext_message(M.MAV_SEVERITY_INFO, b"phase ARMED -> ASCENT", 0, 0)
    assert str(a.feed(mav.decode(bytearray(single.pack(mav))))[0]) == "[INFO] phase ARMED -> ASCENT"
    assert severity_name(2) == "CRITICAL" and severity_name(99) == "SEVERITY_99"


def test_figure_lines_break_across_gaps():
    from gcs.figures import with_gaps

    t = np.r_[np.arange(0, 10, 0.1), np.arange(311, 312, 0.1)]
    tg, yg = with_gaps(t, np.ones_like(t))
    assert np.isnan(tg).sum() == 1 and np.isnan(yg).sum() == 1
    i = int(np.flatnonzero(np.isnan(tg))[0])
    assert tg[i - 1] == pytest.approx(9.9) and tg[i + 1] == pytest.approx(311.0)
    assert len(with_gaps(np.arange(0, 5, 0.1))[0]) == 50  # no gap, nothing inserted
