"""The firmware side of the plant <-> flight-computer boundary (HIL-ready, PX4-style lockstep).

The firmware sees the plant only through these messages, whatever the transport
(``inproc:`` objects, ``udpin/udpout:`` datagrams, ``serial:`` bytes).

Plant -> firmware, once per plant frame k (all with the same ``time_usec``,
simulation time in µs since the plant started):

==================  ============================  =====================================
message.field       firmware value                conversion
==================  ============================  =====================================
HIL_SENSOR          .abs_pressure  [hPa]          P_atm = 100 × abs_pressure  [Pa]
                    .diff_pressure [hPa]          ΔP = 100 × diff_pressure    [Pa]
                    .temperature   [degC]         (T_atm also in ENVELOPE_SENSORS, used instead)
                    .zacc [m/s², FRD specific f.] a_up = -zacc - 9.80665      [m/s²]
HIL_GPS             .alt [mm]                     altitude = alt / 1000       [m]
                    .vd [cm/s, down]              climb = -vd / 100           [m/s]
                    .lat/.lon [1e-7 deg]          lat/lon                     [deg]
ENVELOPE_SENSORS    .frame_seq                    k (loss / duplicate / reset detection)
                    .p_in_pa, .t_air_k, .t_he_k,  used as is (K, Pa, m³)
                    .t_atm_k, .ballonet_volume_m3,
                    .film_t_min/mean/max_k, .flags
FILM_TEMPERATURE_MAP (every N frames)             rows, cols, temperature_ck (telemetry only)
==================  ============================  =====================================

ENVELOPE_SENSORS comes last in a frame and completes it. Firmware -> plant, once
per frame: HIL_ACTUATOR_CONTROLS(time_usec = the frame's time_usec, controls[0] =
valve opening f_air in 0..1, controls[1] = thrust / THR_MAX_N in 0..1, controls[2:]
= 0, mode = MAV_MODE_FLAG_SAFETY_ARMED when armed else 0, flags =
HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP). The plant steps only once it has that message.

Lockstep: the frame's time_usec is the firmware clock (:class:`LockstepClock`).
frame_seq must grow by one per frame:

* seq == last: duplicate (the plant re-sent a frame whose answer it lost) -> the
  same actuator answer is sent again, control does not run twice;
* seq > last + 1: frames lost, counted (seq - last - 1);
* flagged RESET, or seq back to 0: plant reset ->
  counted, the firmware restarts its flight (``on_reset``);
* any other seq < last: stale (reordered) frame, dropped and counted.

Each event is counted in :attr:`HilLink.stats` and logged. Before the first frame
the firmware sends HEARTBEATs, so that a ``udpin`` plant learns where to send.
"""

from __future__ import annotations

import logging
from typing import Callable

from mavlink_dialect import HIL_GRAVITY_MPS2 as G0  # the zacc convention shared with the plant
from mavlink_dialect import mavlink
from mavlink_dialect.fastcodec import factory

log = logging.getLogger(__name__)

_HIL_SENSOR = mavlink.MAVLink_hil_sensor_message
_HIL_GPS = mavlink.MAVLink_hil_gps_message
_ENV = mavlink.MAVLink_envelope_sensors_message
_FILM = mavlink.MAVLink_film_temperature_map_message
_ACT = mavlink.MAVLink_hil_actuator_controls_message
_TEXT = mavlink.MAVLink_statustext_message
_MAKE_ACT = factory(_ACT)  # equal to _ACT(...), half the cost (once per frame)
_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
_RESET = mavlink.ENVELOPE_SENSOR_FLAGS_RESET


class HilLink:
    """Parses plant frames into the vehicle, answers each with the actuator message."""

    def __init__(self, link, vehicle, on_frame: Callable[[int], None],
                 on_reset: Callable[[], None] | None = None, sensor_timeout_us: int = 2_000_000):
        self.link = link
        self.vehicle = vehicle
        self.on_frame = on_frame
        self.on_reset = on_reset
        self.on_text: Callable | None = None  # the plant's STATUSTEXT (fault-injection answers)
        self.sensor_timeout_us = sensor_timeout_us
        self.last_seq = -1
        self.last_time_us = -1
        self.last_answer = None
        self._hs_time = self._gps_time = -1
        self.stats = {"frames": 0, "lost": 0, "duplicates": 0, "resets": 0, "stale": 0, "partial": 0, "gaps": 0}

    # --------------------------------------------------------------- input
    def handle(self, msgs: list) -> int:
        """Consume received messages; returns the number of new frames completed."""
        n = 0
        v = self.vehicle
        for m in msgs:
            cls = m.__class__
            if cls is _HIL_SENSOR:
                v.s_p_atm = m.abs_pressure * 100.0
                v.s_dp = m.diff_pressure * 100.0
                v.s_accel = -m.zacc - G0
                self._hs_time = m.time_usec
            elif cls is _HIL_GPS:
                v.s_alt = m.alt * 0.001
                v.s_climb = m.vd * -0.01
                v.s_lat = m.lat * 1e-7
                v.s_lon = m.lon * 1e-7
                self._gps_time = m.time_usec
            elif cls is _ENV:
                if self._frame(m):
                    n += 1
            elif cls is _FILM:
                v.film_map = (m.rows, m.cols, tuple(m.temperature_ck))
            elif cls is _TEXT and self.on_text is not None:
                self.on_text(m)
        return n

    def _frame(self, m) -> bool:
        seq, t_us = m.frame_seq, m.time_usec
        st = self.stats
        last = self.last_seq
        if last >= 0:
            if seq == last and t_us == self.last_time_us:
                st["duplicates"] += 1
                log.debug("duplicate frame %d: answer re-sent", seq)
                if self.last_answer is not None:
                    self.link.send(self.last_answer)
                return False
            if (m.flags & _RESET) or seq == 0:
                st["resets"] += 1
                log.warning("plant reset detected (frame %d after %d)", seq, last)
                self.last_time_us = -1
                if self.on_reset is not None:
                    self.on_reset()
            elif seq < last:
                st["stale"] += 1
                log.debug("stale frame %d after %d dropped", seq, last)
                return False
            elif seq > last + 1:
                st["lost"] += seq - last - 1
                log.warning("lost %d plant frame(s) before frame %d", seq - last - 1, seq)
        if self._hs_time != t_us or self._gps_time != t_us:
            st["partial"] += 1  # HIL_SENSOR or HIL_GPS of this frame missing: previous values kept
        v = self.vehicle
        if self.last_time_us >= 0 and t_us - self.last_time_us > self.sensor_timeout_us:
            st["gaps"] += 1
            v.set_sensor_timeout(True)
        elif v.sensor_timeout:
            v.set_sensor_timeout(False)
        self.last_seq, self.last_time_us = seq, t_us
        st["frames"] += 1
        v.s_time_us = t_us
        v.s_p_in = m.p_in_pa
        v.s_t_air = m.t_air_k
        v.s_t_he = m.t_he_k
        v.s_t_atm = m.t_atm_k
        v.s_v_bal = m.ballonet_volume_m3
        v.s_film_min = m.film_t_min_k
        v.s_film_mean = m.film_t_mean_k
        v.s_film_max = m.film_t_max_k
        v.s_flags = m.flags
        self.on_frame(t_us)
        return True

    # --------------------------------------------------------------- output
    def send_actuators(self, time_us: int) -> None:
        v = self.vehicle
        t_max = v.fcs.t_max_n
        thr = v.thrust_n / t_max if t_max > 0.0 else 0.0
        if thr > 1.0:
            thr = 1.0
        elif thr < 0.0:
            thr = 0.0
        msg = _MAKE_ACT(time_us, [v.valve_opening, thr, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                   _ARMED if v.machine.phase else 0, _LOCKSTEP)
        self.last_answer = msg
        self.link.send(msg)

    def send_heartbeat(self) -> None:
        v = self.vehicle
        self.link.send(mavlink.MAVLink_heartbeat_message(
            type=mavlink.MAV_TYPE_AIRSHIP, autopilot=mavlink.MAV_AUTOPILOT_GENERIC,
            base_mode=mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (_ARMED if v.armed else 0),
            custom_mode=v.phase, system_status=mavlink.MAV_STATE_STANDBY, mavlink_version=3))
