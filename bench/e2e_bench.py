"""End-to-end benchmark (issue #5 §7): `airship-gcs fly` full default ascent, SITL child in lockstep
over UDP, 10 Hz ENVELOPE_STATUS, Rerun logging to .rrd, tlog and report.

Target: under 60 s wall for the flight (real-time factor >= 480), no telemetry lost.
Usage: PYTHONPATH=. python bench/e2e_bench.py [--no-rerun] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gcs.cli import main as gcs_main  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-rerun", action="store_true", help="fly without Rerun logging (for comparison)")
    ap.add_argument("--keep", type=Path, help="output folder to keep (default: a temporary one)")
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--stream", action="append", default=[], metavar="MESSAGE=HZ",
                    help="passed to fly: change another stream's rate (e.g. VFR_HUD=0)")
    a = ap.parse_args()
    out = a.keep or Path(tempfile.mkdtemp(prefix="e2e-bench-"))
    argv = ["fly", "--out", str(out), "--no-progress", "--profile", a.profile]
    if a.no_rerun:
        argv += ["--rerun", "off"]
    for spec in a.stream:
        argv += ["--stream", spec]
    rc = gcs_main(argv)
    s = json.loads((out / "fly.json").read_text())
    link = s["live_link"]
    wall = s["wall_s"]
    print()
    print("e2e bench: airship-gcs fly (SITL child, UDP lockstep, 10 Hz ENVELOPE_STATUS, "
          f"Rerun {'off' if a.no_rerun else 'save .rrd'}"
          + (f", streams {' '.join(a.stream)}" if a.stream else "") + ")")
    print(f"  flight result        {'OK' if s['ok'] else 'FAILED'} (exit {rc})" + "".join(f"\n    - {f}" for f in s["failures"]))
    print(f"  simulated            {s['sim_s']:.0f} s ({s['sim_s'] / 3600:.2f} h), ceiling after {(s['time_to_ceiling_s'] or 0) / 3600:.2f} h")
    print(f"  wall (flight)        {wall:.1f} s   target < 60 s  {'PASS' if wall < 60 else 'MISS'}")
    print(f"  real-time factor     {s['real_time_factor']:.0f}   target >= 480  {'PASS' if s['real_time_factor'] >= 480 else 'MISS'}")
    print(f"  telemetry            {link['received']} frames, {link['received'] / wall:.0f} msg/s, lost {link['lost']} "
          f"(quality {100 * link['quality']:.3f} %)")
    print(f"  decode path          fast {s.get('fast_decoded')}, pymavlink {s.get('slow_decoded')}")
    print(f"  CPU                  gcs {s['cpu_s']['gcs']:.1f} s, sitl {s['cpu_s']['sitl']:.1f} s (machine has {os.cpu_count()} CPUs)")
    print(f"  report (post)        {s['report_wall_s']:.1f} s")
    for name, size in s["files_bytes"].items():
        print(f"  {name:<20} {size / 1e6:.1f} MB")
    print(f"  output               {out}")
    return 0 if rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
