"""A small firmware for the hilcheck tests: it keeps the HIL and ground-link contract, except for the defects
named when it is made. It speaks UDP to hil-check's udpin ports on 127.0.0.1, as airship-sitl's udpout does.

Defects: twice (every frame answered twice), dup_ignore (a re-sent frame not answered), stale_as_new (a stale
frame answered, stamped with the current frame's time), wrong_time (answers stamped time_usec + 1), nan
(controls NaN), noflag (flags 0 after frame 0), junkctl (controls[2..15] 7, mode 255), flicker_close (after
the ΔP step the valve closes for one frame only), slow (each answer 0.3 s late); critical (HEARTBEAT always
CRITICAL, no plant-loss report), warn_boot (a "boot ok" WARNING every 2 s, no plant-loss report), early
(plant loss reported 0.2 s after the frames stop, not after SENS_TIMEOUT_S), silent (no plant-loss report);
param_dupread (reads answered twice, PARAM_SET ignored), ack_twice (every COMMAND_ACK twice), mission_deny
(every upload DENIED), decelerating (HEARTBEAT phase DECELERATION).
"""

import threading
import time

from mavlink_dialect import mavlink as M
from mavlink_dialect.modes import custom_mode
from mavlink_dialect.transport import open_link

DEFECTS = {"twice", "dup_ignore", "stale_as_new", "wrong_time", "nan", "noflag", "junkctl", "flicker_close", "slow",
           "critical", "warn_boot", "early", "silent", "param_dupread", "ack_twice", "mission_deny", "decelerating"}
SENS_TIMEOUT_S = 2.0


class FakeFirmware:
    def __init__(self, ports: dict, *defects: str):
        assert set(defects) <= DEFECTS, set(defects) - DEFECTS
        self.d = set(defects)
        self.hil = open_link(f"udpout:127.0.0.1:{ports['hil']}", source_system=1, source_component=1)
        self.gcs = (open_link(f"udpout:127.0.0.1:{ports['gcs']}", source_system=1, source_component=1)
                    if ports.get("gcs") else None)
        self.params = [["THR_MIN_N", 0.0], ["FS_SENS_ACTION", 2.0], ["SENS_TIMEOUT_S", SENS_TIMEOUT_S]]
        self.frame_bytes = self.frames = 0  # of every frame seen the first time
        self._pending_bytes = 0  # of the frame being received
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._last_key = self._last_ans = self._hs = self._dp0 = self._prev_dp = None
        self._step_seen = self._reported = False
        self._last_rx: float | None = None
        self._later: list = []  # messages for the next turn of the loop

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(10)
        self.hil.close()
        if self.gcs is not None:
            self.gcs.close()

    # ------------------------------------------------------------------ loop
    def _run(self):
        next_hb = next_txt = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                next_hb = now + 0.5
                hb = self._heartbeat()
                self.hil.send(hb)
                self._gsend(hb)
            if "warn_boot" in self.d and now >= next_txt:
                next_txt = now + 2.0
                self._gsend(M.MAVLink_statustext_message(M.MAV_SEVERITY_WARNING, b"boot ok"))
            self._report_loss(now)
            for m in self.hil.recv(0.005):
                self._on_hil(m)
            later, self._later = self._later, []
            for m in later:
                self._gsend(m)
            for m in self.gcs.recv(0.0) if self.gcs is not None else ():
                self._on_gcs(m)

    def _gsend(self, msg):
        if self.gcs is not None:
            self.gcs.send(msg)

    def _heartbeat(self):
        lost = self._reported and "critical" not in self.d
        state = M.MAV_STATE_CRITICAL if "critical" in self.d or lost else M.MAV_STATE_STANDBY
        phase = M.AIRSHIP_PHASE_DECELERATION if "decelerating" in self.d else M.AIRSHIP_PHASE_IDLE
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_AIRSHIP, M.MAV_AUTOPILOT_GENERIC,
                                           M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode(phase), state, 3)

    def _report_loss(self, now: float):
        if self._last_rx is None or self._reported or self.d & {"critical", "warn_boot", "silent"}:
            return
        if now - self._last_rx > (0.2 if "early" in self.d else SENS_TIMEOUT_S):
            self._reported = True
            self._gsend(M.MAVLink_statustext_message(M.MAV_SEVERITY_WARNING, b"ALARM sensor timeout"))

    # ------------------------------------------------------------------ plant link
    def _answer(self, t_us: int, valve: float, first: bool):
        ctl = [valve, 0.0] + [0.0] * 14
        mode, flags = 0, M.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
        if "noflag" in self.d and not first:
            flags = 0
        if "junkctl" in self.d:
            ctl[2:], mode = [7.0] * 14, 255
        if "nan" in self.d:
            ctl[0] = ctl[1] = float("nan")
        return M.MAVLink_hil_actuator_controls_message(t_us + ("wrong_time" in self.d), ctl, mode, flags)

    def _on_hil(self, m):
        t = m.get_type()
        if t == "HIL_SENSOR":
            self._hs = m
        if t not in ("HIL_SENSOR", "HIL_GPS", "FILM_TEMPERATURE_MAP", "ENVELOPE_SENSORS"):
            return
        self._pending_bytes += len(m.get_msgbuf())
        if t != "ENVELOPE_SENSORS":
            return
        size, self._pending_bytes = self._pending_bytes, 0
        key, reset = (m.frame_seq, m.time_usec), bool(m.flags & M.ENVELOPE_SENSOR_FLAGS_RESET)
        if key == self._last_key:  # a re-sent frame: the same answer again
            if "dup_ignore" not in self.d:
                self.hil.send(self._last_ans)
            return
        self._last_rx = time.monotonic()
        self._reported = False
        if self._last_key is not None and m.time_usec < self._last_key[1] and not reset:  # stale: dropped
            if "stale_as_new" in self.d:
                self.hil.send(self._answer(self._last_key[1], 0.3, False))
            return
        self.frames += 1
        self.frame_bytes += size
        if reset:
            self._dp0 = None
        dp = 100.0 * self._hs.diff_pressure if self._hs is not None else 0.0
        self._dp0 = dp if self._dp0 is None else self._dp0
        valve = 1.0 if dp > self._dp0 + 50.0 else 0.0  # the exhaust valve opens on a rise of the measured ΔP
        self._step_seen |= valve > 0.5
        if "flicker_close" in self.d and self._step_seen:
            valve = 0.0 if self._prev_dp is not None and self._prev_dp - dp > 80.0 else 1.0
        self._prev_dp = dp
        first = self._last_key is None
        self._last_key, self._last_ans = key, self._answer(m.time_usec, valve, first)
        if "slow" in self.d:
            time.sleep(0.3)
        for _ in range(2 if "twice" in self.d else 1):
            self.hil.send(self._last_ans)

    # ------------------------------------------------------------------ ground link
    def _value(self, i: int):
        n, v = self.params[i]
        return M.MAVLink_param_value_message(n.encode(), v, M.MAV_PARAM_TYPE_REAL32, len(self.params), i)

    def _on_gcs(self, m):
        t, d = m.get_type(), self.d
        if t == "PARAM_REQUEST_LIST":
            for i in range(len(self.params)):
                self._gsend(self._value(i))
        elif t == "PARAM_REQUEST_READ":
            i = m.param_index if m.param_index >= 0 else next(
                (i for i, (n, _) in enumerate(self.params) if n == m.param_id), -1)
            if 0 <= i < len(self.params):
                self._gsend(self._value(i))
                if "param_dupread" in d:
                    self._later.append(self._value(i))
        elif t == "PARAM_SET" and "param_dupread" not in d:
            i = next((i for i, (n, _) in enumerate(self.params) if n == m.param_id), -1)
            if i >= 0:
                self.params[i][1] = m.param_value
                self._gsend(self._value(i))
        elif t == "COMMAND_LONG":
            known = m.command == M.MAV_CMD_REQUEST_MESSAGE
            ack = M.MAVLink_command_ack_message(m.command, M.MAV_RESULT_ACCEPTED if known else M.MAV_RESULT_UNSUPPORTED)
            for _ in range(2 if "ack_twice" in d else 1):
                self._gsend(ack)
        elif t == "MISSION_REQUEST_LIST":
            self._gsend(M.MAVLink_mission_count_message(255, 190, 1, 0))
        elif t == "MISSION_REQUEST_INT":
            self._gsend(M.MAVLink_mission_item_int_message(255, 190, 0, 0, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0,
                                                           0, 0, 100.0, 0))
        elif t == "MISSION_COUNT":
            self._gsend(M.MAVLink_mission_ack_message(255, 190, M.MAV_MISSION_DENIED, 0) if "mission_deny" in d
                        else M.MAVLink_mission_request_int_message(255, 190, 0, 0))
        elif t == "MISSION_ITEM_INT":
            self._gsend(M.MAVLink_mission_ack_message(255, 190, M.MAV_MISSION_ACCEPTED, 0))
