"""Pairs of parameters that must stay ordered (THR_MIN_N <= THR_MAX_N ...), and a file's byte-order mark."""

import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim.app import Sitl, SitlConfig, SitlError
from firmware_sim.params import PARAM_ORDER, default_table

ROOT = Path(__file__).resolve().parents[2]


def _sitl(tmp_path, data: bytes, **kw):
    pf = tmp_path / "airship-sitl.parm"
    pf.write_bytes(data)
    s = Sitl(SitlConfig(param_file=pf, max_sim_s=1.0, **kw))
    s.close()
    return s


@pytest.mark.parametrize("lo, hi", PARAM_ORDER)
def test_a_set_never_crosses_its_partner(lo, hi):
    t = default_table()
    a, b = t.definition(lo), t.definition(hi)
    x, y = max(a.min, b.min), min(a.max, b.max)  # both can take any value in [x, y]
    mid = (x + y) / 2
    assert t.set_many([(lo, mid), (hi, mid)]) == (True, "")  # equal is allowed
    ok, why = t.set(lo, y)
    assert not ok and hi in why and "\n" not in why
    ok, why = t.set(hi, x)
    assert not ok and lo in why
    assert t.get(lo) == t.get(hi) == mid


def test_set_many_judges_the_result_not_the_order():
    t = default_table()
    assert t.set_many([("THR_MIN_N", 1500), ("THR_MAX_N", 2000)]) == (True, "")
    assert (t.get("THR_MIN_N"), t.get("THR_MAX_N")) == (1500, 2000)
    ok, why = t.set_many([("ECS_KP", 0.5), ("THR_MAX_N", 1000)])
    assert not ok and "THR_MIN_N" in why
    assert (t.get("ECS_KP"), t.get("THR_MAX_N")) == (0.01, 2000)  # all or nothing


def test_a_file_that_crosses_a_pair_is_refused_with_one_line(tmp_path):
    with pytest.raises(SitlError) as e:
        _sitl(tmp_path, b"ECS_KP 0.02\nASC_VMIN_MPS 4\n")  # ASC_VMAX_MPS stays 3
    msg = str(e.value)
    assert ":2: ASC_VMIN_MPS" in msg and "ASC_VMAX_MPS" in msg and "\n" not in msg
    s = _sitl(tmp_path, b"ASC_VMIN_MPS 4\nASC_VMAX_MPS 5\n")  # raised together: fine in either order
    assert (s.params.get("ASC_VMIN_MPS"), s.params.get("ASC_VMAX_MPS")) == (4, 5)


def test_cli_file_that_crosses_a_pair_exits_2(tmp_path):
    pf = tmp_path / "p.parm"
    pf.write_text("DP_BAND_MIN 700\n")
    r = subprocess.run([sys.executable, "-m", "firmware_sim", "--gcs", "none", "--param-file", str(pf),
                        "--lockstep", "--max-sim-s", "1"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "DP_BAND_MAX" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_byte_order_mark_does_not_hide_the_first_parameter(tmp_path, caplog):
    s = _sitl(tmp_path, "\ufeffECS_KP 0.02\nDP_REF_PA 360\n".encode("utf-8"))
    assert s.params.get("ECS_KP") == 0.02 and s.params.get("DP_REF_PA") == 360
    assert not s.param_warnings and "unknown" not in caplog.text


def test_a_scenario_and_overrides_may_raise_both_ends_of_the_thrust_range():
    """THR_MIN_N above the default THR_MAX_N is fine when the maximum rises with it (judged together)."""
    from dataclasses import replace

    from firmware_sim.app import Sitl, SitlConfig, SitlError
    from plant import load_scenario

    sc = load_scenario()
    sc = replace(sc, thrust=replace(sc.thrust, min_n=1500.0, max_n=3000.0))
    sitl = Sitl(SitlConfig(scenario=sc, max_sim_s=1.0))
    assert sitl.params.get("THR_MIN_N") == 1500.0 and sitl.params.get("THR_MAX_N") == 3000.0
    sitl.close()
    sitl = Sitl(SitlConfig(max_sim_s=1.0, param_overrides={"THR_MIN_N": 1200.0, "THR_MAX_N": 1500.0}))
    assert sitl.params.get("THR_MIN_N") == 1200.0
    sitl.close()
    with pytest.raises(SitlError, match="THR_MIN_N"):
        Sitl(SitlConfig(max_sim_s=1.0, param_overrides={"THR_MIN_N": 1200.0}))
