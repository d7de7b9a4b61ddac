"""The plant as its own process over UDP and over a serial line (pty pair).

Short flights run in the default suite; the full two-process UDP ascent is @slow.
The serial test relays bytes between two pseudo-terminal pairs in a thread, so the
plant and the firmware each open a real tty through pyserial.
"""

import json
import os
import select
import threading

import pytest

from _hilutil import run_firmware, wait_for_file


def _udp_flight(tmp_path, plant_proc, sim_s, *fw_args):
    port_file = tmp_path / "port"
    plant = plant_proc("udpin:127.0.0.1:0", "--port-file", str(port_file))
    port = wait_for_file(port_file, plant)
    summary = tmp_path / "summary.json"
    fw = run_firmware(tmp_path, "--hil", f"udpout:127.0.0.1:{port}", "--lockstep", "--max-sim-s", str(sim_s),
                      "--summary", str(summary), *fw_args, timeout_s=3600)
    assert fw.returncode == 0, fw.stderr
    assert plant.wait(timeout=30) == 0, plant.stderr.read()
    return json.loads(summary.read_text()), fw.stderr


def test_two_process_udp_short_flight(tmp_path, plant_proc):
    s, err = _udp_flight(tmp_path, plant_proc, 120)
    assert "HIL frames 1201 lost 0 dup 0 resets 0" in err
    assert s["thrust_max_n"] > 0 and s["air_exhausted_kg"] > 0 and s["loop_overruns"] == 0
    assert "alarms now: none" in err


@pytest.mark.slow
def test_two_process_udp_full_ascent(tmp_path, plant_proc):
    s, err = _udp_flight(tmp_path, plant_proc, 12 * 3600, "--until-done")
    assert s["time_to_ceiling_s"] is not None and s["time_to_ceiling_s"] < 8 * 3600
    assert 340 <= s["dp_min_pa"] and s["dp_max_pa"] <= 420 and s["v_error_max_mps"] <= 0.1
    assert "ever: none" in err


def _relay(a: int, b: int, stop: threading.Event) -> None:
    while not stop.is_set():
        r, _, _ = select.select([a, b], [], [], 0.05)
        for src in r:
            try:
                data = os.read(src, 65536)
            except OSError:
                return
            os.write(b if src == a else a, data)


def test_serial_over_pty_pair(tmp_path, plant_proc):
    m1, s1 = os.openpty()
    m2, s2 = os.openpty()
    dev1, dev2 = os.ttyname(s1), os.ttyname(s2)
    stop = threading.Event()
    relay = threading.Thread(target=_relay, args=(m1, m2, stop), daemon=True)
    relay.start()
    try:
        plant = plant_proc(f"serial:{dev1}:921600")
        summary = tmp_path / "summary.json"
        fw = run_firmware(tmp_path, "--hil", f"serial:{dev2}:921600", "--lockstep", "--max-sim-s", "30",
                          "--summary", str(summary), timeout_s=300)
        assert fw.returncode == 0, fw.stderr
        assert "HIL frames 301 lost 0 dup 0 resets 0" in fw.stderr
        assert json.loads(summary.read_text())["thrust_max_n"] > 0
        assert plant.wait(timeout=30) == 0, plant.stderr.read()
    finally:
        stop.set()
        relay.join(timeout=5)
        for fd in (m1, s1, m2, s2):
            os.close(fd)


def test_unreachable_plant_and_bad_url_exit_2(tmp_path):
    r = run_firmware(tmp_path, "--hil", "udpout:127.0.0.1:9", "--lockstep", "--hil-timeout-s", "1", timeout_s=60)
    err = [ln for ln in r.stderr.strip().splitlines() if not ln.startswith("airship-sitl: scenario ")]  # banner
    assert r.returncode == 2 and len(err) == 1 and "no plant frames" in err[0]
    r = run_firmware(tmp_path, "--hil", "tcp:127.0.0.1:5760", timeout_s=60)
    assert r.returncode == 2 and "unknown link URL" in r.stderr and r.stderr.strip().count("\n") == 0
    r = run_firmware(tmp_path, "--hil", "serial:/dev/does-not-exist", timeout_s=60)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0


def test_plant_hil_bad_input_exits_2(tmp_path):
    import subprocess
    import sys

    from _hilutil import env

    for args in (["bogus:1"], ["udpin:127.0.0.1:0", "--scenario", str(tmp_path / "missing.toml")],
                 ["udpin:127.0.0.1:0", "--dt-s", "0"], ["udpin:127.0.0.1:0", "--wait-timeout-s", "0.2"]):
        r = subprocess.run([sys.executable, "-m", "plant", "hil", *args], cwd=tmp_path, env=env(),
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.strip().count("\n") == 0, r.stderr


def test_plant_restart_is_detected_as_reset(tmp_path, plant_proc):
    """The first plant stops after 10 s; a new one on the same port starts at frame 0: a reset, and the flight goes on."""
    import subprocess
    import sys

    from _hilutil import env

    port_file = tmp_path / "port"
    first = plant_proc("udpin:127.0.0.1:0", "--port-file", str(port_file), "--duration-s", "10")
    port = wait_for_file(port_file, first)
    cmd = [sys.executable, "-m", "firmware_sim", "--gcs", "none", "--param-file", "none", "--auto", "--hil",
           f"udpout:127.0.0.1:{port}", "--lockstep", "--max-sim-s", "30", "--hil-timeout-s", "30"]
    fw = subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert first.wait(timeout=120) == 0, first.stderr.read()
        second = plant_proc(f"udpin:127.0.0.1:{port}")
        out, err = fw.communicate(timeout=300)
        assert fw.returncode == 0, err
        assert "resets 1" in err and "plant reset" in err
        assert second.wait(timeout=30) == 0
    finally:
        if fw.poll() is None:
            fw.kill()
            fw.wait()


def test_two_process_udp_with_an_impaired_link_flies_the_same(tmp_path, plant_proc):
    """Loss, duplication and latency on the firmware's HIL URL: lockstep waits for the lost answers (the plant
    re-sends), so the flight is the same as over a clean link; only the wall time grows."""
    clean, _ = _udp_flight(tmp_path, plant_proc, 5)
    port_file = tmp_path / "port2"
    plant = plant_proc("udpin:127.0.0.1:0", "--port-file", str(port_file))
    port = wait_for_file(port_file, plant)
    summary = tmp_path / "impaired.json"
    fw = run_firmware(tmp_path, "--hil", f"udpout:127.0.0.1:{port}?loss=0.05&dup=0.1&latency_ms=5&seed=4",
                      "--lockstep", "--max-sim-s", "5", "--summary", str(summary), timeout_s=600)
    assert fw.returncode == 0, fw.stderr
    assert plant.wait(timeout=30) == 0
    s = json.loads(summary.read_text())
    for key in ("thrust_max_n", "air_exhausted_kg", "loop_overruns"):
        assert s[key] == clean[key], key
    assert "HIL frames 51 " in fw.stderr and " dup 0 " not in fw.stderr


def test_serial_hang_up_mid_run_ends_with_one_line(tmp_path):
    import subprocess
    import sys

    from _hilutil import env

    master, slave = os.openpty()
    cmd = [sys.executable, "-m", "firmware_sim", "--gcs", "none", "--param-file", "none", "--auto", "--lockstep",
           "--hil", f"serial:{os.ttyname(slave)}:115200", "--hil-timeout-s", "600"]
    fw = subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        r, _, _ = select.select([master], [], [], 120)  # the firmware's first heartbeat: it is running
        assert r and os.read(master, 4096)
        os.close(master)  # the plant's end of the line hangs up
        master = None
        _, err = fw.communicate(timeout=120)
        assert fw.returncode == 1, err
        assert "Traceback" not in err and "serial link lost" in err
    finally:
        if fw.poll() is None:
            fw.kill()
            fw.wait(timeout=10)
        if master is not None:
            os.close(master)
        os.close(slave)
