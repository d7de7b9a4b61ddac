"""Where two-process HIL time goes: the transport's own work, and the operating system's wake-ups.

Three lockstep flights of the default scenario (control 10 Hz, 0.1 s frames, ``--gcs none``), one after the
other on this machine:

  1. in-process: plant and firmware in one process over ``inproc:`` (message objects, nothing serialised);
  2. one process, both ends over UDP loopback: the same loop, but every frame is encoded, sent, received and
     decoded through real sockets. Each end reads a datagram the other has already sent, so nothing ever
     waits: the difference to (1) is the transport's own cost (codec, system calls, glue);
  3. two processes over UDP (``airship-plant hil`` + the firmware), optionally both pinned to one CPU
     (``--pinned``): the difference to (2) is the cost of waking the other process on every frame.

Prints µs a frame (wall and CPU) and ratios to (1). Figures only; nothing here is a test.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from firmware_sim.app import Sitl, SitlConfig  # noqa: E402
from mavlink_dialect.transport import open_link  # noqa: E402
from plant_proc import wait_for_port  # noqa: E402  (bench/, beside this script)

_ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def _config(sim_s: float, **kw) -> SitlConfig:
    return SitlConfig(until_done=False, max_sim_s=sim_s, control_rate_hz=10.0, manual=False, **kw)


def inproc(sim_s: float):
    sitl = Sitl(_config(sim_s))
    t0, c0 = time.perf_counter(), time.process_time()
    r = sitl.run()
    return r.hil_stats["frames"], time.perf_counter() - t0, time.process_time() - c0


def one_process_udp(sim_s: float):
    """Both ends in this process over UDP loopback, served alternately (nothing waits)."""
    from plant import load_scenario
    from plant.hil import bridge_for_scenario

    plant_link = open_link("udpin:127.0.0.1:0", source_system=1, source_component=200)
    sitl = Sitl(_config(sim_s, hil_url=f"udpout:127.0.0.1:{plant_link.address[1]}"))
    bridge = bridge_for_scenario(load_scenario(None), plant_link)
    hil, fw_recv, plant_recv = sitl.hil, sitl.link.recv, plant_link.recv
    try:
        hil.send_heartbeat()
        bridge.handle(plant_recv(1.0))  # the firmware spoke: frame 0 goes out
        t0, c0 = time.perf_counter(), time.process_time()
        while not sitl.stop:
            hil.handle(fw_recv(1.0, 1))  # the frame -> control -> the answer
            if sitl.stop:
                break
            bridge.handle(plant_recv(1.0, 1))  # the answer -> plant step -> the next frame
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        sitl.close()
        plant_link.close()
    return hil.stats["frames"], wall, cpu


def two_processes(sim_s: float, cpu: int | None = None):
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    with tempfile.TemporaryDirectory() as tmp:
        port_file = Path(tmp) / "port"
        plant = subprocess.Popen([sys.executable, "-m", "plant", "hil", "udpin:127.0.0.1:0", "--port-file",
                                  str(port_file), "--idle-timeout-s", "1"], env=_ENV, cwd=tmp, preexec_fn=pin,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        mask = os.sched_getaffinity(0)
        try:
            port = wait_for_port(plant, port_file, 60)
            sitl = Sitl(_config(sim_s, hil_url=f"udpout:127.0.0.1:{port}"))
            if cpu is not None:
                os.sched_setaffinity(0, {cpu})
            ch0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0, c0 = time.perf_counter(), time.process_time()
            r = sitl.run()
            wall, used = time.perf_counter() - t0, time.process_time() - c0
        finally:
            os.sched_setaffinity(0, mask)
            plant.wait(timeout=30)
    ch1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the plant's CPU, start-up included
    used += (ch1.ru_utime - ch0.ru_utime) + (ch1.ru_stime - ch0.ru_stime)
    return r.hil_stats["frames"], wall, used


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-s", type=float, default=1800.0, help="simulated time of every case (default 30 min)")
    ap.add_argument("--pinned", action="store_true", help="also fly the two processes pinned to one CPU")
    a = ap.parse_args(argv)
    load = os.getloadavg()
    print(f"hil_transport_bench: default scenario, lockstep, control 10 Hz, {a.sim_s:g} s sim, {os.cpu_count()} CPUs, "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    cases = [("in-process (objects)", inproc), ("one process, both ends over UDP", one_process_udp),
             ("two processes over UDP (CPU: both)", two_processes)]
    if a.pinned:
        cpu = min(os.sched_getaffinity(0))
        cases.append((f"two processes, both on CPU {cpu}", lambda s: two_processes(s, cpu)))
    base = None
    for label, fn in cases:
        frames, wall, cpu_s = fn(a.sim_s)
        w, c = wall / frames * 1e6, cpu_s / frames * 1e6
        base = base or (w, c)
        print(f"  {label:<38} wall {w:6.1f} us/frame {w / base[0]:5.2f}x (+{w - base[0]:5.1f})   "
              f"CPU {c:6.1f} us/frame {c / base[1]:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
