"""The ground-link side of an acceptance run: a minimal GCS for parameter, command and mission conformance.

Only what any MAVLink autopilot should do is asked: the parameter protocol (list, read by name and index,
a write echoed with the new value), one COMMAND_ACK per COMMAND_LONG (UNSUPPORTED for an unknown command),
the mission download/upload handshake. The plant-loss failsafe is in :mod:`plant.hilcheck.failsafe`.
"""

from __future__ import annotations

import math
from typing import Callable

from mavlink_dialect import mavlink
from mavlink_dialect.contract import as_float32
from mavlink_dialect.modes import PHASE_NAMES, phase_of_custom_mode

from plant.hilcheck.report import Report

M = mavlink
_UNKNOWN_COMMAND = 42424  # no MAV_CMD has this id
#: The one state in which the contract lets the vehicle refuse any mission (docs/contracts.md#missions).
_REFUSES_ANY_PROFILE = M.AIRSHIP_PHASE_DECELERATION
_QUIET_S = 0.3  # no more answers to a request after this long without one


class Ground:
    """A ground station on ``link`` that learns its vehicle from the first autopilot HEARTBEAT."""

    def __init__(self, link, clock: Callable[[], float]):
        self.link, self.clock, self.mav = link, clock, link.mav
        self.target = (0, 0)
        self.status_texts: list[tuple[float, int, str]] = []
        self.vehicle_states: list[tuple[float, int]] = []
        self.vehicle_phase: int | None = None  # AIRSHIP_PHASE from the last HEARTBEAT's custom_mode
        self.alarms: list[tuple[float, int]] = []  # ENVELOPE_STATUS.alarms (AIRSHIP_ALARM)
        self._next_hb = 0.0
        self._backlog: list = []  # received, not yet looked at by a wait

    def pump(self, timeout_s: float) -> list:
        """What arrived (first what an earlier wait left unread), in order."""
        old, self._backlog = self._backlog, []
        msgs = self.link.recv(timeout_s if not old else 0.0)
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
                self.vehicle_phase = phase_of_custom_mode(m.custom_mode)
            elif t == "STATUSTEXT":
                self.status_texts.append((now, m.severity, m.text))
            elif t == "ENVELOPE_STATUS":
                self.alarms.append((now, m.alarms))
        return old + msgs

    def wait(self, match: Callable, timeout_s: float):
        """The first matching message; what came behind it in the same read stays for the next call."""
        deadline = self.clock() + timeout_s
        while (remaining := deadline - self.clock()) > 0:
            msgs = self.pump(min(remaining, 0.05))
            for i, m in enumerate(msgs):
                if match(m):
                    self._backlog = msgs[i + 1:]
                    return m
        return None

    def answers(self, match: Callable, timeout_s: float = 3.0) -> list:
        """Every matching message: the first within ``timeout_s``, then those until a quiet spell (the
        duplicates of an answer must not be taken for the answer to the next request)."""
        first = self.wait(match, timeout_s)
        return [] if first is None else [first] + self.collect(match, 1.0 + _QUIET_S, _QUIET_S)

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
    by_name = g.answers(lambda m: _is_param(m) and m.param_id == name)
    g.link.send(g.mav.param_request_read_encode(*g.target, b"", first.param_index))
    by_index = g.answers(lambda m: _is_param(m) and m.param_index == first.param_index)
    problems = []
    if not by_name or by_name[0].param_index != first.param_index:
        problems.append(f"read of {name} by name: {'wrong index' if by_name else 'no answer'}")
    if not by_index or by_index[0].param_id != name:
        problems.append(f"read of index {first.param_index}: {'wrong name' if by_index else 'no answer'}")
    write = _check_write(g, params)
    if write:
        problems.append(write)
    r.add("params-read-set", not problems, "; ".join(problems)
          or f"{name} read by name and index, a write echoed with the new value and undone")
    return params


def _writable(params: dict):
    """A REAL32 parameter to write: a value nudged by a few float32 steps can be told from the old one."""
    return next((m for m in sorted(params.values(), key=lambda m: m.param_index)
                 if m.param_type == M.MAV_PARAM_TYPE_REAL32 and math.isfinite(m.param_value)
                 and abs(m.param_value) < 1e30), None)


def _set(g: Ground, m, value: float) -> tuple[bool, list[float]]:
    """PARAM_SET; (echoed with ``value``, the values every PARAM_VALUE of that name carried)."""
    seen: list[float] = []

    def match(p) -> bool:
        if _is_param(p) and p.param_id == m.param_id:
            seen.append(p.param_value)
            return _same(p.param_value, value)
        return False

    g.link.send(g.mav.param_set_encode(*g.target, m.param_id.encode(), value, m.param_type))
    ok = bool(g.answers(match))
    return ok, seen


def _check_write(g: Ground, params: dict) -> str:
    """A write to another value must be echoed with that value (an echo of the old one is a refusal; a
    read answer is no echo), then the old value is written back; '' or the problem."""
    m = _writable(params)
    if m is None:
        return "no finite REAL32 parameter to write"
    old = m.param_value
    step = max(abs(old), 1.0) * 2.0 ** -16  # far below any meaning, far above a float32 step
    seen: list[float] = []
    for new in (as_float32(old + step), as_float32(old - step)):  # the other way if the first is out of its range
        ok, got = _set(g, m, new)
        seen += got
        if ok:
            break
    else:
        return (f"PARAM_SET {m.param_id} from {old!r} to {as_float32(old + step)!r} or {new!r}: "
                + (f"echoed {seen[-1]!r}, not the new value" if seen else "no PARAM_VALUE echoed"))
    back, got = _set(g, m, old)
    return "" if back else f"PARAM_SET {m.param_id} back to {old!r}: " + (
        f"echoed {got[-1]!r}" if got else "no PARAM_VALUE echoed")


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


# --------------------------------------------------------------------- commands
def check_commands(g: Ground, r: Report) -> None:
    problems = [_acks(f"unknown command {_UNKNOWN_COMMAND}", g.command(_UNKNOWN_COMMAND), M.MAV_RESULT_UNSUPPORTED),
                _acks("REQUEST_MESSAGE(HEARTBEAT)", g.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HEARTBEAT),
                      M.MAV_RESULT_ACCEPTED)]
    problems = [p for p in problems if p]
    r.add("commands", not problems, "; ".join(problems) or "one COMMAND_ACK each: UNSUPPORTED for an unknown command, "
          "ACCEPTED for REQUEST_MESSAGE")


def _acks(what: str, acks: list, want: int) -> str:
    names = M.enums["MAV_RESULT"]
    wrong = [a.result for a in acks if a.result != want]
    out = [] if len(acks) == 1 else [f"{len(acks)} COMMAND_ACKs (expected 1)"]
    if wrong:
        out.append(f"result {names[wrong[0]].name if wrong[0] in names else wrong[0]} (expected {names[want].name})")
    return f"{what}: {', '.join(out)}" if out else ""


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


def _items(items: list) -> str:
    return f"{len(items)} item" + ("" if len(items) == 1 else "s")


def check_mission(g: Ground, r: Report) -> None:
    items, why = download_mission(g)
    if why:
        r.add("mission", False, f"download: {why}")
        return
    result, why = upload_mission(g, items)
    if result is None:
        r.add("mission", False, f"download of {_items(items)} OK; upload of the same: {why}")
        return
    if result != M.MAV_MISSION_ACCEPTED:
        name = M.enums["MAV_MISSION_RESULT"][result].name if result in M.enums["MAV_MISSION_RESULT"] else result
        phase = g.vehicle_phase
        where = PHASE_NAMES[phase] if phase is not None else "a phase the HEARTBEAT does not name"
        # The firmware's own mission is valid: the contract lets it be refused only while decelerating.
        if result == M.MAV_MISSION_DENIED and phase == _REFUSES_ANY_PROFILE:
            r.add("mission", None, f"download of {_items(items)} OK; upload DENIED in {where}, as the contract "
                  "allows: the upload is not checked")
        else:
            r.add("mission", False, f"download of {_items(items)} OK; the same items uploaded back were "
                  f"answered {name} in {where}")
        return
    again, why = download_mission(g)
    same = [_item_key(a) for a in again] == [_item_key(b) for b in items]
    r.add("mission", not why and same, f"{_items(items)} downloaded, uploaded back (ACCEPTED) and read again "
          + ("unchanged" if same else f"different: {why or 'items changed'}"))
