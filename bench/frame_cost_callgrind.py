"""Instructions per frame of the in-process lockstep SITL, counted by valgrind (independent of machine load).

Flies the default scenario in process (``--gcs none``, automatic takeoff, control 10 Hz, 0.1 s frames) twice
under ``valgrind --tool=callgrind``: once for the warm-up frames only, once for warm-up + N frames. The
difference of the two instruction totals divided by N is the cost of one frame after warm-up; start-up,
imports and construction cancel out. ``--root`` measures another checkout of the code (e.g. a
``git worktree`` of an older commit) with the same interpreter, side by side with this one::

    python bench/frame_cost_callgrind.py --root /tmp/base --root .

``--case`` picks what the flight streams (repeatable, each measured side by side, ratios to the first row):
``none`` (``--gcs none``), ``streams`` (the default streams to a UDP port where a reader process drains every
datagram) and ``envelope10`` (the same plus ENVELOPE_STATUS at 10 Hz). The reader runs outside valgrind;
callgrind counts user-space instructions only, so the kernel's share of a ``sendto`` (the loopback delivery
and the reader's wake-up) is not in these figures: ``--wall`` shows it, noisily.

``--profile`` keeps the callgrind output of both runs (their difference is the frames) for ``callgrind_annotate``. Prints figures only.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


#: A reader process that drains every datagram sent to its port (a GCS that keeps up and does nothing).
_READER = ("import socket\ns=socket.socket(socket.AF_INET,socket.SOCK_DGRAM)\n"
           "s.setsockopt(socket.SOL_SOCKET,socket.SO_RCVBUF,4<<20)\ns.bind(('127.0.0.1',0))\n"
           "print(s.getsockname()[1],flush=True)\nwhile True:\n    s.recv(65535)\n")
CASES = ("none", "streams", "envelope10")


def _child(frames: int, gcs_port: int = 0, envelope_hz: float = 0.0) -> None:
    """The measured flight: ``frames`` control frames of the default scenario, nothing printed on the way."""
    from firmware_sim.app import Sitl, SitlConfig

    urls = [f"udpout:127.0.0.1:{gcs_port}"] if gcs_port else []
    cfg = SitlConfig(until_done=False, max_sim_s=frames * 0.1, control_rate_hz=10.0, manual=False, gcs_urls=urls)
    sitl = Sitl(cfg)
    if envelope_hz:
        from mavlink_dialect import mavlink

        for g in sitl.ground:
            g.streams.set_interval(mavlink.MAVLINK_MSG_ID_ENVELOPE_STATUS, 1e6 / envelope_hz)
    t0 = time.perf_counter()
    r = sitl.run()
    wall = time.perf_counter() - t0
    import firmware_sim

    print(f"frames={r.hil_stats['frames']} wall_s={wall:.6f} code={Path(firmware_sim.__file__).parents[1]}")


def _env(root: Path) -> dict:
    """The child's environment: ``root`` first on the path, fixed hashing, and one BLAS thread (idle BLAS
    worker threads spin for a time that depends on the machine's load, which callgrind would count)."""
    return {**os.environ, "PYTHONPATH": str(root), "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1"}


def _case_args(case: str, port: int) -> list[str]:
    if case == "none":
        return []
    return ["--gcs-port", str(port)] + (["--envelope-hz", "10"] if case == "envelope10" else [])


def _instructions(root: Path, frames: int, out: Path, case_args: list[str]) -> tuple[int, int]:
    """Total instructions (Ir) of one child run under callgrind, and the frames it flew."""
    env = _env(root)
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable, __file__,
           "--child", str(frames), *case_args]
    p = subprocess.run(cmd, env=env, cwd=tempfile.gettempdir(), capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"child failed ({p.returncode}): {p.stderr.strip().splitlines()[-1:]}")
    m = re.search(r"Collected : (\d+)", p.stderr)
    got = re.search(r"frames=(\d+) .*code=(\S+)", p.stdout)
    if not m or not got:
        raise SystemExit(f"no instruction count in valgrind output: {p.stderr[-300:]}")
    if Path(got.group(2)).resolve() != root.resolve():
        raise SystemExit(f"child imported {got.group(2)}, not {root}: check PYTHONPATH / editable install")
    return int(m.group(1)), int(got.group(1))


def _wall_us(root: Path, frames: int, case_args: list[str]) -> float:
    """Wall µs per frame of a plain run (no valgrind): noisy on a busy machine, for orientation only."""
    env = _env(root)
    p = subprocess.run([sys.executable, __file__, "--child", str(frames), *case_args], env=env,
                       cwd=tempfile.gettempdir(),
                       capture_output=True, text=True, check=True)
    got = re.search(r"frames=(\d+) wall_s=(\S+)", p.stdout)
    return float(got.group(2)) / int(got.group(1)) * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--root", type=Path, action="append", help="checkout to measure (repeatable; default: this one)")
    ap.add_argument("--warmup", type=int, default=600, help="frames before the measured ones (default 600 = 60 s)")
    ap.add_argument("--frames", type=int, default=3000, help="measured frames (default 3000 = 300 s sim)")
    ap.add_argument("--profile", type=Path, help="keep the longer run's callgrind.out files in this folder")
    ap.add_argument("--wall", action="store_true", help="also time a plain run of warm-up + N frames")
    ap.add_argument("--case", choices=CASES, action="append", help="what the flight streams (repeatable; default none)")
    ap.add_argument("--gcs-port", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--envelope-hz", type=float, default=0.0, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child is not None:
        _child(a.child, a.gcs_port, a.envelope_hz)
        return 0
    roots = a.root or [ROOT]
    cases = a.case or ["none"]
    print(f"frame_cost_callgrind: default scenario, in-process lockstep, 0.1 s frames, "
          f"warm-up {a.warmup}, measured {a.frames}; load average {os.getloadavg()[0]:.2f}")
    first = None
    reader = subprocess.Popen([sys.executable, "-c", _READER], stdout=subprocess.PIPE, text=True)
    try:
        port = int(reader.stdout.readline())
        with tempfile.TemporaryDirectory() as tmp:
            for k, root in enumerate(roots):
                for case in cases:
                    args = _case_args(case, port)
                    keep = Path(a.profile or tmp)
                    keep.mkdir(parents=True, exist_ok=True)
                    name = f"callgrind.{k}.{root.resolve().name}.{case}"
                    _wall_us(root, 1, args)  # writes the bytecode caches, so that neither measured run compiles
                    i0, f0 = _instructions(root, a.warmup, keep / f"{name}.warm.out", args)
                    i1, f1 = _instructions(root, a.warmup + a.frames, keep / f"{name}.out", args)
                    per = (i1 - i0) / max(f1 - f0, 1)
                    first = first or per
                    wall = f"  wall {_wall_us(root, a.warmup + a.frames, args):7.1f} us/frame" if a.wall else ""
                    print(f"  {str(root):<28} {case:<11} {per / 1e3:8.1f} k instructions/frame  {per / first:5.3f}x{wall}",
                          flush=True)
    finally:
        reader.kill()
        reader.wait()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
