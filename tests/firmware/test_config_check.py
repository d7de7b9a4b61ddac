"""A SitlConfig is checked where it enters: the API raises SitlError, the command line exits 2 with one line."""

import dataclasses

import numpy as np
import pytest

from firmware_sim import cli
from firmware_sim.app import Sitl, SitlConfig, SitlError
from firmware_sim.config_check import config_errors

GOOD = SitlConfig(max_sim_s=1.0, param_file=None)

BAD = [
    ("seed", -1), ("seed", 2**64), ("seed", 1.5), ("seed", True),
    ("speedup", 0.0), ("speedup", float("inf")), ("speedup", float("nan")),
    ("max_sim_s", float("nan")), ("max_sim_s", -5.0), ("max_sim_s", "10"),
    ("plant_dt_s", 0.0), ("plant_dt_s", float("nan")), ("plant_dt_s", 1e9),
    ("hil_timeout_s", float("nan")), ("hil_timeout_s", 0.0), ("hil_timeout_s", float("inf")),
    ("record_hz", -1.0), ("record_hz", float("nan")),
    ("sysid", 0), ("sysid", 256), ("compid", -1),
    ("gcs_urls", "udpout:127.0.0.1:14550"), ("hil_url", 5), ("param_overrides", ["A=1"]),
]


@pytest.mark.parametrize("field,value", BAD)
def test_a_bad_field_is_refused_by_name_before_anything_opens(field, value):
    cfg = dataclasses.replace(GOOD, **{field: value})
    errors = config_errors(cfg)
    assert len(errors) == 1 and errors[0].startswith(field) and "\n" not in errors[0]
    with pytest.raises(SitlError, match=f"^{field} "):
        Sitl(cfg)


@pytest.mark.parametrize("field,value", [("seed", np.int64(7)), ("seed", 2**64 - 1), ("max_sim_s", float("inf")),
                                         ("max_sim_s", 0.0), ("plant_dt_s", 0.05), ("sysid", np.uint8(255))])
def test_edge_values_that_can_run(field, value):
    assert config_errors(dataclasses.replace(GOOD, **{field: value})) == []


def test_several_problems_are_counted_in_the_one_line():
    with pytest.raises(SitlError, match=r"^seed -1: .* \(and 2 more\)$"):
        Sitl(dataclasses.replace(GOOD, seed=-1, sysid=0, plant_dt_s=0.0))


@pytest.mark.parametrize("argv,flag", [
    (["--seed", "-1"], "--seed -1"), (["--max-sim-s", "nan"], "--max-sim-s nan"),
    (["--plant-dt-s", "1e9"], "--plant-dt-s"), (["--hil-timeout-s", "nan"], "--hil-timeout-s nan"),
    (["--sysid", "0"], "--sysid 0"), (["--compid", "300"], "--compid 300"),
    (["--hil", "udpout:127.0.0.1:0"], "port 0 is not a destination"),
])
def test_command_line_names_the_option_and_exits_2(argv, flag, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["--lockstep", "--gcs", "none", "--param-file", "none", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("airship-sitl: ") and flag in err[0], err


def test_abbreviated_options_are_not_guessed(capsys):
    # "--param X=1" must not silently become "--param-file X=1"
    with pytest.raises(SystemExit) as exc:
        cli.main(["--param", "X=1"])
    assert exc.value.code == 2 and "unrecognized arguments: --param X=1" in capsys.readouterr().err
