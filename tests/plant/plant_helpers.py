"""Shared helpers for the plant tests (issue #2)."""
from __future__ import annotations

import dataclasses
import math

from plant import ActuatorInput, Plant, load_scenario
from plant.scenario import Scenario, air_mass_eq10_kg


def coarse(sc: Scenario, rows: int = 8, cols: int = 12, **membrane) -> Scenario:
    """Same scenario on a coarser membrane grid (fast tests)."""
    return dataclasses.replace(sc, membrane=dataclasses.replace(sc.membrane, rows=rows, cols=cols, **membrane))


def with_helium(sc: Scenario, helium_kg: float) -> Scenario:
    a0 = air_mass_eq10_kg(helium_kg, sc.volume_m3, sc.initial.p_atm_pa, sc.initial.dp_pa,
                          sc.initial.t_atm_k + sc.initial.gas_superheat_k, sc.gas)
    masses = dataclasses.replace(sc.masses, helium_kg=helium_kg, air_initial_kg=a0)
    return dataclasses.replace(sc, helium_kg=helium_kg, air_initial_kg=a0, masses=masses)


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
