"""What a SITL run is given (:class:`SitlConfig`), what it returns (:class:`RunResult`) and how it refuses
bad input (:class:`SitlError`); :mod:`firmware_sim.app` runs it, :mod:`firmware_sim.config_check` checks it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable


class SitlError(Exception):
    """Bad input or unreachable peer; one line for the user (exit code 2)."""


@dataclass
class SitlConfig:
    scenario: Path | object | None = None  # a path, or a plant.Scenario object (resolved in inproc_plant)
    seed: int = 0
    hil_url: str | None = None  # None = in-process plant
    lockstep: bool = True
    speedup: float = 1.0
    until_done: bool = True
    max_sim_s: float | None = 12 * 3600.0
    control_rate_hz: float | None = None
    plant_dt_s: float | None = None  # in-process plant frame period; default min(0.1, 1/rate); at most
    # min(1 s, PLS_TJUMP_S, SENS_TIMEOUT_S) (the firmware's timing checks, firmware_sim.app)
    manual: bool = False
    gcs_urls: list[str] = field(default_factory=list)
    sysid: int = 1
    compid: int = 1
    signing_key: bytes | None = None
    allow_unsigned_heartbeat: bool = False
    param_file: Path | None = None
    hil_timeout_s: float = 10.0  # plant silence that loses the plant: wall s (external), sim s (in process)
    record_hz: float = 0.0  # >0: keep vehicle.telemetry() snapshots at this sim rate (tests)
    param_overrides: dict = field(default_factory=dict)
    wind_profile: Callable | None = None  # in-process plant: (altitude_m, time_s) -> plant.environment.Wind


@dataclass
class RunResult:
    summary: dict
    sim_s: float
    wall_s: float
    hil_stats: dict
    phase: int
    alarms: int
    alarms_ever: int
    events: list
    records: list
    mission_done: bool
    plant_lost: bool = False  # the plant fell silent (hil_timeout_s), its link failed or its simulation raised
    plant_lost_reason: str | None = None  # one line: why (None unless plant_lost)
