"""Fault matrix: each fault kind in a short lockstep flight; detection, action and true ΔP (bench/faults_bench.py)."""

import importlib.util
import math
import sys
from pathlib import Path

import pytest

from firmware_sim.phases import ASCENT, HOLD, NAMES

_spec = importlib.util.spec_from_file_location("faults_bench", Path(__file__).resolve().parents[2] / "bench"
                                               / "faults_bench.py")
fb = importlib.util.module_from_spec(_spec)
sys.modules["faults_bench"] = fb  # its dataclasses look their module up
_spec.loader.exec_module(fb)


def _check(case, r, phases=None):
    if case.detect:
        assert r.detected_s is not None, f"{case.name}: not detected"
        assert r.detected_s <= case.within_s, f"{case.name}: detected after {r.detected_s:.1f} s"
    assert r.phase in (phases or case.phases), f"{case.name}: ended in {NAMES[r.phase]}"
    assert math.isfinite(r.dp_max_pa) and math.isfinite(r.dp_min_pa)
    if case.dp_in_band:
        assert r.dp_in_band, f"{case.name}: true dP {r.dp_min_pa:.0f}..{r.dp_max_pa:.0f} Pa"
    else:
        assert case.why_not
        # the vehicle said why: an alarm was raised on the ground link (STATUSTEXT) after onset
        assert any(text.startswith(("ALARM", "FAILSAFE")) for t, _, text in r.events if t >= r.onset_s - 0.5)


@pytest.mark.parametrize("case", fb.CASES, ids=[c.name for c in fb.CASES])
def test_fault_matrix_short_flight(case):
    _check(case, fb.run_case(case))


def test_matrix_covers_every_kind():
    from plant.faults import KINDS

    kinds = {c.fault["kind"] for c in fb.CASES}
    assert kinds == {k for ks in KINDS.values() for k in ks}


def test_no_fault_flight_raises_no_plausibility_alarm():
    from firmware_sim.app import run_sitl, SitlConfig

    r = run_sitl(SitlConfig(until_done=False, max_sim_s=fb.SHORT_S))
    assert r.alarms_ever == 0


@pytest.mark.slow
@pytest.mark.parametrize("case", fb.CASES, ids=[c.name for c in fb.CASES])
def test_fault_matrix_full_ascent(case):
    """The fault strikes at 10 km of a full ascent. Detection may take longer up there (a stuck sensor
    departs from the truth more slowly) and a failsafe hold lasts hours into the afternoon, when the gas
    cools and ΔP falls with no blower to refill the ballonet: so here the vehicle must detect the fault,
    end in an allowed phase (a tolerated fault: holding at the ceiling), and report whenever the true ΔP
    left the band."""
    r = fb.run_case(case, sim_s=fb.FULL_S, until_done=True, onset_altitude_m=fb.FULL_ONSET_M)
    if case.detect:
        assert r.detected_s is not None, f"{case.name}: not detected"
    assert r.phase in tuple(case.phases) + ((HOLD,) if ASCENT in case.phases else ()), NAMES[r.phase]
    if not r.dp_in_band:
        assert any(text.startswith(("ALARM", "FAILSAFE")) for t, _, text in r.events if t >= r.onset_s - 0.5)


@pytest.mark.parametrize("duration_s", [120.0, 0.0])  # 0: until cleared
def test_total_hil_loss_runs_the_plant_on_without_blocking(duration_s):
    """Loss 1.0 takes every frame: the plant runs on in bursts (its link still served between them) and the
    flight resumes after the fault, or, lost for good, ends at the simulated time limit instead of raising."""
    from dataclasses import replace

    from firmware_sim.app import Sitl, SitlConfig
    from firmware_sim.records import Alarm
    from plant import load_scenario
    from plant.faults import parse_faults

    sc = load_scenario()
    sc = replace(sc, faults=parse_faults([{"target": "hil", "kind": "loss", "magnitude": 1.0, "at_s": 20.0,
                                           "duration_s": duration_s}]))
    import socket

    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    # hil_timeout_s: the plant is never given up for its sim-time silence here (see test_flight_api's plant-lost tests)
    sitl = Sitl(SitlConfig(scenario=sc, until_done=False, max_sim_s=400.0, hil_timeout_s=1e6,
                           gcs_urls=[f"udpout:127.0.0.1:{gcs.getsockname()[1]}"]))
    bridge = sitl.plant.bridge
    ground, served_while_lost = sitl.ground[0], []
    service = ground.service

    def counted(t_us):  # the ground link is served between bursts of lost frames too (it can clear the fault)
        if bridge.unsent:
            served_while_lost.append(t_us)
        service(t_us)

    ground.service = counted
    try:
        r = sitl.run()
    finally:
        gcs.close()
    assert served_while_lost
    assert bridge.fault_stats["frames_lost"] >= (1000 if duration_s else 3800)
    if duration_s:
        assert r.alarms_ever & Alarm.SENSOR_TIMEOUT  # the first frame after the loss comes 120 s late
        assert sitl.hil.stats["frames"] > 2000 and sitl.clock.now_us >= 399e6  # flew on to the limit
    else:  # in lockstep the firmware's clock is the frames: it waits at 20 s while the plant runs on
        assert sitl.hil.stats["frames"] < 210 and bridge.time_us >= 400e6


def test_a_plant_that_raises_ends_the_flight_as_a_lost_plant(monkeypatch):
    """An exception inside the in-process physics: one error line, the GCS told, plant_lost, no traceback."""
    from firmware_sim.app import Sitl, SitlConfig

    sitl = Sitl(SitlConfig(until_done=False, max_sim_s=100.0))
    plant = sitl.plant.bridge.plant
    step = plant.step

    def failing(dt_s, act):
        if plant.state.time_s >= 30.0:
            raise ValueError("math domain error")
        step(dt_s, act)

    monkeypatch.setattr(plant, "step", failing)
    r = sitl.run()
    assert r.plant_lost and 29.0 <= r.sim_s <= 31.0
    assert any("plant lost: the plant's simulation failed" in text for _, _, text in r.events)
