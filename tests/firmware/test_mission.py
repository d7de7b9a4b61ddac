"""The references of paper eq 34-37 and the switching times of §4.1.3."""

import math

import pytest

from firmware_sim.mission import AscentProfile, AscentSegment, ClimbReference, DpReference

VR = 0.5


def ref(profile=None):
    return ClimbReference(profile or AscentProfile.paper(), 0.01, 0.005, 0.01)


def test_first_segment_is_eq35():
    c = ref()
    c.start(0.0)
    for t in (0.0, 10.0, 100.0, 500.0, 3000.0):
        c.update(t, 0.0)
        assert c.r == pytest.approx(VR * (1 + math.exp(-0.02 * t) - 2 * math.exp(-0.01 * t)), abs=1e-12)
        # analytic derivative
        assert c.rdot == pytest.approx(VR * (-0.02 * math.exp(-0.02 * t) + 0.02 * math.exp(-0.01 * t)), abs=1e-12)


def test_switch_at_7km_is_eq36():
    c = ref()
    c.start(0.0)
    c.update(20000.0, 6999.0)
    ts1 = 20001.0
    c.update(ts1, 7000.0)  # t_s1: the measured altitude reaches 7 km
    assert c.segment == 1 and c.reached == [0]
    for tau in (0.0, 50.0, 400.0, 2000.0):
        c.update(ts1 + tau, 8000.0)
        assert c.r == pytest.approx(VR * (2 + math.exp(-0.01 * tau) - 2 * math.exp(-0.005 * tau)), abs=1e-6)


def test_deceleration_is_eq37_and_starts_h_d_below_the_top():
    c = ref()
    c.start(0.0)
    c.update(20000.0, 7000.0)
    c.update(40000.0, 15000.0)
    assert c.r == pytest.approx(2 * VR, abs=1e-9)
    h_d = 1.5 * 2 * VR / 0.01  # integral of eq 37
    assert c.decel_distance_m() == pytest.approx(h_d) == pytest.approx(150.0)
    c.update(40001.0, 20000.0 - h_d - 1.0)
    assert not c.decelerating
    ts2 = 40002.0
    c.update(ts2, 20000.0 - h_d)
    assert c.decelerating
    for tau in (0.0, 30.0, 100.0, 600.0):
        c.update(ts2 + tau, 19900.0)
        assert c.r == pytest.approx(2 * VR * (2 * math.exp(-0.01 * tau) - math.exp(-0.02 * tau)), abs=1e-6)
    # the displacement of the deceleration is h_d
    dist, t, dt = 0.0, ts2, 0.1
    while t < ts2 + 3000:
        c.update(t, 19900.0)
        dist += c.r * dt
        t += dt
    assert dist == pytest.approx(h_d, abs=0.2)


def test_generalised_profile_and_speed_change():
    p = AscentProfile((AscentSegment(1000, 0.3), AscentSegment(2000, 0.6), AscentSegment(3000, 0.2)))
    assert p.validate(0.1, 3.0, 25000)[0]
    assert not AscentProfile((AscentSegment(2000, 0.3), AscentSegment(1000, 0.6))).validate(0.1, 3, 25000)[0]
    assert not AscentProfile((AscentSegment(2000, 5.0),)).validate(0.1, 3, 25000)[0]
    assert not AscentProfile((AscentSegment(30000, 1.0),)).validate(0.1, 3, 25000)[0]
    c = ref(p)
    c.start(0.0)
    c.update(5000.0, 500.0)
    c.set_speed(5000.0, 0.5)
    c.update(5000.0, 500.0)
    assert c.r == pytest.approx(0.3, abs=1e-6)  # continuous at the change
    c.update(9000.0, 900.0)
    assert c.r == pytest.approx(0.5, abs=1e-3)
    assert p.with_ceiling(1500).segments == (AscentSegment(1000, 0.3), AscentSegment(1500, 0.6))
    assert p.with_ceiling(5000).segments[-1] == AscentSegment(5000, 0.2)


def test_dp_reference_eq34_and_commanded_target():
    d = DpReference(350.0)
    for t in (0.0, 10.0, 100.0, 1000.0):
        assert d.update(t) == pytest.approx(350 + 50 * math.exp(-0.05 * t) + 100 * math.exp(-0.01 * t))
    assert d.update(0.0) == pytest.approx(500.0)
    d.update(2000.0)
    d.command(2000.0, 400.0, 60.0)
    assert d.update(2000.0) == pytest.approx(350.0, abs=1e-3)  # continuous
    assert d.update(2060.0) == pytest.approx(400.0 - 50.0 * math.exp(-1), abs=1e-3)
    assert d.update(3000.0) == pytest.approx(400.0, abs=1e-3)
    d.command(3000.0, 0.0, 60.0)  # back to eq 34
    assert d.update(4000.0) == pytest.approx(d.eq34(4000.0), abs=1e-3)


@pytest.mark.parametrize("top_m, v_mps", [(150.0, 1.0), (60.0, 1.0), (300.0, 2.0)])
def test_a_last_segment_shorter_than_its_speed_needs_stops_at_its_top(top_m, v_mps):
    """h_d = 1.5 v / a is 150 m at 1 m/s: a 150 m profile would start decelerating on the ground (from a
    reference still at 0) and hold there. The deceleration starts from the reference reached, and ends at the top."""
    c = ref(AscentProfile((AscentSegment(top_m, v_mps),)))
    c.start(0.0)
    h, t, dt, decel_at = 0.0, 0.0, 0.1, None
    while t < 5000.0:
        r = c.update(t, h)
        if c.decelerating and decel_at is None:
            decel_at = h
        h += r * dt
        t += dt
    assert decel_at is not None and 0.0 < decel_at < top_m
    assert h == pytest.approx(top_m, abs=0.5) and c.r == pytest.approx(0.0, abs=1e-9)
