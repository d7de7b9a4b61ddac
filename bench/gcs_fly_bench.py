"""`airship-gcs fly` against the in-process SITL with the same streams, and where the ground station's time goes.

Two runs, one after the other on this machine:
  1. the in-process SITL alone (``--lockstep --until-done``) streaming what ``fly`` asks for (the default
     streams plus ENVELOPE_STATUS at 10 Hz) to a reader process that drains every datagram;
  2. ``airship-gcs fly`` (its SITL child, tlog, Rerun .rrd, progress bar), in this process, with timers
     around the GCS's parts: decode (the codec's parse), Rerun (the telemetry logger), tlog, the
     progress bar and the flight recorder.
The ratio compares wall time per simulated second (target: fly <= 1.5x the SITL alone). Nothing here is
a test. ``--sim-s S`` stops both runs after S simulated seconds (fly then reports the early end).

Usage: PYTHONPATH=. python bench/gcs_fly_bench.py [--sim-s 3600] [--no-progress]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _sitl_bench():
    spec = importlib.util.spec_from_file_location("sitl_bench", Path(__file__).with_name("sitl_bench.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class Split:
    """Wall seconds spent in each wrapped method (class level, so every instance made later is timed)."""

    def __init__(self):
        self.s: dict[str, float] = {}
        self.n: dict[str, int] = {}

    def wrap(self, cls, name: str, label: str, key=None) -> None:
        fn = getattr(cls, name)
        pc = time.perf_counter
        s, n = self.s, self.n

        def timed(*a, **k):
            t0 = pc()
            try:
                return fn(*a, **k)
            finally:
                lab = label if key is None else key(a, k)
                s[lab] = s.get(lab, 0.0) + pc() - t0
                n[lab] = n.get(lab, 0) + 1

        setattr(cls, name, timed)


def instrument() -> Split:
    from gcs import fly as fly_mod
    from gcs.flightdata import FlightRecorder
    from gcs.rerun_log import TelemetryLogger
    from gcs.tlog import TlogWriter
    from mavlink_dialect.fastcodec import LinkCodec

    sp = Split()
    sp.wrap(LinkCodec, "parse", "decode (incl. tlog in)")
    sp.wrap(TlogWriter, "record", "tlog", key=lambda a, k: f"tlog {(a[2] if len(a) > 2 else k.get('direction', 'in'))}")
    sp.wrap(TlogWriter, "tick", "tlog flush")
    for name in ("on_message", "tick", "close"):
        sp.wrap(TelemetryLogger, name, "Rerun")
    sp.wrap(fly_mod._Progress, "tick", "progress bar")
    sp.wrap(FlightRecorder, "on_message", "flight recorder")
    return sp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-s", type=float, default=None, help="stop both runs after this much simulated time")
    ap.add_argument("--no-progress", action="store_true", help="fly without its progress bar")
    a = ap.parse_args(argv)
    sb = _sitl_bench()
    until_done = a.sim_s is None
    sim = a.sim_s or 12 * 3600.0
    load = os.getloadavg()
    print(f"gcs_fly_bench: default scenario, {'full ascent' if until_done else f'{sim:g} s sim'}, "
          f"{os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")

    reader, port = sb._reader()
    try:
        r0, w0, _, _ = sb.run_inproc(sim, until_done, gcs_port=port, envelope_hz=10.0)
    finally:
        reader.kill()
        reader.wait()
    per0 = w0 / max(r0.sim_s, 1e-9)

    from gcs.cli import main as gcs_main

    sp = instrument()
    out = Path(tempfile.mkdtemp(prefix="gcs-fly-bench-"))
    argv_fly = ["fly", "--out", str(out), "--no-report"] + (["--no-progress"] if a.no_progress else [])
    if not until_done:
        argv_fly += [f"--sitl-arg=--max-sim-s={sim:g}"]
    with open(os.devnull, "w") as quiet, contextlib.redirect_stderr(quiet):  # the bar is drawn, not shown
        rc = gcs_main(argv_fly)
    s = json.loads((out / "fly.json").read_text())
    w1, sim1 = s["wall_s"], s["sim_s"]
    per1 = w1 / max(sim1, 1e-9)
    print(f"  {'in-process SITL, same streams, reader':<40} {r0.sim_s:8.0f} s sim in {w0:6.1f} s wall  "
          f"{1e3 * per0:6.2f} ms/sim s  1.00x")
    print(f"  {'airship-gcs fly (exit ' + str(rc) + ')':<40} {sim1:8.0f} s sim in {w1:6.1f} s wall  "
          f"{1e3 * per1:6.2f} ms/sim s  {per1 / per0:5.2f}x  target <= 1.50x")
    link = s["live_link"]
    cpu = s["cpu_s"]
    print(f"  CPU: SITL alone {r0.cpu_s:.1f} s; fly: its SITL child {cpu['sitl']:.1f} s "
          f"({cpu['sitl'] / max(r0.cpu_s, 1e-9):.2f}x), the GCS {cpu['gcs']:.1f} s")
    print(f"  telemetry: {link['received']} messages, lost {link['lost']}")
    tlog_in = sp.s.get("tlog in", 0.0)
    parts = dict(sp.s)
    if "decode (incl. tlog in)" in parts:
        parts["decode"] = parts.pop("decode (incl. tlog in)") - tlog_in
    print("  where the GCS spends its time (wall s, share of the flight's wall):")
    for name, sec in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"    {name:<18} {sec:7.2f} s  {100 * sec / max(w1, 1e-9):5.1f} %")
    busy = sum(parts.values())
    print(f"    {'rest (waiting, script, client)':<18} {w1 - busy:7.2f} s  {100 * (w1 - busy) / max(w1, 1e-9):5.1f} %")
    print(f"  output {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
