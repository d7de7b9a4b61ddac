"""Campaign files: validation with one-line errors, draws, distributions and samplers."""

from datetime import datetime, timedelta, timezone

import numpy as np
import pytest

from campaign.distributions import parse_distribution
from campaign.sampling import latin_hypercube, sobol_indices, unit_samples
from campaign.spec import CampaignError, campaign_from_dict, load_campaign

TZ = timezone(timedelta(hours=8))


def base(**extra) -> dict:
    raw = {"name": "t", "samples": 4, "sampler": "random", "seed": 5, "params": {"ASC_CEIL_M": 300.0},
           "inputs": [{"key": "film.solar_absorptivity", "dist": "uniform", "low": 0.1, "high": 0.16},
                      {"param": "DP_REF_PA", "dist": "normal", "mean": 350.0, "std": 5.0}]}
    raw.update(extra)
    return raw


@pytest.mark.parametrize("name", ["quick", "paper-claims"])
def test_builtin_examples_load(name):
    spec = load_campaign(name)
    assert spec.name == name and len(spec.draws()) == spec.flights
    assert spec.flights == (8 if name == "quick" else 16 * (6 + 2))


def test_draws_are_deterministic_and_apply_to_their_targets():
    a, b = campaign_from_dict(base()), campaign_from_dict(base())
    assert a.digest == b.digest and a.draws() == b.draws()
    c = campaign_from_dict(base(seed=6))
    assert c.digest != a.digest and c.draws() != a.draws()
    for d in a.draws():
        assert set(d.overrides) == {"film.solar_absorptivity"} and 0.1 <= d.overrides["film.solar_absorptivity"] <= 0.16
        assert d.params["ASC_CEIL_M"] == 300.0 and d.params["DP_REF_PA"] == d.inputs["DP_REF_PA"]
    assert len({d.seed for d in a.draws()}) == 4  # each flight its own sensor-noise seed


@pytest.mark.parametrize("patch, words", [
    ({"bogus": 1}, "unknown key bogus"),
    ({"sampler": "grid"}, "sampler = 'grid' is not valid"),
    ({"samples": 0}, "samples = 0 is out of range"),
    ({"scenario": "missing.toml"}, "scenario = 'missing.toml'"),
    ({"overrides": {"film.nope": 1}}, "unknown scenario key 'film.nope'"),
    ({"params": {"NOPE": 1}}, "params.NOPE = 1: unknown parameter NOPE"),
    ({"inputs": [{"key": "film.nope", "dist": "uniform", "low": 0, "high": 1}]}, "unknown scenario key"),
    ({"inputs": [{"key": "film.solar_absorptivity", "param": "ECS_KP", "dist": "uniform", "low": 0, "high": 1}]},
     "exactly one of key"),
    ({"inputs": [{"key": "film.solar_absorptivity", "dist": "beta"}]}, "dist = 'beta' is not valid"),
    ({"inputs": [{"key": "film.solar_absorptivity", "dist": "uniform", "low": 0.2}]}, "missing key high"),
    ({"inputs": [{"key": "film.solar_absorptivity", "dist": "uniform", "low": 0.2, "high": 0.1}]}, "must be < high"),
    ({"inputs": [{"key": "film.solar_absorptivity", "dist": "normal", "mean": 0.9, "std": 0.1}]},
     "the distribution reaches"),
    ({"inputs": [{"param": "ECS_N", "dist": "uniform", "low": 1, "high": 30}]}, "out of range: ECS_N"),
    ({"inputs": [{"key": "film.solar_absorptivity", "dist": "choice", "values": [0.1, 0.2], "weights": [1]}]},
     "weights = [1] must be 2 numbers"),
    ({"inputs": [{"key": "site.launch_time", "dist": "date_range", "start": "2026-01-01", "end": "2026-02-01"}]},
     "must be a TOML date-time with UTC offset"),
    ({"faults": [{"name": "f", "probability": 0.5}]}, "changes nothing"),
    ({"faults": [{"name": "f", "probability": 1.5, "params": {"ECS_KP": 0.0}}]}, "probability = 1.5 is out of range"),
    ({"success": {"dp_band_pa": [400, 300]}}, "success.dp_band_pa"),
    ({"success": {"nope": 1}}, "unknown key success.nope"),
])
def test_bad_campaign_is_one_line(patch, words):
    with pytest.raises(CampaignError) as e:
        campaign_from_dict(base(**patch), "c.toml")
    assert words in str(e.value) and "\n" not in str(e.value) and str(e.value).startswith("c.toml")


def test_unknown_builtin_names_the_examples():
    with pytest.raises(CampaignError, match="built-in: paper-claims, quick"):
        load_campaign("no-such-campaign")


def test_fault_draws_follow_their_probability():
    spec = campaign_from_dict(base(samples=400, faults=[{"name": "weak_valve", "probability": 0.25,
                                                         "params": {"ECS_KP": 0.005}}]))
    drawn = [d.faults["weak_valve"] for d in spec.draws()]
    assert 0.18 < np.mean(drawn) < 0.32
    assert all((d.params.get("ECS_KP") == 0.005) == d.faults["weak_valve"] for d in spec.draws())


def test_fault_entries_pass_to_the_scenario_loader():
    """A fault entry is one scenario [[faults]] table, checked by the loader at load time (no second schema)."""
    raw = base(faults=[{"name": "f", "probability": 0.5, "entry": {"kind": "nope"}}])
    with pytest.raises(CampaignError, match="faults\\[0\\].entry refused by the scenario"):
        campaign_from_dict(raw, "c.toml")


def test_distributions_map_quantiles():
    u = np.linspace(0.0, 1.0, 101)
    d = parse_distribution("x", {"dist": "truncnormal", "mean": 4.4, "std": 0.1, "low": 4.2, "high": 4.6})
    v = [d.ppf(x) for x in u]
    assert min(v) >= 4.2 and max(v) <= 4.6 and np.all(np.diff(v) >= 0) and abs(d.ppf(0.5) - 4.4) < 1e-3
    ln = parse_distribution("x", {"dist": "lognormal", "median": 2.0, "sigma": 0.5})
    assert abs(ln.ppf(0.5) - 2.0) < 1e-9 and ln.ppf(0.84) > 3.0
    ch = parse_distribution("x", {"dist": "choice", "values": ["a", "b"], "weights": [3, 1]})
    assert [ch.ppf(x) for x in (0.1, 0.74, 0.76, 0.99)] == ["a", "a", "b", "b"]
    dr = parse_distribution("x", {"dist": "date_range", "start": datetime(2026, 3, 1, tzinfo=TZ),
                                  "end": datetime(2026, 3, 11, tzinfo=TZ), "daily_window_h": [6.0, 10.0]})
    times = [dr.ppf(x) for x in np.linspace(0, 1, 500)]
    assert all(6 <= t.hour < 10 or (t.hour == 10 and t.minute == 0) for t in times)
    assert {t.day for t in times} == set(range(1, 11)) and times == sorted(times)


def test_latin_hypercube_fills_every_stratum():
    n, d = 20, 5
    x = latin_hypercube(n, d, np.random.default_rng(3))
    for j in range(d):
        assert sorted(np.floor(x[:, j] * n).astype(int)) == list(range(n))
    y = unit_samples("lhs", n, d, seed=1)
    assert np.array_equal(y, unit_samples("lhs", n, d, seed=1)) and not np.array_equal(y, unit_samples("lhs", n, d, 2))


def test_sobol_recovers_ishigami_indices():
    from SALib.test_functions import Ishigami

    u = unit_samples("sobol", 1024, 3, seed=7)
    assert u.shape == (1024 * 5, 3)
    y = Ishigami.evaluate(-np.pi + 2 * np.pi * u)
    res = sobol_indices(y, 3, seed=7)
    s1, st = [0.3139, 0.4424, 0.0], [0.5576, 0.4424, 0.2437]  # analytic values (a = 7, b = 0.1)
    assert np.allclose(res["S1"], s1, atol=0.06) and np.allclose(res["ST"], st, atol=0.06)
    assert all(c < 0.15 for c in res["S1_conf"] + res["ST_conf"])


def test_drawn_fault_entry_reaches_the_flown_scenario():
    from plant.overrides import with_overrides

    leak = {"kind": "leak", "target": "helium", "magnitude": 1e-4, "at_s": 600.0}
    spec = campaign_from_dict(base(samples=40, faults=[{"name": "he_leak", "probability": 0.5, "entry": leak}]))
    draws = spec.draws()
    assert 0 < sum(d.faults["he_leak"] for d in draws) < 40
    for d in draws[:6]:
        flown = with_overrides(spec.scenario, d.overrides)
        assert [(f.target, f.kind, f.magnitude) for f in getattr(flown, "faults", ())] == \
            ([("helium", "leak", 1e-4)] if d.faults["he_leak"] else [])


@pytest.mark.parametrize("workers", ["0", "-3", "100000"])
def test_cli_refuses_a_worker_count_outside_its_range_before_starting_a_cluster(workers, tmp_path, capsys):
    from campaign.cli import main as campaign_main

    assert campaign_main(["run", "quick", "--out", str(tmp_path / "out"), "--workers", workers]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--workers must be in [1, " in err[0] and not (tmp_path / "out").exists()


def test_report_of_a_folder_without_a_campaign_writes_nothing(tmp_path, capsys):
    from campaign.cli import main as campaign_main

    assert campaign_main(["report", str(tmp_path / "none")]) == 2
    assert "not a campaign results folder" in capsys.readouterr().err and not (tmp_path / "none").exists()


def test_cli_refuses_a_scheduler_nobody_listens_on_at_once(tmp_path, capsys):
    import socket

    from campaign.cli import main as campaign_main

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    assert campaign_main(["run", "quick", "--out", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--scheduler tcp://127.0.0.1:{port}: " in err[0] and not (tmp_path / "out").exists()
