"""Run-time fault injection: MAV_CMD_AIRSHIP_FAULT params -> vehicle relay -> AIRSHIP_FAULT to the plant -> STATUSTEXT."""

import math

import pytest

from firmware_sim.app import Sitl, SitlConfig
from mavlink_dialect import mavlink as M
from plant.faults import FaultError, check_fault, parse_faults


def test_relay_injects_lists_and_clears_in_the_plant():
    sitl = Sitl(SitlConfig(until_done=False, max_sim_s=5.0))
    relay = sitl.vehicle.fault_relay
    ok, _ = relay.request((M.AIRSHIP_FAULT_ACTION_INJECT, M.AIRSHIP_FAULT_TARGET_DP_PA, M.AIRSHIP_FAULT_KIND_BIAS,
                           25.0, 0.0, 0.0, 0.0))
    assert ok
    assert relay.request((M.AIRSHIP_FAULT_ACTION_LIST, 0, 0, 0, 0, 0, 0))[0]
    bad, why = relay.request((M.AIRSHIP_FAULT_ACTION_INJECT, 99, 0, 0, 0, 0, 0))
    assert not bad and "unknown" in why
    r = sitl.run()
    texts = [t for _, _, t in r.events if t.startswith("plant: ")]
    assert texts[0].startswith("plant: fault #1 dp_pa bias 25")
    assert "plant: faults: 1" in texts
    assert sitl.plant.bridge.faults.active[0].spec.magnitude == 25.0


def test_a_long_plant_answer_arrives_whole():
    """A rejection reason over 50 bytes goes in MAVLink 2 STATUSTEXT chunks and is joined again. The vehicle
    denies such a request itself, so it goes to the plant directly, as from a firmware that does not check."""
    sitl = Sitl(SitlConfig(until_done=False, max_sim_s=2.0))
    sitl.link.send(M.MAVLink_airship_fault_message(M.AIRSHIP_FAULT_ACTION_INJECT, M.AIRSHIP_FAULT_TARGET_HELIUM,
                                                   M.AIRSHIP_FAULT_KIND_BIAS, 0, 1.0, 0.0, 0.0, math.nan))
    r = sitl.run()
    texts = [t for _, _, t in r.events if t.startswith("plant: ")]
    assert texts == ["plant: rejected: kind 'bias' is not valid for target helium; allowed leak"], texts  # whole


def test_the_plant_refuses_by_the_same_contract_as_the_vehicle():
    from plant.faults import FaultInjector
    from plant.hil import answer_fault_request

    fi = FaultInjector()

    def req(target, kind, mag, delay=0.0, alt=math.nan):  # an AIRSHIP_FAULT at t = 100 s
        m = M.MAVLink_airship_fault_message(M.AIRSHIP_FAULT_ACTION_INJECT, target, kind, 0, mag, 0.0, delay, alt)
        return answer_fault_request(fi, m, 100.0)

    V, H = M.AIRSHIP_FAULT_TARGET_VALVE, M.AIRSHIP_FAULT_TARGET_HIL
    assert req(V, M.AIRSHIP_FAULT_KIND_STUCK_PARTIAL, 2.0) == ["rejected: magnitude 2 outside [0, 1] for stuck_partial"]
    assert req(H, M.AIRSHIP_FAULT_KIND_DELAY, 1.0, delay=-5.0) == ["rejected: start delay -5 s outside [0, 1e+07]"]
    assert req(H, M.AIRSHIP_FAULT_KIND_DELAY, 1.0, delay=5.0, alt=900.0)[0].endswith("allowed one onset")
    assert req(H, M.AIRSHIP_FAULT_KIND_DELAY, 1.0, alt=math.inf) == [
        "rejected: onset altitude inf m outside [-500, 50000]"]
    assert not fi.pending and not fi.active
    assert req(V, M.AIRSHIP_FAULT_KIND_STUCK_PARTIAL, 0.5, delay=5.0) == ["fault #1 valve stuck_partial 0.5 at 105 s"]


def test_the_relay_joins_chunks_and_flushes_an_unfinished_text():
    seen = []
    from firmware_sim.fault_relay import FaultRelay

    relay = FaultRelay(link=None, emit=lambda sev, text: seen.append(text))
    st = M.MAVLink_statustext_message
    relay.on_plant_text(st(5, b"a" * 50, 7, 0))
    relay.on_plant_text(st(5, b"b" * 10, 7, 1))
    relay.on_plant_text(st(5, b"c" * 50, 8, 0))  # never finished: flushed by the next text
    relay.on_plant_text(st(5, b"plain"))
    assert seen == ["plant: " + "a" * 50 + "b" * 10, "plant: " + "c" * 50, "plant: plain"]


def test_scenario_fault_errors_name_the_key():
    with pytest.raises(FaultError, match=r"faults\[0\]\.kind = 'melt'.*allowed one of stuck\|bias"):
        parse_faults([{"target": "dp_pa", "kind": "melt"}])
    with pytest.raises(FaultError, match=r"target = 'rudder'"):
        check_fault({"target": "rudder", "kind": "stuck"})
    with pytest.raises(FaultError, match="one onset"):
        check_fault({"target": "valve", "kind": "stuck_open", "at_s": 1.0, "at_altitude_m": 100.0})
    with pytest.raises(FaultError, match=r"magnitude = 2.0"):
        check_fault({"target": "valve", "kind": "stuck_partial", "magnitude": 2.0})


def test_faults_are_deterministic_with_the_seed():
    from plant.faults import FaultInjector, FaultSpec
    from plant.state import SensorFrame

    frame = SensorFrame(*([0.0] * 13))
    a = FaultInjector([FaultSpec("noise", "dp_pa", at_s=0.0, magnitude=3.0)], seed=7)
    b = FaultInjector([FaultSpec("noise", "dp_pa", at_s=0.0, magnitude=3.0)], seed=7)
    a.update(0.0, lambda: 0.0), b.update(0.0, lambda: 0.0)
    assert [a.sensors(frame).dp_pa for _ in range(5)] == [b.sensors(frame).dp_pa for _ in range(5)]
