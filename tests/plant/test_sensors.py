"""Sensor error steps: bias, noise, quantisation, composable and seeded."""
import numpy as np
import pytest

from plant.scenario import SensorSpec
from plant.sensors import add_bias, add_noise, frame, measure, measure_channel, measure_values, quantise
from plant.state import SENSOR_NAMES, SensorFrame


def test_steps_are_identities_when_ideal():
    """An ideal spec leaves the value untouched and draws nothing."""
    spec = SensorSpec()
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert measure_channel(123.456, spec, rng) == 123.456
    assert rng.bit_generator.state == state


def test_each_step_alone():
    """Bias adds, quantisation rounds to the step, noise has the requested std."""
    assert add_bias(1.0, SensorSpec(bias=0.25)) == 1.25
    assert quantise(1.26, SensorSpec(quantum=0.5)) == 1.5
    rng = np.random.default_rng(1)
    draws = np.array([add_noise(0.0, SensorSpec(noise_std=2.0), rng) for _ in range(20_000)])
    assert draws.std() == pytest.approx(2.0, rel=0.03) and abs(draws.mean()) < 0.05


def test_composition_order_bias_noise_quantise():
    """Value -> bias -> noise -> quantisation."""
    spec = SensorSpec(noise_std=0.0, bias=0.3, quantum=1.0)
    assert measure_channel(0.3, spec, np.random.default_rng(0)) == 1.0  # round(0.6)


def test_measure_builds_a_frame_with_every_channel():
    """Every SensorFrame channel is present; same seed, same frame."""
    truth = {name: float(i) for i, name in enumerate(SENSOR_NAMES)}
    specs = {"dp_pa": SensorSpec(noise_std=1.0)}
    a = measure(1.0, truth, specs, np.random.default_rng(5))
    b = measure(1.0, truth, specs, np.random.default_rng(5))
    assert a == b and a.time_s == 1.0 and a.p_atm_pa == truth["p_atm_pa"]
    assert a.dp_pa != truth["dp_pa"]


def test_fast_frame_paths_equal_the_dataclass():
    """The plant's per-frame fast paths build the same frame (and the same draws)."""
    values = tuple(float(i) + 0.5 for i in range(len(SENSOR_NAMES) + 1))
    f = frame(values)
    assert f == SensorFrame(*values) and hash(f) == hash(SensorFrame(*values)) and f.as_dict()["dp_pa"] == 2.5
    specs = {"dp_pa": SensorSpec(noise_std=1.0), "t_air_k": SensorSpec(bias=0.5, quantum=0.25)}
    truth = dict(zip(SENSOR_NAMES, values[1:]))
    assert measure_values(3.0, values[1:], specs, np.random.default_rng(9)) == measure(
        3.0, truth, specs, np.random.default_rng(9))
