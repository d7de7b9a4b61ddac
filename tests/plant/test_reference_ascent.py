"""The default scenario flown by an ideal reference controller.

Not the firmware: a true-state feedback stand-in (plant_helpers.ReferenceController)
that shows the plant's default configuration is feasible: 20 km within 8 h, dP
held in 340-420 Pa, climb-rate error small, B < 0 throughout, ballonet never empty.
"""
from plant_helpers import ReferenceController, coarse
from plant import Plant, load_scenario


def test_default_scenario_reference_ascent():
    """Ideal reference control reaches 20 km in < 8 h, dP in band, B < 0, ballonet not empty."""
    p = Plant(coarse(load_scenario(), 8, 12))
    ctl = ReferenceController()
    worst_b, dp_lo, dp_hi, ev_max = -1e9, 1e9, -1e9, 0.0
    while p.time_s < 8 * 3600.0:
        s = p.state
        p.step(ctl.period_s, ctl(s))
        worst_b = max(worst_b, s.buoyancy_n)
        assert not s.ballonet_empty
        if s.time_s > 900.0:
            dp_lo, dp_hi = min(dp_lo, s.dp_pa), max(dp_hi, s.dp_pa)
            ev_max = max(ev_max, abs(s.climb_mps - ctl.last_v_ref))
        if s.altitude_m > 19_950.0 and abs(s.climb_mps) < 0.1:
            break
    assert p.state.altitude_m > 19_900.0 and p.time_s < 8 * 3600.0
    assert worst_b < -10.0
    assert 340.0 <= dp_lo and dp_hi <= 420.0
    assert ev_max < 0.1
