"""Airship phases as flight modes, and the state messages ground stations build on."""

import numpy as np
import pytest

from mavlink_dialect import modes
from svc_kit import ABORT, ARMED, ASCENT, HOLD, IDLE, M


def _mode_cmd(h, mode, sub=0.0, base=M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED):
    h.command(M.MAV_CMD_DO_SET_MODE, base, mode, sub)
    return h.ack(M.MAV_CMD_DO_SET_MODE).result


def test_custom_mode_round_trips_through_a_float32_param():
    for phase in range(len(modes.PHASE_NAMES)):
        cm = modes.custom_mode(phase)
        assert modes.phase_of_custom_mode(cm) == phase
        assert modes.requested_phase(int(np.float32(cm))) == phase  # MAVProxy: whole custom_mode as param2
        assert modes.requested_phase(int(float(f"{np.float32(cm):.7g}"))) == phase  # rounded to 7 digits
        assert modes.requested_phase(phase) is None  # a bare phase number is another autopilot's mode number
        assert modes.requested_phase(cm, 1) is None  # a whole custom_mode has no sub mode beside it
    # MAVSDK (PX4 layout, main/sub as param2/param3, or whole in SET_MODE)
    assert modes.requested_phase(4, 3) == HOLD and modes.requested_phase(4, 4) == ASCENT
    assert modes.requested_phase(4, 6) == ABORT
    assert modes.requested_phase(modes.px4_custom_mode(modes.Px4Mode(4, 3))) == HOLD
    assert modes.requested_phase(modes.px4_custom_mode(modes.Px4Mode(4, 3)) + 0x100) is None  # not near ours
    assert modes.requested_phase(4, 1) is None  # READY: arm/disarm decide IDLE vs ARMED
    assert modes.requested_phase(99) is None and modes.requested_phase(-1) is None
    assert modes.mode_names()[modes.custom_mode(HOLD)] == "HOLD"


def test_heartbeat_names_the_phase(harness):
    hb = harness.wait_for("HEARTBEAT")
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert modes.phase_of_custom_mode(hb.custom_mode) == harness.vehicle.phase
    assert (hb.custom_mode >> 16) & 0xFF == modes.PX4_MAIN_AUTO  # a generic client reads an AUTO mode


def test_do_set_mode_moves_through_the_phases(harness):
    h = harness
    assert _mode_cmd(h, modes.custom_mode(ARMED)) == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == ARMED
    assert _mode_cmd(h, float(np.float32(modes.custom_mode(ASCENT)))) == M.MAV_RESULT_ACCEPTED
    assert h.vehicle.phase == ASCENT
    assert _mode_cmd(h, 4, 3) == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == HOLD  # MAVSDK hold()
    assert _mode_cmd(h, modes.custom_mode(HOLD)) == M.MAV_RESULT_ACCEPTED  # already there
    assert _mode_cmd(h, modes.custom_mode(modes.DECELERATION)) == M.MAV_RESULT_DENIED  # the vehicle enters it itself
    assert _mode_cmd(h, 77) == M.MAV_RESULT_DENIED
    assert _mode_cmd(h, modes.custom_mode(ABORT), base=0) == M.MAV_RESULT_DENIED  # not a custom mode
    assert _mode_cmd(h, float("nan")) == M.MAV_RESULT_DENIED
    assert _mode_cmd(h, 4, 3.5) == M.MAV_RESULT_DENIED  # not rounded to AUTO.LOITER
    assert h.vehicle.phase == HOLD
    assert _mode_cmd(h, modes.custom_mode(ABORT)) == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == ABORT


def test_set_mode_message_gets_one_ack(harness):
    h = harness
    h.gcs.send(h.gcs.mav.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes.custom_mode(ARMED)))
    ack = h.ack(M.MAVLINK_MSG_ID_SET_MODE)
    assert ack.result == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == ARMED
    h.gcs.send(h.gcs.mav.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 12345678))
    assert h.ack(M.MAVLINK_MSG_ID_SET_MODE).result == M.MAV_RESULT_DENIED
    h.gcs.send(h.gcs.mav.set_mode_encode(9, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes.custom_mode(IDLE)))
    h.step(20)
    assert not [m for m in h.gcs.take("COMMAND_ACK")]  # another system's request: no answer


def _go_to(h, phase):
    for p in {IDLE: (), ARMED: (ARMED,), ASCENT: (ARMED, ASCENT)}[phase]:  # by the vehicle's own encodings
        assert _mode_cmd(h, modes.custom_mode(p)) == M.MAV_RESULT_ACCEPTED
    assert h.vehicle.phase == phase
    h.gcs.take()
    h.vehicle.calls.clear()


#: Other autopilots' mode numbers that a phase-number reading turned into phases, from the phase
#: where that did harm: (name, param2, param3, phase the vehicle is in).
FOREIGN_MODES = [
    ("PX4 MANUAL", 1, 0, IDLE),  # was ARMED: armed the vehicle
    ("PX4 ALTCTL", 2, 0, ARMED),  # was ASCENT: launched it (MAVSDK start_altitude_control)
    ("PX4 POSCTL", 3, 0, ASCENT),  # was DECELERATION, denied with a text naming that phase
    ("PX4 ACRO", 5, 0, ASCENT),  # was ABORT
    ("Blimp LAND", 0, 0, ARMED),  # was IDLE: disarmed
    ("Blimp MANUAL", 1, 0, IDLE),
    ("Blimp VELOCITY", 2, 0, ARMED),
    ("Blimp RTL", 4, 0, ASCENT),  # was HOLD
]


@pytest.mark.parametrize("name,mode,sub,start", FOREIGN_MODES, ids=[f[0] for f in FOREIGN_MODES])
def test_foreign_mode_numbers_are_refused(harness, name, mode, sub, start):
    h = harness
    _go_to(h, start)
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (M.MAV_MODE_FLAG_SAFETY_ARMED if start != IDLE else 0)
    assert _mode_cmd(h, mode, sub, base=base) == M.MAV_RESULT_DENIED
    text = h.wait_for("STATUSTEXT", 5).text
    assert text.startswith(f"Mode {mode}/{sub} (custom main {mode} sub {sub}) is not a "), text
    # SET_MODE, as ArduPilot-style clients send it: the same number as a whole custom_mode
    h.gcs.send(h.gcs.mav.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode))
    assert h.ack(M.MAVLINK_MSG_ID_SET_MODE).result == M.MAV_RESULT_DENIED
    assert h.vehicle.phase == start and not h.vehicle.calls


@pytest.mark.parametrize("main,start", [(1, IDLE), (2, ARMED), (5, ASCENT)])  # MANUAL, ALTCTL, ACRO
def test_px4_whole_custom_modes_of_other_modes_are_refused(harness, main, start):
    h = harness
    _go_to(h, start)
    h.gcs.send(h.gcs.mav.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main << 16))
    assert h.ack(M.MAVLINK_MSG_ID_SET_MODE).result == M.MAV_RESULT_DENIED
    assert h.wait_for("STATUSTEXT", 5).text.startswith(f"Mode {main << 16}/0 (custom main {main} sub 0)")
    assert h.vehicle.phase == start and not h.vehicle.calls


def test_own_encodings_are_accepted(harness):
    h = harness
    h.gcs.send(h.gcs.mav.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, modes.custom_mode(ARMED)))
    assert h.ack(M.MAVLINK_MSG_ID_SET_MODE).result == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == ARMED
    assert _mode_cmd(h, 4, 4) == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == ASCENT  # MAVSDK start_mission()
    loiter = modes.px4_custom_mode(modes.Px4Mode(modes.PX4_MAIN_AUTO, modes.PX4_SUB_LOITER))
    h.gcs.send(h.gcs.mav.set_mode_encode(1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, loiter))  # PX4-style SET_MODE
    assert h.ack(M.MAVLINK_MSG_ID_SET_MODE).result == M.MAV_RESULT_ACCEPTED and h.vehicle.phase == HOLD
    h.gcs.send(h.gcs.mav.set_mode_encode(1, 0, modes.custom_mode(ABORT)))  # flags only: not guessed
    assert h.ack(M.MAVLINK_MSG_ID_SET_MODE).result == M.MAV_RESULT_DENIED and h.vehicle.phase == HOLD
    assert _mode_cmd(h, float(np.float32(modes.custom_mode(ABORT)))) == M.MAV_RESULT_ACCEPTED
    assert h.vehicle.phase == ABORT


def test_state_messages(harness):
    h = harness
    ext = h.wait_for("EXTENDED_SYS_STATE")
    assert ext.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    st = h.wait_for("SYS_STATUS")
    assert st.onboard_control_sensors_health & M.MAV_SYS_STATUS_GEOFENCE  # no fence, so no breach
    assert not st.onboard_control_sensors_present & M.MAV_SYS_STATUS_GEOFENCE
    assert st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert (st.voltage_battery, st.current_battery, st.battery_remaining) == (0xFFFF, -1, -1)
    h.command(M.MAV_CMD_GET_HOME_POSITION)
    assert h.ack(M.MAV_CMD_GET_HOME_POSITION).result == M.MAV_RESULT_ACCEPTED
    home = h.wait_for("HOME_POSITION")
    assert (home.latitude, home.longitude) == (399000000, 1164000000)
    h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM)
    h.command(M.MAV_CMD_NAV_TAKEOFF)
    h.ack(M.MAV_CMD_NAV_TAKEOFF)
    h.vehicle.altitude_m = 500.0
    h.gcs.take()
    assert h.wait_for("EXTENDED_SYS_STATE").landed_state == M.MAV_LANDED_STATE_IN_AIR
    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
    assert h.wait_for("HOME_POSITION").altitude == 0  # fixed at arming, not following the climb
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 200_000)
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED  # MAVSDK asks for it


@pytest.mark.parametrize("phase,alt,expect", [
    (IDLE, 0.0, M.MAV_LANDED_STATE_ON_GROUND), (ASCENT, 0.5, M.MAV_LANDED_STATE_IN_AIR),
    (ABORT, 100.0, M.MAV_LANDED_STATE_IN_AIR), (ABORT, 0.0, M.MAV_LANDED_STATE_ON_GROUND),
    (ABORT, float("nan"), M.MAV_LANDED_STATE_IN_AIR),
])
def test_landed_state(phase, alt, expect):
    from firmware_sim.services.streams import landed_state

    assert landed_state(phase, alt) == expect
