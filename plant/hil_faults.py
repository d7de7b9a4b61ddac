"""Run-time fault requests over the HIL link: dialect AIRSHIP_FAULT <-> :mod:`plant.faults`.

The ground station sends MAV_CMD_AIRSHIP_FAULT to the vehicle, the vehicle forwards it
to the plant as AIRSHIP_FAULT (so an external plant process takes requests the same
way), and the plant answers each request with STATUSTEXT lines that the vehicle relays
to the ground prefixed "plant: ". Target and kind travel as the dialect's
AIRSHIP_FAULT_TARGET / AIRSHIP_FAULT_KIND enums, whose entry names are the plant's
target and kind names in upper case.
"""
from __future__ import annotations

import math
from typing import Dict, List

from plant.faults import FaultError, FaultInjector, check_fault


def _names(mavlink, enum: str) -> Dict[int, str]:
    prefix = enum + "_"
    return {v: e.name[len(prefix):].lower() for v, e in mavlink.enums[enum].items()
            if e.name.startswith(prefix) and not e.name.endswith("_ENUM_END")}


def answer_request(faults: FaultInjector, m, now_s: float, mavlink) -> List[str]:
    """Apply one AIRSHIP_FAULT message; returns the STATUSTEXT lines for the answer (each <= 50 bytes).

    ``mavlink`` is the dialect module, handed in by the HIL adapter (plant/hil.py is the only
    plant module that imports the dialect)."""
    if m.action == mavlink.AIRSHIP_FAULT_ACTION_LIST:
        lines = faults.describe()
        return [f"faults: {len(lines)}"] + [line[:50] for line in lines]
    if m.action == mavlink.AIRSHIP_FAULT_ACTION_CLEAR:
        n = faults.clear(m.fault_id or None, now_s)
        return [f"cleared {n} fault(s)" if n else f"no fault #{m.fault_id} to clear"]
    if m.action != mavlink.AIRSHIP_FAULT_ACTION_INJECT:
        return [f"fault request: action {m.action} unknown"]
    target = _names(mavlink, "AIRSHIP_FAULT_TARGET").get(m.target)
    kind = _names(mavlink, "AIRSHIP_FAULT_KIND").get(m.kind)
    if target is None or kind is None:
        return [f"fault rejected: target {m.target} kind {m.kind} unknown"]
    raw = {"target": target, "kind": kind, "magnitude": m.magnitude, "duration_s": m.duration_s}
    if math.isfinite(m.at_altitude_m):
        raw["at_altitude_m"] = m.at_altitude_m
    elif m.start_delay_s > 0:
        raw["at_s"] = now_s + m.start_delay_s
    try:
        spec = check_fault(raw, "fault")
    except FaultError as exc:
        return [f"rejected: {str(exc).replace('fault.', '')}"[:50]]
    fid = faults.add(spec, now_s)
    return [f"fault #{fid} {spec.describe()}"[:50]]
