"""Damaged and hostile files (tlogs, scripts, outputs) give one line and exit 2, never a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.cli import main
from gcs.tlog import TlogWriter, iter_frames, read_tlog
from mavlink_dialect import mavlink


class _Clock:
    t = 0.0

    def monotonic_s(self):
        return self.t

    def epoch_us(self):
        return 1_700_000_000_000_000 + int(self.t * 1e6)


def _es(i: int, mav) -> bytes:
    return bytes(mavlink.MAVLink_envelope_status_message(
        i * 1000, 352.0, 352.0, 1e5, 1e5 - 352, 280.0, 281.0, 282.0, 280.0, 290.0, 300.0, 800.0, -0.01, 0.1, 200.0,
        0.5, 0.5, float(i), 0, mavlink.AIRSHIP_PHASE_ASCENT).pack(mav))


def write_tlog(path: Path, n: int = 50) -> list[int]:
    """``n`` ENVELOPE_STATUS records; returns each record's end offset."""
    mav, clock = mavlink.MAVLink(None, 1, 1), _Clock()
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


def test_a_fresh_tlog_writer_starts_a_new_file_and_the_console_one_appends(tmp_path):
    p = tmp_path / "f.tlog"
    write_tlog(p, 5)
    TlogWriter(p, _Clock()).close()
    assert len(list(iter_frames(p))) == 5  # appended to
    TlogWriter(p, _Clock(), append=False).close()
    assert p.read_bytes() == b""
