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


def _serve_timed(h, items, lose=(), delay_s=0.0, wall_per_tick_s=None, max_steps=3000):
    """Answer each MISSION_REQUEST_INT ``delay_s`` of the link's clock after it arrives (a round trip), the
    first request of each seq in ``lose`` not at all (its item lost); until MISSION_ACK.
    Returns (ack, [(seq, link clock s, sim µs) of each request])."""
    h.gcs.send(h.gcs.mav.mission_count_encode(1, 1, len(items), 0))
    lose, due, requests = set(lose), [], []
    for _ in range(max_steps):
        h.step(wall_per_tick_s=wall_per_tick_s)
        for m in h.gcs.take():
            if m.get_type() == "MISSION_ACK":
                return m, requests
            if m.get_type() == "MISSION_REQUEST_INT":
                requests.append((m.seq, h.clock.now_s, h.time_us))
                if m.seq in lose:
                    lose.discard(m.seq)
                else:
                    due.append((h.clock.now_s + delay_s, m.seq))
        for t, seq in [d for d in due if d[0] <= h.clock.now_s]:
            due.remove((t, seq))
            h.gcs.send(_item_msg(h, seq, items[seq]))
    raise AssertionError("no MISSION_ACK")


def test_a_lost_item_is_requested_again_after_0_25_s_of_the_link_clock_whatever_the_speed_up(harness):
    h = harness
    wall = 0.001  # 10 ms of sim time per 1 ms of the link's clock: lockstep at 10x real time
    ack, requests = _serve_timed(h, _items(h, PROFILE), lose={3}, wall_per_tick_s=wall)
    assert ack.type == M.MAV_MISSION_ACCEPTED
    assert [r[0] for r in requests] == [0, 1, 2, 3, 3, 4, 5]
    (_, t0, sim0), (_, t1, sim1) = [r for r in requests if r[0] == 3]
    assert t1 - t0 == pytest.approx(missions.REREQUEST_S, abs=wall * 1.5)  # the GCS's time, not sim time
    assert (sim1 - sim0) * 1e-6 == pytest.approx(10 * missions.REREQUEST_S, abs=0.02)
    assert h.link.stats["mission_rerequests"] == 1


def test_a_loss_free_upload_is_never_requested_twice_on_a_fast_or_a_slow_link(harness):
    h = harness
    items = _items(h, PROFILE)
    ack, requests = _serve_timed(h, items)
    assert ack.type == M.MAV_MISSION_ACCEPTED and [r[0] for r in requests] == list(range(6))
    # A 0.4 s round trip, longer than REREQUEST_S: item 0 is asked twice before the first round trip is
    # measured; the duplicate item 0 that answers it gets no request of its own, and after that the wait
    # covers the round trip, in this upload and the next.
    ack, requests = _serve_timed(h, items, delay_s=0.4)
    assert ack.type == M.MAV_MISSION_ACCEPTED and [r[0] for r in requests] == [0, 0, 1, 2, 3, 4, 5]
    assert h.link.missions.rerequest_s() == pytest.approx(0.8, abs=0.05)
    ack, requests = _serve_timed(h, items, delay_s=0.4)
    assert ack.type == M.MAV_MISSION_ACCEPTED and [r[0] for r in requests] == list(range(6))
    assert h.link.stats["mission_rerequests"] == 1 and h.link.stats["mission_items_duplicate"] == 1


def _set_current(h, seq):
    h.gcs.send(h.gcs.mav.mission_set_current_encode(1, 1, seq))
    h.step(2)
    got = h.gcs.take()
    texts = [m.text for m in got if m.get_type() == "STATUSTEXT"]
    return [m.seq for m in got if m.get_type() == "MISSION_CURRENT"], texts


def test_set_current_is_accepted_within_the_current_segment_only(harness):
    h = harness  # the paper profile: 0 speed, 1 waypoint 7 km, 2 speed, 3 waypoint 20 km
    h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_MISSION_CURRENT, -1)  # answers only
    assert h.ack(M.MAV_CMD_SET_MESSAGE_INTERVAL).result == M.MAV_RESULT_ACCEPTED
    # on the ground segment 0 is current: its items are echoed as PX4 does, nothing changes
    assert _set_current(h, 0) == ([0], [])
    assert _set_current(h, 1) == ([1], [])
    current, texts = _set_current(h, 3)
    assert current == [1] and len(texts) == 1 and "segments follow altitude" in texts[0]
    h.clock.advance(missions.SET_CURRENT_REFUSAL_S)
    current, texts = _set_current(h, 9)
    assert current == [1] and len(texts) == 1 and "not in the mission" in texts[0]
    # climbing in segment 1: its items are accepted, segment 0's are behind
    h.vehicle._phase, h.vehicle.seq_current = ASCENT, 3
    h.clock.advance(missions.SET_CURRENT_REFUSAL_S)
    assert _set_current(h, 2) == ([2], [])
    assert _set_current(h, 3) == ([3], [])
    current, texts = _set_current(h, 1)
    assert current == [3] and len(texts) == 1
    assert h.vehicle.calls == []  # the vehicle was never asked to change anything


@pytest.mark.parametrize("ticks, wall_per_tick_s, most", [
    (1000, None, 11),  # 10 s in real time: at most one refusal a second (the first at once)
    (5000, 0.0002, 2),  # lockstep at 50x: 50 s of sim time, 1 s of the link's clock, 50 stream messages
])
def test_a_client_repeating_set_current_on_every_mission_current_gets_one_refusal_a_second(
        harness, ticks, wall_per_tick_s, most):
    """MAVSDK's set_current_mission_item repeats MISSION_SET_CURRENT on every MISSION_CURRENT whose seq is
    not the one it asked for, with no limit: answering each at once made a loop of thousands a second."""
    h = harness
    h.gcs.send(h.gcs.mav.mission_set_current_encode(1, 1, 3))
    texts = currents = 0
    for _ in range(ticks):
        h.step(wall_per_tick_s=wall_per_tick_s)
        for m in h.gcs.take():
            if m.get_type() == "MISSION_CURRENT":
                currents += 1
                assert m.seq == 1
                h.gcs.send(h.gcs.mav.mission_set_current_encode(1, 1, 3))
            elif m.get_type() == "STATUSTEXT" and "set-current" in m.text.lower():
                texts += 1
    sim_s = ticks * h.dt_us * 1e-6
    assert 1 <= texts <= most
    assert currents <= sim_s * 1.05 + 1 + texts  # the 1 Hz stream goes on, plus the refusals
    assert currents >= sim_s * 0.9
