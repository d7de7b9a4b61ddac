"""ECS (eq 38-45 corrected) and FCS (eq 46-51 corrected) unit tests.

The filter's step response must match the first-order backward-Euler solution of
eq 42; under pole placement with a known plant the climb error must decay at rate K1.
"""

import math

import pytest

from firmware_sim.ecs import PressureController
from firmware_sim.estimator import MassForceEstimator
from firmware_sim.fcs import ClimbController

P_IN, T_AIR = 101_000.0, 288.0
R_AIR = 287.0  # the controllers' default (R_AIR_JKGK)
BAD = (math.nan, math.inf, -math.inf)


def big_valve_ecs(kp=0.01, kd=0.002, n=10.0, period=0.1):
    return PressureController(kp, kd, n, period, valve_diam_m=5.0, valve_cd=1.0)


def test_filter_step_response_is_backward_euler_first_order():
    kp, kd, n, T = 0.01, 0.002, 10.0, 0.1
    ecs = big_valve_ecs(kp, kd, n, T)
    tf = kd / kp / n  # eq 41
    ref = 350.0
    ecs.step(ref, ref, P_IN, T_AIR)  # e = 0: sets e(k-1) without a derivative kick
    e = 20.0  # error step at k = 1
    u_prev = 0.0
    for k in range(1, 30):
        ecs.step(ref + e, ref, P_IN, T_AIR)
        u_prime = kp * e + (kd * e / T if k == 1 else 0.0)  # eq 40: derivative only at the step
        expected = tf / (tf + T) * u_prev + T / (tf + T) * u_prime  # eq 43 corrected
        assert ecs.u == pytest.approx(expected, rel=1e-12)
        u_prev = expected
    # closed form of the backward-Euler recursion for the proportional part
    a = tf / (tf + T)
    u1 = T / (tf + T) * (kp * e + kd * e / T)
    k = 29
    closed = a ** (k - 1) * u1 + kp * e * (1 - a ** (k - 1))
    assert ecs.u == pytest.approx(closed, rel=1e-9)
    assert ecs.mdot == pytest.approx(-ecs.u)  # eq 44 corrected: exhausting lowers m_air


def test_valve_opening_eq45_and_closed_when_error_negative():
    ecs = PressureController(0.01, 0.0, 10.0, 0.1, valve_diam_m=0.16, valve_cd=0.6)
    dp = 360.0
    f = ecs.step(dp, 350.0, P_IN, T_AIR)
    cap = 0.6 * math.pi * 0.16 ** 2 / 4 * math.sqrt(2 * P_IN * dp / (R_AIR * T_AIR))  # eq 33 corrected
    assert ecs.u == pytest.approx(0.01 * 10.0)  # k_d = 0: T_f = 0, u = u' = k_p e
    assert f == pytest.approx(min(1.0, ecs.u / cap))
    assert ecs.step(340.0, 350.0, P_IN, T_AIR) == 0.0  # e <= 0: valve shut (eq 44)
    assert ecs.mdot == 0.0
    assert ecs.step(-5.0, -10.0, P_IN, T_AIR) == 0.0  # no outflow without overpressure


def test_valve_saturation_and_anti_windup():
    ecs = PressureController(1.0, 0.0, 10.0, 0.1, valve_diam_m=0.05, valve_cd=0.6)
    for _ in range(200):  # a long, huge error: demand far beyond the valve
        f = ecs.step(600.0, 350.0, P_IN, T_AIR)
    assert f == 1.0 and ecs.saturated
    assert ecs.u == pytest.approx(ecs.mdot_max)  # the state is clamped, not wound up
    f = ecs.step(350.001, 350.0, P_IN, T_AIR)  # error almost gone: recovery is immediate
    assert f < 0.1 and not ecs.saturated


def test_fcs_error_decays_at_rate_k1_with_known_plant():
    """v̇ = (B - D + T)/M with B - D constant; the estimator learns B - D from a_meas."""
    k1, dt, mass, bd = 0.2, 0.1, 900.0, -150.0
    fcs = ClimbController(k1, 0.0, 1000.0)
    est = MassForceEstimator(m_he_kg=9.0, m_s_kg=52.0, tau_s=0.0)
    m_air = mass - 61.0
    p_in, t_air = 101_000.0, 288.0
    v_bal = m_air * R_AIR * t_air / p_in  # so that the ideal-gas estimate gives m_air exactly
    v, r, thrust, accel = 0.0, 0.5, 0.0, bd / mass
    errors = []
    for k in range(400):
        est.update(dt, p_in, v_bal, t_air, accel, thrust)
        assert est.mass_kg == pytest.approx(mass)
        thrust = fcs.step(v, r, 0.0, est.mass_kg, est.bd_n)
        # exact integration of the known plant over dt with constant thrust
        accel = (bd + thrust) / mass
        v += accel * dt
        errors.append(v - r)
    assert est.bd_n == pytest.approx(bd, abs=1e-9)
    # discrete pole-placement: e(k+1) = (1 - K1 dt) e(k), i.e. the rate K1 of eq 49-50
    for k in range(5, 60):
        assert errors[k + 1] / errors[k] == pytest.approx(1 - k1 * dt, rel=1e-6)
    rate = -math.log(errors[50] / errors[10]) / (40 * dt)
    assert rate == pytest.approx(k1, rel=0.02)


def test_fcs_saturates_to_thrust_range():
    fcs = ClimbController(0.1, 0.0, 1000.0)
    assert fcs.step(0.0, 100.0, 0.0, 900.0, 0.0) == 1000.0 and fcs.demand_n > 1000.0
    assert fcs.step(5.0, 0.0, 0.0, 900.0, 50.0) == 0.0 and fcs.demand_n < 0.0  # upward-only thrust cannot brake


def test_estimator_low_pass():
    est = MassForceEstimator(9.0, 52.0, tau_s=2.0)
    est.update(0.1, 101_000.0, 700.0, 288.0, 0.0, 100.0)  # first sample initialises
    assert est.bd_n == pytest.approx(-100.0)
    est.update(0.1, 101_000.0, 700.0, 288.0, 0.0, 0.0)  # step of +100 N in the raw value
    assert est.bd_n == pytest.approx(-100.0 + 0.1 / 2.1 * 100.0)


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("arg", range(4))
def test_ecs_refuses_non_finite_input_and_keeps_its_state(bad, arg):
    ecs = PressureController(0.01, 0.002, 10.0, 0.1, valve_diam_m=0.16, valve_cd=0.6)
    for _ in range(5):
        f = ecs.step(360.0, 350.0, P_IN, T_AIR)
    state = (ecs.u, ecs.e_prev, ecs.valve, ecs.mdot)
    args = [360.0, 350.0, P_IN, T_AIR]
    args[arg] = bad
    assert ecs.step(*args) == f and ecs.refused == 1
    assert (ecs.u, ecs.e_prev, ecs.valve, ecs.mdot) == state
    assert ecs.step(360.0, 350.0, P_IN, T_AIR) == pytest.approx(f, rel=1e-3)  # and it carries on from there
    assert all(math.isfinite(x) for x in (ecs.u, ecs.e_prev, ecs.valve, ecs.mdot))


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("arg", range(5))
def test_fcs_refuses_non_finite_input_and_keeps_its_thrust(bad, arg):
    fcs = ClimbController(0.1, 0.0, 1000.0)
    t0 = fcs.step(0.4, 0.5, 0.0, 900.0, -100.0)
    args = [0.4, 0.5, 0.0, 900.0, -100.0]
    args[arg] = bad
    assert fcs.step(*args) == t0 and fcs.refused == 1 and math.isfinite(fcs.demand_n)


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("arg", range(1, 6))
def test_estimator_refuses_non_finite_input_and_keeps_its_estimates(bad, arg):
    est = MassForceEstimator(9.0, 52.0, tau_s=2.0)
    good = [0.1, 101_000.0, 700.0, 288.0, 0.05, 100.0]
    est.update(*good)
    before = (est.m_air_kg, est.mass_kg, est.bd_n)
    args = list(good)
    args[arg] = bad
    est.update(*args)
    assert (est.m_air_kg, est.mass_kg, est.bd_n) == before and est.refused == 1


def test_r_air_is_a_parameter_of_both_the_ecs_and_the_estimator():
    from firmware_sim.vehicle import Vehicle

    v = Vehicle()
    assert v.ecs.r_air == v.est.r_air == 287.0
    assert v.params.set("R_AIR_JKGK", 288.5)[0]
    assert v.ecs.r_air == v.est.r_air == 288.5


def test_thrust_never_exceeds_its_maximum_even_with_the_minimum_above_it():
    """THR_MIN_N > THR_MAX_N (a bad parameter pair): idle and the controller give the maximum, not more."""
    from firmware_sim.fcs import ClimbController

    fcs = ClimbController(k1=0.1, t_min_n=2000.0, t_max_n=1000.0)
    assert fcs.idle() == 1000.0
    assert fcs.step(0.0, 1.0, 0.0, 100.0, 0.0) == 1000.0  # demand 10 N, clamped to the range's top
    assert fcs.step(0.0, 100.0, 0.0, 100.0, 0.0) == 1000.0
