"""Flood bench: the SITL's control rate and command answers while a ground link is flooded.

Starts ``airship-sitl --speedup 1 --auto`` (real time, 10 Hz control) with a ground link to
this process; floods its socket with HEARTBEATs (10 frames per datagram, paced in 1 ms bursts)
at each RATE msg/s for SECONDS while sending one GET_MESSAGE_INTERVAL command every 0.5 s, and
prints, side by side per rate: commands answered, median/max ACK delay, vehicle heartbeats
received, the SITL's real-time factor and loop overruns (missed control ticks), and how
much the vehicle dropped (``rx_dropped`` is not visible from outside: the kernel drops the
rest of a flood).

    python bench/flood_bench.py [--rates 0 20000 50000] [--seconds 10]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mavlink_dialect import mavlink  # noqa: E402


def _flood(sock, peer, rate, stop: threading.Event) -> int:
    mav = mavlink.MAVLink(None, 250, 1)
    hb = b"".join(bytes(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)) for _ in range(10))
    per_ms = rate / 1000.0 / 10.0
    sent, debt = 0, 0.0
    t_next = time.perf_counter()
    while not stop.is_set():
        debt += per_ms
        while debt >= 1.0:
            try:
                sock.sendto(hb, peer)
                sent += 10
            except (BlockingIOError, OSError):
                pass
            debt -= 1.0
        t_next += 0.001
        delay = t_next - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
    return sent


def one_rate(rate: int, seconds: float) -> dict:
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(0.05)
    mav = mavlink.MAVLink(None, 255, 190)
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "s.json"
        proc = subprocess.Popen([sys.executable, "-m", "firmware_sim", "--speedup", "1", "--auto", "--param-file",
                                 "none", "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}",
                                 "--max-sim-s", str(seconds + 8), "--summary", str(summary)],
                                cwd=tmp, env={**os.environ, "PYTHONPATH": str(ROOT)},
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        peer = None
        t_end = time.monotonic() + 60
        while peer is None and time.monotonic() < t_end:
            try:
                _, peer = gcs.recvfrom(65535)
            except socket.timeout:
                pass
        stop = threading.Event()
        flood = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        flood.setblocking(False)
        result: dict = {}
        th = threading.Thread(target=lambda: result.setdefault("sent", _flood(flood, peer, rate, stop)), daemon=True)
        if rate:
            th.start()
        pending: dict[int, float] = {}
        delays, heartbeats, n_cmd = [], 0, 0
        t0 = time.monotonic()
        next_cmd = t0 + 1.0
        while time.monotonic() < t0 + seconds:
            now = time.monotonic()
            if now >= next_cmd:
                next_cmd += 0.5
                conf = n_cmd % 256
                n_cmd += 1
                pending[n_cmd] = now
                # GET_MESSAGE_INTERVAL of id 1000 + n: the MESSAGE_INTERVAL reply names the request it answers
                gcs.sendto(bytes(mav.command_long_encode(1, 1, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, conf,
                                                         1000 + n_cmd, 0, 0, 0, 0, 0, 0).pack(mav)), peer)
            try:
                data, _ = gcs.recvfrom(65535)
            except socket.timeout:
                continue
            for m in rx.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT":
                    heartbeats += 1
                elif m.get_type() == "MESSAGE_INTERVAL" and m.message_id - 1000 in pending:
                    delays.append(time.monotonic() - pending.pop(m.message_id - 1000))
        stop.set()
        if rate:
            th.join(5)
        proc.wait(120)
        s = json.loads(summary.read_text()) if summary.exists() else {}
        flood.close()
    gcs.close()
    return {"rate": rate, "sent": result.get("sent", 0), "commands": n_cmd, "answered": len(delays),
            "ack_median_ms": 1000 * statistics.median(delays) if delays else None,
            "ack_max_ms": 1000 * max(delays) if delays else None, "heartbeats": heartbeats,
            "rtf": s.get("real_time_factor"), "overruns": s.get("loop_overruns")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", type=int, nargs="+", default=[0, 20000, 50000])
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args(argv)
    print(f"flood bench: {a.seconds:g} s per rate, real-time SITL at 10 Hz control "
          f"(load average {os.getloadavg()[0]:.1f})")
    print(f"  {'msg/s asked':>11} {'sent':>8} {'answered':>9} {'ACK median':>11} {'ACK max':>9} {'vehicle HB':>10} "
          f"{'RTF':>6} {'overruns':>8}")
    for rate in a.rates:
        r = one_rate(rate, a.seconds)
        fmt = lambda x, f: "n/a" if x is None else f.format(x)  # noqa: E731
        print(f"  {rate:11d} {r['sent']:8d} {r['answered']:4d}/{r['commands']:<4d} {fmt(r['ack_median_ms'], '{:8.1f} ms'):>11} "
              f"{fmt(r['ack_max_ms'], '{:6.0f} ms'):>9} {r['heartbeats']:10d} {fmt(r['rtf'], '{:6.3f}'):>6} "
              f"{fmt(r['overruns'], '{:8d}'):>8}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
