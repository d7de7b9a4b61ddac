"""`fly` into a folder that holds an earlier flight, and `fly` stopped with Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from gcs.cli import main
from gcs.tlog import iter_frames
from gcs_proc import stop_group

ROOT = Path(__file__).resolve().parents[2]
STALE = b"\x00" * 8 + b"\xfe\x09\x00\x01\x01\x00" + bytes(11)  # a heartbeat record at the epoch


def _strict(text: str):
    def refuse(name):
        raise AssertionError(f"bare {name} in JSON")
    return json.loads(text, parse_constant=refuse)


def test_fly_into_an_earlier_flights_folder_starts_a_new_tlog(tmp_path, capsys):
    (tmp_path / "flight.tlog").write_bytes(STALE * 3)
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "summary.json").write_text('{"status": "OK"}')
    (tmp_path / "report" / "fig06_altitude.png").write_bytes(b"old")
    (tmp_path / "fly.json").write_text('{"status": "OK"}')
    (tmp_path / "flight.rrd").write_bytes(b"old recording")  # --rerun off writes none this time
    rc = main(["fly", "--out", str(tmp_path), "--no-progress", "--rerun", "off", "--no-report",
               "--sitl-arg=--max-sim-s=30", "--timeout", "120"])
    assert rc == 1, capsys.readouterr().out
    stamps = [t for t, _ in iter_frames(tmp_path / "flight.tlog")]
    assert stamps and min(stamps) > 0  # not a record of the earlier flight
    assert not (tmp_path / "report" / "summary.json").exists()
    assert not (tmp_path / "report" / "fig06_altitude.png").exists()
    s = _strict((tmp_path / "fly.json").read_text())  # strict JSON: NaN written as null
    assert s["status"] == "FAILED"
    assert not (tmp_path / "flight.rrd").exists() and sorted(s["files_bytes"]) == ["flight.tlog"]


def _processes_naming(text: str) -> list[int]:
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if text in (d / "cmdline").read_bytes().decode(errors="replace"):
                    found.append(int(d.name))
            except OSError:
                pass
    return found


def test_ctrl_c_in_fly_stops_the_sitl_and_still_writes_fly_json(tmp_path):
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "gcs", "fly", "--out", str(out), "--no-progress", "--rerun", "off",
                             "--no-report", "--sitl-arg=--max-sim-s=100000"], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    try:
        tlog = out / "flight.tlog"
        # Wait until telemetry is flowing, then interrupt as a terminal's Ctrl-C would (the SITL has its own session).
        while proc.poll() is None and (tlog.stat().st_size if tlog.exists() else 0) < 20000:
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        stop_group(proc)
    err = err.decode()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    s = _strict((out / "fly.json").read_text())
    assert "interrupted (SIGINT)" in s["failures"] and s["samples"] > 0
    assert len(list(iter_frames(out / "flight.tlog"))) > 0
    assert _processes_naming(str(out / "params.parm")) == []
