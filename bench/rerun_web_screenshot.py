"""Manual check: a finished flight's recording in Rerun's web viewer, in headless Chromium.

Serves DIR/flight.rrd with ``rerun --web-viewer`` on 127.0.0.1, opens it in headless
Chromium with software WebGL (``--use-angle=swiftshader``, ``&renderer=webgl``), waits
``--wait-s`` of real time (driven over the DevTools protocol: ``--virtual-time-budget``
and ``--screenshot`` fire before the recording has streamed in), and writes a
screenshot to look at. Not a default test: it needs ``chromium`` on PATH
(``apt-get install chromium``) and takes about a minute.

    python bench/rerun_web_screenshot.py flight-out [--out shot.png] [--wait-s 60]
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.2)
    return False


class _DevTools:
    """The least of the Chrome DevTools protocol: one websocket, JSON commands (stdlib only)."""

    def __init__(self, ws_url: str):
        host, _, path = ws_url.removeprefix("ws://").partition("/")
        h, _, p = host.partition(":")
        self.sock = socket.create_connection((h, int(p)), timeout=60)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET /{path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        reply = b""
        while b"\r\n\r\n" not in reply:
            reply += self.sock.recv(4096)
        self._buf = reply.split(b"\r\n\r\n", 1)[1]
        self._id = 0

    def _recv_exact(self, n: int) -> bytes:
        while len(self._buf) < n:
            self._buf += self.sock.recv(1 << 20)
        out, self._buf = self._buf[:n], self._buf[n:]
        return out

    def _frame(self) -> bytes:
        b0, b1 = self._recv_exact(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack(">H", self._recv_exact(2))[0]
        elif n == 127:
            n = struct.unpack(">Q", self._recv_exact(8))[0]
        data = self._recv_exact(n)
        return data if b0 & 0x80 else data + self._frame()

    def call(self, method: str, **params):
        self._id += 1
        body = json.dumps({"id": self._id, "method": method, "params": params}).encode()
        mask = os.urandom(4)
        n = len(body)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
                                if n < 65536 else bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(head + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(body)))
        while True:
            msg = json.loads(self._frame())
            if msg.get("id") == self._id:
                return msg.get("result", {})


def _screenshot(debug_port: int, url: str, wait_s: float) -> bytes:
    deadline = time.monotonic() + 30
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{debug_port}/json") as r:
                pages = [p for p in json.load(r) if p.get("type") == "page"]
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.3)
    dt = _DevTools(pages[0]["webSocketDebuggerUrl"])
    dt.call("Page.enable")
    dt.call("Page.navigate", url=url)
    time.sleep(wait_s)  # real time: the viewer streams the recording, then draws
    return base64.b64decode(dt.call("Page.captureScreenshot", format="png")["data"])


def main() -> int:
    from gcs.rrd_file import RERUN_CLI, find_recording

    ap = argparse.ArgumentParser()
    ap.add_argument("target", type=Path, help="flight folder or .rrd")
    ap.add_argument("--out", type=Path, default=Path("rerun-web.png"))
    ap.add_argument("--wait-s", type=float, default=60.0, help="time given to the viewer to load and draw")
    ap.add_argument("--size", default="1600,1000")
    a = ap.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if chromium is None:
        print("rerun_web_screenshot: no chromium on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    rrd = find_recording(a.target)
    web, grpc = _free_port(), _free_port()
    env = {**os.environ, "RERUN_ANALYTICS": "0", "BROWSER": "true"}  # serve only; do not open a browser
    viewer = subprocess.Popen([*RERUN_CLI, str(rrd), "--web-viewer", "--web-viewer-port", str(web), "--port",
                               str(grpc), "--bind", "127.0.0.1"], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, start_new_session=True)
    try:
        if not (_wait_port(web, 30) and _wait_port(grpc, 30)):
            print("rerun_web_screenshot: the web viewer did not start", file=sys.stderr)
            return 1
        url = f"http://127.0.0.1:{web}?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A{grpc}%2Fproxy&renderer=webgl"  # as rerun prints it
        with tempfile.TemporaryDirectory() as profile:
            debug = _free_port()
            browser = subprocess.Popen(
                [chromium, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--ignore-gpu-blocklist", f"--user-data-dir={profile}", f"--window-size={a.size}",
                 f"--remote-debugging-port={debug}", "--remote-allow-origins=*", "about:blank"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
            try:
                t0 = time.monotonic()
                png = _screenshot(debug, url, a.wait_s)
            finally:
                os.killpg(browser.pid, signal.SIGKILL)
                browser.wait()
        a.out.write_bytes(png)
        print(f"wrote {a.out} after {time.monotonic() - t0:.0f} s ({url})")
        return 0
    finally:
        os.killpg(viewer.pid, signal.SIGTERM)
        try:
            viewer.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(viewer.pid, signal.SIGKILL)
            viewer.wait()


if __name__ == "__main__":
    sys.exit(main())
