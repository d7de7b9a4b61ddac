"""Heat-transfer correlations for the film (eq 24 k_atm, k_in and eq 30 k_air, k_He).

Correlations (all evaluated with an equivalent-sphere diameter D = (6V/pi)^(1/3)):

* outside forced, ``whitaker``: S. Whitaker (1972), AIChE J. 18(2) 361-371, sphere:
  Nu = 2 + (0.4 Re^1/2 + 0.06 Re^2/3) Pr^0.4 (viscosity-ratio factor taken as 1).
  Air speed is |climb| + wind.  Validated to Re = 7.6e4; used beyond it.
* outside natural, ``churchill1983``: S.W. Churchill (1983), in Heat Exchanger
  Design Handbook 2.5.7, sphere: Nu = 2 + 0.589 Ra^1/4 / (1 + (0.469/Pr)^(9/16))^(4/9).
* outside natural, ``farley2005``: R.E. Farley (2005), AIAA 2005-7412 (after Carlson
  and Horn 1983), Nu = 2 + 0.6 Ra^1/4 (laminar) or 0.1 Ra^0.34 (Ra > 1.5e8), taken
  here as the larger of the two so it is continuous.  An airship hull has
  Ra ~ 1e12, beyond Churchill's validated range (Ra <= 1e11), hence the default.
* outside mixed: Churchill's cubic blending Nu = (Nu_forced^3 + Nu_natural^3)^(1/3).
* inside natural, ``carlson_horn``: L.A. Carlson and W.J. Horn (1983), J. Aircraft
  20(6) 500-507, balloon gas to film: Nu = 0.13 (Gr Pr)^(1/3); the length cancels.

These are whole-body (average) correlations, so each surface gets one
coefficient, evaluated with the area-mean temperature difference; the panels'
own temperatures enter through the fluxes k (T_gas - T_ij).
"""
from __future__ import annotations

import math

from plant.atmosphere import air_conductivity_wmk, sutherland_viscosity_pas as air_viscosity_pas

G_MPS2 = 9.80665
MIN_DT_K = 0.05  # natural convection vanishes with dT; the floor keeps h finite and smooth

OUTER_FORCED = ("whitaker", "adiabatic")  # "adiabatic": no outside convection (tests, what-if)
OUTER_NATURAL = ("farley2005", "churchill1983", "adiabatic")
INNER_NATURAL = ("carlson_horn",)


def helium_viscosity_pas(t_k: float) -> float:
    """Power-law fit to helium data (1.87e-5 Pa s at 273 K, exponent 0.68), 150-400 K."""
    return 1.87e-5 * (t_k / 273.15) ** 0.68


def helium_conductivity_wmk(t_k: float) -> float:
    """Power-law fit to helium data (0.1513 W/m/K at 300 K, exponent 0.70), 150-400 K."""
    return 0.1513 * (t_k / 300.0) ** 0.70


def whitaker_nu(re: float, pr: float) -> float:
    return 2.0 + (0.4 * math.sqrt(re) + 0.06 * re ** (2.0 / 3.0)) * pr ** 0.4


def churchill_sphere_nu(ra: float, pr: float) -> float:
    return 2.0 + 0.589 * ra ** 0.25 / (1.0 + (0.469 / pr) ** (9.0 / 16.0)) ** (4.0 / 9.0)


def farley_nu(ra: float) -> float:
    return max(2.0 + 0.6 * ra ** 0.25, 0.1 * ra ** 0.34)


def outer_coefficient_wm2k(dt_k: float, t_film_mean_k: float, t_atm_k: float, p_atm_pa: float,
                           speed_mps: float, diameter_m: float, r_air_jkgk: float = 287.0,
                           cp_air_jkgk: float = 1005.0, natural: str = "farley2005",
                           forced: str = "whitaker") -> float:
    """Outside k_atm of eq 24: forced + natural, cubic blending (whole-body correlations).

    ``dt_k``: area-mean |film - atmosphere|; properties at the film temperature
    (mean film + atmosphere)/2. ``r_air_jkgk`` and ``cp_air_jkgk`` are the outside
    air's (scenario ``heat_transfer.outer_air_*``), not the ballonet gas's.
    """
    t_f = 0.5 * (t_film_mean_k + t_atm_k)
    mu = air_viscosity_pas(t_f)
    k = air_conductivity_wmk(t_f)
    rho = p_atm_pa / (r_air_jkgk * t_atm_k)
    pr = cp_air_jkgk * mu / k
    nu_f = 0.0 if forced == "adiabatic" else whitaker_nu(rho * speed_mps * diameter_m / mu, pr)
    ra = G_MPS2 / t_f * max(abs(dt_k), MIN_DT_K) * diameter_m ** 3 * pr * (rho / mu) ** 2
    if natural == "adiabatic":
        nu_n = 0.0
    elif natural == "farley2005":
        nu_n = farley_nu(ra)
    elif natural == "churchill1983":
        nu_n = churchill_sphere_nu(ra, pr)
    else:
        raise ValueError(f"unknown outer natural-convection correlation {natural!r}")
    return (nu_f ** 3 + nu_n ** 3) ** (1.0 / 3.0) * k / diameter_m


def inner_coefficient_wm2k(dt_k: float, t_film_mean_k: float, t_gas_k: float, p_in_pa: float,
                           r_gas_jkgk: float, cp_gas_jkgk: float, helium: bool,
                           correlation: str = "carlson_horn") -> float:
    """Inside k_in (eq 24) and k_air / k_He (eq 30): Carlson-Horn natural convection.

    Nu = 0.13 (Gr Pr)^(1/3) with Gr = g beta dT L^3 / nu^2, so h = Nu k / L does not
    depend on L; ``dt_k`` is the area-mean |film (or diaphragm) - gas|.
    """
    if correlation != "carlson_horn":
        raise ValueError(f"unknown inner natural-convection correlation {correlation!r}; allowed {INNER_NATURAL}")
    t_f = 0.5 * (t_film_mean_k + t_gas_k)
    if helium:
        mu, k = helium_viscosity_pas(t_f), helium_conductivity_wmk(t_f)
    else:
        mu, k = air_viscosity_pas(t_f), air_conductivity_wmk(t_f)
    rho = p_in_pa / (r_gas_jkgk * t_gas_k)
    pr = cp_gas_jkgk * mu / k
    return 0.13 * k * (G_MPS2 / t_f * max(abs(dt_k), MIN_DT_K) * pr * (rho / mu) ** 2) ** (1.0 / 3.0)
