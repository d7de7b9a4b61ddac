"""Input from outside the plant: launch times the sun model cannot take, scenario files that are not
files, are huge or nested too deeply, and Ctrl-C."""
import os
import sys
from pathlib import Path

import pytest

from plant import DEFAULT_SCENARIO_PATH, ScenarioError, load_scenario
from plant.cli import main

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = "launch_time = 2026-09-23T08:00:00+08:00"


def _scenario(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _launch(tmp_path, when):
    return _scenario(tmp_path, DEFAULT_SCENARIO_PATH.read_text().replace(LAUNCH, f"launch_time = {when}", 1))


def _one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("when", ["0001-01-01T00:00:00+14:00", "9999-12-31T23:59:00+00:00", "1899-12-31T23:59:59Z",
                                  "2201-01-01T00:00:00Z", '"0001-01-01T00:00:00+14:00"'])
def test_a_launch_time_outside_the_sun_model_is_refused(tmp_path, when, capsys):
    p = _launch(tmp_path, when)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert "site.launch_time" in str(e.value) and "out of range" in str(e.value) and "\n" not in str(e.value)
    assert main(["open-loop", "--scenario", str(p), "--valve-opening", "0", "--thrust-n", "0",
                 "--duration-s", "120"]) == 2
    assert "site.launch_time" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize("when", ["1900-01-01T00:00:00Z", "2200-12-31T23:59:00+00:00", "1900-01-01T10:00:00+10:00"])
def test_the_ends_of_the_range_fly(tmp_path, when, capsys):
    p = _launch(tmp_path, when)
    assert main(["open-loop", "--scenario", str(p), "--valve-opening", "0", "--thrust-n", "0",
                 "--duration-s", "120", "--dt-s", "1", "--json"]) == 0, capsys.readouterr().err


@pytest.mark.parametrize("when", ["0001-01-01T00:00:00+14:00", "9999-12-31T23:59:00-14:00", "1899-12-31T23:59:59Z"])
def test_sun_refuses_a_time_outside_its_model(when, capsys):
    assert main(["sun", "--lat-deg", "24", "--lon-deg", "118", "--time", when]) == 2
    assert "--time" in _one_line(capsys.readouterr().err)


def test_a_scenario_that_is_not_a_regular_file_is_refused(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for p in ("/dev/zero", fifo, tmp_path):
        with pytest.raises(ScenarioError, match="is not a regular file"):
            load_scenario(p)


def test_a_huge_scenario_is_refused_and_a_large_one_loads(tmp_path):
    base = DEFAULT_SCENARIO_PATH.read_text()
    assert load_scenario(_scenario(tmp_path, base + "#" + "x" * (10 << 20) + "\n", "large.toml")).name == "default"
    with pytest.raises(ScenarioError, match="larger than"):
        load_scenario(_scenario(tmp_path, base + "#" + "x" * (16 << 20) + "\n", "huge.toml"))


@pytest.mark.parametrize("nest", ["[", "{a = "])
def test_a_scenario_nested_too_deeply_is_one_line(tmp_path, nest, capsys):
    close = {"[": "]", "{a = ": "}"}[nest]
    p = _scenario(tmp_path, DEFAULT_SCENARIO_PATH.read_text() + "\n[extra]\nx = " + nest * 100000 + "1" * (nest != "[")
                  + close * 100000 + "\n")
    with pytest.raises(ScenarioError, match="nested too deeply"):
        load_scenario(p)
    assert main(["budget", "--scenario", str(p)]) == 2
    assert "nested too deeply" in _one_line(capsys.readouterr().err)


def test_ctrl_c_in_open_loop_is_one_line_and_130(monkeypatch, capsys):
    import plant

    def interrupted(self, *a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plant.Plant, "step", interrupted)
    assert main(["open-loop", "--valve-opening", "0", "--thrust-n", "0", "--duration-s", "10"]) == 130
    assert _one_line(capsys.readouterr().err) == "airship-plant: interrupted"


def test_sigint_in_a_long_open_loop_run_is_one_line_and_130(interrupted):
    # 'flying' once the first step is done: from then on the Ctrl-C lands inside main, in the run
    code = ("import sys, plant, plant.cli\n"
            "step = plant.Plant.step\n"
            "def first(self, *a):\n"
            "    plant.Plant.step = step\n"
            "    print('flying', flush=True)\n"
            "    return step(self, *a)\n"
            "plant.Plant.step = first\n"
            "sys.exit(plant.cli.main(sys.argv[1:]))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))

    def flying(p):
        assert p.stdout.readline() == "flying\n"

    interrupted([sys.executable, "-c", code, "open-loop", "--valve-opening", "0", "--thrust-n", "0",
                 "--duration-s", "172800", "--dt-s", "0.001"], flying, "airship-plant: interrupted", cwd=ROOT, env=env)
