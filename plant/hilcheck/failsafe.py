"""The plant-loss failsafe as a ground station sees it: frames stop, and the firmware must say so.

Only a change that the stop caused counts: the ground link is watched while frames still flow (the
baseline), and after the stop the firmware must show something new, no earlier than half its own sensor
timeout (an indication sooner was under way before, or times no silence): a STATUSTEXT of WARNING or
worse that names the loss (the contract's "ALARM sensor timeout …", "FAILSAFE sensor loss: …", "plant
lost: …"), the SENSOR_TIMEOUT bit rising in ENVELOPE_STATUS.alarms, or HEARTBEAT.system_status rising to
CRITICAL or EMERGENCY. A state the vehicle was already in, or a warning about something else, proves
nothing.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from mavlink_dialect import mavlink as M

from plant.hilcheck.ground import Ground
from plant.hilcheck.report import Report

#: Words in a parameter name that point at losing the plant or its sensors.
_PLANT_LOSS_WORDS = ("PLANT", "SENS", "HIL")
_RANK = {M.MAV_STATE_CRITICAL: 1, M.MAV_STATE_EMERGENCY: 2}  # how bad a HEARTBEAT state is (else 0)
_SENSOR_TIMEOUT = M.AIRSHIP_ALARM_SENSOR_TIMEOUT
#: A text that names the loss of the plant or its sensor frames (not a frame loss, not a faulty sensor).
_NAMES_LOSS = re.compile(r"\b(SENSORS?|PLANT|HIL)\b\W*(LINK\W*)?(TIME ?OUT|TIMED OUT|LOSS|LOST|SILENT|STALE)\b"
                         r"|\bNO (SENSOR|PLANT|HIL) (FRAMES?|DATA)\b")
_WATCH_S = 2.0  # the baseline: at least two 1 Hz HEARTBEATs with frames flowing
_DEFAULT_TIMEOUT_S = 5.0  # the firmware names no timeout
_MIN_DELAY_S = 0.5  # no named timeout: at least this long after the stop


@dataclass(frozen=True)
class Baseline:
    """The ground link with frames flowing, just before they stop: what came so far, and the last state."""
    texts: int  # STATUSTEXTs, HEARTBEATs and ENVELOPE_STATUS seen so far
    states: int
    alarm_msgs: int
    state_rank: int  # of the last HEARTBEAT
    alarms: int  # the last ENVELOPE_STATUS.alarms (0 if none)
    loss_named: str  # a text naming the loss while frames flowed ('' if none)


def names_loss(text: str) -> bool:
    return bool(_NAMES_LOSS.search(text.upper().replace("_", " ")))


def watch_with_frames(g: Ground, watch_s: float = _WATCH_S) -> Baseline:
    """Call while frames still flow: what the ground link shows with the plant there."""
    n0 = len(g.status_texts)
    g.collect(lambda m: False, watch_s, watch_s)  # pumps for watch_s
    named = next((text for _, sev, text in g.status_texts[n0:] if sev <= M.MAV_SEVERITY_WARNING and names_loss(text)),
                 "")
    state = g.vehicle_states[-1][1] if g.vehicle_states else None
    return Baseline(len(g.status_texts), len(g.vehicle_states), len(g.alarms), _RANK.get(state, 0),
                    g.alarms[-1][1] if g.alarms else 0, named)


def _indications(g: Ground, base: Baseline) -> list[tuple[float, str]]:
    """Every failsafe indication new since the baseline: (arrival, what), oldest first."""
    out = [(t, f"STATUSTEXT '{text}'") for t, sev, text in g.status_texts[base.texts:]
           if sev <= M.MAV_SEVERITY_WARNING and names_loss(text)]
    rank = base.state_rank
    for t, state in g.vehicle_states[base.states:]:
        if _RANK.get(state, 0) > rank:
            out.append((t, f"HEARTBEAT {M.enums['MAV_STATE'][state].name}"))
        rank = _RANK.get(state, 0)
    alarms = base.alarms
    for t, bits in g.alarms[base.alarm_msgs:]:
        if bits & _SENSOR_TIMEOUT and not alarms & _SENSOR_TIMEOUT:
            out.append((t, "SENSOR_TIMEOUT in ENVELOPE_STATUS.alarms"))
        alarms = bits
    return sorted(out, key=lambda e: e[0])


def plant_loss_params(params: dict) -> dict[str, float]:
    return {n: m.param_value for n, m in params.items()
            if n.startswith("FS_") and any(w in n for w in _PLANT_LOSS_WORDS)}


def loss_timeout(params: dict) -> tuple[str, float] | None:
    """The firmware's own plant/sensor timeout parameter (e.g. SENS_TIMEOUT_S), if it names one."""
    for n, m in sorted(params.items()):
        v = m.param_value
        if "TIMEOUT" in n and any(w in n for w in _PLANT_LOSS_WORDS) and math.isfinite(v) and v > 0:
            return n, v
    return None


def check_plant_loss(g: Ground, r: Report, params: dict, base: Baseline, stopped_at_s: float | None) -> None:
    """Frames stopped at ``stopped_at_s``; within the sensor timeout + 10 s the ground link must show a new
    failsafe indication, no earlier than half that timeout."""
    fs = plant_loss_params(params)
    if not fs:
        r.add("failsafe-plant-loss", None,
              "this firmware has no plant-loss failsafe parameter (FS_* naming PLANT, SENS or HIL)")
        return
    # An action of 0 is "continue" in the ArduPilot/PX4 manner: the failsafe may then stay silent.
    off = [n for n, v in fs.items() if n.endswith(("_ENABLE", "_EN", "_ACT", "_ACTION")) and v == 0]
    named = loss_timeout(params)
    timeout = named[1] if named else next((v for n, v in fs.items() if n.endswith(("_TO", "_TIMEOUT"))
                                           and math.isfinite(v) and v > 0), _DEFAULT_TIMEOUT_S)
    earliest = 0.5 * timeout if named else _MIN_DELAY_S
    why_early = f"half of {named[0]} = {timeout:g} s" if named else f"{earliest:g} s"
    t0 = stopped_at_s if stopped_at_s is not None else g.clock()
    limit = timeout + 10.0
    if base.loss_named:
        r.add("failsafe-plant-loss", False, f"the ground link reported the loss while frames were flowing "
              f"('{base.loss_named}'): a report after the stop proves nothing")
        return
    while True:
        shown = _indications(g, base)
        hit = next(((t, what) for t, what in shown if t - t0 >= earliest), None)
        if hit is not None:
            r.add("failsafe-plant-loss", True, f"frames stopped: after {hit[0] - t0:.1f} s {hit[1]}")
            return
        if g.clock() - t0 >= limit:
            break
        g.pump(0.1)
    early = [f"{what} after {t - t0:.1f} s" for t, what in shown]
    settings = ", ".join(f"{n} = {v:g}" for n, v in fs.items())
    note = f"; too early to be the stop's (before {why_early}): {', '.join(early[:2])}" if early else ""
    if off and not early:
        r.add("failsafe-plant-loss", None,
              f"frames stopped, nothing shown within {limit:g} s, as configured ({settings})")
        return
    r.add("failsafe-plant-loss", False, f"frames stopped; no new failsafe indication on the ground link within "
          f"{limit:g} s ({settings}){note}")
