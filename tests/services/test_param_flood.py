"""A PARAM_SET flood: no file write for an unchanged value, at most one save per SAVE_INTERVAL_S and nothing lost
at close; a backlog that outlives the tick's time budget is discarded instead of stalling later requests."""

import socket

from svc_kit import M, connected, make_harness
from firmware_sim.services import link as link_mod
from firmware_sim.services import params as params_mod


def _count_saves(h, monkeypatch):
    saves = []
    svc = h.link.params
    real = svc.save
    monkeypatch.setattr(svc, "save", lambda: (saves.append(h.vehicle.params.get("ECS_KD")), real()))
    return saves


def test_setting_the_current_value_writes_nothing(tmp_path, monkeypatch):
    path = tmp_path / "p.parm"
    with connected(make_harness(param_file=path)) as h:
        saves = _count_saves(h, monkeypatch)
        kd = h.vehicle.params.get("ECS_KD")
        for _ in range(50):
            h.gcs.send(h.gcs.mav.param_set_encode(1, 1, b"ECS_KD", kd, M.MAV_PARAM_TYPE_REAL32))
        h.step(3)
        assert len(h.gcs.take("PARAM_VALUE")) == 50  # every set is still answered
        assert saves == [] and not path.exists()


def test_changes_are_saved_at_most_once_per_interval_and_kept_at_close(tmp_path, monkeypatch):
    path = tmp_path / "p.parm"
    h = make_harness(param_file=path)
    try:
        h.connect()
        saves = _count_saves(h, monkeypatch)
        values = [round(0.001 + i * 1e-5, 6) for i in range(40)]
        for v in values:  # 40 different values within a few ticks of 10 ms
            h.gcs.send(h.gcs.mav.param_set_encode(1, 1, b"ECS_KD", v, M.MAV_PARAM_TYPE_REAL32))
            h.step()
        assert h.vehicle.params.get("ECS_KD") == values[-1]
        ticks_s = 40 * h.dt_us * 1e-6
        assert 1 <= len(saves) <= ticks_s / params_mod.SAVE_INTERVAL_S + 1
        assert saves[0] == values[0]  # the first change is saved at the end of its own tick
    finally:
        h.link.close()
        h.gcs.close()
    assert f"ECS_KD {values[-1]!r}" in path.read_text()  # the last change was saved at close


def test_a_flood_of_costly_sets_is_discarded_once_it_outlives_the_budget(harness):
    h = harness
    real = h.link._dispatch["PARAM_SET"]

    def costly(msg):  # each set costs 190 µs of the link's clock (a file write per set did)
        h.clock.advance(190e-6)
        real(msg)

    h.link._dispatch["PARAM_SET"] = costly
    kd = h.vehicle.params.get("ECS_KD")
    msg = bytes(h.gcs.mav.param_set_encode(1, 1, b"ECS_KD", kd, M.MAV_PARAM_TYPE_REAL32).pack(h.gcs.mav))
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(400):  # one set per datagram, far more than one budget handles
            raw.sendto(msg, h.gcs.peer)
    finally:
        raw.close()
    h.step(3)
    assert h.link.stats["rx_dropped_datagrams"] > 0
    assert h.link.stats["rx_msgs"] < 400
    # the flood is over: the queue holds nothing stale, a request is answered on the next tick
    h.gcs.take()
    h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert h.ack(M.MAV_CMD_REQUEST_MESSAGE, max_steps=2).result == M.MAV_RESULT_ACCEPTED


def test_a_slow_tick_keeps_the_rest_of_its_batch(harness):
    h = harness
    real = h.link._dispatch["COMMAND_LONG"]

    def slow(msg):
        h.clock.advance(1e-3)  # 4 commands fill the budget; a tick still handles RX_MIN_MSGS
        real(msg)

    h.link._dispatch["COMMAND_LONG"] = slow
    n = link_mod.RX_MIN_MSGS + 10
    for i in range(n):
        h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, confirmation=i % 256)
    h.step(4)
    acks = [m for m in h.gcs.take("COMMAND_ACK") if m.command == M.MAV_CMD_REQUEST_MESSAGE]
    assert len(acks) == n
    assert h.link.stats["rx_dropped"] == h.link.stats["rx_dropped_datagrams"] == 0


def test_a_lost_serial_ground_link_stops_only_itself(tmp_path, caplog):
    import os

    from firmware_sim.services import GroundLink
    from svc_kit import FakeVehicle

    master, slave = os.openpty()
    vehicle = FakeVehicle()
    gl = GroundLink(f"serial:{os.ttyname(slave)}:115200", vehicle, param_file=tmp_path / "p.parm")
    try:
        gl.service(10_000)
        os.close(master)  # the ground station's end hangs up
        for t in range(2, 6):
            gl.service(t * 10_000)  # no exception: the firmware keeps flying
        vehicle.params.set("ECS_KD", 0.003)
        gl.service(60_000)
        assert sum("serial link lost" in r.getMessage() for r in caplog.records) == 1
    finally:
        gl.close()
        os.close(slave)
    assert "ECS_KD 0.003" in (tmp_path / "p.parm").read_text()  # saved though the link is gone
