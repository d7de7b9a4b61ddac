"""``airship-sitl`` / ``python -m firmware_sim``: the onboard computer in the loop.

In-process plant by default; ``--hil URL`` flies against an external plant
(``airship-plant hil ...``). The vehicle boots disarmed and waits for a ground
station to arm it and take off, as ArduPilot and PX4 SITL do; ``--auto`` starts
the default mission at t = 0 without one (batch runs:
``airship-sitl --lockstep --until-done --auto``).

SIGTERM and SIGINT end the run cleanly: the summary is still printed and written.
``--exit-with-parent`` ends the run when the process that started it dies (Linux:
PR_SET_PDEATHSIG; elsewhere a parent-pid watch), so a SITL started by a ground
station never outlives it.

Exit codes: 0 run finished (whatever the mission's outcome: the summary and the
alarms say what happened), 1 the plant went silent mid-run, or the summary could not
be written after the flight (it is printed to stderr instead), 2 bad input (unknown
URL scheme, unreachable peer, bad scenario, parameter or parameter file, a
--summary or --param-file path that cannot be written) with one line on stderr,
128 + N after signal N (summary written).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
import tempfile
from pathlib import Path

from firmware_sim.alarms import describe
from firmware_sim.config_check import config_errors

log = logging.getLogger("airship-sitl")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="airship-sitl", description=__doc__.splitlines()[0], allow_abbrev=False)
    p.add_argument("--hil", metavar="URL", default=None,
                   help="external plant link (udpout:HOST:PORT, udpin:HOST:PORT, serial:DEV[:BAUD]); default in-process")
    p.add_argument("--lockstep", action="store_true", help="run as fast as possible (deterministic)")
    p.add_argument("--speedup", type=float, default=1.0, help="real-time factor when not in lockstep (default 1)")
    p.add_argument("--scenario", type=Path, default=None, help="scenario TOML (default: plant's default scenario)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed of the in-process plant")
    p.add_argument("--until-done", action="store_true", help="exit when the mission is done (HOLD settled or ABORT)")
    p.add_argument("--max-sim-s", type=float, default=None, help="stop after this much simulated time")
    p.add_argument("--summary", type=Path, default=None, help="write the flight summary JSON here")
    p.add_argument("--control-rate-hz", type=float, default=None, help="control task rate (param CTRL_RATE_HZ, default 10)")
    p.add_argument("--plant-dt-s", type=float, default=None, help="in-process plant frame period (default min(0.1, 1/rate))")
    p.add_argument("--hil-timeout-s", type=float, default=10.0, help="give up on a plant silent this long: an external plant in wall time, the in-process plant (under a HIL loss fault) in sim time")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="set a parameter (repeatable)")
    g = p.add_argument_group("ground link (firmware_sim.services)")
    g.add_argument("--gcs", action="append", default=None, metavar="URL",
                   help="ground-station link, repeatable (default udpout:127.0.0.1:14550; 'none' for no link)")
    g.add_argument("--sysid", type=int, default=1)
    g.add_argument("--compid", type=int, default=1)
    g.add_argument("--signing-key", type=Path, default=None, help="MAVLink 2 signing key file (32 bytes)")
    g.add_argument("--allow-unsigned-heartbeat", action="store_true")
    g.add_argument("--param-file", default="airship-sitl.parm", help="parameter persistence file ('none' disables)")
    g.add_argument("--auto", action="store_true",
                   help="arm and start the mission at t = 0 without a ground station (default: boot disarmed, wait)")
    g.add_argument("--manual", action="store_true", help=argparse.SUPPRESS)  # the default now; kept for old scripts
    p.add_argument("--exit-with-parent", action="store_true", help="end when the parent process dies")
    p.add_argument("-v", "--verbose", action="count", default=0)
    return p


#: SitlConfig fields as this command line spells them (for config_errors' messages)
_FLAGS = {"seed": "--seed", "speedup": "--speedup", "max_sim_s": "--max-sim-s", "plant_dt_s": "--plant-dt-s",
          "hil_timeout_s": "--hil-timeout-s", "sysid": "--sysid", "compid": "--compid", "gcs_urls": "--gcs",
          "hil_url": "--hil", "param_overrides": "--set"}


def _fail(msg: str) -> int:
    print(f"airship-sitl: {msg}", file=sys.stderr)
    return 2


def _unwritable(path: Path) -> str:
    """Why a file cannot be written at ``path`` (atomically, beside itself), or '' when it can. Checked by
    creating and removing a file in its folder: permission bits alone say nothing to root or on /proc."""
    if str(path) in ("", "."):
        return "an empty path is not a file"
    if path.is_dir():
        return "is a directory"
    if path.exists() and not path.is_file():
        return "not a regular file"
    parent = path.parent
    if not parent.is_dir():
        return f"folder {parent} does not exist"
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return f"cannot create a file in {parent} ({exc.strerror or exc})"
    return ""


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2),
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    from firmware_sim.app import Sitl, SitlConfig, SitlError
    from mavlink_dialect.transport import LinkError

    if not (args.speedup > 0 and math.isfinite(args.speedup)):
        return _fail(f"--speedup must be > 0 (got {args.speedup})")
    overrides = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            return _fail(f"--set expects NAME=VALUE (got {item!r})")
        overrides[name.strip()] = value.strip()
    gcs = args.gcs if args.gcs is not None else ["udpout:127.0.0.1:14550"]
    gcs = [] if any(u.lower() == "none" for u in gcs) else gcs
    key = None
    if args.auto and args.manual:
        return _fail("--auto and --manual contradict each other")
    if args.signing_key is not None:  # checked without a ground link too: a bad key is bad input either way
        from firmware_sim.services import SigningKeyError, load_signing_key  # 32 raw bytes or 64 hex digits

        try:
            key = load_signing_key(args.signing_key)
        except (SigningKeyError, OSError, ValueError) as exc:
            return _fail(f"--signing-key: {str(exc).splitlines()[0] if str(exc) else exc}")
    param_file = None if str(args.param_file).lower() == "none" else Path(args.param_file)
    # Both are written later (a PARAM_SET, the end of the flight): a path that cannot be written is refused now.
    if param_file is not None and (why := _unwritable(param_file)):
        return _fail(f"--param-file {args.param_file}: {why}")
    if args.summary is not None and (why := _unwritable(args.summary)):
        return _fail(f"--summary {args.summary}: {why}")
    cfg = SitlConfig(scenario=args.scenario, seed=args.seed, hil_url=args.hil, lockstep=args.lockstep,
                     speedup=args.speedup, until_done=args.until_done, max_sim_s=args.max_sim_s,
                     control_rate_hz=args.control_rate_hz, plant_dt_s=args.plant_dt_s, manual=not args.auto,
                     gcs_urls=gcs, sysid=args.sysid, compid=args.compid, signing_key=key,
                     allow_unsigned_heartbeat=args.allow_unsigned_heartbeat, param_file=param_file,
                     hil_timeout_s=args.hil_timeout_s, param_overrides=overrides)
    if args.until_done and args.max_sim_s is None:
        cfg.max_sim_s = 12 * 3600.0  # a mission that never settles still ends
    errors = config_errors(cfg, names=_FLAGS)
    if errors:
        return _fail(errors[0])
    if args.exit_with_parent:
        from firmware_sim.lifecycle import exit_with_parent

        exit_with_parent()
    from firmware_sim.lifecycle import stop_on_signals

    with stop_on_signals() as signals:
        try:
            signals.target = sitl = Sitl(cfg)  # validates the scenario and opens the links: bad input stays a single line
            print(banner(cfg), file=sys.stderr, flush=True)
            if cfg.manual and not gcs:
                log.warning("no ground link (--gcs none) and no --auto: the vehicle waits on the ground")
            result = sitl.run()
        except SitlError as exc:
            return _fail(str(exc).splitlines()[0])
        except LinkError as exc:  # the plant's link failed mid-run (a serial line hung up): one line, not a traceback
            print(f"airship-sitl: {str(exc).splitlines()[0]}", file=sys.stderr)
            return 1
    failed = False
    if args.summary is not None:
        text = json.dumps(result.summary, indent=2) + "\n"
        try:
            args.summary.write_text(text)
        except OSError as exc:  # the folder went away during the flight: the result goes to stderr instead
            print(text, end="", file=sys.stderr)
            print(f"airship-sitl: --summary {args.summary}: {exc.strerror or exc}; summary printed above",
                  file=sys.stderr)
            failed = True
    _print_human(result)
    if signals.caught:
        return 128 + signals.caught[0]
    return 1 if failed or getattr(result, "plant_lost", False) else 0


def banner(cfg) -> str:
    """One start-up line, as ArduPilot's SITL prints: scenario, links, pacing, who starts the mission."""
    scenario = Path(cfg.scenario).name if cfg.scenario else "default"
    plant = f"HIL {cfg.hil_url}" if cfg.hil_url else "plant in-process"
    gcs = ", ".join(cfg.gcs_urls) if cfg.gcs_urls else "none"
    pace = "lockstep" if cfg.lockstep else f"x{cfg.speedup:g} real time"
    start = "waiting for a ground station to arm" if cfg.manual else "mission starts at t = 0"
    return f"airship-sitl: scenario {scenario}; {plant}; GCS {gcs}; {pace}; {start}"


def _print_human(r) -> None:
    from firmware_sim.phases import NAMES

    s = r.summary
    ttc = s["time_to_ceiling_s"]
    fmt = lambda x, f="{:.1f}": "n/a" if x is None else f.format(x)  # noqa: E731
    lines = [
        f"airship-sitl: {r.sim_s:.0f} s simulated in {r.wall_s:.1f} s wall (x{fmt(s['real_time_factor'], '{:.0f}')}), "
        f"phase {NAMES[r.phase]}, mission {'done' if r.mission_done else 'not done'}",
        f"  time to ceiling {fmt(ttc)} s; dP after 10 min {fmt(s['dp_min_pa'])}..{fmt(s['dp_max_pa'])} Pa, "
        f"out of band {s['dp_out_of_band_s']:.1f} s; climb error rms {fmt(s['v_error_rms_mps'], '{:.4f}')} "
        f"max {fmt(s['v_error_max_mps'], '{:.4f}')} m/s; thrust max {s['thrust_max_n']:.1f} N",
        f"  air exhausted {s['air_exhausted_kg']:.1f} kg; ballonet empty at "
        f"{fmt(s['ballonet_empty_at_m'], '{:.0f} m') if s['ballonet_empty_at_m'] is not None else 'never'}; "
        f"alarms now: {describe(r.alarms)}; ever: {describe(r.alarms_ever)}; loop overruns {s['loop_overruns']}; "
        f"HIL frames {r.hil_stats['frames']} lost {r.hil_stats['lost']} dup {r.hil_stats['duplicates']} "
        f"resets {r.hil_stats['resets']}"
        + (f"; {r.hil_stats['discarded']} flood datagrams discarded" if r.hil_stats.get("discarded") else ""),
    ]
    print("\n".join(lines), file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
