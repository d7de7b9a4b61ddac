"""Plant: the multi-rate airship simulation behind a small step/sensors API.

Rates:
* every step (typ. 0.1 s): the fast state h, v, m_air, T_air, T_He, m_He by Heun
  RK2 (plant.model.rates, the hot form of plant.model.derivative), with the film-to-gas
  conductances held;
* every ``membrane.thermal_step_s``: the film panels (plant.membrane), then the
  conductances for the next interval;
* every ``sun.update_step_s``: the solar position (plant.environment); the fluxes
  of eq 16-19 are re-evaluated at each thermal step for the current altitude.
Thermal and sun updates are scheduled on simulated time, so halving the fast
step leaves them unchanged (the convergence test relies on this).
TrueState is built only when ``state`` is read.
"""
from __future__ import annotations

import logging
import math
from datetime import timedelta
from typing import Callable, Tuple

import numpy as np

from plant import gas, membrane as mem, sensors as sens
from plant.environment import Environment, environment_for_scenario
from plant.integrate import heun_stepper
from plant.model import FastInput, FastOutput, FastParams, FastState, output_values, rates
from plant.scenario import Scenario
from plant.state import ActuatorInput, PlantDisturbance, SensorFrame, TrueState
from plant import sun as sunmod
from plant.sun import SIGMA_WM2K4

log = logging.getLogger(__name__)

MAX_FAST_STEP_S = 0.25  # larger requested steps are split
#: Below this dP the hull of fixed volume (eq 31) would in truth have collapsed (the firmware's
#: plausible dP range starts at -2000 Pa too).
COLLAPSED_DP_PA = -2000.0
_heun = heun_stepper(len(FastState._fields))


class Plant:
    def __init__(self, scenario: Scenario, seed: int = 0, environment: Environment | None = None):
        sc = scenario
        self.scenario = sc
        self._rng = np.random.default_rng(seed)
        self.environment = env = environment or environment_for_scenario(sc)
        ht = sc.heat_transfer
        self._membrane = mem.build_membrane(
            mem.HullGeometry(sc.hull.b_m, sc.hull.a1_m, sc.hull.a2_m), sc.membrane.rows, sc.membrane.cols,
            sc.film.areal_density_kgm2, sc.film.specific_heat_jkgk, sc.film.solar_absorptivity,
            sc.film.emissivity_outer, sc.film.emissivity_inner, ht.outer_natural, ht.outer_forced,
            inner_natural=ht.inner_natural, outer_air_cp_jkgk=ht.outer_air_cp_jkgk,
            outer_air_r_jkgk=ht.outer_air_r_jkgk, emission_as_printed=sc.model.variant == "as_printed")
        g = sc.gas
        self._p = FastParams(
            atmosphere=_last_value_cached(env.atmosphere),
            volume_m3=sc.volume_m3, ref_area_m2=sc.volume_m3 ** (2.0 / 3.0),
            length_m=sc.hull.length_m, m_s_kg=sc.masses.structure_kg,
            r_air=g.r_air_jkgk, r_he=g.r_he_jkgk, cp_air=g.cp_air_jkgk, cp_he=g.cp_he_jkgk,
            valve_area_m2=sc.valve.area_m2, valve_cd=sc.valve.flow_coefficient,
            g_mps2=sc.dynamics.gravity_mps2, m_air_floor_kg=1e-3 * sc.air_initial_kg,
            m_he_floor_kg=1e-3 * sc.helium_kg, ground_m=sc.site.altitude_m,
            as_printed=sc.model.variant == "as_printed")
        t_atm0 = sc.initial_t_atm_k
        t_gas = t_atm0 + sc.initial.gas_superheat_k
        self._t = 0.0
        # The fast state and input are kept as plain tuples in FastState / FastInput field order: CPython
        # unpacks an exact tuple several times faster than a NamedTuple, and the hot path unpacks them
        # three times a step. fast_state / fast_input give them named.
        self._x = (sc.site.altitude_m, sc.initial.climb_mps, sc.air_initial_kg, t_gas, t_gas, sc.helium_kg)
        self._film = np.full(self._membrane.mesh.count, t_atm0 + sc.initial.film_superheat_k)
        self._film_stats = self._film_summary()
        self._map_binning: dict = {}
        self._ideal_sensors = sens.all_ideal(sc.sensors)
        self._valve = 0.0
        self._thrust_min_n, self._thrust_max_n = sc.thrust.min_n, sc.thrust.max_n
        self._thrust = min(max(0.0, sc.thrust.min_n), sc.thrust.max_n)
        self._disturbance = PlantDisturbance()
        self._sun_el = 0.0
        self._cos_direct = np.zeros(self._membrane.mesh.count)
        self._next_sun_t = 0.0
        self._n_sun = 0
        self._update_sun()
        self._last_thermal_t = 0.0
        self._next_thermal_t = sc.membrane.thermal_step_s
        self._acc_dt = self._acc_ta = self._acc_th = 0.0
        self._n_fast = 0
        self._n_thermal = 0
        self._update_coupling()
        self._warned_empty = False
        self._warned_collapsed = False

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

    @property
    def fast_state(self) -> FastState:
        """x of the fast model: h, v, m_air, T_air, T_He, m_He."""
        return FastState._make(self._x)

    @property
    def fast_input(self) -> FastInput:
        """u of the fast model as held now: actuators, film-to-gas conductances, hull leaks."""
        return FastInput._make(self._u)

    @property
    def outputs(self) -> FastOutput:
        """y of the fast model now (atmosphere, pressures, volumes, flows, forces)."""
        return FastOutput._make(self._output_values())

    @property
    def disturbance(self) -> PlantDisturbance:
        return self._disturbance

    def set_disturbance(self, disturbance: PlantDisturbance) -> None:
        """Hold gas losses through the hull (helium, ballonet air) from now on; PlantDisturbance() ends them."""
        if not isinstance(disturbance, PlantDisturbance):
            raise TypeError(f"disturbance must be a PlantDisturbance, got {type(disturbance).__name__}")
        self._disturbance = disturbance
        self._hold_input()

    def step(self, dt_s: float, actuators: ActuatorInput) -> None:
        """Advance the true state by dt_s with the actuators held (zero-order hold)."""
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
        f = actuators.valve_opening
        valve = f if 0.0 < f <= 1.0 else (1.0 if f > 1.0 else 0.0)  # clipped to [0, 1]; NaN -> closed
        f, lo, hi = actuators.thrust_n, self._thrust_min_n, self._thrust_max_n
        thrust = f if lo < f <= hi else (hi if f > hi else lo)  # clipped to the scenario's range; NaN -> min
        if valve != self._valve or thrust != self._thrust:
            self._valve, self._thrust = valve, thrust
            self._u = (valve, thrust) + self._u_held
        if dt_s <= MAX_FAST_STEP_S:
            self._fast_step(dt_s)
            return
        n_sub = int(math.ceil(dt_s / MAX_FAST_STEP_S - 1e-9))
        for _ in range(n_sub):
            self._fast_step(dt_s / n_sub)

    def sensors(self) -> SensorFrame:
        p_atm, t_atm, _, _, dp, v_air, _, _, _, _, _, accel = self._output_values()
        h, v, _, t_air, t_he, _ = self._x
        fmin, fmean, fmax = self._film_stats
        values = (p_atm, dp, t_air, t_he, t_atm, h, v, accel, v_air, fmin, fmean, fmax)
        if self._ideal_sensors:
            return sens.frame((self._t,) + values)
        return sens.measure_values(self._t, values, self.scenario.sensors, self._rng)

    @property
    def state(self) -> TrueState:
        y = self.outputs
        h, v, m_air, t_air, t_he, m_he = self._x
        sc = self.scenario
        return TrueState(
            time_s=self._t, altitude_m=h, climb_mps=v, accel_mps2=y.accel_mps2,
            mass_kg=m_air + m_he + sc.masses.structure_kg, m_air_kg=m_air, m_air_rate_kgps=y.m_air_rate_kgps,
            m_he_kg=m_he, p_in_pa=y.p_in_pa, p_atm_pa=y.p_atm_pa, dp_pa=y.dp_pa, t_air_k=t_air,
            t_he_k=t_he, t_atm_k=y.t_atm_k, rho_atm_kgm3=y.rho_atm_kgm3, v_air_m3=y.v_air_m3, v_he_m3=y.v_he_m3,
            ballonet_empty=gas.ballonet_empty(y.v_air_m3, sc.volume_m3), film_t_min_k=self._film_stats[0],
            film_t_mean_k=self._film_stats[1], film_t_max_k=self._film_stats[2],
            buoyancy_n=y.buoyancy_n, drag_n=y.drag_n, thrust_n=self._thrust, valve_opening=self._valve,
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
    def _hold_input(self) -> None:
        """Rebuild the held fast input from its parts: actuators, conductances, disturbance."""
        c, d = self._coupling, self._disturbance
        self._u_held = (c.ua_air_wk, c.uat_air_w, c.ua_he_wk, c.uat_he_w, c.ua_dia_wk, d.he_leak_kgps,
                        d.air_leak_kgps)
        self._u = (self._valve, self._thrust) + self._u_held

    def _output_values(self) -> tuple:
        return output_values(self._t, self._x, self._u, self._p)

    def _fast_step(self, dt: float) -> None:
        x = self._x
        t = self._t
        x1 = self._x = _heun(rates, t, x, self._u, self._p, dt)
        if x1[0] < self._p.ground_m:  # touched down: the field stops the hull
            x1 = self._x = (self._p.ground_m, 0.0) + x1[2:]
        # Trapezoidal time-average of the gas temperatures for the film's inside terms.
        h = 0.5 * dt
        self._acc_dt += dt
        self._acc_ta += h * (x[3] + x1[3])
        self._acc_th += h * (x[4] + x1[4])
        t = self._t = t + dt
        self._n_fast += 1
        if t >= self._next_sun_t - 1e-9:
            self._update_sun()
        if t >= self._next_thermal_t - 1e-9:
            self._update_thermal()

    def _update_sun(self) -> None:
        sc = self.scenario
        pos = self.environment.sun_position(self._t)
        self._sun_el = pos.elevation_deg
        body = mem.sun_body_vector(sunmod.sun_vector_enu(pos), sc.hull.heading_deg)
        self._cos_direct = mem.direct_cosines(self._membrane, body)
        self._next_sun_t += sc.sun.update_step_s
        self._n_sun += 1

    def _update_thermal(self) -> None:
        sc = self.scenario
        dt_th = self._t - self._last_thermal_t
        t_air_mean = self._acc_ta / self._acc_dt
        t_he_mean = self._acc_th / self._acc_dt
        y = self.outputs
        env = self.environment
        q_sun = mem.solar_absorbed_wm2(self._membrane, self._cos_direct, env.solar_fluxes(self._sun_el, y.p_atm_pa))
        h, v = self._x[0], self._x[1]
        wind = env.wind(h, self._t)
        speed = abs(v - wind.up_mps) + wind.horizontal_mps + sc.heat_transfer.wind_speed_mps  # air over the hull
        n_sub = self._film_substeps(dt_th)
        for _ in range(n_sub):
            inside, outside, lam = mem.film_rates(self._membrane, self._film, self._coupling, t_air_mean,
                                                  t_he_mean, y.t_atm_k, y.p_atm_pa, speed, q_sun)
            self._film = mem.advance_film(self._film, inside, outside, lam, dt_th / n_sub,
                                          self._membrane.heat_capacity_jm2k)
        self._film_stats = self._film_summary()  # the film changes only here: sensors() reads the cache
        self._update_coupling()
        self._acc_dt = self._acc_ta = self._acc_th = 0.0
        self._last_thermal_t = self._t
        self._next_thermal_t = self._t + sc.membrane.thermal_step_s
        self._n_thermal += 1
        if gas.ballonet_empty(y.v_air_m3, sc.volume_m3) and not self._warned_empty:
            self._warned_empty = True
            log.warning("ballonet empty at t=%.1f s, h=%.0f m (V_air=%.3f m3): dP can no longer be held by "
                        "exhausting", self._t, h, y.v_air_m3)
        if y.dp_pa < COLLAPSED_DP_PA and not self._warned_collapsed:
            self._warned_collapsed = True  # e.g. a large hull leak: the figures stay finite but not physical
            log.warning("envelope collapsed at t=%.1f s, h=%.0f m (dP %.0f Pa): the rigid-volume hull model no "
                        "longer holds", self._t, h, y.dp_pa)

    def _update_coupling(self) -> None:
        g = self.scenario.gas
        x = self.fast_state
        p_in = gas.internal_pressure_pa(x.m_air_kg, x.t_air_k, x.m_he_kg, x.t_he_k, self.scenario.volume_m3, g)
        v_air = gas.air_volume_m3(x.m_air_kg, x.t_air_k, p_in, g)
        self._coupling = mem.inner_coupling(self._membrane, self._film, x.t_air_k, x.t_he_k, p_in, v_air,
                                            g.r_air_jkgk, g.cp_air_jkgk, g.r_he_jkgk, g.cp_he_jkgk)
        self._hold_input()

    def _film_substeps(self, dt_th: float) -> int:
        """Sub-steps keeping the explicit inside terms stable: dt * (k_in + 4 eps1 sigma T^3) / C <= 0.5."""
        m = self._membrane
        c = self._coupling
        k_in = float(np.max(c.g_air_wm2k + c.g_he_wm2k))
        t_max = float(self._film.max())
        lam = (k_in + 4.0 * m.emissivity_inner * SIGMA_WM2K4 * t_max ** 3) / m.heat_capacity_jm2k
        return max(1, int(math.ceil(dt_th * lam / 0.5)))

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


def _last_value_cached(air: Callable[[float], Tuple[float, float, float]]) -> Callable[[float], Tuple[float, float, float]]:
    """``air`` remembering its last altitude: the outputs at a new state and the next step's first rates
    evaluation ask for the same altitude (one atmosphere evaluation a frame saved, same values)."""
    last_h, last = math.nan, None

    def cached(altitude_m: float) -> Tuple[float, float, float]:
        nonlocal last_h, last
        if altitude_m == last_h:
            return last
        last = air(altitude_m)
        last_h = altitude_m
        return last

    return cached
