"""Command line, run as a subprocess."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run(*args, timeout=120):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "plant", *args], capture_output=True, text=True, cwd=ROOT,
                          env=env, timeout=timeout)


def test_atmosphere_json():
    """Atmosphere --json gives pressure_pa, density_kgm3, temperature_k."""
    r = _run("atmosphere", "--altitude-m", "11000", "--model", "isa1976", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["temperature_k"] == pytest.approx(216.77, abs=0.01)
    assert d["pressure_pa"] == pytest.approx(22_700.0, rel=1e-3) and d["density_kgm3"] > 0


def test_sun_json():
    """Sun gives geometric elevation, azimuth from north and eq 16-18 fluxes."""
    r = _run("sun", "--lat-deg", "24.446", "--lon-deg", "118.068", "--time", "2026-09-23T12:00:00+08:00",
             "--altitude-m", "20000", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert 60 < d["elevation_deg"] < 70 and 150 < d["azimuth_deg"] < 210
    for k in ("direct_wm2", "diffuse_wm2", "reflected_wm2"):
        assert d[k] > 0


def test_budget_paper_and_default():
    """Budget reports the eq 1/2/9/10/20 numbers."""
    r = _run("budget", "--scenario", "plant/scenarios/paper.toml", "--json")
    d = json.loads(r.stdout)
    assert d["volume_m3"] == pytest.approx(736.0, abs=0.05) and d["air_initial_kg"] == pytest.approx(840.9, abs=0.1)
    for k in ("helium_kg", "structure_kg", "total_initial_kg", "net_buoyancy_initial_n"):
        assert k in d
    assert _run("budget").returncode == 0


def test_open_loop_final_state():
    """Open-loop prints the final true state."""
    r = _run("open-loop", "--valve-opening", "0.2", "--thrust-n", "100", "--duration-s", "60", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["time_s"] == pytest.approx(60.0) and d["valve_opening"] == 0.2 and "dp_pa" in d


@pytest.mark.parametrize("args", [
    ("atmosphere",),
    ("atmosphere", "--altitude-m", "abc"),
    ("atmosphere", "--altitude-m", "1000", "--model", "venus"),
    ("sun", "--lat-deg", "95", "--lon-deg", "0", "--time", "2026-09-23T12:00:00+08:00"),
    ("sun", "--lat-deg", "20", "--lon-deg", "0", "--time", "2026-09-23T12:00:00"),
    ("open-loop", "--valve-opening", "2", "--thrust-n", "1", "--duration-s", "1"),
    ("budget", "--scenario", "/nonexistent.toml"),
    ("open-loop", "--valve-opening", "0", "--thrust-n", "1", "--duration-s", "1", "--seed", "-1"),
    ("hil", "udpin:127.0.0.1:0", "--seed", "-1"),
    ("hil", "udpin:127.0.0.1:0", "--dt-s", "nan"),
    ("hil", "udpin:127.0.0.1:0", "--duration-s", "nan"),
    ("hil", "udpin:127.0.0.1:0", "--idle-timeout-s", "-1"),
    ("hil", "udpin:127.0.0.1:0", "--resend-s", "inf"),
    ("hil", "udpout:127.0.0.1:0"),
    ("hil", "udpin:127.0.0.1:0", "--port-file", "/nonexistent-dir/port"),
    ("hil", "udpin:127.0.0.1:0", "--port-file", "/dev/null"),  # would be replaced by the rename
    ("hil", "udpin:127.0.0.1:0", "--port-file", "/tmp"),
    ("fly-to-the-moon",),
    (),
])
def test_bad_arguments_exit_2_one_line(args):
    """Bad arguments exit with code 2 and a one-line message."""
    r = _run(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and r.stdout == ""
