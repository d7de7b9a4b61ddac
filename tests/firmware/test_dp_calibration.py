"""DP_SENSOR_FAULT against a calibrated gas state: calibration errors raise nothing, faults after calibration do."""

import math

import pytest

from firmware_sim.alarms import DP_SENSOR_FAULT
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.inproc_plant import apply_overrides, load
from firmware_sim.phases import HOLD
from firmware_sim.flight import run_flight
from plant.scenario import DEFAULT_SCENARIO_PATH

FLIGHT_S = 1800.0
M_HE_KG = 4.4  # the default scenario's fill; the firmware keeps it while the flown fill differs


def test_default_fill_is_the_nominal_constant():
    assert load(DEFAULT_SCENARIO_PATH).masses.helium_kg == M_HE_KG


@pytest.mark.parametrize("overrides", [{"masses.helium_kg": M_HE_KG * 1.01}, {"masses.helium_kg": M_HE_KG * 0.99},
                                       {"sensors.t_he_k.bias": 2.0}], ids=["fill +1 %", "fill -1 %", "T_He +2 K"])
def test_calibration_error_raises_no_alarm(overrides):
    s = run_flight(overrides=overrides, vehicle_scenario=DEFAULT_SCENARIO_PATH, max_sim_s=FLIGHT_S,
                   until_done=False)
    assert s.sim_s == pytest.approx(FLIGHT_S)
    assert s.alarms_ever == 0, hex(s.alarms_ever)
    assert s.phase == "ASCENT" and not s.aborted


def _fly_with_fault(fault: dict, overrides: dict, sim_s: float):
    flown = apply_overrides(load(DEFAULT_SCENARIO_PATH), {**overrides, "faults": [fault]})
    sitl = Sitl(SitlConfig(scenario=flown, until_done=False, max_sim_s=sim_s,
                           param_overrides={"M_HE_KG": M_HE_KG}))
    plant = sitl.plant.bridge.plant
    truth: list = []
    sitl.sched.add("truth", 2.0, lambda t_us: truth.append((t_us * 1e-6, plant.state.dp_pa)))
    seen: list = []
    sitl.vehicle.add_event_listener(
        lambda sev, text: seen.append(sitl.vehicle.sim_time_s) if sitl.vehicle.alarms.flags & DP_SENSOR_FAULT
        and not seen else None)
    return sitl.run(), truth, seen


def test_drifting_dp_sensor_after_calibration_detected_and_ecs_flies_on_calibrated_gas_state():
    """With the fill 1 % below M_HE_KG the uncalibrated gas-state ΔP would read ~1 kPa high (the valve
    would vent the ballonet empty); the ECS's fallback uses the calibrated k, so the true ΔP stays in its
    band after the drifting sensor is found."""
    onset_s = 300.0
    r, truth, seen = _fly_with_fault({"target": "dp_pa", "kind": "drift", "magnitude": 0.5, "at_s": onset_s},
                                     {"masses.helium_kg": M_HE_KG * 0.99}, 600.0)
    assert r.alarms_ever & DP_SENSOR_FAULT
    assert seen and onset_s <= seen[0] <= onset_s + 60.0
    assert r.phase == HOLD
    after = [dp for t, dp in truth if t >= onset_s]
    assert after and all(math.isfinite(dp) and 300.0 <= dp <= 600.0 for dp in after), (min(after), max(after))


def test_gas_state_beyond_the_calibration_range_is_raised():
    """A gas state 15 % off what the measurements say is no fill or calibration error: k is not learned
    from it and the residual raises DP_SENSOR_FAULT (the failsafe holds)."""
    s = run_flight(overrides={"masses.helium_kg": M_HE_KG * 1.15}, vehicle_scenario=DEFAULT_SCENARIO_PATH,
                   max_sim_s=120.0, until_done=False)
    assert s.alarms_ever & DP_SENSOR_FAULT
    assert s.phase == "HOLD"


@pytest.mark.parametrize("cd", [0.45, 0.75], ids=["valve Cd 0.45", "valve Cd 0.75"])
def test_a_valve_off_its_model_is_no_fault(cd):
    """The firmware models VALVE_CD = 0.6; a plant valve venting 75-125 % of that is working, not ineffective."""
    s = run_flight(overrides={"valve.flow_coefficient": cd}, vehicle_scenario=DEFAULT_SCENARIO_PATH,
                   max_sim_s=FLIGHT_S, until_done=False)
    assert s.alarms_ever == 0, hex(s.alarms_ever)
    assert s.phase == "ASCENT" and not s.aborted


@pytest.mark.parametrize("channel, params", [
    ("t_he_k", {"PLS_DP_RES_PA": 150.0}),
    ("t_air_k", {"PLS_VLV_RES_PA": 200.0}),
])
def test_temperature_noise_needs_the_thresholds_its_parameters_describe(channel, params):
    # 0.1 K (1 sigma) of noise: the default thresholds (ideal sensors) condemn the flight; the ones the
    # descriptions of PLS_DP_RES_PA and PLS_VLV_RES_PA give for it fly clean
    from plant import load_scenario
    from plant.overrides import with_overrides

    noisy = with_overrides(load_scenario(None), {f"sensors.{channel}.noise_std": 0.1})
    default = run_flight(noisy, None, 7, max_sim_s=900)
    assert default.alarms_ever != 0 and default.phase != "ASCENT"
    widened = run_flight(noisy, params, 7, max_sim_s=900)
    assert widened.alarms_ever == 0 and widened.phase == "ASCENT"
