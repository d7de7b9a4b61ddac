"""The default scenario flown by an ideal reference controller (issue #2).

Not the firmware: a true-state feedback stand-in (eq 34-37 references, eq 51
thrust law with the ERRATA saturation, a proportional valve law) that shows the
plant's default configuration is feasible: 20 km within 8 h, dP held in
340-420 Pa, climb-rate error small, B < 0 throughout, ballonet never empty.
"""
import math

from plant_helpers import coarse
from plant import ActuatorInput, Plant, load_scenario

V_R = 0.5  # m/s, paper 4.1.2
H_D_M = 2 * V_R * (2 / 0.01 - 1 / 0.02)  # deceleration displacement of eq 37


def _v_ref(t_s, h_m, state):
    """Eq 35-37 with the switching rule of 4.1.3: t_s1 at 7 km, t_s2 at 20 km - h_d.

    h_d = integral of eq 37 = 2 v_r (2/0.01 - 1/0.02) = 150 m.
    """
    if h_m < 7000.0 and state["ts1"] is None:
        return V_R * (1 + math.exp(-0.02 * t_s) - 2 * math.exp(-0.01 * t_s))
    if state["ts1"] is None:
        state["ts1"] = t_s
    if h_m < 20_000.0 - H_D_M and state["ts2"] is None:
        tau = t_s - state["ts1"]
        return V_R * (2 + math.exp(-0.01 * tau) - 2 * math.exp(-0.005 * tau))
    if state["ts2"] is None:
        state["ts2"] = t_s
    tau = t_s - state["ts2"]
    return 2 * V_R * (2 * math.exp(-0.01 * tau) - math.exp(-0.02 * tau))


def test_default_scenario_reference_ascent():
    """issue #2: ideal reference control reaches 20 km in < 8 h, dP in band, B < 0, ballonet not empty."""
    sc = coarse(load_scenario(), 8, 12)
    p = Plant(sc)
    dt, k1 = 0.5, 0.05
    sw = {"ts1": None, "ts2": None}
    worst_b, dp_lo, dp_hi, ev_max = -1e9, 1e9, -1e9, 0.0
    v_prev = 0.0
    while p.time_s < 8 * 3600.0:
        s = p.state
        t = s.time_s
        r_dp = 350 + 50 * math.exp(-0.05 * t) + 100 * math.exp(-0.01 * t)  # eq 34
        v_r = _v_ref(t, s.altitude_m, sw)
        r_dot = (v_r - v_prev) / dt
        v_prev = v_r
        thrust = s.mass_kg * (-k1 * (s.climb_mps - v_r) + r_dot) - (s.buoyancy_n - s.drag_n)  # eq 51 + ERRATA
        p.step(dt, ActuatorInput(min(1.0, max(0.0, 0.02 * (s.dp_pa - r_dp))), thrust))
        worst_b = max(worst_b, s.buoyancy_n)
        assert not s.ballonet_empty
        if t > 900.0:
            dp_lo, dp_hi = min(dp_lo, s.dp_pa), max(dp_hi, s.dp_pa)
            ev_max = max(ev_max, abs(s.climb_mps - v_r))
        if s.altitude_m > 19_950.0 and abs(s.climb_mps) < 0.1:
            break
    assert p.state.altitude_m > 19_900.0 and p.time_s < 8 * 3600.0
    assert worst_b < -10.0
    assert 340.0 <= dp_lo and dp_hi <= 420.0
    assert ev_max < 0.1
