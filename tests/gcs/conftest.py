"""Fixtures for the gcs tests: a GCS link on an ephemeral port and a fake vehicle."""

from __future__ import annotations

import pytest

from gcs.client import VehicleClient
from gcs.clock import WallClock
from mavlink_dialect.transport import open_link
from fake_vehicle import FakeVehicle


@pytest.fixture
def gcs_link():
    link = open_link("udpin:127.0.0.1:0", source_system=255, source_component=190)
    try:
        yield link
    finally:
        link.close()


@pytest.fixture
def make_vehicle(gcs_link):
    made = []

    def make(**kw) -> FakeVehicle:
        v = FakeVehicle(gcs_link.address[1], **kw).start()
        made.append(v)
        return v

    try:
        yield make
    finally:
        for v in made:
            v.stop()


@pytest.fixture
def client(gcs_link):
    return VehicleClient(gcs_link, WallClock(), command_timeout_s=0.3)

