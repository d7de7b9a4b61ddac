"""PARAM protocol (paced list, read, validated set, persistence)."""

import pytest

from svc_kit import FakeVehicle, M, make_harness


def _collect_list(h, drop=()):
    h.gcs.send(h.gcs.mav.param_request_list_encode(1, 1))
    got = {}
    for _ in range(60):
        h.step()
        for m in h.gcs.take("PARAM_VALUE"):
            if m.param_index not in drop:
                got[m.param_index] = m
    return got


def test_list_is_paced_and_complete(harness):
    h = harness
    n = len(h.vehicle.params.defs)
    h.gcs.send(h.gcs.mav.param_request_list_encode(1, 1))
    h.step()
    first = h.gcs.take("PARAM_VALUE")
    assert 0 < len(first) < n  # paced: not all in one tick
    got = _collect_list(h)
    assert sorted(got) == list(range(n))
    for i, m in got.items():
        d = h.vehicle.params.defs[i]
        assert (m.param_id, m.param_count, m.param_type) == (d.name, n, M.MAV_PARAM_TYPE_REAL32)
        assert m.param_value == pytest.approx(h.vehicle.params.get(d.name))


def test_lost_values_are_read_back_by_index_and_name(harness):
    h = harness
    got = _collect_list(h, drop={3, 7})
    assert 3 not in got and 7 not in got
    h.gcs.send(h.gcs.mav.param_request_read_encode(1, 1, b"", 3))
    m = h.wait_for("PARAM_VALUE", 5)
    assert m.param_index == 3 and m.param_id == h.vehicle.params.defs[3].name
    name = h.vehicle.params.defs[7].name
    h.gcs.send(h.gcs.mav.param_request_read_encode(1, 1, name.encode(), -1))
    m = h.wait_for("PARAM_VALUE", 5)
    assert (m.param_index, m.param_id) == (7, name)
    h.gcs.send(h.gcs.mav.param_request_read_encode(1, 1, b"NO_SUCH_PARAM", -1))
    assert "NO_SUCH_PARAM" in h.wait_for("STATUSTEXT", 5).text


def test_set_validated_and_persisted(tmp_path):
    path = tmp_path / "p.parm"
    h = make_harness(param_file=path)
    try:
        h.connect()
        mav = h.gcs.mav
        h.gcs.send(mav.param_set_encode(1, 1, b"ECS_KP", 0.02, M.MAV_PARAM_TYPE_REAL32))
        m = h.wait_for("PARAM_VALUE", 5)
        assert (m.param_id, m.param_value) == ("ECS_KP", pytest.approx(0.02))
        assert h.vehicle.params.get("ECS_KP") == pytest.approx(0.02)
        assert "ECS_KP 0.02" in path.read_text()
        h.step(3)
        assert not h.gcs.take("PARAM_VALUE")  # exactly one reply
        # out of range -> unchanged, current value echoed, STATUSTEXT why
        h.gcs.send(mav.param_set_encode(1, 1, b"ECS_KP", 5.0, M.MAV_PARAM_TYPE_REAL32))
        m = h.wait_for("PARAM_VALUE", 5)
        assert m.param_value == pytest.approx(0.02)
        assert "ECS_KP unchanged" in h.wait_for("STATUSTEXT", 5).text
        # wrong type for a float param
        h.gcs.send(mav.param_set_encode(1, 1, b"ECS_KP", 0.03, M.MAV_PARAM_TYPE_INT32))
        assert h.wait_for("PARAM_VALUE", 5).param_value == pytest.approx(0.02)
        assert "wrong type" in h.wait_for("STATUSTEXT", 5).text
        # int param: non-integral rejected, integral accepted as INT32 or REAL32
        h.gcs.send(mav.param_set_encode(1, 1, b"ABRT_ON_BAL", 0.5, M.MAV_PARAM_TYPE_REAL32))
        assert h.wait_for("PARAM_VALUE", 5).param_value == 1.0
        h.gcs.send(mav.param_set_encode(1, 1, b"ABRT_ON_BAL", 0.0, M.MAV_PARAM_TYPE_INT32))
        assert h.wait_for("PARAM_VALUE", 5, pred=lambda m: m.param_value == 0.0)
        h.gcs.send(mav.param_set_encode(1, 1, b"NOPE", 1.0, M.MAV_PARAM_TYPE_REAL32))
        h.step(2)
        assert not h.gcs.take("PARAM_VALUE")
        # not for us
        h.gcs.send(mav.param_set_encode(7, 1, b"ECS_KP", 0.05, M.MAV_PARAM_TYPE_REAL32))
        h.step(2)
        assert h.vehicle.params.get("ECS_KP") == pytest.approx(0.02)
        assert h.link.stats["param_sets"] == 2 and h.link.stats["param_sets_rejected"] == 4
    finally:
        h.link.close()
        h.gcs.close()
    # restart: a new vehicle + link load the file
    h2 = make_harness(param_file=path, vehicle=FakeVehicle())
    try:
        assert h2.vehicle.params.get("ECS_KP") == pytest.approx(0.02)
        assert h2.vehicle.params.get("ABRT_ON_BAL") == 0.0
    finally:
        h2.link.close()
        h2.gcs.close()


def test_change_from_elsewhere_is_announced(harness):
    h = harness
    h.vehicle.params.set("DP_REF_PA", 400.0)
    h.step()
    m = h.wait_for("PARAM_VALUE", 5)
    assert (m.param_id, m.param_value) == ("DP_REF_PA", 400.0)


def test_two_ground_stations_share_one_table(tmp_path):
    a = make_harness(param_file=tmp_path / "p.parm")
    b = make_harness(param_file=tmp_path / "p.parm", vehicle=a.vehicle)
    try:
        a.connect()
        b.connect()
        a.gcs.send(a.gcs.mav.param_set_encode(1, 1, b"DP_REF_PA", 420.0, M.MAV_PARAM_TYPE_REAL32))
        a.step()
        b.step()
        assert [m.param_value for m in a.gcs.take("PARAM_VALUE")] == [420.0]  # one reply to the setter
        assert [m.param_value for m in b.gcs.take("PARAM_VALUE")] == [420.0]  # the other GCS is told
        a.vehicle.arm()
        a.step()
        b.step()
        assert any("ARMED" in m.text for m in a.gcs.take("STATUSTEXT"))
        assert any("ARMED" in m.text for m in b.gcs.take("STATUSTEXT"))
        b.link.close()
        a.vehicle.disarm()  # events after close are dropped, not raised
    finally:
        a.link.close()
        a.gcs.close()
        b.gcs.close()


def test_set_that_would_cross_its_partner_is_refused(harness):
    h = harness
    mav = h.gcs.mav
    h.gcs.send(mav.param_set_encode(1, 1, b"THR_MIN_N", 1500.0, M.MAV_PARAM_TYPE_REAL32))  # THR_MAX_N is 1000
    m = h.wait_for("PARAM_VALUE", 5)
    assert (m.param_id, m.param_value) == ("THR_MIN_N", 0.0)
    h.step(2)
    text = "".join(s.text for s in h.gcs.take("STATUSTEXT"))  # chunked at 50 bytes
    assert "THR_MIN_N unchanged" in text and "THR_MAX_N" in text
    h.gcs.send(mav.param_set_encode(1, 1, b"DP_BAND_MAX", 200.0, M.MAV_PARAM_TYPE_REAL32))  # below DP_BAND_MIN 300
    assert h.wait_for("PARAM_VALUE", 5).param_value == 600.0
    assert h.vehicle.params.get("THR_MIN_N") == 0.0 and h.vehicle.params.get("DP_BAND_MAX") == 600.0
    assert h.link.stats["param_sets_rejected"] == 2
