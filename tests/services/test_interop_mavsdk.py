"""Issue #4 section 7: MAVSDK-Python against the real airship-sitl process: connects,
reads all parameters, sets one, arms."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_sim.params import PARAM_DEFS
from sitl_proc import env, free_udp_port, sitl, stop

pytest.importorskip("mavsdk")
CLIENT = Path(__file__).with_name("mavsdk_client.py")


def test_mavsdk_session(tmp_path):
    port = free_udp_port()
    client = subprocess.Popen([sys.executable, str(CLIENT), str(port)], cwd=tmp_path, env=env(),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with sitl(tmp_path, port):
            out, err = client.communicate(timeout=60)
    finally:
        stop(client)
    assert client.returncode == 0, err[-3000:]
    res = json.loads(out.strip().splitlines()[-1])
    assert res["found"]
    names = set(res["float_params"]) | set(res["int_params"])
    assert names == {d.name for d in PARAM_DEFS}
    assert res["float_params"]["ECS_KP"] == pytest.approx(0.01)
    assert res["dp_ref_after_set"] == pytest.approx(360.0)
    assert res.get("armed"), res.get("arm_denials")
    assert "DP_REF_PA 360" in (tmp_path / "airship-sitl.parm").read_text()
