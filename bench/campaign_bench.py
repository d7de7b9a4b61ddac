"""Campaign throughput bench: what a flight costs on Dask against the SITL alone.

Prints, measured side by side in one run (figures only; nothing here is a test):
  1. ``airship-sitl --lockstep --gcs none`` alone: the flight's own wall time (its summary's wall_s)
     and the process wall time (interpreter start included, what a shell loop pays);
  2. the same flight as campaign tasks on a 1-worker LocalCluster: wall per flight, flights per hour
     per core, and the overhead per flight against (1) (target <= 5 %);
  3. the same flights on 2 workers: the scaling 1 -> 2 workers (target >= 1.8x on 2 idle cores);
  4. the scheduler's overhead per task (no-op tasks, 2 workers), and what Dask's statistical profiler
     (on by default, off in campaign clusters) would cost per flight;
  5. a convergence check of the coarser membrane grids and longer thermal steps a campaign may choose
     (``[overrides]`` "membrane.rows"/"membrane.cols"/"membrane.thermal_step_s"): how far each moves the
     outcomes from the default 24 x 48 / 5 s grid, and what it saves. The default stays the default.

Flights: the default ascent to the end of the mission; ``--quick`` flies one simulated hour instead.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from campaign.runner import run_campaign  # noqa: E402
from campaign.spec import campaign_from_dict  # noqa: E402
from firmware_sim.flight import run_flight  # noqa: E402

GRIDS = ((24, 48, 5.0), (12, 24, 5.0), (8, 16, 5.0), (24, 48, 15.0), (12, 24, 15.0))
OUTCOMES = ("time_to_ceiling_s", "dp_min_pa", "dp_max_pa", "thrust_max_n", "air_exhausted_kg", "gas_superheat_max_k")


def cli_flight(max_sim_s: float | None) -> tuple[float, float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s.json"
        cmd = [sys.executable, "-m", "firmware_sim", "--lockstep", "--gcs", "none", "--param-file", "none",
               "--until-done", "--summary", str(out)]
        if max_sim_s is not None:
            cmd += ["--max-sim-s", str(max_sim_s)]
        from firmware_sim.cli import build_parser

        if "--auto" in {o for a in build_parser()._actions for o in a.option_strings}:
            cmd.append("--auto")  # the CLI boots disarmed: start the mission at t = 0 as a campaign does
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=tmp, capture_output=True)
        wall = time.perf_counter() - t0
        s = json.loads(out.read_text())
    return wall, s["wall_s"], s


def campaign_wall(client, flights: int, max_sim_s: float | None) -> float:
    raw = {"name": "bench", "samples": flights, "sampler": "random", "seed": 1, "track_period_s": 60.0,
           "max_sim_s": max_sim_s or 43200.0}
    spec = campaign_from_dict(raw, "bench")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        stats = run_campaign(spec, Path(tmp), client=client, progress=False)
        wall = time.perf_counter() - t0
    assert stats.flown == flights and stats.errors == 0, stats
    return wall


def _noop(i: int) -> int:
    return i


def scheduler_overhead(client, tasks: int = 400) -> float:
    client.gather(client.map(_noop, range(20), pure=False))  # warm
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(tasks), pure=False))
    return (time.perf_counter() - t0) / tasks


def convergence(max_sim_s: float | None) -> None:
    print("\nconvergence of the membrane grid / thermal step (nominal flight, firmware view):")
    ref = None
    print(f"  {'grid':>12} {'wall s':>7} " + " ".join(f"{o:>20}" for o in OUTCOMES))
    for rows, cols, step in GRIDS:
        ov = {"membrane.rows": rows, "membrane.cols": cols, "membrane.thermal_step_s": step}
        t0 = time.perf_counter()
        s = run_flight(None, None, 0, overrides=ov, max_sim_s=max_sim_s or 43200.0, track_period_s=60.0)
        wall = time.perf_counter() - t0
        vals = {o: getattr(s, o) for o in OUTCOMES}
        if ref is None:
            ref, ref_wall = vals, wall
            cells = " ".join(f"{v:>20.4f}" if v is not None else f"{'n/a':>20}" for v in vals.values())
        else:
            cells = " ".join(f"{(v - ref[o]):>+20.4f}" if v is not None and ref[o] is not None else f"{'n/a':>20}"
                             for o, v in vals.items())
        label = f"{rows}x{cols}/{step:g}s"
        print(f"  {label:>12} {wall:>7.2f} {cells}   (x{ref_wall / wall:.2f} faster)" if ref is not vals else
              f"  {label:>12} {wall:>7.2f} {cells}   (reference; rows below are differences)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fly one simulated hour instead of the full ascent")
    ap.add_argument("--flights", type=int, default=4, help="flights per campaign measurement (default 4)")
    ap.add_argument("--no-convergence", action="store_true")
    args = ap.parse_args()
    max_sim_s = 3600.0 if args.quick else None
    from distributed import Client

    from campaign.runner import local_cluster

    print(f"campaign bench: {'one simulated hour' if args.quick else 'default ascent to HOLD'} per flight, "
          f"{args.flights} flights per campaign, {os.cpu_count()} cores")
    cli = [cli_flight(max_sim_s) for _ in range(2)]
    cli_proc = min(c[0] for c in cli)
    cli_flight_s = min(c[1] for c in cli)
    print(f"  airship-sitl --lockstep --gcs none: flight {cli_flight_s:.2f} s, process {cli_proc:.2f} s "
          f"(sim {cli[0][2].get('real_time_factor', 0) * cli_flight_s:.0f} s)")
    walls = {}
    for n in (1, 2):
        with local_cluster(n) as cluster, Client(cluster) as client:
            client.run(lambda: __import__("campaign.task"))  # imports are paid once per worker, as in a campaign
            walls[n] = campaign_wall(client, args.flights, max_sim_s)
            if n == 2:
                per_task = scheduler_overhead(client)
    import dask

    with dask.config.set({"distributed.worker.profile.enabled": True}):  # Dask's default, for comparison
        with local_cluster(1) as cluster, Client(cluster) as client:
            client.run(lambda: __import__("campaign.task"))
            walls["profiled"] = campaign_wall(client, args.flights, max_sim_s)
    per_flight = walls[1] / args.flights
    print(f"  campaign, 1 worker: {per_flight:.2f} s per flight -> {3600 / per_flight:.0f} flights/hour/core; "
          f"overhead per flight {100 * (per_flight / cli_flight_s - 1):+.1f} % vs the SITL's own flight time, "
          f"{100 * (per_flight / cli_proc - 1):+.1f} % vs the airship-sitl process (target <= 5 %)")
    print(f"  campaign, 2 workers: {walls[2] / args.flights:.2f} s per flight; scaling 1 -> 2 workers "
          f"x{walls[1] / walls[2]:.2f} (target >= 1.8 on 2 idle cores)")
    print(f"  scheduler overhead: {per_task * 1e3:.2f} ms per task (no-op tasks, 2 workers)")
    print(f"  with Dask's statistical profiler on (its default): {walls['profiled'] / args.flights:.2f} s per flight, "
          f"x{walls['profiled'] / walls[1]:.2f} the campaign's (profiler off)")
    if not args.no_convergence:
        convergence(max_sim_s)
    return 0


if __name__ == "__main__":
    sys.exit(main())
