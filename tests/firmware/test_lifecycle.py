"""Process hygiene: boot disarmed, --auto, clean SIGTERM/SIGINT, never outliving the parent, overrun counting."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from firmware_sim import phases
from firmware_sim.app import Sitl, SitlConfig

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as f:
            return "\nState:\tZ" not in f.read()
    except FileNotFoundError:
        return False


def _wait_line(proc, text, timeout_s=60):
    t_end = time.monotonic() + timeout_s  # outer bound only: the wait is on the process's own output
    while time.monotonic() < t_end:
        line = proc.stderr.readline()
        if text in line:
            return line
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"{text!r} not seen")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_ends_the_run_with_the_summary_written(tmp_path, sig):
    summary = tmp_path / "s.json"
    proc = subprocess.Popen([sys.executable, "-m", "firmware_sim", "--lockstep", "--gcs", "none", "--param-file",
                             "none", "--summary", str(summary), "-v"], cwd=tmp_path, env=ENV,
                            stderr=subprocess.PIPE, text=True)
    try:
        _wait_line(proc, "waits on the ground")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + sig, err
    assert json.loads(summary.read_text())["loop_overruns"] == 0
    assert "phase IDLE" in err  # booted disarmed and waited


def test_sitl_started_by_a_gcs_ends_when_the_gcs_is_killed(tmp_path):
    parent_code = (
        "import sys, time; from pathlib import Path; from gcs.fly import SitlProcess, sitl_command; "
        "out = Path(sys.argv[1]); p = SitlProcess(sitl_command(9, out, None, ['--max-sim-s', '36000']), "
        "out / 'sitl.log'); print(p.proc.pid, flush=True); time.sleep(600)")
    parent = subprocess.Popen([sys.executable, "-c", parent_code, str(tmp_path)], cwd=tmp_path, env=ENV,
                              stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    try:
        log = tmp_path / "sitl.log"
        for _ in range(600):  # until the SITL is up (it logs nothing before; its /proc entry is enough)
            if _alive(child):
                break
            time.sleep(0.05)
        time.sleep(2.0)  # let it get past its imports
        parent.kill()
        parent.wait()
        for _ in range(400):  # 20 s outer bound
            if not _alive(child):
                break
            time.sleep(0.05)
        assert not _alive(child), log.read_text()[-2000:]
    finally:
        if _alive(child):
            os.kill(child, signal.SIGKILL)


class _LateWall:
    """A wall clock that reports being ``lag_s`` behind on every frame."""

    anchored = True

    def __init__(self, lag_s):
        self.lag_s = lag_s

    def lag_us(self, t_us):
        return self.lag_s * 1e6

    def anchor(self, t_us):
        self.anchored = True

    def sleep_until(self, t_us):
        return True


def test_loop_overruns_count_missed_ticks_not_stalls():
    s = Sitl(SitlConfig(manual=True, gcs_urls=[]))
    try:
        s.wall = _LateWall(1.0)  # one 1 s stall at 10 Hz = 10 missed control ticks
        s._pace(100_000)
        assert s.pace_overruns == 10
    finally:
        s.close()


def test_library_default_is_a_batch_run_and_manual_waits():
    s = Sitl(SitlConfig(until_done=False, max_sim_s=2.0))
    assert s.run().phase == phases.ASCENT
    s = Sitl(SitlConfig(until_done=False, max_sim_s=0.5, manual=True))
    assert s.run().phase == phases.IDLE
