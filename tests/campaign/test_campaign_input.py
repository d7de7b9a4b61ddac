"""Campaign input from outside: the name that becomes a folder, damaged result parts."""

import json

import pytest

from campaign.spec import CampaignError, campaign_from_dict


@pytest.mark.parametrize("name", ["../../../../tmp/x", "/tmp/x", "a/b", "a\\b", "..", ".hidden", "a\nb", "a\x00b",
                                  "x" * 101])
def test_a_name_that_is_not_one_plain_folder_name_is_refused(name):
    with pytest.raises(CampaignError) as e:
        campaign_from_dict({"name": name, "samples": 1}, "c.toml")
    msg = str(e.value)
    assert msg.startswith("c.toml: name = ") and "\n" not in msg


def test_cli_refuses_an_escaping_name_before_writing_anything(tmp_path, capsys, monkeypatch):
    from campaign.cli import main as campaign_main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.toml").write_text('name = "../escaped"\nsamples = 1\n')
    assert campaign_main(["run", "c.toml", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "name = '../escaped'" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"] and not (tmp_path.parent / "escaped").exists()


def test_plain_names_still_load():
    assert campaign_from_dict({"name": "sweep 2026-09 v1.2", "samples": 1}, "c.toml").name == "sweep 2026-09 v1.2"


def _deep_or_huge(tmp_path, kind):
    p = tmp_path / f"{kind}.toml"
    p.write_text('name = "t"\n' + ("x = " + "[" * 100000 + "]" * 100000 if kind == "deep" else "#" + "x" * (17 << 20))
                 + "\n")
    return p


@pytest.mark.parametrize("kind, words", [("deep", "nested too deeply"), ("huge", "larger than")])
def test_a_campaign_file_nested_too_deeply_or_huge_is_one_line(tmp_path, kind, words, capsys):
    from campaign.cli import main as campaign_main

    assert campaign_main(["check", str(_deep_or_huge(tmp_path, kind))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


def test_a_campaign_file_that_is_not_a_regular_file_is_refused(capsys):
    from campaign.cli import main as campaign_main

    assert campaign_main(["check", "/dev/zero"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a regular file" in err[0]


def _results(tmp_path):
    """A results folder of two parts (samples 0-1, 2-3) of recorded (error) rows, written without a cluster."""
    from campaign.store import ResultStore
    from campaign.task import failed_row

    spec = campaign_from_dict({"name": "t", "samples": 4, "sampler": "random"}, "t.toml")
    store = ResultStore(tmp_path, spec)
    draws = spec.draws()
    for pair in (draws[:2], draws[2:]):
        store.write([failed_row(spec, d, "error", "ValueError: drawn to fail", 0.1) for d in pair], [])
    part = tmp_path / "flights" / "part-00000.parquet"
    part.write_bytes(part.read_bytes()[:500])  # like head -c 500: no footer
    return spec, part


def test_resume_sets_a_damaged_part_aside_and_flies_its_flights_again(tmp_path, caplog):
    from campaign.store import ResultStore

    spec, part = _results(tmp_path)
    head = part.read_bytes()
    store = ResultStore(tmp_path, spec)
    with caplog.at_level("WARNING", logger="campaign.store"):
        assert store.completed() == {2, 3}  # samples 0 and 1 are flown again
    assert "flights/part-00000.parquet" in caplog.text
    assert not part.exists() and (part.parent / "part-00000.parquet.damaged").read_bytes() == head
    store.write([{"campaign_hash": spec.digest, "sample_index": 0, "status": "ok"}], [])
    assert (part.parent / "part-00002.parquet").exists()  # a new number: the damaged part is never overwritten


def test_resume_keeps_only_the_columns_it_needs_and_the_newest_row_of_a_sample(tmp_path):
    """completed() must not turn every summary of a large campaign into Python objects (about 1 GB at 10^6
    flights): the wide columns of the parts stay in Arrow; superseded and lost rows still decide."""
    import tracemalloc

    from campaign.store import ResultStore

    spec = campaign_from_dict({"name": "t", "samples": 4, "sampler": "random"}, "t.toml")
    store = ResultStore(tmp_path, spec)
    wide = "x" * 20_000
    store.write([{"campaign_hash": spec.digest, "sample_index": i, "status": "ok", "note": wide} for i in range(500)]
                + [{"campaign_hash": spec.digest, "sample_index": 500, "status": "lost", "note": wide}], [])
    store.write([{"campaign_hash": spec.digest, "sample_index": 7, "status": "lost", "note": wide},
                 {"campaign_hash": "other", "sample_index": 8, "status": "ok", "note": wide}], [])
    tracemalloc.start()
    try:
        done = store.completed()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert done == set(range(500)) - {7, 8}  # 7: its newest row is lost; 8: another campaign's row is newest
    assert peak < 2_000_000  # the notes alone are 10 MB as Python strings


def test_report_skips_a_damaged_part_and_says_so(tmp_path, caplog):
    from campaign.cli import main as campaign_main

    _results(tmp_path)
    with caplog.at_level("WARNING", logger="campaign.store"):
        assert campaign_main(["report", str(tmp_path)]) == 0
    assert "flights/part-00000.parquet is damaged, skipped" in caplog.text
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    assert summary["damaged_parts"] == ["flights/part-00000.parquet"] and summary["flights_recorded"] == 2
    assert "Damaged result parts, not counted:** flights/part-00000.parquet" in (
        tmp_path / "report" / "summary.md").read_text()


def test_ctrl_c_from_the_terminal_is_one_line_while_workers_fly(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = tmp_path / "out"
    # A session of its own: the terminal's Ctrl-C reaches every process of the group, the workers too.
    p = subprocess.Popen([sys.executable, "-m", "campaign", "run", "quick", "--workers", "1", "--out", str(out),
                          "--no-progress"], cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    try:
        while not list((out / "flights").glob("part-*.parquet")):  # flights are flying on the worker
            assert p.poll() is None, p.communicate()
            time.sleep(0.05)
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
    assert p.returncode == 130 and err.strip().splitlines() == [
        "airship-campaign: interrupted; rerun the same command to resume"], err
