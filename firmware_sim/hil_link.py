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
frame_seq (uint32, wrapping from 2^32 - 1 to 0) must grow by one per frame; "next"
below is the number the last used frame had, plus one:

* the number of the last frame again, with the same time_usec: duplicate (the plant
  re-sent a frame whose answer it lost) -> the same actuator answer is sent again,
  control does not run twice;
* next + n - 1 with time_usec about n frame periods later: n - 1 frames lost, counted;
* frame 0 flagged RESET: a plant reset, or a late copy of this flight's frame 0. It is answered
  with a safe command, and the next frame decides: frame 1 -> counted, the firmware restarts its
  flight (``on_reset``); the flight's own next frame -> the copy is dropped (stale). Only the flag
  resets (seq back to 0 without it is not a reset), and only on frame 0 (a restarted plant numbers
  from 0: the flag on another frame is ignored);
* an outlier: a frame accepted with a jump (its time step unlike the frame period, or a gap of lost
  frames with its time) whose next frame continues the frame before it -> the jump was the outlier's
  own: the firmware follows the plant's numbering and time from the frame before again (TIME or
  FRAME_SEQ rejected for that frame), so one corrupt frame costs itself, not the clock or the flight
  (:mod:`firmware_sim.hil_sequence`);
* before next, with time_usec not after the last frame's: stale (reordered), dropped;
* anything else (behind next with a later time_usec, or ahead of it while time_usec
  says one period): a broken sequence number. The frame is used as the next one and
  its FRAME_SEQ channel is rejected; the numbering expected goes on from next, so a
  single corrupt number costs one frame. When the following frame continues the
  broken one's numbering, the plant has renumbered: it is followed from then on.

Validation (each frame becomes one :class:`~firmware_sim.records.SensorSample`):

* every value must be finite and inside its physical range (:data:`RANGES`);
* time_usec must move forward, by at most SENS_TJUMP_S per sequence step; else the
  TIME channel is rejected and the time is extrapolated from the last good frame
  period (the answer still carries the plant's time_usec, which the plant matches).

A rejected value is replaced by the last good one and counted per channel
(:attr:`HilLink.rejections`); a channel rejected for longer than FS_SENS_REJ_S is
set in ``SensorSample.failed`` (the SENSOR_REJECTED alarm). A frame whose time is more than
SENS_TIMEOUT_S after the last is believed only when the next frame continues it: until then its TIME is
rejected and the clock moves one period (one corrupt stamp is no sensor loss); the frame that confirms the
gap is marked ``stale`` (SENSOR_TIMEOUT). Every event is
counted in :attr:`HilLink.stats` and logged. Before the first frame the firmware
sends HEARTBEATs, so that a ``udpin`` plant learns where to send. The HIL link
never writes into the vehicle: it hands each sample to ``on_frame``.
"""

from __future__ import annotations

import logging
from typing import Callable

from firmware_sim.hil_sequence import DEFAULT_PERIOD_US as _DEFAULT_PERIOD_US, SEQ_MASK as _SEQ_MASK, SequenceRules
from firmware_sim.params import ParamTable, default_table
from firmware_sim.records import (HIL_GPS_CHANNELS, HIL_SENSOR_CHANNELS, NO_SAMPLE, ActuatorCommand, FilmMap,
                                  SensorChannel, SensorSample)
from mavlink_dialect import mavlink
from mavlink_dialect.contract import FILM_MAP_CELLS, HIL_GRAVITY_MPS2 as G0  # the zacc convention shared with the plant
from mavlink_dialect.fastcodec import factory

log = logging.getLogger(__name__)

_HIL_SENSOR = mavlink.MAVLink_hil_sensor_message
_HIL_GPS = mavlink.MAVLink_hil_gps_message
_ENV = mavlink.MAVLink_envelope_sensors_message
_FILM = mavlink.MAVLink_film_temperature_map_message
_TEXT = mavlink.MAVLink_statustext_message
_ACT = mavlink.MAVLink_hil_actuator_controls_message
_MAKE_ACT = factory(_ACT)  # equal to _ACT(...), half the cost (once per frame)
_ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
_RESET = mavlink.ENVELOPE_SENSOR_FLAGS_RESET
_ZEROS14 = [0.0] * 14
_TIME, _FRAME_SEQ = SensorChannel.TIME.value, SensorChannel.FRAME_SEQ.value

C = SensorChannel
#: Physical range of each channel, (low, high) inclusive; outside it (or NaN/inf) a value is rejected.
#: Wide enough for any flight of this vehicle from sea level to 40 km, narrow enough to catch a dead sensor.
RANGES: dict[SensorChannel, tuple[float, float]] = {
    C.P_ATM: (1.0, 120_000.0),  # Pa: > 0, below sea level plus a margin
    C.DP: (-2_000.0, 5_000.0),  # Pa: the envelope bursts long before
    C.P_IN: (1.0, 125_000.0),  # Pa
    C.T_AIR: (150.0, 400.0), C.T_HE: (150.0, 400.0), C.T_ATM: (150.0, 400.0),  # K
    C.FILM_MIN: (150.0, 400.0), C.FILM_MEAN: (150.0, 400.0), C.FILM_MAX: (150.0, 400.0),  # K
    C.ALTITUDE: (-500.0, 60_000.0),  # m
    C.CLIMB: (-200.0, 200.0),  # m/s
    C.ACCEL_UP: (-200.0, 200.0),  # m/s²
    C.LAT: (-90.0, 90.0), C.LON: (-180.0, 180.0),  # deg
    C.BALLONET_VOLUME: (0.0, 1e6),  # m³
}
#: SensorSample field of each value channel (the last good value is read back from it).
FIELDS: dict[SensorChannel, str] = {
    C.P_ATM: "p_atm_pa", C.DP: "dp_pa", C.P_IN: "p_in_pa", C.T_AIR: "t_air_k", C.T_HE: "t_he_k",
    C.T_ATM: "t_atm_k", C.ALTITUDE: "altitude_m", C.CLIMB: "climb_mps", C.ACCEL_UP: "accel_up_mps2",
    C.LAT: "lat_deg", C.LON: "lon_deg", C.BALLONET_VOLUME: "ballonet_volume_m3", C.FILM_MIN: "film_t_min_k",
    C.FILM_MEAN: "film_t_mean_k", C.FILM_MAX: "film_t_max_k",
}
_FIRST_VALUE = SensorSample._fields.index("p_atm_pa")
_VALUE_CHANNELS = tuple(sorted(FIELDS, key=lambda ch: SensorSample._fields.index(FIELDS[ch])))
assert [FIELDS[ch] for ch in _VALUE_CHANNELS] == list(SensorSample._fields[_FIRST_VALUE:_FIRST_VALUE + len(FIELDS)])
_NO_HIL_SENSOR = _HIL_SENSOR(-1, 0, 0, -G0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
_NO_HIL_GPS = _HIL_GPS(-1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)


class HilLink(SequenceRules):
    """Decodes and validates plant frames into SensorSamples; answers each with the actuator message."""

    def __init__(self, link, on_frame: Callable[[SensorSample], None],
                 on_reset: Callable[[], None] | None = None, params: ParamTable | None = None):
        self.link = link
        self.on_frame = on_frame
        self.on_reset = on_reset
        self.on_text: Callable | None = None  # the plant's STATUSTEXT (fault-injection answers)
        # bound parameters (SENS_TIMEOUT_S, FS_SENS_REJ_S, SENS_TJUMP_S)
        self.sensor_timeout_us = 2_000_000
        self.reject_alarm_us = 2_000_000
        self.time_jump_us = 10_000_000
        (params if params is not None else default_table()).bind("hil", self)
        self.last_seq = -1  # the firmware's count of frames (SensorSample.frame_seq)
        self.last_raw_seq = -1  # the plant's frame_seq the last frame should have had (its numbering)
        self._got_raw_seq = -1  # the frame_seq the last frame had (duplicates, renumbering)
        self._next_raw_seq = -1  # (last_raw_seq + 1) mod 2^32: the nominal next frame
        self.last_time_us = -1  # firmware time of the last frame (validated)
        self.last_raw_time_us = -1  # the plant's time_usec of the last frame
        self.period_us = _DEFAULT_PERIOD_US
        self.last_answer = None
        self.sample = NO_SAMPLE
        self.film_map: FilmMap | None = None
        self._hs, self._gps = _NO_HIL_SENSOR, _NO_HIL_GPS  # the latest of each (zeros before the first)
        self._rej_since: dict[int, int] = {}  # channel bit -> firmware time its current rejection began
        self.stats = {"frames": 0, "lost": 0, "duplicates": 0, "resets": 0, "stale": 0, "partial": 0, "gaps": 0,
                      "seq_errors": 0, "time_rejected": 0, "values_rejected": 0, "film_rejected": 0}
        self.rejections = {c.name: 0 for c in SensorChannel}  # per channel, frames rejected
        self._init_sequence()

    # --------------------------------------------------------------- input
    def handle(self, msgs: list) -> int:
        """Consume received messages; returns the number of new frames completed."""
        n = 0
        for m in msgs:
            cls = m.__class__
            if cls is _HIL_SENSOR:
                self._hs = m  # decoded with the frame's ENVELOPE_SENSORS
            elif cls is _HIL_GPS:
                self._gps = m
            elif cls is _ENV:
                if self._frame(m):
                    n += 1
            elif cls is _FILM:
                self._film(m)
            elif cls is _TEXT and self.on_text is not None:
                self.on_text(m)
        return n

    def _film(self, m) -> None:
        rows, cols = m.rows, m.cols
        if 0 < rows and 0 < cols and rows * cols <= FILM_MAP_CELLS:
            self.film_map = FilmMap(rows, cols, tuple(m.temperature_ck))
        else:
            self.stats["film_rejected"] += 1
            log.warning("FILM_TEMPERATURE_MAP %dx%d ignored (at most %d cells)", rows, cols, FILM_MAP_CELLS)

    def _frame(self, m) -> bool:
        raw, t_raw = m.frame_seq, m.time_usec
        prev_raw = self._got_raw_seq  # the last frame's number, before the rules follow this one
        last = self.last_seq
        rej = 0
        steps = 1
        if raw != self._next_raw_seq or last < 0 or m.flags & _RESET:  # not simply the next frame: the full rules
            seen = self._sequence(m, raw, t_raw, last)
            if seen is None:
                return False
            seq, steps, rej = seen
        else:
            seq = last + 1
            self.last_raw_seq = self._got_raw_seq = raw
            self._next_raw_seq = (raw + 1) & _SEQ_MASK
        hs, gps = self._hs, self._gps
        if hs.time_usec != t_raw or gps.time_usec != t_raw:
            self.stats["partial"] += 1  # HIL_SENSOR or HIL_GPS of this frame missing: previous values kept, rejected
            # the missing message's channels are stale: rejected (FS_SENS_REJ_S judges a lost GPS as a NaN one)
            rej |= ((HIL_SENSOR_CHANNELS if hs.time_usec != t_raw else 0)
                    | (HIL_GPS_CHANNELS if gps.time_usec != t_raw else 0))
        t_us = t_raw
        last_t = self.last_time_us
        stale = suspect = recovered = False
        if last_t >= 0:
            dt = t_raw - last_t
            if 0 < dt <= steps * self.time_jump_us:
                if steps != 1:
                    suspect = True  # lost frames: unless the next frame continues this one, see SequenceRules
                elif dt != self.period_us:
                    if abs(dt - self._last_dt_us) <= dt >> 6:
                        self.period_us = dt  # about the same step twice (1.5 %): the plant's frame period
                    else:
                        suspect = abs(dt - self.period_us) > self.period_us >> 6  # one odd step: an outlier?
                self._last_dt_us = dt if steps == 1 else -1
                if dt > self.sensor_timeout_us:
                    if self._held_seq == last and t_raw > self.last_raw_time_us:
                        self.stats["gaps"] += 1  # this frame continues the held one: the gap was real
                        stale, suspect = True, False
                    else:
                        t_us, suspect = self._hold_gap(seq, t_raw, last_t)
                        rej |= _TIME
            elif (self._suspect and self._prev_time_us >= 0
                  and 0 < t_raw - self._prev_raw_time_us <= (steps + 1) * self.time_jump_us):
                # This frame continues the one before the last: the last frame's time was the outlier (a
                # forward glitch). The firmware's time follows the plant's again.
                t_us = self._prev_time_us + (t_raw - self._prev_raw_time_us)
                recovered = True
                rej |= _TIME
                self.stats["time_rejected"] += 1
                log.warning("frame %d: time_usec %d continues the frame before the last: the last frame's time "
                            "(%d) was wrong", seq, t_raw, self.last_raw_time_us)
            else:
                t_us = last_t + steps * self.period_us
                rej |= _TIME
                self.stats["time_rejected"] += 1
                log.debug("frame %d: time_usec %d rejected (last %d), using %d", seq, t_raw, last_t, t_us)
        if not recovered and not rej & _FRAME_SEQ:  # an outlier never becomes "the frame before"
            self._prev_seq, self._prev_raw_seq, self._prev_time_us, self._prev_raw_time_us = \
                self.last_seq, prev_raw, last_t, self.last_raw_time_us
        self._suspect, self._last_lost = suspect, steps - 1
        self.last_seq, self.last_time_us, self.last_raw_time_us = seq, t_us, t_raw  # the answer carries t_raw
        self.stats["frames"] += 1
        p_atm, dp, p_in = hs.abs_pressure * 100.0, hs.diff_pressure * 100.0, m.p_in_pa
        t_air, t_he, t_atm = m.t_air_k, m.t_he_k, m.t_atm_k
        alt, climb, accel, lat, lon = gps.alt * 0.001, gps.vd * -0.01, -hs.zacc - G0, gps.lat * 1e-7, gps.lon * 1e-7
        v_bal, f_min, f_mean, f_max = m.ballonet_volume_m3, m.film_t_min_k, m.film_t_mean_k, m.film_t_max_k
        # RANGES spelt out (the interpreter specialises these float comparisons; a test pins them to RANGES).
        # Chained comparisons are False for NaN too.
        if (1.0 <= p_atm <= 120_000.0 and -2_000.0 <= dp <= 5_000.0 and 1.0 <= p_in <= 125_000.0
                and 150.0 <= t_air <= 400.0 and 150.0 <= t_he <= 400.0 and 150.0 <= t_atm <= 400.0
                and -500.0 <= alt <= 60_000.0 and -200.0 <= climb <= 200.0 and -200.0 <= accel <= 200.0
                and -90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0 and 0.0 <= v_bal <= 1e6
                and 150.0 <= f_min <= 400.0 and 150.0 <= f_mean <= 400.0 and 150.0 <= f_max <= 400.0
                and not rej and not self._rej_since):
            # Field order of SensorSample (a test pins this to the keyword form).
            sample = tuple.__new__(SensorSample, (t_us, seq, p_atm, dp, p_in, t_air, t_he, t_atm, alt, climb, accel,
                                                  lat, lon, v_bal, f_min, f_mean, f_max, m.flags, 0, 0, stale,
                                                  self.film_map))
        else:
            vals, bad = self._substitute((p_atm, dp, p_in, t_air, t_he, t_atm, alt, climb, accel, lat, lon, v_bal,
                                          f_min, f_mean, f_max))
            rej |= bad
            failed = self._persistence(rej, t_us) if (rej or self._rej_since) else 0
            sample = tuple.__new__(SensorSample, (t_us, seq, *vals, m.flags, rej, failed, stale, self.film_map))
        self.sample = sample
        self.on_frame(sample)
        return True

    def _substitute(self, vals: tuple) -> tuple[tuple, int]:
        """Replace each value outside its range by the last good one; returns (values, rejected bits)."""
        prev = self.sample
        out = list(vals)
        bad = 0
        for i, (ch, value) in enumerate(zip(_VALUE_CHANNELS, vals)):
            lo, hi = RANGES[ch]
            if not lo <= value <= hi:
                bad |= ch.value
                out[i] = prev[_FIRST_VALUE + i]
                self.stats["values_rejected"] += 1
        return tuple(out), bad

    def _persistence(self, rej: int, t_us: int) -> int:
        """Count this frame's rejections per channel; returns the channels rejected for FS_SENS_REJ_S."""
        since = self._rej_since
        failed = 0
        for ch in SensorChannel:
            bit = ch.value
            if rej & bit:
                self.rejections[ch.name] += 1
                t0 = since.setdefault(bit, t_us)
                if t_us - t0 >= self.reject_alarm_us:
                    failed |= bit
            elif bit in since:
                del since[bit]
        return failed

    # --------------------------------------------------------------- output
    def send_actuators(self, cmd: ActuatorCommand) -> None:
        """Answer the current frame (its plant time_usec) with ``cmd``."""
        msg = _MAKE_ACT(self.last_raw_time_us, [cmd.valve_opening, cmd.thrust_fraction, *_ZEROS14],
                        _ARMED if cmd.armed else 0, _LOCKSTEP)
        self.last_answer = msg
        self.link.send(msg)

    def send_heartbeat(self, armed: bool = False, phase: int = 0) -> None:
        self.link.send(mavlink.MAVLink_heartbeat_message(
            type=mavlink.MAV_TYPE_AIRSHIP, autopilot=mavlink.MAV_AUTOPILOT_GENERIC,
            base_mode=mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (_ARMED if armed else 0),
            custom_mode=phase, system_status=mavlink.MAV_STATE_STANDBY, mavlink_version=3))
