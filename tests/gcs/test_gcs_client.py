"""The GCS Vehicle client against a scripted fake vehicle (protocols, retries, signing, gaps)."""

from __future__ import annotations

import pytest

from gcs import mission
from gcs import trajectory as profiles
from gcs.client import ClientError, load_signing_key
from gcs.linkstats import SequenceTracker
from mavlink_dialect import mavlink


def test_heartbeat_learns_target(client, make_vehicle):
    make_vehicle()
    hb = client.wait_heartbeat(5)
    assert hb.type == mavlink.MAV_TYPE_AIRSHIP
    assert (client.target_system, client.target_component) == (1, 1)


def test_wait_heartbeat_with_a_target_system_waits_for_that_vehicle(gcs_link):
    from gcs.client import VehicleClient
    from gcs.clock import WallClock
    from mavlink_dialect.transport import open_link

    client = VehicleClient(gcs_link, WallClock(), target_system=2, target_component=1)
    senders = [open_link(f"udpout:127.0.0.1:{gcs_link.address[1]}", source_system=n, source_component=1) for n in (1, 2)]
    try:
        hb = mavlink.MAVLink_heartbeat_message
        # Queued in this order before the wait: another vehicle, a ground station with sysid 2, then vehicle 2.
        senders[0].send(hb(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC, 0, 1, mavlink.MAV_STATE_STANDBY, 3))
        senders[1].send(hb(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 2, mavlink.MAV_STATE_ACTIVE, 3))
        senders[1].send(hb(mavlink.MAV_TYPE_AIRSHIP, mavlink.MAV_AUTOPILOT_GENERIC, 0, 3, mavlink.MAV_STATE_STANDBY, 3))
        m = client.wait_heartbeat(30)
        assert (m.get_srcSystem(), m.custom_mode) == (2, 3)
    finally:
        for link in senders:
            link.close()


def test_gcs_sends_heartbeats(client, make_vehicle, gcs_link):
    v = make_vehicle()
    client.wait_heartbeat(5)
    sent = []
    gcs_link.on_bytes = lambda buf, d: sent.append((d, buf[7] if buf[0] == 0xFD else None))
    client.wait_message(lambda m: False, 1.2)
    hb_out = [b for d, b in sent if d == "out" and b == 0]
    assert hb_out, "GCS must send HEARTBEAT at 1 Hz"


def test_arm_takeoff_hold_and_denials(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    assert client.takeoff(1000).name == "DENIED"  # not armed
    r = client.arm()
    assert r.ok and r.attempts == 1
    assert client.takeoff(1500).ok
    assert client.hold().ok
    assert client.set_climb_speed(99).name == "DENIED"
    assert client.command_long(12345).name == "UNSUPPORTED"
    assert client.arm(False).name == "DENIED"  # in flight


def test_command_retries_until_ack(client, make_vehicle):
    v = make_vehicle(drop_commands=2)
    client.wait_heartbeat(5)
    r = client.arm()
    assert r.ok and r.attempts == 3
    assert len(v.commands) == 3


def test_command_gives_up_without_ack(client, make_vehicle):
    make_vehicle(drop_commands=100)
    client.wait_heartbeat(5)
    client.retries = 2
    r = client.arm()
    assert not r.ok and r.name == "NO_ACK" and r.attempts == client.retries + 1


def test_params_list_get_set(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    ps = client.param_list(timeout_s=5)
    assert set(ps) >= {"ASC_CEIL_M", "DP_BAND_MIN", "CTRL_RATE_HZ"}
    assert client.param_get("DP_BAND_MAX").value == 600
    ok, pv = client.param_set("ASC_CEIL_M", 18000)
    assert ok and pv.value == 18000
    ok, pv = client.param_set("ASC_CEIL_M", 1e9)  # out of range: refused, old value kept
    assert not ok and pv.value == 18000
    with pytest.raises(ClientError):
        client.param_get("NO_SUCH_PARAM")


def test_mission_upload_download_clear(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    prof = profiles.load_profile("paper")
    mission.upload(client, profiles.to_mission(prof))
    back = profiles.from_mission(mission.download(client))
    assert back.segments == prof.segments
    mission.clear(client)
    assert mission.download(client) == []


def test_mission_upload_survives_lost_items(client, make_vehicle):
    make_vehicle(drop_mission_requests=2)
    client.wait_heartbeat(5)
    prof = profiles.load_profile("paper")
    mission.upload(client, profiles.to_mission(prof), timeout_s=0.3)
    assert profiles.from_mission(mission.download(client)).segments == prof.segments


def test_mission_upload_refused(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    bad = profiles.Profile("bad", (profiles.Segment(30000, 1.0),))  # above the fake's ceiling limit
    with pytest.raises(ClientError, match="INVALID_PARAM7"):
        mission.upload(client, profiles.to_mission(bad))


def test_message_interval(client, make_vehicle):
    v = make_vehicle(speedup=50)
    client.wait_heartbeat(5)
    assert client.set_message_interval(mavlink.MAVLINK_MSG_ID_ENVELOPE_STATUS, 10).ok
    assert v.intervals["ENVELOPE_STATUS"] == pytest.approx(0.1)
    assert client.set_message_interval(99999 % 65536, 1).name == "DENIED"


def test_signing_signs_outgoing(client, make_vehicle, tmp_path):
    v = make_vehicle()
    client.wait_heartbeat(5)
    key_file = tmp_path / "key"
    key_file.write_bytes(bytes(range(32)))
    client.setup_signing(load_signing_key(key_file))
    client.wait_message(lambda m: False, 0.2)
    assert client.arm().ok
    assert v.commands[-1] == (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, True)
    # The vehicle now signs too, and we still parse it.
    assert client.wait_heartbeat(3)


def test_signing_key_length_checked(tmp_path):
    p = tmp_path / "short"
    p.write_bytes(b"x" * 16)
    with pytest.raises(ClientError):
        load_signing_key(p)
    (tmp_path / "hex").write_text("ab" * 32 + "\n")
    assert load_signing_key(tmp_path / "hex") == b"\xab" * 32


def test_sequence_gaps_counted():
    s = SequenceTracker()
    for seq in [250, 251, 252, 255, 0, 1, 1, 5]:
        s.update(1, 1, seq)
    st = s.senders[(1, 1)]
    assert st.lost == 2 + 3 and st.duplicates == 1 and st.received == 8
    s.update(2, 1, 7)
    assert s.report()["senders"]["2/1"]["lost"] == 0
    assert 0 < s.quality < 1


def test_no_loss_on_healthy_link(client, make_vehicle):
    make_vehicle(speedup=200)
    client.wait_heartbeat(5)
    client.set_message_interval(mavlink.MAVLINK_MSG_ID_ENVELOPE_STATUS, 10)
    client.wait_message(lambda m: False, 1.0)
    assert client.seq.received > 100
    assert client.seq.lost == 0 and not client.seq.frozen_senders
    assert client.envelope_gaps.missing == 0


def test_gcs_advances_its_sequence_numbers(client, make_vehicle):
    v = make_vehicle()
    client.wait_heartbeat(5)
    for _ in range(5):
        client.hold()  # denied, but each is one frame
    seqs = v.rx_seq[-5:]
    assert len(set(seqs)) == 5 and all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:]))


def test_time_gaps_catch_bursts_sequence_numbers_miss():
    from gcs.linkstats import TimeGapTracker

    g = TimeGapTracker()
    for t in [0, 500, 1000, 1100, 1200, 1300]:  # 2 Hz, then 10 Hz
        g.update(t)
    assert g.missing == 0 and g.period_ms == 100
    g.update(1300 + 100 * 257)  # 256 lost: invisible to 8-bit sequence numbers
    assert g.missing == 256 and g.gaps == 1
