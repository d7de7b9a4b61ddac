"""Helpers for the HIL tests: start processes for the plant and the firmware."""

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def env():
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def wait_for_file(path: Path, proc: subprocess.Popen, timeout_s: float = 30.0) -> str:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if path.exists() and path.read_text().strip():
            return path.read_text().strip()
        if proc.poll() is not None:
            raise AssertionError(f"plant exited early: {proc.stderr.read()}")
        time.sleep(0.05)
    raise AssertionError(f"{path} not written within {timeout_s} s")


def run_firmware(tmp_path, *args, timeout_s=600):
    cmd = [sys.executable, "-m", "firmware_sim", "--gcs", "none", "--param-file", "none", "--auto", *args]
    return subprocess.run(cmd, cwd=tmp_path, env=env(), capture_output=True, text=True, timeout=timeout_s)


class SerialLine:
    """Two pty pairs joined by a relay that passes at most ``baud / 10`` bytes/s each way (8N1), like a real
    serial cable: ``dev_a`` and ``dev_b`` are the two ends. A pty alone has no line rate at all."""

    def __init__(self, baud: int = 115200):
        import threading

        self.bytes_per_s = baud / 10.0
        self._fds = [*os.openpty(), *os.openpty()]
        m1, s1, m2, s2 = self._fds
        self.dev_a, self.dev_b = os.ttyname(s1), os.ttyname(s2)
        self.carried = {"a->b": 0, "b->a": 0}
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._pump, args=(m1, m2, "a->b"), daemon=True),
                         threading.Thread(target=self._pump, args=(m2, m1, "b->a"), daemon=True)]
        for t in self._threads:
            t.start()

    def _pump(self, src: int, dst: int, name: str) -> None:
        import select

        free_at = time.monotonic()  # when the line has sent everything handed to it so far
        while not self._stop.is_set():
            r, _, _ = select.select([src], [], [], 0.05)
            if not r:
                continue
            try:
                data = os.read(src, 4096)
            except OSError:
                return
            free_at = max(free_at, time.monotonic()) + len(data) / self.bytes_per_s
            delay = free_at - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # the bytes arrive once the line has clocked them out
            os.write(dst, data)
            self.carried[name] += len(data)

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=5)
        for fd in self._fds:
            os.close(fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
