"""In-process stand-in for an external plant: the ONLY place firmware_sim touches ``plant``.

The default ``airship-sitl`` run needs a plant but no second process. This module
imports ``plant`` lazily and runs ``plant/hil.py``'s :class:`HilBridge` over an
``inproc:`` link pair, so the in-process path exchanges exactly the messages an
external plant would (HIL_SENSOR, HIL_GPS, ENVELOPE_SENSORS, FILM_TEMPERATURE_MAP
in; HIL_ACTUATOR_CONTROLS out), passed as objects without serialising.

:func:`vehicle_config` reads the vehicle constants a ground crew would load into
the flight computer (thrust range, valve, masses, hull volume) from a scenario.
It reads configuration, never the plant's state.

Wherever a scenario is taken, it may be a path (None = the default scenario) or
a :class:`plant.Scenario` object built in memory (e.g. by
:func:`plant.overrides.with_overrides`); :mod:`firmware_sim.flight` builds on this.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the import stays lazy at run time
    from plant import Scenario


class ConfigError(ValueError):
    """The scenario could not be loaded (one line)."""


class PlantFailed(RuntimeError):
    """The in-process plant's simulation raised (a state outside what its equations can integrate)."""


def load(source: "Path | str | Scenario | None") -> "Scenario":
    """A validated scenario from a path, None (default scenario) or a Scenario object. An object is checked
    with the rules of a file (:func:`plant.scenario_load.check_scenario`: it may come from
    ``dataclasses.replace``) and returned rebuilt, equal to it when valid."""
    from plant import Scenario, ScenarioError, load_scenario
    from plant.scenario import check_scenario

    if source is not None and not isinstance(source, (str, Path, Scenario)):
        raise ConfigError(f"scenario {source!r}: expected a TOML path, a plant.Scenario or None (default)")
    try:
        return check_scenario(source) if isinstance(source, Scenario) else load_scenario(source)
    except (ScenarioError, OSError) as exc:
        raise ConfigError(str(exc).splitlines()[0] if str(exc) else repr(exc)) from None


def vehicle_config(source: "Path | str | Scenario | None") -> dict[str, float]:
    """Parameter values (firmware_sim.params names) that describe the scenario's vehicle."""
    s = load(source)
    return {
        "THR_MIN_N": s.thrust.min_n,
        "THR_MAX_N": s.thrust.max_n,
        "VALVE_DIAM_M": s.valve.diameter_m,
        "VALVE_CD": s.valve.flow_coefficient,
        "M_HE_KG": s.helium_kg,
        "M_S_KG": s.masses.structure_kg,
        "HULL_VOL_M3": s.volume_m3,
        "R_AIR_JKGK": s.gas.r_air_jkgk,
        "R_HE_JKGK": s.gas.r_he_jkgk,
    }


class InprocPlant:
    """A plant + HilBridge on the far end of ``inproc:NAME`` of ``hub``."""

    def __init__(self, scenario: "Path | str | Scenario | None", seed: int, hub, name: str, dt_s: float = 0.1,
                 film_every_s: float = 10.0, wind_profile=None):
        from mavlink_dialect.transport import open_link
        from plant.hil import bridge_for_scenario

        self.scenario = load(scenario)
        self.link = open_link(f"inproc:{name}", source_system=1, source_component=200, hub=hub)
        self.bridge = bridge_for_scenario(self.scenario, self.link, seed=seed, dt_s=dt_s, film_every_s=film_every_s,
                                          wind_profile=wind_profile)
        self._recv = self.link.recv
        self._handle = self.bridge.handle

    def service(self) -> int:
        """Handle the firmware's pending messages (steps the plant on an actuator answer)."""
        msgs = self._recv()
        if not msgs:
            return 0
        try:
            return self._handle(msgs)
        except (ArithmeticError, ValueError) as exc:  # e.g. a math domain error deep in the physics
            raise PlantFailed(f"plant failed at t={self.bridge.time_us * 1e-6:.1f} s: "
                              f"{type(exc).__name__}: {exc}") from exc

    def lost_burst(self) -> bool:
        """A HIL loss fault took every frame of the last burst (so nothing is due from the plant)."""
        return self.bridge.unsent

    def retry_lost(self) -> None:
        """After :meth:`lost_burst`: run the plant on and try again, as the plant process does on its
        re-send timer."""
        if self.bridge.unsent:
            self.bridge.resend()

    @property
    def time_us(self) -> int:
        return self.bridge.time_us

    def close(self) -> None:
        self.link.close()


def apply_overrides(scenario: "Scenario", overrides) -> "Scenario":
    """``scenario`` with dotted keys replaced and validated again (see :mod:`plant.overrides`)."""
    from plant import ScenarioError
    from plant.overrides import with_overrides

    try:
        return with_overrides(scenario, overrides)
    except ScenarioError as exc:
        raise ConfigError(str(exc).splitlines()[0]) from None
