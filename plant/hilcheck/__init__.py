"""``airship-plant hil-check URL``: acceptance tests for a flight computer, with this package as its plant.

Point it at any firmware that speaks the HIL contract of ``firmware_sim/hil_link.py`` (airship-sitl, or a
real flight computer on a serial line) and get a verdict: one line per check, the totals, exit code 0
when nothing failed, 1 when a check failed, 2 for bad input.

Checks on the plant link (URL): ``handshake`` (the firmware speaks, frame 0 is answered with the LOCKSTEP
flag), ``frames`` (N frames, exactly one in-range answer each), ``timing`` (answer latency against the
frame period), ``loss``, ``duplicate``, ``stale`` and ``reset`` (the frame-sequence contract), and
``dp-step`` (a step on the measured ΔP opens the exhaust valve, and its end closes it). With ``--gcs URL``
(the firmware's ground link) also ``gcs-identity``, ``params-list``, ``params-read-set``, ``commands``,
``mission`` and, last, ``failsafe-plant-loss`` (frames stop; the ground link must show a new failsafe indication; SKIP
when the firmware has no such FS_* parameter).

This adapter and :mod:`plant.hil` are the only plant modules that use ``mavlink_dialect``; the wall
clock is read by the command line only and handed in.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from plant.argtypes import SEED, ranged
from plant.hilcheck.report import Report
from plant.outfile import unwritable, write_atomic

HIL_CHECKS = ("handshake", "frames", "loss", "duplicate", "stale", "reset", "dp-step")
GCS_CHECKS = ("gcs", "failsafe")
ALL_CHECKS = HIL_CHECKS + GCS_CHECKS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("url", help="the firmware's plant link as this side opens it: udpin:HOST:PORT | udpout:HOST:PORT | "
                               "serial:DEVICE[:BAUD]")
    p.add_argument("--gcs", metavar="URL", default=None, help="the firmware's ground link (e.g. udpin:127.0.0.1:14550)")
    p.add_argument("--scenario", type=Path, default=None, help="scenario TOML for the plant (default scenario)")
    p.add_argument("--seed", type=SEED, default=0)
    # The ranges of airship-plant hil where they overlap; a NaN stimulus would make any verdict meaningless.
    p.add_argument("--dt-s", type=ranged(1e-3, 10.0), default=0.1, help="plant frame period, simulated s")
    p.add_argument("--rate-hz", type=ranged(0.0, 1e4), default=10.0,
                   help="frames per wall second (0: as fast as answered)")
    p.add_argument("--frames", type=ranged(1, 10**7, integer=True), default=100,
                   help="frames for the per-frame and timing checks")
    p.add_argument("--answer-timeout-s", type=ranged(1e-3, 1e6), default=2.0, help="a frame unanswered this long fails")
    p.add_argument("--answer-budget-ms", type=ranged(1e-3, 1e9), default=None,
                   help="latency budget of each answer (default: the frame period; unpaced --dt-s on average, "
                        "1.5 x --dt-s each, as a firmware that paces itself at real time answers)")
    p.add_argument("--wait-timeout-s", type=ranged(0.1, 1e6), default=30.0,
                   help="how long to wait for the firmware to speak")
    # Only a rise in the measured dP must open the exhaust valve; a zero or negative step tests nothing.
    p.add_argument("--dp-step-pa", type=ranged(1.0, 5000.0), default=100.0, help="size of the measured-ΔP step")
    p.add_argument("--dp-step-s", type=ranged(1e-3, 86400.0), default=5.0,
                   help="simulated s before, during and after the step")
    p.add_argument("--checks", default=",".join(ALL_CHECKS),
                   help=f"comma-separated subset of {','.join(ALL_CHECKS)} (gcs = the ground-link conformance)")
    p.add_argument("--line-baud", type=ranged(1, 10**9, integer=True), default=None,
                   help="line rate for the capacity figure (serial: its baud)")
    p.add_argument("--json", type=Path, default=None, help="also write the report as JSON here")
    p.add_argument("--port-file", type=Path, default=None,
                   help='write the bound UDP ports here as JSON {"hil": P, "gcs": P} (for udpin:...:0)')


def _bad(msg: str) -> int:
    print(f"airship-plant hil-check: {msg}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from mavlink_dialect.transport import LinkError, open_link
    from plant import ScenarioError, load_scenario

    checks = {c.strip() for c in args.checks.split(",") if c.strip()}
    if not checks or checks - set(ALL_CHECKS):
        return _bad(f"--checks: unknown {', '.join(sorted(checks - set(ALL_CHECKS))) or '(empty)'}; "
                    f"choose from {','.join(ALL_CHECKS)}")
    for flag, path in (("--json", args.json), ("--port-file", args.port_file)):
        why = unwritable(path) if path is not None else None
        if why:
            return _bad(f"{flag} {path}: {why}")
    try:
        scenario = load_scenario(args.scenario)
    except (ScenarioError, OSError) as exc:
        return _bad(str(exc).splitlines()[0])
    try:
        link = open_link(args.url, source_system=1, source_component=200)
    except LinkError as exc:
        return _bad(str(exc))
    gcs = None
    try:
        if args.gcs and checks & set(GCS_CHECKS):
            try:
                gcs = open_link(args.gcs, source_system=255, source_component=190)
            except LinkError as exc:
                return _bad(f"--gcs: {exc}")
        # What the checks import, loaded before the port file says the check is waiting: a Ctrl-C that lands
        # inside an import is swallowed by importlib and the process exits 1 instead of its one line and 130.
        import plant.hil, plant.hilcheck.boundary, plant.hilcheck.failsafe, plant.hilcheck.ground  # noqa: E401, F401
        if args.port_file is not None:
            try:
                write_atomic(args.port_file, json.dumps({"hil": _port(link), "gcs": _port(gcs)}) + "\n")
            except OSError as exc:
                return _bad(f"--port-file {args.port_file}: {exc.strerror or exc}")
        report = check_firmware(link, gcs, scenario, args, checks, time.monotonic, time.sleep)
    finally:
        link.close()
        if gcs is not None:
            gcs.close()
    print("\n".join(report.lines()))
    if args.json is not None:
        try:
            write_atomic(args.json, json.dumps(report.as_dict(), indent=2) + "\n")
        except OSError as exc:  # the verdict is printed above; only its JSON copy is missing
            return _bad(f"--json {args.json}: {exc.strerror or exc}; the report is not saved")
    return 0 if report.ok else 1


def _port(link) -> int | None:
    addr = getattr(link, "address", None) if link is not None else None
    return addr[1] if addr else None


def check_firmware(link, gcs_link, scenario, args, checks: set, clock, sleep) -> Report:
    """Run the selected checks; every outcome lands in the report, nothing raises for a bad firmware."""
    from plant import Plant
    from plant.hil import bridge_for_scenario
    from plant.hilcheck import boundary, ground, lockstep

    film_every = 10.0

    def make_bridge(plant, queue):
        b = bridge_for_scenario(scenario, queue, seed=args.seed, dt_s=args.dt_s, film_every_s=film_every)
        b.plant = plant
        return b

    drv = lockstep.Lockstep(link, lambda: Plant(scenario, seed=args.seed), make_bridge, clock, sleep,
                            rate_hz=args.rate_hz, answer_timeout_s=args.answer_timeout_s)
    report = Report(args.url + (f" (ground link {args.gcs})" if gcs_link is not None else ""))
    # Unpaced, the firmware sets the pace: one that keeps real time answers about a simulated period later.
    self_paced = args.answer_budget_ms is None and not drv.period_s
    budget_s = (args.answer_budget_ms / 1e3 if args.answer_budget_ms is not None
                else (drv.period_s or args.dt_s))
    if not boundary.check_handshake(drv, report, args.url, args.wait_timeout_s):
        for name in sorted(checks - {"handshake"}):
            report.add(name, None, "no lockstep with the firmware (handshake failed)")
        return report
    steps = {
        "frames": lambda: boundary.check_frames(drv, report, args.frames, budget_s, self_paced),
        "loss": lambda: boundary.check_loss(drv, report),
        "duplicate": lambda: boundary.check_duplicate(drv, report),
        "stale": lambda: boundary.check_stale(drv, report),
        "reset": lambda: boundary.check_reset(drv, report),
        "dp-step": lambda: boundary.check_dp_step(drv, report, args.dp_step_pa, args.dp_step_s),
    }
    for name in HIL_CHECKS[1:]:
        if name in checks:
            if drv.last_answer is None:
                report.add(name, None, "lockstep lost in an earlier check")
                continue
            steps[name]()
    if checks & set(GCS_CHECKS):
        if gcs_link is None:
            report.add("gcs", None, "no --gcs URL: ground-link conformance not checked")
        elif drv.last_answer is None:
            report.add("gcs", None, "lockstep lost in an earlier check")
        else:
            _ground_checks(drv, ground.Ground(gcs_link, clock), report, checks)
    _line_figures(drv, report, args)  # over every frame sent, those behind the ground checks too
    return report


def _ground_checks(drv, g, report: Report, checks: set) -> None:
    from plant.hilcheck import failsafe, ground

    params: dict = {}
    baseline = None
    with drv.background(rate_hz=50.0) as failure:  # the firmware keeps flying while the GCS talks to it
        hb = g.wait(lambda m: m.get_type() == "HEARTBEAT" and g.target != (0, 0), 10.0)
        report.add("gcs-identity", hb is not None, "no autopilot HEARTBEAT on the ground link within 10 s" if hb is None
                   else f"HEARTBEAT from system {g.target[0]} component {g.target[1]}, type {hb.type}")
        if hb is not None:
            if "gcs" in checks:
                params = ground.check_params(g, report)
                ground.check_commands(g, report)
                ground.check_mission(g, report)
            elif "failsafe" in checks:
                params, _, _ = ground.fetch_params(g)
            if "failsafe" in checks and not failure:
                baseline = failsafe.watch_with_frames(g)  # what the ground link shows while the plant is there
    # Frames have stopped here.
    if failure:
        report.add("frames-during-gcs", False, failure[0])
    if "failsafe" in checks and hb is not None:
        if baseline is None or failure:
            report.add("failsafe-plant-loss", None, "lockstep lost during the ground checks: no clean stop to time")
        else:
            failsafe.check_plant_loss(g, report, params, baseline, stopped_at_s=drv.last_sent_s)


def _line_figures(drv, report: Report, args) -> None:
    """Bytes per frame each way and the share of the line they take at the frame rate."""
    if not drv.frames_sent:
        return
    baud = args.line_baud
    if baud is None and args.url.startswith("serial:"):
        tail = args.url.rsplit(":", 1)[-1]
        baud = int(tail) if tail.isdigit() else 57600
    rate = args.rate_hz or 10.0
    # Frames and answers only: heartbeats, re-sends and replays are not what the line carries each frame.
    out_b, in_b = drv.frame_bytes_out / drv.frames_sent, drv.answer_bytes_in / max(len(drv.answers), 1)
    report.figures.update(frames_sent=drv.frames_sent, answers=len(drv.answers), bytes_per_frame_to_firmware=out_b,
                          bytes_per_answer=in_b, rate_hz=rate)
    note = f"line: {out_b:.0f} B a frame to the firmware, {in_b:.0f} B an answer back"
    if baud:
        cap = baud / 10.0  # 8N1: ten bits a byte
        use_out, use_in = out_b * rate / cap, in_b * rate / cap
        report.figures.update(line_baud=baud, line_use_to_firmware=use_out, line_use_from_firmware=use_in)
        note += f"; at {rate:g} Hz {100 * use_out:.1f} % / {100 * use_in:.1f} % of a {baud} baud line"
    report.notes.append(note)
