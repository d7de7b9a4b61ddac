"""Plant-side HIL adapter: the plant behind the MAVLink boundary.

:class:`HilBridge` turns each plant frame into messages and steps the plant only
when the flight computer has answered that frame (PX4-style lockstep). The
mapping is documented in ``firmware_sim/hil_link.py``; per frame k (time_usec =
k × dt in µs):

* HIL_SENSOR: abs_pressure = P_atm [hPa], diff_pressure = ΔP [hPa], temperature =
  T_atm [degC], zacc = -(9.80665 + a_up) [FRD specific force], pressure_alt (ISA);
* HIL_GPS: alt [mm], vd = -climb [cm/s], lat/lon of the launch site [1e-7 deg], fix 3;
* every ``film_every`` frames FILM_TEMPERATURE_MAP (rows × cols ≤ 8 × 12, cK);
* ENVELOPE_SENSORS (frame_seq = k; it completes the frame).

The answer HIL_ACTUATOR_CONTROLS(time_usec of frame k) gives valve opening =
controls[0] and thrust = controls[1] × thrust.max_n; the plant then steps dt and
sends frame k + 1. An answer for any other time_usec is ignored.

Faults (:mod:`plant.faults`): the bridge owns the plant's :class:`FaultInjector`.
Sensor faults change the frame it sends, actuator faults the input it steps the
plant with, leaks go to ``Plant.set_disturbance``. HIL faults act here: a lost
frame is not sent and the plant runs on for one step with the held actuators (the
firmware sees a frame_seq and time gap); a delay sends frames that are that old
(the answer still drives the current plant); time_offset and seq_jump shift the
sent time_usec / frame_seq. AIRSHIP_FAULT requests from the firmware add, clear
or list faults at run time, effective at the sim time of the request (a cleared leak stops before the
next step); the plant answers each with STATUSTEXT.

``airship-plant hil URL`` serves a flight of this bridge on a link (:mod:`plant.hil_serve`).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from typing import List, Mapping

import numpy as np

from mavlink_dialect import HIL_GRAVITY_MPS2 as G0  # the zacc convention shared with the firmware
from mavlink_dialect import faults as fault_contract
from mavlink_dialect import mavlink as _mav
from plant.faults import HIL_GPS_CHANNELS, HIL_SENSOR_CHANNELS, FaultError, check_fault

log = logging.getLogger(__name__)

_FIELDS = 0x7 | (1 << 9) | (1 << 10) | (1 << 11) | (1 << 12)  # acc xyz, abs/diff pressure, p-alt, temperature
#: Frames a HIL loss fault may take in a row before the plant stops to serve its link (60 s of plant time at
#: 0.1 s frames); the next re-send goes on from there.
MAX_LOST_BURST = 600
_TEXT_CHUNK, _TEXT_MAX = 50, 400  # STATUSTEXT bytes per message; longest answer sent (8 chunks)


class HilBridge:
    """Plant <-> link adapter. ``plant`` follows the plant API of docs/contracts.md#plant-api."""

    def __init__(self, plant, link, *, dt_s: float = 0.1, film_every: int = 100, film_rows: int = 8,
                 film_cols: int = 12, lat_deg: float = 0.0, lon_deg: float = 0.0, thrust_max_n: float = 1000.0,
                 actuator_type=None, faults=None):
        from mavlink_dialect import mavlink
        from mavlink_dialect.fastcodec import factory
        from plant.faults import FaultInjector
        from plant.state import ActuatorInput

        self.mav = mavlink
        self._act = actuator_type or ActuatorInput
        self.plant, self.link = plant, link
        self.dt_s = dt_s
        self.dt_us = int(round(dt_s * 1e6))
        self.film_every = max(0, int(film_every))
        self.film_rows, self.film_cols = min(8, film_rows), min(12, film_cols)
        self.lat_e7, self.lon_e7 = int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7))
        self.thrust_max_n = thrust_max_n
        self.frame_seq = 0
        self.time_us = 0
        self.started = False
        self.flags = mavlink.ENVELOPE_SENSOR_FLAGS_RESET  # a fresh plant's frame 0 is a reset for a firmware that flew before
        self.steps = 0
        self.resends = 0
        self.unsent = False  # a HIL loss fault took every frame of the last burst: nothing is out
        self._text_id = 0  # STATUSTEXT id of the last chunked answer
        # The per-frame messages, built as the classes build them at half the cost (fastcodec.factory).
        self._hs = factory(mavlink.MAVLink_hil_sensor_message)
        self._gps = factory(mavlink.MAVLink_hil_gps_message)
        self._env = factory(mavlink.MAVLink_envelope_sensors_message)
        self._film = factory(mavlink.MAVLink_film_temperature_map_message)
        self._actc = mavlink.MAVLink_hil_actuator_controls_message
        self._hb = mavlink.MAVLink_heartbeat_message
        self._last_frame: list = []
        self._empty_flag = mavlink.ENVELOPE_SENSOR_FLAGS_BALLONET_EMPTY
        # One write per frame on byte links (one datagram, one wake-up of the firmware); objects in-process.
        self._send_many = getattr(link, "send_many", None) or (lambda msgs: [link.send(m) for m in msgs])
        self.faults = faults if faults is not None else FaultInjector()
        self._expect_us = 0  # time_usec of the frame last sent (shifted/delayed under HIL faults)
        self._cmd = self._act(0.0, 0.0)  # last commanded actuators, held while frames are lost
        self._delayed: deque = deque()
        self._leak = (0.0, 0.0)
        self._fault_req = getattr(mavlink, "MAVLink_airship_fault_message", None)
        self.fault_stats = {"frames_lost": 0, "frames_delayed": 0}

    def start(self) -> None:
        """Send frame 0 (after the firmware has spoken)."""
        self.started = True
        self.send_frame()

    def reset(self, plant) -> None:
        """Start a new flight on the same link: frame_seq restarts at 0 with the RESET flag."""
        self.plant = plant
        self.frame_seq, self.time_us = 0, 0
        self.flags = self.mav.ENVELOPE_SENSOR_FLAGS_RESET
        if self.started:
            self.send_frame()

    def send_frame(self) -> None:
        if not self.faults.idle:
            self._send_faulty_frame()
            return
        self._expect_us = self.time_us
        frame = self._build_frame(self.plant.sensors(), self.time_us, self.frame_seq)
        self._last_frame = frame
        self._send_frame(frame)

    def _build_frame(self, s, t: int, seq: int, drop: frozenset = frozenset(), fill_m3: float | None = None) -> tuple:
        """``fill_m3``: the volume the ballonet's fill switch sees when it differs from the volume reading
        (a fault on the reading leaves the switch alone)."""
        p_atm = s.p_atm_pa
        p_alt = 44330.77 * (1.0 - (p_atm / 101325.0) ** 0.190263) if p_atm > 0 else 0.0
        hs = self._hs(t, 0.0, 0.0, -(G0 + s.accel_up_mps2), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                      p_atm * 0.01, s.dp_pa * 0.01, p_alt, s.t_atm_k - 273.15, _FIELDS, 0)
        alt_mm, vd = s.gps_altitude_m * 1000.0, -s.gps_climb_mps * 100.0
        if -2e9 < alt_mm < 2e9 and -32767.0 < vd < 32767.0:  # the nominal case (NaN fails too)
            gps = self._gps(t, 3, self.lat_e7, self.lon_e7, int(round(alt_mm)), 100, 100, 0, 0, 0, int(round(vd)),
                            65535, 10, 0, 0)
        else:  # faulty readings: integer fields saturate, NaN reads as the limit
            gps = self._gps(t, 3, self.lat_e7, self.lon_e7, _int_field(alt_mm, 2**31 - 1), 100, 100, 0, 0, 0,
                            _int_field(vd, 32767), 65535, 10, 0, 0)
        flags = self.flags
        if (s.ballonet_volume_m3 if fill_m3 is None else fill_m3) <= 0.0:
            flags |= self._empty_flag  # the ballonet fill sensor (no call to the costly true state)
        env = self._env(t, seq, s.t_air_k, s.t_he_k, s.t_atm_k, p_atm + s.dp_pa,
                        s.ballonet_volume_m3, s.film_t_min_k, s.film_t_mean_k, s.film_t_max_k, flags)
        if self.film_every and self.frame_seq % self.film_every == 0:
            frame = (hs, gps, self._film_map(t), env)
        else:
            frame = (hs, gps, env)
        if drop:  # sensor dropout: a message whose channels are all out is not sent
            frame = tuple(m for m in frame if not ((m is hs and drop.issuperset(HIL_SENSOR_CHANNELS))
                                                   or (m is gps and drop.issuperset(HIL_GPS_CHANNELS))))
        return frame

    # -- faults ------------------------------------------------------------------
    def _update_faults(self) -> None:
        """Start due faults, end expired ones and give the plant the leaks of the active ones. The leaks are
        compared on every call, not only when update() reports a change: a clear changes them too."""
        fi = self.faults
        fi.update(self.time_us * 1e-6, lambda: self.plant.state.altitude_m)
        if fi.leak_kgps != self._leak:
            self._leak = fi.leak_kgps
            self._set_leak(*fi.leak_kgps)

    def _set_leak(self, he_kgps: float, air_kgps: float) -> None:
        from plant.state import PlantDisturbance

        self.plant.set_disturbance(PlantDisturbance(he_leak_kgps=he_kgps, air_leak_kgps=air_kgps))

    def _free_step(self) -> None:
        """The plant runs on for one frame without an answer (held actuators)."""
        self.plant.step(self.dt_s, self.faults.actuators(self._cmd))
        self.steps += 1
        self.frame_seq += 1
        self.time_us += self.dt_us
        self._update_faults()

    def _faulty_frame(self) -> tuple:
        fi = self.faults
        off = fi.hil("time_offset")
        t = self.time_us + (int(round(off.spec.magnitude * 1e6)) if off is not None else 0)
        jump = fi.hil("seq_jump")
        seq = self.frame_seq + (int(jump.spec.magnitude) if jump is not None else 0)
        true = self.plant.sensors()
        s = fi.sensors(true)
        return (self._build_frame(s, max(0, t), min(max(0, seq), 0xFFFFFFFF), fi.dropped_channels(),
                                  true.ballonet_volume_m3), max(0, t))

    def _send_faulty_frame(self) -> None:
        fi = self.faults
        self._update_faults()
        for _ in range(MAX_LOST_BURST):
            loss = fi.hil("loss")
            if loss is None or not loss.rng.random() < loss.spec.magnitude:
                break
            self.fault_stats["frames_lost"] += 1
            self._free_step()
        else:  # every frame of a burst lost (e.g. loss 1): send nothing now, try again on the next re-send
            self.unsent = True
            log.debug("HIL loss: %d frames in a row lost, next try on the re-send", MAX_LOST_BURST)
            return
        self.unsent = False
        frame, t = self._faulty_frame()
        delay = fi.hil("delay")
        if delay is not None:
            n = max(1, int(round(delay.spec.magnitude / self.dt_s)))
            self._delayed.append((frame, t))
            while len(self._delayed) <= n:
                self._free_step()
                self._delayed.append(self._faulty_frame())
            while len(self._delayed) > n + 1:
                self._delayed.popleft()
            frame, t = self._delayed.popleft()
            self.fault_stats["frames_delayed"] += 1
        elif self._delayed:
            self._delayed.clear()  # the delay ended: the newest frame goes out (the firmware sees a jump)
        self._expect_us = t
        self._last_frame = frame
        self._send_frame(frame)

    def _on_fault_request(self, m) -> None:
        texts = answer_fault_request(self.faults, m, self.time_us * 1e-6)
        # At once, in sim time: a fault due now acts from the next step and a cleared leak stops before it,
        # even when the injector goes idle (send_frame then no longer updates faults).
        self._update_faults()
        for text in texts:
            data = text.encode()[:_TEXT_MAX]
            if len(data) <= _TEXT_CHUNK:
                self.link.send(self.mav.MAVLink_statustext_message(self.mav.MAV_SEVERITY_NOTICE, data))
                continue
            # MAVLink 2 chunks: one id per text, chunk_seq counts; a chunk shorter than 50 bytes ends it
            self._text_id = self._text_id % 0xFFFF + 1
            chunks = [data[i:i + _TEXT_CHUNK] for i in range(0, len(data), _TEXT_CHUNK)]
            if len(chunks[-1]) == _TEXT_CHUNK:
                chunks.append(b"")
            for k, chunk in enumerate(chunks):
                self.link.send(self.mav.MAVLink_statustext_message(self.mav.MAV_SEVERITY_NOTICE, chunk,
                                                                   self._text_id, k))

    def send_heartbeat(self) -> None:
        mav = self.mav
        self.link.send(self._hb(mav.MAV_TYPE_GENERIC, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_STANDBY, 3))

    def resend(self) -> None:
        """Send the current frame again (its answer was lost), or, when a HIL loss took every frame of the
        last burst (:attr:`unsent`), run on and try the next ones."""
        self.resends += 1
        if self.unsent:
            self.send_frame()
            return
        self._send_frame(self._last_frame)

    def _send_frame(self, msgs) -> None:
        self._send_many(msgs)

    def _film_map(self, t_us: int):
        grid = self.plant.film_temperature_map(rows=self.film_rows, cols=self.film_cols)
        rows, cols = grid.shape
        # cK, rounded half to even as round() does, clipped to uint16; padded to the 96 slots.
        ck = np.clip(np.rint(grid.ravel() * 100.0), 0, 65535).astype(np.int64).tolist()
        ck += [0] * (96 - len(ck))
        return self._film(t_us // 1000, rows, cols, ck)

    def handle(self, msgs: list) -> int:
        """Consume firmware messages; returns how many plant steps were taken."""
        n = 0
        for m in msgs:
            cls = m.__class__
            if cls is self._actc:
                if self.started and m.time_usec == self._expect_us:
                    c = m.controls
                    valve = c[0]
                    thr = c[1]
                    valve = 0.0 if not valve > 0.0 else (1.0 if valve > 1.0 else valve)  # NaN -> closed
                    thr = 0.0 if not thr > 0.0 else (1.0 if thr > 1.0 else thr)
                    act = self._act(valve, thr * self.thrust_max_n)
                    if not self.faults.idle:
                        self._cmd = act
                        act = self.faults.actuators(act)
                    self.plant.step(self.dt_s, act)
                    self.steps += 1
                    self.frame_seq += 1
                    self.time_us += self.dt_us
                    self.flags = 0
                    self.send_frame()
                    n += 1
            elif cls is self._hb and not self.started:
                self.start()
            elif cls is self._fault_req:
                self._on_fault_request(m)
        return n


def _int_field(x: float, limit: int) -> int:
    """An integer message field from a float reading: saturated; NaN (no valid reading) reads as +limit."""
    if x != x or x >= limit:
        return limit
    return -limit if x <= -limit else int(round(x))


# -- run-time fault requests: dialect AIRSHIP_FAULT <-> plant.faults --------------------------------------
# Target and kind travel as the dialect's AIRSHIP_FAULT_TARGET / AIRSHIP_FAULT_KIND enums, whose entry
# names are the plant's target and kind names in upper case. A request is checked against the dialect's
# fault contract, the one the vehicle DENIES by (so the plant's reason is the vehicle's, for a firmware
# that forwards without checking); check_fault then builds the spec (and bounds the onset time, now + delay).
FAULT_TARGET_BY_VALUE: Mapping[int, str] = fault_contract.TARGET_NAMES
FAULT_KIND_BY_VALUE: Mapping[int, str] = fault_contract.KIND_NAMES


def answer_fault_request(faults, m, now_s: float) -> List[str]:
    """Apply one AIRSHIP_FAULT message; returns the STATUSTEXT lines for the answer (each <= 50 bytes)."""
    if m.action == _mav.AIRSHIP_FAULT_ACTION_LIST:
        lines = faults.describe()
        return [f"faults: {len(lines)}"] + lines
    if m.action == _mav.AIRSHIP_FAULT_ACTION_CLEAR:
        n = faults.clear(m.fault_id or None, now_s)
        return [f"cleared {n} fault(s)" if n or not m.fault_id else f"no fault #{m.fault_id} to clear"]  # 0 = all
    if m.action != _mav.AIRSHIP_FAULT_ACTION_INJECT:
        return [f"fault request: action {m.action} unknown"]
    target, kind = FAULT_TARGET_BY_VALUE.get(m.target), FAULT_KIND_BY_VALUE.get(m.kind)
    if target is None or kind is None:
        return [f"fault rejected: target {m.target} kind {m.kind} unknown"]
    alt = None if math.isnan(m.at_altitude_m) else m.at_altitude_m  # NaN = none; inf is refused
    why = fault_contract.check_inject(target, kind, m.magnitude, m.duration_s, m.start_delay_s, alt)
    if why:
        return [f"rejected: {why}"]
    raw = {"target": target, "kind": kind, "magnitude": m.magnitude, "duration_s": m.duration_s}
    if alt is not None:
        raw["at_altitude_m"] = alt
    elif m.start_delay_s > 0:
        raw["at_s"] = now_s + m.start_delay_s
    try:
        spec = check_fault(raw, "fault")
    except FaultError as exc:
        return [f"rejected: {str(exc).replace('fault.', '')}"]
    fid = faults.add(spec, now_s)
    return [f"fault #{fid} {spec.describe()}"]


def bridge_for_scenario(scenario, link, seed: int = 0, dt_s: float = 0.1, film_every_s: float = 10.0,
                        wind_profile=None) -> HilBridge:
    """``wind_profile``: ``(altitude_m, time_s) -> Wind`` of the plant's environment (default calm)."""
    from plant import Plant
    from plant.environment import environment_for_scenario
    from plant.faults import FaultInjector

    env = environment_for_scenario(scenario, wind_profile) if wind_profile is not None else None
    plant = Plant(scenario, seed=seed, environment=env)
    return HilBridge(plant, link, dt_s=dt_s, film_every=int(round(film_every_s / dt_s)) if film_every_s > 0 else 0,
                     lat_deg=scenario.site.latitude_deg, lon_deg=scenario.site.longitude_deg,
                     thrust_max_n=scenario.thrust.max_n,
                     faults=FaultInjector(getattr(scenario, "faults", ()), seed=seed))
