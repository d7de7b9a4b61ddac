"""The one command table shared by the interactive console and scripts.

Each command takes the Session and its arguments and returns an Outcome; it
waits for the vehicle's acknowledgement itself. ``wait FIELD OP VALUE`` pumps
telemetry until the condition holds (any field of gcs.telemetry, phase names
allowed), with ``timeout=`` in wall seconds and ``sim_timeout=`` in simulated seconds.
"""

from __future__ import annotations

from types import MappingProxyType

import math
import os
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from gcs import cmdargs, mission, paramfile, trajectory
from gcs.client import ClientError
from gcs.session import Session
from gcs.telemetry import FIELD_NAMES, PHASE_NAMES, alarm_text
from mavlink_dialect import mavlink, modes


@dataclass(frozen=True)
class Outcome:
    ok: bool
    text: str


@dataclass(frozen=True)
class Command:
    name: str
    usage: str
    help: str
    run: Callable[[Session, list[str]], Outcome]
    words: tuple[str, ...] = ()  # completion for the first argument


def _cmd_result(r) -> Outcome:
    return Outcome(r.ok, f"{r.name}" + (f" (after {r.attempts} tries)" if r.attempts > 1 else ""))


_float = cmdargs.number
parse_condition = cmdargs.parse_condition


def status_text(s: Session) -> str:
    tel = s.client.telemetry
    g = tel.get
    lines = [
        f"phase {tel.phase_name}  armed {'yes' if g('armed') == 1 else 'no'}  alarms {alarm_text(int(g('alarms') or 0) if not math.isnan(g('alarms')) else 0)}",
        f"t {g('time'):.1f} s  altitude {g('altitude'):.1f} m  climb {g('climb'):.3f} m/s (ref {g('climb_ref'):.3f})",
        f"dP {g('dp'):.1f} Pa (ref {g('dp_ref'):.1f})  P_in {g('p_in'):.0f} Pa  P_atm {g('p_atm'):.0f} Pa",
        f"T_air {g('t_air'):.2f} K  T_He {g('t_he'):.2f} K  T_atm {g('t_atm'):.2f} K",
        f"air {g('air_mass'):.2f} kg ({g('air_mass_rate'):.4f} kg/s)  valve {g('valve'):.3f}  thrust {g('thrust'):.1f} N",
        s.client.link_text(),
    ]
    return "\n".join(lines)


def _status(s, a):
    return Outcome(True, status_text(s))


def _arm(s, a):
    return _cmd_result(s.client.arm(True))


def _disarm(s, a):
    return _cmd_result(s.client.arm(False))


def _ascend(s, a):
    return _cmd_result(s.client.takeoff(_float(a[0], "ceiling") if a else None))


def _hold(s, a):
    return _cmd_result(s.client.hold())


def _mode(s, a):
    if len(a) != 1 or modes.phase_by_name(a[0]) is None:
        return Outcome(False, f"usage: mode {'|'.join(modes.PHASE_NAMES)}")
    phase = modes.phase_by_name(a[0])
    r = s.client.command_long(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                              modes.custom_mode(phase))
    return _cmd_result(r)


def _abort(s, a):
    return _cmd_result(s.client.abort())


def _reboot(s, a):
    """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN param1=1, as MAVProxy's reboot; the vehicle takes it only disarmed."""
    c = s.client
    before = c.statustext_count
    r = c.command_long(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
    why = [t for t in c.statustexts_since(before) if str(t).startswith("Reboot")]  # its reason, before the ACK
    return Outcome(r.ok, _cmd_result(r).text + (f": {why[-1]}" if why and not r.ok else ""))


def _speed(s, a):
    return _cmd_result(s.client.set_climb_speed(cmdargs.speed(a)))


def _dp_target(s, a):
    if not a:
        return Outcome(False, "usage: dp-target PA [TAU_S]")
    return _cmd_result(s.client.set_dp_target(_float(a[0], "dP"), _float(a[1], "tau") if len(a) > 1 else 0.0))


_FAULT_TARGETS = cmdargs.FAULT_TARGETS
FAULT_USAGE = cmdargs.FAULT_USAGE


def _fault(s, a):
    """Plant fault injection (MAV_CMD_AIRSHIP_FAULT); prints the plant's answer (STATUSTEXT "plant: ...")."""
    M = mavlink
    params = cmdargs.fault_params(a)
    c = s.client
    before = c.statustext_count
    r = c.command_long(M.MAV_CMD_AIRSHIP_FAULT, *params)
    if not r.ok:  # the vehicle's reason comes as STATUSTEXT just before its ACK
        why = [t for t in c.statustexts_since(before) if str(t).startswith("Fault denied")]
        return Outcome(False, _cmd_result(r).text + (f": {why[-1]}" if why else ""))
    lines: list[str] = []
    deadline = c.clock.monotonic_s() + 2.0
    while c.clock.monotonic_s() < deadline:
        c.pump(0.05)
        texts = [t for t in c.statustexts_since(before) if str(t).startswith("plant: ")]
        if texts and (a[0] != "list" or len(texts) > _listed(texts[0])):
            lines = texts
            break
    text = "\n".join(t[len("plant: "):] for t in lines)
    refused = any(t[len("plant: "):].startswith(("rejected", "fault rejected", "no fault", "fault request")) for t in lines)
    return Outcome(bool(lines) and not refused, text or "no answer from the plant")


def _listed(first: str) -> int:
    try:
        return int(first.rsplit(" ", 1)[-1])
    except ValueError:
        return 0


def _interval(s, a):
    if len(a) != 2:
        return Outcome(False, "usage: interval MESSAGE HZ")
    return _cmd_result(s.client.set_message_interval(cmdargs.message_id(a[0]), cmdargs.rate_hz(a[1])))


def _param(s, a):
    c = s.client
    sub = a[0] if a else "list"
    if sub == "list":
        ps = c.param_list()
        pat = a[1].upper() if len(a) > 1 else ""
        rows = [f"{p.name:<16} {p.value:g}" for p in sorted(ps.values(), key=lambda p: p.index) if pat in p.name]
        return Outcome(True, "\n".join(rows) + f"\n{len(ps)} parameters")
    if sub == "get" and len(a) == 2:
        p = c.param_get(a[1].upper())
        return Outcome(True, f"{p.name} = {p.value:g}")
    if sub == "set" and len(a) == 3:
        ok, p = c.param_set(a[1].upper(), _float(a[2], a[1]))
        return Outcome(ok, f"{p.name} = {p.value:g}" + ("" if ok else " (rejected, unchanged)"))
    if sub == "save" and len(a) == 2:
        ps = c.param_list()
        lines = [f"{p.name} {p.value:.9g}" for p in sorted(ps.values(), key=lambda p: p.index)]
        Path(a[1]).write_text("\n".join(lines) + "\n")
        return Outcome(True, f"saved {len(lines)} parameters to {a[1]}")
    if sub == "load" and len(a) == 2:
        return Outcome(*paramfile.load(c, a[1]))
    return Outcome(False, "usage: param list [PATTERN] | get NAME | set NAME VALUE | save FILE | load FILE")


def _mission(s, a):
    sub = a[0] if a else ""
    if sub == "upload" and len(a) == 2:
        prof = trajectory.load_profile(a[1])
        mission.upload(s.client, trajectory.to_mission(prof))
        segs = ", ".join(f"{x.climb_mps:g} m/s to {x.top_altitude_m:g} m" for x in prof.segments)
        return Outcome(True, f"uploaded {prof.name}: {segs}")
    if sub == "download":
        prof = trajectory.from_mission(mission.download(s.client))
        if len(a) > 1:
            Path(a[1]).write_text(trajectory.to_toml(prof))
        segs = ", ".join(f"{x.climb_mps:g} m/s to {x.top_altitude_m:g} m" for x in prof.segments) or "(empty)"
        return Outcome(True, segs)
    if sub == "clear":
        mission.clear(s.client)
        return Outcome(True, "mission cleared")
    return Outcome(False, "usage: mission upload FILE|NAME | download [FILE] | clear")


#: Wall seconds for the vehicle's first frame signed with a new key (it streams heartbeats at 1 Hz at least).
SIGNING_CONFIRM_S = 5.0


def _signing(s, a):
    from gcs.client import load_signing_key

    if not a or a[0] != "setup":
        return Outcome(False, "usage: signing setup [KEYFILE]")
    path = Path(a[1]) if len(a) > 1 else s.signing_key_path
    if path is None:
        return Outcome(False, "signing setup needs a KEYFILE (or --signing-key)")
    created = not path.exists()
    if created:
        # A new key only beside existing files: a typo'd folder must not become a fresh key nobody else holds.
        if not path.parent.is_dir():
            return Outcome(False, f"signing setup: no folder {path.parent} for a new key {path.name}")
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)  # never readable by others
        with os.fdopen(fd, "wb") as f:
            f.write(os.urandom(32))
    c = s.client
    before = c.statustext_count
    sig = c.link.mav.signing
    was = (sig.secret_key, sig.sign_outgoing, sig.allow_unsigned_callback)
    c.setup_signing(load_signing_key(path))
    # SETUP_SIGNING has no ACK: the vehicle took the key when its frames come signed with it (others are
    # dropped as BAD_DATA); one that refuses says so in a STATUSTEXT.
    deadline = c.clock.monotonic_s() + SIGNING_CONFIRM_S
    refused: list[str] = []
    while c.clock.monotonic_s() < deadline:
        if any(getattr(m, "_signed", False) and m.get_srcSystem() == c.target_system for m in c.pump(0.05)):
            return Outcome(True, f"signing on with {'new ' if created else ''}key {path}")
        refused = [t for t in c.statustexts_since(before) if "SETUP_SIGNING" in str(t)]
        if refused:
            break
    sig.secret_key, sig.sign_outgoing, sig.allow_unsigned_callback = was  # as before: a failed setup changes nothing
    if refused:
        return Outcome(False, f"signing setup: the vehicle did not take the key: {refused[-1]}")
    return Outcome(False, f"signing setup: nothing signed with key {path} came from the vehicle within "
                          f"{SIGNING_CONFIRM_S:g} s; signing left as it was")


def _log(s, a):
    if a and a[0] == "start":
        path = Path(a[1]) if len(a) > 1 else Path("gcs.tlog")
        s.start_tlog(path)
        return Outcome(True, f"logging to {path}")
    if a and a[0] == "stop":
        p = s.stop_tlog()
        return Outcome(p is not None, f"closed {p}" if p else "no log open")
    return Outcome(False, "usage: log start [FILE] | stop")


BATCH_MIN = 64
BATCH_SLEEP_S = 0.004
#: Session.extra key of a threading.Event the console sets on Ctrl-C; wait and sleep poll it and give up.
CANCEL = "cancel"


def cancelled(s: Session) -> bool:
    ev = s.extra.get(CANCEL)
    return ev is not None and ev.is_set()


def field_value(s: Session, name: str) -> float:
    c = s.client
    if name == "link_quality":
        return c.seq.quality
    if name == "lost":
        return float(c.seq.lost)
    if name == "received":
        return float(c.seq.received)
    return c.telemetry.get(name)


def _shown(name: str, value: float) -> str:
    """A field value as people read it: phases and alarms by name."""
    if name == "phase" and not math.isnan(value):
        return PHASE_NAMES.get(int(value), f"{value:g}")
    if name == "alarms" and not math.isnan(value):
        return alarm_text(int(value))
    return f"{value:g}"


def _wait(s, a):
    expr, (name, op, target), opts = cmdargs.wait_args(a)
    clock = s.client.clock
    deadline = clock.monotonic_s() + opts.get("timeout", 3600.0)
    t0 = s.client.telemetry.get("time")
    sim_limit = opts.get("sim_timeout", math.inf)
    next_check = 0.0
    while True:
        value = field_value(s, name)
        if not math.isnan(value) and op(value, target):
            return Outcome(True, f"{expr}: {name} = {_shown(name, value)}")
        now = clock.monotonic_s()
        if now >= next_check:  # the slower checks, a few times a second
            next_check = now + 0.2
            err = s.health_check()
            if err:
                return Outcome(False, f"{expr}: {err}")
            if cancelled(s):
                return Outcome(False, f"{expr}: wait cancelled ({name} = {_shown(name, value)})")
            if now > deadline:
                return Outcome(False, f"{expr}: timed out ({name} = {_shown(name, value)})")
            t = s.client.telemetry.get("time")
            if not math.isnan(t) and not math.isnan(t0) and t - t0 > sim_limit:
                return Outcome(False, f"{expr}: simulated timeout ({name} = {_shown(name, value)})")
            if math.isnan(t0):
                t0 = t
        if len(s.client.pump(0.02)) < BATCH_MIN:
            # Let datagrams gather in the socket buffer (8 MB) instead of waking once per message:
            # per-wakeup overhead, not decoding, dominated the GCS's CPU at full lockstep speed.
            clock.sleep_s(BATCH_SLEEP_S)


def _sleep(s, a):
    c = s.client
    end = c.clock.monotonic_s() + (cmdargs.seconds(a[0], "seconds") if a else 1.0)
    while (left := end - c.clock.monotonic_s()) > 0:
        if cancelled(s):
            return Outcome(False, "sleep cancelled")
        c.wait_message(lambda m: False, min(left, 0.1))
    return Outcome(True, "")


def _help(s, a):
    return Outcome(True, "\n".join(f"{c.usage:<44} {c.help}" for c in COMMANDS))


def _quit(s, a):
    s.quit_requested = True
    return Outcome(True, "bye")


COMMANDS: tuple[Command, ...] = (
    Command("status", "status", "vehicle state and link quality", _status),
    Command("arm", "arm", "arm (pre-arm checks on the vehicle)", _arm),
    Command("disarm", "disarm", "disarm (denied in flight)", _disarm),
    Command("ascend", "ascend [CEILING_M]", "start the ascent (NAV_TAKEOFF)", _ascend),
    Command("hold", "hold", "hold altitude (NAV_LOITER_UNLIM)", _hold),
    Command("mode", "mode PHASE", "go to a phase by its mode name (DO_SET_MODE)", _mode, modes.PHASE_NAMES),
    Command("speed", "speed V", "set the climb speed v_r (m/s)", _speed),
    Command("dp-target", "dp-target PA [TAU_S]", "set the dP target (0 = eq 34 reference)", _dp_target),
    Command("abort", "abort", "abort: thrust off, ECS keeps dP", _abort),
    Command("reboot", "reboot", "restart the onboard computer (disarmed only)", _reboot),
    Command("fault", "fault TARGET KIND [MAG] [DUR_S]|list|clear [ID]", "plant fault injection (SIM_* style)",
            _fault, ("list", "clear") + tuple(_FAULT_TARGETS)),
    Command("interval", "interval MESSAGE HZ", "set a message rate (0 off, -1 default)", _interval),
    Command("param", "param list|get|set|save|load ...", "parameters", _param, ("list", "get", "set", "save", "load")),
    Command("mission", "mission upload FILE|download [FILE]|clear", "ascent profile as a mission", _mission,
            ("upload", "download", "clear")),
    Command("signing", "signing setup [KEYFILE]", "MAVLink 2 signing with a 32-byte key", _signing, ("setup",)),
    Command("log", "log start [FILE]|stop", "tlog of every frame sent and received", _log, ("start", "stop")),
    Command("wait", "wait FIELD OP VALUE [timeout=S] [sim_timeout=S]", "wait for a telemetry condition", _wait,
            FIELD_NAMES),
    Command("sleep", "sleep S", "pump telemetry for S wall seconds", _sleep),
    Command("help", "help", "this list", _help),
    Command("quit", "quit", "leave", _quit),
)
_BY_NAME = MappingProxyType({c.name: c for c in COMMANDS})


def check(line: str) -> str | None:
    """Why ``line`` cannot run (unknown command, wrong arguments, bad number), or None; needs no vehicle."""
    line = line.split("#", 1)[0].strip()
    if not line:
        return None
    try:
        words = shlex.split(line)
    except ValueError as exc:
        return f"parse error: {exc}"
    cmd = _BY_NAME.get(words[0].lower())
    if cmd is None:
        return f"unknown command {words[0]!r} (try help)"
    try:
        cmdargs.CHECKS[cmd.name](words[1:])
    except ClientError as exc:
        return str(exc)
    return None


def execute(s: Session, line: str) -> Outcome:
    """Run one console/script line; errors become a failed Outcome, never an exception."""
    line = line.split("#", 1)[0].strip()
    if not line:
        return Outcome(True, "")
    try:
        words = shlex.split(line)
    except ValueError as exc:
        return Outcome(False, f"parse error: {exc}")
    cmd = _BY_NAME.get(words[0].lower())
    if cmd is None:
        return Outcome(False, f"unknown command {words[0]!r} (try help)")
    try:
        cmdargs.CHECKS[cmd.name](words[1:])
        return cmd.run(s, words[1:])
    except (ClientError, trajectory.ProfileError, OSError) as exc:
        return Outcome(False, str(exc))
