"""A small campaign on a real distributed LocalCluster: determinism, failures, resume, a killed worker, report."""

import json
import os
import shutil
import time

import pandas as pd
import pytest

from campaign.cli import main as campaign_main
from campaign.report import wilson_interval, write_report
from campaign.runner import local_cluster, run_campaign
from campaign.spec import CampaignError, campaign_from_dict
from campaign.store import read_flights, read_tracks
from campaign.task import NONDETERMINISTIC

pytestmark = pytest.mark.timeout(300)

# Short climbs (100 m, then a 10 s hold settle) on a 4 x 8 membrane grid: well under a second each.
# thrust.min_n = 900 with thrust.max_n = 800 is a draw the scenario loader refuses: a failing flight.
MINI = """
name = "mini"
seed = 11
samples = 2
sampler = "sobol"
max_sim_s = 900.0
track_period_s = 60.0
[overrides]
"membrane.rows" = 4
"membrane.cols" = 8
[params]
ASC_CEIL_M = 100.0
ASC_A_START = 0.05
HOLD_SETTLE_S = 10.0
[success]
ceiling_within_h = 1.0
no_abort = true
[[inputs]]
key = "thrust.min_n"
dist = "choice"
values = [0.0, 900.0]
[[inputs]]
key = "thrust.max_n"
dist = "choice"
values = [1000.0, 800.0]
"""


def _spec():
    import tomllib

    return campaign_from_dict(tomllib.loads(MINI), "mini.toml")


def _table(d) -> pd.DataFrame:
    df = read_flights(d)
    return df.drop(columns=[c for c in (*NONDETERMINISTIC, "part") if c in df]).reset_index(drop=True)


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    with local_cluster(2) as cluster:
        with Client(cluster) as c:
            yield c


@pytest.fixture(scope="module")
def reference(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    stats = run_campaign(_spec(), out, client=client, progress=False)
    assert stats.flown == 8 and stats.already_done == 0 and stats.lost == 0
    return out


def test_same_seed_same_table_and_failures_recorded(client, reference, tmp_path):
    ref = _table(reference)
    assert list(ref["sample_index"]) == list(range(8))
    errors = ref[ref["status"] == "error"]
    assert 0 < len(errors) < 8, "the design holds both refused and flyable draws"
    assert all("thrust.min_n" in e and "\n" not in e for e in errors["error"])
    assert not errors["success"].any() and errors["time_to_ceiling_s"].isna().all()
    ok = ref[ref["status"] == "ok"]
    nominal = ok[ok["x.thrust.min_n"] == 0.0]  # (900 N minimum thrust may trip the firmware's thrust failsafe)
    assert len(nominal) and nominal["reached_ceiling"].all() and (nominal["time_to_ceiling_s"] < 900).all()
    run_campaign(_spec(), tmp_path, client=client, progress=False)
    pd.testing.assert_frame_equal(_table(tmp_path), ref)
    t1, t2 = read_tracks(reference), read_tracks(tmp_path)
    assert set(t1["sample_index"]) == set(ok["sample_index"])
    pd.testing.assert_frame_equal(t1.drop(columns="part"), t2.drop(columns="part"))


def test_rerun_keeps_completed_flights(client, reference, tmp_path):
    shutil.copytree(reference, tmp_path, dirs_exist_ok=True)
    parts = sorted((tmp_path / "flights").glob("part-*.parquet"))
    removed = len(pd.read_parquet(parts[-1]))
    parts[-1].unlink()  # as if the run had been killed before its last batch
    stats = run_campaign(_spec(), tmp_path, client=client, progress=False)
    assert stats.already_done == 8 - removed and stats.flown == removed
    pd.testing.assert_frame_equal(_table(tmp_path), _table(reference))
    assert run_campaign(_spec(), tmp_path, client=client, progress=False).flown == 0


def test_killed_worker_costs_only_its_flights(client, reference, tmp_path):
    before = set(client.scheduler_info(n_workers=-1)["workers"])
    killed = []

    def kill_one_busy_worker(row):
        if killed:
            return
        busy = [w for w, keys in client.processing().items() if keys]
        if busy:
            killed.append(busy[0])
            try:  # the worker dies mid-flight: its comm closes instead of answering
                client.run(os._exit, 1, workers=[busy[0]])
            except Exception:  # noqa: BLE001 - CommClosedError and the like
                pass

    stats = run_campaign(_spec(), tmp_path, client=client, progress=False, on_row=kill_one_busy_worker, batch_rows=1)
    assert killed and stats.lost == 0 and stats.flown == 8
    pd.testing.assert_frame_equal(_table(tmp_path), _table(reference))
    deadline = time.monotonic() + 60  # the nanny brings the worker back (outer bound only)
    while len(client.scheduler_info(n_workers=-1)["workers"]) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    after = set(client.scheduler_info(n_workers=-1)["workers"])
    assert killed[0] in before and killed[0] not in after


def test_other_campaign_in_same_folder_is_refused(reference):
    import tomllib

    raw = tomllib.loads(MINI)
    raw["seed"] = 12
    with pytest.raises(CampaignError, match="holds campaign 'mini'"):
        run_campaign(campaign_from_dict(raw, "other.toml"), reference, progress=False)


def test_report_from_results(reference, tmp_path):
    out = write_report(reference, tmp_path / "rep")
    for name in ("summary.md", "summary.json", "histograms.png", "envelopes.png", "scatter.png", "sobol.png"):
        assert (out / name).stat().st_size > 0, name
    s = json.loads((out / "summary.json").read_text())
    df = read_flights(reference)
    k, n = int(df["success"].sum()), len(df)
    assert s["success"]["k"] == k and s["success"]["n"] == n
    assert s["success"]["wilson95"] == pytest.approx(list(wilson_interval(k, n)))
    assert s["flights_error"] == int((df["status"] == "error").sum())
    assert set(s["sobol"]["success"]) == {"thrust.min_n", "thrust.max_n"}
    assert s["sobol"]["time_to_ceiling_s"] == {"skipped": "missing values"} or "note" in s["sobol"]["time_to_ceiling_s"]
    assert s["sobol"]["dp_max_pa"] == {"skipped": "missing values"}  # refused draws have no ΔP
    assert "Success:" in (out / "summary.md").read_text()


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_cli_joins_a_scheduler_and_resumes(client, reference, tmp_path, capsys):
    f = tmp_path / "mini.toml"
    f.write_text(MINI)
    addr = client.scheduler.address
    out = tmp_path / "out"
    assert campaign_main(["run", str(f), "--out", str(out), "--scheduler", addr, "--no-progress"]) == 0
    assert campaign_main(["run", str(f), "--out", str(out), "--scheduler", addr, "--no-progress", "--report"]) == 0
    err = capsys.readouterr().err
    assert "8 kept from before, 0 flown" in err and (out / "report" / "summary.md").exists()
    pd.testing.assert_frame_equal(_table(out), _table(reference))
    assert campaign_main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "no such campaign file" in capsys.readouterr().err
