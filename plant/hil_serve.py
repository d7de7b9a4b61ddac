"""The ``airship-plant hil URL`` command: one flight of a :class:`plant.hil.HilBridge` on a link.

It waits for the firmware's first message (a HEARTBEAT tells a
``udpin`` plant where to send; while waiting the plant sends HEARTBEATs itself, so a
``udpin`` firmware learns where the plant is), re-sends the current frame when no answer comes
within ``--resend-s`` (the firmware answers duplicates again without re-running
control), and exits once the firmware has been silent for ``--idle-timeout-s``
or ``--duration-s`` of simulated time has passed. Time-outs read the monotonic clock that
:func:`run` passes to the serving loop (a flood that never lets a receive wait time out still
counts as silence when it answers nothing); the bridge and the physics never read a clock.
The firmware speaks with its answers, and with its other messages at the rate of a firmware that
waits (``CHATTER_HZ``); bytes that hold no message of a known id never count.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from pathlib import Path

from plant.argtypes import SEED, ranged
from plant.hil import HilBridge, bridge_for_scenario

log = logging.getLogger(__name__)

#: The firmware's messages that step nothing (HEARTBEAT, HIL_ACTUATOR_CONTROLS of another frame, AIRSHIP_FAULT)
#: count as it speaking only up to this average rate, a leaky bucket of CHATTER_BURST messages. A waiting
#: firmware sends 2 HEARTBEATs a second and one answer per re-sent frame, so this is 2.5 times what it sends;
#: a flood, of valid messages too, is silence (the bucket is capped, so its end is forgotten within 2 s).
CHATTER_HZ = 10.0
CHATTER_BURST = 20.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("url", help="link URL: udpin:HOST:PORT | udpout:HOST:PORT | serial:DEVICE[:BAUD]")
    parser.add_argument("--scenario", type=Path, default=None, help="scenario TOML (default: the default scenario)")
    parser.add_argument("--seed", type=SEED, default=0, help="sensor-noise seed")
    parser.add_argument("--dt-s", type=ranged(1e-3, 10.0), default=0.1, help="plant frame period (simulated s)")
    parser.add_argument("--film-every-s", type=ranged(0.0, 86400.0), default=10.0, help="FILM_TEMPERATURE_MAP period, 0 = never")
    parser.add_argument("--port-file", type=Path, default=None, help="write the bound UDP port here (for udpin:...:0)")
    parser.add_argument("--duration-s", type=ranged(0.0, 1e8), default=None, help="stop after this much simulated time")
    parser.add_argument("--wait-timeout-s", type=ranged(0.1, 1e6), default=60.0, help="give up if the firmware never speaks")
    parser.add_argument("--idle-timeout-s", type=ranged(0.1, 1e6), default=5.0, help="exit once the firmware is silent this long")
    parser.add_argument("--resend-s", type=ranged(0.01, 3600.0), default=0.5, help="re-send an unanswered frame after this long")


def run(args: argparse.Namespace) -> int:
    from mavlink_dialect.transport import LinkError, open_link
    from plant import ScenarioError, load_scenario
    from plant.outfile import unwritable, write_atomic

    try:
        scenario = load_scenario(args.scenario)
    except (ScenarioError, OSError) as exc:
        print(f"airship-plant hil: {exc}", file=sys.stderr)
        return 2
    why = unwritable(args.port_file) if args.port_file is not None else None
    if why:
        print(f"airship-plant hil: --port-file {args.port_file}: {why}", file=sys.stderr)
        return 2
    try:
        link = open_link(args.url, source_system=1, source_component=200)
    except LinkError as exc:
        print(f"airship-plant hil: {exc}", file=sys.stderr)
        return 2
    try:
        bridge = bridge_for_scenario(scenario, link, seed=args.seed, dt_s=args.dt_s, film_every_s=args.film_every_s)
        if args.port_file is not None:  # written once the plant is built: the file existing means ready
            addr = getattr(link, "address", None)
            try:
                write_atomic(args.port_file, f"{addr[1] if addr else 0}\n")
            except OSError as exc:
                print(f"airship-plant hil: --port-file {args.port_file}: {exc.strerror or exc}", file=sys.stderr)
                return 2
        try:
            return _serve(bridge, link, args, time.monotonic)
        except LinkError as exc:  # e.g. the serial line hung up
            print(f"airship-plant hil: {exc}", file=sys.stderr)
            return 1
        except (ArithmeticError, ValueError) as exc:  # the physics could not integrate the state any further
            print(f"airship-plant hil: plant failed at t={bridge.time_us * 1e-6:.1f} s: {type(exc).__name__}: {exc}",
                  file=sys.stderr)
            return 1
    finally:
        link.close()


def _serve(bridge: HilBridge, link, args, monotonic_s) -> int:
    """Serve the flight until the firmware goes silent or ``--duration-s``; ``monotonic_s()`` times the waits.
    Only a message that answers the current frame counts as an answer. The firmware speaks with its answers
    and the HEARTBEAT that starts the flight, and with its other messages (HEARTBEAT, HIL_ACTUATOR_CONTROLS of
    another frame, AIRSHIP_FAULT; nothing else is the firmware's) only at the rate of a firmware that waits
    (CHATTER_HZ): a flood of anything neither stops the re-sends nor hides a silent firmware. A UDP flood's
    junk is discarded unparsed (``FloodGuard``), so that it cannot queue the answers behind it."""
    from mavlink_dialect import mavlink
    from mavlink_dialect.bytelink import FloodGuard
    from mavlink_dialect.transport import watch_for_lockstep

    watch_for_lockstep(link)  # a lockstep firmware answers within µs; a real-time one backs the watch off
    poll_s = 0.02
    limit_us = None if args.duration_s is None else int(args.duration_s * 1e6)
    recv, handle = link.recv, bridge.handle
    guard = FloodGuard(link, f"firmware link {args.url}", log) if hasattr(link, "discard") else None
    firmware_kinds = (mavlink.MAVLink_heartbeat_message, mavlink.MAVLink_hil_actuator_controls_message,
                      mavlink.MAVLink_airship_fault_message)
    heard = answered = monotonic_s()  # the firmware last spoke; the last answer that stepped the plant
    chatter, chatter_t = 0.0, heard  # the CHATTER_HZ bucket's level, and when it was last drained
    last_beat = -math.inf
    ignored = 0  # messages since the last answer that answered nothing
    while True:
        # One datagram (or serial read) per call: in lockstep the firmware's answer is one datagram, read by
        # the call that waited for it; a flood is handled a datagram at a time.
        msgs = recv(poll_s, 1)
        now = monotonic_s()
        if msgs:
            started = bridge.started
            if handle(msgs):
                heard = answered = now
                ignored = 0
                if limit_us is not None and bridge.time_us >= limit_us:
                    log.info("duration reached after %d steps", bridge.steps)
                    return 0
                continue
            if bridge.started and not started:  # the firmware spoke: frame 0 went out just now
                heard = answered = now
                continue
            ignored += len(msgs)
            n = sum(m.__class__ in firmware_kinds for m in msgs)
            if n:
                chatter = max(0.0, chatter - (now - chatter_t) * CHATTER_HZ) + n
                chatter_t = now
                if chatter <= CHATTER_BURST:
                    heard = now
                else:
                    chatter = min(chatter, 2 * CHATTER_BURST)
        if guard is not None:
            guard.unanswered(now)
        if not bridge.started:
            if now - last_beat >= 0.5:
                bridge.send_heartbeat()  # lets a udpin firmware learn where the plant is
                last_beat = now
            if now - heard >= args.wait_timeout_s:
                print(f"airship-plant hil: no firmware on {args.url} within {args.wait_timeout_s:g} s", file=sys.stderr)
                return 2
            continue
        if now - heard >= args.idle_timeout_s:
            log.info("firmware silent for %.1f s: done after %d steps (%d re-sends)",
                     now - heard, bridge.steps, bridge.resends)
            return 0
        if now - answered >= args.resend_s:
            if ignored:
                log.warning("no answer to frame %d (time_usec %d) for %.1f s; %d message(s) that answer nothing: "
                            "re-sent", bridge.frame_seq, bridge.time_us, now - answered, ignored)
                ignored = 0
            answered = now
            bridge.resend()
