"""Fuzzing the ground link and the HIL endpoint (hypothesis, derandomized: the same cases every run).

A few thousand cases here; ``bench/fuzz_bench.py`` runs 10^5. The invariant is in fuzz_kit.
"""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_kit as fk
from mavlink_dialect import mavlink

FAST = settings(max_examples=500, deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))
_GCS = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
_PLANT = mavlink.MAVLink(None, srcSystem=1, srcComponent=200)


@pytest.fixture(scope="module")
def ground():
    return fk.GroundFuzz()


@pytest.fixture(scope="module")
def hil():
    h = fk.HilFuzz()
    yield h
    h.close()


def test_ground_link_message_level(ground):
    @FAST
    @given(st.lists(fk.ground_messages(_GCS), min_size=1, max_size=8))
    def batch(msgs):
        ground.run_messages(msgs)

    batch()
    ground.probe()


def test_ground_link_byte_level(ground):
    frames = fk.ground_messages(_GCS).map(lambda m: bytes(m.pack(_GCS)))

    @FAST
    @given(st.lists(fk.mutated(frames), min_size=1, max_size=8))
    def batch(datagrams):
        ground.run_bytes(datagrams)

    batch()


def test_hil_endpoint_message_level(hil):
    @FAST
    @given(st.lists(fk.hil_messages(_PLANT), min_size=1, max_size=8))
    def batch(msgs):
        hil.feed([bytes(m.pack(_PLANT)) for m in msgs])

    batch()


def test_hil_endpoint_byte_level(hil):
    frames = fk.hil_messages(_PLANT).map(lambda m: bytes(m.pack(_PLANT)))

    @FAST
    @given(st.lists(fk.mutated(frames), min_size=1, max_size=8))
    def batch(datagrams):
        hil.feed(datagrams)

    batch()
