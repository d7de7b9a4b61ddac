"""Valve (corrected eq 33, eq 45) and dynamics (eq 20-23, corrected eq 22)."""
import math

import numpy as np
import pytest

from plant import dynamics as dyn
from plant import valve


def test_valve_area_and_flow_direction():
    """S = pi d^2/4; outflow mdot < 0 for dP > 0, zero for dP <= 0 (docs/model.md#eq-33)."""
    a = valve.valve_area_m2(0.16)
    assert a == pytest.approx(math.pi * 0.16 ** 2 / 4)
    m = valve.valve_mass_flow_kgps(0.5, 101_700.0, 350.0, 288.0, a, 0.6, 287.0)
    assert m == pytest.approx(-0.6 * a * 0.5 * math.sqrt(2 * 101_700.0 * 350.0 / (287.0 * 288.0)))
    assert valve.valve_mass_flow_kgps(0.5, 101_000.0, -5.0, 288.0, a, 0.6, 287.0) == 0.0
    assert valve.valve_mass_flow_kgps(0.0, 101_700.0, 350.0, 288.0, a, 0.6, 287.0) == 0.0


def test_opening_for_flow_inverts_eq33():
    """Corrected eq 45 (docs/model.md#eq-45) is the inverse of eq 33, clipped to [0, 1]."""
    a = valve.valve_area_m2(0.16)
    m = valve.valve_mass_flow_kgps(0.37, 50_000.0, 380.0, 250.0, a, 0.6, 287.0)
    assert valve.opening_for_flow(m, 50_000.0, 380.0, 250.0, a, 0.6, 287.0) == pytest.approx(0.37)
    assert valve.opening_for_flow(-99.0, 50_000.0, 380.0, 250.0, a, 0.6, 287.0) == 1.0


def test_cd_eq22_corrected():
    """Cd = 0.5 below 1e5, 0.1 above 1e6, positive polynomial (Re^4) between."""
    assert dyn.drag_coefficient(5e4) == 0.5
    assert dyn.drag_coefficient(2e6) == 0.1
    re = np.linspace(1e5, 1e6, 500)
    cd = np.array([dyn.drag_coefficient(r) for r in re])
    assert np.all(cd > 0.09) and np.all(cd < 0.52)
    # As printed (Re instead of Re^4) it turns negative: the reason for the erratum.
    printed = 0.72 - 2.57e-6 * 8e5 + 4.71e-12 * 8e5 ** 2 - 4.04e-18 * 8e5 ** 3 + 1.31e-24 * 8e5
    assert printed < 0


def test_cd_continuity_at_the_joins():
    """The piecewise Cd steps at 1e5 and 1e6 are small (<0.01 and <0.035)."""
    assert abs(dyn.drag_coefficient(1e5) - 0.5) < 0.01
    assert abs(dyn.drag_coefficient(1e6) - 0.1) < 0.035


def test_buoyancy_drag_and_motion():
    """Eq 20 B = rho g V - M g, eq 21 drag opposes motion, eq 23 acceleration."""
    assert dyn.net_buoyancy_n(1.225, 736.0, 900.0, 9.80665) == pytest.approx((1.225 * 736.0 - 900.0) * 9.80665)
    s = 736.0 ** (2 / 3)
    assert dyn.drag_n(1.0, 2.0, s, 0.1) > 0 > dyn.drag_n(1.0, -2.0, s, 0.1)
    assert dyn.vertical_acceleration_mps2(10.0, 4.0, 30.0, 900.0) == pytest.approx(36.0 / 900.0)
