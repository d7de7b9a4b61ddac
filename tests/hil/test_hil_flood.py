"""A junk flood on the HIL link leaves the lockstep frames answered: the firmware (its own process) drops the
pending datagrams that begin with no valid frame unparsed, so the frames are never queued behind junk.

The junk is 1400-byte random datagrams, whose parse costs far more than the discard, from a thread of the test
process at up to ~20k datagrams/s (bounded in count); the test is the plant and reads the firmware's address
from its first HEARTBEAT. Nothing is timed here: the flight must simply complete, without a sensor alarm.
"""

import argparse
import random
import socket
import subprocess
import sys
import threading
import time

from _hilutil import env
from mavlink_dialect.transport import open_link
from plant import load_scenario
from plant.hil import bridge_for_scenario
from plant.hil_serve import _serve

FLOOD_MAX = 400_000  # datagrams at most (~20 s at the thread's pace)


def _flood(addr, stop: threading.Event, sent: list) -> None:
    rnd = random.Random(7)
    junk = [bytes(rnd.randrange(256) for _ in range(1400)) for _ in range(64)]
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        while not stop.is_set() and sent[0] < FLOOD_MAX:
            for _ in range(200):
                try:
                    s.sendto(junk[sent[0] % 64], addr)
                except OSError:  # the firmware's port closed at the end of its flight
                    pass
                sent[0] += 1
            time.sleep(0.01)
    finally:
        s.close()


def test_a_junk_flood_on_the_hil_link_leaves_lockstep_frames_answered(tmp_path):
    link = open_link("udpin:127.0.0.1:0", source_system=1, source_component=200)
    bridge = bridge_for_scenario(load_scenario(None), link, dt_s=0.1, film_every_s=10.0)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a ground station that reads nothing: the firmware
    gcs.bind(("127.0.0.1", 0))  # serves its ground link while it waits for frames, as it does in the field
    cmd = [sys.executable, "-m", "firmware_sim", "--param-file", "none", "--auto", "--lockstep",
           "--gcs", f"udpout:127.0.0.1:{gcs.getsockname()[1]}",
           "--hil", f"udpout:127.0.0.1:{link.address[1]}", "--max-sim-s", "60", "--hil-timeout-s", "10"]
    fw = subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    stop, sent = threading.Event(), [0]
    flooder = None
    try:
        for _ in range(600):  # the firmware's first HEARTBEAT gives its address (it repeats them every 0.5 s)
            if link.peers or fw.poll() is not None:
                break
            link.recv(0.1)
        assert link.peers, fw.stderr.read() if fw.poll() is not None else "no firmware HEARTBEAT"
        flooder = threading.Thread(target=_flood, args=(next(iter(link.peers)), stop, sent), daemon=True)
        flooder.start()
        while sent[0] < 2000 and flooder.is_alive():  # the flood is on before frame 0
            time.sleep(0.01)
        args = argparse.Namespace(url="udpin", duration_s=None, wait_timeout_s=60.0, idle_timeout_s=3.0,
                                  resend_s=0.5)
        assert _serve(bridge, link, args, time.monotonic) == 0
        flood_during_flight = sent[0]
        stop.set()
        flooder.join(timeout=30)
        err = fw.communicate(timeout=120)[1]
    finally:
        stop.set()
        if flooder is not None:
            flooder.join(timeout=30)
        if fw.poll() is None:
            fw.kill()
            fw.communicate(timeout=30)
        link.close()
        gcs.close()
    assert fw.returncode == 0, err
    assert "HIL frames 601 lost 0" in err and "ever: none" in err, err  # no SENSOR_TIMEOUT, no plant lost
    assert "flooded" in err and flood_during_flight > 2000 and bridge.steps == 601, err
    assert "flood datagrams discarded" in err, err  # the summary line counts what the flood cost
