"""The campaign's records: the validated spec (:class:`CampaignSpec`), its inputs and faults, and the
flights it draws (:class:`Draw`). :mod:`campaign.spec` builds them from a campaign file."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Collection, Iterator

import numpy as np

from campaign.distributions import Distribution
from campaign.sampling import rows_for, unit_samples
from plant import Scenario
from plant.overrides import scenario_to_dict

#: above this many flights `check` and `run` say how many and what they cost (one line)
WARN_FLIGHTS = 10_000


class CampaignError(ValueError):
    """A campaign file failed validation (one line)."""


@dataclass(frozen=True)
class Input:
    name: str
    scenario_key: str | None  # dotted scenario key, or
    param: str | None  # firmware parameter name
    dist: Distribution


@dataclass(frozen=True)
class FaultDraw:
    name: str
    probability: float
    entry: dict | None  # appended to the scenario's [[faults]] list
    params: dict  # firmware/SIM parameters set when drawn


@dataclass(frozen=True)
class Success:
    ceiling_within_s: float | None
    dp_band_pa: tuple[float, float] | None
    no_abort: bool
    climb_error_max_mps: float | None  # largest |v - r_v| after the first 10 minutes


@dataclass(frozen=True)
class Draw:
    """One flight of the campaign: what it changes relative to the base."""

    index: int
    seed: int
    overrides: dict  # scenario keys
    params: dict  # firmware parameters (fixed + drawn)
    inputs: dict  # input name -> drawn value
    faults: dict  # fault name -> drawn (bool)


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    description: str
    source: str
    scenario: Scenario  # base scenario with the fixed overrides applied
    nominal: Scenario  # base scenario as loaded (vehicle constants when vehicle_config = nominal)
    overrides: dict
    params: dict
    inputs: tuple[Input, ...]
    faults: tuple[FaultDraw, ...]
    samples: int
    sampler: str
    seed: int
    vehicle_config: str
    max_sim_s: float
    track_period_s: float
    control_rate_hz: float | None
    plant_dt_s: float | None
    success: Success
    digest: str  # campaign hash: every input that changes a flight

    @property
    def flights(self) -> int:
        return rows_for(self.sampler, self.samples, len(self.inputs) + len(self.faults))

    def draws(self) -> list[Draw]:
        """The campaign's flights, in sample order (deterministic in the seed)."""
        return list(self.iter_draws())

    def iter_draws(self, skip: Collection[int] = ()) -> Iterator[Draw]:
        """The flights of :meth:`draws` one at a time, made when asked for; sample indices in ``skip``
        (flights already recorded) are left out without being drawn."""
        d = len(self.inputs) + len(self.faults)
        u = unit_samples(self.sampler, self.samples, d, self.seed)
        base_faults = list(scenario_to_dict(self.scenario).get("faults", []))
        for i, row in enumerate(u):
            if i in skip:
                continue
            overrides, params, values = {}, dict(self.params), {}
            for inp, x in zip(self.inputs, row):
                v = _plain(inp.dist.ppf(x))
                values[inp.name] = v
                if inp.param is not None:
                    params[inp.param] = v
                else:
                    overrides[inp.scenario_key] = v
            drawn, entries = {}, []
            for f, x in zip(self.faults, row[len(self.inputs):]):
                drawn[f.name] = bool(x < f.probability)
                if drawn[f.name]:
                    params.update(f.params)
                    if f.entry is not None:
                        entries.append(f.entry)
            if entries:
                overrides["faults"] = base_faults + entries
            seed = int(np.random.SeedSequence([self.seed, i]).generate_state(1)[0])
            yield Draw(i, seed, overrides, params, values, drawn)


def size_note(spec: CampaignSpec) -> str | None:
    """One line on what a campaign of more than WARN_FLIGHTS flights costs, or None."""
    n = spec.flights
    if n <= WARN_FLIGHTS:
        return None
    sim_h = n * spec.max_sim_s / 3600.0
    # bench/campaign_bench.py: a default ascent flies ~2000x real time on a worker, plus ~20 ms to set a flight up
    core_h = n * (spec.max_sim_s / 2000.0 + 0.02) / 3600.0
    return (f"{spec.name}: {n} flights ({spec.sampler}, samples = {spec.samples}) of up to {spec.max_sim_s:g} sim s "
            f"each: up to {sim_h:.3g} simulated hours, about {core_h:.2g} core-hours if every flight runs that long "
            f"(at the ~2000x real time of a default ascent), {n} result rows")


def _plain(v: Any) -> Any:
    return float(v) if isinstance(v, (np.floating, float)) and not isinstance(v, bool) else v
