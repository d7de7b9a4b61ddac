"""The ground-link side of an acceptance run: a minimal GCS for parameter, command and mission conformance,
and the plant-loss failsafe as a ground station sees it.

Only what any MAVLink autopilot should do is asked: the parameter protocol (list, read by name and index,
a write echoed), one COMMAND_ACK per COMMAND_LONG (UNSUPPORTED for an unknown command), the mission
download/upload handshake, and a failsafe announced by HEARTBEAT system_status or a STATUSTEXT.
"""

from __future__ import annotations

import math
from typing import Callable

from mavlink_dialect import mavlink

from plant.hilcheck.report import Report

M = mavlink
_UNKNOWN_COMMAND = 42424  # no MAV_CMD has this id
_FAILSAFE_STATES = (M.MAV_STATE_CRITICAL, M.MAV_STATE_EMERGENCY)
#: Words in an FS_* parameter name that point at losing the plant or its sensors.
_PLANT_LOSS_WORDS = ("PLANT", "SENS", "HIL")


class Ground:
    """A ground station on ``link`` that learns its vehicle from the first autopilot HEARTBEAT."""

    def __init__(self, link, clock: Callable[[], float]):
        self.link, self.clock, self.mav = link, clock, link.mav
        self.target = (0, 0)
        self.status_texts: list[tuple[float, int, str]] = []
        self.vehicle_states: list[tuple[float, int]] = []
        self._next_hb = 0.0

    def pump(self, timeout_s: float) -> list:
        msgs = self.link.recv(timeout_s)
        now = self.clock()
        if now >= self._next_hb:
            self._next_hb = now + 1.0
            self.link.send(self.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
        for m in msgs:
            t = m.get_type()
            if t == "HEARTBEAT" and m.type != M.MAV_TYPE_GCS and m.autopilot != M.MAV_AUTOPILOT_INVALID:
                if self.target == (0, 0):
                    self.target = (m.get_srcSystem(), m.get_srcComponent())
                self.vehicle_states.append((now, m.system_status))
            elif t == "STATUSTEXT":
                self.status_texts.append((now, m.severity, m.text))
        return msgs

    def wait(self, match: Callable, timeout_s: float):
        deadline = self.clock() + timeout_s
        while (remaining := deadline - self.clock()) > 0:
            for m in self.pump(min(remaining, 0.05)):
                if match(m):
                    return m
        return None

    def collect(self, match: Callable, timeout_s: float, quiet_s: float) -> list:
        """Every matching message until ``quiet_s`` passes without one (or ``timeout_s`` in all)."""
        got: list = []
        end = self.clock() + timeout_s
        quiet_end = self.clock() + quiet_s
        while (now := self.clock()) < end and now < quiet_end:
            for m in self.pump(min(quiet_end - now, 0.05)):
                if match(m):
                    got.append(m)
                    quiet_end = self.clock() + quiet_s
        return got

    def command(self, command: int, *params: float):
        """COMMAND_LONG; every COMMAND_ACK for it within a second after the first."""
        p = (list(params) + [0.0] * 7)[:7]
        self.link.send(self.mav.command_long_encode(*self.target, command, 0, *p))
        first = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, 3.0)
        if first is None:
            return []
        return [first] + self.collect(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, 1.0, 1.0)


# --------------------------------------------------------------------- parameters
def _is_param(m) -> bool:
    return m.get_type() == "PARAM_VALUE"


def fetch_params(g: Ground) -> tuple[dict, int, str]:
    """PARAM_REQUEST_LIST with re-requests of missing indices; (name -> PARAM_VALUE, count, problem)."""
    g.link.send(g.mav.param_request_list_encode(*g.target))
    got = g.collect(_is_param, 30.0, 1.5)
    if not got:
        return {}, 0, "no PARAM_VALUE after PARAM_REQUEST_LIST"
    count = got[0].param_count
    by_index = {m.param_index: m for m in got if 0 <= m.param_index < count}
    for _ in range(3):
        missing = [i for i in range(count) if i not in by_index]
        if not missing:
            break
        for i in missing:
            g.link.send(g.mav.param_request_read_encode(*g.target, b"", i))
        for m in g.collect(_is_param, 10.0, 1.0):
            if 0 <= m.param_index < count:
                by_index[m.param_index] = m
    problems = []
    if any(m.param_count != count for m in got):
        problems.append("param_count differs between PARAM_VALUEs")
    missing = [i for i in range(count) if i not in by_index]
    if missing:
        problems.append(f"{len(missing)} of {count} indices never sent (first {missing[0]})")
    names = [m.param_id for m in by_index.values()]
    if len(set(names)) != len(names):
        problems.append("a parameter name appears at two indices")
    return {m.param_id: m for m in by_index.values()}, count, "; ".join(problems)


def check_params(g: Ground, r: Report) -> dict:
    params, count, problem = fetch_params(g)
    r.add("params-list", bool(params) and not problem, problem or f"{count} parameters, every index once")
    if not params:
        r.add("params-read-set", False, "no parameter to read")
        return params
    first = min(params.values(), key=lambda m: m.param_index)
    name = first.param_id
    g.link.send(g.mav.param_request_read_encode(*g.target, name.encode(), -1))
    by_name = g.wait(lambda m: _is_param(m) and m.param_id == name, 3.0)
    g.link.send(g.mav.param_request_read_encode(*g.target, b"", first.param_index))
    by_index = g.wait(lambda m: _is_param(m) and m.param_index == first.param_index, 3.0)
    g.link.send(g.mav.param_set_encode(*g.target, name.encode(), first.param_value, first.param_type))
    echo = g.wait(lambda m: _is_param(m) and m.param_id == name, 3.0)
    problems = []
    if by_name is None or by_name.param_index != first.param_index:
        problems.append(f"read of {name} by name: {'no answer' if by_name is None else 'wrong index'}")
    if by_index is None or by_index.param_id != name:
        problems.append(f"read of index {first.param_index}: {'no answer' if by_index is None else 'wrong name'}")
    if echo is None or not _same(echo.param_value, first.param_value):
        problems.append(f"PARAM_SET {name} to its own value: {'no echo' if echo is None else 'value changed'}")
    r.add("params-read-set", not problems, "; ".join(problems) or f"{name} read by name and index, write echoed")
    return params


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


# --------------------------------------------------------------------- commands
def check_commands(g: Ground, r: Report) -> None:
    acks = g.command(_UNKNOWN_COMMAND)
    problems = []
    if len(acks) != 1 or acks[0].result != M.MAV_RESULT_UNSUPPORTED:
        problems.append(f"unknown command {_UNKNOWN_COMMAND}: {len(acks)} ACKs"
                        + (f", result {acks[0].result} (expected UNSUPPORTED)" if acks else ""))
    acks = g.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HEARTBEAT)
    if len(acks) != 1 or acks[0].result != M.MAV_RESULT_ACCEPTED:
        problems.append(f"REQUEST_MESSAGE(HEARTBEAT): {len(acks)} ACKs" + (f", result {acks[0].result}" if acks else ""))
    r.add("commands", not problems, "; ".join(problems) or "one COMMAND_ACK each: UNSUPPORTED for an unknown command, "
          "ACCEPTED for REQUEST_MESSAGE")


# --------------------------------------------------------------------- missions
def _item_key(m) -> tuple:
    return (m.seq, m.frame, m.command, m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)


def download_mission(g: Ground) -> tuple[list, str]:
    g.link.send(g.mav.mission_request_list_encode(*g.target, M.MAV_MISSION_TYPE_MISSION))
    count = g.wait(lambda m: m.get_type() == "MISSION_COUNT", 3.0)
    if count is None:
        return [], "no MISSION_COUNT after MISSION_REQUEST_LIST"
    items = []
    for seq in range(count.count):
        item = None
        for _ in range(3):
            g.link.send(g.mav.mission_request_int_encode(*g.target, seq, M.MAV_MISSION_TYPE_MISSION))
            item = g.wait(lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == s, 2.0)
            if item is not None:
                break
        if item is None:
            return items, f"item {seq} of {count.count} not sent"
        items.append(item)
    g.link.send(g.mav.mission_ack_encode(*g.target, M.MAV_MISSION_ACCEPTED, M.MAV_MISSION_TYPE_MISSION))
    return items, ""


def upload_mission(g: Ground, items: list) -> tuple[int | None, str]:
    """MISSION_COUNT, then each requested item; the MISSION_ACK result (None: no ACK)."""
    g.link.send(g.mav.mission_count_encode(*g.target, len(items), M.MAV_MISSION_TYPE_MISSION))
    deadline = g.clock() + 10.0
    while g.clock() < deadline:
        m = g.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 3.0)
        if m is None:
            return None, "no MISSION_REQUEST_INT or MISSION_ACK"
        if m.get_type() == "MISSION_ACK":
            return m.type, ""
        if not 0 <= m.seq < len(items):
            return None, f"request for item {m.seq} of {len(items)}"
        it = items[m.seq]
        g.link.send(g.mav.mission_item_int_encode(
            *g.target, it.seq, it.frame, it.command, 0, it.autocontinue, it.param1, it.param2, it.param3,
            it.param4, it.x, it.y, it.z, M.MAV_MISSION_TYPE_MISSION))
    return None, "upload did not finish within 10 s"


def check_mission(g: Ground, r: Report) -> None:
    items, why = download_mission(g)
    if why:
        r.add("mission", False, f"download: {why}")
        return
    result, why = upload_mission(g, items)
    if result is None:
        r.add("mission", False, f"download of {len(items)} items OK; upload of the same: {why}")
        return
    if result != M.MAV_MISSION_ACCEPTED:
        name = M.enums["MAV_MISSION_RESULT"][result].name if result in M.enums["MAV_MISSION_RESULT"] else result
        r.add("mission", True, f"download of {len(items)} items OK; upload answered {name} (refused in this state)")
        return
    again, why = download_mission(g)
    same = [_item_key(a) for a in again] == [_item_key(b) for b in items]
    r.add("mission", not why and same, f"{len(items)} items downloaded, uploaded back (ACCEPTED) and read again "
          + ("unchanged" if same else f"different: {why or 'items changed'}"))


# --------------------------------------------------------------------- failsafe
def plant_loss_params(params: dict) -> dict[str, float]:
    return {n: m.param_value for n, m in params.items()
            if n.startswith("FS_") and any(w in n for w in _PLANT_LOSS_WORDS)}


def check_plant_loss_failsafe(g: Ground, r: Report, params: dict, stop_frames: Callable[[], None]) -> None:
    """Frames stop; within the failsafe's timeout (+10 s) the GCS must see CRITICAL/EMERGENCY or a warning."""
    fs = plant_loss_params(params)
    if not fs:
        r.add("failsafe-plant-loss", None, "this firmware has no plant-loss failsafe parameter (FS_* naming PLANT, SENS or HIL)")
        return
    # An action of 0 is "continue" in the ArduPilot/PX4 manner: the failsafe may then stay silent.
    off = [n for n, v in fs.items() if n.endswith(("_ENABLE", "_EN", "_ACT", "_ACTION")) and v == 0]
    timeout = next((v for n, v in fs.items() if "TIMEOUT" in n or n.endswith(("_TO", "_S"))), 5.0)
    stop_frames()
    t0 = g.clock()
    n_txt = len(g.status_texts)
    limit = (timeout if math.isfinite(timeout) and timeout > 0 else 5.0) + 10.0
    while g.clock() - t0 < limit:
        g.pump(0.1)
        for t, sev, text in g.status_texts[n_txt:]:
            if sev <= M.MAV_SEVERITY_WARNING:
                r.add("failsafe-plant-loss", True, f"frames stopped: after {t - t0:.1f} s STATUSTEXT '{text}'")
                return
        for t, state in g.vehicle_states:
            if t >= t0 and state in _FAILSAFE_STATES:
                r.add("failsafe-plant-loss", True, f"frames stopped: after {t - t0:.1f} s HEARTBEAT "
                      f"{M.enums['MAV_STATE'][state].name}")
                return
    settings = ", ".join(f"{n} = {v:g}" for n, v in fs.items())
    if off:
        r.add("failsafe-plant-loss", None, f"frames stopped, nothing shown within {limit:g} s, as configured ({settings})")
        return
    r.add("failsafe-plant-loss", False, f"frames stopped; no failsafe seen on the ground link within {limit:g} s ({settings})")
