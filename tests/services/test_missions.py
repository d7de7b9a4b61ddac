"""Mission upload/download/clear/current/reached, validation, lost,
duplicated and out-of-order items, timeouts and retries."""

import pytest

from svc_kit import ASCENT, DECEL, M
from firmware_sim.mission import AscentProfile, AscentSegment
from firmware_sim.services import missions

PROFILE = [(0.6, 5000.0), (1.2, 12000.0), (0.8, 18000.0)]


def _items(h, pairs, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
    out = []
    for v, alt in pairs:
        out.append((M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 2.0, v, -1.0, 0.0, 0, 0, 0.0))
        out.append((frame, M.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0, 0.0, 0, 0, alt))
    return out


def _item_msg(h, seq, it):
    frame, cmd, p1, p2, p3, p4, x, y, z = it
    return h.gcs.mav.mission_item_int_encode(1, 1, seq, frame, cmd, 0, 1, p1, p2, p3, p4, x, y, z, 0)


def _serve(h, items, max_steps=200, on_request=None):
    """Answer MISSION_REQUEST_INT until MISSION_ACK; on_request(seq) may return False to 'lose' it."""
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, len(items), 0))
    requested = []
    for _ in range(max_steps):
        h.step()
        mine = [m for m in h.gcs.inbox if m.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK")]
        h.gcs.inbox = [m for m in h.gcs.inbox if m not in mine]
        for m in mine:
            t = m.get_type()
            if t == "MISSION_REQUEST_INT":
                requested.append(m.seq)
                if on_request is None or on_request(m.seq) is not False:
                    h.gcs.send(_item_msg(h, m.seq, items[m.seq]))
            elif t == "MISSION_ACK":
                return m, requested
    raise AssertionError("no MISSION_ACK")


def _download(h, legacy=False):
    h.gcs.send(h.gcs.mav.mission_request_list_encode(1, 1, 0))
    n = h.wait_for("MISSION_COUNT", 5).count
    got = []
    for seq in range(n):
        if legacy:
            h.gcs.send(h.gcs.mav.mission_request_encode(1, 1, seq, 0))
            got.append(h.wait_for("MISSION_ITEM", 5))
        else:
            h.gcs.send(h.gcs.mav.mission_request_int_encode(1, 1, seq, 0))
            got.append(h.wait_for("MISSION_ITEM_INT", 5))
    h.gcs.send(h.gcs.mav.mission_ack_encode(1, 1, 0, 0))
    return got


def test_upload_then_download(harness):
    h = harness
    ack, requested = _serve(h, _items(h, PROFILE))
    assert ack.type == M.MAV_MISSION_ACCEPTED and requested == list(range(6))
    assert h.vehicle.profile == AscentProfile(tuple(AscentSegment(a, v) for v, a in PROFILE))
    got = _download(h)
    assert [(m.seq, m.command) for m in got] == [(i, c) for i, c in enumerate([178, 16] * 3)]
    assert [m.z for m in got[1::2]] == [5000.0, 12000.0, 18000.0]
    assert [m.param2 for m in got[0::2]] == pytest.approx([0.6, 1.2, 0.8])
    legacy = _download(h, legacy=True)
    assert [m.z for m in legacy[1::2]] == [5000.0, 12000.0, 18000.0]
    h.gcs.send(h.gcs.mav.mission_request_int_encode(1, 1, 17, 0))
    assert h.wait_for("MISSION_ACK", 5).type == M.MAV_MISSION_INVALID_SEQUENCE


def test_out_of_order_and_duplicated_items(harness):
    h = harness
    items = _items(h, PROFILE)
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, len(items), 0))
    assert h.wait_for("MISSION_REQUEST_INT", 5).seq == 0
    # a GCS that streams items out of order, with repeats
    for seq in (2, 0, 0, 5, 1, 3, 3):
        h.gcs.send(_item_msg(h, seq, items[seq]))
    h.step(2)
    reqs = [m.seq for m in h.gcs.take("MISSION_REQUEST_INT")]
    assert reqs[-1] == 4 and set(reqs) <= {0, 1, 3, 4}  # always the lowest missing seq
    h.gcs.send(_item_msg(h, 4, items[4]))
    ack = h.wait_for("MISSION_ACK", 5)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert h.link.stats["mission_items_duplicate"] == 2 and h.link.stats["mission_items_out_of_order"] >= 2
    assert h.vehicle.profile.ceiling_m == 18000.0
    # our final ACK got lost: the GCS resends the last item -> the same ACK again
    h.gcs.send(_item_msg(h, 5, items[5]))
    assert h.wait_for("MISSION_ACK", 5).type == M.MAV_MISSION_ACCEPTED


def test_lost_requests_are_repeated_then_cancelled(harness):
    h = harness
    items = _items(h, PROFILE)
    lost = {2}

    def drop_once(seq):
        if seq in lost:
            lost.discard(seq)
            return False

    ack, requested = _serve(h, items, max_steps=400, on_request=drop_once)
    assert ack.type == M.MAV_MISSION_ACCEPTED and requested.count(2) == 2
    assert h.link.stats["mission_rerequests"] == 1
    # a GCS that goes silent: MAX_RETRIES repeats, then OPERATION_CANCELLED, old mission kept
    before = h.vehicle.profile
    ack, requested = _serve(h, _items(h, [(0.5, 3000.0)]), max_steps=2000, on_request=lambda s: False)
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert requested == [0] * (1 + missions.MAX_RETRIES)
    assert h.vehicle.profile == before


@pytest.mark.parametrize("pairs, result", [
    ([(0.5, 7000.0), (9.0, 20000.0)], M.MAV_MISSION_INVALID_PARAM2),     # speed above ASC_VMAX_MPS
    ([(0.5, 7000.0), (0.01, 20000.0)], M.MAV_MISSION_INVALID_PARAM2),    # below ASC_VMIN_MPS
    ([(0.5, 7000.0), (1.0, 30000.0)], M.MAV_MISSION_INVALID_PARAM7),     # above ASC_CEIL_MAX_M
    ([(0.5, 7000.0), (1.0, 6000.0)], M.MAV_MISSION_INVALID_PARAM7),      # non-monotonic
])
def test_validation_keeps_old_mission(harness, pairs, result):
    h = harness
    before = h.vehicle.profile
    ack, _ = _serve(h, _items(h, pairs))
    assert ack.type == result
    assert h.vehicle.profile == before
    assert "Mission rejected" in h.wait_for("STATUSTEXT", 5).text
    assert h.link.stats["mission_uploads_rejected"] == 1


def test_structure_frame_and_type_errors(harness):
    h = harness
    wp_only = [(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 0, 0, 0, 0, 0, 0, 5000.0)]
    assert _serve(h, wp_only)[0].type == M.MAV_MISSION_INVALID_SEQUENCE
    assert _serve(h, _items(h, [(0.5, 5000.0)], frame=M.MAV_FRAME_GLOBAL))[0].type == M.MAV_MISSION_UNSUPPORTED_FRAME
    land = [(M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0.0)]
    assert _serve(h, land)[0].type == M.MAV_MISSION_UNSUPPORTED
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, 3, M.MAV_MISSION_TYPE_FENCE))
    ack = h.wait_for("MISSION_ACK", 5)
    assert (ack.type, ack.mission_type) == (M.MAV_MISSION_UNSUPPORTED, M.MAV_MISSION_TYPE_FENCE)
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, 10_000, 0))
    assert h.wait_for("MISSION_ACK", 5).type == M.MAV_MISSION_NO_SPACE
    h.vehicle._phase = DECEL  # the vehicle refuses a new profile while decelerating
    assert _serve(h, _items(h, PROFILE))[0].type == M.MAV_MISSION_DENIED


def test_clear_current_and_reached(harness):
    h = harness
    assert _serve(h, _items(h, PROFILE))[0].type == M.MAV_MISSION_ACCEPTED
    h.gcs.send(h.gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert h.wait_for("MISSION_ACK", 5).type == M.MAV_MISSION_ACCEPTED
    assert h.vehicle.profile == AscentProfile.paper()
    assert len(_download(h)) == 4
    # current / reached follow the vehicle's canonical item numbers
    h.vehicle._phase = ASCENT
    cur = h.wait_for("MISSION_CURRENT")
    assert (cur.seq, cur.total, cur.mission_state) == (1, 4, M.MISSION_STATE_ACTIVE)
    h.vehicle.seq_reached, h.vehicle.seq_current = 1, 3
    assert h.wait_for("MISSION_ITEM_REACHED", 60).seq == 1  # checked at 2 Hz sim time (or on a vehicle event)
    assert h.wait_for("MISSION_CURRENT", pred=lambda m: m.seq == 3)
    h.step(50)
    assert not h.gcs.take("MISSION_ITEM_REACHED")  # once only


def test_new_mission_in_flight_does_not_reannounce_reached(harness):
    h = harness
    h.vehicle._phase = ASCENT
    h.vehicle.seq_reached, h.vehicle.seq_current = 1, 3
    assert h.wait_for("MISSION_ITEM_REACHED", 60).seq == 1  # checked at 2 Hz sim time (or on a vehicle event)
    assert _serve(h, _items(h, PROFILE))[0].type == M.MAV_MISSION_ACCEPTED
    h.step(30)
    assert not h.gcs.take("MISSION_ITEM_REACHED")
    h.vehicle.seq_reached = 3
    assert h.wait_for("MISSION_ITEM_REACHED", 60).seq == 3


def test_oversized_count_ends_the_upload_in_progress(harness):
    h = harness
    before = h.vehicle.profile
    items = _items(h, PROFILE)
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, len(items), 0))
    assert h.wait_for("MISSION_REQUEST_INT", 5).seq == 0
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, missions.MAX_ITEMS + 1, 0))
    assert h.wait_for("MISSION_ACK", 5).type == M.MAV_MISSION_NO_SPACE
    assert not h.link.missions.uploading
    # the rest of the old upload is no longer taken: no request, no ACK, old mission kept
    h.gcs.take()
    for seq, it in enumerate(items):
        h.gcs.send(_item_msg(h, seq, it))
    h.step(20)
    assert not h.gcs.take("MISSION_REQUEST_INT") and not h.gcs.take("MISSION_ACK")
    assert h.vehicle.profile == before
