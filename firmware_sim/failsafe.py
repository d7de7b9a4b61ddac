"""Failsafes with configurable actions (FS_* parameters, in the manner of ArduPilot's FS_GCS_* / PX4's NAV_DLL_ACT).

Sources (each with its action parameter):

==============  ==============================================================  ===============
source          trigger                                                         action param
==============  ==============================================================  ===============
GCS link        FS_GCS_ENABLE = 1 and no GCS heartbeat for FS_GCS_TIMEOUT        FS_GCS_ACTION
                (sim time, and wall time too so a lockstep run at 1000x does
                not starve a 1 Hz GCS); counts only after a first heartbeat
sensor loss     SENSOR_TIMEOUT (no plant frames for SENS_TIMEOUT_S) or          FS_SENS_ACTION
                SENSOR_REJECTED (a measured channel failing validation for
                FS_SENS_REJ_S; time, frame_seq and ΔP / P_in do not count:
                TIME_JUMP and DP_SENSOR_FAULT cover them; nor do the
                telemetry-only T_atm, film temperatures and lat/lon)
bad sensor      DP_SENSOR_FAULT or TEMP_IMPLAUSIBLE                             FS_PLS_ACTION
ΔP band         DP_OUT_OF_BAND for FS_DP_TIMEOUT                                FS_DP_ACTION
valve           VALVE_INEFFECTIVE                                               FS_VLV_ACTION
thrust          THRUST_INEFFECTIVE                                              FS_THR_ACTION
==============  ==============================================================  ===============

Actions, for this airship:

* 0 continue: the mission goes on; the failsafe is only reported.
* 1 hold altitude: ASCENT/DECELERATION -> HOLD at the current altitude. The FCS holds
  h (climb reference -HOLD_KH (h - h_hold)), the ECS keeps ΔP. Stopping the climb stops
  the expansion of the gas as P_atm falls, which is what drives ΔP up during the ascent.
* 2 abort the ascent: -> ABORT. Thrust goes to its safe state THR_MIN_N (0 N); the
  airship, heavier than air (B < 0), descends under its own weight; P_atm rises, so ΔP
  falls and the ECS closes the valve (it cannot blow air back in: ΔP may leave the band
  at the low side, which the vehicle reports).

Valve safe state: closed, whenever ΔP is unknown (see firmware_sim.plausibility: the
ECS flies on the gas-state ΔP while the ΔP sensor is in doubt). Thrust safe state:
THR_MIN_N. Several sources may be active; the strongest action wins (abort > hold >
continue). A failsafe does not undo itself when its cause clears: the operator resumes
(takeoff from HOLD), as with ArduPilot. While any source is active the FAILSAFE alarm
bit is set and HEARTBEAT.system_status reads CRITICAL (EMERGENCY in ABORT); each
trigger sends a STATUSTEXT naming the source and the action.
"""

from __future__ import annotations

import logging

from firmware_sim import phases
from firmware_sim.plausibility import TELEMETRY_CHANNELS
from firmware_sim.records import SensorChannel
from mavlink_dialect.contract import Severity
from firmware_sim.alarms import (DP_OUT_OF_BAND, DP_SENSOR_FAULT, FAILSAFE, GCS_LINK_LOST, SENSOR_REJECTED, SENSOR_TIMEOUT,
                                 TEMP_IMPLAUSIBLE, THRUST_INEFFECTIVE, VALVE_INEFFECTIVE)

log = logging.getLogger(__name__)
#: Failed channels that are no sensor loss: time and frame_seq (the data are good, TIME_JUMP reports
#: it), ΔP / P_in (the ECS flies on the gas-state ΔP, DP_SENSOR_FAULT reports it) and the telemetry-only
#: channels (no controller or check reads them; SENSOR_REJECTED still reports them).
_NOT_LOSS = int(SensorChannel.TIME | SensorChannel.FRAME_SEQ | SensorChannel.DP | SensorChannel.P_IN) \
    | TELEMETRY_CHANNELS

CONTINUE, HOLD, ABORT = 0, 1, 2
ACTION_NAMES = ("continue", "hold altitude", "abort the ascent")
SEV_EMERGENCY, SEV_CRITICAL = Severity.EMERGENCY.value, Severity.CRITICAL.value  # MAV_SEVERITY
MASK = GCS_LINK_LOST | FAILSAFE
#: source -> (alarm bits, action parameter)
SOURCES = {
    "sensor loss": (SENSOR_TIMEOUT | SENSOR_REJECTED, "FS_SENS_ACTION"),
    "bad sensor data": (DP_SENSOR_FAULT | TEMP_IMPLAUSIBLE, "FS_PLS_ACTION"),
    "dP out of band": (DP_OUT_OF_BAND, "FS_DP_ACTION"),
    "valve fault": (VALVE_INEFFECTIVE, "FS_VLV_ACTION"),
    "thrust fault": (THRUST_INEFFECTIVE, "FS_THR_ACTION"),
}


class FailsafeManager:
    def __init__(self, params, vehicle):
        self.params = params
        self.v = vehicle
        self.active: dict[str, int] = {}  # source -> action taken
        self.log: list[tuple[float, str, int]] = []  # (t, source, action) of every trigger
        self._dp_since: float | None = None
        self._bits = GCS_LINK_LOST | FAILSAFE
        for bits, _ in SOURCES.values():
            self._bits |= bits
        self._reload()
        params.add_listener(lambda name, value: self._reload())

    def _reload(self) -> None:
        self.gcs_enabled = self.params.get("FS_GCS_ENABLE") >= 1

    def reset(self) -> None:
        self.active.clear()
        self._dp_since = None

    def update(self, t_s: float, gcs_silence_s=None) -> None:
        """Evaluate the sources on the current alarm flags; trigger new ones; keep the alarm bits.

        ``gcs_silence_s``: callable giving the seconds since the last GCS heartbeat (None before one).
        """
        v = self.v
        flags = v.alarms.flags
        if not flags & self._bits and not self.active and not self.gcs_enabled:
            self._dp_since = None  # ΔP is in band: an excursion's FS_DP_TIMEOUT starts afresh
            return  # the nominal case, every frame
        if flags & SENSOR_REJECTED and not v.status.sensors_failed & ~_NOT_LOSS:
            flags &= ~SENSOR_REJECTED  # time / frame_seq (TIME_JUMP) or ΔP (DP_SENSOR_FAULT): not a loss
        g = self.params.get
        silence = gcs_silence_s() if self.gcs_enabled and gcs_silence_s is not None else None
        now: dict[str, int] = {}
        for name, (bits, param) in SOURCES.items():
            if flags & bits:
                if bits == DP_OUT_OF_BAND:
                    self._dp_since = t_s if self._dp_since is None else self._dp_since
                    if t_s - self._dp_since < g("FS_DP_TIMEOUT"):
                        continue
                now[name] = int(g(param))
            elif bits == DP_OUT_OF_BAND:
                self._dp_since = None
        gcs_lost = silence is not None and silence > g("FS_GCS_TIMEOUT") and v.phase != phases.IDLE
        if gcs_lost:
            now["GCS link lost"] = int(g("FS_GCS_ACTION"))
        for name, action in now.items():
            if name not in self.active:
                self._trigger(t_s, name, action)
        self.active = now
        v.alarms.set_external(MASK, (GCS_LINK_LOST if gcs_lost else 0) | (FAILSAFE if now else 0),
                              v.sample.altitude_m, t_s)

    def _trigger(self, t_s: float, source: str, action: int) -> None:
        v = self.v
        self.log.append((t_s, source, action))
        ph = v.phase
        where = f" at {v.sample.altitude_m:.0f} m"
        if action == ABORT and ph not in (phases.IDLE, phases.ABORT):
            v._emit(SEV_EMERGENCY, f"FAILSAFE {source}: abort{where}")
            v.machine.go(phases.ABORT, f"failsafe {source}")
        elif action == HOLD and ph in (phases.ASCENT, phases.DECELERATION):
            v._emit(SEV_CRITICAL, f"FAILSAFE {source}: hold{where}")
            v.hold_alt_m, v.hold_at_ceiling = v.sample.altitude_m, False
            v.machine.go(phases.HOLD, f"failsafe {source}: hold at {v.sample.altitude_m:.0f} m")
        else:
            v._emit(SEV_CRITICAL, f"FAILSAFE {source}: {ACTION_NAMES[action]} ({phases.NAMES[ph]}){where}")
