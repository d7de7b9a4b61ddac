"""For the benches that fly against ``airship-plant hil`` in its own process."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path


def wait_for_port(plant: subprocess.Popen, port_file: Path, timeout_s: float, poll_s: float = 0.05) -> int:
    """The UDP port the plant wrote to ``--port-file`` once it listens; SystemExit if it dies or times out."""
    t_end = time.monotonic() + timeout_s
    while not (port_file.exists() and port_file.read_text().strip()):
        if plant.poll() is not None or time.monotonic() > t_end:
            raise SystemExit(f"plant did not start: {plant.stderr.read()[-300:]}")
        time.sleep(poll_s)
    return int(port_file.read_text())
