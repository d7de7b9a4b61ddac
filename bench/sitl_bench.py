"""SITL speed bench: the full default ascent, control 10 Hz, 24x48 grid.

Two setups, each to the end of the mission (HOLD settled at 20 km):
  1. in-process lockstep (target < 20 s wall, real-time factor >= 1,400);
  2. two processes over UDP in lockstep (``airship-plant hil udpin:...`` + the firmware; target < 60 s, RTF >= 480).
Then the split of the step cost between plant, controllers and transport, from a
shorter instrumented in-process run (timers around Plant.step/sensors/film map and
Vehicle.step; the rest of the frame is transport + glue: message objects,
link hand-over, HIL parsing, scheduler, summary). For UDP the plant's share is
taken from the in-process figure (same code) and the rest of the frame is transport.

Prints figures only; nothing here is a test. ``--quick`` flies one simulated hour.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware_sim.app import Sitl, SitlConfig  # noqa: E402


class Timer:
    def __init__(self):
        self.s = 0.0
        self.n = 0

    def wrap(self, fn):
        pc = time.perf_counter

        def timed(*a, **k):
            t0 = pc()
            try:
                return fn(*a, **k)
            finally:
                self.s += pc() - t0
                self.n += 1

        return timed


def run_inproc(max_sim_s: float, until_done: bool, instrument: bool):
    sitl = Sitl(SitlConfig(until_done=until_done, max_sim_s=max_sim_s, control_rate_hz=10.0))
    timers = {}
    if instrument:
        plant = sitl.plant.bridge.plant
        timers = {"plant": Timer(), "controllers": Timer()}
        for name in ("step", "sensors", "film_temperature_map"):
            setattr(plant, name, timers["plant"].wrap(getattr(plant, name)))
        sitl.vehicle.step = timers["controllers"].wrap(sitl.vehicle.step)
    t0 = time.perf_counter()
    r = sitl.run()
    return r, time.perf_counter() - t0, timers


def run_udp(max_sim_s: float, until_done: bool):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    with tempfile.TemporaryDirectory() as tmp:
        port_file = Path(tmp) / "port"
        plant = subprocess.Popen([sys.executable, "-m", "plant", "hil", "udpin:127.0.0.1:0", "--port-file",
                                  str(port_file), "--idle-timeout-s", "2"], env=env, cwd=tmp,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            t_end = time.monotonic() + 60
            while not (port_file.exists() and port_file.read_text().strip()):
                if plant.poll() is not None or time.monotonic() > t_end:
                    raise SystemExit(f"plant did not start: {plant.stderr.read()}")
                time.sleep(0.05)
            port = int(port_file.read_text())
            sitl = Sitl(SitlConfig(hil_url=f"udpout:127.0.0.1:{port}", until_done=until_done, max_sim_s=max_sim_s,
                                   control_rate_hz=10.0))
            ctl = Timer()
            sitl.vehicle.step = ctl.wrap(sitl.vehicle.step)
            t0 = time.perf_counter()
            r = sitl.run()
            wall = time.perf_counter() - t0
        finally:
            if plant.poll() is None:
                plant.terminate()
            try:
                plant.wait(timeout=10)
            except subprocess.TimeoutExpired:
                plant.kill()
                plant.wait()
    return r, wall, ctl


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one simulated hour instead of the full ascent")
    ap.add_argument("--split-sim-s", type=float, default=3600.0, help="simulated time of the instrumented run")
    ap.add_argument("--skip-udp", action="store_true")
    a = ap.parse_args(argv)
    until_done = not a.quick
    max_sim = 3600.0 if a.quick else 12 * 3600.0
    load = os.getloadavg()
    print(f"sitl_bench: default scenario, control 10 Hz, 24x48 grid, {os.cpu_count()} CPUs, "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")

    r, wall, _ = run_inproc(max_sim, until_done, instrument=False)
    frames = r.hil_stats["frames"]
    print(f"in-process lockstep : {r.sim_s:8.0f} s sim in {wall:6.1f} s wall, RTF {r.sim_s / wall:6.0f}, "
          f"{wall / frames * 1e6:6.1f} us/frame, mission {'done' if r.mission_done else 'not done'} "
          f"(target < 20 s, RTF >= 1400)")

    rs, wall_s, t = run_inproc(a.split_sim_s, False, instrument=True)
    n = rs.hil_stats["frames"]
    per = {k: v.s / n * 1e6 for k, v in t.items()}
    total = wall_s / n * 1e6
    glue = total - per["plant"] - per["controllers"]
    print(f"  split ({rs.sim_s:.0f} s sim, instrumented): plant {per['plant']:.1f} us, controllers "
          f"{per['controllers']:.1f} us, transport+glue {glue:.1f} us, total {total:.1f} us per 0.1 s step")

    if not a.skip_udp:
        ru, wall_u, ctl = run_udp(max_sim, until_done)
        nu = ru.hil_stats["frames"]
        tot_u = wall_u / nu * 1e6
        c_u = ctl.s / nu * 1e6
        print(f"two-process UDP     : {ru.sim_s:8.0f} s sim in {wall_u:6.1f} s wall, RTF {ru.sim_s / wall_u:6.0f}, "
              f"{tot_u:6.1f} us/frame, mission {'done' if ru.mission_done else 'not done'} (target < 60 s, RTF >= 480)")
        print(f"  split: plant ~{per['plant']:.1f} us (in-process figure), controllers {c_u:.1f} us, "
              f"transport (pack, sockets, parse, both processes' loops) {tot_u - per['plant'] - c_u:.1f} us per step; "
              f"frames lost {ru.hil_stats['lost']} duplicates {ru.hil_stats['duplicates']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
