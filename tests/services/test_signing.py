"""MAVLink 2 signing: key file checks, unsigned / wrong-key / replayed
commands, param writes and mission uploads rejected and counted, --allow-unsigned-heartbeat."""

import pytest

from svc_kit import M, make_harness
from firmware_sim.services import SigningKeyError, load_signing_key
from firmware_sim.services.signing import signing_timestamp

KEY = bytes(range(32))


def _sign(gcs, key):
    gcs.mav.signing.secret_key = key
    gcs.mav.signing.sign_outgoing = True
    gcs.mav.signing.link_id = 1
    gcs.mav.signing.timestamp = signing_timestamp(1_767_225_600_000_000)


def _signed_harness(**kw):
    h = make_harness(signing_key=KEY, **kw)
    h.wait_for("HEARTBEAT")  # the GCS cannot verify yet; it only needs our address
    return h


def test_key_file_formats(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    assert load_signing_key(raw) == KEY
    hexf = tmp_path / "hex.key"
    hexf.write_text(KEY.hex() + "\n")
    assert load_signing_key(hexf) == KEY
    short = tmp_path / "short.key"
    short.write_bytes(KEY[:31])
    with pytest.raises(SigningKeyError, match="32"):
        load_signing_key(short)
    with pytest.raises(SigningKeyError):
        load_signing_key(tmp_path / "missing.key")
    with pytest.raises(ValueError, match="32 bytes"):
        make_harness(signing_key=b"short")


def test_signed_session_works_and_outgoing_is_signed():
    h = _signed_harness()
    try:
        _sign(h.gcs, KEY)
        h.gcs.heartbeat()
        h.step()
        assert h.link.link_up
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert h.ack(M.MAV_CMD_COMPONENT_ARM_DISARM).result == M.MAV_RESULT_ACCEPTED
        assert h.gcs.mav.signing.goodsig_count > 0 and h.gcs.mav.signing.badsig_count == 0
    finally:
        h.link.close()
        h.gcs.close()


def test_unsigned_wrong_key_and_replay_rejected_and_counted(tmp_path):
    h = _signed_harness(param_file=tmp_path / "p.parm")
    try:
        mav = h.gcs.mav
        # unsigned: heartbeat, command, param write, mission upload
        h.gcs.heartbeat()
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        h.gcs.send(mav.param_set_encode(1, 1, b"ECS_KP", 0.02, M.MAV_PARAM_TYPE_REAL32))
        h.gcs.send(mav.mission_count_encode(1, 1, 2, 0))
        h.step(3)
        st = h.link.stats
        assert st["rejected_unsigned"] == 4 and not h.link.link_up
        assert (st["rejected_commands"], st["rejected_param_writes"], st["rejected_mission_uploads"]) == (1, 1, 1)
        # wrong key
        _sign(h.gcs, bytes(32))
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        h.gcs.send(mav.param_set_encode(1, 1, b"ECS_KP", 0.02, M.MAV_PARAM_TYPE_REAL32))
        h.step(2)
        assert st["rejected_bad_signature"] == 2
        # right key
        _sign(h.gcs, KEY)
        h.gcs.heartbeat()
        good = bytes(h.gcs.send(mav.param_set_encode(1, 1, b"ECS_KP", 0.02, M.MAV_PARAM_TYPE_REAL32)))
        assert h.wait_for("PARAM_VALUE", 5).param_value == pytest.approx(0.02)
        # replay of that exact signed frame after the value changed back
        h.vehicle.params.set("ECS_KP", 0.01)
        h.gcs.send_raw(good)
        h.step(2)
        assert st["rejected_replay"] == 1 and h.vehicle.params.get("ECS_KP") == 0.01
        assert not any(m.get_type() == "COMMAND_ACK" for m in h.gcs.inbox)
        assert not h.vehicle.armed
    finally:
        h.link.close()
        h.gcs.close()


def test_forged_future_timestamp_does_not_lock_out_the_gcs():
    h = _signed_harness()
    try:
        forger = bytes(32)
        _sign(h.gcs, forger)
        h.gcs.mav.signing.link_id = 1
        h.gcs.mav.signing.timestamp = 2**47  # far future, same stream key as the real GCS
        h.gcs.heartbeat()
        h.step()
        _sign(h.gcs, KEY)
        h.gcs.heartbeat()
        h.step()
        assert h.link.link_up and h.link.stats["rejected_bad_signature"] == 1
    finally:
        h.link.close()
        h.gcs.close()


def test_allow_unsigned_heartbeat_only_heartbeats():
    h = _signed_harness(allow_unsigned_heartbeat=True)
    try:
        h.gcs.heartbeat()
        h.step()
        assert h.link.link_up and h.link.stats["accepted_unsigned"] == 1
        h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        h.step(2)
        assert h.link.stats["rejected_commands"] == 1 and not h.vehicle.armed
    finally:
        h.link.close()
        h.gcs.close()
