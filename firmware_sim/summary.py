"""Flight summary (``--summary FILE.json``), from the firmware's own view.

Fields, exactly: time_to_ceiling_s (takeoff to first arrival within HOLD_TOL_M of
the ceiling, null if never); dp_min_pa / dp_max_pa (after the first 10 minutes of
flight); dp_out_of_band_s (flight time with ΔP outside [DP_BAND_MIN, DP_BAND_MAX]);
v_error_rms_mps / v_error_max_mps (rms and largest |v - r_v| after the first 10
minutes, while the FCS flies the reference); thrust_max_n; air_exhausted_kg (the
estimated m_air at takeoff minus the latest estimate); ballonet_empty_at_m (null if
it never empties); t_air_k / t_he_k / t_atm_k, each a map "1km", "7km", "11km",
"19km" -> K at the first crossing (null if not reached); wall_s; real_time_factor;
loop_overruns. Everything comes from the sensor samples and the vehicle's status
records (the firmware's estimates), never from controller internals.
"""

from __future__ import annotations

import math

from firmware_sim import phases

SETTLE_S = 600.0
ALTITUDES = ((1000.0, "1km"), (7000.0, "7km"), (11000.0, "11km"), (19000.0, "19km"))
FIELDS = ("time_to_ceiling_s", "dp_min_pa", "dp_max_pa", "dp_out_of_band_s", "v_error_rms_mps", "v_error_max_mps",
          "thrust_max_n", "air_exhausted_kg", "ballonet_empty_at_m", "t_air_k", "t_he_k", "t_atm_k", "wall_s",
          "real_time_factor", "loop_overruns")


class FlightRecorder:
    """Per-control-tick accumulation on plain floats (cheap)."""

    def __init__(self, params):
        self.params = params
        self.status = None  # the latest VehicleStatus
        self.dp_min = math.inf
        self.dp_max = -math.inf
        self.out_of_band_s = 0.0
        self.e2_sum = 0.0
        self.e_n = 0
        self.e_max = 0.0
        self.thrust_max = 0.0
        self.m_air_takeoff: float | None = None
        self.temps: dict[str, tuple | None] = {name: None for _, name in ALTITUDES}
        self._next_alt = 0
        self._next_alt_m = ALTITUDES[0][0]
        self._band = (0.0, 0.0)

    def update(self, status, sample, period_s: float) -> None:
        self.status = status
        t0 = status.t_takeoff_s
        if t0 is None:
            return
        if self.m_air_takeoff is None:
            self.m_air_takeoff = status.m_air_kg
            self._band = (self.params.get("DP_BAND_MIN"), self.params.get("DP_BAND_MAX"))
        dp = sample.dp_pa
        lo, hi = self._band
        if dp < lo or dp > hi:
            self.out_of_band_s += period_s
        thrust = status.thrust_n
        if thrust > self.thrust_max:
            self.thrust_max = thrust
        alt = sample.altitude_m
        if alt >= self._next_alt_m:
            self.temps[ALTITUDES[self._next_alt][1]] = (sample.t_air_k, sample.t_he_k, sample.t_atm_k)
            self._next_alt += 1
            self._next_alt_m = ALTITUDES[self._next_alt][0] if self._next_alt < len(ALTITUDES) else math.inf
        if sample.time_us * 1e-6 - t0 >= SETTLE_S:
            if dp < self.dp_min:
                self.dp_min = dp
            if dp > self.dp_max:
                self.dp_max = dp
            if status.phase in phases.THRUST_ACTIVE:
                e = sample.climb_mps - status.climb_ref_mps
                self.e2_sum += e * e
                self.e_n += 1
                if e < 0.0:
                    e = -e
                if e > self.e_max:
                    self.e_max = e

    def summary(self, wall_s: float, sim_s: float, loop_overruns: int) -> dict:
        st = self.status
        fin = lambda x: x if math.isfinite(x) else None  # noqa: E731
        ttc = None
        if st is not None and st.ceiling_reached_s is not None and st.t_takeoff_s is not None:
            ttc = st.ceiling_reached_s - st.t_takeoff_s
        temp = lambda i: {k: (None if t is None else t[i]) for k, t in self.temps.items()}  # noqa: E731
        return {
            "time_to_ceiling_s": ttc,
            "dp_min_pa": fin(self.dp_min),
            "dp_max_pa": fin(self.dp_max),
            "dp_out_of_band_s": self.out_of_band_s,
            "v_error_rms_mps": math.sqrt(self.e2_sum / self.e_n) if self.e_n else None,
            "v_error_max_mps": self.e_max if self.e_n else None,
            "thrust_max_n": self.thrust_max,
            "air_exhausted_kg": (self.m_air_takeoff - st.m_air_kg) if self.m_air_takeoff is not None else 0.0,
            "ballonet_empty_at_m": st.ballonet_empty_at_m if st is not None else None,
            "t_air_k": temp(0),
            "t_he_k": temp(1),
            "t_atm_k": temp(2),
            "wall_s": wall_s,
            "real_time_factor": sim_s / wall_s if wall_s > 0 else None,
            "loop_overruns": loop_overruns,
        }
