"""COMMAND_LONG / COMMAND_INT with exactly one COMMAND_ACK per received request.

Retransmissions: a ground station that lost our ACK sends the command again,
either as an exact copy (same ``confirmation``) or with ``confirmation`` + 1.
Executing it twice would turn a lost ACK into a wrong answer (a second TAKEOFF is
DENIED in ASCENT). So the last state-changing command of each source
``(sysid, compid)`` is remembered with its parameters, confirmation and result:
a request that repeats it - same command and parameters, same confirmation within
``DUP_WINDOW_S`` or a higher confirmation within ``RETRY_WINDOW_S`` (monotonic
clock) - is answered with the cached result and not executed again. Only ACCEPTED
results are cached: a refused command changed nothing, so evaluating its repeat
again is both safe and up to date (the user may have fixed the cause). A fault
injection adds a fault each time, so an asked-again inject is a second fault: with
the same confirmation it is a duplicate only as the same frame (MAVLink sequence
number) again, which is what a network duplicate is; a retry says so by its
confirmation (the airship GCS retries with confirmation + 1). Queries
(REQUEST_MESSAGE, GET/SET_MESSAGE_INTERVAL, capabilities) have no side effects
and are simply executed again. Either way every request gets one ACK.

Results: ACCEPTED; DENIED when invalid in the current phase or out of range (with
a STATUSTEXT saying why): values are checked before any conversion, so NaN, inf and
FLT_MAX get DENIED, never a clamped ACCEPTED; UNSUPPORTED for commands this
vehicle does not know; FAILED if a handler raised. ARM needs no prior HEARTBEAT: the
command itself proves the link (MAVSDK arms right after it connects).
Commands addressed to another system/component are ignored (no ACK).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Callable

from firmware_sim.services.params import float32_decimal
from mavlink_dialect import mavlink, modes

M = mavlink
log = logging.getLogger(__name__)

DUP_WINDOW_S = 1.0
RETRY_WINDOW_S = 10.0
#: MAV_CMD_DO_CHANGE_SPEED param1 (SPEED_TYPE). The airship flies a vertical path, so its path
#: speed (what MAVSDK's set_current_speed sets, as ground speed) is its climb rate.
SPEED_TYPE_AIRSPEED, SPEED_TYPE_GROUNDSPEED, SPEED_TYPE_CLIMB, SPEED_TYPE_DESCENT = 0, 1, 2, 3
SPEED_NO_CHANGE, SPEED_DEFAULT = -1.0, -2.0
ARM_MAGIC_FORCE = 21196
_INT32_MAX = 2**31 - 1
#: base_mode without CUSTOM_MODE_ENABLED means MAV_MODE flags (MANUAL, GUIDED, AUTO...), which have no phase
_NOT_CUSTOM = "Set mode: only custom modes (the airship phases); base_mode lacks CUSTOM_MODE_ENABLED"


@dataclasses.dataclass(frozen=True)
class Request:
    command: int
    params: tuple  # p1..p7 (COMMAND_INT: x, y as floats, z as p7)
    confirmation: int
    src_system: int
    src_component: int
    is_int: bool
    frame: int = 0
    seq: int = -1  # MAVLink sequence number of the frame that carried it (-1: unknown)


@dataclasses.dataclass
class _Cached:
    request: Request
    result: int
    time_s: float


def _nan_or_zero(x: float) -> bool:
    """The "use the default" values of a MAVLink command parameter (inf is a value, and out of range)."""
    return math.isnan(x) or x == 0.0


def _msg_id(x: float) -> int:
    """A message id from a float parameter; -1 when it is not a whole number in 0..65535."""
    return int(x) if math.isfinite(x) and x == int(x) and 0 <= x <= 0xFFFF else -1


_ARM_REQUEST = Request(M.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,) + (0.0,) * 6, 0, 0, 0, False)


class CommandService:
    def __init__(self, gl):
        self.gl = gl
        self._last: dict[tuple[int, int], _Cached] = {}
        v = gl.vehicle
        # command -> (handler(req) -> (result, reason, after), has_side_effects)
        self._handlers: dict[int, tuple[Callable, bool]] = {
            M.MAV_CMD_COMPONENT_ARM_DISARM: (self._arm_disarm, True),
            M.MAV_CMD_NAV_TAKEOFF: (self._takeoff, True),
            M.MAV_CMD_MISSION_START: (lambda r: self._vehicle_call("Start", self._fly_mission), True),
            M.MAV_CMD_DO_CHANGE_SPEED: (self._change_speed, True),
            M.MAV_CMD_NAV_LOITER_UNLIM: (lambda r: self._vehicle_call("Hold", v.hold), True),
            M.MAV_CMD_AIRSHIP_SET_DP_TARGET: (self._dp_target, True),
            M.MAV_CMD_AIRSHIP_ABORT: (lambda r: self._vehicle_call("Abort", v.abort), True),
            M.MAV_CMD_AIRSHIP_FAULT: (self._fault, True),  # a retransmitted inject must not inject twice
            M.MAV_CMD_SET_MESSAGE_INTERVAL: (self._set_interval, False),
            M.MAV_CMD_GET_MESSAGE_INTERVAL: (self._get_interval, False),
            M.MAV_CMD_REQUEST_MESSAGE: (self._request_message, False),
            M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: (self._capabilities, False),
            M.MAV_CMD_DO_SET_MODE: (self._set_mode_cmd, True),
            M.MAV_CMD_GET_HOME_POSITION: (self._home_position, False),
            M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: (self._reboot, True),
        }

    # --- entry ------------------------------------------------------------------------
    def handle(self, msg) -> None:
        if not self.gl.addressed_to_me(msg):
            return
        is_int = msg.get_type() == "COMMAND_INT"
        if is_int:
            params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
            confirmation, frame = 0, msg.frame
        else:
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            confirmation, frame = msg.confirmation, 0
        params = tuple(float32_decimal(p) if math.isfinite(p) else p for p in params)
        req = Request(msg.command, params, confirmation, msg.get_srcSystem(), msg.get_srcComponent(), is_int, frame,
                      msg.get_seq())
        self.gl.stats["commands"] += 1
        self.gl.note_peer()  # a command that arrives proves the link, heartbeat or not
        handler = self._handlers.get(req.command)
        if handler is None:
            self._ack(req, M.MAV_RESULT_UNSUPPORTED)
            return
        fn, side_effects = handler
        if req.command == M.MAV_CMD_AIRSHIP_FAULT and req.params[0] == M.AIRSHIP_FAULT_ACTION_LIST:
            side_effects = False  # a LIST asked again is answered again (only inject and clear change the plant)
        now_s = self.gl.clock.monotonic_s()
        source = (req.src_system, req.src_component)
        if side_effects:
            cached = self._last.get(source)
            if cached is not None and self._is_repeat(cached, req, now_s):
                self.gl.stats["commands_duplicate"] += 1
                cached.time_s = now_s
                cached.request = req
                self._ack(req, cached.result)
                return
        try:
            result, reason, after = fn(req)
        except Exception:  # a bug in one handler must not kill the link; the GCS gets FAILED
            log.exception("command %d failed", req.command)
            result, reason, after = M.MAV_RESULT_FAILED, "internal error", None
        if side_effects:
            if result == M.MAV_RESULT_ACCEPTED:
                self._last[source] = _Cached(req, result, now_s)
            else:
                self._last.pop(source, None)
        if result != M.MAV_RESULT_ACCEPTED:
            self.gl.stats["commands_rejected"] += 1
            if reason:
                self.gl.statustext(M.MAV_SEVERITY_WARNING, reason)
        self._ack(req, result)
        if after is not None:
            try:
                after()
            except Exception:  # the ACK went out; a failed follow-up message is logged, not raised
                log.exception("command %d: follow-up failed", req.command)

    @staticmethod
    def _is_repeat(cached: _Cached, req: Request, now_s: float) -> bool:
        old = cached.request
        same = (old.command, old.is_int, old.frame) == (req.command, req.is_int, req.frame) and all(
            a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(old.params, req.params)
        )
        if not same:
            return False
        age = now_s - cached.time_s
        if req.confirmation == old.confirmation:
            if req.command == M.MAV_CMD_AIRSHIP_FAULT and req.seq != old.seq:
                return False  # asked again, not copied: a second fault (see the module docstring)
            return age < DUP_WINDOW_S
        return req.confirmation > old.confirmation and age < RETRY_WINDOW_S

    def _ack(self, req: Request, result: int) -> None:
        self.gl.stats["acks"] += 1
        self.gl.send(self.gl.mav.command_ack_encode(req.command, result, 0, 0, req.src_system, req.src_component))

    # --- handlers: return (MAV_RESULT, reason for STATUSTEXT, callable to run after the ACK) -------
    @staticmethod
    def _vehicle_call(label: str, fn, *args):
        ok, reason = fn(*args)
        if ok:
            return M.MAV_RESULT_ACCEPTED, "", None
        return M.MAV_RESULT_DENIED, f"{label} denied: {reason}", None

    def _param(self, name: str, default: float) -> float:
        try:
            return float(self.gl.vehicle.params.get(name))
        except (KeyError, ValueError):
            return default

    def _param_max(self, name: str, default: float) -> float:
        try:
            return float(self.gl.vehicle.params.definition(name).max)
        except (KeyError, AttributeError):
            return default

    def _arm_disarm(self, req: Request):
        p1 = req.params[0]
        v = self.gl.vehicle
        if p1 == 1.0:
            if v.armed:
                return M.MAV_RESULT_ACCEPTED, "", None
            return self._vehicle_call("Arm", v.arm)
        if p1 == 0.0:
            if not v.armed:
                return M.MAV_RESULT_ACCEPTED, "", None
            return self._vehicle_call("Disarm", v.disarm)
        return M.MAV_RESULT_DENIED, f"Arm/disarm: param1 {p1} is neither 0 nor 1", None

    def _takeoff(self, req: Request):
        ceiling = req.params[6]
        if _nan_or_zero(ceiling):
            ceiling = None
        else:
            top = self._param("ASC_CEIL_MAX_M", math.inf)
            if ceiling < 0 or ceiling > top:
                return M.MAV_RESULT_DENIED, f"Takeoff denied: ceiling {ceiling:.0f} m outside 0..{top:.0f} m", None
        return self._vehicle_call("Takeoff", self.gl.vehicle.takeoff, ceiling)

    def _change_speed(self, req: Request):
        speed_type, v_mps = req.params[0], req.params[1]
        if speed_type not in (SPEED_TYPE_AIRSPEED, SPEED_TYPE_GROUNDSPEED, SPEED_TYPE_CLIMB):
            return M.MAV_RESULT_DENIED, f"Change speed: speed type {speed_type:g} unsupported (the airship only climbs)", None
        if v_mps == SPEED_NO_CHANGE:
            return M.MAV_RESULT_ACCEPTED, "", None
        if v_mps == SPEED_DEFAULT:
            return M.MAV_RESULT_DENIED, "Change speed: no default speed, the mission sets each segment's", None
        lo, hi = self._param("ASC_VMIN_MPS", 0.0), self._param("ASC_VMAX_MPS", math.inf)
        if not math.isfinite(v_mps) or not lo <= v_mps <= hi:
            return M.MAV_RESULT_DENIED, f"Change speed denied: {v_mps:g} m/s outside {lo:g}..{hi:g}", None
        return self._vehicle_call("Change speed", self.gl.vehicle.set_climb_speed, v_mps)

    def _dp_target(self, req: Request):
        dp, tau = req.params[0], req.params[1]
        if not math.isfinite(dp) or dp < 0:
            return M.MAV_RESULT_DENIED, f"dP target denied: {dp:g} Pa invalid", None
        tau_max = self._param_max("DP_TGT_TAU_S", math.inf)
        if not math.isfinite(tau) or tau < 0 or tau > tau_max:
            return M.MAV_RESULT_DENIED, f"dP target denied: time constant {tau:g} s outside 0..{tau_max:g} s", None
        return self._vehicle_call("dP target", self.gl.vehicle.set_dp_target, dp, tau)

    def _fault(self, req: Request):
        relay = getattr(self.gl.vehicle, "fault_relay", None)
        if relay is None:
            return M.MAV_RESULT_UNSUPPORTED, "Fault injection: no plant link", None
        return self._vehicle_call("Fault", relay.request, req.params)

    def _reboot(self, req: Request):
        what = req.params[0]
        if what == 0:  # nothing for the autopilot (the request is for a companion computer)
            return M.MAV_RESULT_ACCEPTED, "", None
        reboot = getattr(self.gl.vehicle, "reboot", None)
        if what != 1 or reboot is None:
            return M.MAV_RESULT_UNSUPPORTED, f"Reboot: param1 {what:g} not supported (1 = reboot)", None
        return self._vehicle_call("Reboot", reboot)

    def _set_interval(self, req: Request):
        msg_id, interval = _msg_id(req.params[0]), req.params[1]
        if msg_id < 0:
            return M.MAV_RESULT_DENIED, "", None
        if not (math.isfinite(interval) and -1 <= interval <= _INT32_MAX):  # MESSAGE_INTERVAL.interval_us is int32
            return M.MAV_RESULT_DENIED, f"Set interval: {interval:g} us invalid", None
        result, reason = self.gl.streams.set_interval(msg_id, interval)
        return result, (f"Set interval: {reason}" if reason else ""), None

    def _get_interval(self, req: Request):
        msg_id = _msg_id(req.params[0])
        if msg_id < 0:
            return M.MAV_RESULT_DENIED, "", None
        interval = self.gl.streams.interval_us(msg_id)
        return M.MAV_RESULT_ACCEPTED, "", lambda: self.gl.send(self.gl.mav.message_interval_encode(msg_id, interval))

    def _request_message(self, req: Request):
        msg_id = _msg_id(req.params[0])
        if not self.gl.streams.known(msg_id) or msg_id == M.MAVLINK_MSG_ID_FILM_TEMPERATURE_MAP and not self._has_film_map():
            return M.MAV_RESULT_DENIED, "", None  # probes for messages we do not have: no STATUSTEXT spam
        return M.MAV_RESULT_ACCEPTED, "", lambda: self.gl.streams.send_once(msg_id)

    def _has_film_map(self) -> bool:
        return bool(getattr(self.gl.vehicle.telemetry(), "film_map_ck", None))

    # --- modes: the airship phases (mavlink_dialect.modes) ---------------------------------
    def _set_mode_cmd(self, req: Request):
        base, mode, sub = req.params[0], req.params[1], req.params[2]
        if not all(math.isfinite(x) for x in (base, mode, sub)):
            return M.MAV_RESULT_DENIED, "Set mode: parameters are not numbers", None
        if not int(base) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return M.MAV_RESULT_DENIED, _NOT_CUSTOM, None
        if not (float(mode).is_integer() and float(sub).is_integer()):  # no mode is fractional: do not round to one
            return M.MAV_RESULT_DENIED, f"Mode {mode:g}/{sub:g} is not a mode of this vehicle", None
        return self.set_mode(int(mode), int(sub))

    def set_mode(self, mode: int, sub_mode: int = 0):
        """Go to the phase a mode request names: (result, reason, after)."""
        target = modes.requested_phase(mode, sub_mode)
        if target is None:
            return M.MAV_RESULT_DENIED, (f"Mode {modes.describe_request(mode, sub_mode)} is not a mode of "
                                         f"this vehicle; modes: {' '.join(modes.PHASE_NAMES)}"), None
        v = self.gl.vehicle
        name = modes.PHASE_NAMES[target]
        if target == v.phase:
            return M.MAV_RESULT_ACCEPTED, "", None
        if target == modes.ARMED:
            return self._arm_disarm(_ARM_REQUEST)
        calls = {modes.IDLE: v.disarm, modes.HOLD: v.hold, modes.ABORT: v.abort, modes.ASCENT: self._fly_mission}
        fn = calls.get(target)
        if fn is None:
            return M.MAV_RESULT_DENIED, f"Mode {name} denied: entered by the vehicle itself", None
        return self._vehicle_call(f"Mode {name}", fn)

    def _fly_mission(self):
        """MISSION_START / mission mode: climb (or resume) to the mission's last waypoint."""
        return self.gl.vehicle.takeoff(self.gl.vehicle.profile.ceiling_m)

    def handle_set_mode(self, msg) -> None:
        """SET_MODE (deprecated by DO_SET_MODE, still sent by some clients): answered as ArduPilot does,
        with a COMMAND_ACK whose command is the SET_MODE message id."""
        if msg.target_system != self.gl.sysid:
            return
        req = Request(M.MAVLINK_MSG_ID_SET_MODE, (float(msg.base_mode), float(msg.custom_mode)) + (0.0,) * 5, 0,
                      msg.get_srcSystem(), msg.get_srcComponent(), False)
        self.gl.stats["commands"] += 1
        if not msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            result, reason = M.MAV_RESULT_DENIED, _NOT_CUSTOM
        else:
            result, reason, _ = self.set_mode(int(msg.custom_mode))
        if result != M.MAV_RESULT_ACCEPTED:
            self.gl.stats["commands_rejected"] += 1
            self.gl.statustext(M.MAV_SEVERITY_WARNING, reason)
        self._ack(req, result)

    def _home_position(self, req: Request):
        if self.gl.streams.home(self.gl.telemetry()) is None:
            return M.MAV_RESULT_TEMPORARILY_REJECTED, "Home position: no position fix yet", None
        return M.MAV_RESULT_ACCEPTED, "", lambda: self.gl.streams.send_once(M.MAVLINK_MSG_ID_HOME_POSITION)

    def _capabilities(self, req: Request):
        return M.MAV_RESULT_ACCEPTED, "", lambda: self.gl.send(self.gl.autopilot_version())
