"""Full ascents as a campaign (slow): the campaign row of a flight is the flight run_flight gives."""

import pytest

from campaign.runner import local_cluster, run_campaign
from campaign.spec import campaign_from_dict
from campaign.store import read_flights, read_tracks
from firmware_sim.flight import run_flight

pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]


def test_full_ascents_on_a_local_cluster(tmp_path):
    from distributed import Client

    raw = {"name": "full", "samples": 2, "sampler": "lhs", "seed": 4, "track_period_s": 300.0,
           "success": {"ceiling_within_h": 8.0, "dp_band_pa": [340.0, 420.0], "no_abort": True},
           "inputs": [{"key": "film.solar_absorptivity", "dist": "uniform", "low": 0.12, "high": 0.14}]}
    spec = campaign_from_dict(raw, "full.toml")
    with local_cluster(2) as cluster, Client(cluster) as client:
        stats = run_campaign(spec, tmp_path, client=client, progress=False)
    assert stats.flown == 2 and stats.errors == 0
    df = read_flights(tmp_path)
    assert df["success"].all() and (df["time_to_ceiling_s"].between(7.4 * 3600, 7.8 * 3600)).all()
    draw = spec.draws()[1]
    direct = run_flight(spec.scenario, draw.params, draw.seed, overrides=draw.overrides,
                        vehicle_scenario=spec.scenario, track_period_s=300.0)
    row = df.iloc[1]
    for name in ("time_to_ceiling_s", "dp_min_pa", "dp_max_pa", "thrust_max_n", "air_exhausted_kg",
                 "gas_superheat_max_k"):
        assert row[name] == getattr(direct, name), name
    tr = read_tracks(tmp_path)
    assert tr[tr["sample_index"] == 1]["altitude_m"].tolist() == list(direct.track.altitude_m)
