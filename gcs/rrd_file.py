"""Finished Rerun recordings: compaction, repair after a kill, and opening them in a viewer.

The logger writes ``flight.rrd`` as the flight goes, in many small chunks, and flushes it
every second of wall time, so a GCS killed with SIGKILL leaves a file that the viewer and
``rerun.chunk.RrdReader`` read up to the last flush, but without the footer that
``rerun rrd verify`` wants. :func:`optimize` (run by the logger's ``close`` and by
``airship-gcs view``) rewrites a recording with ``rerun rrd optimize``: chunks compacted
(a full flight in a few hundred) and the footer written, which also repairs a killed one.
"""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

log = logging.getLogger(__name__)

def _rerun_binary() -> str:
    """The rerun executable bundled with rerun-sdk (``python -m rerun_cli`` drops its exit status)."""
    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        exe = Path(spec.origin).with_name("rerun.exe" if sys.platform.startswith("win") else "rerun")
        if exe.exists():
            return str(exe)
    return shutil.which("rerun") or "rerun"


RERUN_CLI = (_rerun_binary(),)
_ENV = {"RERUN_ANALYTICS": "0"}  # not the first-run banner in our output


def _env() -> dict:
    return {**os.environ, **_ENV}


def optimize(path: Path, *, timeout_s: float = 300.0) -> bool:
    """Compact ``path`` in place (atomic); False, with a warning, if the rerun CLI failed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.optimized")
    try:
        r = subprocess.run([*RERUN_CLI, "rrd", "optimize", str(path), "-o", str(tmp)], env=_env(),
                           capture_output=True, text=True, timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired) as exc:
        log.warning("rerun rrd optimize %s: %s", path, exc)
        tmp.unlink(missing_ok=True)
        return False
    if r.returncode != 0 or not tmp.exists() or tmp.stat().st_size == 0:
        log.warning("rerun rrd optimize %s failed: %s", path, (r.stderr or r.stdout).strip()[-300:])
        tmp.unlink(missing_ok=True)
        return False
    os.replace(tmp, path)
    return True


def verify(path: Path, *, timeout_s: float = 120.0) -> tuple[bool, str]:
    """``rerun rrd verify``: (ok, its last line)."""
    r = subprocess.run([*RERUN_CLI, "rrd", "verify", str(path)], env=_env(), capture_output=True, text=True,
                       timeout=timeout_s)
    lines = (r.stdout + r.stderr).strip().splitlines()
    return r.returncode == 0, lines[-1] if lines else ""


def find_recording(target: Path) -> Path:
    """A flight folder (``DIR/flight.rrd``) or an .rrd file; FileNotFoundError with one line otherwise."""
    target = Path(target)
    path = target / "flight.rrd" if target.is_dir() else target
    if not path.is_file():
        raise FileNotFoundError(f"no Rerun recording at {path}")
    return path


def view_command(path: Path, *, web: bool = False, port: int = 9090) -> list[str]:
    """The viewer command: the native viewer, or ``--web-viewer`` serving it on ``port`` (open the URL it prints)."""
    cmd = [*RERUN_CLI, str(path)]
    if web:
        cmd += ["--web-viewer", "--web-viewer-port", str(port), "--bind", "127.0.0.1"]
    return cmd


def has_display(env=None) -> bool:
    """Whether the native viewer can open a window (X11 or Wayland; macOS and Windows always can)."""
    env = os.environ if env is None else env
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY") or env.get("WAYLAND_SOCKET"))


def view(target: Path, *, web: bool = False, port: int = 9090) -> int:
    """``airship-gcs view DIR``: repair/compact the recording if it lacks its footer, then open it."""
    path = find_recording(target)
    if not web and not has_display():
        print(f"airship-gcs view: no display here (DISPLAY / WAYLAND_DISPLAY unset): use --web and open the URL, "
              f"or copy {path} to a machine with one", file=sys.stderr)
        return 2
    ok, why = verify(path)
    if not ok:
        print(f"{path}: {why}; repairing (rerun rrd optimize)", file=sys.stderr)
        if not optimize(path):
            print(f"{path}: repair failed; opening it as it is", file=sys.stderr)
    return subprocess.call(view_command(path, web=web, port=port), env=_env())
