"""A plant reset (RESET flag, sim time back to 0) starts a new flight: the firmware forgets what was timed or
latched in the old one (alarm latches, stream schedule, GCS silence), while the run keeps its history."""

import socket
from dataclasses import replace

from firmware_sim.alarms import BALLONET_EMPTY
from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.phases import ABORT, ASCENT, NAMES
from mavlink_dialect import mavlink
from plant import Plant, load_scenario
from plant.faults import parse_faults

RESET_AT_S = 60.0


def _fly_with_reset(faults=(), gcs_port=None, sim_s=RESET_AT_S + 40.0):
    """The default flight, restarted at RESET_AT_S by a fresh plant on the same link (as a plant process that
    restarts does: its first frame carries RESET)."""
    sc = load_scenario()
    if faults:
        sc = replace(sc, faults=parse_faults(list(faults)))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=sim_s, until_done=False, param_file=None,
                           gcs_urls=[f"udpout:127.0.0.1:{gcs_port}"] if gcs_port else []))
    bridge = sitl.plant.bridge
    done = []

    def restart(t_us):
        if not done and t_us >= RESET_AT_S * 1e6:
            done.append(t_us)
            bridge.faults.clear(0)  # the new plant process starts without the old one's faults
            bridge.reset(Plant(load_scenario(), seed=1))

    sitl.sched.add("restart", 10.0, restart)
    return sitl, sitl.run()


def test_a_ballonet_empty_latch_clears_with_a_new_flight_and_the_new_flight_arms_and_climbs():
    # A fill reading of about 0 m3 that lasts latches BALLONET_EMPTY and aborts the first flight ...
    probe = Sitl(SitlConfig(max_sim_s=30.0, until_done=False, param_file=None))
    probe.run()
    empty = {"target": "ballonet_volume_m3", "kind": "bias", "magnitude": 0.1 - probe.vehicle.sample.ballonet_volume_m3,
             "at_s": 30.0, "duration_s": 15.0}
    sitl, r = _fly_with_reset([empty])
    texts = [text for _, _, text in r.events]
    assert any("ABORT: ballonet empty" in t for t in texts), texts
    assert any("plant reset" in t for t in texts)
    # ... and the new flight is not condemned by it: it arms, takes off and climbs.
    assert NAMES[r.phase] == NAMES[ASCENT] and not r.alarms & BALLONET_EMPTY, (NAMES[r.phase], texts[-5:])
    assert r.alarms_ever & BALLONET_EMPTY  # the run's history keeps it
    assert any("alarm cleared: ballonet empty" in t for t in texts)


def test_prearm_refuses_while_the_ballonet_latch_holds():
    from firmware_sim.prearm import arm_refusal

    sitl = Sitl(SitlConfig(max_sim_s=1.0, until_done=False, manual=True, param_file=None))
    sitl.run()
    v = sitl.vehicle
    assert arm_refusal(v.sample, False, v.alarms) == ""
    v.alarms.ballonet_empty, v.alarms.ballonet_empty_at_m = True, 12.0
    assert "ballonet read empty at 12 m" in arm_refusal(v.sample, False, v.alarms)


def test_streams_start_again_at_once_after_a_reset():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    rx.bind(("127.0.0.1", 0))
    try:
        _fly_with_reset(gcs_port=rx.getsockname()[1])
        mav = mavlink.MAVLink(None)
        rx.setblocking(False)
        env_times = []
        while True:
            try:
                data = rx.recv(65535)
            except BlockingIOError:
                break
            for m in mav.parse_buffer(data) or []:
                if m.get_type() == "ENVELOPE_STATUS":
                    env_times.append(m.time_boot_ms * 1e-3)
    finally:
        rx.close()
    restart = next(i for i in range(1, len(env_times)) if env_times[i] < env_times[i - 1])
    before, after = env_times[:restart], env_times[restart:]
    assert before[-1] >= RESET_AT_S - 1.0
    # the new flight's first 40 s are streamed at 2 Hz from its start, not silent until t passes 60 s
    assert after[0] <= 0.6 and len(after) >= 70, (after[:3], len(after))
