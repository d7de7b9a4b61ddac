"""Fast coupled model, python-control style: dx/dt = f(t, x, u, p) and y = g(t, x, u, p).

Signals are NamedTuples (named fields, tuple speed):

* :class:`FastState` x: altitude, climb rate, ballonet air mass, gas temperatures
  and the helium mass;
* :class:`FastInput` u: the actuators, the film-to-gas conductances that the
  slower membrane subsystem holds over a thermal step, so that
      Q_air = uat_air - ua_air T_air + ua_dia (T_He - T_air)      (eq 30)
      Q_He  = uat_he  - ua_he  T_He  - ua_dia (T_He - T_air),
  and the gas losses through the hull (helium, ballonet air), zero unless a
  disturbance sets them;
* :class:`FastOutput` y: what the sensors and the true state read.

:func:`derivative` (its hot-path form :func:`rates`, two calls per Heun step)
and :func:`outputs` (:func:`output_values`, once per frame). Both write the
one-line laws of plant.gas, plant.valve, plant.dynamics out for speed (a call
costs as much as the law), and ``tests/plant/test_model.py`` pins both, bit for
bit, to the composition of those named functions over random states.

P_in follows from the ideal-gas law (eq 31 integrated, plant.gas).

Ground: at the launch-site altitude the field carries the hull (normal force
cancels a downward net force), so a moored or heavy airship rests instead of
sinking through the ground; plant.Plant clamps h >= ground after each step.

Wetted ballonet: below ``m_air_floor_kg`` the valve flow and the air's heat
inputs and the hull leak are scaled by m_air / m_air_floor (the wetted area
vanishes with the air), so m_air stays positive and T_air stays finite; below
``m_he_floor_kg`` the helium's heat inputs and leak fade the same way. A hull leak
(a fault) also takes at most the gas's mass over ``gas.LEAK_FADE_S`` (see
:func:`plant.gas.hull_leak_kgps`), so that however large it is, a fast step cannot
overshoot to a negative mass. Without a leak both factors are exactly 1. These are
regularisations of the equations, not the plant's "ballonet empty" test
(plant.gas.ballonet_empty).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Tuple

from plant.atmosphere import sutherland_viscosity_pas
from plant.gas import LEAK_FADE_S
from plant.dynamics import drag_coefficient

VARIANTS = ("corrected", "as_printed")  # corrected (docs/model.md#errata) or printed eq 24/29/31


class FastState(NamedTuple):
    """x of the fast model (its derivative uses the same record, per second)."""

    altitude_m: float
    climb_mps: float
    m_air_kg: float
    t_air_k: float
    t_he_k: float
    m_he_kg: float


class FastInput(NamedTuple):
    """u of the fast model, held over a step."""

    valve_opening: float  # 0..1, clipped by the plant
    thrust_n: float  # clipped by the plant
    ua_air_wk: float  # sum k_air w A over the panels (eq 30)
    uat_air_w: float  # sum k_air w A T_ij
    ua_he_wk: float
    uat_he_w: float
    ua_dia_wk: float  # diaphragm series conductance
    he_leak_kgps: float = 0.0  # helium lost through the hull (>= 0)
    air_leak_kgps: float = 0.0  # ballonet air lost through the hull (>= 0), a sink of m_air besides the valve


class FastOutput(NamedTuple):
    """y of the fast model."""

    p_atm_pa: float
    t_atm_k: float
    rho_atm_kgm3: float
    p_in_pa: float
    dp_pa: float  # eq 4
    v_air_m3: float
    v_he_m3: float
    valve_flow_kgps: float  # eq 33, <= 0
    m_air_rate_kgps: float  # valve flow minus the hull leak
    buoyancy_n: float  # net B of eq 20
    drag_n: float  # eq 21
    accel_mps2: float  # eq 23 with the ground reaction


@dataclass(frozen=True)
class FastParams:
    atmosphere: Callable[[float], Tuple[float, float, float]]  # Environment.atmosphere: h -> (P, T, rho)
    volume_m3: float
    ref_area_m2: float  # eq 21: S = V^(2/3)
    length_m: float  # Reynolds length of eq 22 (hull length a1 + a2)
    m_s_kg: float
    r_air: float
    r_he: float
    cp_air: float
    cp_he: float
    valve_area_m2: float
    valve_cd: float
    g_mps2: float
    m_air_floor_kg: float
    m_he_floor_kg: float
    ground_m: float = 0.0  # launch-site altitude: the ground carries the hull (moored before takeoff)
    as_printed: bool = False  # model variant "as_printed": the paper's printed eq 29 and 31


_state = tuple.__new__  # NamedTuple construction without the keyword-parsing __new__ (4x cheaper)


def derivative(t: float, x: FastState, u: FastInput, p: FastParams) -> FastState:
    """dx/dt at (t, x, u) as a named record (see :func:`rates`)."""
    return _state(FastState, rates(t, x, u, p))


def rates(t: float, x: FastState, u: FastInput, p: FastParams) -> tuple:
    """dx/dt at (t, x, u) in FastState field order: the hot path (two calls per Heun step).

    Eq 20-23 (dynamics), 29-33 (gas, valve) with the held eq 30 heat inputs. A
    plain tuple because the integrator only unpacks it; ``x`` and ``u`` may be
    plain tuples in their records' field order too (the plant keeps them so:
    CPython unpacks an exact tuple several times faster than a NamedTuple). The
    laws are written out here (a call costs as much as a one-line law);
    tests/plant/test_model.py pins them to the named functions of plant.gas,
    plant.valve and plant.dynamics that :func:`output_values` calls.
    """
    h, v, m_air, t_air, t_he, m_he = x
    valve, thrust, ua_air, uat_air, ua_he, uat_he, ua_dia, he_leak, air_leak = u
    p_atm, t_atm, rho = p.atmosphere(h)
    r_air, r_he, cp_air, cp_he, vol = p.r_air, p.r_he, p.cp_air, p.cp_he, p.volume_m3
    p_in = (m_air * r_air * t_air + m_he * r_he * t_he) / vol  # eq 31 integrated (gas.internal_pressure_pa)
    v_air = m_air * r_air * t_air / p_in  # gas.air_volume_m3
    v_he = vol - v_air
    dp = p_in - p_atm  # eq 4
    wet = m_air / p.m_air_floor_kg
    if wet > 1.0:
        wet = 1.0
    dry = m_he / p.m_he_floor_kg  # the helium cell's counterpart of ``wet`` (1 unless a leak emptied it)
    if dry > 1.0:
        dry = 1.0
    # Valve, corrected eq 33 (docs/model.md#eq-33; outflow only): valve.valve_mass_flow_kgps.
    if dp > 0.0 and valve > 0.0:
        mdot = -p.valve_cd * p.valve_area_m2 * valve * math.sqrt(2.0 * p_in * dp / (r_air * t_air)) * wet
    else:
        mdot = 0.0
    if air_leak > 0.0:  # gas.hull_leak_kgps, written out
        if air_leak * LEAK_FADE_S > m_air:
            air_leak = m_air * (1.0 / LEAK_FADE_S)
        mdot_air = mdot - air_leak * wet
    else:
        mdot_air = mdot
    if he_leak > 0.0:
        if he_leak * LEAK_FADE_S > m_he:
            he_leak = m_he * (1.0 / LEAK_FADE_S)
        he_leak *= dry
    # Heat inputs, eq 30 (faded with a gas that is nearly gone: see the module docstring).
    q_dia = ua_dia * (t_he - t_air) * dry
    q_air = (uat_air - ua_air * t_air + q_dia) * wet
    q_he = (uat_he - ua_he * t_he) * dry - q_dia * wet
    # Gas, corrected eq 29-32 (gas.gas_rates); the printed forms are gas.gas_rates_as_printed.
    flow = mdot_air
    if p.as_printed:
        # Printed eq 29 with printed eq 33's outflow-positive mdot = -mdot_air: the extra -c_p T mdot cools the
        # air. Read with that mdot, printed eq 31 is the corrected one (gas.gas_rates_as_printed).
        q_air = q_air + cp_air * t_air * mdot_air
    d = cp_he * r_air * v_air + cp_air * r_he * v_he - cp_he * cp_air * vol
    p_dot = -(cp_he * r_air * q_air + cp_air * r_he * q_he
              + cp_he * cp_air * r_air * t_air * flow - cp_he * cp_air * r_he * t_he * he_leak) / d
    ta_dot = (q_air + v_air * p_dot) / (cp_air * m_air)
    th_dot = (q_he + v_he * p_dot) / (cp_he * m_he)
    # Dynamics, eq 20-23 (dynamics.net_buoyancy_n, drag_n, vertical_acceleration_mps2).
    mass = m_air + m_he + p.m_s_kg  # eq 1
    buoy = (rho * vol - mass) * p.g_mps2  # eq 20
    av = v if v >= 0.0 else -v
    drag = 0.5 * rho * v * av * p.ref_area_m2 * drag_coefficient(rho * av * p.length_m / sutherland_viscosity_pas(t_atm))
    accel = (buoy - drag + thrust) / mass  # eq 23
    if h <= p.ground_m and v <= 0.0 and accel < 0.0:
        accel = 0.0  # ground reaction (see outputs)
    return (v, accel, mdot_air, ta_dot, th_dot, -he_leak)


def outputs(t: float, x: FastState, u: FastInput, p: FastParams) -> FastOutput:
    """y at (t, x, u) as a named record (see :func:`output_values`)."""
    return _state(FastOutput, output_values(t, x, u, p))


def output_values(t: float, x: FastState, u: FastInput, p: FastParams) -> tuple:
    """y at (t, x, u) in FastOutput field order: atmosphere, pressures, volumes, valve flow, vertical forces.

    The plant's sensors read it every frame, so like :func:`rates` it writes the one-line laws out:
    tests/plant/test_model.py pins it bit for bit to the composition of plant.valve's
    valve_mass_flow_kgps and plant.dynamics' net_buoyancy_n, drag_n and vertical_acceleration_mps2.
    """
    h, v, m_air, t_air, t_he, m_he = x
    valve, thrust, _, _, _, _, _, _, air_leak = u
    p_atm, t_atm, rho = p.atmosphere(h)
    r_air, vol = p.r_air, p.volume_m3
    p_in = (m_air * r_air * t_air + m_he * p.r_he * t_he) / vol  # eq 31 integrated
    v_air = m_air * r_air * t_air / p_in
    dp = p_in - p_atm  # eq 4
    wet = m_air / p.m_air_floor_kg
    if wet > 1.0:
        wet = 1.0
    if dp <= 0.0 or valve <= 0.0:  # corrected eq 33, outflow only
        mdot = 0.0 * wet  # as valve_mass_flow_kgps(...) * wet gives it
    else:
        mdot = -p.valve_cd * p.valve_area_m2 * valve * math.sqrt(2.0 * p_in * dp / (r_air * t_air)) * wet
    mass = m_air + m_he + p.m_s_kg  # eq 1
    buoy = (rho * vol - mass) * p.g_mps2  # eq 20
    av = v if v >= 0.0 else -v
    re = rho * av * p.length_m / sutherland_viscosity_pas(t_atm)  # Reynolds number on the hull length
    drag = 0.5 * rho * v * av * p.ref_area_m2 * drag_coefficient(re)  # eq 21, Cd of corrected eq 22
    accel = (buoy - drag + thrust) / mass  # eq 23
    if h <= p.ground_m and v <= 0.0 and accel < 0.0:
        accel = 0.0  # ground reaction: a heavier-than-air airship rests on the field until it can lift
    if air_leak * LEAK_FADE_S > m_air:  # gas.hull_leak_kgps, as in rates
        air_leak = m_air * (1.0 / LEAK_FADE_S)
    return (p_atm, t_atm, rho, p_in, dp, v_air, vol - v_air, mdot, mdot - air_leak * wet, buoy, drag, accel)
