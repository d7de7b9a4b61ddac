"""The fault-injection contract: which kinds act on which target, and the limits of a request.

MAV_CMD_AIRSHIP_FAULT (ground station -> vehicle) and AIRSHIP_FAULT (vehicle -> plant) carry
target and kind as AIRSHIP_FAULT_TARGET / AIRSHIP_FAULT_KIND values; their names here are the
entry names in lower case (``dp_pa``, ``stuck_partial``). This is the one table of what the
plant accepts, so every side can refuse a request with its reason before it travels:

* the vehicle (``firmware_sim/fault_relay.py``) answers DENIED with a STATUSTEXT instead of
  forwarding a request the plant would reject;
* the ground station (``gcs/cmdargs.py``) refuses a typed ``fault`` command before sending it;
* the plant keeps its own copy for scenario files (``plant/faults.py``: the plant may import
  the dialect only in its HIL adapter), pinned to this one by a test.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Mapping, Optional, Sequence

from mavlink_dialect.bindings import load

_mav = load()


def _names(enum_name: str) -> Mapping[str, int]:
    prefix = enum_name + "_"
    return MappingProxyType({e.name[len(prefix):].lower(): v for v, e in sorted(_mav.enums[enum_name].items())
                             if not e.name.endswith("_ENUM_END")})


#: Target name -> AIRSHIP_FAULT_TARGET value, and kind name -> AIRSHIP_FAULT_KIND value.
TARGET_VALUES = _names("AIRSHIP_FAULT_TARGET")
KIND_VALUES = _names("AIRSHIP_FAULT_KIND")
TARGET_NAMES = MappingProxyType({v: k for k, v in TARGET_VALUES.items()})
KIND_NAMES = MappingProxyType({v: k for k, v in KIND_VALUES.items()})

SENSOR_KINDS = ("stuck", "bias", "drift", "noise", "dropout", "nan", "spike")
_OTHER_KINDS = {
    "valve": ("stuck_closed", "stuck_open", "stuck_partial"),
    "thrust": ("lost", "capped"),
    "helium": ("leak",),
    "ballonet": ("leak",),
    "hil": ("loss", "delay", "time_offset", "seq_jump"),
}
#: Target -> the kinds valid for it; every AIRSHIP_FAULT_TARGET entry not in _OTHER_KINDS is a sensor channel.
KINDS: Mapping[str, tuple] = MappingProxyType({t: _OTHER_KINDS.get(t, SENSOR_KINDS) for t in TARGET_VALUES})
#: (low, high) of the magnitude per kind (its unit: AIRSHIP_FAULT_KIND); kinds not listed ignore it.
MAGNITUDE_RANGE: Mapping[str, tuple] = MappingProxyType({
    "bias": (-1e7, 1e7), "drift": (-1e5, 1e5), "noise": (0.0, 1e7), "spike": (-1e9, 1e9), "nan": (-1.0, 1.0),
    "stuck_partial": (0.0, 1.0), "capped": (0.0, 1e6), "leak": (0.0, 100.0), "loss": (0.0, 1.0),
    "delay": (0.0, 60.0), "time_offset": (-1e7, 1e7), "seq_jump": (-1e9, 1e9),
})
#: Kinds whose magnitude must also be > 0 (a leak, delay or loss of 0 would be no fault at all; any
#: positive loss probability is kept, so that one that crossed the link as a float32 is not refused).
POSITIVE_MAGNITUDE = frozenset({"leak", "delay", "loss"})
#: Kinds whose magnitude must be a non-zero integer (frames).
INTEGER_MAGNITUDE = frozenset({"seq_jump"})
#: The magnitude of a kind that ignores it must still be a number in this range.
IGNORED_MAGNITUDE_RANGE = (-1e9, 1e9)
DURATION_RANGE_S = (0.0, 1e7)  # 0 = until cleared
ONSET_TIME_RANGE_S = (0.0, 1e7)  # the plant's onset time; a request's start delay is counted from now
ONSET_ALTITUDE_RANGE_M = (-500.0, 50_000.0)
FAULT_ID_MAX = 0xFFFF  # AIRSHIP_FAULT.fault_id is uint16


def _outside(what: str, value: float, lo: float, hi: float, unit: str = "") -> str:
    if math.isfinite(value) and lo <= value <= hi:
        return ""
    return f"{what} {value:g}{unit} outside [{lo:g}, {hi:g}]"


def check_inject(target: str, kind: str, magnitude: float = 0.0, duration_s: float = 0.0,
                 start_delay_s: float = 0.0, at_altitude_m: Optional[float] = None) -> str:
    """Why the plant would refuse this fault (one line), or '' if it would not. ``at_altitude_m`` None = none."""
    if target not in KINDS:
        return f"target {target!r} unknown; allowed {'|'.join(KINDS)}"
    kinds = KINDS[target]
    if kind not in kinds:
        return f"kind {kind!r} is not valid for target {target}; allowed {'|'.join(kinds)}"
    if kind in MAGNITUDE_RANGE:
        lo, hi = MAGNITUDE_RANGE[kind]
        why = _outside("magnitude", magnitude, lo, hi)
        if why:
            return f"{why} for {kind}"
        if kind in POSITIVE_MAGNITUDE and magnitude <= 0.0:
            return f"magnitude {magnitude:g} outside ({lo:g}, {hi:g}] for {kind}"
        if kind in INTEGER_MAGNITUDE and (magnitude != int(magnitude) or magnitude == 0.0):
            return f"magnitude {magnitude:g} is not a non-zero integer for {kind}"
    else:
        why = _outside("magnitude", magnitude, *IGNORED_MAGNITUDE_RANGE)
        if why:
            return f"{why} ({kind} ignores it)"
    why = (_outside("duration", duration_s, *DURATION_RANGE_S, " s")
           or _outside("start delay", start_delay_s, *ONSET_TIME_RANGE_S, " s"))
    if why:
        return why
    if at_altitude_m is not None:
        if start_delay_s > 0.0:
            return "both a start delay and an onset altitude given; allowed one onset"
        return _outside("onset altitude", at_altitude_m, *ONSET_ALTITUDE_RANGE_M, " m")
    return ""


def onset_altitude(p7: float) -> Optional[float]:
    """MAV_CMD_AIRSHIP_FAULT param7 as an onset altitude: 0 or NaN (unset) = none."""
    return None if p7 == 0.0 or math.isnan(p7) else p7


def check_command(params: Sequence[float]) -> str:
    """Why MAV_CMD_AIRSHIP_FAULT params p1..p7 would be refused (one line), or '' if they would not."""
    action, p2, kind, mag, dur, delay, alt = params
    if not all(math.isfinite(p) for p in params[:6]):
        return "parameters 1-6 must be finite numbers"
    if action == _mav.AIRSHIP_FAULT_ACTION_INJECT:
        target_name = TARGET_NAMES.get(int(p2)) if p2 == int(p2) else None
        kind_name = KIND_NAMES.get(int(kind)) if kind == int(kind) else None
        if target_name is None:
            return f"target {p2:g} unknown (AIRSHIP_FAULT_TARGET 0-{max(TARGET_NAMES)})"
        if kind_name is None:
            return f"kind {kind:g} unknown (AIRSHIP_FAULT_KIND 0-{max(KIND_NAMES)})"
        return check_inject(target_name, kind_name, mag, dur, delay, onset_altitude(alt))
    if action == _mav.AIRSHIP_FAULT_ACTION_CLEAR:
        if p2 != int(p2) or not 0 <= p2 <= FAULT_ID_MAX:
            return f"clear: fault id {p2:g} invalid; allowed 0 (all) to {FAULT_ID_MAX}"
        return ""
    if action == _mav.AIRSHIP_FAULT_ACTION_LIST:
        return ""
    return f"action {action:g} unknown (0 inject, 1 clear, 2 list)"
