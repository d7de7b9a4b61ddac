"""A small scripted vehicle for gcs protocol tests, per docs/contracts.md#ground-services.

Runs in a thread over UDP (``udpout`` to the GCS's ephemeral ``udpin`` port):
heartbeats, an ENVELOPE_STATUS/standard telemetry stream in fake simulated time
(``speedup`` x wall), FILM_TEMPERATURE_MAP, COMMAND_ACKs, the parameter and
mission protocols, message intervals and signing. Kinematics are trivial: the
climb follows the current segment speed until the ceiling, then HOLD.
Failure injection: ``drop_commands`` ignores the first N COMMAND_LONGs, ``refuse_signing`` SETUP_SIGNING,
``drop_mission_requests`` skips answering the first N MISSION_ITEM_INTs.
"""

from __future__ import annotations

import threading
import time

from mavlink_dialect import mavlink
from mavlink_dialect.contract import Phase
from mavlink_dialect.modes import custom_mode
from mavlink_dialect.transport import open_link

IDLE, ARMED, ASCENT, DECEL, HOLD = (int(Phase[n]) for n in ("IDLE", "ARMED", "ASCENT", "DECELERATION", "HOLD"))

PARAMS = {  # name: (value, type, min, max)
    "ASC_CEIL_M": (20000.0, mavlink.MAV_PARAM_TYPE_REAL32, 100.0, 25000.0),
    "ASC_VMAX_MPS": (2.0, mavlink.MAV_PARAM_TYPE_REAL32, 0.1, 5.0),
    "DP_BAND_MIN": (300.0, mavlink.MAV_PARAM_TYPE_REAL32, 0.0, 1000.0),
    "DP_BAND_MAX": (600.0, mavlink.MAV_PARAM_TYPE_REAL32, 0.0, 1000.0),
    "CTRL_RATE_HZ": (10.0, mavlink.MAV_PARAM_TYPE_REAL32, 0.5, 100.0),
}


class FakeVehicle:
    def __init__(self, gcs_port: int | None, *, speedup: float = 100.0, drop_commands: int = 0,
                 drop_mission_requests: int = 0, ceiling_m: float = 2000.0, refuse_signing: bool = False):
        # gcs_port None: listen on an ephemeral port (``.port``) and answer whoever connects.
        url = f"udpout:127.0.0.1:{gcs_port}" if gcs_port else "udpin:127.0.0.1:0"
        self.link = open_link(url, source_system=1, source_component=1)
        self.port = self.link.address[1]
        self.speedup = speedup
        self.drop_commands = drop_commands
        self.drop_mission_requests = drop_mission_requests
        #: ignore SETUP_SIGNING with a WARNING, as the SITL does (its key is configuration)
        self.refuse_signing = refuse_signing
        self.params = {k: list(v) for k, v in PARAMS.items()}
        self.params["ASC_CEIL_M"][0] = ceiling_m
        self.phase = IDLE
        self.sim_s = 0.0
        self.altitude = 0.0
        self.climb = 0.0
        self.speed = 1.0
        self.mission: list = [
            mavlink.MAVLink_mission_item_int_message(0, 0, 0, 2, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 2, 1.0, -1, 0, 0, 0, 0),
            mavlink.MAVLink_mission_item_int_message(0, 0, 1, 6, mavlink.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 0, 0, ceiling_m),
        ]
        self._upload: list | None = None
        self.intervals = {"ENVELOPE_STATUS": 0.5, "HEARTBEAT": 1.0, "GLOBAL_POSITION_INT": 0.5,
                          "FILM_TEMPERATURE_MAP": 1.0}
        self._next = {k: 0.0 for k in self.intervals}
        self.commands: list = []  # (command, signed) received
        self.rx_seq: list[int] = []  # sequence numbers of every frame from the GCS
        self.sent = 0
        #: Optional fn() -> True while the consumer lags: simulated time then stands still (no frame is lost
        #: to a slow reader on a busy machine; the flight just takes longer).
        self.backpressure = None
        self.delivered = 0  # messages sent while a GCS was there to receive them
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    # ---------------------------------------------------------------- lifecycle
    def start(self) -> "FakeVehicle":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.link.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _send(self, msg) -> None:
        mav = self.link.mav
        before = mav.seq
        self.link.send(msg)
        if mav.seq == before:  # the transport does not advance it (see gcs.client.VehicleClient.send)
            mav.seq = (before + 1) % 256
        self.sent += 1
        if self.link.peers:  # a listening (udpin) vehicle drops what it sends before a GCS has spoken
            self.delivered += 1

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            for m in self.link.recv(0.002):
                self._handle(m)
            now = time.monotonic()
            dt = (now - last) * self.speedup
            last = now
            if self.backpressure is not None and self.backpressure():
                continue  # the consumer is behind: simulated time waits for it instead of overflowing its socket
            n = max(1, int(dt / 0.05) + 1)  # sim substeps <= 50 ms so 10 Hz streams keep their timestamps
            for _ in range(min(n, 200)):
                self._step(dt / n)
                self._streams()

    # ---------------------------------------------------------------- physics (trivial)
    def _ceiling(self) -> float:
        tops = [m.z for m in self.mission if m.command == mavlink.MAV_CMD_NAV_WAYPOINT]
        return tops[-1] if tops else self.params["ASC_CEIL_M"][0]

    def _segment_speed(self) -> float:
        speed = self.speed
        for m in self.mission:
            if m.command == mavlink.MAV_CMD_DO_CHANGE_SPEED:
                speed = m.param2
            elif m.command == mavlink.MAV_CMD_NAV_WAYPOINT and self.altitude < m.z:
                return speed
        return speed

    def _step(self, dt: float) -> None:
        self.sim_s += dt
        if self.phase == ASCENT:
            self.climb = self._segment_speed()
            self.altitude += self.climb * dt
            if self.altitude >= self._ceiling():
                self.altitude = self._ceiling()
                self.phase = HOLD
                self.climb = 0.0
                self._send(mavlink.MAVLink_statustext_message(6, b"ceiling reached"))
                self._send(mavlink.MAVLink_mission_item_reached_message(max(len(self.mission) - 1, 0)))

    def _envelope(self):
        h = self.altitude
        p_atm = 101325.0 * (1 - 2.25577e-5 * min(h, 11000)) ** 5.25588
        t_atm = 288.15 - 0.0065 * min(h, 11000)
        return mavlink.MAVLink_envelope_status_message(
            int(self.sim_s * 1000), 380.0, 380.0, p_atm + 380.0, p_atm, t_atm - 2, t_atm - 1, t_atm,
            t_atm - 5, t_atm, t_atm + 20, 800.0 - h * 0.03, -0.01 if self.phase == ASCENT else 0.0,
            0.2, 100.0, self.climb, self.climb, h, 0, self.phase)

    def _streams(self) -> None:
        for name, period in self.intervals.items():
            if period <= 0 or self.sim_s < self._next[name]:
                continue
            self._next[name] = self.sim_s + period
            if name == "HEARTBEAT":
                armed = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.phase != IDLE else 0
                self._send(mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC,
                    mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | armed, custom_mode(self.phase), mavlink.MAV_STATE_ACTIVE, 3))
            elif name == "ENVELOPE_STATUS":
                self._send(self._envelope())
            elif name == "GLOBAL_POSITION_INT":
                self._send(mavlink.MAVLink_global_position_int_message(
                    int(self.sim_s * 1000), 244461000, 1180678000, int(self.altitude * 1000),
                    int(self.altitude * 1000), 0, 0, int(-self.climb * 100), 0))
            elif name == "FILM_TEMPERATURE_MAP":
                ck = [int(25000 + 100 * i) for i in range(96)]
                self._send(mavlink.MAVLink_film_temperature_map_message(int(self.sim_s * 1000), 8, 12, ck))

    # ---------------------------------------------------------------- services
    def _ack(self, command: int, result: int) -> None:
        self._send(mavlink.MAVLink_command_ack_message(command, result, 0, 0, 255, 190))

    def _param_msg(self, name: str):
        names = list(self.params)
        v, t, _, _ = self.params[name]
        return mavlink.MAVLink_param_value_message(name.encode(), v, t, len(names), names.index(name))

    def _handle(self, m) -> None:
        t = m.get_type()
        self.rx_seq.append(m.get_seq())
        if t == "COMMAND_LONG":
            self.commands.append((m.command, bool(getattr(m, "_signed", False))))
            if self.drop_commands > 0:
                self.drop_commands -= 1
                return
            self._command(m)
        elif t == "PARAM_REQUEST_LIST":
            for name in self.params:
                self._send(self._param_msg(name))
        elif t == "PARAM_REQUEST_READ":
            names = list(self.params)
            name = m.param_id if m.param_index < 0 else (names[m.param_index] if m.param_index < len(names) else None)
            if name in self.params:
                self._send(self._param_msg(name))
        elif t == "PARAM_SET":
            if m.param_id in self.params:
                p = self.params[m.param_id]
                if p[2] <= m.param_value <= p[3] and (p[1] != mavlink.MAV_PARAM_TYPE_INT32 or m.param_value == int(m.param_value)):
                    p[0] = m.param_value
                else:
                    self._send(mavlink.MAVLink_statustext_message(4, f"{m.param_id}: out of range".encode()))
                self._send(self._param_msg(m.param_id))
        elif t == "MISSION_COUNT":
            self._upload = [None] * m.count
            self._send(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0))
        elif t == "MISSION_ITEM_INT" and self._upload is not None:
            if self.drop_mission_requests > 0:
                self.drop_mission_requests -= 1
                return
            if m.seq < len(self._upload):
                self._upload[m.seq] = m
            missing = [i for i, x in enumerate(self._upload) if x is None]
            if missing:
                self._send(mavlink.MAVLink_mission_request_int_message(255, 190, missing[0], 0))
            else:
                tops = [x.z for x in self._upload if x.command == mavlink.MAV_CMD_NAV_WAYPOINT]
                ok = all(b > a for a, b in zip(tops, tops[1:])) and (not tops or tops[-1] <= 25000)
                if ok:
                    self.mission = self._upload
                self._upload = None
                self._send(mavlink.MAVLink_mission_ack_message(
                    255, 190, mavlink.MAV_MISSION_ACCEPTED if ok else mavlink.MAV_MISSION_INVALID_PARAM7, 0))
        elif t == "MISSION_REQUEST_LIST":
            self._send(mavlink.MAVLink_mission_count_message(255, 190, len(self.mission), 0))
        elif t == "MISSION_REQUEST_INT":
            if m.seq < len(self.mission):
                x = self.mission[m.seq]
                self._send(mavlink.MAVLink_mission_item_int_message(
                    255, 190, m.seq, x.frame, x.command, 0, 1, x.param1, x.param2, x.param3, x.param4, x.x, x.y, x.z, 0))
        elif t == "MISSION_CLEAR_ALL":
            self.mission = []
            self._send(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_ACCEPTED, 0))
        elif t == "SETUP_SIGNING" and self.refuse_signing:
            self._send(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING,
                                                          b"SETUP_SIGNING ignored: the key is configuration"))
        elif t == "SETUP_SIGNING":
            sig = self.link.mav.signing
            sig.secret_key = bytes(m.secret_key)
            sig.timestamp = m.initial_timestamp
            sig.sign_outgoing = True
            sig.allow_unsigned_callback = lambda mav, msg_id: msg_id == 0  # heartbeats only

    def _command(self, m) -> None:
        c = m.command
        A, D, U = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_UNSUPPORTED
        if c == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if m.param1 == 1:
                ok = self.phase == IDLE
                self.phase = ARMED if ok else self.phase
            else:
                ok = self.phase in (IDLE, ARMED)
                self.phase = IDLE if ok else self.phase
            self._ack(c, A if ok else D)
        elif c == mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and m.param1 == 1:
            if self.phase != IDLE:
                self._send(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING,
                                                              b"Reboot denied: disarm first"))
            self._ack(c, A if self.phase == IDLE else D)
        elif c == mavlink.MAV_CMD_NAV_TAKEOFF:
            if self.phase != ARMED:
                self._ack(c, D)
                return
            if m.param7 > 0:
                self.params["ASC_CEIL_M"][0] = m.param7
            self.phase = ASCENT
            self._ack(c, A)
        elif c == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            ok = 0 < m.param2 <= self.params["ASC_VMAX_MPS"][0]
            if ok:
                self.speed = m.param2
            self._ack(c, A if ok else D)
        elif c == mavlink.MAV_CMD_NAV_LOITER_UNLIM:
            ok = self.phase in (ASCENT, DECEL, HOLD)
            if ok:
                self.phase, self.climb = HOLD, 0.0
            self._ack(c, A if ok else D)
        elif c == mavlink.MAV_CMD_AIRSHIP_SET_DP_TARGET:
            self._ack(c, A if 0 <= m.param1 <= 1000 else D)
        elif c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = mavlink.mavlink_map[int(m.param1)].msgname if int(m.param1) in mavlink.mavlink_map else None
            if name in self.intervals:
                self.intervals[name] = 0.0 if m.param2 < 0 else (m.param2 / 1e6 if m.param2 > 0 else 0.5)
                self._ack(c, A)
            else:
                self._ack(c, D)
        else:
            self._ack(c, U)
