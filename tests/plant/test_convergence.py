"""Convergence of the multi-rate integration.

Halving the fast step must change the altitude at 8 h by < 1 m and dP by < 0.5 Pa.
Thermal and sun sub-rates are scheduled on simulated time, so they are the same
for both step sizes.  The actuators follow helpers.scripted_actuators.
"""
import pytest

from plant_helpers import coarse, run_reference, run_schedule
from plant import load_scenario


def _pair(duration_s, rows, cols):
    sc = coarse(load_scenario(), rows, cols)
    return run_schedule(sc, 0.1, duration_s).state, run_schedule(sc, 0.05, duration_s).state


def test_halving_step_converges_short_horizon():
    """1 h, 8x12 grid: altitude within 1 m, dP within 0.5 Pa when dt is halved."""
    a, b = _pair(3600.0, 8, 12)
    assert a.altitude_m > 2000.0  # really climbing
    assert abs(a.altitude_m - b.altitude_m) < 1.0
    assert abs(a.dp_pa - b.dp_pa) < 0.5
    assert abs(a.t_he_k - b.t_he_k) < 0.01


@pytest.mark.slow
def test_halving_step_converges_8h_full_grid():
    """8 h, 24x48 grid, 0.1 s vs 0.05 s: altitude within 1 m, dP within 0.5 Pa."""
    a, b = _pair(8 * 3600.0, 24, 48)
    assert abs(a.altitude_m - b.altitude_m) < 1.0
    assert abs(a.dp_pa - b.dp_pa) < 0.5


def _closed_pair(duration_s, rows, cols):
    sc = coarse(load_scenario(), rows, cols)
    return run_reference(sc, 0.1, duration_s).state, run_reference(sc, 0.05, duration_s).state


def test_halving_step_converges_closed_loop_short():
    """Same check along a controlled ascent (controller at 0.5 s, ZOH), 1 h, 8x12 grid."""
    a, b = _closed_pair(3600.0, 8, 12)
    assert abs(a.altitude_m - b.altitude_m) < 1.0
    assert abs(a.dp_pa - b.dp_pa) < 0.5


@pytest.mark.slow
def test_halving_step_converges_closed_loop_8h():
    """8 h controlled ascent to 20 km, 12x24 grid: altitude < 1 m, dP < 0.5 Pa when dt is halved."""
    a, b = _closed_pair(8 * 3600.0, 12, 24)
    assert a.altitude_m > 19_000.0
    assert abs(a.altitude_m - b.altitude_m) < 1.0
    assert abs(a.dp_pa - b.dp_pa) < 0.5
