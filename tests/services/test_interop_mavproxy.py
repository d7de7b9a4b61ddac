"""Issue #4 section 7: MAVProxy (installed --no-deps, console only) against the real
airship-sitl process: detects the vehicle, fetches all parameters (after the MAVFTP NAK),
sets one, arms, and shows ENVELOPE_STATUS with --dialect airship."""

import sys

import pytest

from firmware_sim.params import PARAM_DEFS
from mavlink_dialect.modes import PHASE_NAMES
from sitl_proc import MAVPROXY_LAUNCHER, Console, env, free_udp_port, shadow_pymavlink, sitl

pytest.importorskip("MAVProxy")


def _until(mp, command, pattern, tries=10, wait_s=1.0):
    for attempt in range(tries):
        mp.send(command)
        try:
            return mp.expect(pattern, wait_s)
        except AssertionError:
            if attempt == tries - 1:
                raise


def test_mavproxy_session(tmp_path):
    port = free_udp_port()
    mp = Console([sys.executable, "-u", "-c", MAVPROXY_LAUNCHER, "--master", f"udpin:127.0.0.1:{port}",
                  "--dialect", "airship", "--no-state", "--source-system", "255"], cwd=tmp_path)
    try:
        mp.expect(r"Waiting for heartbeat", 20)
        with sitl(tmp_path, port):
            mp.expect(r"Detected vehicle 1:1", 20)
            mp.send("param fetch")
            n = int(mp.expect(r"Received (\d+) parameters", 20).group(1))
            assert n == len(PARAM_DEFS)
            mp.send("param set ECS_KP 0.02")
            _until(mp, "param show ECS_KP", r"ECS_KP\s+0\.0(2\b|19999)")  # the set is asynchronous
            mp.send("arm throttle")
            mp.expect(r"COMPONENT_ARM_DISARM: ACCEPTED", 10)
            line = _until(mp, "status ENVELOPE_STATUS", r"ENVELOPE_STATUS \{.*phase : 1\}").string  # ARMED
            assert "dp_pa" in line and "climb_ref_mps" in line
            assert "ECS_KP 0.02" in (tmp_path / "airship-sitl.parm").read_text()
    finally:
        mp.close()


def test_mavproxy_signing_setup(tmp_path):
    """MAVProxy's `signing setup PASSPHRASE` uses sha256(passphrase) as the key: the vehicle,
    given that key as a file, drops MAVProxy's commands until MAVProxy signs them."""
    import hashlib

    (tmp_path / "key.bin").write_bytes(hashlib.sha256(b"airship-test").digest())
    port = free_udp_port()
    mp = Console([sys.executable, "-u", "-c", MAVPROXY_LAUNCHER, "--master", f"udpin:127.0.0.1:{port}",
                  "--dialect", "airship", "--no-state", "--source-system", "255"], cwd=tmp_path)
    try:
        mp.expect(r"Waiting for heartbeat", 20)
        with sitl(tmp_path, port, "--signing-key", str(tmp_path / "key.bin")):
            mp.expect(r"Detected vehicle 1:1", 20)
            mp.send("arm throttle")  # unsigned: dropped, no ACK at all
            with pytest.raises(AssertionError):
                mp.expect(r"COMPONENT_ARM_DISARM", 2.0)
            mp.send("signing setup airship-test")
            mp.expect(r"Sent secret_key", 5)
            # until MAVProxy's first signed heartbeat the vehicle counts the link as down: DENIED, retry
            _until(mp, "arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED", tries=6)
    finally:
        mp.close()


def test_mavproxy_names_and_sets_the_phases(tmp_path):
    """After ``python -m mavlink_dialect install``, plain ``mavproxy.py --dialect airship`` (no wrapper)
    decodes the dialect, lists the phases as its modes, and ``mode ASCENT`` / ``mode HOLD`` fly."""
    root = shadow_pymavlink(tmp_path / "site")
    port = free_udp_port()
    mp = Console([sys.executable, "-u", "-m", "MAVProxy.mavproxy", "--master", f"udpin:127.0.0.1:{port}",
                  "--dialect", "airship", "--no-state", "--source-system", "255"], cwd=tmp_path, environ=env(root))
    try:
        mp.expect(r"Waiting for heartbeat", 20)
        with sitl(tmp_path, port):
            mp.expect(r"Detected vehicle 1:1", 20)
            mp.send("mode")
            listed = mp.expect(r"Available modes:\s+(.*)", 10).group(1)
            assert {n.strip() for n in listed.split(",")} == set(PHASE_NAMES)
            _until(mp, "arm throttle", r"COMPONENT_ARM_DISARM: ACCEPTED", tries=5, wait_s=2.0)
            mp.send("mode ASCENT")
            mp.expect(r"^(ASCENT> )?Mode ASCENT", 10)  # MAVProxy's own mode-change line, named
            mp.send("mode HOLD")
            mp.expect(r"Mode HOLD", 10)
            _until(mp, "status ENVELOPE_STATUS", r"ENVELOPE_STATUS \{.*phase : 4\}")
            assert not any("fence breach" in line for line in mp.transcript)
    finally:
        mp.close()
