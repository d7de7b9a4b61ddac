"""MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: a disarmed vehicle whose checks latched on the ground (a ΔP sensor
fault before arming, which leaves arming refused) is rebooted instead of restarting the SITL process, as
with ArduPilot and PX4. The plant flies on; the firmware's checks, failsafes and latches start afresh."""

from dataclasses import replace

from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.phases import IDLE, NAMES
from plant import load_scenario
from plant.faults import parse_faults

FAULT = {"target": "dp_pa", "kind": "bias", "magnitude": 150.0, "at_s": 5.0, "duration_s": 10.0}


def _grounded(sim_s=60.0):
    sc = replace(load_scenario(), faults=parse_faults([FAULT]))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=sim_s, until_done=False, manual=True, speedup=1e6,
                           param_file=None))
    seen = {}

    def at(t_us):
        v = sitl.vehicle
        if t_us >= 40e6 and "before" not in seen:
            seen["before"] = v.arm()
            seen["reboot"] = v.reboot()
        if t_us >= 50e6 and "after" not in seen:
            seen["after"] = v.arm()

    sitl.sched.add("operator", 10.0, at)
    sitl.run()
    return sitl, seen


def test_a_reboot_clears_a_ground_latch_and_the_vehicle_arms():
    sitl, seen = _grounded()
    ok, why = seen["before"]
    assert not ok and "failsafe active" in why  # the latch outlived the fault (ended at 15 s)
    assert seen["reboot"] == (True, "")
    assert seen["after"] == (True, ""), seen["after"]


def test_reboot_is_refused_unless_disarmed():
    sitl = Sitl(SitlConfig(max_sim_s=1.0, until_done=False, manual=True, speedup=1e6, param_file=None))
    sitl.run()
    v = sitl.vehicle
    assert v.arm()[0]
    ok, why = v.reboot()
    assert not ok and "disarm first" in why and NAMES[v.phase] != NAMES[IDLE]
