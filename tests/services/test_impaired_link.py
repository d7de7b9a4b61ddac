"""The GCS client and the vehicle's services finish their work over a link with 30 % loss and
200 ms latency each way (impairment on the vehicle's link URL, which runs on its sim time)."""

import time

import pytest

from svc_kit import ARMED, ASCENT, HOLD, VehicleThread
from firmware_sim.params import PARAM_DEFS
from gcs import mission, trajectory
from gcs.client import VehicleClient
from gcs.clock import WallClock
from mavlink_dialect.transport import open_link


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_params_mission_and_commands_complete_under_30_percent_loss_and_200_ms(tmp_path):
    gcs_link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    port = gcs_link.address[1]
    v = VehicleThread(f"udpout:127.0.0.1:{port}?loss=0.3&latency_ms=200&seed=3")
    client = VehicleClient(gcs_link, WallClock(), retries=10)
    try:
        marks = [time.monotonic()]
        client.wait_heartbeat(60)
        params = client.param_list(timeout_s=120)
        marks.append(time.monotonic())
        assert set(params) == {d.name for d in PARAM_DEFS}
        items = trajectory.to_mission(trajectory.Profile("t", (trajectory.Segment(5000.0, 0.6),
                                                               trajectory.Segment(12000.0, 1.2))))
        mission.upload(client, items)
        marks.append(time.monotonic())
        back = mission.download(client)
        marks.append(time.monotonic())
        assert [(i.command, i.z) for i in back] == [(i.command, i.z) for i in items]
        assert [i.param2 for i in back] == pytest.approx([i.param2 for i in items])
        for fn, phase in ((client.arm, ARMED), (lambda: client.takeoff(15000), ASCENT), (client.hold, HOLD)):
            r = fn()
            assert r.ok, r.name
            assert v.vehicle.phase == phase
        marks.append(time.monotonic())
        print("wall s: params %.1f upload %.1f download %.1f commands %.1f" % tuple(
            b - a for a, b in zip(marks, marks[1:])))
        calls = [c[0] for c in v.vehicle.calls]
        assert calls.count("arm") == 1 and calls.count("takeoff") == 1 and calls.count("hold") == 1
        st = v.gl.link.impair_stats
        assert st["tx"]["dropped"] > 0 and st["rx"]["dropped"] > 0
    finally:
        v.close()
        gcs_link.close()


@pytest.mark.timeout(120)
def test_each_command_and_param_set_is_answered_and_run_once_under_30_percent_loss_and_200_ms():
    """The fast case of the one above: retransmissions with backoff, duplicates run once."""
    gcs_link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    v = VehicleThread(f"udpout:127.0.0.1:{gcs_link.address[1]}?loss=0.3&latency_ms=200&seed=5")
    client = VehicleClient(gcs_link, WallClock(), retries=10)
    try:
        client.wait_heartbeat(60)
        for fn, phase in ((client.arm, ARMED), (lambda: client.takeoff(15000), ASCENT), (client.hold, HOLD)):
            assert fn().ok and v.vehicle.phase == phase
        ok, pv = client.param_set("DP_REF_PA", 360.0)
        assert ok and pv.value == 360.0
        calls = [c[0] for c in v.vehicle.calls]
        assert calls.count("arm") == 1 and calls.count("takeoff") == 1 and calls.count("hold") == 1
    finally:
        v.close()
        gcs_link.close()
