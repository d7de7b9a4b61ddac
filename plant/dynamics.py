"""Dynamics: vertical motion of the airship, eq 20-23, with Cd(Re) from corrected eq 22."""
from __future__ import annotations

RE_LOW = 1.0e5
RE_HIGH = 1.0e6
CD_LOW = 0.5
CD_HIGH = 0.1


def drag_coefficient(re: float) -> float:
    """Eq 22 with the corrected Re^4 term (docs/model.md#eq-22) between 1e5 and 1e6; 0.5 below, 0.1 above (paper 3.3).

    The polynomial gives 0.506 at 1e5 and 0.13 at 1e6, so the piecewise law has
    small steps there (tested); they are the paper's.
    """
    if re < RE_LOW:
        return CD_LOW
    if re > RE_HIGH:
        return CD_HIGH
    return 0.72 + re * (-2.57e-6 + re * (4.71e-12 + re * (-4.04e-18 + re * 1.31e-24)))  # Horner form


def net_buoyancy_n(rho_atm_kgm3: float, volume_m3: float, mass_kg: float, g_mps2: float) -> float:
    """Eq 20: B = F_b - G = rho_atm g V - M g."""
    return (rho_atm_kgm3 * volume_m3 - mass_kg) * g_mps2


def drag_n(rho_atm_kgm3: float, climb_mps: float, ref_area_m2: float, cd: float) -> float:
    """Eq 21: D = 1/2 rho v |v| S Cd, S = V^(2/3); positive D opposes upward motion."""
    return 0.5 * rho_atm_kgm3 * climb_mps * abs(climb_mps) * ref_area_m2 * cd


def vertical_acceleration_mps2(buoyancy_n: float, drag: float, thrust_n: float, mass_kg: float) -> float:
    """Eq 23: dv/dt = (B - D + T) / M (dh/dt = v, dM/dt = mdot_air)."""
    return (buoyancy_n - drag + thrust_n) / mass_kg
