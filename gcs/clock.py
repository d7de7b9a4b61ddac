"""The only place in gcs that reads the wall clock (clocks are injected: docs/contracts.md#clocks)."""

from __future__ import annotations

import time


class WallClock:
    """Monotonic seconds for timeouts and pacing; epoch microseconds for tlog stamps."""

    def monotonic_s(self) -> float:
        return time.monotonic()

    def epoch_us(self) -> int:
        return time.time_ns() // 1000

    def sleep_s(self, seconds: float) -> None:
        time.sleep(seconds)
