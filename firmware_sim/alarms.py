"""Alarm flags (dialect AIRSHIP_ALARM) evaluated every control tick.

* BALLONET_EMPTY: ENVELOPE_SENSORS flags it, or its volume <= BAL_EMPTY_M3. Latched:
  without a blower the ballonet cannot refill.
* DP_OUT_OF_BAND: ΔP outside [DP_BAND_MIN, DP_BAND_MAX] (immediate).
* THRUST_SATURATED: while the FCS runs, the eq 51 demand lies more than
  ALM_THR_MARG_N outside [THR_MIN_N, THR_MAX_N] for ALM_DELAY_S.
* VALVE_SATURATED: the ECS asks for more flow than the open valve passes, for ALM_DELAY_S.
* CLIMB_RUNAWAY: |v - r_v| > ALM_VERR_MPS with the thrust pinned at the limit
  that cannot correct it, for ALM_DELAY_S.
The three persistent alarms clear only after their condition has been absent for
ALM_DELAY_S too (and the runaway only below half its band), so they do not flap.
* SENSOR_TIMEOUT: set by the HIL link when frames stop or arrive after a gap
  longer than SENS_TIMEOUT_S.
Raising and clearing each emit an event (MAV_SEVERITY WARNING / INFO).
"""

from __future__ import annotations

from firmware_sim import phases

BALLONET_EMPTY, DP_OUT_OF_BAND, THRUST_SATURATED, VALVE_SATURATED, CLIMB_RUNAWAY, SENSOR_TIMEOUT = 1, 2, 4, 8, 16, 32
# Plausibility checks (firmware_sim.plausibility) and failsafes (firmware_sim.failsafe): set from outside.
DP_SENSOR_FAULT, ALT_MISMATCH, TEMP_IMPLAUSIBLE, TIME_JUMP = 128, 256, 512, 1024
VALVE_INEFFECTIVE, THRUST_INEFFECTIVE, GCS_LINK_LOST, FAILSAFE = 2048, 4096, 8192, 16384
NAMES = {BALLONET_EMPTY: "ballonet empty", DP_OUT_OF_BAND: "dP out of band", THRUST_SATURATED: "thrust saturated",
         VALVE_SATURATED: "valve saturated", CLIMB_RUNAWAY: "climb runaway", SENSOR_TIMEOUT: "sensor timeout",
         DP_SENSOR_FAULT: "dP sensor fault", ALT_MISMATCH: "GPS/baro altitude mismatch",
         TEMP_IMPLAUSIBLE: "temperature implausible", TIME_JUMP: "frame time jump",
         VALVE_INEFFECTIVE: "valve ineffective", THRUST_INEFFECTIVE: "thrust ineffective",
         GCS_LINK_LOST: "GCS link lost", FAILSAFE: "failsafe"}
EXTERNAL = DP_SENSOR_FAULT | ALT_MISMATCH | TEMP_IMPLAUSIBLE | TIME_JUMP | VALVE_INEFFECTIVE | THRUST_INEFFECTIVE \
    | GCS_LINK_LOST | FAILSAFE
SEV_WARNING, SEV_INFO = 4, 6


def describe(flags: int) -> str:
    return ", ".join(n for bit, n in NAMES.items() if flags & bit) or "none"


class AlarmMonitor:
    def __init__(self, params, emit):
        self.params = params
        self.emit = emit
        self.flags = 0
        self.ever = 0  # every flag raised at least once
        self.ballonet_empty = False
        self.ballonet_empty_at_m: float | None = None
        self._since = {THRUST_SATURATED: None, VALVE_SATURATED: None, CLIMB_RUNAWAY: None}
        self._off_since = {THRUST_SATURATED: None, VALVE_SATURATED: None, CLIMB_RUNAWAY: None}
        self._reload()
        params.add_listener(lambda name, value: self._reload())

    def _reload(self) -> None:
        p = self.params.get
        self.delay_s, self.thr_marg = p("ALM_DELAY_S"), p("ALM_THR_MARG_N")
        self.verr, self.bal_empty_m3 = p("ALM_VERR_MPS"), p("BAL_EMPTY_M3")
        self.band_lo, self.band_hi = p("DP_BAND_MIN"), p("DP_BAND_MAX")

    def _persist(self, bit: int, cond: bool, t: float) -> bool:
        """Debounced state of a persistent alarm: on after delay_s of cond, off after delay_s without."""
        if self.flags & bit:
            if cond:
                self._off_since[bit] = None
                return True
            if self._off_since[bit] is None:
                self._off_since[bit] = t
            if t - self._off_since[bit] >= self.delay_s:
                self._off_since[bit] = self._since[bit] = None
                return False
            return True
        if not cond:
            self._since[bit] = None
            return False
        if self._since[bit] is None:
            self._since[bit] = t
        return t - self._since[bit] >= self.delay_s

    def update(self, t: float, v) -> None:
        flags = self.flags & (SENSOR_TIMEOUT | EXTERNAL)
        if self.ballonet_empty:
            flags |= BALLONET_EMPTY
        elif ((v.s_flags & 1) or v.s_v_bal <= self.bal_empty_m3) and v.s_time_us >= 0:
            self.ballonet_empty = True
            self.ballonet_empty_at_m = v.s_alt
            flags |= BALLONET_EMPTY
        dp = v.s_dp
        if dp < self.band_lo or dp > self.band_hi:
            flags |= DP_OUT_OF_BAND
        fcs = v.fcs
        sat = run = False
        if v.machine.phase in phases.THRUST_ACTIVE:
            d = fcs.demand_n
            sat = d > fcs.t_max_n + self.thr_marg or d < fcs.t_min_n - self.thr_marg
            e_v = v.s_climb - v.r_v
            band = self.verr if not self.flags & CLIMB_RUNAWAY else 0.5 * self.verr  # hysteresis
            run = (e_v > band and fcs.thrust_n <= fcs.t_min_n) or (e_v < -band and fcs.thrust_n >= fcs.t_max_n)
        if (sat or self.flags & THRUST_SATURATED) and self._persist(THRUST_SATURATED, sat, t):
            flags |= THRUST_SATURATED
        if (run or self.flags & CLIMB_RUNAWAY) and self._persist(CLIMB_RUNAWAY, run, t):
            flags |= CLIMB_RUNAWAY
        vs = v.ecs.saturated
        if (vs or self.flags & VALVE_SATURATED) and self._persist(VALVE_SATURATED, vs, t):
            flags |= VALVE_SATURATED
        if not sat and self._since[THRUST_SATURATED] is not None and not self.flags & THRUST_SATURATED:
            self._since[THRUST_SATURATED] = None
        if not run and self._since[CLIMB_RUNAWAY] is not None and not self.flags & CLIMB_RUNAWAY:
            self._since[CLIMB_RUNAWAY] = None
        if not vs and self._since[VALVE_SATURATED] is not None and not self.flags & VALVE_SATURATED:
            self._since[VALVE_SATURATED] = None
        if flags != self.flags:
            self._changed(self.flags, flags, v)

    def set_external(self, mask: int, bits: int, v) -> None:
        """Set the bits under ``mask`` (plausibility, failsafe) to ``bits``, with the raise/clear events."""
        flags = (self.flags & ~mask) | (bits & mask)
        if flags != self.flags:
            self._changed(self.flags, flags, v)

    def set_sensor_timeout(self, on: bool, v) -> None:
        flags = (self.flags | SENSOR_TIMEOUT) if on else (self.flags & ~SENSOR_TIMEOUT)
        if flags != self.flags:
            self._changed(self.flags, flags, v)

    def _changed(self, old: int, new: int, v) -> None:
        self.flags = new
        self.ever |= new
        raised, cleared = new & ~old, old & ~new
        where = f" at {v.s_alt:.0f} m, t={v.sim_time_s:.0f} s"
        if raised:
            self.emit(SEV_WARNING, f"ALARM {describe(raised)}{where}")
        if cleared:
            self.emit(SEV_INFO, f"alarm cleared: {describe(cleared)}{where}")
