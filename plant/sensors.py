"""Sensors: what the onboard computer measures, with composable error steps.

Each channel passes true value -> bias -> noise -> quantisation, each a separate
pure function; all are identities for the ideal default.  Noise is drawn from
the numpy Generator the Plant builds from its seed, so runs are reproducible.
"""
from __future__ import annotations

from typing import Dict, Mapping

import numpy as np

from plant.scenario import SensorSpec
from plant.state import SENSOR_NAMES, SensorFrame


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
    out = {"time_s": time_s}
    for name in SENSOR_NAMES:
        spec = specs.get(name)
        out[name] = truth[name] if spec is None or spec.ideal else measure_channel(truth[name], spec, rng)
    return SensorFrame(**out)
