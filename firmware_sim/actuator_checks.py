"""Plausibility checks on the actuators: did the valve and the thrust do what was commanded.

The :class:`~firmware_sim.plausibility.PlausibilityMonitor` runs them at each full evaluation and debounces
their verdicts into alarms (dialect AIRSHIP_ALARM); each keeps its own state and PLS_* parameters:

* VALVE_INEFFECTIVE (:class:`ValveCheck`): P_in changes by what the valve's commanded exhaust and the
  measured gas temperatures predict, from P_in V = m_air R_air T_air + m_He R_He T_He:
  dP_in = (R_air T_air dm_air + m_air R_air dT_air + m_He R_He dT_He) / V with
  dm_air the ECS's commanded flow × dt. The measured minus the predicted change of P_in
  over the last PLS_VLV_S beyond ±(PLS_VLV_RES_PA + PLS_VLV_REL × the predicted exhaust effect)
  raises it: ΔP rising although the valve was
  commanded open (stuck closed) or falling faster than commanded (stuck open, air leak).
  Not judged while the ΔP sensor itself is in doubt (DP_SENSOR_FAULT, or its gas-state
  residual above a quarter of PLS_DP_RES_PA: a valve fault leaves the ΔP sensor and the
  gas state consistent, a sensor fault does not), nor below PLS_VLV_MIN_M3 of ballonet
  air (there the ballonet-empty alarm speaks).
* THRUST_INEFFECTIVE (:class:`ThrustCheck`): in flight the B - D estimate (M a - T_commanded) changes only
  slowly (venting ~0.5 N/s); when it departs from its own PLS_THR_S low-pass by more
  than PLS_THR_RES_N, the commanded thrust did not act (lost or capped).
  It weighs the thrust against the measured acceleration, so it is not judged while frame validation
  rejects the accelerometer (the estimate then runs on a held value and moves with every thrust change),
  nor for 2 PLS_THR_S after takeoff or after the accelerometer is trusted again (the estimate settles).
  An accelerometer that reads wrong but valid moves the estimate exactly as a thrust fault would, and is
  reported as one: a bias step b shifts B - D by M b (raised from about 0.045 m/s² at 920 kg with the default
  filters); the FCS then flies on that B - D, b / FCS_K1 off its climb reference.
"""

from __future__ import annotations

import math
from collections import deque

from firmware_sim import phases
from firmware_sim.records import SensorChannel

_ACCEL = SensorChannel.ACCEL_UP.value


class ValveCheck:
    def __init__(self):
        self.residual_pa = 0.0
        self._prev: tuple | None = None  # (p_in, t_air, t_he, t_us)
        self._win: deque = deque()  # (t_us, p_in, cumulative predicted change, cumulative exhaust) over PLS_VLV_S

    def reload(self, get) -> None:
        self.vlv_res, self.vlv_s, self.vlv_rel = get("PLS_VLV_RES_PA"), get("PLS_VLV_S"), get("PLS_VLV_REL")
        self.m_he, self.volume, self.vlv_min_m3 = get("M_HE_KG"), get("HULL_VOL_M3"), get("PLS_VLV_MIN_M3")
        self.r_air, self.r_he = get("R_AIR_JKGK"), get("R_HE_JKGK")  # the vehicle's (R_air as the ECS uses it)

    def reset(self) -> None:
        self._prev = None
        self._win.clear()
        self.residual_pa = 0.0

    def update(self, smp, v, dp_doubt, dm_air: float) -> bool:
        """Windowed: (P_in now - P_in a window ago) - (predicted change over the window); sensor noise
        enters only through the two end points, so it does not accumulate. ``dm_air``: the exhaust the ECS
        commanded since the last evaluation (kg, <= 0)."""
        t_us = smp.time_us
        p_in, t_air, t_he = smp.p_atm_pa + smp.dp_pa, smp.t_air_k, smp.t_he_k
        prev = self._prev
        win = self._win
        if dp_doubt or not (p_in > 0 and t_air > 0 and t_he > 0) or smp.ballonet_volume_m3 < self.vlv_min_m3:
            self._prev = None  # start afresh once the data are trusted again
            win.clear()
            self.residual_pa = 0.0
            return False
        self._prev = (p_in, t_air, t_he, t_us)
        if prev is None:
            win.clear()
            win.append((t_us, p_in, 0.0, 0.0))
            return False
        dt = (t_us - prev[3]) * 1e-6
        if not 0.0 < dt <= 2.0:
            win.clear()
            win.append((t_us, p_in, 0.0, 0.0))
            return False
        r_air = self.r_air
        exhaust = r_air * t_air * dm_air / self.volume
        pred = exhaust + (v.est.m_air_kg * r_air * (t_air - prev[1]) + self.m_he * self.r_he * (t_he - prev[2])) / self.volume
        last = win[-1]
        cum, cum_exhaust = last[2] + pred, last[3] + exhaust
        win.append((t_us, p_in, cum, cum_exhaust))
        horizon = t_us - self.vlv_s * 1e6
        while len(win) > 2 and win[1][0] <= horizon:
            win.popleft()
        t0, p0, c0, e0 = win[0]
        r = (p_in - p0) - (cum - c0)
        self.residual_pa = r if math.isfinite(r) else 0.0
        # The valve's true flow coefficient is known only roughly: a valve that vents within PLS_VLV_REL of
        # its modelled effect over the window works; stuck shut, stuck open or a leak depart by far more.
        tolerance = self.vlv_res + self.vlv_rel * abs(cum_exhaust - e0)
        return t_us - t0 >= 0.5 * self.vlv_s * 1e6 and abs(self.residual_pa) > tolerance


class ThrustCheck:
    def __init__(self):
        self._bd_slow: float | None = None  # B - D estimate low-passed with PLS_THR_S
        self._bd_t = 0.0
        self._accel_bad_t: float | None = None  # last evaluation with the accelerometer rejected (sim time)

    def reload(self, get) -> None:
        self.thr_res, self.thr_s = get("PLS_THR_RES_N"), get("PLS_THR_S")

    def reset(self) -> None:
        self._bd_slow = self._accel_bad_t = None

    def update(self, smp, v, t: float) -> bool:
        if (smp.rejected | smp.failed) & _ACCEL:
            self._bd_slow, self._accel_bad_t = None, t  # no trusted acceleration: nothing to weigh the thrust by
            return False
        bad_t = self._accel_bad_t
        if v.machine.phase not in phases.THRUST_ACTIVE or smp.altitude_m <= phases.ON_GROUND_M or not v.est.initialised \
                or v.t_takeoff_s is None or t - v.t_takeoff_s < 2.0 * self.thr_s \
                or (bad_t is not None and t - bad_t < 2.0 * self.thr_s):
            self._bd_slow = None
            return False
        bd = v.est.bd_n
        if not math.isfinite(bd):
            return True
        slow = self._bd_slow
        if slow is None:
            self._bd_slow, self._bd_t = bd, t
            return False
        dt = t - self._bd_t
        self._bd_t = t
        if dt > 0.0:
            slow += dt / (self.thr_s + dt) * (bd - slow)
            self._bd_slow = slow
        return abs(bd - slow) > self.thr_res
