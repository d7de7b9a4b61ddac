"""The parameter table and its bindings, its sync with the default scenario, the scheduler and clocks."""

import math

import pytest

from firmware_sim.clock import LockstepClock, WallClock
from firmware_sim.params import PARAM_DEFS, ParamDef, ParamTable, default_table
from firmware_sim.scheduler import Scheduler


def test_every_param_is_documented_and_valid():
    names = [d.name for d in PARAM_DEFS]
    assert len(names) == len(set(names))
    for d in PARAM_DEFS:
        assert 0 < len(d.name) <= 16 and d.description and d.min <= d.default <= d.max
        assert d.type in ("float", "int")
    for name in ("ECS_KP", "ECS_KD", "ECS_N", "FCS_K1", "CTRL_RATE_HZ", "THR_MAX_N", "VALVE_DIAM_M", "VALVE_CD",
                 "M_HE_KG", "M_S_KG", "HULL_VOL_M3", "ASC_CEIL_M", "ASC_VMIN_MPS", "ASC_VMAX_MPS", "ASC_CEIL_MAX_M"):
        assert name in names
    with pytest.raises(ValueError):
        ParamDef("X" * 17, "", 0, 1, 0, "too long")


def test_defaults_equal_the_default_scenario():
    from plant import load_scenario

    from firmware_sim.inproc_plant import vehicle_config

    s = load_scenario(None)
    t = default_table()
    expected = {"THR_MIN_N": s.thrust.min_n, "THR_MAX_N": s.thrust.max_n, "VALVE_DIAM_M": s.valve.diameter_m,
                "VALVE_CD": s.valve.flow_coefficient, "M_HE_KG": s.helium_kg,
                "M_S_KG": s.masses.structure_kg, "HULL_VOL_M3": s.volume_m3, "R_AIR_JKGK": s.gas.r_air_jkgk,
                "R_HE_JKGK": s.gas.r_he_jkgk}
    assert vehicle_config(None) == expected
    for name, value in expected.items():
        assert t.get(name) == pytest.approx(value, rel=1e-9), name


def test_set_validates_and_notifies(tmp_path):
    t = default_table()
    seen = []
    t.add_listener(lambda n, v: seen.append((n, v)))
    assert t.set("ECS_N", 25) == (False, "ECS_N: 25 outside [2, 20]")
    assert t.get("ECS_N") == 10
    assert not t.set("ABRT_ON_BAL", 0.5)[0] and not t.set("ECS_KP", "abc")[0] and not t.set("NOPE", 1)[0]
    assert not t.set("ECS_KP", float("nan"))[0]
    assert t.set("ECS_KP", 0.02) == (True, "") and seen == [("ECS_KP", 0.02)]
    assert t.index("THR_MIN_N") == 0 and t.names()[t.index("FCS_K1")] == "FCS_K1"
    path = tmp_path / "a.parm"
    t.save(path)
    u = default_table()
    assert u.load(path) == [] and u.values() == t.values()
    path.write_text("ECS_KP 5\nUNKNOWN 1\nFCS_K1 0.3\n")
    problems = u.load(path)
    assert len(problems) == 2 and u.get("ECS_KP") == 0.02 and u.get("FCS_K1") == 0.3


def test_scheduler_fixed_rate_and_overruns():
    s = Scheduler()
    ran = []
    task = s.add("ctl", 10.0, ran.append)
    for k in range(0, 20):
        s.run_due(k * 50_000 + (k % 3) - 1)  # 20 Hz frames, jittered by a µs
    assert len(ran) == 10 and s.overruns == 0
    s.run_due(2_000_000)  # a 1 s gap: 10 ticks missed
    assert task.overruns == 10 and s.overruns == 10  # ticks due at 1.0 .. 1.9 s
    s.reset()
    s.run_due(0)
    assert ran[-1] == 0


def test_clocks():
    c = LockstepClock()
    c.now_us = 1_500_000
    assert c.now_us == 1_500_000 and c.now_s() == 1.5
    w = WallClock(speedup=1000.0)
    w.anchor(0)
    while not w.sleep_until(20_000):  # 20 ms of sim time = 20 µs of wall at x1000
        pass
    assert w.lag_us(20_000) >= 0
    with pytest.raises(ValueError):
        WallClock(0)


def _bound_value(obj, path):
    for part in path.split(".")[1:]:
        obj = getattr(obj, part)
    return obj


def test_every_binding_reaches_its_attribute_now_and_on_change():
    from firmware_sim.hil_link import HilLink
    from firmware_sim.vehicle import Vehicle

    t = ParamTable(PARAM_DEFS)  # without the order pairs (THR_MIN_N <= THR_MAX_N): each extreme set alone
    owners = {"vehicle": Vehicle(t), "hil": HilLink(None, lambda s: None, params=t)}
    bound = [d for d in PARAM_DEFS if d.bind]
    assert len(bound) >= 25
    for d in bound:
        new = d.max if t.get(d.name) != d.max else d.min
        assert t.set(d.name, new)[0], d.name
        for b in d.bind:
            path, convert = (b, None) if isinstance(b, str) else b
            want = convert(new) if convert else new
            assert _bound_value(owners[path.split(".")[0]], path) == want, (d.name, path)
        t.set(d.name, d.default)


def test_a_misspelt_binding_fails_when_bound():
    class Holder:
        gain = 0.0

    t = ParamTable([ParamDef("X_GAIN", "", 0, 1, 0.5, "x", bind=("thing.gian",))])
    with pytest.raises(AttributeError, match="X_GAIN"):
        t.bind("thing", Holder())


def test_derived_values_follow_their_parameters():
    from firmware_sim.vehicle import Vehicle

    v = Vehicle()
    c1 = v.ecs.c1
    v.params.set("ECS_N", 20)
    assert v.ecs.c1 != c1 and v.ecs.c1 == pytest.approx((0.2 / 20) / (0.2 / 20 + 0.1))
    v.params.set("VALVE_DIAM_M", 0.2)
    assert v.ecs.valve_area_m2 == pytest.approx(math.pi * 0.01)
    v.params.set("CTRL_RATE_HZ", 20)
    assert v.ecs.period_s == 0.05


def test_the_flown_gas_constants_reach_the_plausibility_checks():
    """R_He, like R_air, is the flown scenario's: the gas-state ΔP and the valve check use the vehicle's value."""
    from firmware_sim.app import Sitl, SitlConfig
    from firmware_sim.inproc_plant import apply_overrides, load

    scenario = apply_overrides(load(None), {"gas.r_he_jkgk": 2100.0, "gas.r_air_jkgk": 288.0})
    sitl = Sitl(SitlConfig(scenario=scenario, until_done=False, max_sim_s=1.0, manual=False))
    try:
        assert sitl.params.get("R_HE_JKGK") == 2100.0 and sitl.params.get("R_AIR_JKGK") == 288.0
        pls = sitl.plausibility
        assert pls.r_he == pls.valve_check.r_he == 2100.0 and pls.valve_check.r_air == 288.0
    finally:
        sitl.close()
