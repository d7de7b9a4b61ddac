"""The SITL application: vehicle + HIL link + scheduler + ground links, one run.

Per plant frame (lockstep): the frame's time_usec sets the :class:`LockstepClock`;
in real-time mode (or in lockstep while a waiting vehicle is IDLE/ARMED) the loop first
waits until the :class:`WallClock` reaches that time × speedup; the scheduler
runs the due tasks (control at CTRL_RATE_HZ, optional recording); every ground
link is serviced with the sim time; the actuator answer goes back to the plant.
With the in-process plant (:mod:`firmware_sim.inproc_plant`) the plant is
stepped right after the answer, over the same messages as an external plant
(the loops that drive either plant: :mod:`firmware_sim.run_loops`).

Loop overruns = control ticks missed: ticks the scheduler skipped of the control
task (a recording task's are not counted) + the control periods lost whenever a
paced frame is handled more than one period later than real time × speedup (a 1 s
stall at 10 Hz counts 10, not 1).

The in-process plant's frame period (``plant_dt_s``, default min(0.1 s, 1/CTRL_RATE_HZ))
may not exceed what the firmware's timing checks take for one frame step: PLS_TJUMP_S
(TIME_JUMP), SENS_TIMEOUT_S (SENSOR_TIMEOUT) and the plausibility monitor's 1 s limit on
integrating the commanded valve flow (VALVE_INEFFECTIVE); a longer one is refused.

Boot: with ``manual=False`` (the library default, for batch runs) the vehicle
arms and takes off by itself at t = 0; the CLI boots disarmed and waits for a
ground station (``manual=True``) unless given ``--auto``.

Parameters, lowest precedence first: defaults, the scenario's vehicle constants,
the parameter file (read here, whatever links exist; :mod:`firmware_sim.param_file`),
``param_overrides`` (``--set``), ``control_rate_hz``.

The run's configuration and result records are in :mod:`firmware_sim.sitl_config`.
"""

from __future__ import annotations

import logging

from firmware_sim import phases
from firmware_sim.alarms import DP_SENSOR_FAULT
from firmware_sim.clock import LockstepClock, WallClock
from firmware_sim.config_check import config_errors
from firmware_sim.failsafe import FailsafeManager
from firmware_sim.fault_relay import FaultRelay
from firmware_sim.hil_link import HilLink
from firmware_sim.params import default_table
from firmware_sim.plausibility import MASK as PLAUSIBILITY_MASK, PlausibilityMonitor
from firmware_sim.run_loops import run_external, run_inproc
from firmware_sim.scheduler import Scheduler
from firmware_sim.sitl_config import RunResult, SitlConfig, SitlError  # noqa: F401 - public here too
from firmware_sim.summary import FlightRecorder
from firmware_sim.vehicle import SEV_WARNING, Vehicle

log = logging.getLogger(__name__)
#: Wall seconds a ground station may leave a TIMESYNC request unanswered, while lockstep waits for it
#: (GCS_PACE_S), before it is no longer waited for.
PACE_GIVE_UP_S = 5.0
PACE_REASK_S = 0.25  # while waiting, the request is repeated this often (wall s): it or its answer may be lost
#: Longest frame step over which the plausibility monitor integrates the commanded valve flow (its 1_000_000 µs)
FLOW_STEP_MAX_S = 1.0


class Sitl:
    def __init__(self, cfg: SitlConfig):
        errors = config_errors(cfg)
        if errors:
            raise SitlError(errors[0] + (f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""))
        self.cfg = cfg
        self.param_warnings: list[str] = []
        self.params = default_table()
        constants = self._apply_vehicle_config()
        if cfg.param_file is not None and cfg.param_file.exists():
            from firmware_sim.param_file import ParamFileError, apply_param_file

            try:
                self.param_warnings = apply_param_file(self.params, cfg.param_file, constants)
            except ParamFileError as exc:
                raise SitlError(str(exc)) from None
        self._set_params(cfg.param_overrides.items())
        if cfg.control_rate_hz is not None:
            self._set_params([("CTRL_RATE_HZ", cfg.control_rate_hz)])
        self.frame_period_s = self._frame_period_s()  # in-process plant; None with an external one
        self.vehicle = Vehicle(self.params)
        self.command = self.vehicle.command  # the latest ActuatorCommand, answered to every frame
        self.plausibility = PlausibilityMonitor(self.params)
        self.failsafe = FailsafeManager(self.params, self.vehicle)
        self.vehicle.on_reboot = self._on_reboot
        self.sample = None  # the latest sample as control sees it (plausibility may substitute ΔP)
        self.events: list[tuple[float, int, str]] = []
        self.vehicle.add_event_listener(lambda sev, text: self.events.append((self.vehicle.sim_time_s, sev, text)))
        self.clock = LockstepClock()
        self.wall = WallClock(cfg.speedup)
        self.recorder = FlightRecorder(self.params)
        self.records: list = []
        self.sched = Scheduler()
        self.control_task = self.sched.add("control", self.params.get("CTRL_RATE_HZ"), self._control)
        self._control_period_s = 1.0 / self.params.get("CTRL_RATE_HZ")
        if cfg.record_hz > 0:
            try:
                self.sched.add("record", cfg.record_hz, lambda t: self.records.append(self.vehicle.telemetry()))
            except ValueError as exc:
                raise SitlError(f"record_hz {cfg.record_hz!r}: {exc}") from None
        self.params.add_listener(self._on_param)
        self._gcs_pace_us = int(self.params.get("GCS_PACE_S") * 1e6) if cfg.lockstep else 0
        self._arm_refused: set[str] = set()  # reasons automatic arming was refused (each logged once)
        self.pace_overruns = 0
        self.plant_lost = False
        self.plant_lost_reason: str | None = None  # set with plant_lost (firmware_sim.run_loops)
        self._free_run = cfg.lockstep and not cfg.manual
        self.max_sim_us = cfg.max_sim_s * 1e6 if cfg.max_sim_s is not None else float("inf")
        self.auto_started = False
        self.stop = False
        self._open_links()

    # ------------------------------------------------------------- setup
    def _set_params(self, items) -> None:
        """Set (name, value) pairs all at once (an ordered pair such as THR_MIN_N/THR_MAX_N is judged on the
        result, whatever the order); a refusal (unknown name, out of range) is a one-line SitlError."""
        ok, why = self.params.set_many(items)
        if not ok:
            raise SitlError(why)

    def _frame_period_s(self) -> float | None:
        """The in-process plant's frame period, refused (one line) where the firmware's timing checks would
        fail on every frame step."""
        cfg = self.cfg
        if cfg.hil_url is not None:
            return None
        dt = cfg.plant_dt_s or min(0.1, 1.0 / self.params.get("CTRL_RATE_HZ"))
        g = self.params.get
        limit = min(FLOW_STEP_MAX_S, g("PLS_TJUMP_S"), g("SENS_TIMEOUT_S"))
        if dt > limit:
            what = f"plant_dt_s {dt!r}" if cfg.plant_dt_s else f"plant frame period {dt:g} s (default)"
            raise SitlError(f"{what}: longer frame steps than {limit:g} s fail the firmware's timing checks on every "
                            f"frame (TIME_JUMP above PLS_TJUMP_S = {g('PLS_TJUMP_S'):g} s, SENSOR_TIMEOUT above "
                            f"SENS_TIMEOUT_S = {g('SENS_TIMEOUT_S'):g} s, VALVE_INEFFECTIVE above "
                            f"{FLOW_STEP_MAX_S:g} s); allowed up to {limit:g} s")
        return dt

    def _apply_vehicle_config(self) -> dict[str, float]:
        """Vehicle constants of the scenario flown, as a ground crew loads them (never plant state): the
        given scenario, or the in-process plant's default one. Returns them (empty with an external
        plant and no scenario: then only the parameter file knows the vehicle)."""
        if self.cfg.scenario is None and self.cfg.hil_url is not None:
            return {}
        from firmware_sim.inproc_plant import ConfigError, vehicle_config

        try:
            values = vehicle_config(self.cfg.scenario)
        except ConfigError as exc:
            raise SitlError(str(exc)) from None
        self._set_params(values.items())
        return {name: self.params.get(name) for name in values}

    def _open_links(self) -> None:
        from mavlink_dialect.transport import InprocHub, LinkError, open_link

        cfg = self.cfg
        self.plant = None
        try:
            if cfg.hil_url is None:
                from firmware_sim.inproc_plant import ConfigError, InprocPlant

                hub = InprocHub()
                link = open_link("inproc:hil", source_system=cfg.sysid, source_component=cfg.compid, hub=hub)
                try:
                    self.plant = InprocPlant(cfg.scenario, cfg.seed, hub, "hil", dt_s=self.frame_period_s,
                                             wind_profile=cfg.wind_profile)
                except ConfigError as exc:
                    link.close()
                    raise SitlError(str(exc)) from None
            else:
                # URL options (latency ...) run on the wall clock here: in lockstep sim time advances only when
                # a frame has been answered, so a delay in sim time would never elapse. Results stay the same.
                link = open_link(cfg.hil_url, source_system=cfg.sysid, source_component=cfg.compid,
                                 clock=self.wall)
        except LinkError as exc:
            raise SitlError(str(exc)) from None
        self.link = link
        self.hil = HilLink(link, self._on_frame, self._on_reset, params=self.params)
        relay = self.vehicle.fault_relay = FaultRelay(link, self.vehicle._emit)
        self.hil.on_text = relay.on_plant_text
        self.ground = []
        if cfg.gcs_urls:
            from firmware_sim.services import GroundLink  # the ground services, imported only when a GCS link is asked for

            for url in cfg.gcs_urls:
                try:
                    self.ground.append(GroundLink(
                        url, self.vehicle, sysid=cfg.sysid, compid=cfg.compid, signing_key=cfg.signing_key,
                        allow_unsigned_heartbeat=cfg.allow_unsigned_heartbeat, param_file=cfg.param_file,
                        load_param_file=False))  # read above, in precedence order
                except LinkError as exc:
                    self.close()
                    raise SitlError(str(exc)) from None

    def _on_param(self, name: str, value: float) -> None:
        if name == "CTRL_RATE_HZ":
            self.control_task.period_us = int(round(1e6 / value))
            self._control_period_s = 1.0 / value
        elif name == "GCS_PACE_S" and self.cfg.lockstep:
            self._gcs_pace_us = int(value * 1e6)

    def close(self) -> None:
        for g in getattr(self, "ground", []):
            g.close()
        self.link.close()
        if self.plant is not None:
            self.plant.close()

    # ------------------------------------------------------------- per frame
    def _control(self, now_us: int) -> None:
        v = self.vehicle
        if not self.auto_started and not self.cfg.manual:
            if v.phase == phases.IDLE:
                ok, why = v.arm()
                if not ok and why not in self._arm_refused and len(self._arm_refused) < 20:
                    self._arm_refused.add(why)  # said once per reason; tried again every frame
                    log.warning("automatic arming refused: %s", why)
            if v.phase == phases.ARMED:
                ok, why = v.takeoff(None)
                self.auto_started = ok
                if not ok:
                    log.warning("automatic takeoff refused: %s", why)
        sample = self.sample or self.hil.sample
        self.command, status = v.step(sample, now_us)
        v.loop_overruns = self.control_task.overruns + self.pace_overruns
        self.recorder.update(status, sample, self._control_period_s)
        if v.mission_done and self.cfg.until_done:
            self.stop = True

    def _paced(self) -> bool:
        if not self.cfg.lockstep:
            return True
        return self.cfg.manual and self.vehicle.phase in (phases.IDLE, phases.ARMED)

    def _monitor(self, sample):
        """Plausibility checks and failsafes on the frame just received, before control runs; returns the
        sample control uses (ΔP from the gas state while the ΔP sensor is in doubt)."""
        v = self.vehicle
        pls = self.plausibility
        t_us = sample.time_us
        bits = pls.on_frame(sample, v)
        if pls.reanchor:  # time went backwards: re-anchor the tasks instead of freezing until it catches up
            pls.reanchor = False
            self.sched.reset()
        if bits != pls.reported:
            pls.reported = bits
            v.alarms.set_external(PLAUSIBILITY_MASK, bits, sample.altitude_m, t_us * 1e-6)
        if bits & DP_SENSOR_FAULT:  # the ECS flies on the gas-state ΔP; unknown -> 0 Pa: valve closed
            dp = pls.dp_gas_pa
            dp = dp if dp == dp and abs(dp) < 1e5 else 0.0
            sample = sample._replace(dp_pa=dp, p_in_pa=sample.p_atm_pa + dp)
        if pls.alt_substitute_m is not None:  # a GPS altitude spike: the mission must not jump on it
            sample = sample._replace(altitude_m=pls.alt_substitute_m)
        self.failsafe.update(t_us * 1e-6, self._gcs_silence_s)
        return sample

    def _gcs_silence_s(self) -> float | None:
        """Sim seconds since the last GCS heartbeat on any ground link; None before the first. In lockstep a
        1 Hz GCS is far apart in sim time, so silence counts only once the wall clock agrees (>= 3 s)."""
        best_sim = best_wall = None
        for g in self.ground:
            sim_us, wall_s = g.gcs_last_seen()
            if sim_us is not None and (best_sim is None or sim_us > best_sim):
                best_sim = sim_us
            if wall_s is not None and (best_wall is None or wall_s > best_wall):
                best_wall = wall_s
        if best_sim is None:
            return None
        silence = (self.clock.now_us - best_sim) * 1e-6
        wall_silence = self.wall.monotonic_s() - best_wall
        floor = min(self.params.get("FS_GCS_TIMEOUT"), 3.0)
        return silence if wall_silence > floor else min(silence, wall_silence)

    def _on_frame(self, sample) -> None:
        t_us = sample.time_us
        self.clock.now_us = t_us
        sample = self.sample = self._monitor(sample)
        self.vehicle.observe(sample)
        if not self._free_run and self._paced():
            self._pace(t_us)
        elif self.wall.anchored:
            self.wall.anchored = False
        self.sched.run_due(t_us)
        if self._gcs_pace_us and self.ground:
            for g in self.ground:
                g.service(t_us)
            self._pace_to_ground(t_us)  # holds the answer: the plant waits with the ground station
            self.hil.send_actuators(self.command)
        else:
            self.hil.send_actuators(self.command)  # first: an external plant steps while the ground is served
            for g in self.ground:
                g.service(t_us)
        if t_us >= self.max_sim_us:
            self.stop = True

    def _pace(self, t_us: int) -> None:
        wall = self.wall
        if not wall.anchored:
            wall.anchor(t_us)
        elif (lag_us := wall.lag_us(t_us)) > self.control_task.period_us:
            self.pace_overruns += int(lag_us // self.control_task.period_us)  # control ticks missed
            self.vehicle.loop_overruns = self.control_task.overruns + self.pace_overruns
            wall.anchor(t_us)  # do not try to catch up a backlog
        while not wall.sleep_until(t_us):
            for g in self.ground:
                g.service(self.clock.now_us)

    def _pace_to_ground(self, t_us: int) -> None:
        """Lockstep paced to the ground stations (GCS_PACE_S): a TIMESYNC request goes to each every quarter
        window, and this frame is held (the plant waits) while one that has answered before lags more than
        the window behind, so that its receive buffer never overflows however loaded the machine is. One
        that leaves a request unanswered for PACE_GIVE_UP_S of wall time is no longer waited for."""
        window = self._gcs_pace_us
        for g in self.ground:
            if t_us >= g.pace_next_request_us:
                g.request_timesync()
                g.pace_next_request_us = t_us + max(window // 4, 1)
            answered = g.gcs_answered_us
            if answered is None or t_us - answered <= window or g.pace_given_up:
                continue
            now = self.wall.monotonic_s()
            give_up_at, ask_at = now + PACE_GIVE_UP_S, now + PACE_REASK_S
            while t_us - g.gcs_answered_us > window:
                now = self.wall.monotonic_s()
                if now > ask_at:  # the request or its answer may have been lost
                    g.request_timesync()
                    ask_at = now + PACE_REASK_S
                if now > give_up_at:
                    g.pace_given_up = True
                    self.vehicle._emit(SEV_WARNING, f"ground station silent for {PACE_GIVE_UP_S:g} s (TIMESYNC "
                                                    "unanswered): lockstep no longer waits for it")
                    break
                self.wall.sleep(0.0005)
                g.service(self.clock.now_us)

    def _on_reboot(self) -> None:
        """A reboot of the onboard computer (after the vehicle's own restart): the held answer, checks and
        failsafes start afresh; the plant flies on."""
        self.command = self.vehicle.command
        self.plausibility.reset()
        self.failsafe.reset()
        self.auto_started = False

    def _on_reset(self) -> None:
        """A plant reset: a reboot in a new sim time (the schedule and the ground links' timing restart too)."""
        self.sched.reset()
        self.vehicle.on_plant_reset()
        self._on_reboot()
        for g in self.ground:
            g.on_plant_reset()

    # ------------------------------------------------------------- run
    def run(self) -> RunResult:
        self.wall = WallClock(self.cfg.speedup)  # wall_s counts the flight, not the plant's construction
        try:
            if self.plant is not None:
                run_inproc(self)
            else:
                run_external(self)
        finally:
            self.close()
        return self._result()

    def _result(self) -> RunResult:
        wall_s = self.wall.elapsed_s()
        sim_s = max(self.clock.now_us, 0) * 1e-6
        overruns = self.control_task.overruns + self.pace_overruns
        v = self.vehicle
        return RunResult(summary=self.recorder.summary(wall_s, sim_s, overruns), sim_s=sim_s, wall_s=wall_s,
                         hil_stats=dict(self.hil.stats, discarded=getattr(self.link, "discarded", 0)),  # + flood drops
                         phase=v.phase, alarms=v.alarms.flags,
                         alarms_ever=v.alarms.ever, events=list(self.events), records=self.records,
                         mission_done=v.mission_done, plant_lost=self.plant_lost,
                         plant_lost_reason=self.plant_lost_reason)


def run_sitl(cfg: SitlConfig) -> RunResult:
    return Sitl(cfg).run()
