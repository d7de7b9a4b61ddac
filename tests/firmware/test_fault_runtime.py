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


class _ListLink:
    def __init__(self):
        self.sent = []

    def send(self, m):
        self.sent.append(m)


def _bridge(faults=()):
    """A plant bridge on a list link, started (frame 0 out); the test plays the firmware."""
    from dataclasses import replace

    from plant import load_scenario
    from plant.hil import bridge_for_scenario

    link = _ListLink()
    bridge = bridge_for_scenario(replace(load_scenario(), faults=parse_faults(list(faults))), link)
    bridge.start()
    return bridge, link


def _answer(bridge, seconds):
    for _ in range(round(seconds / bridge.dt_s)):
        bridge.handle([M.MAVLink_hil_actuator_controls_message(bridge._expect_us, [0.0] * 16, 0, 0)])


def _request(bridge, action, target=0, kind=0, fault_id=0, magnitude=0.0):
    bridge.link.sent.clear()
    bridge.handle([M.MAVLink_airship_fault_message(action, target, kind, fault_id, magnitude, 0.0, 0.0, math.nan)])
    return [m.text for m in bridge.link.sent if m.__class__ is M.MAVLink_statustext_message]


@pytest.mark.parametrize("target, fault_id", [("helium", 1), ("ballonet", 1), ("helium", 0)])  # 0: clear all
def test_a_leak_cleared_at_run_time_stops_at_the_clear(target, fault_id):
    """Injected at 1 s and cleared at 3 s, a leak takes the same gas as a scenario leak of 1..3 s."""
    from plant.state import PlantDisturbance

    ref, _ = _bridge([{"target": target, "kind": "leak", "magnitude": 0.05, "at_s": 1.0, "duration_s": 2.0}])
    _answer(ref, 5.0)
    bridge, _ = _bridge()
    _answer(bridge, 1.0)
    t = M.AIRSHIP_FAULT_TARGET_HELIUM if target == "helium" else M.AIRSHIP_FAULT_TARGET_BALLONET
    assert _request(bridge, M.AIRSHIP_FAULT_ACTION_INJECT, t, M.AIRSHIP_FAULT_KIND_LEAK, magnitude=0.05)[0] \
        .startswith(f"fault #1 {target} leak")
    assert bridge.plant.disturbance != PlantDisturbance()  # acts from the request on
    _answer(bridge, 2.0)
    assert _request(bridge, M.AIRSHIP_FAULT_ACTION_CLEAR, fault_id=fault_id) == ["cleared 1 fault(s)"]
    assert bridge.plant.disturbance == PlantDisturbance() and bridge.faults.idle
    _answer(bridge, 2.0)
    assert bridge.plant.disturbance == PlantDisturbance()
    assert (bridge.plant.state.m_he_kg, bridge.plant.state.m_air_kg) == (ref.plant.state.m_he_kg,
                                                                         ref.plant.state.m_air_kg)


def test_a_one_frame_spike_is_over_once_it_has_fired():
    from plant.faults import FaultInjector, FaultSpec
    from plant.hil import answer_fault_request
    from plant.state import SensorFrame

    frame = SensorFrame(*([0.0] * 13))
    fi = FaultInjector([FaultSpec("spike", "dp_pa", at_s=0.0, magnitude=50.0)])
    fi.update(0.0, lambda: 0.0)
    assert fi.describe()[0].startswith("#1 dp_pa spike 50 at 0 s active since")
    assert fi.sensors(frame).dp_pa == 50.0
    assert fi.describe() == [] and fi.idle and fi.history[-1][0] == 1
    assert fi.sensors(frame).dp_pa == 0.0
    assert answer_fault_request(fi, M.MAVLink_airship_fault_message(M.AIRSHIP_FAULT_ACTION_LIST, 0, 0, 0, 0.0, 0.0,
                                                                    0.0, math.nan), 1.0) == ["faults: 0"]


def test_a_spike_with_a_duration_stays_until_it_ends():
    from plant.faults import FaultInjector, FaultSpec
    from plant.state import SensorFrame

    frame = SensorFrame(*([0.0] * 13))
    fi = FaultInjector([FaultSpec("spike", "dp_pa", at_s=0.0, duration_s=1.0, magnitude=50.0)])
    fi.update(0.0, lambda: 0.0)
    assert [fi.sensors(frame).dp_pa for _ in range(3)] == [50.0] * 3 and len(fi.describe()) == 1
    fi.update(1.0, lambda: 0.0)
    assert fi.sensors(frame).dp_pa == 0.0 and fi.idle


def test_clear_all_with_nothing_to_clear_answers_none_cleared():
    from plant.faults import FaultInjector
    from plant.hil import answer_fault_request

    def clear(fid):
        m = M.MAVLink_airship_fault_message(M.AIRSHIP_FAULT_ACTION_CLEAR, 0, 0, fid, 0.0, 0.0, 0.0, math.nan)
        return answer_fault_request(FaultInjector(), m, 10.0)

    assert clear(0) == ["cleared 0 fault(s)"]
    assert clear(3) == ["no fault #3 to clear"]  # a given id that is not there is still refused
