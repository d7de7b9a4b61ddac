"""The firmware's records at its boundaries: sensor sample in, actuator command and status out.

* :class:`SensorSample` — one validated HIL frame, built by :mod:`firmware_sim.hil_link`;
* :class:`ActuatorCommand` — what :meth:`Vehicle.step` asks the actuators to do;
* :class:`VehicleStatus` — what :meth:`Vehicle.step` reports: phase, arming, alarms,
  references, estimator outputs, saturation. Alarms, the flight recorder, telemetry and
  the ground services read it instead of controller internals.

All are NamedTuples (immutable, and cheap enough to build once per frame); units are
in the field names. Flags are named (:class:`SensorChannel`, :class:`EnvelopeFlags`,
:class:`Alarm`); their values travel as ints for speed.
"""

from __future__ import annotations

import enum
from typing import NamedTuple

from mavlink_dialect.contract import Alarm, EnvelopeFlags, Phase

__all__ = ["ActuatorCommand", "Alarm", "EnvelopeFlags", "FilmMap", "Phase", "SensorChannel", "SensorSample",
           "VehicleStatus"]


class SensorChannel(enum.IntFlag):
    """One bit per validated quantity of a HIL frame (SensorSample.rejected / .failed)."""

    TIME = enum.auto()
    FRAME_SEQ = enum.auto()
    P_ATM = enum.auto()
    DP = enum.auto()
    P_IN = enum.auto()
    T_AIR = enum.auto()
    T_HE = enum.auto()
    T_ATM = enum.auto()
    ALTITUDE = enum.auto()
    CLIMB = enum.auto()
    ACCEL_UP = enum.auto()
    LAT = enum.auto()
    LON = enum.auto()
    BALLONET_VOLUME = enum.auto()
    FILM_MIN = enum.auto()
    FILM_MEAN = enum.auto()
    FILM_MAX = enum.auto()


#: The measured channels (not TIME, FRAME_SEQ): a rejected one holds a stand-in value. Ints: IntFlag ops are slow.
MEASURED_CHANNELS = sum(c.value for c in SensorChannel) & ~(SensorChannel.TIME.value | SensorChannel.FRAME_SEQ.value)
#: The channels HIL_SENSOR and HIL_GPS carry (a frame without one of them has these stale; HIL_GPS's are the GPS).
HIL_SENSOR_CHANNELS = (SensorChannel.P_ATM | SensorChannel.DP | SensorChannel.ACCEL_UP).value
HIL_GPS_CHANNELS = (SensorChannel.ALTITUDE | SensorChannel.CLIMB | SensorChannel.LAT | SensorChannel.LON).value


class FilmMap(NamedTuple):
    """FILM_TEMPERATURE_MAP as received: rows × cols cells, row-major, in centikelvin."""

    rows: int
    cols: int
    temperature_ck: tuple


class SensorSample(NamedTuple):
    """One plant frame after validation: every value finite and in its physical range.

    A value that failed validation has been replaced by the last good one; its channel
    bit is set in ``rejected`` (this frame) and, once that has lasted FS_SENS_REJ_S, in
    ``failed``. ``time_us`` is the firmware's sim time for this frame (the plant's
    time_usec when valid, else extrapolated from the last good one).
    """

    time_us: int
    frame_seq: int
    p_atm_pa: float
    dp_pa: float
    p_in_pa: float
    t_air_k: float
    t_he_k: float
    t_atm_k: float
    altitude_m: float
    climb_mps: float
    accel_up_mps2: float
    lat_deg: float
    lon_deg: float
    ballonet_volume_m3: float
    film_t_min_k: float
    film_t_mean_k: float
    film_t_max_k: float
    flags: int  # EnvelopeFlags bits
    rejected: int = 0  # SensorChannel bits replaced by their last good value in this frame
    failed: int = 0  # SensorChannel bits rejected for longer than FS_SENS_REJ_S
    stale: bool = False  # the frame came after a gap longer than SENS_TIMEOUT_S
    film_map: FilmMap | None = None  # the latest FILM_TEMPERATURE_MAP, None before the first

    @property
    def ballonet_flagged_empty(self) -> bool:
        return bool(self.flags & EnvelopeFlags.BALLONET_EMPTY)


#: The sample before any frame: no data (time_us = -1), values that fail every pre-arm check.
NO_SAMPLE = SensorSample(time_us=-1, frame_seq=-1, p_atm_pa=0.0, dp_pa=0.0, p_in_pa=0.0, t_air_k=0.0, t_he_k=0.0,
                         t_atm_k=0.0, altitude_m=0.0, climb_mps=0.0, accel_up_mps2=0.0, lat_deg=0.0, lon_deg=0.0,
                         ballonet_volume_m3=0.0, film_t_min_k=0.0, film_t_mean_k=0.0, film_t_max_k=0.0, flags=0)


class ActuatorCommand(NamedTuple):
    """Actuator demand of one control period; always finite and in range."""

    valve_opening: float  # exhaust valve f_air, 0 (closed) .. 1 (open)
    thrust_n: float  # vertical thrust, THR_MIN_N .. THR_MAX_N
    thrust_fraction: float  # thrust_n / THR_MAX_N clipped to 0..1 (HIL_ACTUATOR_CONTROLS.controls[1])
    armed: bool  # actuators armed (HIL_ACTUATOR_CONTROLS.mode SAFETY_ARMED)


class VehicleStatus(NamedTuple):
    """The vehicle's state after a control period (or a command), for everyone outside it."""

    time_us: int  # sim time of the sample it was computed from (-1 before the first)
    phase: int  # Phase
    armed: bool
    alarms: int  # Alarm bits now
    alarms_ever: int  # Alarm bits raised at least once
    climb_ref_mps: float  # r_v (eq 35-37 / hold law)
    climb_ref_rate_mps2: float  # ṙ_v
    dp_ref_pa: float  # r_ΔP (eq 34 or a commanded target)
    mass_kg: float  # estimated M (eq 1)
    m_air_kg: float  # estimated ballonet air mass
    bd_n: float  # estimated B - D (eq 23)
    m_air_rate_kgps: float  # commanded air mass flow (eq 44, negative = out)
    valve_opening: float
    valve_saturated: bool  # the ECS asks for more flow than the open valve passes
    thrust_n: float
    thrust_demand_n: float  # unsaturated eq 51 demand
    thrust_min_n: float
    thrust_max_n: float
    sensor_timeout: bool
    sensors_rejected: int  # SensorChannel bits rejected in the latest sample
    sensors_failed: int  # SensorChannel bits rejected for longer than FS_SENS_REJ_S
    ballonet_empty: bool  # latched (see AlarmMonitor)
    ballonet_empty_at_m: float | None
    t_takeoff_s: float | None
    ceiling_reached_s: float | None
    hold_alt_m: float
    mission_done: bool
    mission_seq_current: int  # mission item seq of the current segment's waypoint
    mission_seq_reached: int  # item seq of the last reached waypoint, -1 if none
    loop_overruns: int
