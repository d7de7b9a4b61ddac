"""Atmosphere models: US Standard Atmosphere 1976 and the paper's eq 11-15.

Both are exposed as plain-float functions ``f(altitude_m) -> (p_pa, t_k, rho_kgm3)``
because the plant calls them twice per 0.1 s step; numpy scalars would cost
more than the physics.  The layer tables below are constants, not state.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Tuple

# US Standard Atmosphere 1976 constants (NOAA-S/T 76-1562, table 1 and 4).
G0_MPS2 = 9.80665
R_AIR_US76_JKGK = 287.05287
EARTH_RADIUS_US76_M = 6_356_766.0
P0_PA = 101_325.0
T0_K = 288.15

# (base geopotential height m', lapse rate K/m') up to the 86 km geometric top.
_US76_LAYERS = (
    (0.0, -0.0065),
    (11_000.0, 0.0),
    (20_000.0, 0.0010),
    (32_000.0, 0.0028),
    (47_000.0, 0.0),
    (51_000.0, -0.0028),
    (71_000.0, -0.0020),
    (84_852.0, 0.0),  # not US76: isothermal continuation above 86 km keeps T > 0 for any h
)
US76_TOP_GEOPOTENTIAL_M = 84_852.0
US76_TOP_GEOMETRIC_M = 86_000.0


def _build_us76_bases() -> tuple:
    """Chain base temperature and pressure layer by layer (hydrostatic, eq 1.6/1.7 of US76).

    Each layer: (base h', lapse, T_b, P_b, g0 / (R lapse) or 0, R T_b), the last two
    precomputed for :func:`isa1976` (the same floating-point values as computing them per call).
    """
    bases = []
    t_b, p_b = T0_K, P0_PA
    for i, (h_b, lapse) in enumerate(_US76_LAYERS):
        expo = G0_MPS2 / (R_AIR_US76_JKGK * lapse) if lapse != 0.0 else 0.0
        bases.append((h_b, lapse, t_b, p_b, expo, R_AIR_US76_JKGK * t_b))
        if i + 1 == len(_US76_LAYERS):
            break
        dh = _US76_LAYERS[i + 1][0] - h_b
        if lapse == 0.0:
            p_b = p_b * math.exp(-G0_MPS2 * dh / (R_AIR_US76_JKGK * t_b))
        else:
            t_top = t_b + lapse * dh
            p_b = p_b * (t_b / t_top) ** (G0_MPS2 / (R_AIR_US76_JKGK * lapse))
            t_b = t_top
    return tuple(bases)


_US76_BASES = _build_us76_bases()
_US76_UPPER = _US76_BASES[1:]
_US76_TROPOPAUSE_M = _US76_BASES[1][0]


def isa1976(altitude_m: float) -> Tuple[float, float, float]:
    """US Standard Atmosphere 1976 at geometric altitude (m): (P Pa, T K, rho kg/m^3).

    Valid from -2 km to 86 km; below, the first layer is extrapolated, above, T is held.
    """
    h = EARTH_RADIUS_US76_M * altitude_m / (EARTH_RADIUS_US76_M + altitude_m)  # geopotential, US76 eq 18
    layer = _US76_BASES[0]
    if h >= _US76_TROPOPAUSE_M:
        for base in _US76_UPPER:
            if h >= base[0]:
                layer = base
            else:
                break
    h_b, lapse, t_b, p_b, expo, rt_b = layer
    if lapse == 0.0:
        t = t_b
        p = p_b * math.exp(-G0_MPS2 * (h - h_b) / rt_b)
    else:
        t = t_b + lapse * (h - h_b)
        p = p_b * (t_b / t) ** expo
    return p, t, p / (R_AIR_US76_JKGK * t)


@dataclass(frozen=True)
class PaperAtmosphereParams:
    """Constants of eq 11 (paper section 3.1), with dT in K/m (ERRATA eq 11)."""

    n1: float = 4.256
    n2_per_m: float = -1.578e-4
    hm_m: float = 11_000.0
    rho0_kgm3: float = 1.225
    rho_hm_kgm3: float = 0.3639
    t0_k: float = 288.15
    dt_k_per_m: float = -0.0065
    t_strat_k: float = 216.65
    r_air_jkgk: float = 287.0


PAPER_ATMOSPHERE = PaperAtmosphereParams()


def paper(altitude_m: float, params: PaperAtmosphereParams = PAPER_ATMOSPHERE) -> Tuple[float, float, float]:
    """Paper eq 11-12: (P Pa, T K, rho kg/m^3).

    Above h_f = 20 km the isothermal branch of eq 11 is simply continued (the
    paper states no upper limit); below 0 m the tropospheric branch is used.
    """
    if altitude_m <= params.hm_m:
        t = params.t0_k + params.dt_k_per_m * altitude_m
        rho = params.rho0_kgm3 * (t / params.t0_k) ** params.n1
    else:
        t = params.t_strat_k
        rho = params.rho_hm_kgm3 * math.exp(params.n2_per_m * (altitude_m - params.hm_m))
    return rho * params.r_air_jkgk * t, t, rho  # eq 12


def paper_a0_per_m(altitude_m: float, params: PaperAtmosphereParams = PAPER_ATMOSPHERE) -> float:
    """a0 of eq 13 as corrected by ERRATA eq 14: a0(h) = -n1 dT / T_atm(h) below h_m."""
    if altitude_m <= params.hm_m:
        return -params.n1 * params.dt_k_per_m / (params.t0_k + params.dt_k_per_m * altitude_m)
    return -params.n2_per_m


def paper_pressure_rate_pa_s(altitude_m: float, climb_mps: float,
                             params: PaperAtmosphereParams = PAPER_ATMOSPHERE) -> float:
    """Eq 15 with the corrected a0(h) of ERRATA eq 14 (exact derivative of eq 11-12)."""
    _, t, rho = paper(altitude_m, params)
    a0 = paper_a0_per_m(altitude_m, params)
    if altitude_m <= params.hm_m:
        return rho * params.r_air_jkgk * climb_mps * (params.dt_k_per_m - a0 * t)
    return -a0 * rho * params.r_air_jkgk * climb_mps * t


def hydrostatic_pressure_rate_pa_s(rho_kgm3: float, climb_mps: float, g_mps2: float = G0_MPS2) -> float:
    """ERRATA eq 14 simplest form: dP_atm/dt = -rho g v."""
    return -rho_kgm3 * g_mps2 * climb_mps


def sutherland_viscosity_pas(t_k: float) -> float:
    """Dynamic viscosity of air, Sutherland's law with US76 constants (beta=1.458e-6, S=110.4 K)."""
    return 1.458e-6 * t_k * math.sqrt(t_k) / (t_k + 110.4)


def air_conductivity_wmk(t_k: float) -> float:
    """Thermal conductivity of air, US76 eq 53."""
    return 2.64638e-3 * t_k * math.sqrt(t_k) / (t_k + 245.4 * 10.0 ** (-12.0 / t_k))


MODELS = ("isa1976", "paper")


def model_function(name: str) -> Callable[[float], Tuple[float, float, float]]:
    """Select an atmosphere by scenario name ``[atmosphere] model``."""
    if name == "isa1976":
        return isa1976
    if name == "paper":
        return paper
    raise ValueError(f"unknown atmosphere model {name!r}; allowed {MODELS}")
