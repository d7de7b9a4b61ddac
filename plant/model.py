"""Fast coupled model f(t, x, u, p): atmosphere + valve + gas + vertical dynamics.

State x = (h, v, m_air, T_air, T_He) as plain floats (see plant.integrate for
why).  Input u = (valve_opening, thrust_n, ua_air, uat_air, ua_he, uat_he,
ua_dia): the actuators plus the film-to-gas conductances that the slower
membrane subsystem holds constant over a thermal step, so that
    Q_air = uat_air - ua_air T_air + ua_dia (T_He - T_air)      (eq 30)
    Q_He  = uat_he  - ua_he  T_He  - ua_dia (T_He - T_air).
P_in follows from the ideal-gas law (eq 31 integrated, plant.gas).

Ground: at the launch-site altitude the field carries the hull (normal force
cancels a downward net force), so a moored or heavy airship rests instead of
sinking through the ground; plant.Plant clamps h >= ground after each step.

Empty ballonet: below ``m_air_floor_kg`` the valve flow and the air's heat
inputs are scaled by m_air / m_air_floor (the wetted area vanishes with the
air), so m_air stays positive and T_air stays finite; the plant reports it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Tuple

from plant.dynamics import drag_coefficient


@dataclass(frozen=True)
class FastParams:
    atmosphere: Callable[[float], Tuple[float, float, float]]
    volume_m3: float
    ref_area_m2: float  # eq 21: S = V^(2/3)
    length_m: float  # Reynolds length of eq 22 (hull length a1 + a2)
    m_he_kg: float
    m_s_kg: float
    r_air: float
    r_he: float
    cp_air: float
    cp_he: float
    valve_area_m2: float
    valve_cd: float
    g_mps2: float
    m_air_floor_kg: float
    ground_m: float = 0.0  # launch-site altitude: the ground carries the hull (moored before takeoff)


def fast_terms(t: float, x: tuple, u: tuple, p: FastParams) -> tuple:
    """All intermediate quantities at (t, x, u).

    Returns (dh, dv, dm_air, dT_air, dT_He, p_atm, t_atm, rho, p_in, v_air, mdot, B, D).
    """
    h, v, m_air, t_air, t_he = x
    valve, thrust, ua_air, uat_air, ua_he, uat_he, ua_dia = u
    p_atm, t_atm, rho = p.atmosphere(h)
    r_air, r_he, cp_air, cp_he, vol = p.r_air, p.r_he, p.cp_air, p.cp_he, p.volume_m3
    m_he = p.m_he_kg
    p_in = (m_air * r_air * t_air + m_he * r_he * t_he) / vol  # eq 31 integrated
    v_air = m_air * r_air * t_air / p_in
    v_he = vol - v_air
    dp = p_in - p_atm  # eq 4
    wet = m_air / p.m_air_floor_kg
    if wet > 1.0:
        wet = 1.0
    # Valve, ERRATA eq 33 (outflow only).
    if dp > 0.0 and valve > 0.0:
        mdot = -p.valve_cd * p.valve_area_m2 * valve * math.sqrt(2.0 * p_in * dp / (r_air * t_air)) * wet
    else:
        mdot = 0.0
    # Heat inputs, eq 30.
    q_dia = ua_dia * (t_he - t_air)
    q_air = (uat_air - ua_air * t_air + q_dia) * wet
    q_he = uat_he - ua_he * t_he - q_dia * wet
    # Corrected eq 32 (see plant.gas.gas_rates for the derivation).
    d = cp_he * r_air * v_air + cp_air * r_he * v_he - cp_he * cp_air * vol
    p_dot = -(cp_he * r_air * q_air + cp_air * r_he * q_he + cp_he * cp_air * r_air * t_air * mdot) / d
    ta_dot = (q_air + v_air * p_dot) / (cp_air * m_air)
    th_dot = (q_he + v_he * p_dot) / (cp_he * m_he)
    # Dynamics, eq 20-23.
    mass = m_air + m_he + p.m_s_kg  # eq 1
    g = p.g_mps2
    buoy = (rho * vol - mass) * g  # eq 20
    av = v if v >= 0.0 else -v
    mu = 1.458e-6 * t_atm * math.sqrt(t_atm) / (t_atm + 110.4)
    cd = drag_coefficient(rho * av * p.length_m / mu)
    drag = 0.5 * rho * v * av * p.ref_area_m2 * cd  # eq 21
    accel = (buoy - drag + thrust) / mass  # eq 23
    if h <= p.ground_m and v <= 0.0 and accel < 0.0:
        accel = 0.0  # ground reaction: a heavier-than-air airship rests on the field until it can lift
    return (v, accel, mdot, ta_dot, th_dot, p_atm, t_atm, rho, p_in, v_air, mdot, buoy, drag)


def fast_rhs(t: float, x: tuple, u: tuple, p: FastParams) -> tuple:
    """python-control style right-hand side: dx/dt = f(t, x, u, p)."""
    r = fast_terms(t, x, u, p)
    return r[0], r[1], r[2], r[3], r[4]
