"""End-to-end benchmark: `airship-gcs fly` full default ascent, SITL child in lockstep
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


def gcs_capacity(rate: float, seconds: float) -> dict:
    """The live GCS pipeline (fast link, tlog, Rerun .rrd, recorder) fed by bench/udp_blaster.py."""
    import resource
    import subprocess
    import time

    from gcs.client import VehicleClient
    from gcs.clock import WallClock
    from gcs.flightdata import FlightRecorder
    from gcs.rerun_log import TelemetryLogger, open_recording
    from gcs.session import Session
    from mavlink_dialect.transport import open_link

    tmp = Path(tempfile.mkdtemp(prefix="gcs-capacity-"))
    link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    clock = WallClock()
    c = VehicleClient(link, clock)
    s = Session(c, out=lambda t: None)
    s.start_tlog(tmp / "cap.tlog")
    s.attach_rerun(TelemetryLogger(open_recording("save", str(tmp / "cap.rrd"))))
    rec = FlightRecorder(c.seq)
    c.listeners.append(rec.on_message)
    blaster = Path(__file__).with_name("udp_blaster.py")
    p = subprocess.Popen([sys.executable, str(blaster), str(link.address[1]), str(rate), str(seconds)],
                         stdout=subprocess.PIPE, text=True)
    try:
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        first = None
        while p.poll() is None:
            got = c.pump(0.02)
            if got and first is None:
                first = time.perf_counter()
            if len(got) < 64:
                clock.sleep_s(0.004)
        last = time.perf_counter()
        for _ in range(25):  # drain
            c.pump(0.02)
        r1 = resource.getrusage(resource.RUSAGE_SELF)
    finally:
        if p.poll() is None:
            p.kill()
        p.wait()
    s.close()
    link.close()
    sent = int(p.stdout.read().strip() or 0)
    cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
    return {"rate": rate, "sent": sent, "received": c.seq.received, "seq_lost": c.seq.lost,
            "envelope_missing": c.envelope_gaps.missing, "gcs_cpu_s": cpu,
            "us_per_msg": 1e6 * cpu / max(c.seq.received, 1), "wall_s": last - (first or last)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-rerun", action="store_true", help="fly without Rerun logging (for comparison)")
    ap.add_argument("--keep", type=Path, help="output folder to keep (default: a temporary one)")
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--stream", action="append", default=[], metavar="MESSAGE=HZ",
                    help="passed to fly: change another stream's rate (e.g. VFR_HUD=0)")
    ap.add_argument("--capacity", type=float, nargs="*", default=[20000.0],
                    help="also measure the GCS alone at these msg/s (synthetic sender; none to skip)")
    ap.add_argument("--capacity-s", type=float, default=10.0)
    ap.add_argument("--skip-fly", action="store_true")
    a = ap.parse_args()
    for rate in a.capacity:
        r = gcs_capacity(rate, a.capacity_s)
        print(f"GCS capacity (tlog + Rerun .rrd, no SITL): {r['rate']:.0f} msg/s for {a.capacity_s:g} s: "
              f"sent {r['sent']}, received {r['received']}, lost {r['sent'] - r['received']} "
              f"(seq gaps {r['seq_lost']}, ENVELOPE_STATUS time gaps {r['envelope_missing']}), "
              f"GCS CPU {r['gcs_cpu_s']:.1f} s = {r['us_per_msg']:.0f} us/msg")
    if a.skip_fly:
        return 0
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
    marks = s.get("wall_marks_s", {})
    if marks:
        print("  wall marks           " + ", ".join(f"{k} {v:.1f} s" for k, v in marks.items()))
    print(f"  report (post)        {s['report_wall_s']:.1f} s")
    for name, size in s["files_bytes"].items():
        print(f"  {name:<20} {size / 1e6:.1f} MB")
    print(f"  output               {out}")
    return 0 if rc == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
