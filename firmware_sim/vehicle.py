"""The onboard computer's vehicle model: a step function from sensor sample to actuator command.

:meth:`Vehicle.step` takes one validated :class:`~firmware_sim.records.SensorSample`
(from :mod:`firmware_sim.hil_link`) and the control time, runs the estimator, the
phase logic, the references, ECS, FCS and the alarms, and returns an
:class:`~firmware_sim.records.ActuatorCommand` and a
:class:`~firmware_sim.records.VehicleStatus`. Between control ticks
:meth:`Vehicle.observe` hands it the latest sample, so that commands from the
ground see the newest data. Alarms, the flight recorder and the ground services
read the status (and :meth:`telemetry`), never controller internals. Parameters
are bound to the objects that use them (see :mod:`firmware_sim.params`). Nothing
here reads plant truth or the wall clock. The telemetry record is in
:mod:`firmware_sim.telemetry`, the pre-arm checks in :mod:`firmware_sim.prearm`.
"""

from __future__ import annotations

import logging
import math
from typing import Callable

from firmware_sim import phases
from firmware_sim.alarms import AlarmMonitor
from firmware_sim.ecs import PressureController
from firmware_sim.estimator import MassForceEstimator
from firmware_sim.fcs import ClimbController
from firmware_sim.mission import AscentProfile, ClimbReference, DpReference
from firmware_sim.params import ParamTable, default_table
from firmware_sim.phases import ABORT, ASCENT, DECELERATION, HOLD, IDLE, ON_GROUND_M
from firmware_sim.prearm import PREARM_CHECKS, arm_refusal, sensor_health  # noqa: F401 - PREARM_CHECKS re-exported
from firmware_sim.records import NO_SAMPLE, ActuatorCommand, SensorSample, VehicleStatus
from firmware_sim.telemetry import VehicleTelemetry, pick_fields, snapshot
from mavlink_dialect.contract import Severity

log = logging.getLogger(__name__)

SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = (Severity.CRITICAL.value, Severity.WARNING.value,
                                                   Severity.NOTICE.value, Severity.INFO.value)
SETTLE_CLIMB_MPS = 0.05


class Vehicle:
    def __init__(self, params: ParamTable | None = None, profile: AscentProfile | None = None):
        self.params = params if params is not None else default_table()
        self._listeners: list[Callable[[int, str], None]] = []
        self.machine = phases.PhaseMachine(self._on_phase)
        self._profile = profile or AscentProfile.paper()
        self.sample: SensorSample = NO_SAMPLE  # the latest sample seen (observe / step)
        self.sensor_timeout = False
        self.loop_overruns = 0  # maintained by the app (scheduler + pacing)
        self.armed = False  # actuators armed: set by arm, cleared by disarm and a plant reset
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
        # bound parameters (HOLD_*, ABRT_ON_BAL)
        self.hold_tol_m, self.hold_kh, self.hold_vmax_mps, self.hold_settle_s = 10.0, 0.01, 0.3, 60.0
        self.abort_on_ballonet = True
        self.ecs = PressureController()
        self.est = MassForceEstimator()
        self.fcs = ClimbController()
        self.climb = ClimbReference(self._profile)
        self.dpref = DpReference()
        self.alarms = AlarmMonitor(self._emit)
        self.on_reboot: Callable[[], None] | None = None  # what else a reboot restarts (the SITL's checks)
        self.params.bind("vehicle", self)
        self.est.reset()
        self.dpref.reset()
        self.thrust_n = self.fcs.idle()
        self.command = self._command()
        self.status = self._status()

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
    def profile(self) -> AscentProfile:
        return self._profile

    @property
    def sim_time_s(self) -> float:
        t = self.sample.time_us
        return t * 1e-6 if t >= 0 else 0.0

    def sensors_healthy(self) -> tuple[bool, str]:
        """(healthy, why not) of the latest sample: the pre-arm sensor checks."""
        return sensor_health(self.sample, self.sensor_timeout)

    def observe(self, sample: SensorSample) -> None:
        """The latest sample, between control ticks (commands and telemetry see it)."""
        self.sample = sample
        if sample.stale != self.sensor_timeout:
            self.set_sensor_timeout(sample.stale)

    def on_plant_reset(self) -> None:
        """The plant restarted (RESET flag): a new flight, from IDLE, fresh controller state."""
        self._restart("plant reset")

    def reboot(self) -> tuple[bool, str]:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: the onboard computer restarts (disarmed only, as ArduPilot and PX4
        refuse it armed). The airship is where it is; the firmware's state, latches and checks start afresh."""
        if self.phase != phases.IDLE:
            return False, f"disarm first (now {phases.NAMES[self.phase]})"
        self._restart("reboot")
        if self.on_reboot is not None:
            self.on_reboot()
        return True, ""

    def _restart(self, why: str) -> None:
        old = self.machine.phase
        self.machine.phase = phases.IDLE  # a reset is a reboot, outside the transition table
        self.armed = False
        self.ecs.reset()
        self.est.reset()
        self.t_takeoff_s = None
        self.ceiling_reached_s = self.settled_since_s = None
        self.mission_done = False
        self.seq_reached = -1
        self.r_v = self.rdot_v = 0.0
        self.thrust_n = self.fcs.idle()
        self.valve_opening = 0.0
        self.command = self._command()
        self._emit(SEV_WARNING, f"{why}: phase {phases.NAMES[old]} -> IDLE")
        self.alarms.reset(self.sample.altitude_m, self.sim_time_s)

    def set_sensor_timeout(self, on: bool) -> None:
        if on != self.sensor_timeout:
            self.sensor_timeout = on
            self.alarms.set_sensor_timeout(on, self.sample.altitude_m, self.sim_time_s)

    # ------------------------------------------------------------ commands
    def arm(self) -> tuple[bool, str]:
        if self.phase != phases.IDLE:
            return (True, "") if self.phase == phases.ARMED else (False, f"cannot arm in {phases.NAMES[self.phase]}")
        why = arm_refusal(self.sample, self.sensor_timeout, self.alarms)
        if why:
            return False, f"pre-arm: {why}"
        self.ecs.reset()
        self.armed = True
        ok, why = self.machine.go(phases.ARMED, "armed")
        self.armed = ok
        return ok, why

    def disarm(self) -> tuple[bool, str]:
        ph = self.phase
        if ph == phases.IDLE:
            return True, ""
        if ph in (phases.ASCENT, phases.DECELERATION) or (ph in (phases.HOLD, phases.ABORT) and self.sample.altitude_m > ON_GROUND_M):
            return False, f"cannot disarm in flight ({phases.NAMES[ph]})"
        ok, why = self.machine.go(phases.IDLE, "disarmed")
        if ok:
            self.armed = False
        return ok, why

    def takeoff(self, ceiling_m: float | None = None) -> tuple[bool, str]:
        p = self.params.get
        if ceiling_m is None or ceiling_m == 0 or (isinstance(ceiling_m, float) and math.isnan(ceiling_m)):
            ceiling_m = p("ASC_CEIL_M")
        if self.phase not in (phases.ARMED, phases.HOLD):
            return False, f"takeoff needs ARMED (now {phases.NAMES[self.phase]})"
        if not self.sample.altitude_m + p("HOLD_TOL_M") < ceiling_m <= p("ASC_CEIL_MAX_M"):
            return False, f"ceiling {ceiling_m:g} m outside ({self.sample.altitude_m + p('HOLD_TOL_M'):.0f}, {p('ASC_CEIL_MAX_M'):g}] m"
        profile = self._profile if self._profile.ceiling_m == ceiling_m else self._profile.with_ceiling(ceiling_m)
        ok, why = profile.validate(p("ASC_VMIN_MPS"), p("ASC_VMAX_MPS"), p("ASC_CEIL_MAX_M"))
        if not ok:
            return False, why
        t = self.sim_time_s
        resume = self.phase == phases.HOLD
        self._profile = profile
        if resume:
            self.climb.set_profile(t, profile, self.sample.altitude_m)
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
        self.hold_alt_m, self.hold_at_ceiling = self.sample.altitude_m, False
        return self.machine.go(phases.HOLD, f"hold at {self.sample.altitude_m:.0f} m on request")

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
            if profile.ceiling_m <= self.sample.altitude_m:
                return False, "new profile ends below the current altitude"
            self.climb.set_profile(self.sim_time_s, profile, self.sample.altitude_m)
        else:
            self.climb.profile = profile
        self._profile = profile
        return True, ""

    # ------------------------------------------------------------ control
    def _t_mission(self) -> float:
        return self.sim_time_s - self.t_takeoff_s if self.t_takeoff_s is not None else 0.0

    def step(self, sample: SensorSample, now_us: int) -> tuple[ActuatorCommand, VehicleStatus]:
        """One control period: estimator, phase logic, references, ECS, FCS, alarms."""
        self.sample = sample
        t = now_us * 1e-6
        est, fcs, machine = self.est, self.fcs, self.machine
        alt, climb_mps, p_in, t_air = sample.altitude_m, sample.climb_mps, sample.p_in_pa, sample.t_air_k
        est.update(self.ecs.period_s, p_in, sample.ballonet_volume_m3, t_air, sample.accel_up_mps2, self.thrust_n)
        ph = machine.phase
        if ph == ASCENT or ph == DECELERATION:
            climb = self.climb
            self.r_v = climb.update(t, alt)
            self.rdot_v = climb.rdot
            while climb.reached:
                self._segment_reached(climb.reached.pop(0))
            top = self._profile.ceiling_m
            if ph == ASCENT and climb.decelerating:
                machine.go(DECELERATION, f"h_d = {climb.h_d_m:.0f} m below the ceiling")
            elif ph == DECELERATION and (top - alt <= self.hold_tol_m or self.r_v < 0.01):
                self.hold_alt_m, self.hold_at_ceiling = top, True
                machine.go(HOLD, f"at the ceiling {top:.0f} m")
            ph = machine.phase
        if ph == HOLD:
            kh, vmax = self.hold_kh, self.hold_vmax_mps
            r = -kh * (alt - self.hold_alt_m)
            self.r_v = vmax if r > vmax else (-vmax if r < -vmax else r)
            self.rdot_v = -kh * climb_mps if -vmax < r < vmax else 0.0
            if self.hold_at_ceiling:
                self._check_settled(t, self.hold_tol_m, self.hold_settle_s)
        elif ph != ASCENT and ph != DECELERATION:
            self.r_v = self.rdot_v = 0.0
        self.r_dp = self.dpref.update(t - self.t_takeoff_s if self.t_takeoff_s is not None else 0.0)
        # The ECS runs in every phase: the valve protects the envelope also while disarmed.
        self.valve_opening = self.ecs.step(sample.dp_pa, self.r_dp, p_in, t_air)
        if ph == ASCENT or ph == DECELERATION or ph == HOLD:  # phases.THRUST_ACTIVE
            self.thrust_n = fcs.step(climb_mps, self.r_v, self.rdot_v, est.mass_kg, est.bd_n)
        else:
            self.thrust_n = fcs.idle()
        status = self._status()
        alarms = self.alarms
        flags0, done0 = alarms.flags, self.mission_done
        alarms.update(t, sample, status)
        if alarms.ballonet_empty and self.abort_on_ballonet and (ph == ASCENT or ph == DECELERATION or ph == HOLD):
            machine.go(ABORT, f"ballonet empty at {alt:.0f} m: dP can no longer be held")
        if machine.phase == ABORT:
            self.mission_done = True
        if alarms.flags != flags0 or machine.phase != ph or self.mission_done != done0:
            status = self._status()  # what the alarms changed
        self.status = status
        self.command = cmd = self._command()
        return cmd, status

    def _command(self) -> ActuatorCommand:
        t_max = self.fcs.t_max_n
        thr = self.thrust_n / t_max if t_max > 0.0 else 0.0
        if not thr <= 1.0:  # also NaN: the HIL answer is always finite and in range
            thr = 1.0 if thr > 1.0 else 0.0
        elif thr < 0.0:
            thr = 0.0
        return tuple.__new__(ActuatorCommand, (self.valve_opening, self.thrust_n, thr, self.armed))

    def _status(self) -> VehicleStatus:
        """The status record now (field order of VehicleStatus; a test pins it to the keyword form)."""
        ecs, fcs, est, alarms = self.ecs, self.fcs, self.est, self.alarms
        smp = self.sample
        return tuple.__new__(VehicleStatus, (
            smp.time_us, self.machine.phase, self.armed, alarms.flags, alarms.ever, self.r_v, self.rdot_v,
            self.r_dp, est.mass_kg, est.m_air_kg, est.bd_n, ecs.mdot, self.valve_opening, ecs.saturated,
            self.thrust_n, fcs.demand_n, fcs.t_min_n, fcs.t_max_n, self.sensor_timeout, smp.rejected, smp.failed,
            alarms.ballonet_empty, alarms.ballonet_empty_at_m, self.t_takeoff_s, self.ceiling_reached_s,
            self.hold_alt_m, self.mission_done, 2 * self.climb.segment + 1, self.seq_reached, self.loop_overruns))

    def _segment_reached(self, index: int) -> None:
        self.seq_reached = 2 * index + 1
        self._emit(SEV_INFO, f"segment {index} top {self._profile.segments[index].top_altitude_m:.0f} m reached")

    def _check_settled(self, t: float, tol: float, settle_s: float) -> None:
        alt = self.sample.altitude_m
        if abs(alt - self.hold_alt_m) <= tol:
            if self.ceiling_reached_s is None:
                self.ceiling_reached_s = t
                self._segment_reached(len(self._profile.segments) - 1)
            if abs(self.sample.climb_mps) < SETTLE_CLIMB_MPS:
                if self.settled_since_s is None:
                    self.settled_since_s = t
                elif not self.mission_done and t - self.settled_since_s >= settle_s:
                    self.mission_done = True
                    self._emit(SEV_INFO, f"holding at the ceiling {self.hold_alt_m:.0f} m: mission done")
                return
        self.settled_since_s = None

    # ------------------------------------------------------------ telemetry
    def telemetry(self) -> VehicleTelemetry:
        """The ground link's view: the status now (the sources of ``_status``), with the latest sample's values."""
        smp = self.sample
        if smp.__class__ is not SensorSample:  # a stand-in sample (tests): its fields by name
            smp = SensorSample(*(getattr(smp, f) for f in SensorSample._fields))
        fm = smp.film_map
        rows, cols, ck = (fm.rows, fm.cols, fm.temperature_ck) if fm is not None else (0, 0, None)
        t = smp.time_us
        # Built once per due stream tick: one tuple of the sample and the vehicle's own values (OWN_FIELDS order),
        # picked into field order in C, becomes the same frozen dataclass its __init__ would build (see
        # firmware_sim.telemetry).
        own = (t if t > 0 else 0, self.machine.phase, self.armed, self.alarms.flags, self.r_v, self.r_dp,
               self.est.m_air_kg, self.ecs.mdot, self.valve_opening, self.thrust_n, self.fcs.t_max_n,
               sensor_health(self.sample, self.sensor_timeout)[0], 2 * self.climb.segment + 1, self.seq_reached,
               rows, cols, ck, self.loop_overruns, smp.rejected)
        return snapshot(pick_fields(smp + own))
