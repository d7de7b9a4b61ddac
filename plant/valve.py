"""Valve: exhaust valve mass flow, eq 33 as corrected in docs/model.md#eq-33 (and its inverse, eq 45)."""
from __future__ import annotations

import math


def valve_area_m2(diameter_m: float) -> float:
    """Corrected eq 33: S_air = pi d^2 / 4."""
    return 0.25 * math.pi * diameter_m * diameter_m


def valve_mass_flow_kgps(opening: float, p_in_pa: float, dp_pa: float, t_air_k: float,
                         area_m2: float, flow_coefficient: float, r_air_jkgk: float) -> float:
    """Corrected eq 33 (docs/model.md#eq-33): mdot = -C S f sqrt(2 P_in dP / (R T_air)) for dP > 0,
    else 0 (outflow only)."""
    if dp_pa <= 0.0 or opening <= 0.0:
        return 0.0
    return -flow_coefficient * area_m2 * opening * math.sqrt(2.0 * p_in_pa * dp_pa / (r_air_jkgk * t_air_k))


def valve_capacity_kgps(p_in_pa: float, dp_pa: float, t_air_k: float, area_m2: float,
                        flow_coefficient: float, r_air_jkgk: float) -> float:
    """Magnitude of the outflow at full opening."""
    return -valve_mass_flow_kgps(1.0, p_in_pa, dp_pa, t_air_k, area_m2, flow_coefficient, r_air_jkgk)


def opening_for_flow(mdot_air_kgps: float, p_in_pa: float, dp_pa: float, t_air_k: float,
                     area_m2: float, flow_coefficient: float, r_air_jkgk: float) -> float:
    """Corrected eq 45 (docs/model.md#eq-45): f = |mdot| / (C S sqrt(2 P_in dP / (R T_air))), clipped to [0, 1]."""
    cap = valve_capacity_kgps(p_in_pa, dp_pa, t_air_k, area_m2, flow_coefficient, r_air_jkgk)
    if cap <= 0.0:
        return 0.0
    return min(1.0, max(0.0, abs(mdot_air_kgps) / cap))
