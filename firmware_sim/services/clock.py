"""The one place the ground link reads the wall clock.

Sim time drives telemetry rates (``GroundLink.service(time_us)``), but a ground
station lives in wall time: protocol timeouts, retransmission windows, the
link-up test at high speed-ups and the signing timestamp need a real clock.
It is injected (``GroundLink(..., clock=...)``) so tests can drive it.
"""

from __future__ import annotations

import time


class WallClock:
    """Monotonic seconds for timeouts and UNIX microseconds for SYSTEM_TIME / signing."""

    def monotonic_s(self) -> float:
        return time.monotonic()

    def unix_us(self) -> int:
        return time.time_ns() // 1000


class ManualClock:
    """A clock tests (or a deterministic replay) advance by hand."""

    def __init__(self, monotonic_s: float = 0.0, unix_us: int = 1_767_225_600_000_000):
        self.now_s = monotonic_s
        self.unix0_us = unix_us

    def advance(self, dt_s: float) -> None:
        self.now_s += dt_s

    def monotonic_s(self) -> float:
        return self.now_s

    def unix_us(self) -> int:
        return self.unix0_us + int(self.now_s * 1e6)
