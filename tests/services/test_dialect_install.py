"""`python -m mavlink_dialect install` puts the dialect where pymavlink's tools look: mavlogdump.py
--dialect airship decodes ENVELOPE_STATUS, and pymavlink names the airship phases as modes."""

import json
import shutil
import struct
import subprocess
import sys
from pathlib import Path

from mavlink_dialect import mavlink as M
from mavlink_dialect.install import install
from mavlink_dialect.modes import custom_mode
from sitl_proc import env, shadow_pymavlink

HOLD = M.AIRSHIP_PHASE_HOLD


def _tlog(path: Path) -> None:
    mav = M.MAVLink(None, 1, 1)
    with open(path, "wb") as f:
        for i in range(3):
            for m in (M.MAVLink_heartbeat_message(M.MAV_TYPE_AIRSHIP, M.MAV_AUTOPILOT_GENERIC, 1, custom_mode(HOLD), 4, 3),
                      M.MAVLink_envelope_status_message(i * 100, 352.5, 350, 1e5, 1e5, 288, 288, 288, 280, 290, 300,
                                                        10, 0, 0.1, 200, 1, 1, 100, 0, HOLD)):
                f.write(struct.pack(">Q", 1_700_000_000_000_000 + i) + m.pack(mav))


def test_install_is_idempotent(tmp_path):
    (tmp_path / "v20").mkdir()
    (tmp_path / "v10").mkdir()
    first = install(tmp_path / "v20")
    assert {p.name for p in first} == {"airship.py", "airship.xml"} and (tmp_path / "v10" / "airship.py").exists()
    assert install(tmp_path / "v20") == []
    assert (tmp_path / "v20" / "airship.py").stat().st_mode & 0o044 == 0o044


def test_mavlogdump_and_mode_names_after_install(tmp_path):
    root = shadow_pymavlink(tmp_path / "site")
    _tlog(tmp_path / "flight.tlog")
    dump = shutil.which("mavlogdump.py") or str(Path(sys.executable).with_name("mavlogdump.py"))
    e = env(root)
    e.pop("MAVLINK20", None)  # as a user's shell has it
    out = subprocess.run([sys.executable, dump, "--dialect", "airship", "--types", "ENVELOPE_STATUS", "--format", "json",
                          str(tmp_path / "flight.tlog")], env=e, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert len(rows) == 3 and rows[0]["data"]["dp_pa"] == 352.5
    probe = ("from pymavlink import mavutil; mavutil.set_dialect('airship'); "
             f"print(mavutil.mode_mapping_bynumber({M.MAV_TYPE_AIRSHIP})[{custom_mode(HOLD)}])")
    names = subprocess.run([sys.executable, "-c", probe], env=env(root), capture_output=True, text=True, timeout=60)
    assert names.stdout.strip() == "HOLD", names.stderr[-2000:]
