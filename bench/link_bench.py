"""Link bench: how long the ground-station protocols take to complete against loss rate.

One run per loss rate (0, 10, 20, 30 %), each with 200 ms latency each way, on the
vehicle's link URL (``udpout:...?loss=L&latency_ms=200&seed=S``; sim time = wall time):
full parameter list, mission upload (4 items) and download, and three commands
(arm, takeoff, hold), with the GCS client's retries and backoff. Prints the wall
seconds of each and the ratio to the loss-free run measured in the same process.

    python bench/link_bench.py [--latency-ms 200] [--seed 1]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests" / "services")]

from svc_kit import VehicleThread  # noqa: E402
from gcs import mission, trajectory  # noqa: E402
from gcs.client import ClientError, VehicleClient  # noqa: E402
from gcs.clock import WallClock  # noqa: E402
from mavlink_dialect.transport import open_link  # noqa: E402

ITEMS = trajectory.to_mission(trajectory.Profile("bench", (trajectory.Segment(5000.0, 0.6),
                                                           trajectory.Segment(12000.0, 1.2))))


def one_run(loss: float, latency_ms: float, seed: int) -> dict:
    link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    v = VehicleThread(f"udpout:127.0.0.1:{link.address[1]}?loss={loss}&latency_ms={latency_ms}&seed={seed}")
    c = VehicleClient(link, WallClock(), retries=10)
    out = {}
    try:
        c.wait_heartbeat(60)
        for name, fn in (("params", lambda: c.param_list(timeout_s=300)), ("upload", lambda: mission.upload(c, ITEMS)),
                         ("download", lambda: mission.download(c)),
                         ("commands", lambda: [c.arm(), c.takeoff(15000), c.hold()])):
            t0 = time.perf_counter()
            try:
                fn()
                out[name] = time.perf_counter() - t0
            except ClientError as exc:
                out[name] = f"failed: {exc}"
        out["dropped"] = {d: s["dropped"] for d, s in v.gl.link.impair_stats.items()}
    finally:
        v.close()
        link.close()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--latency-ms", type=float, default=200.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--loss", type=float, action="append", help="loss rates (repeatable; default 0 .1 .2 .3)")
    a = ap.parse_args(argv)
    logging.disable(logging.WARNING)
    rates = a.loss or [0.0, 0.1, 0.2, 0.3]
    print(f"link bench: {a.latency_ms:g} ms latency each way, seed {a.seed}; wall seconds (ratio to loss 0)")
    print(f"  {'loss':>5}  {'param list':>16}  {'mission upload':>16}  {'mission download':>16}  {'3 commands':>16}")
    base = None
    for loss in rates:
        r = one_run(loss, a.latency_ms, a.seed)
        base = base or r
        cells = []
        for k in ("params", "upload", "download", "commands"):
            x, b = r[k], base[k]
            cells.append(f"{x:7.2f} ({x / b:4.1f}x)" if isinstance(x, float) and isinstance(b, float) else str(x)[:16])
        print(f"  {loss:5.0%}  " + "  ".join(f"{c:>16}" for c in cells) + f"   dropped {r['dropped']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
