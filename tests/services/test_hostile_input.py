"""Hostile values and floods on the ground link: exactly one reply per request, never a
clamped ACCEPTED, bounded work per tick, mission re-request timing, signing bounds."""

import math
import os
import socket

import pytest

from svc_kit import ARMED, IDLE, M, connected, make_harness
from firmware_sim.services import link as link_mod
from firmware_sim.services import missions
from firmware_sim.services.signing import signing_timestamp

FLT_MAX = 3.4028234663852886e38
HOSTILE = (FLT_MAX, -FLT_MAX, math.nan, math.inf, -math.inf, 1e30)


@pytest.fixture
def real_vehicle():
    from firmware_sim.params import default_table
    from firmware_sim.vehicle import Vehicle

    with connected(make_harness(vehicle=Vehicle(default_table()))) as h:
        yield h


def _replies(h, types, ticks=5):
    h.step(ticks)
    return [m for m in h.gcs.take() if m.get_type() in types]


@pytest.mark.parametrize("value", HOSTILE)
@pytest.mark.parametrize("cmd, slot", [
    (M.MAV_CMD_COMPONENT_ARM_DISARM, 0), (M.MAV_CMD_NAV_TAKEOFF, 6), (M.MAV_CMD_DO_CHANGE_SPEED, 1),
    (M.MAV_CMD_AIRSHIP_SET_DP_TARGET, 0), (M.MAV_CMD_AIRSHIP_SET_DP_TARGET, 1),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, 0), (M.MAV_CMD_SET_MESSAGE_INTERVAL, 1), (M.MAV_CMD_GET_MESSAGE_INTERVAL, 0),
    (M.MAV_CMD_REQUEST_MESSAGE, 0), (12345, 3),
])
def test_every_command_gets_one_ack_and_no_clamped_accept(real_vehicle, cmd, slot, value):
    h = real_vehicle
    params = [0.0] * 7
    if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
        params[0] = 2.0
    if cmd in (M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_CMD_REQUEST_MESSAGE):
        params[0] = float(M.MAVLINK_MSG_ID_ENVELOPE_STATUS)
    params[slot] = value
    h.gcs.take()
    before = (h.vehicle.params.values(), h.vehicle.profile, h.vehicle.phase)
    h.command(cmd, *params)
    acks = [m for m in _replies(h, ("COMMAND_ACK",)) if m.command == cmd]
    assert len(acks) == 1
    assert acks[0].result != M.MAV_RESULT_ACCEPTED, (cmd, slot, value)
    assert (h.vehicle.params.values(), h.vehicle.profile, h.vehicle.phase) == before


@pytest.mark.parametrize("ceiling", [math.inf, -math.inf])
def test_takeoff_to_an_infinite_ceiling_is_denied(harness, ceiling):
    h = harness
    h.vehicle.arm()
    h.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, ceiling)
    assert h.ack(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_DENIED
    assert h.vehicle.phase == ARMED


@pytest.mark.parametrize("value", HOSTILE)
def test_param_set_with_hostile_value_gets_one_param_value_and_changes_nothing(harness, value):
    h = harness
    before = h.vehicle.params.values()
    h.gcs.send(h.gcs.mav.param_set_encode(1, 1, b"DP_REF_PA", value, M.MAV_PARAM_TYPE_REAL32))
    replies = _replies(h, ("PARAM_VALUE",))
    assert [(m.param_id, m.param_value) for m in replies] == [("DP_REF_PA", 350.0)]
    assert h.vehicle.params.values() == before


def _upload_one(h, make_item):
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, 2, 0))
    req = h.wait_for("MISSION_REQUEST_INT", 5)
    assert req.seq == 0
    h.gcs.send(make_item(0))
    h.step(3)
    return [m for m in h.gcs.take() if m.get_type() in ("MISSION_ACK", "MISSION_REQUEST_INT")]


@pytest.mark.parametrize("lat, result", [
    (math.nan, M.MAV_MISSION_INVALID_PARAM5_X), (math.inf, M.MAV_MISSION_INVALID_PARAM5_X),
    (1e30, M.MAV_MISSION_INVALID_PARAM5_X), (FLT_MAX, M.MAV_MISSION_INVALID_PARAM5_X),
])
def test_legacy_mission_item_with_bad_latitude_is_refused_once_and_download_still_works(harness, lat, result):
    h = harness
    before = h.vehicle.profile
    replies = _upload_one(h, lambda seq: h.gcs.mav.mission_item_encode(
        1, 1, seq, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 2.0, 0.5, -1, 0, lat, 0.0, 0.0, 0))
    assert [(m.get_type(), m.type) for m in replies] == [("MISSION_ACK", result)]
    assert h.vehicle.profile == before
    h.gcs.send(h.gcs.mav.mission_request_list_encode(1, 1, 0))
    n = h.wait_for("MISSION_COUNT", 5).count
    for seq in range(n):
        h.gcs.send(h.gcs.mav.mission_request_int_encode(1, 1, seq, 0))
        assert h.wait_for("MISSION_ITEM_INT", 5).seq == seq


@pytest.mark.parametrize("value", HOSTILE)
def test_mission_item_int_with_hostile_floats_gets_one_final_ack(harness, value):
    h = harness
    before = h.vehicle.profile
    replies = _upload_one(h, lambda seq: h.gcs.mav.mission_item_int_encode(
        1, 1, seq, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 2.0, value, -1, 0, 0, 0, 0.0, 0))
    if replies and replies[0].get_type() == "MISSION_REQUEST_INT":  # item kept; finish with a waypoint
        h.gcs.send(h.gcs.mav.mission_item_int_encode(1, 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                                     M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, 0, 0, 5000.0, 0))
        replies = _replies(h, ("MISSION_ACK",))
    assert len(replies) == 1 and replies[0].type == M.MAV_MISSION_INVALID_PARAM2
    assert h.vehicle.profile == before


def test_latitude_beyond_90_degrees_in_mission_item_int_is_refused(harness):
    h = harness
    replies = _upload_one(h, lambda seq: h.gcs.mav.mission_item_int_encode(
        1, 1, seq, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 2.0, 0.5, -1, 0, 2_000_000_000, 0, 0.0, 0))
    assert [(m.get_type(), m.type) for m in replies] == [("MISSION_ACK", M.MAV_MISSION_INVALID_PARAM5_X)]


def test_mission_rerequests_back_off_from_0_25_s_and_cancel_after_about_10_s(harness):
    h = harness
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, 2, 0))
    times, ack = [], None
    for _ in range(2000):  # 10 ms ticks on the link's clock: 20 s at most
        h.step()
        for m in h.gcs.take():
            if m.get_type() == "MISSION_REQUEST_INT":
                times.append(h.clock.now_s)
            elif m.get_type() == "MISSION_ACK":
                ack = (m.type, h.clock.now_s)
        if ack:
            break
    assert ack is not None and ack[0] == M.MAV_MISSION_OPERATION_CANCELLED
    assert len(times) == 1 + missions.MAX_RETRIES
    gaps = [b - a for a, b in zip(times, times[1:])]
    assert gaps == pytest.approx([0.25, 0.25, 0.25, 0.5, 1.0, 1.5, 1.5, 1.5, 1.5], abs=0.02)
    assert ack[1] - times[0] == pytest.approx(9.75, abs=0.12)  # each of 10 waits ends on a 10 ms tick


def test_a_flood_is_bounded_per_tick_and_counted(harness):
    h = harness
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        hb = bytes(h.gcs.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(h.gcs.mav))
        burst = hb * 40  # 40 messages per datagram
        for _ in range(400):
            raw.sendto(burst, h.gcs.peer)
        before = h.link.stats["rx_msgs"]
        for _ in range(100):  # wait until the datagrams are in the vehicle's socket buffer
            h.step()
            if h.link.stats["rx_msgs"] > before:
                break
        handled = h.link.stats["rx_msgs"] - before
        assert 0 < handled <= link_mod.RX_MSG_BUDGET
        assert h.link.stats["rx_dropped"] + h.link.stats["rx_dropped_datagrams"] > 0
        h.step(50)
        per_tick = (h.link.stats["rx_msgs"] - before) / 51
        assert per_tick <= link_mod.RX_MSG_BUDGET
        # the queue was emptied: a command sent now is answered on the next tick
        h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert h.ack(M.MAV_CMD_REQUEST_MESSAGE, max_steps=3).result == M.MAV_RESULT_ACCEPTED
    finally:
        raw.close()


def test_one_byte_fd_datagram_swallows_nothing(harness):
    h = harness
    h.gcs.send_raw(b"\xfd")
    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert h.ack(M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_ACCEPTED
    assert h.link.stats["rx_truncated"] == 1


def test_truncated_datagram_does_not_eat_the_next_command(harness):
    h = harness
    for _ in range(20):
        frame = bytes(h.gcs.mav.command_long_encode(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                                     M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
                      .pack(h.gcs.mav))
        h.gcs.send_raw(frame[:9])
        h.gcs.send_raw(frame)
    acks = [m for m in _replies(h, ("COMMAND_ACK",), ticks=10) if m.command == M.MAV_CMD_REQUEST_MESSAGE]
    assert len(acks) == 20


def test_signed_frame_a_year_ahead_cannot_lock_out_a_correctly_timed_stream():
    from svc_kit import Gcs

    key = bytes(range(1, 33))
    h = make_harness(signing_key=key)
    other = Gcs(sysid=254)
    try:
        h.wait_for("HEARTBEAT")
        s = h.gcs.mav.signing
        s.secret_key, s.sign_outgoing, s.link_id = key, True, 1
        s.timestamp = signing_timestamp(h.clock.unix_us() + 365 * 86400 * 10**6)
        h.gcs.heartbeat()
        h.step()
        assert h.link.stats["rejected_future"] == 1 and not h.link.link_up
        # a new stream, correctly timed, from another station with the key
        other.peer = h.gcs.peer
        o = other.mav.signing
        o.secret_key, o.sign_outgoing, o.link_id = key, True, 2
        o.timestamp = signing_timestamp(h.clock.unix_us())
        other.heartbeat()
        h.step()
        assert h.link.link_up and h.link.stats["rejected_replay"] == 0
    finally:
        h.link.close()
        h.gcs.close()
        other.close()


def test_all_zero_key_refused_and_readable_key_file_warned(tmp_path, caplog):
    from mavlink_dialect.signing_key import SigningKeyError, load_signing_key

    zero = tmp_path / "zero.key"
    zero.write_bytes(bytes(32))
    with pytest.raises(SigningKeyError, match="all zeros"):
        load_signing_key(zero)
    with pytest.raises(ValueError, match="all zeros"):
        make_harness(signing_key=bytes(32))
    key = tmp_path / "k.key"
    key.write_bytes(bytes(range(32)))
    os.chmod(key, 0o600)
    caplog.clear()
    load_signing_key(key)
    assert not [r for r in caplog.records if "readable" in r.getMessage()]
    os.chmod(key, 0o644)
    load_signing_key(key)
    assert [r for r in caplog.records if "readable by other users" in r.getMessage()]


def test_nothing_changes_on_the_vehicle_while_hostile_requests_are_refused(harness):
    h = harness
    before = (h.vehicle.params.values(), h.vehicle.profile, h.vehicle.phase)
    for v in HOSTILE:
        h.command(M.MAV_CMD_AIRSHIP_SET_DP_TARGET, v, 0)
        h.gcs.send(h.gcs.mav.param_set_encode(1, 1, b"ECS_KP", v, M.MAV_PARAM_TYPE_REAL32))
        h.step(2)
    assert (h.vehicle.params.values(), h.vehicle.profile, h.vehicle.phase) == before
    assert h.vehicle.phase == IDLE


class _SlowClock:
    """A ManualClock whose every read costs 10 ms: each service call runs out of its time budget."""

    def __init__(self, clock):
        self.clock = clock

    def monotonic_s(self):
        self.clock.advance(0.01)
        return self.clock.monotonic_s()

    def unix_us(self):
        return self.clock.unix_us()


def test_a_slow_tick_defers_requests_instead_of_dropping_them(harness):
    h = harness
    h.link.clock = _SlowClock(h.clock)
    for i in range(link_mod.RX_BATCH + 6):  # more than one batch, far below a flood
        h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, confirmation=i % 256)
    acks = [m for m in _replies(h, ("COMMAND_ACK",), ticks=10) if m.command == M.MAV_CMD_REQUEST_MESSAGE]
    assert len(acks) == link_mod.RX_BATCH + 6
    assert h.link.stats["rx_dropped"] == h.link.stats["rx_dropped_datagrams"] == 0
