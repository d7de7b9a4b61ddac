"""run_flight on bad or extreme input: a lost plant is reported, Scenario objects are validated like files,
track_period_s / plant_dt_s / params are refused with one line, and loop_overruns counts control ticks only."""

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

from firmware_sim.alarms import SENSOR_TIMEOUT
from firmware_sim.app import Sitl, SitlConfig, SitlError
from firmware_sim.flight import Summary, run_flight
from firmware_sim.scheduler import Scheduler
from plant import PAPER_SCENARIO_PATH, ScenarioError, load_scenario
from plant.overrides import with_overrides
from plant.scenario import check_scenario

S = load_scenario(None)


def _one_line(exc) -> str:
    text = str(exc.value)
    assert text and "\n" not in text
    return text


# ----------------------------------------------------------------- a lost plant is no normal flight
def test_summary_has_plant_lost_and_a_normal_flight_is_not_lost():
    assert {"plant_lost", "plant_lost_reason"} <= {f.name for f in dataclasses.fields(Summary)}
    s = run_flight(None, None, 0, max_sim_s=30)
    assert s.plant_lost is False and s.plant_lost_reason is None


def test_a_plant_whose_simulation_raises_is_reported_lost(monkeypatch):
    from plant.plant import Plant

    step = Plant.step

    def failing(self, dt_s, act):
        if self.state.time_s >= 30.0:
            raise ZeroDivisionError("float division by zero")
        return step(self, dt_s, act)

    monkeypatch.setattr(Plant, "step", failing)
    s = run_flight(None, None, 0, max_sim_s=600)
    assert s.plant_lost and 29.0 <= s.sim_s <= 31.0
    assert s.plant_lost_reason.startswith("plant failed at t=") and "ZeroDivisionError" in s.plant_lost_reason


def _hil_loss(**entry):
    return with_overrides(S, {"faults": [{"target": "hil", "kind": "loss", "magnitude": 1.0, "at_s": 5.0, **entry}]})


@pytest.mark.timeout(120)  # without the fix, max_sim_s=None spun for ever
@pytest.mark.parametrize("action, phase", [(0, "ASCENT"), (1, "HOLD"), (2, "ABORT")])
def test_permanent_hil_loss_in_process_times_out_the_sensors_and_loses_the_plant(action, phase):
    s = run_flight(_hil_loss(), {"FS_SENS_ACTION": action}, 0, max_sim_s=None)
    assert s.alarms_ever & SENSOR_TIMEOUT  # stale after SENS_TIMEOUT_S of the plant's sim time
    assert s.phase == phase  # the failsafe acts as configured
    assert s.plant_lost and "no sensor frames" in s.plant_lost_reason
    assert 4.0 <= s.sim_s <= 5.0  # the firmware's clock: the last frame it had


def test_hil_loss_within_the_time_limit_is_judged_up_to_the_limit_only():
    # frames lost from 5 s, the flight ends at 12 s: 7 s of silence, stale (> 2 s) but not lost (< 10 s)
    s = run_flight(_hil_loss(), {"FS_SENS_ACTION": 0}, 0, max_sim_s=12)
    assert s.alarms_ever & SENSOR_TIMEOUT and not s.plant_lost


def test_a_hil_loss_shorter_than_hil_timeout_s_flies_on():
    sc = _hil_loss(duration_s=120.0)
    s = run_flight(sc, {"FS_SENS_ACTION": 0}, 0, max_sim_s=400, until_done=False, hil_timeout_s=300.0)
    assert not s.plant_lost and s.alarms_ever & SENSOR_TIMEOUT and s.sim_s >= 399.0
    lost = run_flight(sc, {"FS_SENS_ACTION": 0}, 0, max_sim_s=400, until_done=False)  # hil_timeout_s 10 s
    assert lost.plant_lost and lost.sim_s < 6.0


# ----------------------------------------------------------------- Scenario objects validated like files
BAD_SCENARIOS = {
    "hull.b_m": replace(S, hull=replace(S.hull, b_m=-5.0)),
    "dynamics.gravity_mps2": replace(S, dynamics=replace(S.dynamics, gravity_mps2=0.0)),
    "model.variant": replace(S, model=replace(S.model, variant="bogus")),
    "membrane.thermal_step_s": replace(S, membrane=replace(S.membrane, thermal_step_s=0.0)),
    "site.launch_time": replace(S, site=replace(S.site, launch_time=S.site.launch_time.replace(tzinfo=None))),
    "site.latitude_deg": replace(S, site=replace(S.site, latitude_deg=200.0)),
    "atmosphere.model": replace(S, atmosphere=replace(S.atmosphere, model="bogus")),
    "sensors.dp_pa": replace(S, sensors={"dp_pa": 3}),
    "faults[0]": replace(S, faults=("junk",)),
    "membrane.rows": replace(S, membrane=replace(S.membrane, rows=0)),
    "hull.b_m = '10'": replace(S, hull=replace(S.hull, b_m="10")),
    "gas.r_he_jkgk": replace(S, gas=replace(S.gas, r_he_jkgk=0.0)),
    "gas.cp_he_jkgk": replace(S, gas=replace(S.gas, cp_he_jkgk=0.0)),
    "hull = None": replace(S, hull=None),
    "masses.helium_kg": replace(S, masses=replace(S.masses, helium_kg=1e3)),  # a derived-value check (eq 10)
}


@pytest.mark.parametrize("key", list(BAD_SCENARIOS))
def test_a_bad_scenario_object_is_refused_with_the_loaders_one_line(key):
    bad = BAD_SCENARIOS[key]
    with pytest.raises(ScenarioError) as exc:
        check_scenario(bad)
    assert key in _one_line(exc)
    with pytest.raises(SitlError) as exc:
        run_flight(bad, None, 0, max_sim_s=10)
    assert key in _one_line(exc) and "Scenario object" in str(exc.value)
    with pytest.raises(SitlError) as exc:
        Sitl(SitlConfig(scenario=bad, max_sim_s=10))
    assert key in _one_line(exc)


@pytest.mark.parametrize("sc", [S, load_scenario(PAPER_SCENARIO_PATH), _hil_loss(duration_s=3.0),
                                with_overrides(S, {"masses.helium_kg": 4.4, "sensors.dp_pa.noise_std": 0.5})])
def test_a_valid_scenario_object_passes_unchanged(sc):
    assert check_scenario(sc) == sc


def test_numpy_scalars_in_a_scenario_are_the_numbers_they_stand_for():
    """A program that draws values with NumPy may put np.float32/np.int64 into a Scenario; np.bool_ stays refused."""
    drawn = replace(S, valve=replace(S.valve, diameter_m=np.float32(0.25)),
                    membrane=replace(S.membrane, rows=np.int64(8)))
    sc = check_scenario(drawn)
    assert sc.valve.diameter_m == float(np.float32(0.25)) and type(sc.valve.diameter_m) is float
    assert sc.membrane.rows == 8 and type(sc.membrane.rows) is int
    assert with_overrides(S, {"masses.helium_kg": np.float64(4.4)}).masses.helium_kg == 4.4
    with pytest.raises(ScenarioError) as exc:
        check_scenario(replace(S, valve=replace(S.valve, diameter_m=np.bool_(True))))
    assert "valve.diameter_m" in _one_line(exc) and "wrong type" in str(exc.value)
    with pytest.raises(ScenarioError):
        check_scenario(replace(S, membrane=replace(S.membrane, rows=np.float64(8.0))))  # an int key wants an integer


# ----------------------------------------------------------------- track_period_s and loop_overruns
@pytest.mark.parametrize("period", [1e-7, 0.01, 0.05, "1", None, True, float("nan"), float("inf"), -1.0])
def test_track_period_s_must_be_a_number_of_at_least_the_frame_period(period):
    with pytest.raises(SitlError) as exc:
        run_flight(None, None, 0, max_sim_s=30, track_period_s=period)
    assert "track_period_s" in _one_line(exc)


def test_a_track_at_the_plant_frame_rate_is_kept_whole():
    s = run_flight(None, None, 0, max_sim_s=3, plant_dt_s=0.01, track_period_s=0.01)
    assert len(s.track.time_s) == 301 and s.loop_overruns == 0


def test_loop_overruns_count_missed_control_ticks_only():
    sitl = Sitl(SitlConfig(max_sim_s=30, record_hz=100.0))  # records every 10 ms on 100 ms frames
    r = sitl.run()
    record = next(t for t in sitl.sched.tasks if t.name == "record")
    assert record.overruns > 0 and r.summary["loop_overruns"] == 0
    coarse = run_flight(None, None, 0, max_sim_s=30, plant_dt_s=1.0)  # 1 s frames, 10 Hz control: 9 missed a frame
    assert coarse.loop_overruns == 9 * 30


def test_a_task_period_under_one_microsecond_is_refused():
    with pytest.raises(ValueError):
        Scheduler().add("fast", 1e7, lambda t: None)
    with pytest.raises(SitlError) as exc:
        Sitl(SitlConfig(max_sim_s=1, record_hz=1e7))
    assert "record_hz" in _one_line(exc)


# ----------------------------------------------------------------- plant_dt_s and params
@pytest.mark.parametrize("dt, params", [(1.01, None), (2.5, None), (10.0, None), (0.8, {"PLS_TJUMP_S": 0.5}),
                                        (0.5, {"SENS_TIMEOUT_S": 0.4})])
def test_plant_dt_s_above_the_firmwares_timing_checks_is_refused(dt, params):
    with pytest.raises(SitlError) as exc:
        run_flight(None, params, 0, max_sim_s=10, plant_dt_s=dt)
    assert "plant_dt_s" in _one_line(exc) and "allowed up to" in str(exc.value)


def test_the_default_frame_period_is_judged_too_and_1_s_frames_fly():
    with pytest.raises(SitlError) as exc:
        run_flight(None, {"PLS_TJUMP_S": 0.05}, 0, max_sim_s=10)
    assert "plant frame period 0.1 s (default)" in _one_line(exc)
    s = run_flight(None, None, 0, max_sim_s=30, plant_dt_s=1.0)
    assert s.alarms_ever == 0 and s.phase == "ASCENT"


@pytest.mark.parametrize("params", [{"ECS_KP": "0.02"}, {"FS_DP_ACTION": True}, {"ECS_KP": None},
                                    {"ECS_KP": np.bool_(True)}])
def test_params_must_be_numbers(params):
    with pytest.raises(SitlError) as exc:
        run_flight(None, params, 0, max_sim_s=10)
    assert repr(next(iter(params))) in _one_line(exc) and "expected a number" in str(exc.value)


def test_numpy_numbers_are_numbers():
    s = run_flight(None, {"ECS_KP": np.float64(0.02), "FS_DP_ACTION": np.int64(1)}, 0, max_sim_s=10)
    assert s.sim_s == 10.0
