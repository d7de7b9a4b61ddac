"""Instructions per frame of two-process HIL over UDP, each side counted by valgrind (independent of load).

``airship-plant hil udpin:127.0.0.1:0`` and the firmware (``hil_url=udpout:...``, ``--gcs none``, automatic
takeoff, control 10 Hz, 0.1 s frames) each run under ``valgrind --tool=callgrind``, twice: for the warm-up
frames only and for warm-up + N frames. The difference of the instruction totals divided by N is the cost of
one frame on each side after warm-up; start-up, imports and construction cancel out. The in-process figure of
``frame_cost_callgrind.py`` is the reference (the same flight without the transport). ``--root`` measures
another checkout (e.g. a ``git worktree`` of an older commit) side by side with this one::

    python bench/hil_udp_callgrind.py --root /tmp/base --root .

Prints figures only.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
from plant_proc import wait_for_port  # noqa: E402  (bench/, beside this script)
_FW = re.compile(r"frames=(\d+) code=(\S+)")
_IR = re.compile(r"Collected : (\d+)")


def _firmware_child(frames: int, port: int) -> None:
    from firmware_sim.app import Sitl, SitlConfig

    cfg = SitlConfig(until_done=False, max_sim_s=frames * 0.1, control_rate_hz=10.0, manual=False,
                     hil_url=f"udpout:127.0.0.1:{port}", hil_timeout_s=600.0)
    r = Sitl(cfg).run()
    import firmware_sim

    print(f"frames={r.hil_stats['frames']} code={Path(firmware_sim.__file__).parents[1]}", flush=True)


def _env(root: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(root), "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1",
            "OMP_NUM_THREADS": "1"}


def _valgrind(out: Path) -> list[str]:
    return ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}"]


def _pair(root: Path, frames: int, tmp: Path, tool: bool = True) -> tuple[int, int, int]:
    """One flight of ``frames`` frames: (plant instructions, firmware instructions, frames flown)."""
    env = _env(root)
    port_file = tmp / "port"
    port_file.unlink(missing_ok=True)
    # --duration-s ends the plant on sim time; the generous resend and idle times keep valgrind's slowness
    # from causing re-sends (they would be counted as frame cost).
    plant_cmd = [sys.executable, "-m", "plant", "hil", "udpin:127.0.0.1:0", "--port-file", str(port_file),
                 "--duration-s", f"{frames * 0.1:.1f}", "--resend-s", "60", "--idle-timeout-s", "60",
                 "--wait-timeout-s", "300"]
    plant = subprocess.Popen((_valgrind(tmp / "plant.out") if tool else []) + plant_cmd, env=env, cwd=tmp,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        port = wait_for_port(plant, port_file, 300, poll_s=0.1)
        fw = subprocess.run((_valgrind(tmp / "fw.out") if tool else []) + [sys.executable, __file__, "--child",
                            str(frames), "--port", str(port)], env=env, cwd=tmp, capture_output=True, text=True)
        plant_err = plant.communicate(timeout=600)[1]
    finally:
        if plant.poll() is None:
            plant.kill()
            plant.wait()
    got = _FW.search(fw.stdout)
    if fw.returncode != 0 or not got:
        raise SystemExit(f"firmware failed ({fw.returncode}): {fw.stderr.strip().splitlines()[-1:]}")
    if Path(got.group(2)).resolve() != root.resolve():
        raise SystemExit(f"child imported {got.group(2)}, not {root}: check PYTHONPATH / editable install")
    if not tool:
        return 0, 0, int(got.group(1))
    ip, ifw = _IR.search(plant_err), _IR.search(fw.stderr)
    if not ip or not ifw:
        raise SystemExit(f"no instruction count in valgrind output: {plant_err[-300:]}")
    return int(ip.group(1)), int(ifw.group(1)), int(got.group(1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--port", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--root", type=Path, action="append", help="checkout to measure (repeatable; default: this one)")
    ap.add_argument("--warmup", type=int, default=300, help="frames before the measured ones (default 300 = 30 s)")
    ap.add_argument("--frames", type=int, default=1500, help="measured frames (default 1500 = 150 s sim)")
    a = ap.parse_args(argv)
    if a.child is not None:
        _firmware_child(a.child, a.port)
        return 0
    roots = a.root or [ROOT]
    print(f"hil_udp_callgrind: default scenario, two processes over UDP lockstep, --gcs none, 0.1 s frames, "
          f"warm-up {a.warmup}, measured {a.frames}; load average {os.getloadavg()[0]:.2f}")
    first = None
    with tempfile.TemporaryDirectory() as tmp:
        for root in roots:
            _pair(root, 2, Path(tmp), tool=False)  # writes the bytecode caches, so that no measured run compiles
            p0, f0, n0 = _pair(root, a.warmup, Path(tmp))
            p1, f1, n1 = _pair(root, a.warmup + a.frames, Path(tmp))
            n = max(n1 - n0, 1)
            plant, fw = (p1 - p0) / n, (f1 - f0) / n
            first = first or plant + fw
            print(f"  {str(root):<28} plant {plant / 1e3:7.1f} k  firmware {fw / 1e3:7.1f} k  "
                  f"both {(plant + fw) / 1e3:7.1f} k instructions/frame  {(plant + fw) / first:5.3f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
