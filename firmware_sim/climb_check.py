"""Climb consistency: the GPS altitude, the GPS climb rate and the pressure altitude must tell the same climb.

Each is a measurement of one motion, so over a window of PLS_CLIMB_WIN_S (sim time) their rates agree:

* GPS altitude rate against the mean GPS climb rate (the integral of the climb over the window): both come
  from the GPS, so they agree within PLS_CLIMB_ERR. A stuck or biased climb, a stuck or drifting
  altitude breaks this (an EKF would see the same as a growing innovation);
* pressure-altitude rate (US 1976, :func:`firmware_sim.plausibility.pressure_altitude_m`) against the GPS
  altitude rate: a real atmosphere scales dh/dp, by up to about 17 % in the paper's model against the
  standard one, so this one allows PLS_CLIMB_ERR plus CLIMB_SCALE_TOL of the climb rate.

The level check of ALT_MISMATCH (PLS_ALT_ERR_M) has to allow a non-standard atmosphere's kilometre; these
rate checks find a 0.2 m/s error in a window. The samples come at the plausibility monitor's evaluations
(every 0.5 s), the climb integrated by the trapezoid rule. A sample that cannot be trusted (a rejected
channel, a time jump, a held-off GPS step) starts the window again, so an alarm needs a whole window of
trusted samples that disagree.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

#: The pressure-altitude rate may differ from the GPS one by this fraction of the climb (non-standard air).
CLIMB_SCALE_TOL = 0.25


class ClimbRates(NamedTuple):
    """Mean rates over the window (m/s)."""

    gps_alt_mps: float
    gps_climb_mps: float
    baro_alt_mps: float


class ClimbCheck:
    def __init__(self):
        self.window_s, self.err_mps = 30.0, 0.1  # bound parameters PLS_CLIMB_WIN_S, PLS_CLIMB_ERR
        self._samples: deque[tuple[float, float, float, float]] = deque()
        self._last_climb = math.nan
        self.rates: ClimbRates | None = None  # of the last window that disagreed (to tell which sensor)

    def reload(self, get) -> None:
        """Bound parameters; a changed window or margin starts the window again."""
        limits = get("PLS_CLIMB_WIN_S"), get("PLS_CLIMB_ERR")
        if limits != (self.window_s, self.err_mps):
            self.window_s, self.err_mps = limits
            self.reset()

    def reset(self) -> None:
        self._samples.clear()
        self.rates = None

    def update(self, t_s: float, gps_alt_m: float, climb_mps: float, baro_alt_m: float, trusted: bool) -> bool:
        """One evaluation; True while a full window of trusted samples shows the climbs disagreeing."""
        if not (trusted and math.isfinite(gps_alt_m) and math.isfinite(climb_mps) and math.isfinite(baro_alt_m)):
            self.reset()
            return False
        # Samples are (t_s, GPS altitude, GPS climb integrated since the window began, pressure altitude);
        # internal to the window, so plain tuples (this runs every evaluation).
        samples = self._samples
        climb_int = 0.0
        if samples:
            last_t, _, last_int, _ = samples[-1]
            dt = t_s - last_t
            if 0.0 < dt <= self.window_s:
                climb_int = last_int + 0.5 * (climb_mps + self._last_climb) * dt
            else:  # time went back or jumped: a new window from this sample
                self.reset()
        samples.append((t_s, gps_alt_m, climb_int, baro_alt_m))
        self._last_climb = climb_mps
        window = self.window_s
        if t_s - samples[0][0] < window:
            return False
        while len(samples) > 2 and t_s - samples[1][0] >= window:
            samples.popleft()  # keep the oldest sample at least a window old
        t0, alt0, int0, baro0 = samples[0]
        span = t_s - t0
        r_alt, r_climb, r_baro = (gps_alt_m - alt0) / span, (climb_int - int0) / span, (baro_alt_m - baro0) / span
        err = self.err_mps
        if abs(r_alt - r_climb) <= err and abs(r_baro - r_alt) <= err + CLIMB_SCALE_TOL * abs(r_alt):
            return False
        self.rates = ClimbRates(r_alt, r_climb, r_baro)
        return True
