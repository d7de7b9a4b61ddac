"""GCS capacity: the live pipeline (fast link, tlog, Rerun .rrd, recorder) against a paced synthetic sender.

A 1000x lockstep flight streams about 20k msg/s; the target is that the GCS keeps up with that rate without
losing telemetry. This is a speed target, so it lives here and not in the test suite: a loaded machine
misses it without anything being wrong.

Usage: PYTHONPATH=. python bench/gcs_capacity_bench.py [--rate 20000 ...] [--seconds 2]
Exit 1 when a rate loses messages.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from pathlib import Path

_E2E = Path(__file__).with_name("e2e_bench.py")


def _e2e():
    spec = importlib.util.spec_from_file_location("e2e_bench", _E2E)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, action="append", default=None, help="msg/s (repeatable; default 20000)")
    ap.add_argument("--seconds", type=float, default=2.0)
    a = ap.parse_args()
    bench = _e2e()
    print(f"GCS capacity, tlog + Rerun .rrd, no SITL ({os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f})")
    rc = 0
    for rate in a.rate or [20000.0]:
        r = bench.gcs_capacity(rate, a.seconds)
        whole = r["received"] == r["sent"] and r["seq_lost"] == 0 and r["envelope_missing"] == 0
        rc |= 0 if whole else 1
        print(f"  {rate:>8.0f} msg/s x {a.seconds:g} s: sent {r['sent']}, received {r['received']}, "
              f"seq gaps {r['seq_lost']}, ENVELOPE_STATUS gaps {r['envelope_missing']}, "
              f"{r['us_per_msg']:.0f} us/msg  {'KEEPS UP' if whole else 'FALLS BEHIND'}")
    return rc


if __name__ == "__main__":
    sys.exit(main())
