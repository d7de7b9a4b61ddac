"""Fault injection in the plant, in the manner of ArduPilot's SIM_* failures and PX4's failure injection.

A fault is a :class:`FaultSpec`: a *kind* acting on a *target* from an onset (sim time
``at_s`` or the first time the true altitude reaches ``at_altitude_m``) for ``duration_s``
(0 = until cleared) with a *magnitude* in the target's own unit. Targets and kinds:

==================  ==============================================  ==========================================
target              kinds                                           magnitude
==================  ==============================================  ==========================================
any sensor channel  stuck (holds the value at onset)                ignored
(SensorFrame        bias (step)                                     offset, channel unit
field: dp_pa,       drift                                           channel unit per second from onset
p_atm_pa, t_air_k,  noise (burst)                                   standard deviation, channel unit
gps_altitude_m...)  dropout (no reading: NaN; the HIL adapter       ignored
                    omits HIL_SENSOR / HIL_GPS for their channels)
                    nan (NaN; +inf if magnitude > 0, -inf if < 0)   sign only
                    spike (added; one frame when duration_s = 0,    offset, channel unit
                    then it ends)
valve               stuck_closed, stuck_open                        ignored
                    stuck_partial                                   opening 0..1
thrust              lost (0 N), capped                              cap [N] for capped
helium              leak                                            kg/s out of the envelope
ballonet            leak                                            kg/s of ballonet air
hil                 loss (frames not delivered; the plant runs on   probability per frame, (0, 1]
                    with the held actuators)
                    delay (frames delivered late)                   seconds
                    time_offset (time_usec shifted)                 seconds (signed)
                    seq_jump (frame_seq shifted)                    frames (signed integer)
==================  ==============================================  ==========================================

Sensor faults act on the SensorFrame the plant reports, actuator faults on the
ActuatorInput before ``Plant.step``, leaks through ``Plant.set_disturbance`` and HIL
faults in :class:`plant.hil.HilBridge`. Randomness (noise, loss) comes from one numpy
Generator per fault, seeded from (run seed, fault number): a run is reproducible under
lockstep and a fault never shifts the plant's own sensor-noise draws. With no fault
active every hook is the identity, so fault-free runs are bit-identical.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from plant.state import SENSOR_NAMES, ActuatorInput, SensorFrame

log = logging.getLogger(__name__)

# The fault contract, as mavlink_dialect/faults.py states it for run-time requests (MAV_CMD_AIRSHIP_FAULT):
# the plant may import the dialect only in its HIL adapter, so scenario files are checked against this copy
# and a test (tests/firmware/test_fault_contract.py) keeps the two equal.
SENSOR_KINDS = ("stuck", "bias", "drift", "noise", "dropout", "nan", "spike")
KINDS: Dict[str, tuple] = {
    **{name: SENSOR_KINDS for name in SENSOR_NAMES},
    "valve": ("stuck_closed", "stuck_open", "stuck_partial"),
    "thrust": ("lost", "capped"),
    "helium": ("leak",),
    "ballonet": ("leak",),
    "hil": ("loss", "delay", "time_offset", "seq_jump"),
}
TARGETS = tuple(KINDS)
#: (low, high) of the magnitude per kind; kinds not listed ignore it.
MAGNITUDE_RANGE: Dict[str, tuple] = {
    "bias": (-1e7, 1e7), "drift": (-1e5, 1e5), "noise": (0.0, 1e7), "spike": (-1e9, 1e9), "nan": (-1.0, 1.0),
    "stuck_partial": (0.0, 1.0), "capped": (0.0, 1e6), "leak": (0.0, 100.0), "loss": (0.0, 1.0),
    "delay": (0.0, 60.0), "time_offset": (-1e7, 1e7), "seq_jump": (-1e9, 1e9),
}
POSITIVE_MAGNITUDE = frozenset({"leak", "delay", "loss"})  # magnitude also > 0
INTEGER_MAGNITUDE = frozenset({"seq_jump"})  # magnitude a non-zero integer
IGNORED_MAGNITUDE_RANGE = (-1e9, 1e9)  # kinds that ignore the magnitude
DURATION_RANGE_S = (0.0, 1e7)
ONSET_TIME_RANGE_S = (0.0, 1e7)
ONSET_ALTITUDE_RANGE_M = (-500.0, 50_000.0)
#: HIL message -> the SensorFrame channels it carries (a dropout of all of them omits the message).
HIL_SENSOR_CHANNELS = ("p_atm_pa", "dp_pa", "accel_up_mps2")
HIL_GPS_CHANNELS = ("gps_altitude_m", "gps_climb_mps")


class FaultError(ValueError):
    """A fault description failed validation (one line naming the key and the allowed values)."""


@dataclass(frozen=True)
class FaultSpec:
    kind: str
    target: str
    at_s: Optional[float] = None  # onset in sim time; None with at_altitude_m None = at once
    at_altitude_m: Optional[float] = None  # onset when the true altitude first reaches this
    duration_s: float = 0.0  # 0 = until cleared (a spike: one frame)
    magnitude: float = 0.0

    def describe(self) -> str:
        onset = (f"at {self.at_s:g} s" if self.at_s is not None else
                 f"at {self.at_altitude_m:g} m" if self.at_altitude_m is not None else "now")
        dur = f" for {self.duration_s:g} s" if self.duration_s > 0 else ""
        mag = f" {self.magnitude:g}" if self.kind in MAGNITUDE_RANGE else ""
        return f"{self.target} {self.kind}{mag} {onset}{dur}"


_KEYS = ("kind", "target", "at_s", "at_altitude_m", "duration_s", "magnitude")


def _number(where: str, key: str, value: Any, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise FaultError(f"{where}.{key} = {value!r} is not valid; allowed a number in [{lo:g}, {hi:g}]")
    return float(value)


def check_fault(raw: Any, where: str = "faults") -> FaultSpec:
    """One validated FaultSpec from a mapping (a scenario's ``[[faults]]`` entry or a runtime request)."""
    if not isinstance(raw, dict):
        raise FaultError(f"{where} = {raw!r} must be a table; allowed keys {', '.join(_KEYS)}")
    for key, value in raw.items():
        if key not in _KEYS:
            raise FaultError(f"unknown key {where}.{key} = {value!r}; allowed keys {', '.join(_KEYS)}")
    # Each field's type first: a list or a table where a name belongs is refused before it is looked up
    # (an unhashable value in a dict lookup would raise TypeError), a number is checked by _number.
    target = raw.get("target")
    if not isinstance(target, str) or target not in KINDS:
        raise FaultError(f"{where}.target = {target!r} is not valid; allowed one of {'|'.join(TARGETS)}")
    kind = raw.get("kind")
    if not isinstance(kind, str) or kind not in KINDS[target]:
        raise FaultError(f"{where}.kind = {kind!r} is not valid for target {target}; "
                         f"allowed one of {'|'.join(KINDS[target])}")
    at_s = raw.get("at_s")
    at_alt = raw.get("at_altitude_m")
    if at_s is not None and at_alt is not None:
        raise FaultError(f"{where}.at_altitude_m = {at_alt!r} given with at_s; allowed one onset, at_s or "
                         "at_altitude_m")
    at_s = None if at_s is None else _number(where, "at_s", at_s, *ONSET_TIME_RANGE_S)
    at_alt = None if at_alt is None else _number(where, "at_altitude_m", at_alt, *ONSET_ALTITUDE_RANGE_M)
    duration = _number(where, "duration_s", raw.get("duration_s", 0.0), *DURATION_RANGE_S)
    mag = raw.get("magnitude", 0.0)
    if kind in MAGNITUDE_RANGE:
        lo, hi = MAGNITUDE_RANGE[kind]
        mag = _number(where, "magnitude", mag, lo, hi)
        if kind in INTEGER_MAGNITUDE and (mag != int(mag) or mag == 0):
            raise FaultError(f"{where}.magnitude = {mag!r} is not valid; allowed a non-zero integer for {kind}")
        if kind in POSITIVE_MAGNITUDE and mag <= 0.0:
            raise FaultError(f"{where}.magnitude = {mag!r} is not valid; allowed a number in (0, {hi:g}] for {kind}")
    else:
        mag = _number(where, "magnitude", mag, *IGNORED_MAGNITUDE_RANGE)
    return FaultSpec(kind, target, at_s, at_alt, duration, mag)


def parse_faults(raw: Any) -> tuple:
    """The scenario's ``[[faults]]`` array (FaultError names the entry and the key)."""
    if not isinstance(raw, list):
        raise FaultError(f"faults = {raw!r} must be an array of tables ([[faults]]); allowed keys "
                         f"{', '.join(_KEYS)}")
    return tuple(check_fault(entry, f"faults[{i}]") for i, entry in enumerate(raw))


class _Fault:
    __slots__ = ("id", "spec", "rng", "start_s", "end_s", "held", "frames")

    def __init__(self, fid: int, spec: FaultSpec, rng: np.random.Generator):
        self.id, self.spec, self.rng = fid, spec, rng
        self.start_s: Optional[float] = None
        self.end_s = math.inf
        self.held: Optional[float] = None  # stuck: the value at onset
        self.frames = 0  # frames acted on


class FaultInjector:
    """The active faults of one plant; every hook is the identity while none is active."""

    def __init__(self, specs: Sequence[FaultSpec] = (), seed: int = 0):
        self.seed = seed
        self._next_id = 1
        self.pending: List[_Fault] = []
        self.active: List[_Fault] = []
        self.history: List[tuple] = []  # (id, description, start_s, end_s)
        self.sensor_faults: List[_Fault] = []
        self.actuator_faults: List[_Fault] = []
        self.hil_faults: List[_Fault] = []
        self.leak_kgps = (0.0, 0.0)  # (helium, ballonet air)
        self.idle = True  # nothing pending or active: the plant skips update()
        for spec in specs:
            self.add(spec)

    # -- management ---------------------------------------------------------
    def add(self, spec: FaultSpec, now_s: float = 0.0) -> int:
        """Schedule a fault; a runtime fault without onset starts at ``now_s``. Returns its id."""
        fid = self._next_id
        self._next_id += 1
        if spec.at_s is None and spec.at_altitude_m is None:
            spec = replace(spec, at_s=now_s)
        self.pending.append(_Fault(fid, spec, np.random.default_rng([self.seed, fid])))
        self.idle = False
        return fid

    def clear(self, fid: Optional[int] = None, now_s: float = 0.0) -> int:
        """End one fault (or all with None), pending or active; returns how many were removed."""
        n = 0
        for f in list(self.active):
            if fid is None or f.id == fid:
                self._end(f, now_s)
                n += 1
        keep = [f for f in self.pending if fid is not None and f.id != fid]
        n += len(self.pending) - len(keep)
        self.pending = keep
        self._rebuild()
        return n

    def describe(self) -> List[str]:
        lines = [f"#{f.id} {f.spec.describe()} active since {f.start_s:.1f} s" for f in self.active]
        lines += [f"#{f.id} {f.spec.describe()} pending" for f in self.pending]
        return lines

    # -- per frame ----------------------------------------------------------
    def update(self, t_s: float, altitude_m: Callable[[], float]) -> bool:
        """Start due faults and end expired ones; True when the set of active faults changed."""
        changed = False
        for f in list(self.active):
            if t_s >= f.end_s - 1e-9:
                self._end(f, t_s)
                changed = True
        if self.pending:
            h = None
            for f in list(self.pending):
                s = f.spec
                if s.at_s is not None:
                    due = t_s >= s.at_s - 1e-9
                else:
                    h = altitude_m() if h is None else h
                    due = h >= s.at_altitude_m
                if due:
                    self.pending.remove(f)
                    f.start_s = t_s
                    f.end_s = t_s + s.duration_s if s.duration_s > 0 else math.inf
                    self.active.append(f)
                    log.info("fault #%d starts at t=%.1f s: %s", f.id, t_s, s.describe())
                    changed = True
        if changed:
            self._rebuild()
        return changed

    def _end(self, f: _Fault, t_s: float) -> None:
        self.active.remove(f)
        self.history.append((f.id, f.spec.describe(), f.start_s, t_s))
        log.info("fault #%d ends at t=%.1f s: %s", f.id, t_s, f.spec.describe())

    def _rebuild(self) -> None:
        act = self.active
        self.sensor_faults = [f for f in act if f.spec.target in SENSOR_NAMES]
        self.actuator_faults = [f for f in act if f.spec.target in ("valve", "thrust")]
        self.hil_faults = [f for f in act if f.spec.target == "hil"]
        he = sum(f.spec.magnitude for f in act if f.spec.target == "helium")
        air = sum(f.spec.magnitude for f in act if f.spec.target == "ballonet")
        self.leak_kgps = (he, air)
        self.idle = not act and not self.pending

    # -- hooks --------------------------------------------------------------
    def sensors(self, frame: SensorFrame) -> SensorFrame:
        """The frame as the faulty sensors report it."""
        if not self.sensor_faults:
            return frame
        values = dict(frame.__dict__)
        t = frame.time_s
        fired = []  # one-frame spikes: over once they have acted
        for f in self.sensor_faults:
            s = f.spec
            ch = s.target
            v = values[ch]
            k = s.kind
            if k == "stuck":
                if f.held is None:
                    f.held = v
                v = f.held
            elif k == "bias":
                v = v + s.magnitude
            elif k == "drift":
                v = v + s.magnitude * (t - f.start_s)
            elif k == "noise":
                v = v + s.magnitude * float(f.rng.standard_normal())
            elif k == "dropout":
                v = math.nan
            elif k == "nan":
                v = math.inf if s.magnitude > 0 else (-math.inf if s.magnitude < 0 else math.nan)
            elif k == "spike":
                v = v + s.magnitude
                if s.duration_s <= 0:
                    fired.append(f)
            f.frames += 1
            values[ch] = v
        if fired:
            for f in fired:
                self._end(f, t)
            self._rebuild()
        return SensorFrame(**values)

    def dropped_channels(self) -> frozenset:
        return frozenset(f.spec.target for f in self.sensor_faults if f.spec.kind == "dropout")

    def actuators(self, act: ActuatorInput) -> ActuatorInput:
        """What the faulty actuators deliver for the commanded input."""
        if not self.actuator_faults:
            return act
        valve, thrust = act.valve_opening, act.thrust_n
        for f in self.actuator_faults:
            s = f.spec
            if s.kind == "stuck_closed":
                valve = 0.0
            elif s.kind == "stuck_open":
                valve = 1.0
            elif s.kind == "stuck_partial":
                valve = s.magnitude
            elif s.kind == "lost":
                thrust = 0.0
            elif s.kind == "capped":
                thrust = min(thrust, s.magnitude)
        return ActuatorInput(valve_opening=valve, thrust_n=thrust)

    def hil(self, kind: str) -> Optional[_Fault]:
        """The first active HIL fault of this kind."""
        for f in self.hil_faults:
            if f.spec.kind == kind:
                return f
        return None
