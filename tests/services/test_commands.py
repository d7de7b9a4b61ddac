"""COMMAND_LONG/INT, one ACK per request, duplicates and retransmissions."""

from svc_kit import ARMED, ABORT, ASCENT, HOLD, M, make_harness


def _acks(h, cmd, ticks=5):
    h.step(ticks)
    return [m for m in h.gcs.take("COMMAND_ACK") if m.command == cmd]


def test_arm_without_gcs_heartbeat_is_accepted_and_brings_the_link_up():
    """MAVSDK arms right after it connects, before its first HEARTBEAT: the command proves the link."""
    h = make_harness()
    try:
        h.wait_for("HEARTBEAT")
        assert not h.link.link_up
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_ACCEPTED
        assert h.link.link_up and h.vehicle.phase == ARMED
        assert not [m for m in h.gcs.take("COMMAND_ACK") if m.command == M.MAV_CMD_COMPONENT_ARM_DISARM]
    finally:
        h.link.close()
        h.gcs.close()


def test_arm_needs_healthy_sensors():
    h = make_harness()
    try:
        h.wait_for("HEARTBEAT")
        h.gcs.heartbeat()
        h.vehicle.sensors_ok = False
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_DENIED
        assert "sensors" in h.wait_for("STATUSTEXT", 5).text
        h.vehicle.sensors_ok = True
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_ACCEPTED
        assert h.vehicle.phase == ARMED
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        assert h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_ACCEPTED
        assert not h.vehicle.armed
    finally:
        h.link.close()
        h.gcs.close()


def test_duplicates_and_retransmissions_get_one_ack_each_and_run_once(harness):
    h = harness
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)  # network duplicate
    assert [a.result for a in _acks(h, M.MAV_CMD_COMPONENT_ARM_DISARM)] == [M.MAV_RESULT_ACCEPTED] * 2
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 15000)
    h.gcs.take("COMMAND_ACK")  # ... the ACK is "lost"; the GCS retries with confirmation 1, 2
    h.step(50)
    h.gcs.take()
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 15000, confirmation=1)
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 15000, confirmation=2)
    acks = _acks(h, M.MAV_CMD_NAV_TAKEOFF)
    assert [a.result for a in acks] == [M.MAV_RESULT_ACCEPTED] * 2  # not DENIED "already climbing"
    assert (acks[0].target_system, acks[0].target_component) == (255, 190)
    assert [c for c in h.vehicle.calls if c[0] in ("arm", "takeoff")] == [("arm",), ("takeoff", 15000.0)]
    assert h.link.stats["commands_duplicate"] == 3
    # a fresh request much later is executed again (and now DENIED: already in ASCENT)
    h.step(200, wall_per_tick_s=0.1)
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 15000)
    assert [a.result for a in _acks(h, M.MAV_CMD_NAV_TAKEOFF)] == [M.MAV_RESULT_DENIED]


def test_flight_commands(harness):
    h = harness
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 15000)
    assert h.ack(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_DENIED  # not armed
    assert "takeoff needs ARMED" in h.wait_for("STATUSTEXT", 5, pred=lambda m: "akeoff" in m.text).text
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM)
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 99000)  # above ASC_CEIL_MAX_M
    assert h.ack(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_DENIED
    # COMMAND_INT: ceiling in z
    h.gcs.send(h.gcs.mav.command_int_encode(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_TAKEOFF,
                                            0, 0, 0, 0, 0, 0, 0, 0, 12000.0))
    assert h.ack(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_ACCEPTED
    assert h.vehicle.phase == ASCENT and h.vehicle.ceiling_m == 12000.0
    h.command(M.MAV_CMD_DO_CHANGE_SPEED, 2, 0.8, -1)
    assert h.ack(M.MAV_CMD_DO_CHANGE_SPEED).result == M.MAV_RESULT_ACCEPTED and h.vehicle.climb_ref == 0.8
    for bad in ((2, 9.0), (3, 0.8), (1, -2)):  # above ASC_VMAX_MPS; descent speed; "default" (none)
        h.command(M.MAV_CMD_DO_CHANGE_SPEED, *bad)
        assert h.ack(M.MAV_CMD_DO_CHANGE_SPEED).result == M.MAV_RESULT_DENIED
    h.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, 0.9, -1)  # MAVSDK set_current_speed: the path speed is the climb
    assert h.ack(M.MAV_CMD_DO_CHANGE_SPEED).result == M.MAV_RESULT_ACCEPTED and h.vehicle.climb_ref == 0.9
    h.command(M.MAV_CMD_AIRSHIP_SET_DP_TARGET, 450, 30)
    assert h.ack(M.MAV_CMD_AIRSHIP_SET_DP_TARGET).result == M.MAV_RESULT_ACCEPTED
    assert h.vehicle.dp_target == (450.0, 30.0)
    h.command(M.MAV_CMD_AIRSHIP_SET_DP_TARGET, -5)
    assert h.ack(M.MAV_CMD_AIRSHIP_SET_DP_TARGET).result == M.MAV_RESULT_DENIED
    h.command(M.MAV_CMD_NAV_LOITER_UNLIM)
    assert h.ack(M.MAV_CMD_NAV_LOITER_UNLIM).result == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == HOLD
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_DENIED  # in flight
    h.command(M.MAV_CMD_AIRSHIP_ABORT)
    assert h.ack(M.MAV_CMD_AIRSHIP_ABORT).result == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == ABORT


def test_lost_first_transmission_then_retry_executes(harness):
    h = harness
    # confirmation 0 never arrived; the retry (confirmation 1) is the first the vehicle sees
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, confirmation=1)
    assert [a.result for a in _acks(h, M.MAV_CMD_COMPONENT_ARM_DISARM)] == [M.MAV_RESULT_ACCEPTED]
    assert h.vehicle.armed and h.link.stats["commands_duplicate"] == 0


def test_unknown_and_foreign_commands(harness):
    h = harness
    h.command(M.MAV_CMD_DO_FLIGHTTERMINATION, 1)
    assert h.ack(M.MAV_CMD_DO_FLIGHTTERMINATION).result == M.MAV_RESULT_UNSUPPORTED
    h.gcs.send(h.gcs.mav.command_long_encode(9, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    h.gcs.send(h.gcs.mav.command_long_encode(1, 77, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert _acks(h, M.MAV_CMD_COMPONENT_ARM_DISARM) == []
    assert not h.vehicle.armed
    h.gcs.send(h.gcs.mav.command_long_encode(0, 0, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert [a.result for a in _acks(h, M.MAV_CMD_COMPONENT_ARM_DISARM)] == [M.MAV_RESULT_ACCEPTED]


def test_a_fault_asked_again_is_a_second_fault_while_a_copy_or_a_retry_runs_once(harness):
    """LIST changes nothing, so a second LIST within the duplicate window is a new question. An inject asked
    again (a new frame) is a second fault; the same frame again (a network duplicate) or a retry with a higher
    confirmation is answered without a second fault."""
    h = harness
    calls = []

    class Relay:
        def request(self, params):
            calls.append(params[0])
            return True, ""

    h.vehicle.fault_relay = Relay()
    LIST, INJECT = M.AIRSHIP_FAULT_ACTION_LIST, M.AIRSHIP_FAULT_ACTION_INJECT
    h.command(M.MAV_CMD_AIRSHIP_FAULT, LIST)
    h.command(M.MAV_CMD_AIRSHIP_FAULT, LIST)
    h.command(M.MAV_CMD_AIRSHIP_FAULT, INJECT, 0, 1, 10.0)
    h.command(M.MAV_CMD_AIRSHIP_FAULT, INJECT, 0, 1, 10.0)  # asked again at once, as a script may: a second fault
    h.gcs.send_raw(h.gcs.sent_raw[-1])  # the same frame again: a network duplicate
    h.command(M.MAV_CMD_AIRSHIP_FAULT, INJECT, 0, 1, 10.0, confirmation=1)  # a retry: the ACK was lost
    assert [a.result for a in _acks(h, M.MAV_CMD_AIRSHIP_FAULT)] == [M.MAV_RESULT_ACCEPTED] * 6
    assert calls == [LIST, LIST, INJECT, INJECT]


def test_reboot_reboots_the_autopilot_only_when_asked_for_it(harness):
    h = harness
    calls = []
    h.vehicle.reboot = lambda: calls.append("reboot") or (True, "")
    cmd = M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN
    h.command(cmd, 1)
    assert [a.result for a in _acks(h, cmd)] == [M.MAV_RESULT_ACCEPTED] and calls == ["reboot"]
    h.command(cmd, 0, 1)  # the companion computer's, not ours
    h.command(cmd, 3)  # to the bootloader
    assert [a.result for a in _acks(h, cmd)] == [M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_UNSUPPORTED]
    assert calls == ["reboot"]
    h.vehicle.reboot = lambda: (False, "disarm first (now ASCENT)")
    h.step(200, wall_per_tick_s=0.1)  # past the duplicate window
    h.command(cmd, 1)
    assert [a.result for a in _acks(h, cmd)] == [M.MAV_RESULT_DENIED]
