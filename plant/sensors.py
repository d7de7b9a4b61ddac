"""Sensors: what the onboard computer measures, with composable error steps.

Each channel passes true value -> bias -> noise -> quantisation, each a separate
pure function; all are identities for the ideal default.  Noise is drawn from
the numpy Generator the Plant builds from its seed, so runs are reproducible.

The plant calls this every frame (~275k times a flight), so there is a tuple
path (:func:`measure_values`) beside the mapping one, and an ideal fast path
(:func:`frame`) that builds the frame without the frozen dataclass's per-field
``object.__setattr__`` (4.7 -> 0.9 us).
"""
from __future__ import annotations

from typing import Dict, Mapping, Sequence

import numpy as np

from plant.scenario import SensorSpec
from plant.state import SENSOR_NAMES, SensorFrame

_FRAME_FIELDS = ("time_s",) + SENSOR_NAMES
_new = object.__new__


def add_bias(value: float, spec: SensorSpec) -> float:
    return value + spec.bias


def add_noise(value: float, spec: SensorSpec, rng: np.random.Generator) -> float:
    if spec.noise_std == 0.0:
        return value
    return value + spec.noise_std * float(rng.standard_normal())


def quantise(value: float, spec: SensorSpec) -> float:
    if spec.quantum == 0.0:
        return value
    return round(value / spec.quantum) * spec.quantum


def measure_channel(value: float, spec: SensorSpec, rng: np.random.Generator) -> float:
    return quantise(add_noise(add_bias(value, spec), spec, rng), spec)


def measure(time_s: float, truth: Mapping[str, float], specs: Dict[str, SensorSpec],
            rng: np.random.Generator) -> SensorFrame:
    """Sensor frame from true channel values; channels without a spec are ideal.

    Channels are processed in SensorFrame field order so a seed gives the same draws.
    """
    return measure_values(time_s, tuple(truth[name] for name in SENSOR_NAMES), specs, rng)


def all_ideal(specs: Dict[str, SensorSpec]) -> bool:
    """True when no channel has an error model (then :func:`frame` may replace :func:`measure_values`)."""
    return all(spec.ideal for spec in specs.values())


def measure_values(time_s: float, values: Sequence[float], specs: Dict[str, SensorSpec],
                   rng: np.random.Generator) -> SensorFrame:
    """:func:`measure` with the true values as a sequence in SENSOR_NAMES order (same draws, same frame)."""
    out = [time_s]
    for name, value in zip(SENSOR_NAMES, values):
        spec = specs.get(name)
        out.append(value if spec is None or spec.ideal else measure_channel(value, spec, rng))
    return frame(out)


def frame(values: Sequence[float]) -> SensorFrame:
    """SensorFrame from (time_s, *channels) in field order; equal to ``SensorFrame(*values)``."""
    f = _new(SensorFrame)
    d = f.__dict__
    (d["time_s"], d["p_atm_pa"], d["dp_pa"], d["t_air_k"], d["t_he_k"], d["t_atm_k"], d["gps_altitude_m"],
     d["gps_climb_mps"], d["accel_up_mps2"], d["ballonet_volume_m3"], d["film_t_min_k"], d["film_t_mean_k"],
     d["film_t_max_k"]) = values
    return f


assert _FRAME_FIELDS == ("time_s", "p_atm_pa", "dp_pa", "t_air_k", "t_he_k", "t_atm_k", "gps_altitude_m",
                         "gps_climb_mps", "accel_up_mps2", "ballonet_volume_m3", "film_t_min_k", "film_t_mean_k",
                         "film_t_max_k"), "plant.sensors.frame must follow SensorFrame's fields"
