"""The fault contract (mavlink_dialect/faults.py): the vehicle DENIES with its reason what the plant would refuse,
and the plant's scenario table is the dialect's table."""

from __future__ import annotations

import itertools
import math

import pytest

from firmware_sim.app import Sitl, SitlConfig
from firmware_sim.clock import ManualClock
from firmware_sim.services import GroundLink
from mavlink_dialect import faults as contract
from mavlink_dialect import mavlink as M
from mavlink_dialect.transport import InprocHub, open_link
from plant import faults as plant_faults

INJECT = M.AIRSHIP_FAULT_ACTION_INJECT


# -- one table --------------------------------------------------------------------------------------------
def test_the_plants_scenario_table_is_the_dialect_table():
    assert dict(plant_faults.KINDS) == dict(contract.KINDS)
    assert set(plant_faults.TARGETS) == set(contract.TARGET_VALUES)
    assert plant_faults.SENSOR_KINDS == contract.SENSOR_KINDS
    assert dict(plant_faults.MAGNITUDE_RANGE) == dict(contract.MAGNITUDE_RANGE)
    assert plant_faults.POSITIVE_MAGNITUDE == contract.POSITIVE_MAGNITUDE
    assert plant_faults.INTEGER_MAGNITUDE == contract.INTEGER_MAGNITUDE
    for name in ("IGNORED_MAGNITUDE_RANGE", "DURATION_RANGE_S", "ONSET_TIME_RANGE_S", "ONSET_ALTITUDE_RANGE_M"):
        assert getattr(plant_faults, name) == getattr(contract, name), name
    # every kind of the dialect enum belongs to some target, and only those
    assert {k for ks in contract.KINDS.values() for k in ks} == set(contract.KIND_VALUES)


def _plant_accepts(target, kind, mag=0.0, dur=0.0, delay=0.0, alt=None) -> bool:
    """check_fault (a scenario's [[faults]] entry) on the request, the start delay as an onset time (now = 0)."""
    raw = {"target": target, "kind": kind, "magnitude": mag, "duration_s": dur}
    if alt is not None:
        raw["at_altitude_m"] = alt
    if delay != 0:
        raw["at_s"] = delay
    try:
        plant_faults.check_fault(raw, "fault")
    except plant_faults.FaultError:
        return False
    return True


def _around(*values):
    return sorted({v + d for v in values for d in (-1e-3 * max(1.0, abs(v)), 0.0, 1e-3 * max(1.0, abs(v)))})


MAGNITUDES = _around(0.0, 1.0, -1.0, 0.5, 1.5, 1e9, -1e9, *(b for r in contract.MAGNITUDE_RANGE.values() for b in r))


def test_the_dialect_refuses_exactly_what_the_plant_refuses():
    """Rules as well as tables: the plant's check_fault and the dialect's check_inject agree on every target,
    kind (valid for the target or not) and magnitude around every limit, and on durations, delays, altitudes."""
    disagree = []
    for target, kind, mag in itertools.product(contract.TARGET_VALUES, contract.KIND_VALUES, MAGNITUDES):
        if _plant_accepts(target, kind, mag) != (contract.check_inject(target, kind, mag) == ""):
            disagree.append((target, kind, mag))
    timing = itertools.product(_around(0.0, 1e7, 5.0), _around(0.0, 1e7, 5.0), [None, *_around(-500.0, 5e4, 0.0)])
    for dur, delay, alt in timing:
        if _plant_accepts("valve", "stuck_open", 0.0, dur, delay, alt) != \
                (contract.check_inject("valve", "stuck_open", 0.0, dur, delay, alt) == ""):
            disagree.append(("valve", "stuck_open", dur, delay, alt))
    assert not disagree, disagree[:10]


# -- through the vehicle's command path --------------------------------------------------------------------
class _Gcs:
    """A ground station on an in-process link to the real vehicle of a Sitl (real CommandService and relay)."""

    def __init__(self, sitl):
        hub = InprocHub()
        self.link = open_link("inproc:gcs", hub=hub, source_system=255, source_component=190)
        self.gl = GroundLink("inproc:gcs", sitl.vehicle, clock=ManualClock(), hub=hub)
        self.t_us = 0

    def command(self, *params):
        self.link.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_AIRSHIP_FAULT, 0, *params))
        for _ in range(10):
            self.t_us += 10_000
            self.gl.service(self.t_us)
            got = self.link.recv()
            acks = [m for m in got if m.get_type() == "COMMAND_ACK" and m.command == M.MAV_CMD_AIRSHIP_FAULT]
            if acks:
                texts = [m.text for m in got if m.get_type() == "STATUSTEXT"]
                return acks[0].result, "".join(t.decode() if isinstance(t, bytes) else t for t in texts)
        raise AssertionError("no COMMAND_ACK")

    def close(self):
        self.gl.close()
        self.link.close()


@pytest.fixture
def sitl_gcs():
    sitl = Sitl(SitlConfig(until_done=False, max_sim_s=3.0))
    gcs = _Gcs(sitl)
    try:
        yield sitl, gcs
    finally:
        gcs.close()
        sitl.close()


@pytest.mark.parametrize("params, reason", [
    ((INJECT, M.AIRSHIP_FAULT_TARGET_VALVE, M.AIRSHIP_FAULT_KIND_STUCK_PARTIAL, 2.0, 0, 0, 0),
     "Fault denied: magnitude 2 outside [0, 1] for stuck_partial"),
    ((INJECT, M.AIRSHIP_FAULT_TARGET_HELIUM, M.AIRSHIP_FAULT_KIND_BIAS, 1.0, 0, 0, 0),
     "Fault denied: kind 'bias' is not valid for target helium; allowed leak"),
    ((INJECT, M.AIRSHIP_FAULT_TARGET_HIL, M.AIRSHIP_FAULT_KIND_SEQ_JUMP, 1.5, 0, 0, 0),
     "Fault denied: magnitude 1.5 is not a non-zero integer for seq_jump"),
    ((INJECT, M.AIRSHIP_FAULT_TARGET_DP_PA, M.AIRSHIP_FAULT_KIND_BIAS, 5.0, 0, 0, math.inf),
     "Fault denied: onset altitude inf m outside [-500, 50000]"),
    ((INJECT, M.AIRSHIP_FAULT_TARGET_DP_PA, M.AIRSHIP_FAULT_KIND_BIAS, 5.0, -1.0, 0, 0),
     "Fault denied: duration -1 s outside [0, 1e+07]"),
])
def test_a_request_the_plant_would_refuse_is_denied_with_its_reason(sitl_gcs, params, reason):
    sitl, gcs = sitl_gcs
    result, text = gcs.command(*params)
    assert (result, text) == (M.MAV_RESULT_DENIED, reason)
    assert sitl.vehicle.fault_relay.forwarded == 0  # nothing reached the plant


def test_a_valid_request_is_accepted_and_reaches_the_plant(sitl_gcs):
    sitl, gcs = sitl_gcs
    result, text = gcs.command(INJECT, M.AIRSHIP_FAULT_TARGET_HELIUM, M.AIRSHIP_FAULT_KIND_LEAK, 0.01, 0, 0, 0)
    assert (result, text) == (M.MAV_RESULT_ACCEPTED, "")
    r = sitl.run()
    assert [t for _, _, t in r.events if t.startswith("plant: ")] == ["plant: fault #1 helium leak 0.01 now"]
    assert sitl.plant.bridge.faults.active[0].spec.magnitude == 0.01


def test_every_loss_probability_a_float32_field_can_carry_is_accepted_and_zero_is_refused():
    import struct

    def over_the_wire(x: float) -> float:  # COMMAND_LONG and AIRSHIP_FAULT carry the magnitude as float32
        return struct.unpack("<f", struct.pack("<f", x))[0]

    for p in (1e-6, 1e-9, 0.3, 1.0):
        assert over_the_wire(p) != p or p == 1.0
        assert contract.check_inject("hil", "loss", over_the_wire(p)) == "", p
        assert _plant_accepts("hil", "loss", over_the_wire(p)), p
    for p in (0.0, -0.1, 1.01, math.nan):
        assert contract.check_inject("hil", "loss", p) != "", p
        assert not _plant_accepts("hil", "loss", p), p
