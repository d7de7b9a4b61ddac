"""ALT_MISMATCH from the climb rates: a stuck or biased GPS climb, a stuck or drifting GPS altitude and a
drifting barometer each make the three measurements of one climb disagree over PLS_CLIMB_WIN_S, while
the nominal flights (ideal sensors, the paper's non-standard atmosphere) never raise it."""

from dataclasses import replace

import pytest

from firmware_sim.alarms import ALT_MISMATCH
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.climb_check import ClimbCheck
from plant import load_scenario
from plant.faults import parse_faults

AT_S = 300.0  # ASCENT, climbing at 0.5 m/s


def _fly(fault, sim_s=AT_S + 60.0):
    sc = replace(load_scenario(), faults=parse_faults([{"at_s": AT_S, **fault}]))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=sim_s, until_done=False, param_file=None))
    r = sitl.run()
    return r, [(t, text) for t, _, text in r.events]


@pytest.mark.parametrize("fault, within_s", [
    ({"target": "gps_climb_mps", "kind": "bias", "magnitude": 0.5}, 31.0),
    # stuck at 0.45 m/s: the FCS, chasing its rising reference, climbs ever faster than the GPS says
    ({"target": "gps_climb_mps", "kind": "stuck"}, 200.0),
    ({"target": "gps_altitude_m", "kind": "stuck"}, 31.0),
    ({"target": "gps_altitude_m", "kind": "drift", "magnitude": 1.0}, 31.0),
    ({"target": "p_atm_pa", "kind": "drift", "magnitude": -10.0}, 31.0),  # reads 0.9 m/s more climb
], ids=lambda f: f"{f['target']}-{f['kind']}" if isinstance(f, dict) else "")
def test_a_gps_or_barometer_fault_the_level_check_misses_is_found(fault, within_s):
    r, events = _fly(fault, sim_s=AT_S + within_s + 5.0)
    assert r.alarms_ever & ALT_MISMATCH, events[-5:]
    t = next(t for t, text in events if "ALARM" in text and "alt mismatch" in text)
    assert AT_S < t <= AT_S + within_s  # a whole PLS_CLIMB_WIN_S (30 s) of disagreement at the least


def test_the_unfaulted_flight_raises_nothing():
    r, events = _fly({"target": "gps_climb_mps", "kind": "bias", "magnitude": 0.0})
    assert not r.alarms_ever & ALT_MISMATCH


def _feed(check, seconds, rate_gps, rate_climb, rate_baro, t0=0.0, dt=0.5):
    bad = []
    for k in range(int(seconds / dt) + 1):
        t = t0 + k * dt
        bad.append(check.update(t, 100.0 + rate_gps * t, rate_climb, 50.0 + rate_baro * t, True))
    return bad


def test_agreeing_rates_pass_and_a_scaled_barometer_is_allowed():
    assert not any(_feed(ClimbCheck(), 120, 0.5, 0.5, 0.5))
    assert not any(_feed(ClimbCheck(), 120, 8.6, 8.6, 8.6 * 1.17))  # the paper's atmosphere at 8.6 m/s


def test_a_disagreement_needs_a_whole_window_and_an_untrusted_sample_restarts_it():
    c = ClimbCheck()
    bad = _feed(c, 60, 0.5, 0.8, 0.5)
    assert not any(bad[:60]) and all(bad[60:])  # the first full window is at 30 s
    assert c.update(60.5, 130.25, 0.8, 80.25, False) is False
    assert not any(_feed(c, 29, 0.5, 0.8, 0.5, t0=61.0))  # a new window: not full yet


def test_gps_noise_needs_the_margin_the_parameter_describes():
    """PLS_CLIMB_ERR's description: 1 m of GPS altitude noise wants at least 0.25 m/s (at 30 s); the ideal-sensor
    default then raises false alarms, the described value none."""
    from firmware_sim.flight import run_flight
    from plant.overrides import with_overrides

    noisy = with_overrides(load_scenario(), {"sensors.gps_altitude_m.noise_std": 1.0})
    assert run_flight(noisy, None, 2, max_sim_s=1800).alarms_ever & ALT_MISMATCH
    assert not run_flight(noisy, {"PLS_CLIMB_ERR": 0.25}, 2, max_sim_s=1800).alarms_ever & ALT_MISMATCH
