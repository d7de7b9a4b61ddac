"""Helpers for the HIL tests: start processes for the plant and the firmware."""

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def env():
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def wait_for_file(path: Path, proc: subprocess.Popen, timeout_s: float = 30.0) -> str:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if path.exists() and path.read_text().strip():
            return path.read_text().strip()
        if proc.poll() is not None:
            raise AssertionError(f"plant exited early: {proc.stderr.read()}")
        time.sleep(0.05)
    raise AssertionError(f"{path} not written within {timeout_s} s")


def run_firmware(tmp_path, *args, timeout_s=600):
    cmd = [sys.executable, "-m", "firmware_sim", "--gcs", "none", "--param-file", "none", "--auto", *args]
    return subprocess.run(cmd, cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=timeout_s)
