"""The fast model's named signals: one copy of the physics, the generic integrator, the hull-leak seam."""
import dataclasses
import math

import pytest
from hypothesis import given, settings, strategies as st

from plant import ActuatorInput, Plant, PlantDisturbance, gas, load_scenario
from plant.atmosphere import sutherland_viscosity_pas
from plant.dynamics import drag_coefficient, drag_n, net_buoyancy_n, vertical_acceleration_mps2
from plant.integrate import heun_step, heun_stepper
from plant.model import FastInput, FastOutput, FastState, derivative, outputs, rates
from plant.valve import valve_mass_flow_kgps
from plant_helpers import default_coarse

SC = load_scenario()
P = Plant(default_coarse())._p
P_PRINTED = dataclasses.replace(P, as_printed=True)


def _f(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


states = st.builds(FastState, _f(-10.0, 25_000.0), _f(-5.0, 5.0), _f(1e-4, 900.0), _f(180.0, 340.0),
                   _f(180.0, 340.0), _f(1e-4, 10.0))
inputs = st.builds(FastInput, _f(0.0, 1.0), _f(0.0, 1000.0), _f(0.0, 500.0), _f(0.0, 2e5), _f(0.0, 100.0),
                   _f(0.0, 3e4), _f(0.0, 50.0), _f(0.0, 1e-3), _f(0.0, 1e-2))


def _named(x: FastState, u: FastInput, p) -> tuple:
    """dx/dt and the outputs composed from the named functions of plant.gas, valve, dynamics, atmosphere."""
    p_atm, t_atm, rho = p.atmosphere(x.altitude_m)
    g = gas.GasProperties(p.r_air, p.r_he, p.cp_air, p.cp_he)
    p_in = gas.internal_pressure_pa(x.m_air_kg, x.t_air_k, x.m_he_kg, x.t_he_k, p.volume_m3, g)
    v_air = gas.air_volume_m3(x.m_air_kg, x.t_air_k, p_in, g)
    wet = min(1.0, x.m_air_kg / p.m_air_floor_kg)
    mdot = valve_mass_flow_kgps(u.valve_opening, p_in, p_in - p_atm, x.t_air_k, p.valve_area_m2, p.valve_cd,
                                p.r_air) * wet
    dry = min(1.0, x.m_he_kg / p.m_he_floor_kg)
    air_leak = gas.hull_leak_kgps(u.air_leak_kgps, x.m_air_kg, p.m_air_floor_kg) if u.air_leak_kgps > 0.0 else 0.0
    mdot_air = mdot - air_leak if u.air_leak_kgps > 0.0 else mdot
    he_leak = gas.hull_leak_kgps(u.he_leak_kgps, x.m_he_kg, p.m_he_floor_kg) if u.he_leak_kgps > 0.0 else 0.0
    q_dia = u.ua_dia_wk * (x.t_he_k - x.t_air_k) * dry
    q_air = (u.uat_air_w - u.ua_air_wk * x.t_air_k + q_dia) * wet  # eq 30
    q_he = (u.uat_he_w - u.ua_he_wk * x.t_he_k) * dry - q_dia * wet
    solve = gas.gas_rates_as_printed if p.as_printed else gas.gas_rates
    ta_dot, th_dot, _ = solve(q_air, q_he, mdot_air, x.t_air_k, x.m_air_kg, x.m_he_kg, v_air, p.volume_m3 - v_air,
                              p.volume_m3, p.r_air, p.r_he, p.cp_air, p.cp_he, x.t_he_k, -he_leak)
    mass = x.m_air_kg + x.m_he_kg + p.m_s_kg
    buoy = net_buoyancy_n(rho, p.volume_m3, mass, p.g_mps2)
    re = rho * abs(x.climb_mps) * p.length_m / sutherland_viscosity_pas(t_atm)
    drag = drag_n(rho, x.climb_mps, p.ref_area_m2, drag_coefficient(re))
    accel = vertical_acceleration_mps2(buoy, drag, u.thrust_n, mass)
    if x.altitude_m <= p.ground_m and x.climb_mps <= 0.0 and accel < 0.0:
        accel = 0.0
    dx = (x.climb_mps, accel, mdot_air, ta_dot, th_dot, -he_leak)
    y = (p_atm, t_atm, rho, p_in, p_in - p_atm, v_air, p.volume_m3 - v_air, mdot, mdot_air, buoy, drag, accel)
    return dx, y


@settings(max_examples=300, deadline=None)
@given(states, inputs, st.booleans())
def test_fast_path_is_the_named_physics(x, u, printed):
    """rates() writes eq 20-23, 29-33 out for speed: bit for bit the named functions' composition."""
    p = P_PRINTED if printed else P
    dx, y = _named(x, u, p)
    assert rates(0.0, x, u, p) == dx
    assert tuple(outputs(0.0, x, u, p)) == y
    assert derivative(0.0, x, u, p) == FastState(*rates(0.0, x, u, p))


def test_records_are_named_and_default_to_no_leak():
    p = Plant(default_coarse())
    x, u = p.fast_state, p.fast_input
    assert isinstance(x, FastState) and isinstance(u, FastInput) and u.he_leak_kgps == u.air_leak_kgps == 0.0
    y = outputs(0.0, x, u, p._p)
    assert isinstance(y, FastOutput) and y == p.outputs and y.dp_pa == pytest.approx(SC.initial.dp_pa)
    assert x.m_he_kg == SC.helium_kg and y.p_in_pa == p.state.p_in_pa


def test_sutherland_viscosity_is_written_once():
    import inspect

    from plant import convection, model

    assert convection.air_viscosity_pas is sutherland_viscosity_pas
    for module in (convection, model):
        assert "110.4" not in inspect.getsource(module)


def test_heun_is_generic_over_the_state_length_and_second_order():
    """dx/dt = -k x for records of 1, 3 and 6 fields; halving dt quarters the error."""
    def decay(t, x, u, p):
        return tuple(-p * xi for xi in x)

    for n in (1, 3, 6):
        x0 = tuple(1.0 + i for i in range(n))
        errs = []
        for steps in (20, 40):
            x, dt = x0, 1.0 / steps
            for k in range(steps):
                x = heun_step(decay, k * dt, x, None, 2.0, dt)
            errs.append(max(abs(a - b * math.exp(-2.0)) for a, b in zip(x, x0)))
        assert 3.6 < errs[0] / errs[1] < 4.4
    x = heun_stepper(6)(lambda t, x, u, p: (0.0,) * 6, 0.0, FastState(1, 2, 3, 4, 5, 6), None, None, 0.1)
    assert type(x) is FastState and x == (1, 2, 3, 4, 5, 6)
    with pytest.raises(ValueError):
        heun_stepper(0)


def _fly(disturbance=None, seconds=600.0, dt_s=1.0):
    p = Plant(default_coarse())
    if disturbance is not None:
        p.set_disturbance(disturbance)
    for _ in range(int(round(seconds / dt_s))):
        p.step(dt_s, ActuatorInput(0.0, 0.0))
    return p


def test_no_disturbance_is_bit_identical_to_none():
    assert _fly(PlantDisturbance()).state == _fly().state


def test_helium_leak_lowers_m_he_and_the_pressure():
    base, leak = _fly().state, _fly(PlantDisturbance(he_leak_kgps=1e-4)).state
    assert leak.m_he_kg == pytest.approx(SC.helium_kg - 1e-4 * 600.0, rel=1e-9)
    assert leak.dp_pa < base.dp_pa and leak.mass_kg < base.mass_kg and leak.m_air_kg == base.m_air_kg


def test_air_leak_drains_the_ballonet_without_the_valve():
    base, leak = _fly().state, _fly(PlantDisturbance(air_leak_kgps=2e-3)).state
    assert base.m_air_kg == pytest.approx(SC.air_initial_kg)
    assert leak.m_air_kg == pytest.approx(SC.air_initial_kg - 2e-3 * 600.0, rel=1e-6)
    assert leak.m_air_rate_kgps == pytest.approx(-2e-3) and leak.dp_pa < base.dp_pa


def test_a_leak_fades_out_with_its_gas():
    """An air leak larger than the ballonet empties it, but m_air stays positive and T_air finite;
    below its floor a helium leak fades the same way."""
    s = _fly(PlantDisturbance(air_leak_kgps=0.5), seconds=2400.0, dt_s=0.5).state
    assert 0.0 < s.m_air_kg < 1.0 and math.isfinite(s.t_air_k) and s.ballonet_empty
    p = Plant(default_coarse())
    x = p.fast_state._replace(m_he_kg=0.5 * p._p.m_he_floor_kg)
    u = p.fast_input._replace(he_leak_kgps=1e-3)
    assert rates(0.0, x, u, p._p)[5] == pytest.approx(-0.5e-3)


@pytest.mark.parametrize("gas_name", ["helium", "air"])
@pytest.mark.parametrize("leak_kgps", [0.1, 1.0, 100.0])  # 100 kg/s: the largest leak a fault may ask for
@pytest.mark.parametrize("dt_s", [0.1, 10.0])
def test_any_accepted_leak_empties_its_gas_without_leaving_physics(gas_name, leak_kgps, dt_s):
    """A leak that empties its gas within a step or two: masses stay positive, temperatures physical."""
    d = PlantDisturbance(he_leak_kgps=leak_kgps) if gas_name == "helium" else PlantDisturbance(air_leak_kgps=leak_kgps)
    p = _fly(d, seconds=300.0, dt_s=dt_s)
    s = p.state
    assert 0.0 < s.m_he_kg and 0.0 < s.m_air_kg
    m0 = SC.helium_kg if gas_name == "helium" else SC.air_initial_kg
    m = s.m_he_kg if gas_name == "helium" else s.m_air_kg
    assert m <= max(m0 - leak_kgps * 300.0, 0.0) + 0.01 * m0  # it leaked as asked, down to (nearly) nothing
    assert 150.0 < s.t_he_k < 400.0 and 150.0 < s.t_air_k < 400.0
    assert all(math.isfinite(v) for v in (s.p_in_pa, s.dp_pa, s.altitude_m, s.climb_mps, s.film_t_max_k))


def test_disturbance_is_held_until_replaced_and_checked():
    p = Plant(default_coarse())
    d = PlantDisturbance(he_leak_kgps=1e-5, air_leak_kgps=0)
    p.set_disturbance(d)
    assert p.disturbance is d and p.fast_input.he_leak_kgps == 1e-5 and isinstance(d.air_leak_kgps, float)
    p.set_disturbance(PlantDisturbance())
    assert p.fast_input.he_leak_kgps == 0.0
    for bad in (-1e-3, math.nan, math.inf, True, "1"):
        with pytest.raises(ValueError, match="he_leak_kgps"):
            PlantDisturbance(he_leak_kgps=bad)
    with pytest.raises(TypeError):
        p.set_disturbance({"he_leak_kgps": 1e-3})


def test_ballonet_empty_has_one_definition():
    s = _fly(PlantDisturbance(air_leak_kgps=0.5), seconds=2400.0, dt_s=0.5).state
    assert s.ballonet_empty == gas.ballonet_empty(s.v_air_m3, SC.volume_m3) is True
    assert gas.ballonet_empty(gas.EMPTY_FRACTION * SC.volume_m3 * 0.999, SC.volume_m3)
    assert not gas.ballonet_empty(gas.EMPTY_FRACTION * SC.volume_m3, SC.volume_m3)
