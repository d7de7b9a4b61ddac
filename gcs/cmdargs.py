"""Arguments of console/script commands, parsed without a vehicle.

Every number a command sends is checked here, where it enters: a script is checked line
by line before its first command runs, and a value that the wire cannot carry (float32
fields) is refused with one line instead of failing inside the encoder.
"""

from __future__ import annotations

import math
import re
from types import MappingProxyType
from typing import Callable

from gcs.client import ClientError
from gcs.telemetry import FIELD_NAMES, PHASE_VALUES
from mavlink_dialect import faults as fault_contract
from mavlink_dialect import mavlink, modes
from mavlink_dialect.contract import as_float32

#: The largest float32: COMMAND_LONG params and PARAM_SET values are float32 on the wire.
FLOAT32_MAX = 3.4028235e38
#: Longest sleep or wait (s, about 11.6 days): a script that waits longer is a typo.
MAX_WAIT_S = 1e6
#: The vehicle streams at most every 1000 µs (1 kHz); a faster request would round to 0 µs, "default".
MAX_RATE_HZ = 1000.0
#: Slowest stream rate: every 2000 s. The vehicle refuses an interval above int32 µs (MESSAGE_INTERVAL's
#: field, about 2147 s); 2e9 µs is also exact as the float32 parameter.
MIN_RATE_HZ = 5e-4
WAIT_OPTIONS = ("timeout=", "sim_timeout=")


def number(s: str, what: str, lo: float = -FLOAT32_MAX, hi: float = FLOAT32_MAX) -> float:
    try:
        v = float(s)
    except ValueError:
        raise ClientError(f"{what}: not a number: {s!r}") from None
    if not math.isfinite(v):  # a NaN timeout never expires; no vehicle value is infinite
        raise ClientError(f"{what}: not a finite number: {s!r}")
    if not lo <= v <= hi:
        raise ClientError(f"{what}: {s} outside [{lo:g}, {hi:g}]")
    return v


def seconds(s: str, what: str) -> float:
    return number(s, what, 0.0, MAX_WAIT_S)


def message_id(name: str) -> int:
    key = name.upper()
    msg_id = int(key) if key.isdigit() else getattr(mavlink, f"MAVLINK_MSG_ID_{key}", None)
    if msg_id is None or msg_id not in mavlink.mavlink_map:
        raise ClientError(f"unknown message {name}")
    return msg_id


def rate_hz(s: str) -> float:
    """A stream rate: 0 = off, -1 = the vehicle's default, else MIN_RATE_HZ..MAX_RATE_HZ."""
    v = number(s, "rate")
    if v in (0.0, -1.0) or MIN_RATE_HZ <= v <= MAX_RATE_HZ:
        return v
    raise ClientError(f"rate: {s} Hz: expected 0 (off), -1 (default) or {MIN_RATE_HZ:g}-{MAX_RATE_HZ:g} Hz")


_COND = re.compile(r"^([a-z_]+)\s*(>=|<=|==|!=|=|>|<)\s*(\S+)$")
OPS = MappingProxyType({
    ">=": lambda x, y: x >= y, "<=": lambda x, y: x <= y, ">": lambda x, y: x > y, "<": lambda x, y: x < y,
    "==": lambda x, y: x == y, "=": lambda x, y: x == y, "!=": lambda x, y: x != y,
})


def parse_condition(expr: str) -> tuple[str, Callable[[float, float], bool], float]:
    m = _COND.match(expr.strip().lower())
    if not m:
        raise ClientError(f"bad condition {expr!r}: expected FIELD OP VALUE, e.g. altitude>=20000")
    name, op, value = m.groups()
    if name not in FIELD_NAMES:
        raise ClientError(f"unknown field {name!r}; fields: {', '.join(FIELD_NAMES)}")
    if name == "phase" and value.upper() in PHASE_VALUES:
        v = float(PHASE_VALUES[value.upper()])
    else:
        v = number(value, name)
    return name, OPS[op], v


def wait_args(a: list[str]) -> tuple[str, tuple, dict[str, float]]:
    """``FIELD OP VALUE [timeout=S] [sim_timeout=S]`` -> (expression, parsed condition, options)."""
    opts = {k: seconds(v, k) for k, _, v in (x.partition("=") for x in a if x.startswith(WAIT_OPTIONS))}
    expr = " ".join(x for x in a if not x.startswith(WAIT_OPTIONS))
    return expr, parse_condition(expr), opts


FAULT_TARGETS = dict(fault_contract.TARGET_VALUES)
FAULT_KINDS = dict(fault_contract.KIND_VALUES)
_NO_MAGNITUDE = frozenset(FAULT_KINDS) - set(fault_contract.MAGNITUDE_RANGE)  # typed without one
FAULT_USAGE = ("usage: fault TARGET KIND [MAGNITUDE] [DURATION_S] [in=DELAY_S] [at=ALTITUDE_M] | fault list | "
               "fault clear [ID]")


def fault_params(a: list[str]) -> tuple:
    """The seven MAV_CMD_AIRSHIP_FAULT params of ``fault ...``, checked against the fault contract (the
    vehicle would DENY them; refusing here tells the operator why before anything is sent)."""
    params = _fault_params(a)
    # as the vehicle reads them (``number`` has already refused what float32 cannot hold)
    why = fault_contract.check_command(tuple(as_float32(x) for x in params))
    if why:
        raise ClientError(f"fault: {why}")
    return params


FAULT_OPTIONS = ("in", "at")
#: Kinds whose magnitude may be left out: nan's is only a sign (0 = NaN, +1 = +inf, -1 = -inf).
_OPTIONAL_MAGNITUDE = frozenset({"nan"})


def _fault_params(a: list[str]) -> tuple:
    M = mavlink
    if not a:
        raise ClientError(FAULT_USAGE)
    if a[0] == "list":
        _surplus(a[1:], "fault list")
        return (M.AIRSHIP_FAULT_ACTION_LIST, 0, 0, 0, 0, 0, 0)
    if a[0] == "clear":
        _surplus(a[2:], "fault clear [ID]")
        return (M.AIRSHIP_FAULT_ACTION_CLEAR, number(a[1], "fault id") if len(a) > 1 else 0, 0, 0, 0, 0, 0)
    if len(a) < 2 or a[0] not in FAULT_TARGETS or a[1] not in FAULT_KINDS:
        raise ClientError(f"{FAULT_USAGE}; targets {'|'.join(FAULT_TARGETS)}; kinds {'|'.join(FAULT_KINDS)}")
    kind = a[1]
    opts: dict[str, float] = {}
    for k, _, v in (x.partition("=") for x in a[2:] if "=" in x):
        if k not in FAULT_OPTIONS:  # a mistyped onset (delay=300) must not inject now
            raise ClientError(f"fault: unknown option {k}=; accepted: {', '.join(o + '=' for o in FAULT_OPTIONS)}")
        opts[k] = number(v, k)
    nums = [number(x, "number") for x in a[2:] if "=" not in x]
    if kind in _NO_MAGNITUDE:
        _surplus(nums[1:], f"fault TARGET {kind} [DURATION_S] ({kind} takes no magnitude)", a)
        nums = [0.0] + nums
    else:
        if not nums and kind not in _OPTIONAL_MAGNITUDE:
            raise ClientError(f"fault: {kind} needs a MAGNITUDE: fault {a[0]} {kind} MAGNITUDE [DURATION_S]")
        _surplus(nums[2:], f"fault TARGET {kind} MAGNITUDE [DURATION_S]", a)
    mag, dur = (nums + [0.0, 0.0])[:2]
    return (M.AIRSHIP_FAULT_ACTION_INJECT, FAULT_TARGETS[a[0]], FAULT_KINDS[kind], mag, dur,
            opts.get("in", 0.0), opts.get("at", 0.0))


def _surplus(extra: list, usage: str, words: list[str] | None = None) -> None:
    """Refuse surplus arguments by name; ``words`` (an inject's) names them as typed and adds the options."""
    if not extra:
        return
    if words is not None:
        extra = [x for x in words[2:] if "=" not in x][-len(extra):]
        usage += " " + " ".join(f"[{o}=...]" for o in FAULT_OPTIONS)
    raise ClientError(f"fault: unexpected {' '.join(map(str, extra))}; usage: {usage}")


def speed(a: list[str]) -> float:
    if len(a) != 1:
        raise ClientError("usage: speed V")
    v = number(a[0], "speed")
    if not v > 0:  # MAVLink's -1 means "no change" and the vehicle refuses 0: a climb speed is positive
        raise ClientError(f"speed: {a[0]} m/s: must be above 0")
    return v


def _nargs(lo: int, hi: int, usage: str):
    def check(a: list[str]) -> None:
        if not lo <= len(a) <= hi:
            raise ClientError(f"usage: {usage}")
    return check


def _mode(a):
    if len(a) != 1 or modes.phase_by_name(a[0]) is None:
        raise ClientError(f"usage: mode {'|'.join(modes.PHASE_NAMES)}")


def _ascend(a):
    _nargs(0, 1, "ascend [CEILING_M]")(a)
    if a:
        number(a[0], "ceiling")


def _dp_target(a):
    _nargs(1, 2, "dp-target PA [TAU_S]")(a)
    [number(x, w) for x, w in zip(a, ("dP", "tau"))]


def _interval(a):
    _nargs(2, 2, "interval MESSAGE HZ")(a)
    message_id(a[0])
    rate_hz(a[1])


_PARAM_USAGE = "param list [PATTERN] | get NAME | set NAME VALUE | save FILE | load FILE"


def _param(a):
    sub = a[0] if a else "list"
    n = {"list": (1, 2), "get": (2, 2), "set": (3, 3), "save": (2, 2), "load": (2, 2)}.get(sub)
    if n is None or not n[0] <= max(len(a), 1) <= n[1]:
        raise ClientError(f"usage: {_PARAM_USAGE}")
    if sub == "set":
        number(a[2], a[1])


def _mission(a):
    if not (a and (a[0] == "upload" and len(a) == 2 or a[0] == "download" and len(a) <= 2
                   or a[0] == "clear" and len(a) == 1)):
        raise ClientError("usage: mission upload FILE|NAME | download [FILE] | clear")


def _sleep(a):
    _nargs(0, 1, "sleep S")(a)
    if a:
        seconds(a[0], "seconds")


def _none(name):
    return _nargs(0, 0, name)


#: name -> check(args): raises ClientError with the one-line reason; the command itself then runs unchecked.
CHECKS: MappingProxyType = MappingProxyType({
    "status": _none("status"), "arm": _none("arm"), "disarm": _none("disarm"), "ascend": _ascend,
    "hold": _none("hold"), "mode": _mode, "speed": speed, "dp-target": _dp_target, "abort": _none("abort"),
    "reboot": _none("reboot"),
    "fault": fault_params, "interval": _interval, "param": _param, "mission": _mission,
    "signing": _nargs(1, 2, "signing setup [KEYFILE]"), "log": _nargs(1, 2, "log start [FILE] | stop"),
    "wait": wait_args, "sleep": _sleep, "help": lambda a: None, "quit": lambda a: None,
})
