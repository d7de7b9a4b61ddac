"""The airship-gcs command line (run, report, replay, exit codes) and the console."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from prompt_toolkit.application import create_app_session
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from rerun.chunk import RrdReader

from fake_vehicle import FakeVehicle
from gcs.cli import main
from gcs.console import CommandCompleter, run_console, toolbar_text
from gcs.session import Session

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def vehicle():
    v = FakeVehicle(None, speedup=400, ceiling_m=1200).start()
    try:
        yield v
    finally:
        v.stop()


def test_run_script_flies_and_logs(vehicle, tmp_path, capsys, monkeypatch):
    import gcs.cli

    clients = []
    real_client = gcs.cli.VehicleClient
    monkeypatch.setattr(gcs.cli, "VehicleClient", lambda *a, **k: clients.append(real_client(*a, **k)) or clients[-1])
    # Sim time waits while the GCS is more than 1000 messages behind: a busy machine slows the flight down,
    # it never buries the ACKs under a backlog of telemetry.
    vehicle.backpressure = lambda: bool(clients) and vehicle.delivered - clients[-1].seq.received > 1000
    script = tmp_path / "flight.txt"
    script.write_text("# scripted ascent\nmission upload paper\nmission clear\narm\nascend 1200\n"
                      "wait phase==HOLD sim_timeout=3000 timeout=300\nwait altitude>=1199 sim_timeout=60 timeout=300\nstatus\n")
    tlog, rrd = tmp_path / "f.tlog", tmp_path / "f.rrd"
    rc = main(["run", str(script), "--connect", f"udpout:127.0.0.1:{vehicle.port}",
               "--tlog", str(tlog), "--rerun", "save", str(rrd)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "phase==HOLD: phase = HOLD" in out and "altitude 1200.0 m" in out, out
    assert tlog.stat().st_size > 0
    assert any(c.entity_path == "/flight/altitude" for c in RrdReader(str(rrd)).stream())

    # report and replay from that tlog
    assert main(["report", str(tlog), "--out", str(tmp_path / "rep"), "--ceiling", "1200"]) == 0
    assert len(list((tmp_path / "rep").glob("fig*.png"))) == 14
    assert main(["replay", str(tlog), "--rerun", "save", str(tmp_path / "replay.rrd")]) == 0
    ents = {c.entity_path for c in RrdReader(str(tmp_path / "replay.rrd")).stream()}
    assert {"/flight/altitude", "/envelope/dp", "/hull/mesh", "/thermal/diff/air_minus_he"} <= ents


def test_run_script_failure_exits_nonzero(vehicle, tmp_path):
    script = tmp_path / "bad.txt"
    script.write_text("arm\nwait altitude>=100 sim_timeout=30 timeout=300\n")  # never takes off
    assert main(["run", str(script), "--connect", f"udpout:127.0.0.1:{vehicle.port}"]) == 1


def test_bad_input_exits_2(tmp_path, capsys):
    (tmp_path / "x.txt").write_text("status\n")  # the script is read (and checked) before the link opens
    assert main(["run", str(tmp_path / "x.txt"), "--connect", "tcp:1.2.3.4:5"]) == 2
    assert "unknown link URL" in capsys.readouterr().err
    assert main(["fly", "--profile", "no-such-profile", "--out", str(tmp_path / "o")]) == 2


def test_replay_of_a_file_with_no_messages_exits_2(tmp_path, capsys):
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(bytes(range(256)) * 4)
    assert main(["replay", str(junk), "--rerun", "save", str(tmp_path / "r.rrd")]) == 2
    assert "no vehicle messages" in capsys.readouterr().err


def test_module_entry_point_help():
    r = subprocess.run([sys.executable, "-m", "gcs", "--help"], capture_output=True, text=True, timeout=60,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0 and "fly" in r.stdout and "replay" in r.stdout


def test_console_commands_history_completion(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    lines = []
    s = Session(client, out=lines.append)
    with create_pipe_input() as inp:
        inp.send_text("status\narm\nspeed 0.8\nbogus\nquit\n")
        with create_app_session(input=inp, output=DummyOutput()):
            assert run_console(s, None) == 0
    text = "\n".join(lines)
    assert "phase" in text and "ACCEPTED" in text and "FAILED: unknown command" in text
    assert "ARMED" in toolbar_text(s) and "link" in toolbar_text(s)
    from prompt_toolkit.document import Document

    names = [c.text for c in CommandCompleter().get_completions(Document("mi"), None)]
    assert names == ["mission"]
    subs = [c.text for c in CommandCompleter().get_completions(Document("param s"), None)]
    assert subs == ["set", "save"]


@pytest.mark.parametrize("argv", [
    ["fly", "--timeout", "nan"], ["fly", "--timeout", "-1"], ["fly", "--envelope-rate", "-5"],
    ["fly", "--hull-b", "nan"], ["fly", "--rotors", "0"], ["fly", "--film-range", "300", "200"],
    ["run", "--sysid", "0", "s.txt"], ["run", "--compid", "256", "s.txt"], ["run", "--target-system", "-3", "s.txt"],
    ["report", "x.tlog", "--figure-of-merit", "1.5"], ["report", "x.tlog", "--ceiling", "inf"],
    ["view", "x", "--web-port", "0"],
])
def test_out_of_range_options_are_refused_before_anything_starts(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    option = next(a for a in argv if a.startswith("--"))
    assert exc.value.code == 2 and "error:" in err[-1] and option in err[-1], err
    assert not any(tmp_path.iterdir())  # no output folder, no SITL started
