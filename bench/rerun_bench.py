"""Rerun recording of a full flight: size, chunks and the cost of one film map.

Feeds ``gcs.rerun_log.TelemetryLogger`` a synthetic 7.6 h flight (ENVELOPE_STATUS at
10 Hz, FILM_TEMPERATURE_MAP every 10 s, the standard streams at their default rates),
closes it (compaction included) and prints the file size, its chunk count, and the
per-message cost of a film map, side by side with logging each map by ``rr.log`` (the
way that cost ~3 ms a map).

    python bench/rerun_bench.py [--hours 7.6]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def synthetic_messages(hours: float):
    from mavlink_dialect import mavlink as M

    n = int(hours * 3600 * 10)
    t_ms = np.arange(n) * 100
    alt = np.minimum(t_ms * 1e-3 * 0.75, 20000.0)
    rng = np.random.default_rng(1)
    cells = (25000 + rng.integers(-3000, 3000, size=96)).tolist()
    for i in range(n):
        tb = int(t_ms[i])
        yield M.MAVLink_envelope_status_message(
            tb, 352.0 + np.sin(i * 1e-3), 352.0, 1e5, 1e5 - 352, 290.0, 291.0, 288.0, 280.0, 290.0, 300.0,
            400.0, -0.01, 0.1, 200.0, 0.75, 0.75, float(alt[i]), 0, 2)
        if i % 100 == 0:
            yield M.MAVLink_film_temperature_map_message(tb, 8, 12, cells)
        if i % 5 == 0:
            yield M.MAVLink_global_position_int_message(tb, 244461110, 1180677780, int(alt[i] * 1000),
                                                        int(alt[i] * 1000), 0, 0, -75, 0xFFFF)
            yield M.MAVLink_vfr_hud_message(0, 0, 0, 20, float(alt[i]), 0.75)


def film_map_cost_us(logger, maps: int = 2000) -> tuple[float, float]:
    """(µs per map in on_message, µs per map including its share of the flush)."""
    from mavlink_dialect import mavlink as M

    msgs = [M.MAVLink_film_temperature_map_message(i * 100, 8, 12, [25000 + i % 50] * 96) for i in range(maps)]
    t0 = time.perf_counter()
    for m in msgs:
        logger.on_message(m)
    t1 = time.perf_counter()
    logger._film.flush()
    t2 = time.perf_counter()
    return (t1 - t0) / maps * 1e6, (t2 - t0) / maps * 1e6


def per_map_rr_log_us(rec, maps: int = 200) -> float:
    """The former way: one rr.log of the vertex colours and one of the tensor per map."""
    import rerun as rr

    from gcs import hull

    mesh = hull.build_mesh(hull.HullGeometry(), 8, 12, subdiv=4)
    t0 = time.perf_counter()
    for i in range(maps):
        map_k = np.full((8, 12), 250.0 + i % 50)
        rec.set_time("sim_time", duration=i * 10.0)
        rec.log("/old/mesh", rr.Mesh3D.from_fields(vertex_colors=hull.vertex_colors(mesh, map_k, 190, 330)))
        rec.log("/old/map", rr.Tensor(map_k.astype(np.float32), dim_names=("row", "col")))
    return (time.perf_counter() - t0) / maps * 1e6


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=7.6)
    a = ap.parse_args()
    import rerun as rr
    from rerun.chunk import RrdReader

    from gcs.rerun_log import TelemetryLogger, open_recording

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "flight.rrd"
        logger = TelemetryLogger(open_recording("save", str(path)), save_path=path)
        t0 = time.perf_counter()
        for k, m in enumerate(synthetic_messages(a.hours)):
            logger.on_message(m)
            if k % 20000 == 0:
                logger.flush()
        t_log = time.perf_counter() - t0
        us_batched, us_with_flush = film_map_cost_us(logger)
        t1 = time.perf_counter()
        logger.close()
        t_close = time.perf_counter() - t1
        chunks = sum(1 for _ in RrdReader(str(path)).stream())
        size_mb = path.stat().st_size / 1e6
        scratch = rr.RecordingStream("bench")
        scratch.memory_recording()
        us_old = per_map_rr_log_us(scratch)
    print(f"full flight ({a.hours:g} h): {size_mb:.1f} MB, {chunks} chunks; logged in {t_log:.1f} s, "
          f"closed+compacted in {t_close:.1f} s")
    print(f"film map: {us_batched:.1f} us on arrival, {us_with_flush:.1f} us with its flush share; "
          f"rr.log per map {us_old:.0f} us (ratio {us_old / us_with_flush:.0f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
