"""Membrane: one energy balance per film panel (corrected eq 24, with eq 25-28 and eq 30).

Per unit area of panel ij (corrected eq 24, docs/model.md#eq-24):
  rho_s d_s c dT/dt = k_atm (T_atm - T) + k_in (T_in - T) + eps2 sigma (T_atm^4 - T^4)
                      + q_int / A + (q1 + q2 + q3) / A
with q1 = alpha_s A I_D cos(beta)+ on sun-facing panels only (eq 25), q2 = alpha_s A I_S
(0.5 - 0.5 cos phi) (eq 26), q3 = alpha_s A I_R (0.5 + 0.5 cos phi) (eq 27), where phi
is the angle between the outward normal and gravity (cos phi = -n_z), and q_int the
gray-body interior exchange (view_factors.CirculantExchange, sums to zero).

The inside of each panel touches ballonet air below the horizontal interface and
helium above it (area weights w_air), so T_in is split between the two gases; the
diaphragm (the interface) exchanges heat between the gases (eq 30) with a
quasi-steady diaphragm temperature (no heat capacity, no radiation), i.e. a series
conductance.

Integration (``advance_film``): the outside terms (k_atm, IR to the atmosphere, sun)
use an exponential-Euler factor from their linearisation; the inside terms (gas
convection and the interior exchange) are explicit, evaluated with the gas
temperatures averaged over the thermal step, so heat leaving the film equals heat
the gas integrated and the interior exchange still sums to zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from plant import convection
from plant.hull import HullGeometry, PanelMesh, build_mesh
from plant.sun import SIGMA_WM2K4, SolarFluxes
from plant.view_factors import CirculantExchange, build_exchange


@dataclass(frozen=True)
class MembraneModel:
    geometry: HullGeometry
    mesh: PanelMesh
    exchange: CirculantExchange
    heat_capacity_jm2k: float  # rho_s d_s c
    solar_absorptivity: float
    emissivity_outer: float
    emissivity_inner: float
    diffuse_weight: np.ndarray  # eq 26: 0.5 - 0.5 cos(phi)
    reflected_weight: np.ndarray  # eq 27: 0.5 + 0.5 cos(phi)
    equivalent_diameter_m: float  # (6V/pi)^(1/3), length scale of the correlations
    area_total_m2: float
    outer_natural: str = "farley2005"  # correlation names, plant.convection
    outer_forced: str = "whitaker"
    inner_natural: str = "carlson_horn"
    outer_air_cp_jkgk: float = 1005.0  # outside air properties of the outer correlations
    outer_air_r_jkgk: float = 287.0
    emission_as_printed: bool = False  # model variant "as_printed": the paper's eq 24 (outer emission twice)


def build_membrane(geometry: HullGeometry, rows: int, cols: int, areal_density_kgm2: float,
                   specific_heat_jkgk: float, solar_absorptivity: float, emissivity_outer: float,
                   emissivity_inner: float, outer_natural: str = "farley2005",
                   outer_forced: str = "whitaker", *, inner_natural: str = "carlson_horn",
                   outer_air_cp_jkgk: float = 1005.0, outer_air_r_jkgk: float = 287.0,
                   emission_as_printed: bool = False) -> MembraneModel:
    mesh = build_mesh(geometry, rows, cols)
    nz = mesh.normal[:, 2]
    cos_phi = -nz  # gravity points along -z
    return MembraneModel(
        geometry=geometry, mesh=mesh, exchange=build_exchange(mesh, emissivity_inner),
        heat_capacity_jm2k=areal_density_kgm2 * specific_heat_jkgk,
        solar_absorptivity=solar_absorptivity, emissivity_outer=emissivity_outer,
        emissivity_inner=emissivity_inner,
        diffuse_weight=0.5 - 0.5 * cos_phi, reflected_weight=0.5 + 0.5 * cos_phi,
        equivalent_diameter_m=(6.0 * geometry.volume_m3 / math.pi) ** (1.0 / 3.0),
        area_total_m2=float(mesh.area_m2.sum()), outer_natural=outer_natural,
        outer_forced=outer_forced, inner_natural=inner_natural, outer_air_cp_jkgk=outer_air_cp_jkgk,
        outer_air_r_jkgk=outer_air_r_jkgk, emission_as_printed=emission_as_printed,
    )


def sun_body_vector(sun_enu: Tuple[float, float, float], heading_deg: float) -> np.ndarray:
    """Sun direction in the body frame (x nose, y port, z up) for a level hull on ``heading``."""
    h = math.radians(heading_deg)
    x_b = (math.sin(h), math.cos(h), 0.0)
    y_b = (-math.cos(h), math.sin(h), 0.0)  # z x x: port side
    e, n, u = sun_enu
    return np.array([e * x_b[0] + n * x_b[1], e * y_b[0] + n * y_b[1], u])


def direct_cosines(model: MembraneModel, sun_body: np.ndarray) -> np.ndarray:
    """cos(beta)+ of eq 25: only panels facing the sun receive the beam (the hull is convex)."""
    return np.maximum(model.mesh.normal @ sun_body, 0.0)


def solar_absorbed_wm2(model: MembraneModel, cos_direct: np.ndarray, fluxes: SolarFluxes) -> np.ndarray:
    """(q1 + q2 + q3) / A of eq 25-27, W/m^2 per panel."""
    return model.solar_absorptivity * (fluxes.direct_wm2 * cos_direct
                                       + fluxes.diffuse_wm2 * model.diffuse_weight
                                       + fluxes.reflected_wm2 * model.reflected_weight)


def air_contact(model: MembraneModel, v_air_m3: float) -> Tuple[np.ndarray, float]:
    """Area fraction of each panel wetted by ballonet air, and the diaphragm area S_dia (eq 30)."""
    z = model.geometry.fill_level_m(v_air_m3)
    mesh = model.mesh
    w = np.clip((z - mesh.z_min_m) / np.maximum(mesh.z_max_m - mesh.z_min_m, 1e-9), 0.0, 1.0)
    return w, model.geometry.section_area_m2(z)


@dataclass(frozen=True)
class InnerCoupling:
    """Inside conductances held over one thermal step (W/m^2/K per panel, W/K for the diaphragm)."""

    g_air_wm2k: np.ndarray  # k_air * w_air,ij
    g_he_wm2k: np.ndarray  # k_He * (1 - w_air,ij)
    ua_air_wk: float  # sum k_air w A
    uat_air_w: float  # sum k_air w A T_ij
    ua_he_wk: float
    uat_he_w: float
    ua_dia_wk: float  # diaphragm series conductance k_air k_He / (k_air + k_He) S_dia


def inner_coupling(model: MembraneModel, t_film: np.ndarray, t_air_k: float, t_he_k: float,
                   p_in_pa: float, v_air_m3: float, r_air: float, cp_air: float, r_he: float,
                   cp_he: float) -> InnerCoupling:
    """Carlson-Horn inside coefficients for the current film and gas state (eq 30)."""
    area = model.mesh.area_m2
    t_mean = float(t_film @ area) / model.area_total_m2
    w, s_dia = air_contact(model, v_air_m3)
    wa = w * area
    wh = area - wa
    a_air, a_he = float(wa.sum()), float(wh.sum())
    dt_air = float(wa @ np.abs(t_film - t_air_k)) / a_air if a_air > 0.0 else 0.0
    dt_he = float(wh @ np.abs(t_film - t_he_k)) / a_he if a_he > 0.0 else 0.0
    corr = model.inner_natural
    k_air = convection.inner_coefficient_wm2k(dt_air, t_mean, t_air_k, p_in_pa, r_air, cp_air, False, corr)
    k_he = convection.inner_coefficient_wm2k(dt_he, t_mean, t_he_k, p_in_pa, r_he, cp_he, True, corr)
    t_dia = 0.5 * (t_air_k + t_he_k)
    kd_air = convection.inner_coefficient_wm2k(t_dia - t_air_k, t_dia, t_air_k, p_in_pa, r_air, cp_air, False, corr)
    kd_he = convection.inner_coefficient_wm2k(t_dia - t_he_k, t_dia, t_he_k, p_in_pa, r_he, cp_he, True, corr)
    return InnerCoupling(k_air * w, k_he * (1.0 - w), k_air * a_air, k_air * float(wa @ t_film), k_he * a_he,
                         k_he * float(wh @ t_film), kd_air * kd_he / (kd_air + kd_he) * s_dia)


def film_rates(model: MembraneModel, t_film: np.ndarray, coupling: InnerCoupling, t_air_k: float,
               t_he_k: float, t_atm_k: float, p_atm_pa: float, air_speed_mps: float,
               solar_wm2: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corrected eq 24 split as (inside W/m^2, outside W/m^2, outside linearisation 1/s)."""
    area = model.mesh.area_m2
    t2 = t_film * t_film
    eb = SIGMA_WM2K4 * (t2 * t2)
    interior = model.exchange.apply(eb) / area
    inside = coupling.g_air_wm2k * (t_air_k - t_film) + coupling.g_he_wm2k * (t_he_k - t_film) + interior
    t_mean = float(t_film @ area) / model.area_total_m2
    dt_out = float(area @ np.abs(t_film - t_atm_k)) / model.area_total_m2
    k_atm = convection.outer_coefficient_wm2k(dt_out, t_mean, t_atm_k, p_atm_pa, air_speed_mps,
                                              model.equivalent_diameter_m, r_air_jkgk=model.outer_air_r_jkgk,
                                              cp_air_jkgk=model.outer_air_cp_jkgk, natural=model.outer_natural,
                                              forced=model.outer_forced)
    eps2 = model.emissivity_outer
    outside = k_atm * (t_atm_k - t_film) + eps2 * (SIGMA_WM2K4 * t_atm_k ** 4 - eb) + solar_wm2  # eq 28
    lam = (k_atm + 4.0 * eps2 * SIGMA_WM2K4 * t2 * t_film) / model.heat_capacity_jm2k
    if model.emission_as_printed:
        # Printed eq 24: -(eps1 + eps2) sigma T^4 beside q4 = eps2 sigma (T_atm^4 - T^4). The eps1 part is the
        # interior emission already inside the exchange; the eps2 part emits the outer surface a second time.
        outside = outside - eps2 * eb
        lam = lam + 4.0 * eps2 * SIGMA_WM2K4 * t2 * t_film / model.heat_capacity_jm2k
    return inside, outside, lam


def advance_film(t_film: np.ndarray, inside_wm2: np.ndarray, outside_wm2: np.ndarray,
                 lam_per_s: np.ndarray, dt_s: float, heat_capacity_jm2k: float) -> np.ndarray:
    """IMEX step: exponential Euler on the outside terms, explicit Euler on the inside terms."""
    x = lam_per_s * dt_s
    phi = np.where(x > 1e-8, -np.expm1(-x) / np.maximum(x, 1e-300), 1.0)
    return t_film + (dt_s / heat_capacity_jm2k) * (phi * outside_wm2 + inside_wm2)
