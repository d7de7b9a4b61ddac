"""How much of a 115200 baud serial line 10 Hz lockstep HIL uses, measured with `airship-plant hil-check`.

airship-sitl runs as its own process (flying its mission: --auto) on one end of a pty pair throttled to the line rate (11520 B/s each
way, 8N1); hil-check is the plant on the other end. Printed: bytes a frame each way, and
bytes/frame x 10 Hz / 11520 B/s, plus whether every frame was answered once (no frame loss).

Usage: PYTHONPATH=. python bench/hil_line_bench.py [--frames 300] [--baud 115200] [--rate-hz 10]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "hil"))

from _hilutil import SerialLine, env  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--baud", type=int, default=115200)
    ap.add_argument("--rate-hz", type=float, default=10.0)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="hil-line-"))
    report = tmp / "report.json"
    with SerialLine(a.baud) as line:
        check = subprocess.Popen([sys.executable, "-m", "plant", "hil-check", f"serial:{line.dev_a}:{a.baud}",
                                  "--rate-hz", str(a.rate_hz), "--frames", str(a.frames), "--checks", "handshake,frames",
                                  "--json", str(report)], cwd=tmp, env=env(), stdout=subprocess.PIPE, text=True)
        fw = subprocess.Popen([sys.executable, "-m", "firmware_sim", "--hil", f"serial:{line.dev_b}:{a.baud}",
                               "--lockstep", "--auto", "--gcs", "none", "--param-file", "none", "--hil-timeout-s", "3"],
                              cwd=tmp, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            out, _ = check.communicate(timeout=60 + 3 * a.frames / max(a.rate_hz, 1.0))
        finally:
            for p in (check, fw):
                if p.poll() is None:
                    p.kill()
                p.wait()
        carried = dict(line.carried)
    r = json.loads(report.read_text())
    f = r["figures"]
    cap = a.baud / 10.0
    print(f"HIL over a {a.baud} baud serial line at {a.rate_hz:g} Hz lockstep ({os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.1f})")
    print(f"  plant -> firmware  {f['bytes_per_frame_to_firmware']:.0f} B/frame x {a.rate_hz:g} Hz / {cap:.0f} B/s "
          f"= {100 * f['line_use_to_firmware']:.1f} % of the line")
    print(f"  firmware -> plant  {f['bytes_per_answer']:.0f} B/answer x {a.rate_hz:g} Hz / {cap:.0f} B/s "
          f"= {100 * f['line_use_from_firmware']:.1f} % of the line")
    print(f"  carried by the line: {carried}")
    print(f"  answer latency median {f['latency_median_ms']:.1f} ms, p99 {f['latency_p99_ms']:.1f} ms, "
          f"max {f['latency_max_ms']:.1f} ms")
    frames = next(c for c in r["checks"] if c["name"] == "frames")
    print(f"  frames: {frames['status']} ({frames['detail']})")
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
