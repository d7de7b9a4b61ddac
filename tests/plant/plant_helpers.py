"""Shared helpers for the plant tests."""
from __future__ import annotations

import dataclasses
import math

from plant import ActuatorInput, Plant, load_scenario
from plant.scenario import Scenario


def coarse(sc: Scenario, rows: int = 8, cols: int = 12, **membrane) -> Scenario:
    """Same scenario on a coarser membrane grid (fast tests)."""
    return dataclasses.replace(sc, membrane=dataclasses.replace(sc.membrane, rows=rows, cols=cols, **membrane))


def with_helium(sc: Scenario, helium_kg: float) -> Scenario:
    """Same scenario with another m_He; m_air(0) (eq 10) follows, as a derived property."""
    return dataclasses.replace(sc, masses=dataclasses.replace(sc.masses, helium_kg=helium_kg))


def scripted_actuators(t_s: float) -> ActuatorInput:
    """A fixed open-loop schedule: piecewise-constant valve and thrust, switching on whole seconds."""
    valve = 0.12 if t_s < 1800.0 else (0.2 if t_s < 7200.0 else 0.15)
    thrust = 330.0 if t_s < 900.0 else (300.0 if t_s < 5400.0 else 260.0)
    return ActuatorInput(valve, thrust)


def run_schedule(sc: Scenario, dt_s: float, duration_s: float, seed: int = 0) -> Plant:
    plant = Plant(sc, seed=seed)
    n = int(round(duration_s / dt_s))
    for k in range(n):
        plant.step(dt_s, scripted_actuators(k * dt_s))
    return plant


def default_coarse() -> Scenario:
    return coarse(load_scenario())


def isclose(a: float, b: float, rel: float) -> bool:
    return math.isclose(a, b, rel_tol=rel)


V_R_MPS = 0.5  # paper 4.1.2
H_D_M = 2 * V_R_MPS * (2 / 0.01 - 1 / 0.02)  # deceleration displacement of eq 37 (150 m)


class ReferenceController:
    """Ideal true-state stand-in for the firmware (not the firmware): eq 34-37 references,
    eq 51 thrust with the corrected saturation (docs/model.md#eq-51) (the plant clips), a proportional valve law."""

    def __init__(self, k1: float = 0.05, k_valve: float = 0.02, period_s: float = 0.5):
        self.k1, self.k_valve, self.period_s = k1, k_valve, period_s
        self.ts1 = self.ts2 = None
        self.v_prev = 0.0

    def v_ref(self, t_s: float, h_m: float) -> float:
        """Eq 35-37; t_s1 when 7 km is reached, t_s2 at 20 km - h_d (section 4.1.3)."""
        if h_m < 7000.0 and self.ts1 is None:
            return V_R_MPS * (1 + math.exp(-0.02 * t_s) - 2 * math.exp(-0.01 * t_s))
        if self.ts1 is None:
            self.ts1 = t_s
        if h_m < 20_000.0 - H_D_M and self.ts2 is None:
            tau = t_s - self.ts1
            return V_R_MPS * (2 + math.exp(-0.01 * tau) - 2 * math.exp(-0.005 * tau))
        if self.ts2 is None:
            self.ts2 = t_s
        tau = t_s - self.ts2
        return 2 * V_R_MPS * (2 * math.exp(-0.01 * tau) - math.exp(-0.02 * tau))

    def __call__(self, s) -> ActuatorInput:
        t = s.time_s
        r_dp = 350 + 50 * math.exp(-0.05 * t) + 100 * math.exp(-0.01 * t)  # eq 34
        v_r = self.v_ref(t, s.altitude_m)
        r_dot = (v_r - self.v_prev) / self.period_s
        self.v_prev = v_r
        self.last_v_ref = v_r
        thrust = s.mass_kg * (-self.k1 * (s.climb_mps - v_r) + r_dot) - (s.buoyancy_n - s.drag_n)  # eq 51
        return ActuatorInput(min(1.0, max(0.0, self.k_valve * (s.dp_pa - r_dp))), thrust)


def run_reference(sc: Scenario, dt_s: float, duration_s: float) -> Plant:
    """Closed loop with the controller sampled every 0.5 s (zero-order hold) and the plant at dt_s."""
    plant = Plant(sc)
    ctl = ReferenceController()
    per = int(round(ctl.period_s / dt_s))
    n = int(round(duration_s / dt_s))
    act = ActuatorInput()
    for k in range(n):
        if k % per == 0:
            act = ctl(plant.state)
        plant.step(dt_s, act)
    return plant
