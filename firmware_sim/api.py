"""The vehicle as the ground services see it: a ``typing.Protocol``.

:class:`~firmware_sim.vehicle.Vehicle` implements it; so must every test double that
stands in for it (tests check the signatures, so a double cannot drift from the real
API). Commands answer ``(ok, reason)``; state is read through :meth:`telemetry`
(built from the vehicle's status record and latest sensor sample).
"""

from __future__ import annotations

from typing import Callable, Protocol, runtime_checkable


@runtime_checkable
class VehicleApi(Protocol):
    params: object  # firmware_sim.params.ParamTable

    @property
    def phase(self) -> int: ...

    @property
    def armed(self) -> bool: ...

    @property
    def profile(self): ...  # firmware_sim.mission.AscentProfile

    def add_event_listener(self, fn: Callable[[int, str], None]) -> None: ...

    def arm(self) -> tuple[bool, str]: ...

    def disarm(self) -> tuple[bool, str]: ...

    def takeoff(self, ceiling_m: float | None = None) -> tuple[bool, str]: ...

    def set_climb_speed(self, v_mps: float) -> tuple[bool, str]: ...

    def hold(self) -> tuple[bool, str]: ...

    def set_dp_target(self, dp_pa: float, tau_s: float = 0) -> tuple[bool, str]: ...

    def abort(self) -> tuple[bool, str]: ...

    def set_profile(self, profile) -> tuple[bool, str]: ...

    def telemetry(self): ...  # firmware_sim.vehicle.VehicleTelemetry


def api_members() -> list[str]:
    """Names the protocol requires (methods, properties and attributes)."""
    names = [n for n in vars(VehicleApi) if not n.startswith("_")]
    return sorted(set(names) | set(VehicleApi.__annotations__))
