"""Paced synthetic vehicle telemetry over UDP, to measure how much the GCS can take.

Sends the default stream mix of the SITL (per simulated second: ENVELOPE_STATUS x N, HEARTBEAT,
SYS_STATUS, 2 x GLOBAL_POSITION_INT, VFR_HUD, SCALED_PRESSURE, ALTITUDE) at RATE messages per wall
second for SECONDS, in 1 ms bursts, from system 1 to udp HOST:PORT; prints the number sent.
Usage: python bench/udp_blaster.py PORT RATE SECONDS [--envelope-hz 10]
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mavlink_dialect import mavlink  # noqa: E402


def frames_for_second(mav, t_s: float, env_hz: int) -> list[bytes]:
    pack = _packer(mav)
    out = []
    for k in range(env_hz):
        t = t_s + k / env_hz
        ms = int(t * 1000)
        out.append(pack(mavlink.MAVLink_envelope_status_message(
            ms, 380.0, 380.0, 50000.0, 49620.0, 250.0, 251.0, 252.0, 240.0, 250.0, 260.0, 500.0, -0.01,
            0.2, 100.0, 1.0, 1.0, t, 0, 2)))
        if k % (env_hz // 2 or 1) == 0:
            out.append(pack(mavlink.MAVLink_global_position_int_message(ms, 0, 0, int(t * 1000), int(t * 1000), 0, 0, -100, 0)))
            out.append(pack(mavlink.MAVLink_vfr_hud_message(0, 0, 0, 0, t, 1.0)))
            out.append(pack(mavlink.MAVLink_scaled_pressure_message(ms, 496.2, 3.8, -21000, 0)))
            out.append(pack(mavlink.MAVLink_altitude_message(ms * 1000, t, t, t, t, t, t)))
    out.append(pack(mavlink.MAVLink_heartbeat_message(34, 0, 129, 2, 4, 3)))
    out.append(pack(mavlink.MAVLink_sys_status_message(0, 0, 0, 100, 0, 0, -1, 0, 0, 0, 0, 0, 0)))
    return [bytes(f) for f in out]


def _packer(mav):
    """msg.pack(mav) uses mav.seq without advancing it; advance it as MAVLink.send() would."""
    def pack(msg):
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        return buf
    return pack


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("port", type=int)
    ap.add_argument("rate", type=float)
    ap.add_argument("seconds", type=float)
    ap.add_argument("--envelope-hz", type=int, default=10)
    a = ap.parse_args()
    mav = mavlink.MAVLink(None, 1, 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
    dest = ("127.0.0.1", a.port)
    total = int(a.rate * a.seconds)
    # Pre-encode (encoding is not what is measured); sequence numbers run on as a real sender's do.
    frames: list[bytes] = []
    t_sim = 0.0
    while len(frames) < total:
        frames += frames_for_second(mav, t_sim, a.envelope_hz)
        t_sim += 1.0
    frames = frames[:total]
    t0 = time.perf_counter()
    sent = 0
    while sent < total:
        due = min(total, int((time.perf_counter() - t0) * a.rate) + 1)
        while sent < due:
            try:
                sock.sendto(frames[sent], dest)
            except BlockingIOError:
                break
            sent += 1
        time.sleep(0.001)
    print(sent, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
