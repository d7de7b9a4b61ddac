"""Telemetry streams on sim-time intervals, MESSAGE_INTERVAL and one-shot requests.

Every stream is an interval in simulated microseconds: a 10 Hz stream sends ten
messages per simulated second at any speed-up. A stream never bursts to catch
up: if a tick comes late, the message goes out once and the schedule restarts
from now. HEARTBEAT additionally goes out after one wall second without one, so
a GCS keeps the link while the simulation is stalled (for example waiting for a
plant frame in lockstep).

Message contents:
SYS_STATUS (sensor health), GPS_RAW_INT (the GPS fix a ground station's GPS indicator reads: 3D while
the GPS channel is healthy, no fix otherwise; accuracy, speed and satellites "unknown"), GLOBAL_POSITION_INT (launch-site lat/lon, altitude,
vz = -climb), VFR_HUD (climb, throttle = thrust / THR_MAX), SCALED_PRESSURE
(press_abs = P_atm, press_diff = dP, hPa), ALTITUDE, ENVELOPE_STATUS,
FILM_TEMPERATURE_MAP, MISSION_CURRENT, EXTENDED_SYS_STATE (landed state), HOME_POSITION
(the launch site, fixed at arming); SYSTEM_TIME on request or by interval.

Conventions clients build on: HEARTBEAT.custom_mode is the phase in the layout of
``mavlink_dialect.modes`` (so MAVSDK and QGC name it); SYS_STATUS reports only the
sensors the vehicle has, plus PREARM_CHECK (healthy when arming would pass) and, as
ArduPilot does, a healthy-but-absent GEOFENCE bit (no fence means no breach); the
battery fields say "not measured" (voltage UINT16_MAX, current -1, remaining -1).
"""

from __future__ import annotations

import logging
import math
import struct
from operator import attrgetter
from typing import Callable

from firmware_sim.services.stream_fields import field_float as _f, field_floats as _floats, makers
from firmware_sim.services.vehicle_state import (SYS_HEALTH_ALWAYS, SYS_PRESENT, landed_state, sensor_health,
                                                 system_status)
from mavlink_dialect import mavlink
from mavlink_dialect.modes import custom_mode
from mavlink_dialect.fastcodec import LinkCodec

log = logging.getLogger(__name__)

M = mavlink
HZ = 1_000_000
#: Sim-time default intervals (µs) (docs/contracts.md#streams); -1 = off until a GCS asks.
DEFAULT_INTERVALS_US: dict[int, int] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: HZ,
    M.MAVLINK_MSG_ID_SYS_STATUS: HZ,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: HZ // 2,
    M.MAVLINK_MSG_ID_VFR_HUD: HZ // 2,
    M.MAVLINK_MSG_ID_SCALED_PRESSURE: HZ // 2,
    M.MAVLINK_MSG_ID_ALTITUDE: HZ // 2,
    M.MAVLINK_MSG_ID_ENVELOPE_STATUS: HZ // 2,
    M.MAVLINK_MSG_ID_FILM_TEMPERATURE_MAP: 10 * HZ,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: HZ,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: HZ,
    M.MAVLINK_MSG_ID_HOME_POSITION: 5 * HZ,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: HZ,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: HZ,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: -1,
}
#: The fastest stream accepted by SET_MESSAGE_INTERVAL (1 kHz sim time).
MIN_INTERVAL_US = 1000
HEARTBEAT_WALL_FLOOR_S = 1.0

UINT16_UNKNOWN = 0xFFFF


_HEARTBEAT = M.MAVLINK_MSG_ID_HEARTBEAT
_SYS_STATUS = M.MAVLINK_MSG_ID_SYS_STATUS
_GLOBAL_POSITION_INT = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
_VFR_HUD = M.MAVLINK_MSG_ID_VFR_HUD
_SCALED_PRESSURE = M.MAVLINK_MSG_ID_SCALED_PRESSURE
_ALTITUDE = M.MAVLINK_MSG_ID_ALTITUDE
_ENVELOPE_STATUS = M.MAVLINK_MSG_ID_ENVELOPE_STATUS
_FILM_TEMPERATURE_MAP = M.MAVLINK_MSG_ID_FILM_TEMPERATURE_MAP
_MISSION_CURRENT = M.MAVLINK_MSG_ID_MISSION_CURRENT
_EXTENDED_SYS_STATE = M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
_HOME_POSITION = M.MAVLINK_MSG_ID_HOME_POSITION
_BATTERY_STATUS = M.MAVLINK_MSG_ID_BATTERY_STATUS
_SYSTEM_TIME = M.MAVLINK_MSG_ID_SYSTEM_TIME
_GPS_RAW_INT = M.MAVLINK_MSG_ID_GPS_RAW_INT
_GPS_HEALTHY = M.MAV_SYS_STATUS_SENSOR_GPS
_FIX_3D, _NO_FIX = M.GPS_FIX_TYPE_3D_FIX, M.GPS_FIX_TYPE_NO_FIX
_BASE_MODE = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
_BASE_MODE_ARMED = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_SAFETY_ARMED
_MAVLINK_VERSION = 3  # HEARTBEAT.mavlink_version, as heartbeat_encode defaults it
_NAN = float("nan")
#: ENVELOPE_STATUS's float fields, in its field order.
_ENVELOPE_FLOATS = attrgetter(
    "dp_pa", "dp_ref_pa", "p_in_pa", "p_atm_pa", "t_air_k", "t_he_k", "t_atm_k", "film_t_min_k", "film_t_mean_k",
    "film_t_max_k", "m_air_kg", "m_air_rate_kgps", "valve_opening", "thrust_n", "climb_mps", "climb_ref_mps",
    "altitude_m")
_POSITION = attrgetter("lat_deg", "lon_deg", "altitude_m", "climb_mps")
_HUD = attrgetter("thrust_max_n", "thrust_n", "altitude_m", "climb_mps")
_PRESSURES = attrgetter("t_atm_k", "p_atm_pa", "dp_pa")
_BATTERY_ARGS = (0, M.MAV_BATTERY_FUNCTION_UNKNOWN, M.MAV_BATTERY_TYPE_UNKNOWN, 0x7FFF, [UINT16_UNKNOWN] * 10, -1, -1,
                 -1, -1)


class Streams:
    """Owns the per-message intervals of one ground link."""

    def __init__(self, gl, fast: bool | None = None):
        """``fast``: stream packed payloads (default: when the link encodes bytes itself and does not sign)."""
        self.gl = gl  # GroundLink: .mav, .send(), .vehicle, .clock, .time_us, .link, .signing
        if fast is None:
            fast = isinstance(getattr(gl.link, "codec", None), LinkCodec) and getattr(gl, "signing", None) is None
        self._fast = fast
        self._mk = makers(fast, DEFAULT_INTERVALS_US)
        #: msg id -> (inputs, packed message) of messages that rarely change; a packed message is immutable,
        #: so on a byte link it is sent again while its inputs are the same.
        self._memo: dict[int, tuple] = {}
        self.intervals_us = dict(DEFAULT_INTERVALS_US)
        self._next_due_us: dict[int, int] = {}
        self._active: list[tuple[int, int]] | None = None  # (msg id, interval) of the streams on, in order
        self._earliest_due_us = 0  # skip the scan until the first stream is due
        self._last_heartbeat_wall_s: float | None = None
        self._home: tuple[float, float, float] | None = None  # lat, lon (deg), altitude (m), set at arming
        self._was_armed = False
        self._builders: dict[int, Callable] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._heartbeat,
            M.MAVLINK_MSG_ID_SYS_STATUS: self._sys_status,
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._global_position_int,
            M.MAVLINK_MSG_ID_VFR_HUD: self._vfr_hud,
            M.MAVLINK_MSG_ID_SCALED_PRESSURE: self._scaled_pressure,
            M.MAVLINK_MSG_ID_ALTITUDE: self._altitude,
            M.MAVLINK_MSG_ID_ENVELOPE_STATUS: self._envelope_status,
            M.MAVLINK_MSG_ID_FILM_TEMPERATURE_MAP: self._film_map,
            M.MAVLINK_MSG_ID_MISSION_CURRENT: self._mission_current,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self._extended_sys_state,
            M.MAVLINK_MSG_ID_HOME_POSITION: self._home_position,
            M.MAVLINK_MSG_ID_BATTERY_STATUS: self._battery_status,
            M.MAVLINK_MSG_ID_SYSTEM_TIME: self._system_time,
            M.MAVLINK_MSG_ID_GPS_RAW_INT: self._gps_raw_int,
            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda tel: self.gl.autopilot_version(),
        }

    # --- scheduling -------------------------------------------------------------------
    def service(self, time_us: int) -> None:
        armed = bool(self.gl.vehicle.armed)
        if armed != self._was_armed:  # home is where the vehicle armed (ArduPilot, PX4)
            self._was_armed, self._home = armed, None
            if armed:
                self.home(self.gl.telemetry())
        if time_us >= self._earliest_due_us:
            self._send_due(time_us)
        last = self._last_heartbeat_wall_s
        if last is not None and self.gl.now_s - last >= HEARTBEAT_WALL_FLOOR_S:
            self._emit(M.MAVLINK_MSG_ID_HEARTBEAT, self.gl.telemetry())

    def _send_due(self, time_us: int) -> None:
        active = self._active
        if active is None:
            active = self._active = [(k, v) for k, v in self.intervals_us.items() if v > 0]
        next_due, builders = self._next_due_us, self._builders
        tel = None
        out: list = []
        earliest = 2**62
        for msg_id, interval in active:
            due = next_due.get(msg_id)
            if due is None or time_us >= due:
                if tel is None:
                    tel = self.gl.telemetry()
                try:  # what _emit does, without a call per message
                    msg = builders[msg_id](tel)
                except (ArithmeticError, ValueError, TypeError, struct.error) as exc:
                    self._not_built(msg_id, exc)
                    msg = None
                if msg is not None:
                    if msg_id == _HEARTBEAT:
                        self._last_heartbeat_wall_s = self.gl.now_s
                    out.append(msg)
                nxt = (due if due is not None else time_us) + interval
                due = next_due[msg_id] = nxt if nxt > time_us else time_us + interval
            if due < earliest:
                earliest = due
        self._earliest_due_us = earliest
        self.gl.send_all(out)

    def _not_built(self, msg_id: int, exc: Exception) -> None:
        # one bad value drops that one message, never the link or the process
        self.gl.stats["tx_build_failed"] = self.gl.stats.get("tx_build_failed", 0) + 1
        log.warning("message %d not built: %s", msg_id, exc)

    def _emit(self, msg_id: int, tel) -> bool:
        try:
            msg = self._builders[msg_id](tel)
        except (ArithmeticError, ValueError, TypeError, struct.error) as exc:  # e.g. int(round(nan))
            self._not_built(msg_id, exc)
            return False
        if msg is None:
            return False
        if msg_id == _HEARTBEAT:
            self._last_heartbeat_wall_s = self.gl.clock.monotonic_s()
        self.gl.send(msg)
        return True

    def restart(self) -> None:
        """Sim time restarted: every stream is due on the next tick (the intervals set are kept)."""
        self._next_due_us.clear()
        self._earliest_due_us = 0

    # --- MESSAGE_INTERVAL protocol ----------------------------------------------------
    def known(self, msg_id: int) -> bool:
        return msg_id in self._builders

    def set_interval(self, msg_id: int, interval_us: float) -> tuple[int, str]:
        """MAV_CMD_SET_MESSAGE_INTERVAL: -1 disables, 0 restores the default."""
        if msg_id not in self._builders or msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return M.MAV_RESULT_DENIED, f"message {msg_id} cannot be streamed"
        if not math.isfinite(interval_us):
            return M.MAV_RESULT_DENIED, "interval is not a number"
        # Checked before int(): a fraction of a µs must not truncate to 0 (default) or -0.5 to "default".
        if 0 < interval_us < MIN_INTERVAL_US:
            return M.MAV_RESULT_DENIED, f"interval {interval_us:g} us below {MIN_INTERVAL_US} us"
        if interval_us < 0 and interval_us != -1:
            return M.MAV_RESULT_DENIED, f"interval {interval_us:g} us invalid"
        interval = int(interval_us)
        if interval == 0:
            interval = DEFAULT_INTERVALS_US.get(msg_id, -1)
        elif interval < 0:
            if interval != -1:
                return M.MAV_RESULT_DENIED, f"interval {interval} us invalid"
        elif interval < MIN_INTERVAL_US:
            return M.MAV_RESULT_DENIED, f"interval {interval} us below {MIN_INTERVAL_US} us"
        self.intervals_us[msg_id] = interval
        self._active = None
        self._next_due_us.pop(msg_id, None)  # first message on the next tick
        self._earliest_due_us = 0
        return M.MAV_RESULT_ACCEPTED, ""

    def interval_us(self, msg_id: int) -> int:
        """For MESSAGE_INTERVAL: the interval, -1 if off, 0 if the message is not available."""
        if msg_id not in self._builders or msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return 0
        return self.intervals_us.get(msg_id, -1)

    def send_once(self, msg_id: int) -> bool:
        """MAV_CMD_REQUEST_MESSAGE; False if this vehicle cannot produce msg_id."""
        if msg_id not in self._builders:
            return False
        return self._emit(msg_id, self.gl.telemetry())

    # --- builders: the message's fields from one telemetry snapshot -------------------------
    def _memo_hit(self, msg_id: int, inputs: tuple):
        hit = self._memo.get(msg_id)
        return hit[1] if hit is not None and hit[0] == inputs else None

    def _memo_keep(self, msg_id: int, inputs: tuple, msg):
        if self._fast:
            self._memo[msg_id] = (inputs, msg)
        return msg

    def _heartbeat(self, tel):
        phase, alarms = tel.phase, tel.alarms
        inputs = (tel.armed, phase, alarms)
        msg = self._memo_hit(_HEARTBEAT, inputs)
        if msg is not None:
            return msg
        return self._memo_keep(_HEARTBEAT, inputs, self._mk[_HEARTBEAT](
            M.MAV_TYPE_AIRSHIP, M.MAV_AUTOPILOT_GENERIC, _BASE_MODE_ARMED if tel.armed else _BASE_MODE,
            custom_mode(int(phase)), system_status(phase, alarms), _MAVLINK_VERSION))

    def _sys_status(self, tel):
        bad = self.gl.stats.get("rx_bad_frames", 0)
        overruns = getattr(tel, "loop_overruns", 0)
        inputs = (tel.sensors_healthy, getattr(tel, "sensors_rejected", 0), tel.alarms, overruns, bad)
        msg = self._memo_hit(_SYS_STATUS, inputs)
        if msg is not None:
            return msg
        health = sensor_health(tel)
        load = min(1000, int(overruns or 0))  # overruns as a crude load figure
        return self._memo_keep(_SYS_STATUS, inputs, self._mk[_SYS_STATUS](
            SYS_PRESENT, SYS_PRESENT, health | SYS_HEALTH_ALWAYS, load, UINT16_UNKNOWN, -1, -1, 0,
            bad & 0xFFFF, 0, 0, 0, 0,
        ))

    def home(self, tel) -> tuple[float, float, float] | None:
        """Launch site: fixed when the vehicle arms, the current position before that."""
        if self._home is not None and tel.armed:
            return self._home
        pos = (_f(tel.lat_deg), _f(tel.lon_deg), _f(tel.altitude_m))
        if not all(math.isfinite(v) for v in pos):
            return self._home
        self._home = pos if tel.armed else None
        return pos

    def _extended_sys_state(self, tel):
        home = self.home(tel)
        agl = _f(tel.altitude_m) - home[2] if home is not None else _NAN
        return self._mk[_EXTENDED_SYS_STATE](M.MAV_VTOL_STATE_UNDEFINED, landed_state(tel.phase, agl))

    def _battery_status(self, tel):
        msg = self._memo_hit(_BATTERY_STATUS, ())
        return msg if msg is not None else self._memo_keep(_BATTERY_STATUS, (), self._mk[_BATTERY_STATUS](*_BATTERY_ARGS))

    def _home_position(self, tel):
        home = self.home(tel)
        if home is None:
            return None
        lat, lon, alt = home
        return self._mk[_HOME_POSITION](
            int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), 0.0, 0.0, 0.0,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self.gl.time_us,
        )

    def _global_position_int(self, tel):
        lat, lon, alt, climb = _POSITION(tel)
        try:  # finite numbers (what the vehicle reports); anything else below
            return self._mk[_GLOBAL_POSITION_INT](
                self.gl.time_boot_ms, int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
                int(round(alt * 1000)), 0, 0, max(-32768, min(32767, int(round(-climb * 100)))), 0xFFFF)
        except (TypeError, ValueError, OverflowError):
            pass
        lat, lon, alt, climb = _floats((lat, lon, alt, climb))
        lat = int(round(lat * 1e7)) if math.isfinite(lat) else 0
        lon = int(round(lon * 1e7)) if math.isfinite(lon) else 0
        alt_mm = int(round(alt * 1000)) if math.isfinite(alt) else 0
        vz = int(round(-climb * 100)) if math.isfinite(climb) else 0
        return self._mk[_GLOBAL_POSITION_INT](
            self.gl.time_boot_ms, lat, lon, alt_mm, alt_mm, 0, 0, max(-32768, min(32767, vz)), 0xFFFF
        )

    def _gps_raw_int(self, tel):
        lat, lon, alt = _floats((tel.lat_deg, tel.lon_deg, tel.altitude_m))
        fix = _FIX_3D if sensor_health(tel) & _GPS_HEALTHY else _NO_FIX
        if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt)):
            fix, lat, lon, alt = _NO_FIX, 0.0, 0.0, 0.0
        # eph, epv, vel, cog UINT16_MAX and satellites UINT8_MAX: not measured (the HIL GPS gives a position only)
        return self._mk[_GPS_RAW_INT](self.gl.time_us, fix, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                      max(-2**31, min(2**31 - 1, int(round(alt * 1000)))), UINT16_UNKNOWN,
                                      UINT16_UNKNOWN, UINT16_UNKNOWN, UINT16_UNKNOWN, 0xFF, 0, 0, 0, 0, 0, 0)

    def _vfr_hud(self, tel):
        tmax, thrust, alt, climb = _HUD(tel)
        if self._fast and tmax.__class__ is thrust.__class__ is alt.__class__ is climb.__class__ is float:  # _f(x) is x
            throttle = int(round(100 * thrust / tmax)) if tmax and math.isfinite(tmax) and tmax > 0 else 0
            return self._mk[_VFR_HUD](0.0, 0.0, 0, max(0, min(100, throttle)), alt, climb)
        tmax = _f(tel.thrust_max_n)
        throttle = int(round(100 * _f(tel.thrust_n) / tmax)) if tmax and math.isfinite(tmax) and tmax > 0 else 0
        return self._mk[_VFR_HUD](0.0, 0.0, 0, max(0, min(100, throttle)), _f(tel.altitude_m), _f(tel.climb_mps))

    def _scaled_pressure(self, tel):
        t_k, p_pa, dp_pa = _PRESSURES(tel)
        if self._fast and t_k.__class__ is p_pa.__class__ is dp_pa.__class__ is float:  # _f(x) is x
            t_c = t_k - 273.15
            t_cdeg = int(round(t_c * 100)) if math.isfinite(t_c) else 0
            return self._mk[_SCALED_PRESSURE](self.gl.time_boot_ms, p_pa / 100.0, dp_pa / 100.0,
                                              max(-32768, min(32767, t_cdeg)))
        t_c = _f(tel.t_atm_k) - 273.15
        t_cdeg = int(round(t_c * 100)) if math.isfinite(t_c) else 0
        return self._mk[_SCALED_PRESSURE](
            self.gl.time_boot_ms, _f(tel.p_atm_pa) / 100.0, _f(tel.dp_pa) / 100.0, max(-32768, min(32767, t_cdeg))
        )

    def _altitude(self, tel):
        h = _f(tel.altitude_m)
        return self._mk[_ALTITUDE](self.gl.time_us, h, h, h, h, _NAN, _NAN)

    def _envelope_status(self, tel):
        values = _ENVELOPE_FLOATS(tel)
        tail = (int(tel.alarms) & 0xFFFF, int(tel.phase))
        if self._fast:  # struct packs a float field as float(x): the bytes of _f(x), unless x is None or odd
            try:
                return self._mk[_ENVELOPE_STATUS](self.gl.time_boot_ms, *values, *tail)
            except struct.error:
                pass
        return self._mk[_ENVELOPE_STATUS](self.gl.time_boot_ms, *_floats(values), *tail)

    def _film_map(self, tel):
        ck = getattr(tel, "film_map_ck", None)
        if not ck:
            return None
        cells = list(map(int, ck))
        if min(cells) < 0 or max(cells) > 0xFFFF:
            cells = [max(0, min(0xFFFF, v)) for v in cells]
        cells = cells[:96]
        cells += [0] * (96 - len(cells))
        return self._mk[_FILM_TEMPERATURE_MAP](self.gl.time_boot_ms, int(tel.film_map_rows), int(tel.film_map_cols),
                                               cells)

    def _mission_current(self, tel):
        return self.gl.missions.mission_current_msg(tel, self._mk[_MISSION_CURRENT])

    def _system_time(self, tel):
        return self._mk[_SYSTEM_TIME](self.gl.clock.unix_us(), self.gl.time_boot_ms)
