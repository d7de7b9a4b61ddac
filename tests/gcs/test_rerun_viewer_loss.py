"""A Rerun viewer that dies or hangs mid-flight: bounded flush and close, one warning, no traceback."""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import threading
import time

import pytest

import gcs.rerun_flush
from gcs.rerun_flush import BoundedFlush
from gcs.rerun_log import TelemetryLogger, open_recording
from gcs.rrd_file import RERUN_CLI
from mavlink_dialect import mavlink

HANG_GUARD_S = 60.0  # only stops a hang; nothing here asserts speed


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "gcs.rerun_flush" and r.levelno == logging.WARNING]


def _returns(fn) -> bool:
    t = threading.Thread(target=fn, daemon=True)
    t.start()
    t.join(HANG_GUARD_S)
    return not t.is_alive()


class _FakeRec:
    """The RecordingStream calls the logger makes; ``flush`` and ``disconnect`` behave as told."""

    def __init__(self, flush=None, disconnect=None):
        self._flush, self._disconnect = flush, disconnect
        self.flushes = self.disconnects = self.sent = 0

    def log(self, *a, **k):
        pass

    def set_time(self, *a, **k):
        pass

    def send_columns(self, *a, **k):
        self.sent += 1

    def flush(self, *, timeout_sec=1e38):
        self.flushes += 1
        if self._flush is not None:
            self._flush(timeout_sec)

    def disconnect(self):
        self.disconnects += 1
        if self._disconnect is not None:
            self._disconnect()


def _severed(timeout_sec):
    raise RuntimeError("gRPC connection severed: Failed to send messages\nsecond line")


def _timed_out(timeout_sec):
    time.sleep(timeout_sec)
    raise RuntimeError("Flush timed out - not all log messages were sent")


def test_a_severed_viewer_warns_once_and_is_not_flushed_again(caplog):
    calls = []
    rec = _FakeRec(flush=lambda t: calls.append(t) or (len(calls) > 1 and _severed(t)))
    sink = BoundedFlush(rec, timeout_s=0.5)
    sink.flush(12.0)
    sink.flush(13.0)
    sink.flush(14.0)
    sink.close()
    assert calls == [0.5, 0.5] and rec.disconnects == 1  # every wait bounded; none after the loss
    assert sink.lost and not sink.stalled
    (w,) = _warnings(caplog)
    assert "Rerun viewer gone (gRPC connection severed" in w and "sim time 12.0 s" in w and "\n" not in w


def test_a_hung_viewer_costs_one_bounded_wait_and_the_logger_stops_sending(caplog, monkeypatch):
    unregistered = []
    monkeypatch.setattr(gcs.rerun_flush.rr, "unregister_shutdown", lambda: unregistered.append(1))
    release = threading.Event()
    rec = _FakeRec(flush=_timed_out, disconnect=release.wait)  # as rerun 0.41 does on a stopped viewer
    logger = TelemetryLogger(rec, envelope_rate_hz=0, flush_timeout_s=0.2)
    try:
        mav = mavlink.MAVLink(None, 1, 1)
        for i in range(5):
            logger.on_message(_es(i, mav))
        logger.flush()
        assert logger._sink.stalled and rec.flushes == 1
        sent = rec.sent
        for i in range(5, 10):
            logger.on_message(_es(i, mav))
        logger.flush()
        assert rec.sent == sent and rec.flushes == 1  # nothing more piles up in rerun
        assert _returns(logger.close)
    finally:
        release.set()
    assert rec.disconnects == 1 and unregistered == [1]
    (w,) = _warnings(caplog)
    assert "Flush timed out" in w and "no flush of the data reached it" in w and "tlog has it" in w


def _es(i: int, mav):
    m = mavlink.MAVLink_envelope_status_message(
        i * 100, 352.0, 352.0, 1e5, 1e5 - 352, 280.0, 281.0, 282.0, 280.0, 290.0, 300.0, 800.0, -0.01, 0.1, 200.0,
        0.5, 0.5, float(i), 0, mavlink.AIRSHIP_PHASE_ASCENT)
    m.pack(mav)  # sets the header, as a decoded message has one
    return m


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def viewer(tmp_path):
    """A headless Rerun receiver on an ephemeral port, in its own process group (killed as a whole)."""
    port = _free_port()
    p = subprocess.Popen([*RERUN_CLI, "--port", str(port), "--bind", "127.0.0.1", "--save", str(tmp_path / "v.rrd")],
                         start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env={**os.environ, "RERUN_ANALYTICS": "0"})
    try:
        deadline = time.monotonic() + HANG_GUARD_S
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                break
            except OSError:
                assert p.poll() is None and time.monotonic() < deadline, "the rerun receiver did not start"
                time.sleep(0.05)
        yield p, f"rerun+http://127.0.0.1:{port}/proxy"
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait(HANG_GUARD_S)


def _rows(path, entity: str) -> int:
    from rerun.chunk import RrdReader

    return sum(c.to_record_batch().num_rows for c in RrdReader(str(path)).stream()
               if c.entity_path == entity and not c.is_static)  # not the series style


def test_a_viewer_killed_mid_flight_costs_one_warning_and_the_rrd_keeps_everything(tmp_path, viewer, caplog):
    p, url = viewer
    save = tmp_path / "flight.rrd"
    logger = TelemetryLogger(open_recording("connect", url, also_save=save), envelope_rate_hz=0, save_path=save)
    mav = mavlink.MAVLink(None, 1, 1)
    for i in range(200):
        logger.on_message(_es(i, mav))
    logger.flush()
    assert not _warnings(caplog)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait(HANG_GUARD_S)
    for i in range(200, 5000):
        logger.on_message(_es(i, mav))
        if i % 1000 == 0:
            logger.flush()
    assert _returns(logger.close)
    (w,) = _warnings(caplog)
    assert "Rerun viewer gone" in w and "data after sim time 19.9 s was not delivered" in w
    assert _rows(save, "/flight/altitude") == 5000


@pytest.mark.slow
def test_a_viewer_hung_mid_flight_does_not_hang_close(tmp_path, viewer, caplog, monkeypatch):
    monkeypatch.setattr(gcs.rerun_flush.rr, "unregister_shutdown", lambda: None)  # not for the test process
    p, url = viewer
    logger = TelemetryLogger(open_recording("connect", url), envelope_rate_hz=0, flush_timeout_s=1.0)
    mav = mavlink.MAVLink(None, 1, 1)
    for i in range(200):
        logger.on_message(_es(i, mav))
    logger.flush()
    os.killpg(p.pid, signal.SIGSTOP)  # alive, connection open, reading nothing
    for i in range(200, 5000):
        logger.on_message(_es(i, mav))
    logger.flush()
    assert _returns(logger.close)
    (w,) = _warnings(caplog)
    assert "Rerun viewer gone" in w and "sim time 19.9 s" in w
