"""The plausibility monitor: checks in flight, each one a named alarm (dialect AIRSHIP_ALARM) with its own
PLS_* parameters, scheduled and debounced here (the actuator checks are in :mod:`firmware_sim.actuator_checks`).

They run once per sensor frame, from measured values and configuration only (never
the plant's thermal model):

* DP_SENSOR_FAULT: the helium fills the hull volume the ballonet leaves, so
  P_gas = M_HE_KG R_He T_He / (HULL_VOL_M3 - V_ballonet) (eq 31 solved for the helium
  side) and ΔP_gas = k P_gas - P_atm, independent of the ΔP sensor. P_in is ~100 kPa at
  launch, so an absolute model would turn a fill 0.3 % off M_HE_KG into a 300 Pa residual;
  as ArduPilot calibrates its sensors at start and then watches for change, k = (P_atm +
  ΔP_meas) / P_gas (effective helium amount, T_He / ballonet calibration) is the mean over
  the first PLS_DP_CAL_S of trusted evaluations after boot or reset (k within [K_MIN,
  K_MAX]: beyond that the data, not the fill, are wrong). After that, k follows with the
  time constant PLS_DP_TRK_S, only while no DP_SENSOR_FAULT is up, no channel but telemetry
  ones is rejected and the residual is within a quarter of PLS_DP_RES_PA: a constant T_He bias
  is additive, so its share of P_gas changes as the gas cools on the way up (+2 K: 27 Pa
  by the ceiling with k frozen, 6 Pa followed); a fault leaves that quarter band within
  seconds (a drift faster than PLS_DP_RES_PA / 4 / PLS_DP_TRK_S, ~0.01 Pa/s by default,
  outruns the tracker) and then freezes k, so its residual grows on to the threshold.
  |ΔP_meas - ΔP_gas| above PLS_DP_RES_PA for PLS_DP_RES_S raises it (a stuck or drifting
  ΔP sensor, a faulty T_He / ballonet sensor, or a helium leak after calibration). It is
  latched for the flight (a stuck sensor may read right again by chance while the truth moves
  on). It is raised at once when frame validation has given up on the ΔP (or P_in) channel.
  While it is raised the ECS flies on ΔP_gas with the calibrated k (the vehicle's ΔP becomes
  ΔP_gas); if ΔP_gas is not finite, the valve's safe state applies (closed).
* ALT_MISMATCH: |GPS altitude - pressure altitude of P_atm (US 1976 standard
  atmosphere)| above PLS_ALT_ERR_M, or frame validation rejecting either, immediately. The margin covers a real atmosphere
  that differs from the standard one. Also the climb rates of the GPS altitude, the GPS climb and the pressure
  altitude disagreeing over PLS_CLIMB_WIN_S (:mod:`firmware_sim.climb_check`): a stuck or biased GPS.
* TEMP_IMPLAUSIBLE: any gas, air or film temperature outside [PLS_T_MIN_K, PLS_T_MAX_K], or T_air or
  T_He rejected by frame validation (not finite, out of range), immediately. A rejected telemetry-only
  temperature (T_atm, film) raises nothing here: no controller reads it, and SENSOR_REJECTED reports it.
* FRAME_LOSS: more than PLS_LOSS_PCT % of the frames lost (frame_seq gaps) over PLS_LOSS_S.
* TIME_JUMP: the frame time went backwards, jumped forward by more than PLS_TJUMP_S,
  or frame_seq and time disagree (Δseq frame periods != Δt). Held for ALM_DELAY_S.
  A backward jump re-anchors the control schedule so that control does not freeze.
* VALVE_INEFFECTIVE, THRUST_INEFFECTIVE: the commanded valve exhaust or thrust did not act
  (:mod:`firmware_sim.actuator_checks`).
Each alarm clears after its condition has been absent for ALM_DELAY_S.
"""

from __future__ import annotations

import math

from firmware_sim.actuator_checks import ThrustCheck, ValveCheck
from firmware_sim.climb_check import ClimbCheck
from firmware_sim.records import SensorChannel
from firmware_sim.alarms import (ALT_MISMATCH, DP_SENSOR_FAULT, FRAME_LOSS, TEMP_IMPLAUSIBLE, THRUST_INEFFECTIVE,
                                 TIME_JUMP, VALVE_INEFFECTIVE)

EVAL_US = 500_000  # full evaluation period (sim time)
K_MIN, K_MAX = 0.9, 1.1  # gas-state calibration range: a fill or T_He error, not a wrong vehicle
ALT_STEP_M = 50.0  # an altitude step no airship makes in one frame: evaluate at once (a GPS spike)
ALT_HOLD_US = 5_000_000
# plain ints: IntFlag arithmetic costs ~10 µs per frame here
_TIME_CHANNELS = int(SensorChannel.TIME | SensorChannel.FRAME_SEQ)
_DP_CHANNELS = int(SensorChannel.DP | SensorChannel.P_IN)
_ALT_CHANNELS = int(SensorChannel.ALTITUDE | SensorChannel.P_ATM)  # validation found one implausible
_CLIMB_CHANNELS = int(SensorChannel.ALTITUDE | SensorChannel.CLIMB | SensorChannel.P_ATM | SensorChannel.TIME)
#: Channels no controller, estimator, model check or actuator check reads in flight: telemetry and pre-arm
#: health only (docs/contracts.md). Their rejection is reported (SENSOR_REJECTED) but triggers no failsafe.
TELEMETRY_CHANNELS = int(SensorChannel.T_ATM | SensorChannel.FILM_MIN | SensorChannel.FILM_MEAN
                         | SensorChannel.FILM_MAX | SensorChannel.LAT | SensorChannel.LON)
_TEMP_CHANNELS = int(SensorChannel.T_AIR | SensorChannel.T_HE)  # a rejected one is a stand-in the models read
MASK = DP_SENSOR_FAULT | ALT_MISMATCH | TEMP_IMPLAUSIBLE | TIME_JUMP | VALVE_INEFFECTIVE | THRUST_INEFFECTIVE \
    | FRAME_LOSS


def pressure_altitude_m(p_pa: float) -> float:
    """US 1976 standard atmosphere, inverted for geopotential altitude up to 32 km (NaN if p <= 0)."""
    if not p_pa > 0.0:
        return math.nan
    if p_pa >= 22632.06:  # troposphere, lapse -6.5 K/km
        return 288.15 / 0.0065 * (1.0 - (p_pa / 101325.0) ** 0.190263)
    if p_pa >= 5474.889:  # tropopause, isothermal 216.65 K
        return 11000.0 - 6341.62 * math.log(p_pa / 22632.06)
    return 20000.0 + 216.65 / 0.001 * ((p_pa / 5474.889) ** (-0.0341632) - 1.0)  # +1 K/km


class _Debounce:
    """On after on_s of the condition, off after off_s without it."""

    __slots__ = ("on", "since", "off_since")

    def __init__(self):
        self.on = False
        self.since = self.off_since = None

    def update(self, cond: bool, t: float, on_s: float, off_s: float) -> bool:
        if cond:
            self.off_since = None
            if self.since is None:
                self.since = t
            if not self.on and t - self.since >= on_s:
                self.on = True
        else:
            self.since = None
            if self.on:
                if self.off_since is None:
                    self.off_since = t
                if t - self.off_since >= off_s:
                    self.on = False
        return self.on


class PlausibilityMonitor:
    def __init__(self, params):
        self.params = params
        self.flags = 0
        self.reported = -1  # the bits last written into the vehicle's alarms (the app keeps it)
        self.dp_gas_pa = math.nan  # the gas-state ΔP of the last frame
        self.dp_raw_pa = math.nan  # the ΔP sensor's last reading
        self.dp_residual_pa = 0.0
        self.dp_k = 1.0  # gas-state calibration: P_in measured / P_in from M_HE_KG, T_He, ballonet volume
        self._cal_end_us: int | None = None  # end of the calibration window (set by the first trusted frame)
        self._cal_n = 0
        self._cal_t_us = 0
        self.valve_check = ValveCheck()
        self.thrust_check = ThrustCheck()
        self.climb_check = ClimbCheck()
        self.frame_us: int | None = None  # learned frame period
        self._steady_us: int | None = None  # see _steady_period_us
        self._steady_s = 0.0
        self.reanchor = False  # set on a backward time jump: the app re-anchors its scheduler
        self._deb = {bit: _Debounce() for bit in (DP_SENSOR_FAULT, ALT_MISMATCH, TEMP_IMPLAUSIBLE, TIME_JUMP,
                                                  VALVE_INEFFECTIVE, THRUST_INEFFECTIVE, FRAME_LOSS)}
        self.loss_share = 0.0  # lost / expected frames, exponentially weighted over PLS_LOSS_S
        self._next_eval_us = -1
        self._flow_kg = 0.0  # commanded exhaust integrated since the last evaluation (kg, <= 0)
        self._flow_t_us: int | None = None
        self._last_alt_m = 0.0
        self.good_alt_m: float | None = None  # last GPS altitude without an implausible step
        self._good_alt_t_us = 0
        self.alt_substitute_m: float | None = None  # set while a GPS altitude step is held off
        self._last_t_us: int | None = None
        self._last_seq: int | None = None
        self._res_env = 0.0  # decaying peak of |ΔP residual| (the ΔP sensor agrees with the gas state)
        self._reload()
        params.add_listener(lambda name, value: self._reload())

    def _reload(self) -> None:
        self._steady_us = None  # limits may have changed: the next frame takes the general path
        g = self.params.get
        self.dp_res, self.dp_res_s = g("PLS_DP_RES_PA"), g("PLS_DP_RES_S")
        self.alt_err, self.t_min, self.t_max = g("PLS_ALT_ERR_M"), g("PLS_T_MIN_K"), g("PLS_T_MAX_K")
        self.tjump_s, self.delay_s = g("PLS_TJUMP_S"), g("ALM_DELAY_S")
        self.loss_pct, self.loss_s = g("PLS_LOSS_PCT"), g("PLS_LOSS_S")
        self.m_he, self.volume, self.r_he = g("M_HE_KG"), g("HULL_VOL_M3"), g("R_HE_JKGK")
        self.cal_s, self.trk_s = g("PLS_DP_CAL_S"), g("PLS_DP_TRK_S")
        self.valve_check.reload(g)
        self.thrust_check.reload(g)
        self.climb_check.reload(g)

    def reset(self) -> None:
        """A new flight (plant reset)."""
        self.reported = -1
        for deb in self._deb.values():
            deb.on, deb.since, deb.off_since = False, None, None
        self._last_t_us = self._last_seq = None
        self.valve_check.reset()
        self.climb_check.reset()
        self.thrust_check.reset()
        self._res_env = 0.0
        self.dp_k, self._cal_end_us, self._cal_n = 1.0, None, 0
        self.loss_share = 0.0
        self._next_eval_us = -1
        self._flow_kg = 0.0
        self._flow_t_us = None
        self.good_alt_m = self.alt_substitute_m = None
        self.frame_us = self._steady_us = None

    # ------------------------------------------------------------------ per frame
    def on_frame(self, smp, v) -> int:
        """Called on every frame; returns the alarm bits.

        Per frame only the time/sequence check runs and the commanded exhaust is integrated;
        the other checks run every EVAL_US of sim time, at once on a time jump, a rejected
        value or an altitude step (a full evaluation per frame cost a third of the flight loop).
        """
        t_us, seq = smp.time_us, smp.frame_seq
        fast = self._steady_us
        if fast is not None and t_us < self._next_eval_us and t_us - self._last_t_us == fast \
                and seq == self._last_seq + 1 and not smp.rejected:
            alt = smp.altitude_m
            if -ALT_STEP_M < alt - self._last_alt_m < ALT_STEP_M:
                # The steady frame: what the general path below does for it, written out.
                self._last_t_us = self._flow_t_us = self._good_alt_t_us = t_us
                self._last_seq = seq
                self._last_alt_m = self.good_alt_m = alt
                self._flow_kg += v.ecs.mdot * self._steady_s
                if self.flags & DP_SENSOR_FAULT:
                    self.dp_gas_pa = self.dp_k * self._p_gas_pa(smp) - smp.p_atm_pa
                return self.flags
        flags = self._frame(smp, v, t_us, seq)
        self._steady_us = self._steady_period_us()
        return flags

    def _steady_period_us(self) -> int | None:
        """The frame period for which the next frame takes the steady path of :meth:`on_frame`, or None:
        a learned period within the time-jump and flow-integration limits, no loss or time jump being
        judged and no altitude held off, so that the general path would only update the records."""
        fu = self.frame_us
        if (fu is None or self.loss_share or self.flags & TIME_JUMP or self.alt_substitute_m is not None
                or self._last_t_us is None or self._flow_t_us != self._last_t_us
                or self.good_alt_m != self._last_alt_m or not 0 < fu <= min(self.tjump_s * 1e6, 1_000_000)):
            return None
        self._steady_s = fu * 1e-6
        return fu

    def _frame(self, smp, v, t_us: int, seq: int) -> int:
        rejected = smp.rejected
        last_t = self._last_t_us
        if (not rejected and last_t is not None and seq == self._last_seq + 1 and t_us - last_t == self.frame_us
                and t_us - last_t <= self.tjump_s * 1e6):
            # The nominal frame (next seq, one learned period later): what _time_jump finds, without the call.
            self._last_t_us, self._last_seq = t_us, seq
            if self.loss_share:  # decays towards 0 (the formula's result when it is 0 already)
                self.loss_share += min(1.0, self.frame_us * 1e-6 / self.loss_s) * (0.0 - self.loss_share)
            jump = False
        else:
            jump = self._time_jump(t_us, seq) or bool(rejected & _TIME_CHANNELS)
        fu = self._flow_t_us
        if fu is not None and 0 < t_us - fu <= 1_000_000:
            self._flow_kg += v.ecs.mdot * ((t_us - fu) * 1e-6)  # the flow the ECS commanded (<= 0: out)
        self._flow_t_us = t_us
        alt_step = smp.altitude_m - self._last_alt_m
        self._last_alt_m = smp.altitude_m
        # A GPS altitude step no airship makes in one frame is held off (the last good altitude is used)
        # for up to ALT_HOLD_US; a lasting offset is accepted after that (ALT_MISMATCH stays raised).
        good = self.good_alt_m
        if good is not None and not -ALT_STEP_M < smp.altitude_m - good < ALT_STEP_M \
                and t_us - self._good_alt_t_us <= ALT_HOLD_US:
            self.alt_substitute_m = good
        else:
            self.alt_substitute_m = None
            self.good_alt_m, self._good_alt_t_us = smp.altitude_m, t_us
        if t_us < self._next_eval_us and not jump and not smp.rejected and not (self.flags & TIME_JUMP) \
                and -ALT_STEP_M < alt_step < ALT_STEP_M:
            if self.flags & DP_SENSOR_FAULT:
                self.dp_gas_pa = self.dp_k * self._p_gas_pa(smp) - smp.p_atm_pa
            return self.flags
        self._next_eval_us = t_us + EVAL_US
        return self._evaluate(smp, v, t_us, jump)

    def _p_gas_pa(self, smp) -> float:
        """P_in from the helium side of eq 31: M_HE_KG R_He T_He over the volume the ballonet leaves."""
        v_he = self.volume - smp.ballonet_volume_m3
        return self.m_he * self.r_he * smp.t_he_k / v_he if v_he > 0.0 else math.nan

    def _evaluate(self, smp, v, t_us: int, jump: bool) -> int:
        t = t_us * 1e-6
        d = self._deb
        delay = self.delay_s
        flags = 0
        # ΔP against the gas state (eq 31 on the helium side), scaled by the calibration k.
        p_gas = self._p_gas_pa(smp)
        dp = self.dp_raw_pa = smp.dp_pa
        deb = d[DP_SENSOR_FAULT]
        stand_in = smp.rejected & ~TELEMETRY_CHANNELS  # held values the models read (telemetry ones they do not)
        self._calibrate(smp, p_gas, t_us, deb.on or jump or bool(stand_in))
        dp_gas = self.dp_gas_pa = self.dp_k * p_gas - smp.p_atm_pa
        res = self.dp_residual_pa = dp - dp_gas
        if smp.failed & _DP_CHANNELS:
            deb.on = True  # the frame validation gave up on the ΔP sensor: the gas state takes over at once
        if deb.on:
            flags |= DP_SENSOR_FAULT  # latched: a sensor found wrong stays distrusted for the flight
        elif not -self.dp_res <= res <= self.dp_res or deb.since is not None:
            if deb.update(not -self.dp_res <= res <= self.dp_res, t, self.dp_res_s, math.inf):
                flags |= DP_SENSOR_FAULT
        deb = d[ALT_MISMATCH]
        h_p = pressure_altitude_m(smp.p_atm_pa)
        err = smp.altitude_m - h_p
        bad = not -self.alt_err <= err <= self.alt_err or bool(smp.rejected & _ALT_CHANNELS)
        trusted = not (jump or smp.rejected & _CLIMB_CHANNELS or self.alt_substitute_m is not None)
        bad = self.climb_check.update(t, smp.altitude_m, smp.climb_mps, h_p, trusted) or bad  # always fed
        if (bad or deb.on) and deb.update(bad, t, 0.0, delay):
            flags |= ALT_MISMATCH
        lo, hi = self.t_min, self.t_max
        bad = not (lo <= smp.t_air_k <= hi and lo <= smp.t_he_k <= hi and lo <= smp.t_atm_k <= hi
                   and lo <= smp.film_t_min_k <= hi and lo <= smp.film_t_mean_k <= hi and lo <= smp.film_t_max_k <= hi)
        bad = bad or bool(smp.rejected & _TEMP_CHANNELS)
        deb = d[TEMP_IMPLAUSIBLE]
        if (bad or deb.on) and deb.update(bad, t, 0.0, delay):
            flags |= TEMP_IMPLAUSIBLE
        deb = d[TIME_JUMP]
        if (jump or deb.on) and deb.update(jump, t, 0.0, delay):
            flags |= TIME_JUMP
        bad = self.loss_share * 100.0 > self.loss_pct
        deb = d[FRAME_LOSS]
        if (bad or deb.on) and deb.update(bad, t, 0.0, delay):
            flags |= FRAME_LOSS
        # A valve fault leaves the gas state consistent with the ΔP sensor; a sensor fault does not.
        env = abs(res) if not abs(res) <= self._res_env else self._res_env * 0.95 + 0.05 * abs(res)
        self._res_env = env if env == env else math.inf
        doubt = flags & (DP_SENSOR_FAULT | TEMP_IMPLAUSIBLE) or jump or stand_in or not env <= 0.25 * self.dp_res
        dm_air, self._flow_kg = self._flow_kg, 0.0  # the exhaust commanded since the last evaluation
        bad = self.valve_check.update(smp, v, doubt, dm_air)
        deb = d[VALVE_INEFFECTIVE]
        if (bad or deb.on) and deb.update(bad, t, 0.0, delay):
            flags |= VALVE_INEFFECTIVE
        bad = self.thrust_check.update(smp, v, t)
        deb = d[THRUST_INEFFECTIVE]
        if (bad or deb.on) and deb.update(bad, t, 0.0, delay):
            flags |= THRUST_INEFFECTIVE
        self.flags = flags
        return flags

    def _calibrate(self, smp, p_gas: float, t_us: int, doubt: bool) -> None:
        """k = P_in measured / P_in of the gas state: the mean over the first PLS_DP_CAL_S of trusted
        evaluations, then a PLS_DP_TRK_S low-pass while the ΔP sensor is trusted and agrees (see the module doc)."""
        ratio = (smp.p_atm_pa + smp.dp_pa) / p_gas if p_gas > 0.0 else math.nan
        if doubt or not K_MIN <= ratio <= K_MAX:
            return  # a ratio no fill error explains is left for the residual to judge
        end = self._cal_end_us
        if end is None:
            end = self._cal_end_us = t_us + int(self.cal_s * 1e6)
        if t_us <= end:
            self._cal_n += 1
            self.dp_k += (ratio - self.dp_k) / self._cal_n
            self._cal_t_us = t_us
            return
        last = self._cal_t_us
        self._cal_t_us = t_us
        if not -0.25 * self.dp_res <= smp.dp_pa - (self.dp_k * p_gas - smp.p_atm_pa) <= 0.25 * self.dp_res:
            return  # departing: a fault, not a calibration error; the residual grows on
        dt = (t_us - last) * 1e-6
        if 0.0 < dt <= 2.0:
            self.dp_k += dt / (self.trk_s + dt) * (ratio - self.dp_k)

    def _time_jump(self, t_us: int, seq: int) -> bool:
        last_t, last_seq = self._last_t_us, self._last_seq
        self._last_t_us, self._last_seq = t_us, seq
        if last_t is None:
            return False
        dt_us, dseq = t_us - last_t, seq - last_seq
        if dseq >= 1 and self.frame_us is not None and dt_us > 0:
            # share of frames lost, weighted over PLS_LOSS_S: each arrival stands for dseq frame slots
            w = min(1.0, dseq * self.frame_us * 1e-6 / self.loss_s)
            self.loss_share += w * ((dseq - 1) / dseq - self.loss_share)
        if dt_us < 0:
            self.reanchor = True
            return True
        if dt_us > self.tjump_s * 1e6 and dseq <= 1:
            return True
        if dseq == 1 and dt_us > 0 and self.frame_us is None:
            self.frame_us = dt_us
        fu = self.frame_us
        if fu is None or dseq < 1:
            return dseq < 0 or (dseq == 0 and dt_us > 0)
        return abs(dt_us - dseq * fu) > max(fu // 2, 1000) and (dseq > 1 or dt_us > self.tjump_s * 1e6)
