"""Flushing and closing a Rerun recording in bounded time, when its live viewer may have died or hung.

What rerun-sdk 0.41 does, as tried against a headless ``rerun --port P --save F`` receiver:

* viewer killed: ``RecordingStream.flush`` raises RuntimeError at once (gRPC connection severed);
  logging goes on without blocking, the recording's file sink still gets everything, and every further
  explicit flush makes rerun print an ERROR line of its own;
* viewer hung (stopped, or unreachable with the connection open): ``flush()`` waits for ever,
  ``flush(timeout_sec=T)`` raises after T s; logging calls block once about 100 MB are buffered;
  ``disconnect()`` takes no timeout and waits for ever, and so does the SDK's atexit shutdown.

So flushes pass a timeout; after a severed connection no more explicit flushes are made; after a
timeout (``stalled``) the logger stops sending; and the disconnect runs in a daemon thread that
``close`` waits for at most T s.
"""

from __future__ import annotations

import logging
import threading
import time

import rerun as rr

log = logging.getLogger(__name__)

FLUSH_TIMEOUT_S = 3.0


class BoundedFlush:
    """``flush`` and ``close`` of ``rec`` that each return within about ``timeout_s``.

    The first failure logs one warning: the viewer is gone, and data after the last flush it took was
    not delivered. A dead viewer then costs nothing more; the recording's other sinks (the .rrd that ``fly``
    always writes) go on getting the data unless the viewer hung (``stalled``).
    """

    def __init__(self, rec: rr.RecordingStream, *, timeout_s: float = FLUSH_TIMEOUT_S):
        self.rec = rec
        self.timeout_s = timeout_s
        self.lost = False
        #: The viewer stopped taking data without the connection closing: anything sent piles up in rerun.
        self.stalled = False
        self.delivered_to_s: float | None = None  # simulated time of the last flush that was taken
        self._lock = threading.Lock()  # the disconnect thread may report a failure too

    def flush(self, sim_time_s: float) -> None:
        if self.lost:
            return  # rerun's batcher still moves the data to the other sinks by itself
        t0_s = time.monotonic()
        try:
            self.rec.flush(timeout_sec=self.timeout_s)
        except RuntimeError as exc:
            # The same exception for both: a severed connection fails at once, a hung one at the timeout.
            self._lose(exc, stalled=time.monotonic() - t0_s >= 0.9 * self.timeout_s)
        else:
            self.delivered_to_s = sim_time_s

    def close(self) -> None:
        """Disconnect (which finishes a .rrd's footer), waiting at most ``timeout_s`` for it."""
        t = threading.Thread(target=self._disconnect, name="rerun-disconnect", daemon=True)
        t.start()
        t.join(self.timeout_s)
        if t.is_alive():
            self._lose(f"disconnect did not finish within {self.timeout_s:g} s", stalled=True)
            # The SDK's atexit shutdown would wait on the same stuck stream and keep the process alive.
            rr.unregister_shutdown()

    def _disconnect(self) -> None:
        try:
            self.rec.disconnect()
        except RuntimeError as exc:
            self._lose(exc, stalled=False)

    def _lose(self, reason: object, *, stalled: bool) -> None:
        with self._lock:
            if self.lost:
                return
            self.lost, self.stalled = True, stalled
        text = (str(reason).splitlines() or [type(reason).__name__])[0]
        lost = (f"data after sim time {self.delivered_to_s:.1f} s was not delivered to it"
                if self.delivered_to_s is not None else "no flush of the data reached it")
        log.warning("Rerun viewer gone (%s): %s%s", text, lost,
                    "; nothing more is sent to Rerun (the tlog has it all)" if stalled else "")
