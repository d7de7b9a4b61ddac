"""SITL speed bench: where the wall time of a lockstep flight goes, as ratios measured side by side in one run.

Every case flies the default scenario in lockstep (control 10 Hz) for the same simulated time, one after the
other on this machine, so the ratios are comparable even when the machine is busy:

  1. telemetry: in-process SITL with ``--gcs none``, with the default streams to a UDP port where a reader
     process drains every datagram, and with ENVELOPE_STATUS at 10 Hz on top
     (targets: default streams <= 1.25x ``--gcs none``, 10 Hz <= 1.5x);
  2. in-process vs the plant alone, replaying the same actuator commands (target <= 1.5x), with the frame
     split into plant, controllers and the rest (transport + glue);
  3. two processes over UDP (``airship-plant hil`` + the firmware) vs in-process (target <= 2.5x), as the
     scheduler places them and both pinned to one CPU (``taskset -c N`` on both commands).

Prints figures only; nothing here is a test. ``--full`` flies the whole ascent instead of ``--sim-s``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware_sim.app import Sitl, SitlConfig  # noqa: E402
from plant_proc import wait_for_port  # noqa: E402  (bench/, beside this script)

_ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
#: A reader process that drains every datagram sent to its port (a GCS that keeps up and does nothing).
_READER = ("import socket,sys\ns=socket.socket(socket.AF_INET,socket.SOCK_DGRAM)\n"
           "s.setsockopt(socket.SOL_SOCKET,socket.SO_RCVBUF,4<<20)\ns.bind(('127.0.0.1',0))\n"
           "print(s.getsockname()[1],flush=True)\nn=0\nwhile True:\n    n+=len(s.recv(65535))\n")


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


def _config(max_sim_s: float, until_done: bool, **kw) -> SitlConfig:
    return SitlConfig(until_done=until_done, max_sim_s=max_sim_s, control_rate_hz=10.0, manual=False, **kw)


def run_inproc(max_sim_s: float, until_done: bool, *, gcs_port: int | None = None, envelope_hz: float = 0.0,
               instrument: bool = False, record_actuators: bool = False):
    urls = [f"udpout:127.0.0.1:{gcs_port}"] if gcs_port else []
    sitl = Sitl(_config(max_sim_s, until_done, gcs_urls=urls))
    if envelope_hz:
        from mavlink_dialect import mavlink

        for g in sitl.ground:
            g.streams.set_interval(mavlink.MAVLINK_MSG_ID_ENVELOPE_STATUS, 1e6 / envelope_hz)
    timers, actuators = {}, []
    plant = sitl.plant.bridge.plant
    if instrument:
        timers = {"plant": Timer(), "controllers": Timer()}
        for name in ("step", "sensors", "film_temperature_map"):
            setattr(plant, name, timers["plant"].wrap(getattr(plant, name)))
        name = "step" if hasattr(sitl.vehicle, "step") else "control_tick"  # the control period's entry point
        setattr(sitl.vehicle, name, timers["controllers"].wrap(getattr(sitl.vehicle, name)))
    if record_actuators:
        step = plant.step

        def recorded(dt_s, act):
            actuators.append((dt_s, act))
            return step(dt_s, act)

        plant.step = recorded
    t0, c0 = time.perf_counter(), time.process_time()
    r = sitl.run()
    r.cpu_s = time.process_time() - c0  # CPU of this process: the figure a busy machine does not distort
    return r, time.perf_counter() - t0, timers, actuators


def plant_alone(actuators: list, film_every: int = 100) -> float:
    """Wall time of the plant by itself over the same commands: step, sensors, film map as the bridge calls them."""
    sitl = Sitl(_config(60.0, False))  # the plant exactly as the in-process SITL builds it, never flown
    p = sitl.plant.bridge.plant
    sitl.close()
    t0, c0 = time.perf_counter(), time.process_time()
    for k, (dt_s, act) in enumerate(actuators):
        p.sensors()
        if k % film_every == 0:
            p.film_temperature_map(rows=8, cols=12)
        p.step(dt_s, act)
    return time.perf_counter() - t0, time.process_time() - c0


def run_udp(max_sim_s: float, until_done: bool, cpu: int | None = None):
    """Two processes; with ``cpu`` both run on that one CPU (as ``taskset -c CPU`` would put them)."""
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    mask = os.sched_getaffinity(0)
    with tempfile.TemporaryDirectory() as tmp:
        port_file = Path(tmp) / "port"
        plant = subprocess.Popen([sys.executable, "-m", "plant", "hil", "udpin:127.0.0.1:0", "--port-file",
                                  str(port_file), "--idle-timeout-s", "2"], env=_ENV, cwd=tmp, preexec_fn=pin,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            port = wait_for_port(plant, port_file, 60)
            sitl = Sitl(_config(max_sim_s, until_done, hil_url=f"udpout:127.0.0.1:{port}"))
            if cpu is not None:
                os.sched_setaffinity(0, {cpu})
            t0, c0 = time.perf_counter(), time.process_time()
            children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            r = sitl.run()
            wall = time.perf_counter() - t0
            r.cpu_s = time.process_time() - c0
        finally:
            os.sched_setaffinity(0, mask)
            if plant.poll() is None:
                plant.terminate()
            try:
                plant.wait(timeout=10)
            except subprocess.TimeoutExpired:
                plant.kill()
                plant.wait()
    children1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    r.cpu_s += (children1.ru_utime - children0.ru_utime) + (children1.ru_stime - children0.ru_stime)  # + the plant
    return r, wall


def _reader():
    p = subprocess.Popen([sys.executable, "-c", _READER], stdout=subprocess.PIPE, text=True)
    return p, int(p.stdout.readline())


def _row(label: str, r, wall: float, base=None, target: str = "") -> None:
    """One case: wall and CPU (all processes of the case), each per frame and as a ratio to ``base`` (a row)."""
    frames = max(r.hil_stats["frames"], 1)
    ratio = f"{wall / base[0]:5.2f}x" if base else "1.00x"
    cpu_ratio = f"{r.cpu_s / base[1]:5.2f}x" if base else "1.00x"
    print(f"  {label:<40} wall {wall:6.2f} s {wall / frames * 1e6:6.1f} us/frame {ratio:>6}   "
          f"CPU {r.cpu_s:6.2f} s {r.cpu_s / frames * 1e6:6.1f} us/frame {cpu_ratio:>6}  {target}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-s", type=float, default=3600.0, help="simulated time of every case (default 1 h)")
    ap.add_argument("--full", action="store_true", help="the whole ascent (until HOLD settles) in every case")
    ap.add_argument("--skip-udp", action="store_true")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each telemetry case, interleaved (default 3)")
    a = ap.parse_args(argv)
    until_done = a.full
    sim = 12 * 3600.0 if a.full else a.sim_s
    load = os.getloadavg()
    print(f"sitl_bench: default scenario, lockstep, control 10 Hz, {'full ascent' if a.full else f'{sim:g} s sim'}, "
          f"{os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")

    print("telemetry (in-process SITL); ratios to --gcs none:")
    r0, w0, _, acts = run_inproc(sim, until_done, record_actuators=True)
    base = (w0, r0.cpu_s)
    _row("--gcs none", r0, w0)
    reader, port = _reader()
    walls = {"none": [w0], "streams": [], "envelope": []}
    try:
        r1, w1, _, _ = run_inproc(sim, until_done, gcs_port=port)
        walls["streams"].append(w1)
        _row("default streams, a reader drains them", r1, w1, base, "target <= 1.25x")
        r2, w2, _, _ = run_inproc(sim, until_done, gcs_port=port, envelope_hz=10.0)
        walls["envelope"].append(w2)
        _row("default + ENVELOPE_STATUS 10 Hz, reader", r2, w2, base, "target <= 1.50x")
        for _ in range(a.repeat - 1):  # the three cases again, interleaved: a busy VM moves single runs by 15 %
            walls["none"].append(run_inproc(sim, until_done)[1])
            walls["streams"].append(run_inproc(sim, until_done, gcs_port=port)[1])
            walls["envelope"].append(run_inproc(sim, until_done, gcs_port=port, envelope_hz=10.0)[1])
    finally:
        reader.kill()
        reader.wait()
    if a.repeat > 1:
        med = {k: statistics.median(v) for k, v in walls.items()}
        per = {k: [x / n for x, n in zip(v, walls["none"])] for k, v in walls.items() if k != "none"}
        print(f"  over {a.repeat} interleaved runs, medians: --gcs none {med['none']:.2f} s; default streams "
              f"{med['streams'] / med['none']:.2f}x (runs {min(per['streams']):.2f}-{max(per['streams']):.2f}x); "
              f"ENVELOPE_STATUS 10 Hz {med['envelope'] / med['none']:.2f}x "
              f"(runs {min(per['envelope']):.2f}-{max(per['envelope']):.2f}x)")

    print("in-process vs the plant alone (same actuator commands); ratios to the plant alone:")
    wp, cp = plant_alone(acts)
    frames = max(r0.hil_stats["frames"], 1)
    print(f"  {'plant alone':<40} wall {wp:6.2f} s {wp / frames * 1e6:6.1f} us/frame  1.00x   "
          f"CPU {cp:6.2f} s {cp / frames * 1e6:6.1f} us/frame  1.00x")
    _row("in-process SITL, --gcs none", r0, w0, (wp, cp), "target <= 1.50x")
    rs, ws, t, _ = run_inproc(sim, until_done, instrument=True)
    n = max(rs.hil_stats["frames"], 1)
    per = {k: v.s / n * 1e6 for k, v in t.items()}
    total = ws / n * 1e6
    print(f"  split (instrumented run): plant {per['plant']:.1f} us, controllers {per['controllers']:.1f} us, "
          f"transport+glue {total - per['plant'] - per['controllers']:.1f} us, total {total:.1f} us a frame")

    if not a.skip_udp:
        print("two processes over UDP vs in-process; ratios to in-process --gcs none:")
        ru, wu = run_udp(sim, until_done)
        _row("in-process, --gcs none", r0, w0)
        _row("two processes, UDP lockstep (CPU: both)", ru, wu, base, "target <= 2.50x")
        print(f"    frames {ru.hil_stats['frames']} lost {ru.hil_stats['lost']} duplicates {ru.hil_stats['duplicates']}")
        # Lockstep alternates strictly, so one CPU loses no parallelism and can save a cross-CPU wake-up per
        # message (the costly part on a virtual machine whose idle CPUs halt).
        cpu = min(os.sched_getaffinity(0))
        rp, wp = run_udp(sim, until_done, cpu=cpu)
        _row(f"two processes, both on CPU {cpu} (taskset)", rp, wp, base, "target <= 2.50x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
