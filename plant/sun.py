"""Sun: solar position (Meeus, Astronomical Algorithms ch. 12, 22, 25) and eq 16-19 fluxes.

The position algorithm is Meeus' "low accuracy" solar theory (0.01 deg in
longitude) with the dominant nutation terms, apparent sidereal time and the
solar parallax; tests validate it against NREL SPA (pvlib.solarposition.spa_python)
to within 0.05 deg.  Elevation is geometric (no refraction), azimuth is
clockwise from north.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Tuple

_DEG = math.pi / 180.0
JD_UNIX_EPOCH = 2_440_587.5
J2000_JD = 2_451_545.0
SIGMA_WM2K4 = 5.670374419e-8
#: Instants [start, end) the model is used for: Meeus' series are fitted around J2000 and delta_t_s is today's
#: (~69 s, -3 s in 1900); far outside, datetime arithmetic itself overflows (year 1 at +14:00).
VALID_UTC = (datetime(1900, 1, 1, tzinfo=timezone.utc), datetime(2201, 1, 1, tzinfo=timezone.utc))
VALID_TEXT = "1900-01-01T00:00:00Z to 2200-12-31T23:59:59Z"


def in_valid_range(t: datetime) -> bool:
    """Whether an aware datetime lies in VALID_UTC (compared without converting, which can overflow)."""
    return VALID_UTC[0] <= t < VALID_UTC[1]


def julian_day(utc: datetime) -> float:
    """Julian day (UT) of a timezone-aware datetime."""
    if utc.tzinfo is None:
        raise ValueError("datetime must be timezone-aware")
    return JD_UNIX_EPOCH + utc.timestamp() / 86_400.0


@dataclass(frozen=True)
class SolarPosition:
    elevation_deg: float  # geometric, topocentric, no refraction
    azimuth_deg: float  # clockwise from north, 0..360
    declination_deg: float
    earth_sun_distance_au: float


def solar_position(jd_ut: float, latitude_deg: float, longitude_deg: float,
                   delta_t_s: float = 69.0) -> SolarPosition:
    """Topocentric solar elevation/azimuth at Julian day (UT) for a site (east longitude +)."""
    jde = jd_ut + delta_t_s / 86_400.0
    t = (jde - J2000_JD) / 36_525.0
    # Meeus eq 25.2-25.5: geometric mean longitude, anomaly, eccentricity, centre.
    l0 = 280.46646 + 36_000.76983 * t + 0.0003032 * t * t
    m = (357.52911 + 35_999.05029 * t - 0.0001537 * t * t) * _DEG
    ecc = 0.016708634 - 0.000042037 * t - 0.0000001267 * t * t
    c = ((1.914602 - 0.004817 * t - 0.000014 * t * t) * math.sin(m)
         + (0.019993 - 0.000101 * t) * math.sin(2 * m) + 0.000289 * math.sin(3 * m))
    true_long = l0 + c
    nu = m + c * _DEG
    r_au = 1.000001018 * (1 - ecc * ecc) / (1 + ecc * math.cos(nu))
    # Nutation (Meeus ch. 22 main terms) and aberration.
    omega = (125.04452 - 1934.136261 * t) * _DEG
    l_sun = (280.4665 + 36_000.7698 * t) * _DEG
    l_moon = (218.3165 + 481_267.8813 * t) * _DEG
    dpsi_deg = (-17.20 * math.sin(omega) - 1.32 * math.sin(2 * l_sun)
                - 0.23 * math.sin(2 * l_moon) + 0.21 * math.sin(2 * omega)) / 3600.0
    deps_deg = (9.20 * math.cos(omega) + 0.57 * math.cos(2 * l_sun)
                + 0.10 * math.cos(2 * l_moon) - 0.09 * math.cos(2 * omega)) / 3600.0
    aberration_deg = -20.4898 / 3600.0 / r_au
    lam = (true_long + dpsi_deg + aberration_deg) * _DEG
    eps0 = 23.0 + 26.0 / 60.0 + (21.448 - 46.8150 * t - 0.00059 * t * t + 0.001813 * t ** 3) / 3600.0
    eps = (eps0 + deps_deg) * _DEG
    ra = math.atan2(math.cos(eps) * math.sin(lam), math.cos(lam))
    dec = math.asin(math.sin(eps) * math.sin(lam))
    # Apparent sidereal time at Greenwich (Meeus eq 12.4 + equation of the equinoxes), UT based.
    d_ut = jd_ut - J2000_JD
    t_ut = d_ut / 36_525.0
    gmst = 280.46061837 + 360.98564736629 * d_ut + 0.000387933 * t_ut * t_ut - t_ut ** 3 / 38_710_000.0
    gast = gmst + dpsi_deg * math.cos(eps)
    h = (gast + longitude_deg) * _DEG - ra
    phi = latitude_deg * _DEG
    sin_el = math.sin(phi) * math.sin(dec) + math.cos(phi) * math.cos(dec) * math.cos(h)
    el = math.asin(max(-1.0, min(1.0, sin_el)))
    az = math.atan2(-math.cos(dec) * math.sin(h),
                    math.sin(dec) * math.cos(phi) - math.cos(dec) * math.sin(phi) * math.cos(h))
    # Topocentric correction: solar parallax 8.794"/r lowers the elevation by ~p cos(el).
    el -= (8.794 / 3600.0 / r_au) * _DEG * math.cos(el)
    return SolarPosition(el / _DEG, (az / _DEG) % 360.0, dec / _DEG, r_au)


def solar_position_at(utc: datetime, latitude_deg: float, longitude_deg: float,
                      delta_t_s: float = 69.0) -> SolarPosition:
    return solar_position(julian_day(utc), latitude_deg, longitude_deg, delta_t_s)


def sun_vector_enu(pos: SolarPosition) -> Tuple[float, float, float]:
    """Unit vector to the sun in east-north-up coordinates."""
    el, az = pos.elevation_deg * _DEG, pos.azimuth_deg * _DEG
    return (math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el))


@dataclass(frozen=True)
class SolarFluxParams:
    solar_constant_wm2: float = 1367.0
    eccentricity: float = 0.01671  # corrected eq 16, docs/model.md#eq-16
    transmittance: float = 0.65  # p_t, paper: 0.6-0.7
    albedo: float = 0.3  # C_R of eq 18
    sea_level_pressure_pa: float = 101_325.0  # P_0 of eq 17


@dataclass(frozen=True)
class SolarFluxes:
    direct_wm2: float  # I_D, eq 16 (normal to the beam)
    diffuse_wm2: float  # I_S, eq 16
    reflected_wm2: float  # I_R, eq 18
    total_wm2: float  # I, eq 19


def day_of_year(utc: datetime) -> int:
    return utc.astimezone(timezone.utc).timetuple().tm_yday


def solar_fluxes(elevation_deg: float, p_atm_pa: float, day_number: int,
                 params: SolarFluxParams = SolarFluxParams()) -> SolarFluxes:
    """Eq 16-19.  Zero when the sun is below the horizon (paper: omega >= 0)."""
    if elevation_deg <= 0.0:
        return SolarFluxes(0.0, 0.0, 0.0, 0.0)
    e = params.eccentricity
    ma = 2.0 * math.pi * day_number / 365.0  # eq 17: mean anomaly MA = 2 n pi / 365
    zeta = ma + 2 * e * math.sin(ma) + 1.25 * e * e * math.sin(2 * ma)  # true anomaly, eq 17
    sin_w = math.sin(elevation_deg * _DEG)
    air_mass = (p_atm_pa / params.sea_level_pressure_pa) * (
        math.sqrt(1229.0 + (614.0 * sin_w) ** 2) - 614.0 * sin_w)  # eq 17
    pt_m = params.transmittance ** air_mass
    i_d = params.solar_constant_wm2 * ((1 + e * math.cos(zeta)) / (1 - e * e)) ** 2 * pt_m  # eq 16
    i_s = 0.5 * i_d * sin_w * (1 - pt_m) / (1 - 1.4 * math.log(params.transmittance))  # eq 16
    i_r = params.albedo * (i_d * sin_w + i_s)  # eq 18
    return SolarFluxes(i_d, i_s, i_r, i_d + i_s + i_r)  # eq 19


def ambient_infrared_wm2(t_atm_k: float) -> float:
    """Ambient (sky/earth) infrared flux sigma T_atm^4 of eq 28."""
    return SIGMA_WM2K4 * t_atm_k ** 4
