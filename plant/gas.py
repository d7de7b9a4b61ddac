"""Gas: helium cell and ballonet air as two control volumes (corrected eq 29-32).

The hull volume V is fixed (a pressurised envelope), P_in is common to both
gases (eq 3) and each obeys the ideal-gas law, so
    P_in V = m_air R_air T_air + m_He R_He T_He        (eq 31, integrated)
    V_air = m_air R_air T_air / P_in,  V_He = V - V_air.
The plant integrates T_air, T_He and m_air and obtains P_in from this relation,
which keeps P_in consistent with the ideal-gas law to rounding.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np

EMPTY_FRACTION = 1e-3  # the ballonet counts as empty below this fraction of the hull volume V
#: A hull leak (a fault) takes at most the gas's whole mass over this time (s): however large the leak, the
#: last of the gas goes with this time constant, which a fast step (<= 0.25 s) integrates stably.
LEAK_FADE_S = 1.0


@dataclass(frozen=True)
class GasProperties:
    r_air_jkgk: float = 287.0
    r_he_jkgk: float = 2078.0
    cp_air_jkgk: float = 1011.0
    cp_he_jkgk: float = 5225.0


def internal_pressure_pa(m_air_kg: float, t_air_k: float, m_he_kg: float, t_he_k: float,
                         volume_m3: float, gas: GasProperties) -> float:
    """Eq 31 integrated at constant V: P_in = (m_air R_air T_air + m_He R_He T_He) / V."""
    return (m_air_kg * gas.r_air_jkgk * t_air_k + m_he_kg * gas.r_he_jkgk * t_he_k) / volume_m3


def air_volume_m3(m_air_kg: float, t_air_k: float, p_in_pa: float, gas: GasProperties) -> float:
    """Ballonet volume from the ideal-gas law at the common pressure: V_air = m_air R_air T_air / P_in."""
    return m_air_kg * gas.r_air_jkgk * t_air_k / p_in_pa


def gas_rates(q_air_w: float, q_he_w: float, mdot_air_kgps: float, t_air_k: float,
              m_air_kg: float, m_he_kg: float, v_air_m3: float, v_he_m3: float,
              volume_m3: float, r_air: float, r_he: float, cp_air: float, cp_he: float,
              t_he_k: float = 0.0, mdot_he_kgps: float = 0.0) -> Tuple[float, float, float]:
    """(dT_air/dt, dT_He/dt, dP_in/dt) from the corrected eq 29-31 (docs/model.md#eq-29).

    Linear system in (Ta', Th', P'):
      cp_air m_air Ta' - V_air P'                        = Q_air            (eq 29, corrected)
      cp_He  m_He  Th' - V_He  P'                        = Q_He             (eq 29)
      m_air R_air Ta' + m_He R_He Th' - V P'             = -mdot R_air T_air - mdot_He R_He T_He (eq 31, corrected)
    Gas leaving a volume at its own state carries its enthalpy with it, so a mass
    flow appears only in eq 31 (``mdot_he_kgps`` is a helium leak, <= 0).
    Eliminating Ta' and Th' from the first two rows gives
      P' (cp_He R_air V_air + cp_air R_He V_He - cp_He cp_air V)
         = -(cp_He R_air Q_air + cp_air R_He Q_He + cp_He cp_air (R_air T_air mdot + R_He T_He mdot_He)),
    which is eq 32; tests compare it with a numeric solve and the closed forms of docs/model.md#eq-32.
    Plain floats on purpose: this runs twice per 0.1 s step.
    """
    d = cp_he * r_air * v_air_m3 + cp_air * r_he * v_he_m3 - cp_he * cp_air * volume_m3
    p_dot = -(cp_he * r_air * q_air_w + cp_air * r_he * q_he_w
              + cp_he * cp_air * r_air * t_air_k * mdot_air_kgps + cp_he * cp_air * r_he * t_he_k * mdot_he_kgps) / d
    ta_dot = (q_air_w + v_air_m3 * p_dot) / (cp_air * m_air_kg)
    th_dot = (q_he_w + v_he_m3 * p_dot) / (cp_he * m_he_kg)
    return ta_dot, th_dot, p_dot


def gas_rates_as_printed(q_air_w: float, q_he_w: float, mdot_air_kgps: float, t_air_k: float,
                         m_air_kg: float, m_he_kg: float, v_air_m3: float, v_he_m3: float,
                         volume_m3: float, r_air: float, r_he: float, cp_air: float, cp_he: float,
                         t_he_k: float = 0.0, mdot_he_kgps: float = 0.0) -> Tuple[float, float, float]:
    """The paper's printed eq 29 and 31 (model variant "as_printed"; wrong, kept for comparison).

    The printed equations take the valve's mdot as printed eq 33 and eq 44 give it: the
    outflow, >= 0 (docs/model.md#as-printed). ``mdot_air_kgps`` keeps the plant's sign
    (<= 0 while exhausting), so the printed mdot is ``-mdot_air_kgps``. Printed eq 29 then
    carries an extra -cp_air T_air mdot, which cools the air as it exhausts, and printed
    eq 31's -mdot R_air T_air is the corrected term: the corrected system with
    Q_air -> Q_air + cp_air T_air mdot_air, which reproduces the printed eq 32 (its factor 2
    in P'). The paper has no helium flow; a helium leak enters as in the corrected form.
    """
    return gas_rates(q_air_w + cp_air * t_air_k * mdot_air_kgps, q_he_w, mdot_air_kgps, t_air_k, m_air_kg,
                     m_he_kg, v_air_m3, v_he_m3, volume_m3, r_air, r_he, cp_air, cp_he, t_he_k, mdot_he_kgps)


def hull_leak_kgps(leak_kgps: float, m_kg: float, floor_kg: float) -> float:
    """The mass flow a hull leak of ``leak_kgps`` takes from a gas of mass ``m_kg``: capped at m / LEAK_FADE_S
    (it cannot overshoot to a negative mass within a step) and, below the gas's floor mass, faded with
    m / floor like the gas's heat inputs (the wetted area vanishes with the gas)."""
    if leak_kgps * LEAK_FADE_S > m_kg:
        leak_kgps = m_kg * (1.0 / LEAK_FADE_S)
    return leak_kgps * min(1.0, m_kg / floor_kg)


def ballonet_empty(v_air_m3: float, volume_m3: float) -> bool:
    """The plant's one definition of an empty ballonet: V_air below EMPTY_FRACTION of the hull volume."""
    return v_air_m3 < EMPTY_FRACTION * volume_m3


def gas_rates_linear_system(q_air_w: float, q_he_w: float, mdot_air_kgps: float, t_air_k: float,
                            m_air_kg: float, m_he_kg: float, v_air_m3: float, v_he_m3: float,
                            volume_m3: float, gas: GasProperties) -> np.ndarray:
    """Reference: solve the 3x3 system of eq 29-31 (corrected) numerically."""
    a = np.array([
        [gas.cp_air_jkgk * m_air_kg, 0.0, -v_air_m3],
        [0.0, gas.cp_he_jkgk * m_he_kg, -v_he_m3],
        [m_air_kg * gas.r_air_jkgk, m_he_kg * gas.r_he_jkgk, -volume_m3],
    ])
    rhs = np.array([q_air_w, q_he_w, -mdot_air_kgps * gas.r_air_jkgk * t_air_k])
    return np.linalg.solve(a, rhs)
