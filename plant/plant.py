"""Plant: the multi-rate airship simulation behind a small step/sensors API.

Rates:
* every step (typ. 0.1 s): h, v, m_air, T_air, T_He by Heun RK2 on plain floats
  (plant.model.fast_terms), with the film-to-gas conductances held;
* every ``membrane.thermal_step_s``: the film panels (plant.membrane), then the
  conductances for the next interval;
* every ``sun.update_step_s``: the solar position (plant.sun); the fluxes of
  eq 16-19 are re-evaluated at each thermal step for the current altitude.
Thermal and sun updates are scheduled on simulated time, so halving the fast
step leaves them unchanged (the convergence test relies on this).
TrueState is built only when ``state`` is read.
"""
from __future__ import annotations

import logging
import math
from datetime import timedelta

import numpy as np

from plant import atmosphere, membrane as mem, sensors as sens, sun as sunmod
from plant.integrate import heun_step
from plant.model import FastParams, fast_terms
from plant.scenario import Scenario
from plant.state import ActuatorInput, SensorFrame, TrueState

log = logging.getLogger(__name__)

MAX_FAST_STEP_S = 0.25  # larger requested steps are split
EMPTY_FRACTION = 1e-3  # ballonet reported empty below this fraction of V


class Plant:
    def __init__(self, scenario: Scenario, seed: int = 0):
        sc = scenario
        self.scenario = sc
        self._rng = np.random.default_rng(seed)
        self._atm = atmosphere.model_function(sc.atmosphere.model)
        self._membrane = mem.build_membrane(
            mem.HullGeometry(sc.hull.b_m, sc.hull.a1_m, sc.hull.a2_m), sc.membrane.rows, sc.membrane.cols,
            sc.film.areal_density_kgm2, sc.film.specific_heat_jkgk, sc.film.solar_absorptivity,
            sc.film.emissivity_outer, sc.film.emissivity_inner, sc.heat_transfer.outer_natural,
            sc.heat_transfer.outer_forced)
        g = sc.gas
        self._p = FastParams(
            atmosphere=self._atm, volume_m3=sc.volume_m3, ref_area_m2=sc.volume_m3 ** (2.0 / 3.0),
            length_m=sc.hull.length_m, m_he_kg=sc.helium_kg, m_s_kg=sc.masses.structure_kg,
            r_air=g.r_air_jkgk, r_he=g.r_he_jkgk, cp_air=g.cp_air_jkgk, cp_he=g.cp_he_jkgk,
            valve_area_m2=sc.valve.area_m2, valve_cd=sc.valve.flow_coefficient,
            g_mps2=sc.dynamics.gravity_mps2, m_air_floor_kg=1e-3 * sc.air_initial_kg,
            ground_m=sc.initial.altitude_m)
        t_gas = sc.initial.t_atm_k + sc.initial.gas_superheat_k
        self._t = 0.0
        self._x = (sc.initial.altitude_m, sc.initial.climb_mps, sc.air_initial_kg, t_gas, t_gas)
        self._film = np.full(self._membrane.mesh.count, sc.initial.t_atm_k + sc.initial.film_superheat_k)
        self._film_stats = self._film_summary()
        self._map_binning: dict = {}
        self._ideal_sensors = sens.all_ideal(sc.sensors)
        self._valve = 0.0
        self._thrust = min(max(0.0, sc.thrust.min_n), sc.thrust.max_n)
        self._day = sunmod.day_of_year(sc.site.launch_time_utc)
        self._jd0 = sunmod.julian_day(sc.site.launch_time_utc)
        self._sun_el = 0.0
        self._cos_direct = np.zeros(self._membrane.mesh.count)
        self._next_sun_t = 0.0
        self._update_sun()
        self._last_thermal_t = 0.0
        self._next_thermal_t = sc.membrane.thermal_step_s
        self._acc_dt = self._acc_ta = self._acc_th = 0.0
        self._coupling = None
        self._u_held = None
        self._n_fast = 0
        self._n_thermal = 0
        self._update_coupling()
        self._warned_empty = False

    # -- public API -------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self._t

    @property
    def counters(self) -> dict:
        """How often each rate ran (for benches and tests)."""
        return {"fast_steps": self._n_fast, "thermal_updates": self._n_thermal, "sun_updates": self._n_sun}

    @property
    def membrane(self) -> mem.MembraneModel:
        return self._membrane

    def step(self, dt_s: float, actuators: ActuatorInput) -> None:
        """Advance the true state by dt_s with the actuators held (zero-order hold)."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        sc = self.scenario
        f = actuators.valve_opening
        valve = 0.0 if f != f else min(1.0, max(0.0, f))  # NaN -> closed
        thrust = min(sc.thrust.max_n, max(sc.thrust.min_n, actuators.thrust_n))
        if valve != self._valve or thrust != self._thrust:
            self._valve, self._thrust = valve, thrust
            self._u_held = None
        if dt_s <= MAX_FAST_STEP_S:
            self._fast_step(dt_s)
            return
        n_sub = int(math.ceil(dt_s / MAX_FAST_STEP_S - 1e-9))
        for _ in range(n_sub):
            self._fast_step(dt_s / n_sub)

    def sensors(self) -> SensorFrame:
        r = self._terms()
        x = self._x
        fmin, fmean, fmax = self._film_stats
        if self._ideal_sensors:
            return sens.frame((self._t, r[5], r[8] - r[5], x[3], x[4], r[6], x[0], x[1], r[1], r[9],
                               fmin, fmean, fmax))
        return sens.measure_values(self._t, (r[5], r[8] - r[5], x[3], x[4], r[6], x[0], x[1], r[1], r[9],
                                             fmin, fmean, fmax), self.scenario.sensors, self._rng)

    @property
    def state(self) -> TrueState:
        r = self._terms()
        h, v, m_air, t_air, t_he = self._x
        sc = self.scenario
        return TrueState(
            time_s=self._t, altitude_m=h, climb_mps=v, accel_mps2=r[1],
            mass_kg=m_air + sc.helium_kg + sc.masses.structure_kg, m_air_kg=m_air, m_air_rate_kgps=r[10],
            m_he_kg=sc.helium_kg, p_in_pa=r[8], p_atm_pa=r[5], dp_pa=r[8] - r[5], t_air_k=t_air,
            t_he_k=t_he, t_atm_k=r[6], rho_atm_kgm3=r[7], v_air_m3=r[9], v_he_m3=sc.volume_m3 - r[9],
            ballonet_empty=self._ballonet_empty(r[9]), film_t_min_k=self._film_stats[0],
            film_t_mean_k=self._film_stats[1], film_t_max_k=self._film_stats[2],
            buoyancy_n=r[11], drag_n=r[12], thrust_n=self._thrust, valve_opening=self._valve,
            sun_elevation_deg=self._sun_el, utc=sc.site.launch_time_utc + timedelta(seconds=self._t))

    def film_temperatures_k(self) -> np.ndarray:
        """Copy of the panel temperatures, shape (rows, cols)."""
        m = self._membrane.mesh
        return self._film.reshape(m.rows, m.cols).copy()

    def film_temperature_map(self, rows: int = 8, cols: int = 12) -> np.ndarray:
        """Area-weighted coarse map [rows, cols] (K): rows nose -> tail, cols from the top around."""
        m = self._membrane.mesh
        key = (rows, cols)
        binning = self._map_binning.get(key)
        if binning is None:  # depends on the mesh only: built once per map shape
            pr, pc = _overlap(rows, m.rows), _overlap(cols, m.cols)
            area = m.area_m2.reshape(m.rows, m.cols)
            binning = self._map_binning[key] = (pr, pc.T, area, pr @ area @ pc.T)
        pr, pc_t, area, den = binning
        num = pr @ (area * self._film.reshape(m.rows, m.cols)) @ pc_t
        return num / den

    # -- internals --------------------------------------------------------------
    def _u(self) -> tuple:
        """Input tuple of the fast model, rebuilt only when the actuators or conductances change."""
        u = self._u_held
        if u is None:
            c = self._coupling
            u = self._u_held = (self._valve, self._thrust, c.ua_air_wk, c.uat_air_w, c.ua_he_wk, c.uat_he_w,
                                c.ua_dia_wk)
        return u

    def _terms(self) -> tuple:
        return fast_terms(self._t, self._x, self._u(), self._p)

    def _fast_step(self, dt: float) -> None:
        x = self._x
        u = self._u_held or self._u()
        x1 = self._x = heun_step(fast_terms, self._t, x, u, self._p, dt)
        if x1[0] < self._p.ground_m:  # touched down: the field stops the hull
            x1 = self._x = (self._p.ground_m, 0.0, x1[2], x1[3], x1[4])
        # Trapezoidal time-average of the gas temperatures for the film's inside terms.
        h = 0.5 * dt
        self._acc_dt += dt
        self._acc_ta += h * (x[3] + x1[3])
        self._acc_th += h * (x[4] + x1[4])
        t = self._t = self._t + dt
        self._n_fast += 1
        if t >= self._next_sun_t - 1e-9:
            self._update_sun()
        if t >= self._next_thermal_t - 1e-9:
            self._update_thermal()

    def _update_sun(self) -> None:
        sc = self.scenario
        pos = sunmod.solar_position(self._jd0 + self._t / 86_400.0, sc.site.latitude_deg,
                                    sc.site.longitude_deg, sc.sun.delta_t_s)
        self._sun_el = pos.elevation_deg
        body = mem.sun_body_vector(sunmod.sun_vector_enu(pos), sc.hull.heading_deg)
        self._cos_direct = mem.direct_cosines(self._membrane, body)
        self._next_sun_t += sc.sun.update_step_s
        self._n_sun = getattr(self, "_n_sun", 0) + 1

    def _update_thermal(self) -> None:
        sc = self.scenario
        dt_th = self._t - self._last_thermal_t
        t_air_mean = self._acc_ta / self._acc_dt
        t_he_mean = self._acc_th / self._acc_dt
        r = self._terms()
        flux = sunmod.solar_fluxes(self._sun_el, r[5], self._day, sunmod.SolarFluxParams(
            sc.sun.solar_constant_wm2, sc.sun.eccentricity, sc.sun.transmittance, sc.sun.albedo))
        q_sun = mem.solar_absorbed_wm2(self._membrane, self._cos_direct, flux)
        speed = abs(self._x[1]) + sc.heat_transfer.wind_speed_mps
        n_sub = self._film_substeps(dt_th)
        for _ in range(n_sub):
            inside, outside, lam = mem.film_rates(self._membrane, self._film, self._coupling, t_air_mean,
                                                  t_he_mean, r[6], r[5], speed, q_sun)
            self._film = mem.advance_film(self._film, inside, outside, lam, dt_th / n_sub,
                                          self._membrane.heat_capacity_jm2k)
        self._film_stats = self._film_summary()  # the film changes only here: sensors() reads the cache
        self._update_coupling()
        self._acc_dt = self._acc_ta = self._acc_th = 0.0
        self._last_thermal_t = self._t
        self._next_thermal_t = self._t + sc.membrane.thermal_step_s
        self._n_thermal += 1
        v_air = r[9]
        if self._ballonet_empty(v_air) and not self._warned_empty:
            self._warned_empty = True
            log.warning("ballonet empty at t=%.1f s, h=%.0f m (V_air=%.3f m3): dP can no longer be held by "
                        "exhausting", self._t, self._x[0], v_air)

    def _update_coupling(self) -> None:
        sc = self.scenario
        g = sc.gas
        h, v, m_air, t_air, t_he = self._x
        p_in = (m_air * g.r_air_jkgk * t_air + sc.helium_kg * g.r_he_jkgk * t_he) / sc.volume_m3
        v_air = m_air * g.r_air_jkgk * t_air / p_in
        self._u_held = None
        self._coupling = mem.inner_coupling(self._membrane, self._film, t_air, t_he, p_in, v_air, g.r_air_jkgk,
                                            g.cp_air_jkgk, g.r_he_jkgk, g.cp_he_jkgk)

    def _film_substeps(self, dt_th: float) -> int:
        """Sub-steps keeping the explicit inside terms stable: dt * (k_in + 4 eps1 sigma T^3) / C <= 0.5."""
        m = self._membrane
        c = self._coupling
        k_in = float(np.max(c.g_air_wm2k + c.g_he_wm2k))
        t_max = float(self._film.max())
        lam = (k_in + 4.0 * m.emissivity_inner * sunmod.SIGMA_WM2K4 * t_max ** 3) / m.heat_capacity_jm2k
        return max(1, int(math.ceil(dt_th * lam / 0.5)))

    def _ballonet_empty(self, v_air: float) -> bool:
        return v_air < EMPTY_FRACTION * self.scenario.volume_m3

    def _film_mean(self) -> float:
        a = self._membrane.mesh.area_m2
        return float(self._film @ a) / self._membrane.area_total_m2

    def _film_summary(self) -> tuple:
        """(min, area-weighted mean, max) of the panel temperatures (K)."""
        return float(self._film.min()), self._film_mean(), float(self._film.max())


def _overlap(n_out: int, n_in: int) -> np.ndarray:
    """(n_out, n_in) overlap lengths of equal index intervals, for area-weighted re-binning."""
    edges_out = np.linspace(0.0, n_in, n_out + 1)
    lo = np.maximum(edges_out[:-1, None], np.arange(n_in)[None, :])
    hi = np.minimum(edges_out[1:, None], np.arange(1, n_in + 1)[None, :])
    return np.clip(hi - lo, 0.0, None)
