"""Damaged and hostile files (tlogs, scripts, outputs) give one line and exit 2, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.cli import main
from gcs.flightdata import load_flight
from gcs.tlog import TlogReader, TlogWriter, iter_frames, read_tlog
from mavlink_dialect import mavlink
from tlog_kit import TlogClock


def _es(i: int, mav) -> bytes:
    return bytes(mavlink.MAVLink_envelope_status_message(
        i * 1000, 352.0, 352.0, 1e5, 1e5 - 352, 280.0, 281.0, 282.0, 280.0, 290.0, 300.0, 800.0, -0.01, 0.1, 200.0,
        0.5, 0.5, float(i), 0, mavlink.AIRSHIP_PHASE_ASCENT).pack(mav))


def write_tlog(path: Path, n: int = 50) -> list[int]:
    """``n`` ENVELOPE_STATUS records; returns each record's end offset."""
    mav, clock = mavlink.MAVLink(None, 1, 1), TlogClock()
    w = TlogWriter(path, clock)
    ends, size = [], 0
    for i in range(n):
        clock.t = i
        f = _es(i, mav)
        w.record(f)
        size += 8 + len(f)
        ends.append(size)
    w.close()
    return ends


@pytest.mark.parametrize("cut", [1, 2, 3, 9, 10])
def test_a_tlog_cut_inside_a_record_reads_up_to_it(tmp_path, cut):
    p = tmp_path / "f.tlog"
    ends = write_tlog(p, 5)
    p.write_bytes(p.read_bytes()[: ends[2] + cut])
    assert len(list(iter_frames(p))) == 3
    assert main(["replay", str(p), "--rerun", "save", str(tmp_path / "r.rrd")]) == 0


def test_one_corrupt_byte_loses_one_record_and_is_counted(tmp_path, caplog):
    p = tmp_path / "f.tlog"
    ends = write_tlog(p, 50)
    data = bytearray(p.read_bytes())
    data[ends[9] + 8] = 0x55  # the magic of record 10
    p.write_bytes(bytes(data))
    msgs = [m.altitude_m for _, m in read_tlog(p)]
    assert msgs == [float(i) for i in range(50) if i != 10]
    assert "skipped" in caplog.text and str(ends[10] - ends[9]) in caplog.text
    assert main(["report", str(p), "--out", str(tmp_path / "rep")]) == 0
    s = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert s["samples"] == 49 and s["link"]["corrupt_bytes_skipped"] == ends[10] - ends[9]
    assert "corrupt bytes" in (tmp_path / "rep" / "summary.md").read_text()


@pytest.mark.parametrize("record, length", [(10, 0), (10, 5), (10, 74), (10, 76), (10, 255), (48, 255), (0, 200)])
def test_a_corrupt_length_byte_loses_only_its_record(tmp_path, caplog, record, length):
    """Longer (into the next record, or past the end of the file) or shorter than it was: that record's
    CRC fails and the search for the next one starts right after its start, so the next record is kept."""
    p = tmp_path / "f.tlog"
    ends = write_tlog(p, 50)
    start = ends[record - 1] if record else 0
    data = bytearray(p.read_bytes())
    assert data[start + 9] != length  # the payload length byte (75: ENVELOPE_STATUS, trailing zeros cut)
    data[start + 9] = length
    p.write_bytes(bytes(data))
    reader = TlogReader(p)
    assert [m.altitude_m for _, m in reader.messages()] == [float(i) for i in range(50) if i != record]
    assert reader.skipped_bytes == ends[record] - start
    assert f"skipped {ends[record] - start} corrupt bytes" in caplog.text
    fd = load_flight(p)
    assert len(fd) == 49 and fd.skipped_bytes == ends[record] - start
    assert list(fd.es["altitude_m"]) == [float(i) for i in range(50) if i != record]


def test_a_record_of_an_unknown_message_is_kept_unless_a_valid_record_starts_inside_it(tmp_path):
    """No CRC can be checked without the message's CRC_EXTRA: a corrupt length that runs into the next
    record is caught by that record's being valid."""
    p = tmp_path / "f.tlog"
    ends = write_tlog(p, 20)
    plain = [f for _, f in iter_frames(p)]
    data = p.read_bytes()
    foreign = bytes([0xFD, 20, 0, 0, 7, 1, 1, 0x40, 0x42, 0x0F]) + bytes(range(20)) + b"\x12\x34"  # id 1000000
    assert 1_000_000 not in mavlink.mavlink_map
    spliced = bytearray(data[: ends[4]] + data[ends[4] : ends[4] + 8] + foreign + data[ends[4] :])
    p.write_bytes(bytes(spliced))
    reader = TlogReader(p)
    assert [f for _, f in reader.frames()] == plain[:5] + [foreign] + plain[5:] and reader.skipped_bytes == 0
    spliced[ends[4] + 9] = 200  # its length: now it would end deep inside the records after it
    p.write_bytes(bytes(spliced))
    reader = TlogReader(p)
    assert [f for _, f in reader.frames()] == plain and reader.skipped_bytes == 8 + len(foreign)


def test_each_tlog_reader_keeps_its_own_skipped_count(tmp_path):
    p = tmp_path / "f.tlog"
    ends = write_tlog(p, 20)
    clean = p.read_bytes()
    data = bytearray(clean)
    data[ends[4] + 8] = 0x55  # the magic of record 5
    p.write_bytes(bytes(data))
    damaged = TlogReader(p)
    p.write_bytes(clean)  # the same path, now whole, read by a second reader
    whole = TlogReader(p)
    assert len(list(whole.frames())) == 20 and len(list(damaged.frames())) == 19
    assert whole.skipped_bytes == 0 and damaged.skipped_bytes == ends[5] - ends[4]
    assert len(list(whole.messages())) == 20 and whole.skipped_bytes == 0  # not the other reader's count


def test_a_fresh_tlog_writer_starts_a_new_file_and_the_console_one_appends(tmp_path):
    p = tmp_path / "f.tlog"
    write_tlog(p, 5)
    TlogWriter(p, TlogClock()).close()
    assert len(list(iter_frames(p))) == 5  # appended to
    TlogWriter(p, TlogClock(), append=False).close()
    assert p.read_bytes() == b""


def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"bare {name} in JSON")
    return json.loads(text, parse_constant=refuse)


def test_report_out_is_a_file_is_one_line_exit_2(tmp_path, capsys):
    p = tmp_path / "f.tlog"
    write_tlog(p, 5)
    target = tmp_path / "taken"
    target.write_text("keep")
    assert main(["report", str(p), "--out", str(target)]) == 2
    assert "not a folder" in capsys.readouterr().err and target.read_text() == "keep"
    assert main(["fly", "--out", str(target), "--no-progress"]) == 2
    assert "not a folder" in capsys.readouterr().err and target.read_text() == "keep"


def test_summary_json_is_strict_json(tmp_path):
    p = tmp_path / "f.tlog"
    write_tlog(p, 20)  # 20 s: no climb error after 10 min, so NaN numbers
    assert main(["report", str(p), "--out", str(tmp_path / "rep")]) == 0
    s = _strict((tmp_path / "rep" / "summary.json").read_text())
    assert s["v_error_rms_mps"] is None


def test_replay_of_an_empty_tlog_keeps_the_existing_recording(tmp_path, capsys):
    keep = tmp_path / "keep.rrd"
    keep.write_bytes(b"an earlier recording")
    for content in (b"", bytes(range(256))):
        (tmp_path / "e.tlog").write_bytes(content)
        assert main(["replay", str(tmp_path / "e.tlog"), "--rerun", "save", str(keep)]) == 2
        assert keep.read_bytes() == b"an earlier recording"


def test_replay_reads_and_parses_the_tlog_once(tmp_path, monkeypatch):
    import gcs.tlog

    p = tmp_path / "f.tlog"
    write_tlog(p, 30)
    reads, frames = [], []
    read_bytes, frames_of = Path.read_bytes, gcs.tlog.TlogReader.frames

    def counted_read(self):
        if self == p:
            reads.append(self)
        return read_bytes(self)

    def counted_frames(self):
        for rec in frames_of(self):
            frames.append(rec)
            yield rec

    monkeypatch.setattr(Path, "read_bytes", counted_read)
    monkeypatch.setattr(gcs.tlog.TlogReader, "frames", counted_frames)
    assert main(["replay", str(p), "--rerun", "save", str(tmp_path / "r.rrd")]) == 0
    assert len(reads) == 1 and len(frames) == 30


def test_replay_of_a_tlog_of_only_gcs_messages_keeps_the_existing_recording(tmp_path, capsys):
    mav, clock = mavlink.MAVLink(None, 255, 190), TlogClock()
    w = TlogWriter(tmp_path / "g.tlog", clock)
    for i in range(5):
        w.record(bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)))
    w.close()
    keep = tmp_path / "keep.rrd"
    keep.write_bytes(b"an earlier recording")
    assert main(["replay", str(tmp_path / "g.tlog"), "--rerun", "save", str(keep)]) == 2
    assert "no vehicle messages" in capsys.readouterr().err and keep.read_bytes() == b"an earlier recording"


def test_rerun_connect_with_no_viewer_fails_with_one_line(tmp_path, capsys):
    import socket

    p = tmp_path / "f.tlog"
    write_tlog(p, 5)
    with socket.socket() as sock:  # a port that was free a moment ago, with nothing listening on it
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    assert main(["replay", str(p), "--rerun", "connect", f"rerun+http://127.0.0.1:{port}/proxy"]) == 2
    err = capsys.readouterr().err
    assert "no Rerun viewer" in err and err.count("\n") == 1


def test_ctrl_c_in_report_is_one_line_exit_130(tmp_path, capsys, monkeypatch):
    import gcs.report

    p = tmp_path / "f.tlog"
    write_tlog(p, 5)

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(gcs.report, "load_flight", interrupted)
    assert main(["report", str(p), "--out", str(tmp_path / "rep")]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "airship-gcs: interrupted"
