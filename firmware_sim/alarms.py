"""Alarm flags (dialect AIRSHIP_ALARM) evaluated every control tick from the sample and the status.

* BALLONET_EMPTY: :func:`ballonet_reads_empty` (the firmware's one definition). Latched:
  without a blower the ballonet cannot refill. A measured volume that falls to empty faster than
  BALLONET_DRAIN_MAX_M3PS is believed only once it has read empty for ALM_DELAY_S.
* DP_OUT_OF_BAND: ΔP outside [DP_BAND_MIN, DP_BAND_MAX] (immediate).
* THRUST_SATURATED: while the FCS runs, the eq 51 demand lies more than
  ALM_THR_MARG_N outside [THR_MIN_N, THR_MAX_N] for ALM_DELAY_S.
* VALVE_SATURATED: the ECS asks for more flow than the open valve passes, for ALM_DELAY_S.
* CLIMB_RUNAWAY: |v - r_v| > ALM_VERR_MPS with the thrust pinned at the limit
  that cannot correct it, for ALM_DELAY_S.
The three persistent alarms clear only after their condition has been absent for
ALM_DELAY_S too (and the runaway only below half its band), so they do not flap.
* SENSOR_TIMEOUT: frames stopped, or arrived after a gap longer than SENS_TIMEOUT_S.
* SENSOR_REJECTED: a channel of the sample has failed validation for longer than
  FS_SENS_REJ_S (``SensorSample.failed``); the HIL link holds its last good value.
Raising and clearing each emit an event (MAV_SEVERITY WARNING / INFO). The
thresholds are bound parameters (see :mod:`firmware_sim.params`).
"""

from __future__ import annotations

from firmware_sim.phases import THRUST_ACTIVE
from firmware_sim.records import SensorChannel
from mavlink_dialect.contract import Alarm, EnvelopeFlags, Severity

BALLONET_EMPTY, DP_OUT_OF_BAND, THRUST_SATURATED = Alarm.BALLONET_EMPTY.value, Alarm.DP_OUT_OF_BAND.value, \
    Alarm.THRUST_SATURATED.value
VALVE_SATURATED, CLIMB_RUNAWAY, SENSOR_TIMEOUT = Alarm.VALVE_SATURATED.value, Alarm.CLIMB_RUNAWAY.value, \
    Alarm.SENSOR_TIMEOUT.value
SENSOR_REJECTED = Alarm.SENSOR_REJECTED.value
NAMES = {a.value: a.name.lower().replace("_", " ").replace("dp ", "dP ") for a in Alarm}
_EMPTY_FLAG = EnvelopeFlags.BALLONET_EMPTY.value
_BALLONET_VOLUME = SensorChannel.BALLONET_VOLUME.value
# Plausibility checks (firmware_sim.plausibility) and failsafes (firmware_sim.failsafe): set from outside.
DP_SENSOR_FAULT, ALT_MISMATCH, TEMP_IMPLAUSIBLE = Alarm.DP_SENSOR_FAULT.value, Alarm.ALT_MISMATCH.value, \
    Alarm.TEMP_IMPLAUSIBLE.value
TIME_JUMP, VALVE_INEFFECTIVE, THRUST_INEFFECTIVE = Alarm.TIME_JUMP.value, Alarm.VALVE_INEFFECTIVE.value, \
    Alarm.THRUST_INEFFECTIVE.value
GCS_LINK_LOST, FAILSAFE, FRAME_LOSS = Alarm.GCS_LINK_LOST.value, Alarm.FAILSAFE.value, Alarm.FRAME_LOSS.value
EXTERNAL = DP_SENSOR_FAULT | ALT_MISMATCH | TEMP_IMPLAUSIBLE | TIME_JUMP | VALVE_INEFFECTIVE | THRUST_INEFFECTIVE \
    | GCS_LINK_LOST | FAILSAFE | FRAME_LOSS


_PERSISTENT = THRUST_SATURATED | CLIMB_RUNAWAY | VALVE_SATURATED  # debounced both ways
#: The fastest the ballonet can empty (m3/s): the open valve passes a few m3/s even in the thin air at 20 km.
#: A measured volume that falls to empty faster than this is a glitch until it has read empty for ALM_DELAY_S.
BALLONET_DRAIN_MAX_M3PS = 50.0


def describe(flags: int) -> str:
    return ", ".join(n for bit, n in NAMES.items() if flags & bit) or "none"


def ballonet_reads_empty(sample, bal_empty_m3: float) -> bool:
    """The firmware's definition of an empty ballonet: the fill sensor says so, or the measured volume is at
    the threshold (a rejected volume is a stand-in value, not a measurement)."""
    return bool(sample.flags & _EMPTY_FLAG) or (sample.ballonet_volume_m3 <= bal_empty_m3
                                                and not sample.rejected & _BALLONET_VOLUME)


class AlarmMonitor:
    def __init__(self, emit):
        self.emit = emit
        self.flags = 0
        self.ever = 0  # every flag raised at least once
        self.ballonet_empty = False
        self.ballonet_empty_at_m: float | None = None
        self._volume_m3 = self._volume_t = None  # the last measured ballonet volume not read as empty, and when
        self._empty_since: float | None = None  # an implausibly sudden empty reading, held off since
        self._since = {THRUST_SATURATED: None, VALVE_SATURATED: None, CLIMB_RUNAWAY: None}
        self._off_since = {THRUST_SATURATED: None, VALVE_SATURATED: None, CLIMB_RUNAWAY: None}
        self._pending = False  # a debounce timer runs
        # bound parameters (firmware_sim.params)
        self.delay_s, self.thr_marg, self.verr, self.bal_empty_m3 = 10.0, 20.0, 0.3, 0.5
        self.band_lo, self.band_hi = 300.0, 600.0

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

    def _debounce(self, t: float, sat: bool, run: bool, vs: bool) -> int:
        """The persistent alarms' flags after this tick's conditions."""
        flags = 0
        if (sat or self.flags & THRUST_SATURATED) and self._persist(THRUST_SATURATED, sat, t):
            flags |= THRUST_SATURATED
        if (run or self.flags & CLIMB_RUNAWAY) and self._persist(CLIMB_RUNAWAY, run, t):
            flags |= CLIMB_RUNAWAY
        if (vs or self.flags & VALVE_SATURATED) and self._persist(VALVE_SATURATED, vs, t):
            flags |= VALVE_SATURATED
        if not sat and self._since[THRUST_SATURATED] is not None and not self.flags & THRUST_SATURATED:
            self._since[THRUST_SATURATED] = None
        if not run and self._since[CLIMB_RUNAWAY] is not None and not self.flags & CLIMB_RUNAWAY:
            self._since[CLIMB_RUNAWAY] = None
        if not vs and self._since[VALVE_SATURATED] is not None and not self.flags & VALVE_SATURATED:
            self._since[VALVE_SATURATED] = None
        on, off = self._since, self._off_since
        self._pending = not (on[THRUST_SATURATED] is on[CLIMB_RUNAWAY] is on[VALVE_SATURATED] is None
                             and off[THRUST_SATURATED] is off[CLIMB_RUNAWAY] is off[VALVE_SATURATED] is None)
        return flags

    def update(self, t: float, sample, status) -> int:
        """One tick from the sample and the status it produced; returns the flags."""
        flags = self.flags & (SENSOR_TIMEOUT | EXTERNAL)
        if self.ballonet_empty:
            flags |= BALLONET_EMPTY
        # ballonet_reads_empty written out (every tick; a call costs as much as the test)
        elif sample.time_us >= 0 and (sample.flags & _EMPTY_FLAG or (sample.ballonet_volume_m3 <= self.bal_empty_m3
                                                                      and not sample.rejected & _BALLONET_VOLUME)):
            if sample.flags & _EMPTY_FLAG or self._empty_plausible(sample.ballonet_volume_m3, t):
                self.ballonet_empty = True
                self.ballonet_empty_at_m = sample.altitude_m
                flags |= BALLONET_EMPTY
        elif not sample.rejected & _BALLONET_VOLUME:
            self._volume_m3, self._volume_t, self._empty_since = sample.ballonet_volume_m3, t, None
        dp = sample.dp_pa
        if dp < self.band_lo or dp > self.band_hi:
            flags |= DP_OUT_OF_BAND
        if sample.failed:
            flags |= SENSOR_REJECTED
        sat = run = False
        if status.phase in THRUST_ACTIVE:
            d, t_min, t_max, thrust = status.thrust_demand_n, status.thrust_min_n, status.thrust_max_n, status.thrust_n
            sat = d > t_max + self.thr_marg or d < t_min - self.thr_marg
            e_v = sample.climb_mps - status.climb_ref_mps
            band = self.verr if not self.flags & CLIMB_RUNAWAY else 0.5 * self.verr  # hysteresis
            run = (e_v > band and thrust <= t_min) or (e_v < -band and thrust >= t_max)
        vs = status.valve_saturated
        if sat or run or vs or self.flags & _PERSISTENT or self._pending:  # else nothing to debounce
            flags |= self._debounce(t, sat, run, vs)
        if flags != self.flags:
            self._changed(self.flags, flags, sample.altitude_m, t, sample.failed)
        return flags

    def _empty_plausible(self, volume_m3: float, t: float) -> bool:
        """A measured empty ballonet is believed at once when the volume got there at a rate the valve allows
        (the normal end of the air), else only once it has read empty for delay_s (one glitched reading of the
        fill must not abort the flight)."""
        last, last_t = self._volume_m3, self._volume_t
        if last is None or last - volume_m3 <= BALLONET_DRAIN_MAX_M3PS * max(t - last_t, 0.0) + self.bal_empty_m3:
            return True
        if self._empty_since is None:
            self._empty_since = t
            self.emit(Severity.WARNING.value, f"ballonet reads {volume_m3:g} m3 {t - last_t:g} s after {last:g} m3: "
                                              f"too sudden, believed if it lasts {self.delay_s:g} s")
        return t - self._empty_since >= self.delay_s

    def reset(self, altitude_m: float, t: float) -> None:
        """A new flight (plant reset): the latch and this monitor's own alarms clear, with their events; the
        bits set from outside (sensor timeout, plausibility, failsafe) are their owners' to clear. ``ever``
        keeps the run's history."""
        self.ballonet_empty = False
        self.ballonet_empty_at_m = None
        self._volume_m3 = self._volume_t = self._empty_since = None
        for bit in self._since:
            self._since[bit] = self._off_since[bit] = None
        self._pending = False
        flags = self.flags & (SENSOR_TIMEOUT | EXTERNAL)
        if flags != self.flags:
            self._changed(self.flags, flags, altitude_m, t)

    def set_external(self, mask: int, bits: int, altitude_m: float, t: float) -> None:
        """Set the bits under ``mask`` (plausibility, failsafe) to ``bits``, with the raise/clear events."""
        flags = (self.flags & ~mask) | (bits & mask)
        if flags != self.flags:
            self._changed(self.flags, flags, altitude_m, t)

    def set_sensor_timeout(self, on: bool, altitude_m: float, t: float) -> None:
        flags = (self.flags | SENSOR_TIMEOUT) if on else (self.flags & ~SENSOR_TIMEOUT)
        if flags != self.flags:
            self._changed(self.flags, flags, altitude_m, t)

    def _changed(self, old: int, new: int, altitude_m: float, t: float, failed: int = 0) -> None:
        self.flags = new
        self.ever |= new
        raised, cleared = new & ~old, old & ~new
        where = f" at {altitude_m:.0f} m, t={t:.0f} s"
        if raised:
            what = describe(raised)
            if raised & SENSOR_REJECTED:
                what += " (" + ", ".join(c.name for c in SensorChannel if failed & c.value) + ")"
            self.emit(Severity.WARNING.value, f"ALARM {what}{where}")
        if cleared:
            self.emit(Severity.INFO.value, f"alarm cleared: {describe(cleared)}{where}")
