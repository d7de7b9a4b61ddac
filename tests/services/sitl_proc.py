"""Start/stop helpers for the interoperability tests: the real
``airship-sitl`` process and a ground-station console driven through its stdin."""

from __future__ import annotations

import contextlib
import os
import queue
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: MAVProxy with the airship dialect importable: importing mavlink_dialect generates (or
#: reuses) the cached bindings and registers them as pymavlink.dialects.v20.airship, so
#: ``--dialect airship`` finds them. Use as: python -c MAVPROXY_LAUNCHER --master ... --dialect airship
MAVPROXY_LAUNCHER = (
    "import sys, runpy, mavlink_dialect; sys.argv[0] = 'mavproxy.py'; "
    "runpy.run_module('MAVProxy.mavproxy', run_name='__main__')"
)


def env(*front: Path) -> dict:
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join(filter(None, [*map(str, front), str(REPO), e.get("PYTHONPATH")]))
    e.setdefault("MAVLINK20", "1")
    return e


def shadow_pymavlink(root: Path) -> Path:
    """A pymavlink under ``root`` made of symlinks to the installed one, with the airship dialect
    installed (``python -m mavlink_dialect install``) in its own dialects/v20: the real set-up, without
    writing into the shared site-packages. Put ``root`` first on PYTHONPATH."""
    import pymavlink

    from mavlink_dialect.install import install

    src = Path(pymavlink.__file__).parent

    def mirror(s: Path, d: Path, real: tuple[str, ...]) -> None:
        d.mkdir(parents=True)
        for entry in s.iterdir():
            if entry.name not in real and entry.name != "__pycache__":
                (d / entry.name).symlink_to(entry)

    mirror(src, root / "pymavlink", ("dialects",))
    mirror(src / "dialects", root / "pymavlink" / "dialects", ("v10", "v20"))
    for v in ("v10", "v20"):
        mirror(src / "dialects" / v, root / "pymavlink" / "dialects" / v, ())
    install(root / "pymavlink" / "dialects" / "v20")
    return root


def free_udp_port() -> int:
    """An ephemeral port for a peer that must bind it itself (MAVProxy's/MAVSDK's udpin)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen, grace_s: float = 3.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@contextlib.contextmanager
def sitl(tmp_path: Path, gcs_port: int, *extra: str, gcs_options: str = ""):
    """``python -m firmware_sim --lockstep --gcs udpout:127.0.0.1:PORT`` (paced while on the ground);
    ``gcs_options`` is the link URL's query (impairment, e.g. ``?loss=0.05&seed=5``)."""
    log = open(tmp_path / "sitl.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "firmware_sim", "--lockstep", "--gcs", f"udpout:127.0.0.1:{gcs_port}{gcs_options}",
         "--param-file", str(tmp_path / "airship-sitl.parm"), *extra],
        cwd=tmp_path, env=env(), stdout=log, stderr=subprocess.STDOUT)
    try:
        yield proc
    finally:
        stop(proc)
        log.close()


class Console:
    """A line-oriented subprocess (MAVProxy) fed through stdin, read by a thread."""

    def __init__(self, argv: list[str], cwd: Path, environ: dict | None = None):
        self.proc = subprocess.Popen(argv, cwd=cwd, env=environ or env(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.lines: queue.Queue = queue.Queue()
        self.transcript: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout_s: float = 15.0) -> re.Match:
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.transcript.append(line)
            m = rx.search(line)
            if m:
                return m
        tail = "\n".join(self.transcript[-40:])
        raise AssertionError(f"no line matching {pattern!r} within {timeout_s} s; last output:\n{tail}")

    def close(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.proc.stdin.close()
        stop(self.proc)
