"""Parameter precedence (defaults < scenario vehicle constants < file < --set) and strict file reading."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim.app import Sitl, SitlConfig, SitlError
from firmware_sim.param_file import ParamFileError, read_param_file

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "plant" / "scenarios" / "paper.toml"


def _sitl(tmp_path, text=None, **kw):
    pf = tmp_path / "airship-sitl.parm"
    if text is not None:
        pf.write_text(text)
    s = Sitl(SitlConfig(param_file=pf, max_sim_s=1.0, **kw))
    s.close()
    return s


def test_precedence_defaults_scenario_file_set(tmp_path):
    s = _sitl(tmp_path, "ECS_KP 0.02\nDP_REF_PA 360\n", scenario=PAPER, param_overrides={"DP_REF_PA": "370"})
    p = s.params.get
    assert p("ECS_KP") == 0.02  # file over default
    assert p("DP_REF_PA") == 370.0  # --set over file
    assert p("M_HE_KG") == pytest.approx(8.997, rel=1e-3)  # the scenario's vehicle constant


def test_stale_file_never_overrides_the_scenario_vehicle_silently(tmp_path, caplog):
    s = _sitl(tmp_path, "M_HE_KG 4.4\nECS_KP 0.02\n", scenario=PAPER)
    assert s.params.get("M_HE_KG") == pytest.approx(8.997, rel=1e-3)
    assert s.params.get("ECS_KP") == 0.02
    (warning,) = s.param_warnings
    assert "M_HE_KG 4.4" in warning and "scenario" in warning and "\n" not in warning
    # the default scenario is a scenario too: a file saved after a paper flight must not leak into it
    s = _sitl(tmp_path, "M_HE_KG 8.997\n")
    assert s.params.get("M_HE_KG") == 4.4 and len(s.param_warnings) == 1
    # --set is explicit and wins
    s = _sitl(tmp_path, "M_HE_KG 4.4\n", scenario=PAPER, param_overrides={"M_HE_KG": "5"})
    assert s.params.get("M_HE_KG") == 5.0


def test_the_file_is_read_without_any_ground_link(tmp_path):
    s = _sitl(tmp_path, "DP_REF_PA 360\n", gcs_urls=[])
    assert s.params.get("DP_REF_PA") == 360.0


@pytest.mark.parametrize("content, why", [
    (b"\x00\x01\x02binary\xff", "binary"),
    (b"\xff\xfe\xfd", "UTF-8"),
    (b"ECS_KP 0.02\nTHR_MAX_N 10", "truncated"),
    (b"ECS_KP nan\n", "not finite"),
    (b"ECS_KP inf\n", "not finite"),
    (b"ECS_KP x\n", "not a number"),
    (b"ECS_KP\n", "NAME VALUE"),
    (b"ECS_KP 0.1 0.2\n", "NAME VALUE"),
    (b"ECS_N 99\n", "outside"),
])
def test_bad_files_are_refused_with_one_line(tmp_path, content, why):
    pf = tmp_path / "p.parm"
    pf.write_bytes(content)
    with pytest.raises((ParamFileError, SitlError)) as err:
        read_param_file(pf) if why != "outside" else _sitl(tmp_path, content.decode())
    assert why in str(err.value) and "\n" not in str(err.value)


def test_a_refused_file_changes_nothing(tmp_path):
    pf = tmp_path / "airship-sitl.parm"
    pf.write_text("ECS_KP 0.02\nECS_N 99\n")
    with pytest.raises(SitlError):
        Sitl(SitlConfig(param_file=pf))


def _cli(tmp_path, *args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "firmware_sim", "--gcs", "none", "--auto", "--lockstep",
                           "--max-sim-s", "1", *args], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120)


def test_cli_bad_file_or_directory_exits_2_with_one_line(tmp_path):
    (tmp_path / "dir.parm").mkdir()
    (tmp_path / "bin.parm").write_bytes(os.urandom(64) + b"\0")
    (tmp_path / "cut.parm").write_text("ECS_KP 0.02\nTHR_MAX_N 10")
    for name in ("dir.parm", "bin.parm", "cut.parm"):
        r = _cli(tmp_path, "--param-file", name)
        assert r.returncode == 2, (name, r.stderr)
        assert r.stderr.startswith("airship-sitl: ") and r.stderr.strip().count("\n") == 0, r.stderr
