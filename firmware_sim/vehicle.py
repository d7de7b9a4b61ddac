"""The onboard computer's vehicle model: sensors in, phases, ECS + FCS, alarms.

The HIL boundary (:mod:`firmware_sim.hil_link`) writes the latest sensor
values into plain float attributes (``s_*``) once per plant frame;
:meth:`Vehicle.control_tick` runs at the control rate and leaves the actuator
commands in ``valve_opening`` / ``thrust_n``. The ground-link services
(issue #4) use only the public API below (see CONTRACTS.md). Nothing here reads
plant truth or the wall clock.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable

from firmware_sim import phases
from firmware_sim.alarms import AlarmMonitor
from firmware_sim.ecs import PressureController
from firmware_sim.estimator import MassForceEstimator
from firmware_sim.fcs import ClimbController
from firmware_sim.mission import AscentProfile, ClimbReference, DpReference
from firmware_sim.params import ParamTable, default_table
from firmware_sim.phases import ABORT, ASCENT, DECELERATION, HOLD, IDLE

log = logging.getLogger(__name__)

SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 4, 5, 6  # MAV_SEVERITY
ON_GROUND_M = 2.0  # below this altitude the vehicle counts as on the ground
SETTLE_CLIMB_MPS = 0.05


@dataclass(frozen=True)
class VehicleTelemetry:
    """Snapshot for the ground link. mission_seq_* are mission item seq numbers:
    segment i is items (2i: DO_CHANGE_SPEED, 2i+1: NAV_WAYPOINT); the current
    item is the current segment's waypoint, -1 when nothing has been reached."""

    time_us: int
    phase: int
    armed: bool
    alarms: int
    altitude_m: float
    climb_mps: float
    climb_ref_mps: float
    dp_pa: float
    dp_ref_pa: float
    p_in_pa: float
    p_atm_pa: float
    t_air_k: float
    t_he_k: float
    t_atm_k: float
    film_t_min_k: float
    film_t_mean_k: float
    film_t_max_k: float
    m_air_kg: float
    m_air_rate_kgps: float
    valve_opening: float
    thrust_n: float
    thrust_max_n: float
    lat_deg: float
    lon_deg: float
    accel_up_mps2: float
    sensors_healthy: bool
    mission_seq_current: int
    mission_seq_reached: int
    film_map_rows: int
    film_map_cols: int
    film_map_ck: tuple | None
    loop_overruns: int


class Vehicle:
    def __init__(self, params: ParamTable | None = None, profile: AscentProfile | None = None):
        self.params = params if params is not None else default_table()
        self._listeners: list[Callable[[int, str], None]] = []
        self.machine = phases.PhaseMachine(self._on_phase)
        self._profile = profile or AscentProfile.paper()
        self.config_loaded = True
        # latest sensor values (written by hil_link, plain floats for speed)
        self.s_time_us = -1
        self.s_p_atm = self.s_dp = self.s_p_in = 0.0
        self.s_t_air = self.s_t_he = self.s_t_atm = 0.0
        self.s_alt = self.s_climb = self.s_accel = 0.0
        self.s_v_bal = 0.0
        self.s_film_min = self.s_film_mean = self.s_film_max = 0.0
        self.s_flags = 0
        self.s_lat = self.s_lon = 0.0
        self.film_map: tuple[int, int, tuple | None] = (0, 0, None)
        self.sensor_timeout = False
        self.loop_overruns = 0  # maintained by the app (scheduler + pacing)
        # outputs and references
        self.valve_opening = 0.0
        self.thrust_n = 0.0
        self.r_v = self.rdot_v = 0.0
        self.r_dp = 500.0
        self.t_takeoff_s: float | None = None
        self.hold_alt_m = 0.0
        self.hold_at_ceiling = False
        self.ceiling_reached_s: float | None = None
        self.settled_since_s: float | None = None
        self.mission_done = False
        self.seq_reached = -1
        self._last_tick_us: int | None = None
        self._build_controllers()
        self._cache_params()
        self.alarms = AlarmMonitor(self.params, self._emit)
        self.params.add_listener(self._on_param)

    # ---------------------------------------------------------------- wiring
    def _build_controllers(self) -> None:
        p = self.params.get
        period = 1.0 / p("CTRL_RATE_HZ")
        self.ecs = PressureController(p("ECS_KP"), p("ECS_KD"), p("ECS_N"), period, p("VALVE_DIAM_M"), p("VALVE_CD"))
        self.est = MassForceEstimator(p("M_HE_KG"), p("M_S_KG"), p("FCS_BD_TAU_S"))
        self.fcs = ClimbController(p("FCS_K1"), p("THR_MIN_N"), p("THR_MAX_N"))
        self.climb = ClimbReference(self._profile, p("ASC_A_START"), p("ASC_A_CHANGE"), p("ASC_A_DECEL"))
        self.dpref = DpReference(p("DP_REF_PA"))
        self.thrust_n = p("THR_MIN_N")

    def _cache_params(self) -> None:
        """Parameters read every tick, as plain attributes (a dict lookup per tick each is measurable)."""
        p = self.params.get
        self._hold_tol, self._hold_kh, self._hold_vmax = p("HOLD_TOL_M"), p("HOLD_KH"), p("HOLD_VMAX_MPS")
        self._hold_settle, self._abort_on_bal = p("HOLD_SETTLE_S"), p("ABRT_ON_BAL") >= 1

    def _on_param(self, name: str, value: float) -> None:
        p = self.params.get
        self._cache_params()
        if name.startswith("ECS_") or name in ("VALVE_DIAM_M", "VALVE_CD", "CTRL_RATE_HZ"):
            self.ecs.configure(p("ECS_KP"), p("ECS_KD"), p("ECS_N"), 1.0 / p("CTRL_RATE_HZ"), p("VALVE_DIAM_M"), p("VALVE_CD"))
        elif name in ("M_HE_KG", "M_S_KG", "FCS_BD_TAU_S"):
            self.est.m_he_kg, self.est.m_s_kg, self.est.tau_s = p("M_HE_KG"), p("M_S_KG"), p("FCS_BD_TAU_S")
        elif name in ("FCS_K1", "THR_MIN_N", "THR_MAX_N"):
            self.fcs.k1, self.fcs.t_min_n, self.fcs.t_max_n = p("FCS_K1"), p("THR_MIN_N"), p("THR_MAX_N")
        elif name.startswith("ASC_A_"):
            self.climb.a_start, self.climb.a_change, self.climb.a_decel = p("ASC_A_START"), p("ASC_A_CHANGE"), p("ASC_A_DECEL")
        elif name == "DP_REF_PA":
            self.dpref.final_pa = value

    def add_event_listener(self, fn: Callable[[int, str], None]) -> None:
        self._listeners.append(fn)

    def _emit(self, severity: int, text: str) -> None:
        log.log(logging.WARNING if severity <= SEV_WARNING else logging.INFO, "%s", text)
        for fn in self._listeners:
            fn(severity, text)

    def _on_phase(self, old: int, new: int, why: str) -> None:
        self._emit(SEV_NOTICE if new != phases.ABORT else SEV_CRITICAL,
                   f"phase {phases.NAMES[old]} -> {phases.NAMES[new]}" + (f": {why}" if why else ""))

    # ------------------------------------------------------------ properties
    @property
    def phase(self) -> int:
        return self.machine.phase

    @property
    def armed(self) -> bool:
        return self.machine.phase != phases.IDLE

    @property
    def profile(self) -> AscentProfile:
        return self._profile

    @property
    def sim_time_s(self) -> float:
        return self.s_time_us * 1e-6 if self.s_time_us >= 0 else 0.0

    def sensors_healthy(self) -> tuple[bool, str]:
        if self.s_time_us < 0:
            return False, "no sensor frame yet"
        if self.sensor_timeout:
            return False, "sensor frames stale"
        checks = (("P_atm", self.s_p_atm, 100.0, 120000.0), ("dP", self.s_dp, -2000.0, 5000.0),
                  ("T_air", self.s_t_air, 150.0, 400.0), ("T_He", self.s_t_he, 150.0, 400.0),
                  ("T_atm", self.s_t_atm, 150.0, 400.0), ("ballonet volume", self.s_v_bal, 0.0, 1e6))
        for name, v, lo, hi in checks:
            if not lo <= v <= hi:  # also rejects NaN
                return False, f"{name} implausible ({v:g})"
        return True, ""

    def on_plant_reset(self) -> None:
        """The plant restarted (frame_seq back to 0): a new flight, from IDLE, fresh controller state."""
        old = self.machine.phase
        self.machine.phase = phases.IDLE  # a reset is a reboot, outside the transition table
        self.ecs.reset()
        self.est.reset()
        self.t_takeoff_s = None
        self.ceiling_reached_s = self.settled_since_s = None
        self.mission_done = False
        self.seq_reached = -1
        self.r_v = self.rdot_v = 0.0
        self.thrust_n = self.fcs.t_min_n
        self.valve_opening = 0.0
        self._emit(SEV_WARNING, f"plant reset: phase {phases.NAMES[old]} -> IDLE")

    def set_sensor_timeout(self, on: bool) -> None:
        if on != self.sensor_timeout:
            self.sensor_timeout = on
            self.alarms.set_sensor_timeout(on, self)

    # ------------------------------------------------------------ commands
    def arm(self) -> tuple[bool, str]:
        if self.phase != phases.IDLE:
            return (True, "") if self.phase == phases.ARMED else (False, f"cannot arm in {phases.NAMES[self.phase]}")
        if not self.config_loaded:
            return False, "no vehicle configuration loaded"
        ok, why = self.sensors_healthy()
        if not ok:
            return False, f"pre-arm: {why}"
        self.ecs.reset()
        return self.machine.go(phases.ARMED, "armed")

    def disarm(self) -> tuple[bool, str]:
        ph = self.phase
        if ph == phases.IDLE:
            return True, ""
        if ph in (phases.ASCENT, phases.DECELERATION) or (ph in (phases.HOLD, phases.ABORT) and self.s_alt > ON_GROUND_M):
            return False, f"cannot disarm in flight ({phases.NAMES[ph]})"
        return self.machine.go(phases.IDLE, "disarmed")

    def takeoff(self, ceiling_m: float | None = None) -> tuple[bool, str]:
        p = self.params.get
        if ceiling_m is None or ceiling_m == 0 or (isinstance(ceiling_m, float) and math.isnan(ceiling_m)):
            ceiling_m = p("ASC_CEIL_M")
        if self.phase not in (phases.ARMED, phases.HOLD):
            return False, f"takeoff needs ARMED (now {phases.NAMES[self.phase]})"
        if not self.s_alt + p("HOLD_TOL_M") < ceiling_m <= p("ASC_CEIL_MAX_M"):
            return False, f"ceiling {ceiling_m:g} m outside ({self.s_alt + p('HOLD_TOL_M'):.0f}, {p('ASC_CEIL_MAX_M'):g}] m"
        profile = self._profile if self._profile.ceiling_m == ceiling_m else self._profile.with_ceiling(ceiling_m)
        ok, why = profile.validate(p("ASC_VMIN_MPS"), p("ASC_VMAX_MPS"), p("ASC_CEIL_MAX_M"))
        if not ok:
            return False, why
        t = self.sim_time_s
        resume = self.phase == phases.HOLD
        self._profile = profile
        if resume:
            self.climb.set_profile(t, profile, self.s_alt)
        else:
            self.t_takeoff_s = t
            self.climb.profile = profile
            self.climb.start(t)
            self.seq_reached = -1
        self.hold_at_ceiling = False
        self.settled_since_s = None
        self.mission_done = False
        return self.machine.go(phases.ASCENT, f"ceiling {ceiling_m:.0f} m")

    def set_climb_speed(self, v_mps: float) -> tuple[bool, str]:
        p = self.params.get
        if not (isinstance(v_mps, (int, float)) and p("ASC_VMIN_MPS") <= v_mps <= p("ASC_VMAX_MPS")):
            return False, f"climb speed {v_mps} outside [{p('ASC_VMIN_MPS'):g}, {p('ASC_VMAX_MPS'):g}] m/s"
        if self.phase == phases.DECELERATION:
            return False, "decelerating to the ceiling"
        if self.phase == phases.ASCENT:
            self.climb.set_speed(self.sim_time_s, float(v_mps))
            self._profile = self.climb.profile
        else:
            self._profile = AscentProfile(tuple(type(s)(s.top_altitude_m, float(v_mps)) for s in self._profile.segments))
            self.climb.profile = self._profile
        return True, ""

    def hold(self) -> tuple[bool, str]:
        if self.phase == phases.HOLD:
            return True, ""
        if self.phase not in (phases.ASCENT, phases.DECELERATION):
            return False, f"hold needs ASCENT or DECELERATION (now {phases.NAMES[self.phase]})"
        self.hold_alt_m, self.hold_at_ceiling = self.s_alt, False
        return self.machine.go(phases.HOLD, f"hold at {self.s_alt:.0f} m on request")

    def set_dp_target(self, dp_pa: float, tau_s: float = 0) -> tuple[bool, str]:
        p = self.params.get
        if not (isinstance(dp_pa, (int, float)) and isinstance(tau_s, (int, float))) or tau_s < 0 or math.isnan(tau_s):
            return False, "bad dP target arguments"
        if dp_pa != 0 and not p("DP_BAND_MIN") <= dp_pa <= p("DP_BAND_MAX"):
            return False, f"dP target {dp_pa:g} Pa outside [{p('DP_BAND_MIN'):g}, {p('DP_BAND_MAX'):g}] Pa"
        self.dpref.command(self._t_mission(), float(dp_pa), float(tau_s) or p("DP_TGT_TAU_S"))
        return True, ""

    def abort(self) -> tuple[bool, str]:
        if self.phase == phases.ABORT:
            return True, ""
        if self.phase == phases.IDLE:
            return False, "not armed"
        return self.machine.go(phases.ABORT, "abort commanded")

    def set_profile(self, profile: AscentProfile) -> tuple[bool, str]:
        p = self.params.get
        ok, why = profile.validate(p("ASC_VMIN_MPS"), p("ASC_VMAX_MPS"), p("ASC_CEIL_MAX_M"))
        if not ok:
            return False, why
        if self.phase == phases.DECELERATION:
            return False, "decelerating to the ceiling"
        if self.phase == phases.ASCENT:
            if profile.ceiling_m <= self.s_alt:
                return False, "new profile ends below the current altitude"
            self.climb.set_profile(self.sim_time_s, profile, self.s_alt)
        else:
            self.climb.profile = profile
        self._profile = profile
        return True, ""

    # ------------------------------------------------------------ control
    def _t_mission(self) -> float:
        return self.sim_time_s - self.t_takeoff_s if self.t_takeoff_s is not None else 0.0

    def control_tick(self, now_us: int) -> None:
        """One control period: estimator, phase logic, references, ECS, FCS, alarms."""
        t = now_us * 1e-6
        est, fcs, machine = self.est, self.fcs, self.machine
        est.update(self.ecs.period_s, self.s_p_in, self.s_v_bal, self.s_t_air, self.s_accel, self.thrust_n)
        ph = machine.phase
        if ph == ASCENT or ph == DECELERATION:
            climb = self.climb
            self.r_v = climb.update(t, self.s_alt)
            self.rdot_v = climb.rdot
            while climb.reached:
                self._segment_reached(climb.reached.pop(0))
            top = self._profile.ceiling_m
            if ph == ASCENT and climb.decelerating:
                machine.go(DECELERATION, f"h_d = {climb.h_d_m:.0f} m below the ceiling")
            elif ph == DECELERATION and (top - self.s_alt <= self._hold_tol or self.r_v < 0.01):
                self.hold_alt_m, self.hold_at_ceiling = top, True
                machine.go(HOLD, f"at the ceiling {top:.0f} m")
            ph = machine.phase
        if ph == HOLD:
            kh, vmax = self._hold_kh, self._hold_vmax
            r = -kh * (self.s_alt - self.hold_alt_m)
            self.r_v = vmax if r > vmax else (-vmax if r < -vmax else r)
            self.rdot_v = -kh * self.s_climb if -vmax < r < vmax else 0.0
            if self.hold_at_ceiling:
                self._check_settled(t, self._hold_tol, self._hold_settle)
        elif ph != ASCENT and ph != DECELERATION:
            self.r_v = self.rdot_v = 0.0
        self.r_dp = self.dpref.update(t - self.t_takeoff_s if self.t_takeoff_s is not None else 0.0)
        # phases.ECS_ACTIVE is every phase: the valve protects the envelope also while disarmed.
        self.valve_opening = self.ecs.step(self.s_dp, self.r_dp, self.s_p_in, self.s_t_air)
        if ph == ASCENT or ph == DECELERATION or ph == HOLD:  # phases.THRUST_ACTIVE
            self.thrust_n = fcs.step(self.s_climb, self.r_v, self.rdot_v, est.mass_kg, est.bd_n)
        else:
            self.thrust_n = fcs.demand_n = fcs.t_min_n
        self.alarms.update(t, self)
        if self.alarms.ballonet_empty and self._abort_on_bal and (ph == ASCENT or ph == DECELERATION or ph == HOLD):
            machine.go(ABORT, f"ballonet empty at {self.s_alt:.0f} m: dP can no longer be held")
        if machine.phase == ABORT:
            self.mission_done = True

    def _segment_reached(self, index: int) -> None:
        self.seq_reached = 2 * index + 1
        self._emit(SEV_INFO, f"segment {index} top {self._profile.segments[index].top_altitude_m:.0f} m reached")

    def _check_settled(self, t: float, tol: float, settle_s: float) -> None:
        if abs(self.s_alt - self.hold_alt_m) <= tol:
            if self.ceiling_reached_s is None:
                self.ceiling_reached_s = t
                self._segment_reached(len(self._profile.segments) - 1)
            if abs(self.s_climb) < SETTLE_CLIMB_MPS:
                if self.settled_since_s is None:
                    self.settled_since_s = t
                elif not self.mission_done and t - self.settled_since_s >= settle_s:
                    self.mission_done = True
                    self._emit(SEV_INFO, f"holding at the ceiling {self.hold_alt_m:.0f} m: mission done")
                return
        self.settled_since_s = None

    # ------------------------------------------------------------ telemetry
    def telemetry(self) -> VehicleTelemetry:
        rows, cols, ck = self.film_map
        healthy, _ = self.sensors_healthy()
        return VehicleTelemetry(
            time_us=max(self.s_time_us, 0), phase=self.phase, armed=self.armed, alarms=self.alarms.flags,
            altitude_m=self.s_alt, climb_mps=self.s_climb, climb_ref_mps=self.r_v, dp_pa=self.s_dp,
            dp_ref_pa=self.r_dp, p_in_pa=self.s_p_in, p_atm_pa=self.s_p_atm, t_air_k=self.s_t_air,
            t_he_k=self.s_t_he, t_atm_k=self.s_t_atm, film_t_min_k=self.s_film_min,
            film_t_mean_k=self.s_film_mean, film_t_max_k=self.s_film_max, m_air_kg=self.est.m_air_kg,
            m_air_rate_kgps=self.ecs.mdot, valve_opening=self.valve_opening, thrust_n=self.thrust_n,
            thrust_max_n=self.fcs.t_max_n, lat_deg=self.s_lat, lon_deg=self.s_lon,
            accel_up_mps2=self.s_accel, sensors_healthy=healthy,
            mission_seq_current=2 * self.climb.segment + 1, mission_seq_reached=self.seq_reached,
            film_map_rows=rows, film_map_cols=cols, film_map_ck=ck, loop_overruns=self.loop_overruns)
