"""Heartbeat, identity, time sync, STATUSTEXT, MAVFTP NAK, link-up."""

import struct

from mavlink_dialect.modes import custom_mode
from svc_kit import ARMED, IDLE, M, make_harness


def test_heartbeat_identity_and_sim_time_rate(harness):
    h = harness
    h.gcs.take()
    h.step(1000, wall_per_tick_s=1e-5)  # 10 sim seconds in 10 ms of "wall": 1000x
    hbs = h.gcs.take("HEARTBEAT")
    assert 9 <= len(hbs) <= 11
    hb = hbs[-1]
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_AIRSHIP, M.MAV_AUTOPILOT_GENERIC)
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == custom_mode(IDLE) and hb.system_status == M.MAV_STATE_STANDBY
    h.vehicle.arm()
    h.step()  # at 1000x the last ticks' streams were held for one datagram: this real-time tick sends them
    h.gcs.take()
    hb = h.wait_for("HEARTBEAT")
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == custom_mode(ARMED)


def test_heartbeat_wall_floor_when_sim_stalls(harness):
    h = harness
    h.gcs.take()
    for _ in range(3):  # sim time frozen, wall time moves
        h.clock.advance(1.1)
        h.link.service(h.time_us)
    h.gcs.poll()
    assert len(h.gcs.take("HEARTBEAT")) >= 2


def test_autopilot_version_both_ways(harness):
    h = harness
    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert h.ack(M.MAV_CMD_REQUEST_MESSAGE).result == M.MAV_RESULT_ACCEPTED
    av = h.wait_for("AUTOPILOT_VERSION")
    for cap in ("MAVLINK2", "PARAM_FLOAT", "COMMAND_INT", "MISSION_INT"):
        assert av.capabilities & getattr(M, f"MAV_PROTOCOL_CAPABILITY_{cap}"), cap
    assert not av.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP
    h.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert h.ack(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES).result == M.MAV_RESULT_ACCEPTED
    assert h.wait_for("AUTOPILOT_VERSION").capabilities == av.capabilities


def test_timesync_and_system_time(harness):
    h = harness
    h.gcs.send(h.gcs.mav.timesync_encode(0, 123456789))
    ts = h.wait_for("TIMESYNC", 5)
    assert ts.ts1 == 123456789 and ts.tc1 == h.time_us * 1000  # sim time, ns
    h.gcs.send(h.gcs.mav.timesync_encode(5, 1))  # an answer, not a request: ignored
    h.step(3)
    assert not h.gcs.take("TIMESYNC")
    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_SYSTEM_TIME)
    st = h.wait_for("SYSTEM_TIME", 5)
    assert abs(st.time_unix_usec - h.clock.unix_us()) < 1_000_000
    assert abs(st.time_boot_ms - h.time_us // 1000) <= 20


def test_statustext_on_phase_change_and_long_texts(harness):
    h = harness
    h.vehicle.arm()
    txt = h.wait_for("STATUSTEXT", 5)
    assert "IDLE -> ARMED" in txt.text and txt.severity == 5
    h.link.statustext(M.MAV_SEVERITY_INFO, "x" * 120)
    h.step()
    chunks = h.gcs.take("STATUSTEXT")
    assert len(chunks) == 3 and {c.id for c in chunks} == {chunks[0].id} and chunks[0].id > 0
    assert [c.chunk_seq for c in chunks] == [0, 1, 2]
    assert "".join(c.text for c in chunks) == "x" * 120


def test_ftp_gets_nak(harness):
    h = harness
    # MAVProxy's first request: OpenFileRO "@PARAM/param.pck"
    name = b"@PARAM/param.pck"
    payload = struct.pack("<HBBBBBBI", 7, 0, 4, len(name), 0, 0, 0, 0) + name
    payload += bytes(251 - len(payload))
    h.gcs.send(h.gcs.mav.file_transfer_protocol_encode(0, 1, 1, list(payload)))
    m = h.wait_for("FILE_TRANSFER_PROTOCOL", 5)
    seq, session, opcode, size, req_opcode = struct.unpack_from("<HBBBB", bytes(m.payload))
    assert (seq, opcode, size, req_opcode) == (8, 129, 1, 4)
    assert bytes(m.payload)[12] == 10  # ERR_FileNotFound
    assert (m.target_system, m.target_component) == (255, 190)


def test_link_up_sim_or_wall(tmp_path):
    h = make_harness()
    try:
        h.wait_for("HEARTBEAT")
        assert not h.link.link_up
        h.gcs.heartbeat()
        h.step()
        assert h.link.link_up
        # 1000x: 10 sim seconds in 10 ms wall -> still up (wall clause)
        h.step(1000, wall_per_tick_s=1e-5)
        assert h.link.link_up
        # real time: 6 sim s and 6 wall s without a GCS heartbeat -> down
        h.step(600)
        assert not h.link.link_up
        # slow sim (sim stalled, wall moving): 4 wall s, 0.04 sim s -> up by the sim clause
        h.gcs.heartbeat()
        h.step(4, wall_per_tick_s=1.0)
        assert h.link.link_up
    finally:
        h.link.close()
        h.gcs.close()


def test_only_a_ground_stations_heartbeat_brings_the_link_up(tmp_path):
    # As PX4 counts them: a camera, a companion computer or another vehicle on the same link must not keep
    # the GCS-loss failsafe quiet once the ground station has gone.
    h = make_harness()
    try:
        h.wait_for("HEARTBEAT")
        for mav_type in (M.MAV_TYPE_CAMERA, M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_TYPE_AIRSHIP, M.MAV_TYPE_GENERIC):
            h.gcs.send(h.gcs.mav.heartbeat_encode(mav_type, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
            h.step()
            assert not h.link.link_up, mav_type
        assert h.link.stats["gcs_heartbeats"] == 0
        h.gcs.heartbeat()
        h.step()
        assert h.link.link_up and h.link.stats["gcs_heartbeats"] == 1
    finally:
        h.link.close()
        h.gcs.close()


def test_ping_is_answered_to_its_sender_with_its_seq_and_time(harness):
    h = harness
    h.gcs.send(h.gcs.mav.ping_encode(123_456_789, 42, 0, 0))
    pong = h.wait_for("PING")
    assert (pong.time_usec, pong.seq, pong.target_system, pong.target_component) == (123_456_789, 42, 255, 190)
    h.gcs.send(h.gcs.mav.ping_encode(1, 43, 1, 1))  # an answer addressed to us: not answered again
    h.step(20)
    assert not h.gcs.take("PING")


def test_autopilot_version_carries_no_text_as_its_custom_version(harness):
    h = harness
    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert list(h.wait_for("AUTOPILOT_VERSION").flight_custom_version) == [0] * 8
