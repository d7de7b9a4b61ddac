"""Install the airship dialect where pymavlink's own tools look for dialects.

``mavlogdump.py --dialect airship``, ``mavgraph.py`` and MAVProxy's ``--dialect airship``
import ``pymavlink.dialects.v20.airship``; they do not know this package's cache. So
``python -m mavlink_dialect install`` writes the generated module and ``airship.xml``
into ``pymavlink/dialects/v20/`` of the interpreter that runs it (``./dev`` does it
once at set-up). It is idempotent: files already up to date are left alone, and it
reports what it did in one line.

The module written is mavgen's output plus a short footer that gives pymavlink (and
so MAVProxy) the airship phases as mode names for MAV_TYPE_AIRSHIP, in place of
ArduPilot Blimp's table; the footer is a literal table and imports nothing.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from mavlink_dialect.bindings import DIALECT_NAME, XML_PATH, _pymavlink_v20_dir, ensure_generated

FOOTER_MARK = "# --- airship-sitl: flight modes ---"


def mode_footer() -> str:
    from mavlink_dialect import mavlink, modes

    table = {k: v for k, v in sorted(modes.mode_names().items())}
    return f'''

{FOOTER_MARK}
# Added by `python -m mavlink_dialect install`: HEARTBEAT.custom_mode -> phase name, so that
# pymavlink's mode_string_v10() and MAVProxy's `mode NAME` use the airship phases.
AIRSHIP_MODE_NAMES = {table!r}


def _register_airship_modes():
    import sys as _sys

    mavutil = _sys.modules.get("pymavlink.mavutil")
    table = getattr(mavutil, "AP_MAV_TYPE_MODE_MAP", None)
    if table is not None:
        table[{mavlink.MAV_TYPE_AIRSHIP}] = dict(AIRSHIP_MODE_NAMES)


_register_airship_modes()
'''


def installed_text() -> str:
    return (ensure_generated() / f"{DIALECT_NAME}.py").read_text() + mode_footer()


def _write_if_changed(path: Path, text: str) -> bool:
    if path.exists() and path.read_text() == text:
        return False
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(tmp, 0o644)  # mkstemp makes it private; site-packages files are world-readable
    os.replace(tmp, path)
    return True


def install(target: Path | None = None) -> list[Path]:
    """Write airship.py and airship.xml into ``target`` (default: pymavlink/dialects/v20) and the module into
    its sibling v10 folder too (tools that do not set MAVLINK20, such as mavgraph.py, import
    ``pymavlink.dialects.v10.airship``; the module speaks MAVLink 2 and reads 1 either way). Returns what changed."""
    target = Path(target) if target is not None else _pymavlink_v20_dir()
    text = installed_text()
    files = [(target / f"{DIALECT_NAME}.py", text), (target / XML_PATH.name, XML_PATH.read_text())]
    v10 = target.parent / "v10"
    if target.name == "v20" and v10.is_dir():
        files.append((v10 / f"{DIALECT_NAME}.py", text))
    return [path for path, body in files if _write_if_changed(path, body)]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] != ["install"] or len(argv) > 2:
        print("usage: python -m mavlink_dialect install [DIR]", file=sys.stderr)
        return 2
    target = Path(argv[1]) if len(argv) == 2 else _pymavlink_v20_dir()
    try:
        changed = install(target)
    except OSError as exc:
        print(f"mavlink_dialect install: cannot write {target}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    print(f"airship dialect {'installed in' if changed else 'already up to date in'} {target}")
    return 0
