"""A horizontal wind profile from a program: run_flight(wind_profile=...) reaches the plant's environment."""

import math

import pytest

from firmware_sim.app import SitlError
from firmware_sim.flight import run_flight
from plant.environment import Wind


def _flight(**kw):
    return run_flight(None, max_sim_s=900.0, until_done=False, track_period_s=10.0, **kw)


def test_a_wind_cools_the_gases_and_a_calm_profile_changes_nothing():
    calm = _flight()
    also_calm = _flight(wind_profile=lambda h, t: Wind())
    windy = _flight(wind_profile=lambda h, t: Wind(east_mps=8.0, north_mps=6.0))  # 10 m/s over the hull
    assert also_calm.track.t_he_k == calm.track.t_he_k  # the profile is asked, and a calm one is the default
    assert not windy.plant_lost and windy.track.time_s == calm.track.time_s
    # forced convection takes the sun's heat off the film: the gases run cooler than in calm air
    assert windy.gas_superheat_max_k < calm.gas_superheat_max_k - 0.5


def test_the_profile_sees_altitude_and_time():
    seen = []

    def profile(altitude_m, time_s):
        seen.append((altitude_m, time_s))
        return Wind(east_mps=min(altitude_m / 100.0, 20.0))

    s = _flight(wind_profile=profile)
    assert not s.plant_lost and len(seen) > 100
    times = [t for _, t in seen]
    assert times == sorted(times) and times[-1] > 800.0 and max(h for h, _ in seen) > 100.0


@pytest.mark.parametrize("bad, why", [(lambda h, t: Wind(east_mps=math.nan), "not finite"),
                                      (lambda h, t: 5.0, "not a Wind"),
                                      (lambda h, t: 1 / 0, "ZeroDivisionError")])
def test_a_broken_profile_loses_the_plant_with_the_reason(bad, why):
    s = _flight(wind_profile=bad)
    assert s.plant_lost and why in s.plant_lost_reason and "\n" not in s.plant_lost_reason


def test_a_profile_that_is_not_a_function_is_refused_in_one_line():
    with pytest.raises(SitlError, match="wind_profile 5: expected a function"):
        run_flight(None, wind_profile=5)
