"""Scenario: a validated TOML description of one flight, with derived budget quantities.

Every key carries its SI unit in its name.  Loading rejects unknown keys,
missing values, wrong types and out-of-range values with ONE line naming the
file, the key, the value and the allowed range.  The records hold the keys as
written; derived quantities are properties computed from them, never stored,
so ``dataclasses.replace`` cannot leave them stale: V (eq 2), m_He (eq 9,
unless ``masses.helium_kg`` is given) and m_air(0) (eq 10), among others.
Loading and its
checks are :mod:`plant.scenario_load` (re-exported here).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from datetime import datetime, timezone
from pathlib import Path
from typing import Dict, Optional

from plant import atmosphere, convection
from plant.gas import GasProperties
from plant.model import VARIANTS

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
DEFAULT_SCENARIO_PATH = SCENARIO_DIR / "default.toml"
PAPER_SCENARIO_PATH = SCENARIO_DIR / "paper.toml"

_REQ = object()  # marks a required key


class ScenarioError(ValueError):
    """A scenario file failed validation (one-line message)."""


# section -> key -> (type, low, high, default); for str keys low is the allowed tuple.
_SCHEMA: Dict[str, Dict[str, tuple]] = {
    "site": {
        "latitude_deg": (float, -90.0, 90.0, _REQ),
        "longitude_deg": (float, -180.0, 180.0, _REQ),
        "altitude_m": (float, -500.0, 5000.0, 0.0),
        "launch_time": (datetime, None, None, _REQ),
    },
    "hull": {
        "b_m": (float, 0.1, 200.0, _REQ),
        "a1_m": (float, 0.1, 500.0, _REQ),
        "a2_m": (float, 0.1, 500.0, _REQ),
        "heading_deg": (float, 0.0, 360.0, 0.0),
    },
    "masses": {
        "structure_kg": (float, 0.0, 1e6, _REQ),
        "helium_kg": (float, 1e-3, 1e5, None),
        "design_altitude_m": (float, 0.0, 40_000.0, _REQ),
        "design_dp_pa": (float, 0.0, 5000.0, _REQ),
    },
    "gas": {
        "r_air_jkgk": (float, 200.0, 400.0, _REQ),
        "r_he_jkgk": (float, 1500.0, 2500.0, _REQ),
        "cp_air_jkgk": (float, 500.0, 2000.0, _REQ),
        "cp_he_jkgk": (float, 3000.0, 8000.0, _REQ),
    },
    "film": {
        "solar_absorptivity": (float, 0.0, 1.0, _REQ),
        "emissivity_inner": (float, 0.01, 1.0, _REQ),
        "emissivity_outer": (float, 0.0, 1.0, _REQ),
        "areal_density_kgm2": (float, 0.001, 5.0, _REQ),
        "specific_heat_jkgk": (float, 100.0, 5000.0, _REQ),
    },
    "heat_transfer": {
        "outer_forced": (str, convection.OUTER_FORCED, None, _REQ),
        "outer_natural": (str, convection.OUTER_NATURAL, None, _REQ),
        "inner_natural": (str, convection.INNER_NATURAL, None, _REQ),
        "wind_speed_mps": (float, 0.0, 100.0, 0.0),
        # The outside air's properties in the outer correlations (the ballonet gas is [gas]).
        "outer_air_cp_jkgk": (float, 500.0, 2000.0, 1005.0),
        "outer_air_r_jkgk": (float, 200.0, 400.0, 287.0),
    },
    "sun": {
        "solar_constant_wm2": (float, 1000.0, 1500.0, 1367.0),
        "eccentricity": (float, 0.0, 0.1, 0.01671),
        "transmittance": (float, 0.01, 1.0, _REQ),
        "albedo": (float, 0.0, 1.0, _REQ),
        "delta_t_s": (float, -100.0, 200.0, 69.0),
        "update_step_s": (float, 0.1, 3600.0, 30.0),
    },
    "valve": {
        "diameter_m": (float, 0.001, 5.0, _REQ),
        "flow_coefficient": (float, 0.01, 1.0, _REQ),
    },
    "thrust": {
        "min_n": (float, 0.0, 1e6, _REQ),
        "max_n": (float, 0.0, 1e6, _REQ),
    },
    "atmosphere": {"model": (str, atmosphere.MODELS, None, _REQ)},
    "membrane": {
        "rows": (int, 2, 200, _REQ),
        "cols": (int, 3, 400, _REQ),
        "thermal_step_s": (float, 0.01, 60.0, _REQ),
    },
    "initial": {
        "dp_pa": (float, 0.0, 5000.0, _REQ),
        "climb_mps": (float, -20.0, 20.0, 0.0),
        "gas_superheat_k": (float, -50.0, 50.0, 0.0),
        "film_superheat_k": (float, -50.0, 50.0, 0.0),
    },
    "dynamics": {"gravity_mps2": (float, 9.0, 10.5, 9.80665)},
    "model": {"variant": (str, VARIANTS, None, "corrected")},
}
_SENSOR_KEYS = {
    "noise_std": (float, 0.0, 1e6, 0.0),
    "bias": (float, -1e6, 1e6, 0.0),
    "quantum": (float, 0.0, 1e6, 0.0),
}
_TOP_KEYS = {"name": (str, None, None, _REQ), "description": (str, None, None, "")}


@dataclass(frozen=True)
class Site:
    latitude_deg: float
    longitude_deg: float
    altitude_m: float  # launch site h0, where the flight starts
    launch_time: datetime  # timezone-aware, as written

    @property
    def launch_time_utc(self) -> datetime:
        return self.launch_time.astimezone(timezone.utc)


@dataclass(frozen=True)
class Hull:
    b_m: float
    a1_m: float
    a2_m: float
    heading_deg: float

    @cached_property
    def geometry(self):
        from plant.hull import HullGeometry

        return HullGeometry(self.b_m, self.a1_m, self.a2_m)

    @property
    def volume_m3(self) -> float:
        """Eq 2."""
        return self.geometry.volume_m3

    @property
    def area_m2(self) -> float:
        return self.geometry.area_m2

    @property
    def length_m(self) -> float:
        return self.geometry.length_m


@dataclass(frozen=True)
class Masses:
    structure_kg: float  # m_s
    helium_kg: Optional[float]  # m_He as written; None: eq 9 (Scenario.helium_kg is the value used)
    design_altitude_m: float  # h_f of eq 5-9
    design_dp_pa: float  # dP at h_f in eq 5


@dataclass(frozen=True)
class Film:
    solar_absorptivity: float
    emissivity_inner: float
    emissivity_outer: float
    areal_density_kgm2: float  # rho_s d_s (docs/model.md#film-density)
    specific_heat_jkgk: float


@dataclass(frozen=True)
class HeatTransfer:
    outer_forced: str
    outer_natural: str
    inner_natural: str
    wind_speed_mps: float  # air speed over the hull besides the climb (convection only)
    outer_air_cp_jkgk: float = 1005.0
    outer_air_r_jkgk: float = 287.0


@dataclass(frozen=True)
class SunConfig:
    solar_constant_wm2: float
    eccentricity: float
    transmittance: float
    albedo: float
    delta_t_s: float
    update_step_s: float


@dataclass(frozen=True)
class Valve:
    diameter_m: float
    flow_coefficient: float

    @property
    def area_m2(self) -> float:
        """Corrected eq 33 (docs/model.md#eq-33): pi d^2 / 4."""
        from plant.valve import valve_area_m2

        return valve_area_m2(self.diameter_m)


@dataclass(frozen=True)
class Thrust:
    min_n: float
    max_n: float


@dataclass(frozen=True)
class AtmosphereConfig:
    model: str

    @property
    def function(self):
        """h -> (P Pa, T K, rho kg/m^3) of the named model."""
        return atmosphere.model_function(self.model)


@dataclass(frozen=True)
class Membrane:
    rows: int
    cols: int
    thermal_step_s: float


@dataclass(frozen=True)
class Initial:
    dp_pa: float
    climb_mps: float
    gas_superheat_k: float
    film_superheat_k: float


@dataclass(frozen=True)
class Dynamics:
    gravity_mps2: float


@dataclass(frozen=True)
class ModelConfig:
    variant: str = "corrected"  # "as_printed": the paper's printed eq 24, 29 and 31 (for comparison only)


@dataclass(frozen=True)
class SensorSpec:
    noise_std: float = 0.0  # in the sensor's own SI unit (named in the sensor key)
    bias: float = 0.0
    quantum: float = 0.0  # quantisation step; 0 = none

    @property
    def ideal(self) -> bool:
        return self.noise_std == 0.0 and self.bias == 0.0 and self.quantum == 0.0


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    path: Optional[str]
    site: Site
    hull: Hull
    masses: Masses
    gas: GasProperties
    film: Film
    heat_transfer: HeatTransfer
    sun: SunConfig
    valve: Valve
    thrust: Thrust
    atmosphere: AtmosphereConfig
    membrane: Membrane
    initial: Initial
    dynamics: Dynamics
    sensors: Dict[str, SensorSpec] = field(default_factory=dict)
    faults: tuple = ()  # plant.faults.FaultSpec entries of [[faults]]
    model: ModelConfig = ModelConfig()

    # Derived values: computed from the records above on first use (cached per instance;
    # dataclasses.replace builds a new instance, so nothing goes stale).
    @property
    def volume_m3(self) -> float:
        """Eq 2."""
        return self.hull.volume_m3

    @cached_property
    def helium_eq9_kg(self) -> float:
        """Eq 9 at the design point (for reference when m_He is given)."""
        m = self.masses
        p_f, t_f, rho_f = self.atmosphere.function(m.design_altitude_m)
        return helium_mass_eq9_kg(m.structure_kg, self.volume_m3, rho_f, p_f, t_f, m.design_dp_pa, self.gas)

    @property
    def helium_given(self) -> bool:
        return self.masses.helium_kg is not None

    @property
    def helium_kg(self) -> float:
        """m_He used: as written, or eq 9."""
        return self.masses.helium_kg if self.masses.helium_kg is not None else self.helium_eq9_kg

    @cached_property
    def initial_atmosphere(self) -> tuple:
        """(P Pa, T K, rho kg/m^3) at the launch site."""
        return self.atmosphere.function(self.site.altitude_m)

    @property
    def initial_p_atm_pa(self) -> float:
        return self.initial_atmosphere[0]

    @property
    def initial_t_atm_k(self) -> float:
        return self.initial_atmosphere[1]

    @cached_property
    def air_initial_kg(self) -> float:
        """Eq 10 at the launch site with the initial dP and gas superheat."""
        ini = self.initial
        return air_mass_eq10_kg(self.helium_kg, self.volume_m3, self.initial_p_atm_pa, ini.dp_pa,
                                self.initial_t_atm_k + ini.gas_superheat_k, self.gas)

    @property
    def total_initial_kg(self) -> float:
        """Eq 1 at t = 0."""
        return self.air_initial_kg + self.helium_kg + self.masses.structure_kg

    @property
    def film_mass_kg(self) -> float:
        """Areal density x hull area (part of m_s)."""
        return self.film.areal_density_kgm2 * self.hull.area_m2


def helium_mass_eq9_kg(structure_kg: float, volume_m3: float, rho_atm_f: float, p_atm_f: float,
                       t_atm_f: float, dp_f: float, gas: GasProperties) -> float:
    """Eq 5-9 solved for m_He: m_s = rho_atm V - rho_air (V - m_He/rho_He) - m_He.

    With rho_air/rho_He = R_He/R_air (eq 5, same P and T) this is linear in m_He.
    """
    rho_air_f = (p_atm_f + dp_f) / (gas.r_air_jkgk * t_atm_f)  # eq 5
    return (structure_kg - (rho_atm_f - rho_air_f) * volume_m3) / (gas.r_he_jkgk / gas.r_air_jkgk - 1.0)


def air_mass_eq10_kg(helium_kg: float, volume_m3: float, p_atm_0: float, dp_0: float,
                     t_gas_0: float, gas: GasProperties) -> float:
    """Eq 10: m_air(0) = rho_air(0) (V - m_He / rho_He(0)) with P = P_atm(0) + dP(0)."""
    p_in = p_atm_0 + dp_0
    rho_air = p_in / (gas.r_air_jkgk * t_gas_0)
    rho_he = p_in / (gas.r_he_jkgk * t_gas_0)
    return rho_air * (volume_m3 - helium_kg / rho_he)


# Loading and validation (plant/scenario_load.py) build the records above; re-exported here.
from plant.scenario_load import (MAX_SCENARIO_BYTES, check_scenario, load_scenario,  # noqa: E402,F401
                                scenario_from_dict)
