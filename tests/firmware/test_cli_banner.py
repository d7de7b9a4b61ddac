"""airship-sitl says what it runs in one line at start-up and sums up at the end, without -v."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_banner_and_summary_without_verbose(tmp_path):
    r = subprocess.run([sys.executable, "-m", "firmware_sim", "--lockstep", "--max-sim-s", "2", "--gcs", "none",
                        "--param-file", "none"], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert lines[0].startswith("airship-sitl: scenario default; plant in-process; GCS none; lockstep;")
    assert lines[1].startswith("airship-sitl: 2 s simulated in")
