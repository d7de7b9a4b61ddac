"""The GCS tests' scripted vehicle speaks the real vehicle's contract: its phases and parameter names."""

from fake_vehicle import ARMED, ASCENT, DECEL, HOLD, IDLE, PARAMS

from firmware_sim.params import default_table
from mavlink_dialect.contract import Phase


def test_phases_are_the_dialects():
    assert (IDLE, ARMED, ASCENT, DECEL, HOLD) == (Phase.IDLE, Phase.ARMED, Phase.ASCENT, Phase.DECELERATION,
                                                   Phase.HOLD)


def test_parameters_exist_on_the_vehicle_with_plausible_values():
    real = default_table()
    for name, (value, _type, lo, hi) in PARAMS.items():
        d = real.definition(name)  # KeyError: the double invented a parameter
        assert d.min <= value <= d.max and lo <= value <= hi, name
