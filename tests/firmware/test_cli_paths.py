"""Command-line paths that are written later (--summary, --param-file) or read (--signing-key) are checked
before the flight: exit 2 with one line, never a traceback after the run."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim import cli

ROOT = Path(__file__).resolve().parents[2]


def _cli(cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "firmware_sim", "--gcs", "none", "--auto", "--lockstep",
                           "--max-sim-s", "1", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=120)


def _one_line_exit_2(r, *words):
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("airship-sitl: ") and r.stderr.strip().count("\n") == 0, r.stderr
    assert "Traceback" not in r.stderr and all(w in r.stderr for w in words), r.stderr


@pytest.mark.parametrize("summary", ["", "/proc/airship-summary.json", "DIR", "NODIR/s.json"])
def test_summary_path_that_cannot_be_written_is_refused_before_the_flight(tmp_path, summary):
    (tmp_path / "DIR").mkdir()
    r = _cli(tmp_path, "--param-file", "none", "--summary", summary)
    _one_line_exit_2(r, "--summary")
    assert "simulated" not in r.stderr  # no flight was flown


@pytest.mark.parametrize("param_file", ["NODIR/p.parm", "/proc/airship-sitl.parm", "DIR"])
def test_param_file_that_cannot_be_saved_is_refused_at_boot(tmp_path, param_file):
    (tmp_path / "DIR").mkdir()
    _one_line_exit_2(_cli(tmp_path, "--param-file", param_file), "--param-file")


def test_param_file_none_and_a_new_file_in_a_writable_folder_are_fine(tmp_path):
    for pf in ("none", "p.parm"):
        r = _cli(tmp_path, "--param-file", pf, "--summary", "s.json")
        assert r.returncode == 0, r.stderr
        assert json.loads((tmp_path / "s.json").read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]  # the probes left nothing behind


def test_signing_key_is_checked_without_a_ground_link(tmp_path):
    _one_line_exit_2(_cli(tmp_path, "--param-file", "none", "--signing-key", str(tmp_path / "missing.key")),
                     "--signing-key")


def test_summary_folder_lost_during_the_flight_prints_the_summary(tmp_path, monkeypatch, capsys):
    from firmware_sim.app import Sitl

    out = tmp_path / "out"
    out.mkdir()
    run = Sitl.run

    def run_then_lose_the_folder(self):
        result = run(self)
        shutil.rmtree(out)
        return result

    monkeypatch.setattr(Sitl, "run", run_then_lose_the_folder)
    code = cli.main(["--gcs", "none", "--auto", "--lockstep", "--max-sim-s", "1", "--param-file", "none",
                     "--summary", str(out / "s.json")])
    err = capsys.readouterr().err
    assert code == 1
    assert "Traceback" not in err and f"--summary {out / 's.json'}:" in err
    assert '"time_to_ceiling_s"' in err  # the result is not lost
