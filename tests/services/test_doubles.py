"""The ground services' vehicle double must implement the same Protocol as the real Vehicle."""

import dataclasses
import inspect

import pytest

from firmware_sim.api import VehicleApi, api_members
from firmware_sim.vehicle import Vehicle, VehicleTelemetry
from svc_kit import FakeVehicle


def _shape(fn):
    sig = inspect.signature(fn)
    return [(p.name, p.kind, p.default is inspect.Parameter.empty) for p in sig.parameters.values()]


@pytest.mark.parametrize("cls", [Vehicle, FakeVehicle])
def test_implements_the_vehicle_protocol(cls):
    obj = cls()
    assert isinstance(obj, VehicleApi)
    for name in api_members():
        proto = inspect.getattr_static(VehicleApi, name, None)
        if callable(proto) and not isinstance(proto, property):
            assert _shape(getattr(cls, name)) == _shape(proto), name
    tel = obj.telemetry()
    assert isinstance(tel, VehicleTelemetry) and dataclasses.is_dataclass(tel)
