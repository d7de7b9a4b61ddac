"""``airship-gcs run SCRIPT``: console commands one per line; the first failure stops with exit 1.

Every line is checked (command name, arguments, numbers) before the first one runs, so a typo
on line 3 does not leave the vehicle armed by line 2.
"""

from __future__ import annotations

import shlex
from pathlib import Path

from gcs import paramfile, trajectory
from gcs.client import ClientError
from gcs.commands import check, execute
from gcs.session import Session
from gcs.statustext import unshown
from gcs.textfile import TextFileError, read_user_text
from mavlink_dialect import mavlink

#: A script is a few hundred lines; anything this large is the wrong file.
SCRIPT_MAX_BYTES = 1 << 20


class ScriptError(ClientError):
    """A script that cannot be read or has a bad line (one line for the user)."""


def read_script(path: Path) -> list[str]:
    """The script's lines, or ScriptError (not a regular file, too large, not UTF-8 text, unreadable)."""
    try:
        return read_user_text(path, SCRIPT_MAX_BYTES).splitlines()
    except TextFileError as exc:
        raise ScriptError(f"script {path}: {exc}, not a command script") from None


def check_lines(lines: list[str], where: str = "") -> None:
    """ScriptError naming the first line that cannot run, its files (profiles, parameter files) included."""
    for n, raw in enumerate(lines, 1):
        why = check(raw) or _check_files(raw)
        if why is not None:
            raise ScriptError(f"{where}line {n}: {why}: {raw.strip()}")


def _check_files(raw: str) -> str | None:
    """Why a file the line names cannot be used, or None: a bad profile on line 2 must not leave the
    vehicle armed by line 1."""
    words = shlex.split(raw.split("#", 1)[0])  # check() has parsed it already
    if len(words) != 3 or (words[0].lower(), words[1]) not in (("mission", "upload"), ("param", "load")):
        return None
    try:
        if words[0].lower() == "mission":
            trajectory.load_profile(words[2])
            return None
        bad = paramfile.parse(paramfile.read_text(words[2])).skipped
    except (ClientError, trajectory.ProfileError) as exc:
        return str(exc)
    return f"param load {words[2]}: {bad[0]}" if bad else None


def run_lines(s: Session, lines: list[str], *, echo: bool = True, shown: list[str] | None = None) -> int:
    """The lines in order; ``shown`` collects the vehicle texts printed meanwhile, left out of each result."""
    for n, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if echo:
            s.out(f"> {line}")
        if shown is not None:
            shown.clear()
        res = execute(s, line)
        text = unshown(res.text, shown) if shown else res.text
        if text:
            s.out(text)
        if not res.ok:
            s.out(f"line {n}: FAILED: {line}")
            return 1
        if s.quit_requested:
            break
    return 0


#: Wall seconds to wait for the vehicle's first heartbeat before a script's first line.
VEHICLE_WAIT_S = 30.0


def run_on_vehicle(s: Session, lines: list[str], heartbeat_timeout_s: float = VEHICLE_WAIT_S) -> int:
    """``run``: the lines after the vehicle's first heartbeat (a command sent before it would be lost and a
    first status all NaN), with the vehicle's warnings (WARNING or worse) printed, as the console does; a
    refusal the vehicle explains only in a STATUSTEXT then shows. ClientError without a heartbeat."""
    s.client.wait_heartbeat(heartbeat_timeout_s)
    shown: list[str] = []

    def warn(st) -> None:
        if st.severity <= mavlink.MAV_SEVERITY_WARNING:  # lower is more severe
            s.out(str(st))
            shown.append(st.text)

    s.client.statustext_listeners.append(warn)
    try:
        return run_lines(s, lines, shown=shown)
    finally:
        s.client.statustext_listeners.remove(warn)
