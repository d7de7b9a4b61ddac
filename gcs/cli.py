"""``airship-gcs`` / ``python -m gcs``: console (default), run, fly, replay, report.

Exit codes: 0 ok, 1 the flight/script failed, 2 bad input (URL, file, option) or a --signing-key the
vehicle did not take.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from gcs.client import LINK_TIMEOUT_S, ClientError, VehicleClient
from gcs.clock import WallClock
from gcs.hull import HullGeometry
from gcs.power import PropellerModel
from gcs.report import ReportError, json_safe
from gcs.rerun_log import RerunError, TelemetryLogger, open_recording, parse_rerun_option
from gcs.session import Session
from gcs.trajectory import ProfileError
from mavlink_dialect.transport import LinkError, open_link

log = logging.getLogger("gcs")

DEFAULT_URL = "udpin:127.0.0.1:14550"


def _ranged(lo: float, hi: float, integer: bool = False):
    """An argparse type: a number in [lo, hi] (NaN and text refused with a one-line usage error)."""
    def conv(text: str):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        if not lo <= v <= hi:  # also NaN
            raise argparse.ArgumentTypeError(f"{text} outside [{lo}, {hi}]" if integer else f"{text} outside [{lo:g}, {hi:g}]")
        return v
    return conv


_MAV_ID = _ranged(1, 255, integer=True)  # 0 is the broadcast address, not an identity
_LENGTH_M = _ranged(0.01, 1000.0)
_TEMP_K = _ranged(0.0, 1000.0)


def _stream_spec(text: str) -> tuple[str, str]:
    """--stream MESSAGE=HZ, checked as the ``interval`` command checks it."""
    from gcs import cmdargs

    name, sep, hz = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: expected MESSAGE=HZ")
    try:
        cmdargs.message_id(name)
        cmdargs.rate_hz(hz)
    except ClientError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
    return name, hz


def _common(p: argparse.ArgumentParser, *, link: bool = True, rerun_default: str = "off") -> None:
    if link:
        p.add_argument("--connect", default=DEFAULT_URL, metavar="URL",
                       help=f"link URL (udpin:/udpout:/serial:), default {DEFAULT_URL}")
        p.add_argument("--sysid", type=_MAV_ID, default=255, help="GCS system id (default 255)")
        p.add_argument("--compid", type=_MAV_ID, default=190, help="GCS component id (default 190, MISSIONPLANNER)")
        p.add_argument("--target-system", type=_ranged(0, 255, integer=True), default=0, help="vehicle system id (0 = first heard)")
        p.add_argument("--signing-key", type=Path, help="32-byte key file: sign everything sent")
        p.add_argument("--tlog", type=Path, help="record every frame to this .tlog")
        p.add_argument("--link-timeout", type=_ranged(0.1, 3600.0), default=LINK_TIMEOUT_S, metavar="S",
                       help=f"wall seconds without a frame from the vehicle before the link is down and a wait "
                            f"fails (default {LINK_TIMEOUT_S:g})")
    p.add_argument("--rerun", nargs="+", metavar="MODE",
                   help=f"spawn | connect URL | serve | save FILE.rrd | off (default {rerun_default})")
    g = p.add_argument_group("hull and propeller (gcs does not read the plant's scenario)")
    g.add_argument("--hull-b", type=_LENGTH_M, default=3.75, help="minor semi-axis b (m), paper 3.75")
    g.add_argument("--hull-a1", type=_LENGTH_M, default=8.33, help="nose semi-axis a1 (m), paper 8.33")
    g.add_argument("--hull-a2", type=_LENGTH_M, default=16.66, help="tail semi-axis a2 (m), paper 16.66")
    g.add_argument("--film-range", type=_TEMP_K, nargs=2, default=(190.0, 330.0), metavar=("LO_K", "HI_K"),
                   help="colour range of the film temperature (K)")
    g.add_argument("--rotor-diameter", type=_ranged(0.01, 100.0), default=2.5, help="propeller diameter (m) for the power model")
    g.add_argument("--rotors", type=_ranged(1, 64, integer=True), default=2, help="number of vertical propellers")
    g.add_argument("--figure-of-merit", type=_ranged(0.01, 1.0), default=0.7, help="propeller figure of merit")
    p.add_argument("-v", "--verbose", action="store_true")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="airship-gcs", description="Ground station for the airship SITL")
    sub = ap.add_subparsers(dest="cmd")
    c = sub.add_parser("console", help="interactive console (default)")
    _common(c)
    c.add_argument("--history", type=Path, default=Path.home() / ".airship-gcs-history")
    r = sub.add_parser("run", help="run a script of console commands")
    _common(r)
    r.add_argument("script", type=Path)
    f = sub.add_parser("fly", help="start the SITL and fly a scripted full ascent")
    _common(f, link=False, rerun_default="save DIR/flight.rrd")
    f.add_argument("--scenario", type=Path, help="plant scenario file passed to the SITL")
    f.add_argument("--profile", default="paper", help="ascent profile: TOML/CSV file or built-in name (default paper)")
    f.add_argument("--out", type=Path, default=Path("flight-out"), help="output folder")
    f.add_argument("--envelope-rate", type=_ranged(0.01, 1000.0), default=10.0, help="ENVELOPE_STATUS rate (Hz, sim time)")
    f.add_argument("--stream", action="append", default=[], metavar="MESSAGE=HZ", type=_stream_spec,
                   help="also set this message's rate before the flight (repeatable; 0 = off, -1 = default)")
    f.add_argument("--timeout", type=_ranged(1.0, 1e6), default=900.0, help="wall-clock limit for the flight (s)")
    f.add_argument("--no-progress", action="store_true", help="no progress bar")
    f.add_argument("--no-report", action="store_true", help="skip DIR/report/")
    f.add_argument("--sitl-arg", action="append", default=[], help="extra argument for the SITL (repeatable)")
    f.add_argument("--signing-key", type=Path, help="32-byte key file given to both the SITL and the GCS")
    f.add_argument("--link-impair", metavar="OPTS", default=None,
                   help="impair the link both ways, e.g. loss=0.3,latency_ms=200 (also jitter_ms, dup, reorder, "
                        "bw_bps, seed)")
    rp = sub.add_parser("replay", help="send a recorded .tlog to Rerun")
    _common(rp, link=False, rerun_default="spawn")
    rp.add_argument("tlog", type=Path)
    vw = sub.add_parser("view", help="open a finished flight (DIR/flight.rrd or FILE.rrd) in the Rerun viewer")
    vw.add_argument("target", type=Path, help="a fly --out DIR, or an .rrd file")
    vw.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1 instead of the native one")
    vw.add_argument("--web-port", type=_ranged(1, 65535, integer=True), default=9090, help="web viewer HTTP port (default 9090)")
    rep = sub.add_parser("report", help="paper figures 6-16 and headline numbers from a .tlog (optionally beside a second)")
    rep.add_argument("tlog", type=Path)
    rep.add_argument("--out", type=Path, default=Path("report"))
    rep.add_argument("--label", help="this flight's name in the figures and tables (default: the file's name, or its "
                                     "folder for a fly DIR/flight.tlog)")
    rep.add_argument("--compare", type=Path, metavar="OTHER.tlog",
                     help="set this flight beside it: dashed on the same figures, a second column in summary.md")
    rep.add_argument("--compare-label", metavar="TEXT", help="the compared flight's name (default as --label)")
    rep.add_argument("--ceiling", type=_ranged(1.0, 100_000.0),
                     help="ceiling (m) the flight had to reach (default: the one the vehicle took off for, from its "
                          "phase text in the log; unknown without it)")
    rep.add_argument("--system", type=_MAV_ID, default=None,
                     help="report this vehicle (sysid) of a log holding several (default: the first heard)")
    rep.add_argument("--rotor-diameter", type=_ranged(0.01, 100.0), default=2.5)
    rep.add_argument("--rotors", type=_ranged(1, 64, integer=True), default=2)
    rep.add_argument("--figure-of-merit", type=_ranged(0.01, 1.0), default=0.7)
    return ap


def _geometry(a) -> HullGeometry:
    return HullGeometry(a.hull_b, a.hull_a1, a.hull_a2)


def _propeller(a) -> PropellerModel:
    return PropellerModel(a.rotor_diameter, a.rotors, a.figure_of_merit)


def make_logger(a, default_save: Path | None, *, always_save: bool = False):
    mode, target = parse_rerun_option(a.rerun, default_save)
    also = default_save if always_save else None
    rec = open_recording(mode, target, also_save=also)
    if rec is None:
        return None
    saved = Path(target) if mode == "save" else also if mode in ("spawn", "connect", "serve") else None
    return TelemetryLogger(rec, hull_geometry=_geometry(a), propeller=_propeller(a), film_range_k=tuple(a.film_range),
                           save_path=saved)


def _open_session(a) -> Session:
    link = open_link(a.connect, source_system=a.sysid, source_component=a.compid)
    client = VehicleClient(link, WallClock(), target_system=a.target_system, target_component=1 if a.target_system else 0,
                           link_timeout_s=a.link_timeout)
    s = Session(client, signing_key_path=a.signing_key)
    client.link_listeners.append(lambda text: s.out(text))  # "link 1 down" / "link 1 OK", as MAVProxy says
    if a.tlog:
        s.start_tlog(a.tlog)
    logger = make_logger(a, None)
    if logger is not None:
        s.attach_rerun(logger)
    return s


def _run_link_command(a) -> int:
    from gcs.commands import execute
    from gcs.script import check_lines, read_script, run_on_vehicle

    if a.cmd == "run":  # the whole script is checked before the link opens
        lines = read_script(a.script)
        check_lines(lines, f"script {a.script}: ")
    s = _open_session(a)
    try:
        if a.signing_key:
            s.client.wait_heartbeat(30)
            res = execute(s, f"signing setup {a.signing_key}")
            if not res.ok:  # never go on unsigned when the user asked for signing
                print(f"airship-gcs: --signing-key: {res.text}", file=sys.stderr)
                return 2
            print(res.text)
        if a.cmd == "run":
            return run_on_vehicle(s, lines)
        from gcs.console import run_console

        return run_console(s, a.history)
    finally:
        s.close()
        s.client.link.close()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = build_parser()
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv = ["console", *argv]
    a = ap.parse_args(argv)
    film = getattr(a, "film_range", None)
    if film is not None and not film[0] < film[1]:
        ap.error(f"--film-range: LO_K {film[0]:g} must be below HI_K {film[1]:g}")
    logging.basicConfig(level=logging.INFO if getattr(a, "verbose", False) else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        if a.cmd in ("console", "run"):
            return _run_link_command(a)
        if a.cmd == "fly":
            from gcs.fly import fly

            return fly(a)
        if a.cmd == "replay":
            from gcs.replay import replay, vehicle_messages

            if parse_rerun_option(a.rerun, None)[0] == "off":
                print("replay: --rerun off leaves nothing to do", file=sys.stderr)
                return 2
            msgs = vehicle_messages(a.tlog)
            if msgs is None:  # before make_logger truncates a --rerun save FILE
                print(f"replay: {a.tlog}: no vehicle messages in it (empty, or not a .tlog)", file=sys.stderr)
                return 2
            n = replay(msgs, make_logger(a, None))
            print(f"replayed {n} messages from {a.tlog}")
            return 0
        if a.cmd == "view":
            from gcs.rrd_file import view

            return view(a.target, web=a.web, port=a.web_port)
        if a.cmd == "report":
            from gcs.report import read_flight, write_report

            if a.compare_label is not None and a.compare is None:
                print("airship-gcs report: --compare-label needs --compare OTHER.tlog", file=sys.stderr)
                return 2
            s = write_report(a.tlog, a.out, ceiling_m=a.ceiling, flight=read_flight(a.tlog, system=a.system or 0),
                             propeller=PropellerModel(a.rotor_diameter, a.rotors, a.figure_of_merit),
                             label=a.label, compare=a.compare, compare_label=a.compare_label)
            keys = ("ok", "failures", "notes", "time_to_ceiling_h", "dp_min_pa", "dp_max_pa", "thrust_max_n",
                    "thermal_regime")
            shown = {k: s.get(k) for k in keys}
            if "compare" in s:
                shown["compare"] = {"label": s["compare"]["label"], **{k: s["compare"]["summary"].get(k) for k in keys}}
            print(json.dumps(json_safe(shown), allow_nan=False))
            return 0
        ap.print_help()
        return 2
    except KeyboardInterrupt:
        print("airship-gcs: interrupted", file=sys.stderr)
        return 130
    except ReportError as exc:
        print(f"airship-gcs report: {exc}", file=sys.stderr)
        return 2
    except (LinkError, RerunError, ProfileError, ClientError, FileNotFoundError, IsADirectoryError,
            PermissionError) as exc:
        print(f"airship-gcs: {exc}", file=sys.stderr)
        return 2
