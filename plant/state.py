"""Plant interface records: actuator input, disturbance, true state and sensor frame (frozen, SI units)."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from datetime import datetime
from typing import Union


@dataclass(frozen=True)
class ActuatorInput:
    valve_opening: float = 0.0  # 0..1, clipped by the plant
    thrust_n: float = 0.0  # vertical thrust, clipped by the plant to the scenario's range


@dataclass(frozen=True)
class PlantDisturbance:
    """Gas losses through the hull, held by the plant until replaced (``Plant.set_disturbance``).

    Both are mass flows out of the hull (kg/s, >= 0, finite); the default is none.
    Each fades out as its gas runs out (plant.model), but the model keeps the hull
    volume fixed: losing most of the helium takes it outside its validity.
    """

    he_leak_kgps: float = 0.0  # helium lost from the cell: m_He falls, the lift with it
    air_leak_kgps: float = 0.0  # ballonet air lost through the hull, besides the valve

    def __post_init__(self):
        for name in ("he_leak_kgps", "air_leak_kgps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0.0:
                raise ValueError(f"{name} = {value!r} is not valid; allowed a finite mass flow >= 0 kg/s")
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class TrueState:
    time_s: float
    altitude_m: float
    climb_mps: float
    accel_mps2: float  # vertical kinematic acceleration, up +
    mass_kg: float  # eq 1: M = m_air + m_He + m_s
    m_air_kg: float
    m_air_rate_kgps: float  # eq 33, <= 0
    m_he_kg: float
    p_in_pa: float
    p_atm_pa: float
    dp_pa: float  # eq 4
    t_air_k: float
    t_he_k: float
    t_atm_k: float
    rho_atm_kgm3: float
    v_air_m3: float
    v_he_m3: float
    ballonet_empty: bool
    film_t_min_k: float
    film_t_mean_k: float  # area-weighted
    film_t_max_k: float
    buoyancy_n: float  # net B of eq 20
    drag_n: float  # eq 21
    thrust_n: float  # applied (clipped)
    valve_opening: float  # applied (clipped)
    sun_elevation_deg: float
    utc: Union[datetime, str]

    def as_dict(self) -> dict:
        d = asdict(self)
        if isinstance(self.utc, datetime):
            d["utc"] = self.utc.isoformat()
        return d


@dataclass(frozen=True)
class SensorFrame:
    time_s: float
    p_atm_pa: float  # static pressure
    dp_pa: float  # differential P_in - P_atm
    t_air_k: float
    t_he_k: float
    t_atm_k: float  # outside air temperature
    gps_altitude_m: float
    gps_climb_mps: float
    accel_up_mps2: float  # vertical kinematic acceleration, up +, gravity removed
    ballonet_volume_m3: float
    film_t_min_k: float
    film_t_mean_k: float
    film_t_max_k: float

    def as_dict(self) -> dict:
        return asdict(self)


SENSOR_NAMES = tuple(f for f in SensorFrame.__dataclass_fields__ if f != "time_s")
