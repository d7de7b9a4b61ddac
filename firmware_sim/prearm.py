"""Pre-arm checks: whether the latest sensor sample and the alarms let the vehicle arm.

:func:`sensor_health` is also the PREARM_CHECK health the telemetry reports (``sensors_healthy``), so it
runs once per due stream tick: the bounds of :data:`PREARM_CHECKS` are compiled into one expression, and
the table is looped over only to name a failure.
"""

from __future__ import annotations

from typing import Callable

from firmware_sim.alarms import ballonet_reads_empty, describe
from firmware_sim.records import MEASURED_CHANNELS, SensorChannel
from mavlink_dialect.contract import Alarm

#: Pre-arm plausibility of the latest sample: (label, SensorSample field, low, high).
PREARM_CHECKS = (("P_atm", "p_atm_pa", 100.0, 120000.0), ("dP", "dp_pa", -2000.0, 5000.0),
                 ("T_air", "t_air_k", 150.0, 400.0), ("T_He", "t_he_k", 150.0, 400.0),
                 ("T_atm", "t_atm_k", 150.0, 400.0), ("ballonet volume", "ballonet_volume_m3", 0.0, 1e6))


def _compile_prearm() -> Callable:
    """PREARM_CHECKS as one expression, s -> every value within its bounds (NaN is not): the fast path of
    sensor_health, which loops over the table only to name a failure."""
    terms = " and ".join(f"{lo!r} <= s.{field} <= {hi!r}" for _, field, lo, hi in PREARM_CHECKS)
    ns: dict = {}
    exec(f"def prearm_ok(s):\n    return {terms}\n", ns)  # noqa: S102 - from the module's own table
    return ns["prearm_ok"]


_prearm_ok = _compile_prearm()


def sensor_health(smp, stale: bool) -> tuple[bool, str]:
    """(healthy, why not) of the latest sample ``smp``; ``stale``: no sensor frame for SENS_TIMEOUT_S."""
    if smp.time_us < 0:
        return False, "no sensor frame yet"
    if stale:
        return False, "sensor frames stale"
    if smp.failed:
        return False, "sensor values rejected"
    if smp.rejected & MEASURED_CHANNELS:  # a stand-in value this frame (the last good one, or none yet)
        names = ", ".join(c.name for c in SensorChannel if smp.rejected & MEASURED_CHANNELS & c.value)
        return False, f"sensor values rejected ({names})"
    if _prearm_ok(smp):
        return True, ""
    for name, field, lo, hi in PREARM_CHECKS:
        v = getattr(smp, field)
        if not lo <= v <= hi:  # also rejects NaN
            return False, f"{name} implausible ({v:g})"
    return True, ""


def arm_refusal(smp, stale: bool, alarms) -> str:
    """Why arming is refused now ("" when it may go ahead): unhealthy sensors, an empty ballonet (by the
    ``alarms``' threshold) or an active failsafe."""
    ok, why = sensor_health(smp, stale)
    if not ok:
        return why
    if ballonet_reads_empty(smp, alarms.bal_empty_m3):
        return f"ballonet empty ({smp.ballonet_volume_m3:g} m3)"
    if alarms.ballonet_empty:  # latched: the take-off would abort at once
        return f"ballonet read empty at {alarms.ballonet_empty_at_m:.0f} m (latched until the plant restarts)"
    if alarms.flags & Alarm.FAILSAFE:  # as ArduPilot refuses to arm in a failsafe
        return f"failsafe active (alarms: {describe(alarms.flags & ~Alarm.FAILSAFE)})"
    return ""
