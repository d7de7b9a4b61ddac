"""Environment: what the plant asks of the world, as functions of altitude and time (RocketPy style).

* air: P, T, rho at an altitude (the scenario's ``[atmosphere] model``, steady);
* sun: the solar position at a simulated time and the fluxes of eq 16-19 at an
  elevation and pressure, for the scenario's site and launch day;
* wind: a :class:`Wind` vector at an altitude and time. The default profile is
  calm; a horizontal profile (east, north as functions of altitude) plugs in as
  ``wind_profile`` without touching the plant. The plant uses the air speed it
  gives for the outer convection; a vertical component would also enter the
  drag of eq 21 (the fast model does not read it yet).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime
from typing import Callable, NamedTuple, Tuple

from plant import atmosphere, sun as sunmod


class Wind(NamedTuple):
    """Air velocity in the local ENU frame (m/s)."""

    east_mps: float = 0.0
    north_mps: float = 0.0
    up_mps: float = 0.0

    @property
    def horizontal_mps(self) -> float:
        return math.hypot(self.east_mps, self.north_mps)


CALM = Wind()


def calm(altitude_m: float, time_s: float) -> Wind:
    """The default wind profile: no wind at any altitude or time."""
    return CALM


@dataclass(frozen=True)
class Environment:
    atmosphere: Callable[[float], Tuple[float, float, float]]  # altitude_m -> (P Pa, T K, rho kg/m^3)
    latitude_deg: float
    longitude_deg: float
    launch_utc: datetime
    delta_t_s: float
    flux: sunmod.SolarFluxParams
    wind_profile: Callable[[float, float], Wind] = calm

    def air(self, altitude_m: float) -> Tuple[float, float, float]:
        """(P Pa, T K, rho kg/m^3) at a geometric altitude."""
        return self.atmosphere(altitude_m)

    def sun_position(self, time_s: float) -> sunmod.SolarPosition:
        """Solar position ``time_s`` after launch, seen from the launch site."""
        return sunmod.solar_position(sunmod.julian_day(self.launch_utc) + time_s / 86_400.0, self.latitude_deg,
                                     self.longitude_deg, self.delta_t_s)

    def solar_fluxes(self, elevation_deg: float, p_atm_pa: float) -> sunmod.SolarFluxes:
        """Eq 16-19 direct, diffuse and reflected fluxes on the launch day."""
        return sunmod.solar_fluxes(elevation_deg, p_atm_pa, sunmod.day_of_year(self.launch_utc), self.flux)

    def wind(self, altitude_m: float, time_s: float) -> Wind:
        """The profile's wind, checked: a profile is the caller's code, and a NaN would reach every film
        temperature without a word."""
        w = self.wind_profile(altitude_m, time_s)
        if w is CALM:
            return w
        try:
            e, n, u = float(w.east_mps), float(w.north_mps), float(w.up_mps)
        except (AttributeError, TypeError, ValueError):
            raise ValueError(f"wind profile at {altitude_m:.0f} m, t={time_s:.1f} s gave {w!r}, not a Wind") from None
        if not (math.isfinite(e) and math.isfinite(n) and math.isfinite(u)):
            raise ValueError(f"wind profile at {altitude_m:.0f} m, t={time_s:.1f} s gave {w!r}: not finite")
        return Wind(e, n, u)


def environment_for_scenario(scenario, wind_profile: Callable[[float, float], Wind] = calm) -> Environment:
    sc = scenario
    return Environment(
        atmosphere=atmosphere.model_function(sc.atmosphere.model), latitude_deg=sc.site.latitude_deg,
        longitude_deg=sc.site.longitude_deg, launch_utc=sc.site.launch_time_utc, delta_t_s=sc.sun.delta_t_s,
        flux=sunmod.SolarFluxParams(sc.sun.solar_constant_wm2, sc.sun.eccentricity, sc.sun.transmittance,
                                    sc.sun.albedo),
        wind_profile=wind_profile)
