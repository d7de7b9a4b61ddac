"""`airship-plant hil-check`: acceptance tests of a flight computer with the plant on the other side.

Run against airship-sitl as a separate process, over UDP (every check, ground link included) and over a
115200 baud serial line at 10 Hz lockstep; and against firmwares that break the contract, which must be
rejected. No check's latency budget is asserted here: the budget is set generous, a busy machine is fine.
"""

import json
import subprocess
import sys
import threading

import pytest

from _hilutil import SerialLine, env, wait_for_file
from mavlink_dialect import mavlink
from mavlink_dialect.transport import open_link

GENEROUS_BUDGET = ["--answer-budget-ms", "30000", "--answer-timeout-s", "30"]


def _firmware_args():
    from firmware_sim.cli import build_parser

    # A vehicle that boots disarmed needs --auto to fly its mission without a ground station.
    return ["--auto"] if "--auto" in build_parser().format_help() else []


def _start(cmd, tmp_path):
    return subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def procs():
    started = []
    yield lambda p: started.append(p) or p
    for p in started:
        if p.poll() is None:
            p.kill()
        p.communicate(timeout=30)


def _hil_check(tmp_path, url, *args):
    return [sys.executable, "-m", "plant", "hil-check", url, "--json", str(tmp_path / "report.json"), *args]


def _firmware(tmp_path, hil_url, *args):
    return [sys.executable, "-m", "firmware_sim", "--hil", hil_url, "--lockstep", "--param-file", "none",
            "--hil-timeout-s", "5", *_firmware_args(), *args]


def _statuses(report: dict) -> dict:
    return {c["name"]: c["status"] for c in report["checks"]}


def test_udp_every_check_against_sitl(tmp_path, procs):
    ports_file = tmp_path / "ports.json"
    check = procs(_start(_hil_check(tmp_path, "udpin:127.0.0.1:0", "--gcs", "udpin:127.0.0.1:0", "--rate-hz", "0",
                                    "--port-file", str(ports_file), *GENEROUS_BUDGET), tmp_path))
    ports = json.loads(wait_for_file(ports_file, check))
    procs(_start(_firmware(tmp_path, f"udpout:127.0.0.1:{ports['hil']}", "--gcs", f"udpout:127.0.0.1:{ports['gcs']}"),
                 tmp_path))
    out, err = check.communicate(timeout=300)
    assert check.returncode == 0, out + err
    st = _statuses(json.loads((tmp_path / "report.json").read_text()))
    for name in ("handshake", "frames", "timing", "loss", "duplicate", "stale", "reset", "dp-step", "gcs-identity",
                 "params-list", "params-read-set", "commands", "mission", "failsafe-plant-loss"):
        assert st[name] == "PASS", (name, out)
    assert " 0 failed" in out.splitlines()[-1] and out.splitlines()[-1].endswith("ACCEPTED")
    assert "line:" in out


def test_udp_default_boot_stale_first_and_plant_loss(tmp_path, procs):
    """The SITL as README starts it (no --auto: it waits on the ground, paced at real time): the stale check
    right after the handshake (frame 0 carries RESET, so a later frame is replayed) and the plant-loss
    failsafe, which nothing before has raised."""
    ports_file = tmp_path / "ports.json"
    check = procs(_start(_hil_check(tmp_path, "udpin:127.0.0.1:0", "--gcs", "udpin:127.0.0.1:0", "--rate-hz", "0",
                                    "--checks", "stale,failsafe", "--port-file", str(ports_file), *GENEROUS_BUDGET),
                         tmp_path))
    ports = json.loads(wait_for_file(ports_file, check))
    procs(_start([sys.executable, "-m", "firmware_sim", "--hil", f"udpout:127.0.0.1:{ports['hil']}", "--lockstep",
                  "--param-file", "none", "--hil-timeout-s", "30", "--gcs", f"udpout:127.0.0.1:{ports['gcs']}"],
                 tmp_path))
    out, err = check.communicate(timeout=300)
    assert check.returncode == 0, out + err
    st = _statuses(json.loads((tmp_path / "report.json").read_text()))
    assert st == {"handshake": "PASS", "stale": "PASS", "gcs-identity": "PASS", "failsafe-plant-loss": "PASS"}, out
    assert "sensor timeout" in out, out  # the SENSOR_TIMEOUT alarm the stop raised, not an earlier state


def test_serial_115200_sustains_10hz_lockstep(tmp_path, procs):
    with SerialLine(115200) as line:
        check = procs(_start(_hil_check(tmp_path, f"serial:{line.dev_a}:115200", "--rate-hz", "10", "--frames", "50",
                                        "--checks", "handshake,frames,loss,duplicate,stale,reset",
                                        *GENEROUS_BUDGET), tmp_path))
        procs(_start(_firmware(tmp_path, f"serial:{line.dev_b}:115200", "--gcs", "none"), tmp_path))
        out, err = check.communicate(timeout=300)
    assert check.returncode == 0, out + err
    rep = json.loads((tmp_path / "report.json").read_text())
    assert set(_statuses(rep).values()) == {"PASS"}, out
    assert "50/50 frames answered once" in out  # no frame lost on the line at 10 Hz
    fig = rep["figures"]
    assert fig["line_baud"] == 115200 and 0 < fig["line_use_to_firmware"] < 1 and 0 < fig["line_use_from_firmware"] < 1


class _BadFirmware:
    """Answers every frame twice: a firmware hil-check must reject."""

    def __init__(self, port: int):
        self.link = open_link(f"udpout:127.0.0.1:{port}", source_system=1, source_component=1)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)

    def run(self):
        hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0, 3)
        while not self.stop.is_set():
            self.link.send(hb)
            for m in self.link.recv(0.05):
                if m.get_type() == "ENVELOPE_SENSORS":
                    act = mavlink.MAVLink_hil_actuator_controls_message(
                        m.time_usec, [0.0] * 16, 0, mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)
                    self.link.send(act)
                    self.link.send(act)


def test_a_firmware_that_breaks_the_contract_is_rejected(tmp_path, procs):
    ports_file = tmp_path / "ports.json"
    check = procs(_start(_hil_check(tmp_path, "udpin:127.0.0.1:0", "--rate-hz", "0", "--frames", "20",
                                    "--checks", "handshake,frames,loss", "--port-file", str(ports_file),
                                    *GENEROUS_BUDGET[:2]), tmp_path))
    fw = _BadFirmware(json.loads(wait_for_file(ports_file, check))["hil"])
    fw.thread.start()
    try:
        out, err = check.communicate(timeout=120)
    finally:
        fw.stop.set()
        fw.thread.join(5)
        fw.link.close()
    assert check.returncode == 1, out + err
    st = _statuses(json.loads((tmp_path / "report.json").read_text()))
    assert st["handshake"] == "PASS" and st["frames"] == "FAIL" and "extra answers" in out
    assert out.splitlines()[-1].endswith("REJECTED")


def test_silent_firmware_and_bad_input(tmp_path, capsys):
    from plant.cli import main

    assert main(["hil-check", "udpin:127.0.0.1:0", "--wait-timeout-s", "0.5"]) == 1
    out = capsys.readouterr().out
    assert "FAIL  handshake" in out and "REJECTED" in out
    for args in (["tcp:1.2.3.4:5"], ["udpin:127.0.0.1:0", "--checks", "bogus"], ["udpin:127.0.0.1:0", "--dt-s", "nan"],
                 ["udpin:127.0.0.1:0", "--gcs", "nonsense"], ["udpin:127.0.0.1:0", "--frames", "x"]):
        assert main(["hil-check", *args]) == 2, args
        err = capsys.readouterr().err
        assert err.strip() and err.strip().count("\n") == 0, (args, err)
