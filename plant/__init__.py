"""airship-sitl plant: coupled stratospheric-airship ascent physics (paper + corrections, docs/model.md#errata)."""
from plant.plant import Plant
from plant.scenario import (DEFAULT_SCENARIO_PATH, PAPER_SCENARIO_PATH, Scenario, ScenarioError,
                            load_scenario)
from plant.state import ActuatorInput, PlantDisturbance, SensorFrame, TrueState

__all__ = ["Plant", "ActuatorInput", "PlantDisturbance", "TrueState", "SensorFrame", "Scenario", "load_scenario",
           "ScenarioError", "DEFAULT_SCENARIO_PATH", "PAPER_SCENARIO_PATH"]
