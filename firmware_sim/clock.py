"""Injected clocks.

* :class:`LockstepClock` is the firmware's time: it advances only when a
  sensor frame arrives, to that frame's ``time_usec`` (PX4-style lockstep), so
  the run is as fast as the machine allows and deterministic.
* :class:`WallClock` is the only reader of the wall clock in firmware_sim. It
  paces real-time runs (``--speedup N``: N simulated seconds per wall second),
  times out waits for an external plant, measures ``wall_s``, and gives the
  ground link its protocol timeouts and UNIX time (SYSTEM_TIME, signing).
* :class:`ManualClock` stands in for it where tests advance time by hand.
"""

from __future__ import annotations

import time


class LockstepClock:
    """Simulation time in integer µs, set from sensor frames."""

    __slots__ = ("now_us",)

    def __init__(self, start_us: int = 0):
        self.now_us = start_us

    def now_s(self) -> float:
        return self.now_us * 1e-6


class WallClock:
    """Wall time, optionally mapped onto simulation time at ``speedup`` × real time."""

    def __init__(self, speedup: float = 1.0):
        if not speedup > 0:
            raise ValueError("speedup must be > 0")
        self.speedup = float(speedup)
        self._t0 = time.perf_counter()
        self._anchor_wall = self._t0
        self._anchor_sim_us = 0
        self.anchored = False

    def elapsed_s(self) -> float:
        """Wall seconds since this clock was made."""
        return time.perf_counter() - self._t0

    def monotonic_s(self) -> float:
        return time.perf_counter()

    def unix_us(self) -> int:
        """UNIX time in µs (SYSTEM_TIME, MAVLink 2 signing timestamps)."""
        return time.time_ns() // 1000

    def anchor(self, sim_us: int) -> None:
        """Map 'now' onto simulation time ``sim_us`` (start of a paced stretch)."""
        self._anchor_wall = time.perf_counter()
        self._anchor_sim_us = sim_us
        self.anchored = True

    def sim_now_us(self) -> float:
        """Simulation time that the wall clock has reached since the anchor."""
        return self._anchor_sim_us + (time.perf_counter() - self._anchor_wall) * self.speedup * 1e6

    def lag_us(self, sim_us: int) -> float:
        """How far the wall clock is ahead of ``sim_us`` (positive = running late)."""
        return self.sim_now_us() - sim_us

    def sleep_until(self, sim_us: int, max_sleep_s: float = 0.05) -> bool:
        """Sleep towards ``sim_us`` for at most ``max_sleep_s``; True once it is reached."""
        ahead_s = (sim_us - self.sim_now_us()) * 1e-6 / self.speedup
        if ahead_s <= 0:
            return True
        time.sleep(min(ahead_s, max_sleep_s))
        return ahead_s <= max_sleep_s

    def sleep(self, seconds: float) -> None:
        time.sleep(seconds)


class ManualClock:
    """The ground link's clock interface (``monotonic_s``, ``unix_us``), advanced by hand in tests."""

    def __init__(self, monotonic_s: float = 0.0, unix_us: int = 1_767_225_600_000_000):
        self.now_s = monotonic_s
        self.unix0_us = unix_us

    def advance(self, dt_s: float) -> None:
        self.now_s += dt_s

    def monotonic_s(self) -> float:
        return self.now_s

    def unix_us(self) -> int:
        return self.unix0_us + int(self.now_s * 1e6)
