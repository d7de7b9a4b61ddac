"""The default scenario is a feasible configuration for the controllers.

Checks (quasi-static, independent of any controller):
* net buoyancy B < 0 along the ascent at the reference dP band (340-420 Pa),
  both isothermal and with a conservative solar superheat profile taken from
  closed-loop runs of this plant (helium up to +44 K and air up to +30 K at 20 km);
  upward-only thrust cannot brake a positive B;
* the ballonet is not empty at 20 km with +10 K helium superheat (and with the
  conservative profile);
* the valve can exhaust what a 1 m/s climb needs with >= 3x margin at sea
  level, at 11 km and at 20 km (isothermal requirement, see the test).
"""
import pytest

from plant import atmosphere, load_scenario
from plant.valve import valve_capacity_kgps

SC = load_scenario()
ALTITUDES_M = [float(h) for h in range(0, 20_001, 500)]


def _quasi_static(h_m, dp_pa, d_air_k, d_he_k):
    p, t, rho = atmosphere.isa1976(h_m)
    g = SC.gas
    p_in = p + dp_pa
    v_he = SC.helium_kg * g.r_he_jkgk * (t + d_he_k) / p_in
    m_air = p_in * (SC.volume_m3 - v_he) / (g.r_air_jkgk * (t + d_air_k))
    b = (rho * SC.volume_m3 - SC.masses.structure_kg - SC.helium_kg - m_air) * SC.dynamics.gravity_mps2
    return b, SC.volume_m3 - v_he


def _superheat(h_m):
    km = h_m / 1000.0
    return 6.0 + 1.2 * km, 8.0 + 1.8 * km  # air, helium (K); above the simulated values


@pytest.mark.parametrize("dp", [340.0, 380.0, 420.0])
def test_net_buoyancy_negative_isothermal(dp):
    """B < -50 N along a quasi-static ascent with the gas at ambient temperature."""
    assert max(_quasi_static(h, dp, 0.0, 0.0)[0] for h in ALTITUDES_M) < -50.0


@pytest.mark.parametrize("dp", [340.0, 420.0])
def test_net_buoyancy_negative_with_solar_superheat(dp):
    """B < -20 N even with the conservative superheat profile (tens of N margin)."""
    worst = max(_quasi_static(h, dp, *_superheat(h))[0] for h in ALTITUDES_M)
    assert worst < -20.0


def test_ballonet_not_empty_at_20km():
    """+10 K helium superheat at 20 km leaves air in the ballonet (also +44 K)."""
    _, v_air = _quasi_static(20_000.0, 340.0, 0.0, 10.0)
    assert v_air > 0.3 * SC.volume_m3
    _, v_air_hot = _quasi_static(20_000.0, 340.0, *_superheat(20_000.0))
    assert v_air_hot > 0.2 * SC.volume_m3


@pytest.mark.parametrize("h", [0.0, 11_000.0, 20_000.0])
def test_valve_capacity_margin(h):
    """Full opening exhausts >= 3x the air a 1 m/s isothermal climb requires at 340 Pa.

    Requirement: keeping dP constant at constant gas temperature needs
    V dP_in/dt = mdot R T, with dP_in/dt = dP_atm/dt = -rho_atm g v, so
    |mdot| = V rho_atm g v / (R_air T).
    """
    p, t, rho = atmosphere.isa1976(h)
    g = SC.gas
    need = SC.volume_m3 * rho * SC.dynamics.gravity_mps2 * 1.0 / (g.r_air_jkgk * t)
    cap = valve_capacity_kgps(p + 340.0, 340.0, t, SC.valve.area_m2, SC.valve.flow_coefficient, g.r_air_jkgk)
    assert cap / need >= 3.0
