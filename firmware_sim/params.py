"""The firmware's parameter table: every gain, limit and vehicle constant.

Each entry has a name of at most 16 characters (the MAVLink PARAM_VALUE id
length), units, min, max, default, a description, a type and its bindings. The
table is what the ground link serves over the parameter protocol and what
``.parm`` files persist ("NAME VALUE" lines, as QGC/MAVProxy write them).

Bindings, in the manner of ArduPilot's AP_Param var_info: an entry names the
attributes that hold its value, as ``"owner.path.attr"`` (optionally with a
conversion, ``("owner.attr", fn)``). An object registers as ``owner`` with
:meth:`ParamTable.bind`; from then on every change of the parameter is written
into the attribute and the holder's ``params_changed()`` hook (if any) recomputes
what derives from it. Declaring a tunable is therefore one entry here.

The vehicle-configuration defaults (THR_*, VALVE_*, M_HE_KG, M_S_KG,
HULL_VOL_M3, R_AIR_JKGK) equal plant/scenarios/default.toml; a test keeps them in
sync. Tuned controller gains are stated here with their reasons.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ParamDef:
    name: str
    units: str
    min: float
    max: float
    default: float
    description: str
    type: str = "float"  # "float" | "int"
    bind: tuple = ()  # "owner.path.attr" or ("owner.path.attr", convert) entries (see the module doc)

    def __post_init__(self):
        if not 0 < len(self.name) <= 16:
            raise ValueError(f"parameter name {self.name!r} must be 1..16 characters")
        if self.type not in ("float", "int"):
            raise ValueError(f"{self.name}: type must be 'float' or 'int'")
        if not self.min <= self.default <= self.max:
            raise ValueError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")


class ParamTable:
    """Ordered, validated parameter values with change listeners.

    ``order``: pairs (LOW, HIGH) whose values must keep LOW <= HIGH (:data:`PARAM_ORDER`). :meth:`check`
    judges one value alone (type, range); :meth:`set` and :meth:`set_many` also refuse a change that would
    cross a pair, so that a limit can never be set beyond its partner (a thrust minimum above the maximum).
    """

    def __init__(self, defs: Iterable[ParamDef], order: Iterable[tuple[str, str]] = ()):
        self.defs: list[ParamDef] = list(defs)
        self._by_name = {d.name: d for d in self.defs}
        if len(self._by_name) != len(self.defs):
            raise ValueError("duplicate parameter names")
        self._pairs: dict[str, list[tuple[str, str]]] = {}
        for lo, hi in order:
            if lo not in self._by_name or hi not in self._by_name:
                raise ValueError(f"order pair ({lo}, {hi}) names an unknown parameter")
            if self._by_name[lo].default > self._by_name[hi].default:
                raise ValueError(f"defaults break {lo} <= {hi}")
            self._pairs.setdefault(lo, []).append((lo, hi))
            self._pairs.setdefault(hi, []).append((lo, hi))
        self._index = {d.name: i for i, d in enumerate(self.defs)}
        self._values = {d.name: float(d.default) for d in self.defs}
        self._listeners: list[Callable[[str, float], None]] = []
        self._owners: dict[str, object] = {}

    def bind(self, owner: str, obj) -> None:
        """Register ``obj`` as ``owner``: write every bound parameter into it now and on each change."""
        self._owners[owner] = obj
        hooks = {}
        for d in self.defs:
            for holder in self._write(d, owner, strict=True):
                hooks[id(holder)] = holder
        for holder in hooks.values():
            _changed(holder)

    def _write(self, d: ParamDef, only_owner: str | None = None, strict: bool = False) -> list:
        """Write d's value into its bound attributes; returns the objects written.

        ``strict``: the attribute must exist already (a misspelt binding fails at bind time)."""
        written = []
        value = self._values[d.name]
        for b in d.bind:
            path, convert = (b, None) if isinstance(b, str) else b
            owner, _, rest = path.partition(".")
            if only_owner is not None and owner != only_owner:
                continue
            obj = self._owners.get(owner)
            if obj is None:
                continue
            *chain, attr = rest.split(".")
            for part in chain:
                obj = getattr(obj, part)
            if strict and not hasattr(obj, attr):
                raise AttributeError(f"{d.name} is bound to {path}, which does not exist")
            setattr(obj, attr, convert(value) if convert is not None else value)
            written.append(obj)
        return written

    def names(self) -> list[str]:
        return [d.name for d in self.defs]

    def index(self, name: str) -> int:
        return self._index[name]

    def definition(self, name: str) -> ParamDef:
        return self._by_name[name]

    def get(self, name: str) -> float:
        return self._values[name]

    def values(self) -> dict[str, float]:
        return dict(self._values)

    def add_listener(self, fn: Callable[[str, float], None]) -> None:
        self._listeners.append(fn)

    def check(self, name: str, value) -> tuple[bool, str]:
        d = self._by_name.get(name)
        if d is None:
            return False, f"unknown parameter {name}"
        try:
            v = float(value)
        except (TypeError, ValueError):
            return False, f"{name}: {value!r} is not a number"
        if not math.isfinite(v):
            return False, f"{name}: {value!r} is not finite"
        if d.type == "int" and v != int(v):
            return False, f"{name}: {value!r} is not an integer"
        if not d.min <= v <= d.max:
            return False, f"{name}: {v:g} outside [{d.min:g}, {d.max:g}] {d.units}".rstrip()
        return True, ""

    def _order_error(self, changes: dict[str, float]) -> str:
        """The first LOW <= HIGH pair that ``changes`` (applied to the current values) would break, or ''."""
        values = self._values
        for name in changes:
            for lo, hi in self._pairs.get(name, ()):
                a, b = changes.get(lo, values[lo]), changes.get(hi, values[hi])
                if a > b:
                    other = hi if name == lo else lo
                    rel = "above" if name == lo else "below"
                    units = f" {self._by_name[name].units}".rstrip()
                    return f"{name}: {changes[name]:g}{units} is {rel} {other} ({changes.get(other, values[other]):g}{units})"
        return ""

    def check_many(self, items: Iterable[tuple[str, object]]) -> tuple[bool, str]:
        """Would :meth:`set_many` accept ``items``? Each value alone, then the pairs on the combined result."""
        changes = {}
        for name, value in items:
            ok, reason = self.check(name, value)
            if not ok:
                return False, reason
            changes[name] = float(value)
        reason = self._order_error(changes)
        return not reason, reason

    def set_many(self, items: Iterable[tuple[str, object]]) -> tuple[bool, str]:
        """Set several values at once, all or nothing: a pair is judged on the result, whatever the order
        (a file may raise THR_MIN_N above the current THR_MAX_N when it raises THR_MAX_N too)."""
        items = list(items)
        ok, reason = self.check_many(items)
        if ok:
            for name, value in items:
                self._assign(name, float(value))
        return ok, reason

    def set(self, name: str, value) -> tuple[bool, str]:
        return self.set_many(((name, value),))

    def _assign(self, name: str, v: float) -> None:
        if self._values[name] != v:
            self._values[name] = v
            for holder in {id(o): o for o in self._write(self._by_name[name])}.values():
                _changed(holder)
            for fn in self._listeners:
                fn(name, v)

    def save(self, path: Path | str) -> None:
        lines = []
        for d in self.defs:
            v = self._values[d.name]
            lines.append(f"{d.name} {int(v) if d.type == 'int' else repr(v)}")
        Path(path).write_text("\n".join(lines) + "\n")

    def load(self, path: Path | str) -> list[str]:
        """Apply a .parm file; returns the problems found (each also logged)."""
        problems = []
        for n, raw in enumerate(Path(path).read_text().splitlines(), 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.replace(",", " ").split()
            if len(parts) < 2:
                problems.append(f"{path}:{n}: expected 'NAME VALUE'")
                continue
            name, value = parts[0], parts[1]
            if name not in self._by_name:
                problems.append(f"{path}:{n}: unknown parameter {name} ignored")
                continue
            ok, reason = self.set(name, value)
            if not ok:
                problems.append(f"{path}:{n}: {reason}")
        for p in problems:
            log.warning("%s", p)
        return problems


def _changed(holder) -> None:
    hook = getattr(holder, "params_changed", None)
    if hook is not None:
        hook()


def P(name, units, lo, hi, default, description, type="float", bind=()) -> ParamDef:
    return ParamDef(name, units, float(lo), float(hi), float(default), description, type,
                    (bind,) if isinstance(bind, str) else tuple(bind))


def _period_s(rate_hz: float) -> float:
    return 1.0 / rate_hz


def _us(seconds: float) -> int:
    return int(seconds * 1e6)


def _flag(value: float) -> bool:
    return value >= 1


#: The firmware's parameters. Order is the PARAM_VALUE index order.
PARAM_DEFS: tuple[ParamDef, ...] = (
    # --- vehicle configuration (must equal the flown scenario; default = default.toml)
    P("THR_MIN_N", "N", 0, 1e6, 0, "Vertical thrust actuator minimum (paper 3.5: 0 N).", bind="vehicle.fcs.t_min_n"),
    P("THR_MAX_N", "N", 1, 1e6, 1000, "Vertical thrust actuator maximum (paper 3.5: 1000 N); HIL_ACTUATOR_CONTROLS.controls[1] = thrust / THR_MAX_N.", bind="vehicle.fcs.t_max_n"),
    P("VALVE_DIAM_M", "m", 0.001, 5, 0.16, "Exhaust valve diameter d_air (eq 33, S_air = pi d^2 / 4).", bind="vehicle.ecs.valve_diam_m"),
    P("VALVE_CD", "", 0.01, 1, 0.6, "Exhaust valve flow coefficient C_air (eq 33).", bind="vehicle.ecs.valve_cd"),
    P("M_HE_KG", "kg", 0.001, 100000, 4.4, "Helium mass m_He (eq 1).", bind="vehicle.est.m_he_kg"),
    P("M_S_KG", "kg", 0, 1000000, 52.0, "Structure and payload mass m_s (eq 1).", bind="vehicle.est.m_s_kg"),
    P("HULL_VOL_M3", "m^3", 1, 1e7, 736.0162538738336, "Hull volume V (eq 2)."),
    # --- control loop
    P("CTRL_RATE_HZ", "Hz", 0.5, 100, 10, "Rate of the ECS/FCS control task (sample period T of eq 39-43).", bind=[("vehicle.ecs.period_s", _period_s)]),
    # --- ECS: incomplete-differential PD, eq 38-45 (corrected 43-45)
    P("ECS_KP", "kg/s/Pa", 0, 1, 0.01, "ECS proportional gain k_p (eq 40), exhaust flow per Pa of dP error. Tuned: with dP_in/dm_air ~ 110 Pa/kg at sea level the loop settles in ~1 s and sits ~5 Pa above r_dP while climbing (default flight: 351-355 Pa after 10 min).", bind="vehicle.ecs.kp"),
    P("ECS_KD", "kg/Pa", 0, 1, 0.002, "ECS derivative gain k_d (eq 40). Tuned: derivative time k_d/k_p = 0.2 s, two control periods, damps the sampled loop without amplifying steps.", bind="vehicle.ecs.kd"),
    P("ECS_N", "", 2, 20, 10, "ECS filter ratio N (eq 41, T_f = k_d / k_p / N, paper range 2-20). Tuned: 10 gives T_f = 0.02 s.", bind="vehicle.ecs.n"),
    # --- FCS: pole placement, eq 46-51 (corrected, saturated)
    P("FCS_K1", "1/s", 0.001, 5, 0.1, "FCS closed-loop pole K1 (eq 49): climb-rate error decays as e^(-K1 t). Tuned: 0.1 (10 s), well below the 10 Hz loop and slower than the B-D estimate; default flight |v - r_v| <= 0.02 m/s.", bind="vehicle.fcs.k1"),
    P("FCS_BD_TAU_S", "s", 0, 120, 2.0, "Time constant of the low-pass filter on the B-D estimate (M a_meas - T_applied).", bind="vehicle.est.tau_s"),
    # --- dP reference (eq 34) and commanded target
    P("DP_REF_PA", "Pa", 100, 1000, 350, "Final dP of the eq 34 reference (paper: 350 Pa).", bind="vehicle.dpref.final_pa"),
    P("DP_TGT_TAU_S", "s", 0.1, 3600, 60, "Default time constant of a commanded dP target transition."),
    P("DP_BAND_MIN", "Pa", 0, 2000, 300, "Lower edge of the safe dP band (paper: 300 Pa); below it DP_OUT_OF_BAND.", bind="vehicle.alarms.band_lo"),
    P("DP_BAND_MAX", "Pa", 0, 3000, 600, "Upper edge of the safe dP band (paper: 600 Pa); above it DP_OUT_OF_BAND.", bind="vehicle.alarms.band_hi"),
    # --- climb reference (eq 35-37 generalised) and mission limits
    P("ASC_CEIL_M", "m", 10, 40000, 20000, "Default ceiling when takeoff gives none (paper: 20 km)."),
    P("ASC_CEIL_MAX_M", "m", 10, 40000, 25000, "Highest ceiling or waypoint accepted."),
    P("ASC_VMIN_MPS", "m/s", 0.01, 10, 0.1, "Lowest climb speed accepted for a segment."),
    P("ASC_VMAX_MPS", "m/s", 0.01, 10, 3.0, "Highest climb speed accepted for a segment."),
    P("ASC_A_START", "1/s", 1e-4, 1, 0.01, "Rate a of the first segment's (1-e^(-a t))^2 rise from rest (eq 35).", bind="vehicle.climb.a_start"),
    P("ASC_A_CHANGE", "1/s", 1e-4, 1, 0.005, "Rate a of a speed change between segments (eq 36).", bind="vehicle.climb.a_change"),
    P("ASC_A_DECEL", "1/s", 1e-4, 1, 0.01, "Rate a of the final deceleration (eq 37); h_d = 1.5 v / a.", bind="vehicle.climb.a_decel"),
    # --- hold
    P("HOLD_KH", "1/s", 0, 1, 0.01, "Altitude-hold gain: climb reference = -HOLD_KH (h - h_hold).", bind="vehicle.hold_kh"),
    P("HOLD_VMAX_MPS", "m/s", 0.01, 5, 0.3, "Largest climb reference in hold.", bind="vehicle.hold_vmax_mps"),
    P("HOLD_TOL_M", "m", 0.1, 1000, 10, "Ceiling counts as reached within this distance.", bind="vehicle.hold_tol_m"),
    P("HOLD_SETTLE_S", "s", 0, 3600, 60, "Hold at the ceiling counts as settled after this long within tolerance.", bind="vehicle.hold_settle_s"),
    # --- alarms
    P("ALM_DELAY_S", "s", 0, 600, 10, "A saturation or tracking alarm is raised after persisting this long.", bind="vehicle.alarms.delay_s"),
    P("ALM_THR_MARG_N", "N", 0, 1000, 20, "Thrust demand beyond the range by more than this counts as saturated.", bind="vehicle.alarms.thr_marg"),
    P("ALM_VERR_MPS", "m/s", 0.01, 10, 0.3, "Climb error above this with thrust saturated counts as runaway.", bind="vehicle.alarms.verr"),
    P("BAL_EMPTY_M3", "m^3", 0, 1000, 0.5, "Ballonet volume at or below this reads as empty.", bind="vehicle.alarms.bal_empty_m3"),
    P("SENS_TIMEOUT_S", "s", 0.1, 60, 2.0, "Sensor frames older than this (sim time) are stale: SENSOR_TIMEOUT.", bind=[("hil.sensor_timeout_us", _us)]),
    P("ABRT_ON_BAL", "", 0, 1, 1, "1: an empty ballonet in flight (ascent, deceleration, hold) aborts the mission.", "int", bind=[("vehicle.abort_on_ballonet", _flag)]),
    # --- appended (PARAM_VALUE indices of the entries above stay as they were)
    P("R_AIR_JKGK", "J/(kg K)", 200, 400, 287.0, "Specific gas constant of air R_air (eq 5, 33): ballonet air mass and valve flow.", bind=("vehicle.ecs.r_air", "vehicle.est.r_air")),
    P("FS_SENS_REJ_S", "s", 0, 600, 2.0, "A sensor channel whose values keep failing validation (not finite, out of physical range, time or frame sequence broken) for this long raises SENSOR_REJECTED; meanwhile its last good value is used.", bind=[("hil.reject_alarm_us", _us)]),
    P("SENS_TJUMP_S", "s", 0.1, 3600, 60.0, "A frame whose time_usec jumps ahead of the last good frame by more than this (per frame sequence step) is taken as a time fault: its time is rejected and extrapolated.", bind=[("hil.time_jump_us", _us)]),
    # --- plausibility checks (firmware_sim.plausibility)
    P("PLS_DP_RES_PA", "Pa", 1, 5000, 20, "DP_SENSOR_FAULT: largest difference between the measured dP and the dP from the calibrated gas state (k M_HE_KG, T_He, ballonet volume, P_atm); below 1e-6 Pa with ideal sensors. T_He sensor noise moves the gas-state dP by P_in/T_He per K, about 35 Pa per 0.1 K (1 sigma) at sea level: with a noisy T_He sensor set at least 4 times that (150 Pa for 0.1 K)."),
    P("PLS_DP_RES_S", "s", 0, 600, 2, "DP_SENSOR_FAULT: the residual must persist this long."),
    P("PLS_DP_CAL_S", "s", 1, 3600, 60, "DP_SENSOR_FAULT: calibration window from the first trusted frame of a flight; the gas-state model's scale k (effective helium amount, sensor calibration) is the mean of P_in measured / P_in of the gas state over it."),
    P("PLS_DP_TRK_S", "s", 60, 1e6, 600, "DP_SENSOR_FAULT: time constant with which k follows slowly changing calibration errors after PLS_DP_CAL_S, only while the residual stays within a quarter of PLS_DP_RES_PA."),
    P("PLS_ALT_ERR_M", "m", 10, 50000, 1500, "ALT_MISMATCH: largest difference between the GPS altitude and the pressure altitude of P_atm (US 1976); covers a non-standard atmosphere (the paper's model differs by up to ~1 km)."),
    P("PLS_CLIMB_ERR", "m/s", 0.01, 100, 0.1, "ALT_MISMATCH: largest difference between the mean climb rates that the GPS altitude, the GPS climb and the pressure altitude (plus 25 % of the climb for a non-standard atmosphere) give over PLS_CLIMB_WIN_S; about 0.005 m/s with ideal sensors. GPS altitude noise sigma (m) adds about 1.4 sigma / PLS_CLIMB_WIN_S: with a noisy GPS set at least 5 times that (0.25 m/s for 1 m at 30 s)."),
    P("PLS_CLIMB_WIN_S", "s", 5, 600, 30, "ALT_MISMATCH: window of the climb-rate comparison; a longer one sees smaller errors and averages more noise, but raises the alarm later."),
    P("PLS_T_MIN_K", "K", 0, 300, 150, "TEMP_IMPLAUSIBLE: lowest plausible gas, air or film temperature."),
    P("PLS_T_MAX_K", "K", 250, 1000, 400, "TEMP_IMPLAUSIBLE: highest plausible gas, air or film temperature."),
    P("PLS_TJUMP_S", "s", 0.01, 60, 1.0, "TIME_JUMP: a frame time step larger than this (or any backward step, or frame_seq disagreeing with time)."),
    P("PLS_LOSS_PCT", "%", 0.1, 100, 5, "FRAME_LOSS: more than this share of the plant's frames lost over PLS_LOSS_S."),
    P("PLS_LOSS_S", "s", 1, 600, 10, "FRAME_LOSS: window of the lost-frame share."),
    P("PLS_VLV_RES_PA", "Pa", 1, 5000, 10, "VALVE_INEFFECTIVE: largest difference between the P_in change and the change predicted from the commanded exhaust and the gas temperatures, summed over PLS_VLV_S (nominal: below 0.02 Pa). T_air sensor noise enters through the window's two end points, about 50 Pa per 0.1 K (1 sigma): with a noisy T_air sensor set at least 4 times that (200 Pa for 0.1 K)."),
    P("PLS_VLV_REL", "", 0, 10, 0.5, "VALVE_INEFFECTIVE: share of the predicted exhaust effect that the P_in residual may also reach (the valve's true flow coefficient is known only roughly; 0.5 accepts a valve venting 50-150 % of its model)."),
    P("PLS_VLV_MIN_M3", "m^3", 0, 1e5, 20, "VALVE_INEFFECTIVE is not judged with less ballonet air than this (a nearly empty ballonet passes little air)."),
    P("PLS_VLV_S", "s", 0.5, 600, 10, "VALVE_INEFFECTIVE: window (leaky sum) of the P_in residual."),
    P("PLS_THR_RES_N", "N", 1, 1e5, 20, "THRUST_INEFFECTIVE: largest departure of the B-D estimate from its PLS_THR_S low-pass (nominal: below 1.5 N)."),
    P("PLS_THR_S", "s", 0.5, 600, 5, "THRUST_INEFFECTIVE: time constant of the slow B-D low-pass."),
    # --- failsafes (firmware_sim.failsafe); actions: 0 continue, 1 hold altitude, 2 abort the ascent
    P("FS_GCS_ENABLE", "", 0, 1, 0, "1: GCS link loss triggers FS_GCS_ACTION (counted after a first GCS heartbeat).", "int"),
    P("FS_GCS_TIMEOUT", "s", 1, 3600, 5, "GCS link lost after this long without a GCS heartbeat (sim time, and wall time)."),
    P("FS_GCS_ACTION", "", 0, 2, 1, "Action on GCS link loss: 0 continue, 1 hold altitude, 2 abort the ascent.", "int"),
    P("FS_SENS_ACTION", "", 0, 2, 2, "Action on sensor/plant loss (SENSOR_TIMEOUT, or SENSOR_REJECTED of a channel the controllers read; a broken time or frame sequence is TIME_JUMP, a rejected dP the gas-state dP, telemetry-only channels are reported only): 0 continue, 1 hold, 2 abort.", "int"),
    P("FS_PLS_ACTION", "", 0, 2, 1, "Action on implausible sensor data (DP_SENSOR_FAULT, TEMP_IMPLAUSIBLE): 0 continue, 1 hold, 2 abort.", "int"),
    P("FS_DP_ACTION", "", 0, 2, 1, "Action when dP stays outside [DP_BAND_MIN, DP_BAND_MAX] for FS_DP_TIMEOUT: 0 continue, 1 hold, 2 abort.", "int"),
    P("FS_DP_TIMEOUT", "s", 0, 3600, 20, "dP out of the safe band this long triggers FS_DP_ACTION."),
    P("FS_VLV_ACTION", "", 0, 2, 2, "Action on VALVE_INEFFECTIVE: 0 continue, 1 hold, 2 abort (default: a valve that cannot vent lets dP rise even in hold as the sun heats the gas; the descent lowers dP, and an overpressure bursts the hull while a slack one does not).", "int"),
    P("FS_THR_ACTION", "", 0, 2, 2, "Action on THRUST_INEFFECTIVE: 0 continue, 1 hold, 2 abort.", "int"),
    P("GCS_PACE_S", "s", 0, 3600, 0, "Lockstep only: run at most this far (sim time) ahead of the newest TIMESYNC request a ground station has answered, so that a slow one loses no telemetry; 0 = free run. A station that never answers, or stops answering for 5 s of wall time, is not waited for."),
    P("R_HE_JKGK", "J/(kg K)", 1500, 2500, 2078.0, "Specific gas constant of helium R_He (eq 6, 31): the plausibility monitor's gas-state dP and valve check."),
)


#: (LOW, HIGH) pairs that must keep LOW <= HIGH (see ParamTable).
PARAM_ORDER: tuple[tuple[str, str], ...] = (
    ("THR_MIN_N", "THR_MAX_N"),
    ("DP_BAND_MIN", "DP_BAND_MAX"),
    ("ASC_VMIN_MPS", "ASC_VMAX_MPS"),
    ("ASC_CEIL_M", "ASC_CEIL_MAX_M"),
    ("PLS_T_MIN_K", "PLS_T_MAX_K"),
)


def default_table() -> ParamTable:
    return ParamTable(PARAM_DEFS, PARAM_ORDER)
