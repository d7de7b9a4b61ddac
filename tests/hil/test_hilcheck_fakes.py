"""hilcheck against small fake firmwares (tests/hil/_hilcheck_fake.py): the fake that keeps the contract is
accepted, and each defect fails the check it breaks, and only that one. Frame answers are never timed here
(the fakes answer at once, or far too late), so a busy machine changes no verdict."""

import json
import subprocess
import sys

import pytest

from _hilcheck_fake import FakeFirmware
from _hilutil import env, wait_for_file

TIMEOUTS = ["--answer-timeout-s", "30", "--wait-timeout-s", "60"]
BUDGET = ["--answer-budget-ms", "30000"]  # the timing check passes whatever the machine's load
GCS = ["--gcs", "udpin:127.0.0.1:0"]


def run_against(tmp_path, defects, *args) -> tuple[int, dict, str, FakeFirmware]:
    """hil-check (a process) against a fake with ``defects``; (exit code, name -> (status, detail), stdout, fake)."""
    tmp_path = tmp_path / f"run{len(list(tmp_path.glob('run*')))}"  # a test may run several
    tmp_path.mkdir()
    ports_file, report = tmp_path / "ports.json", tmp_path / "report.json"
    cmd = [sys.executable, "-m", "plant", "hil-check", "udpin:127.0.0.1:0", "--port-file", str(ports_file),
           "--json", str(report), *TIMEOUTS, *args]
    check = subprocess.Popen(cmd, cwd=tmp_path, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ports = json.loads(wait_for_file(ports_file, check))
        with FakeFirmware(ports, *defects) as fake:
            out, err = check.communicate(timeout=300)
    finally:
        if check.poll() is None:
            check.kill()
            check.communicate(timeout=30)
    assert check.returncode in (0, 1), out + err
    rep = json.loads(report.read_text())
    (tmp_path.parent / "report.json").write_text(report.read_text())  # the last run's, for the caller
    return check.returncode, {c["name"]: (c["status"], c["detail"]) for c in rep["checks"]}, out, fake


def _only_failure(st: dict, name: str, out: str) -> str:
    assert st[name][0] == "FAIL", out
    assert all(s in ("PASS", "SKIP") for n, (s, _) in st.items() if n != name), out
    return st[name][1]


def test_the_fake_that_keeps_the_contract_is_accepted(tmp_path):
    rc, st, out, fake = run_against(tmp_path, (), "--rate-hz", "0", "--frames", "20", "--dp-step-s", "1", *GCS,
                                    *BUDGET)
    assert rc == 0 and {s for s, _ in st.values()} == {"PASS"} and len(st) == 14, out
    # The line figure is what a frame takes, not the heartbeats, re-sent and replayed frames around it.
    fig = json.loads((tmp_path / "report.json").read_text())["figures"]
    assert fig["bytes_per_frame_to_firmware"] == pytest.approx(fake.frame_bytes / fake.frames, abs=0.5), fig
    assert fig["frames_sent"] == fake.frames


@pytest.mark.parametrize("defects, check, words", [
    (("twice", "dup_ignore"), "duplicate", "answered 2 times before it was re-sent"),  # a late 2nd answer is no answer
    (("dup_ignore",), "duplicate", "got 0 answers"),
    (("flicker_close",), "dp-step", "opened again"),  # one closed frame is no closed valve
    (("stale_as_new",), "frames,stale", "was answered"),  # whatever the stamp
    (("noflag",), "frames", "flags 0"),
    (("junkctl",), "frames", "mode 255"),
])
def test_a_plant_link_defect_fails_its_check(tmp_path, defects, check, words):
    rc, st, out, _ = run_against(tmp_path, defects, "--rate-hz", "0", "--frames", "10", "--dp-step-s", "1",
                                 "--checks", check, *BUDGET)
    assert rc == 1 and words in _only_failure(st, check.split(",")[-1], out), out


def test_stale_right_after_the_handshake_replays_an_ordinary_frame(tmp_path):
    # Frame 0 carries RESET: replayed, a firmware rightly restarts on it, which is no stale frame answered.
    rc, st, out, _ = run_against(tmp_path, (), "--checks", "stale")
    assert rc == 0 and st["stale"][0] == "PASS", out


def test_wrong_stamps_and_nan_are_named(tmp_path):
    rc, st, out, _ = run_against(tmp_path, ("wrong_time",), "--checks", "handshake", "--answer-timeout-s", "5")
    assert rc == 1 and "wrong time_usec (1)" in st["handshake"][1], out
    rc, st, out, _ = run_against(tmp_path, ("nan",), "--rate-hz", "0", "--frames", "5", "--checks", "frames,duplicate",
                                 *BUDGET)
    assert "valve nan" in _only_failure(st, "frames", out), out  # and the duplicate passes: NaN again is the same
    rc, st, out, _ = run_against(tmp_path, ("twice",), "--rate-hz", "0", "--frames", "5", "--checks", "frames",
                                 *BUDGET)
    assert "answered once" not in st["frames"][1] and "5 frames answered more than once" in st["frames"][1], out


def test_a_firmware_slower_than_real_time_fails_unpaced_timing(tmp_path):
    rc, st, out, _ = run_against(tmp_path, ("slow",), "--rate-hz", "0", "--frames", "4", "--checks", "frames")
    assert rc == 1 and "slower than real time" in _only_failure(st, "timing", out), out


def test_ground_link_defects_fail_their_checks(tmp_path):
    rc, st, out, _ = run_against(tmp_path, ("ack_twice", "param_dupread", "mission_deny"), "--checks", "gcs", *GCS)
    assert rc == 1 and st["gcs-identity"][0] == st["params-list"][0] == "PASS", out
    assert st["commands"][0] == "FAIL" and "2 COMMAND_ACKs" in st["commands"][1], out  # both in one datagram batch
    assert st["params-read-set"][0] == "FAIL" and "no PARAM_VALUE echoed" in st["params-read-set"][1], out
    assert st["mission"][0] == "FAIL" and "DENIED in IDLE" in st["mission"][1], out


@pytest.mark.slow
def test_a_mission_refused_while_decelerating_is_not_checked(tmp_path):
    rc, st, out, _ = run_against(tmp_path, ("mission_deny", "decelerating"), "--checks", "gcs", *GCS)
    assert rc == 0 and st["mission"][0] == "SKIP" and "DECELERATION" in st["mission"][1], out


@pytest.mark.parametrize("defect, words", [
    ("critical", "no new failsafe indication"),  # CRITICAL all along: nothing the stop changed
    # each waits out the check's whole window (16 s): the two below run with -m slow
    pytest.param("warn_boot", "no new failsafe indication", marks=pytest.mark.slow),  # a warning not naming the loss
    pytest.param("early", "too early", marks=pytest.mark.slow),  # 0.2 s after the stop, with SENS_TIMEOUT_S = 2 s
])
def test_a_plant_loss_failsafe_not_caused_by_the_stop_fails(tmp_path, defect, words):
    rc, st, out, _ = run_against(tmp_path, (defect,), "--checks", "failsafe", *GCS)
    assert rc == 1 and words in _only_failure(st, "failsafe-plant-loss", out), out


def test_latency_judgement_unpaced():
    from plant.hilcheck.boundary import judge_latency

    # A firmware pacing itself at real time (0.1 s frames) answers frame k at k periods after frame 0 and up to
    # 3 ms of sleep later; each frame goes out 0.3 ms after the answer before it.
    late = [0.003 * ((7 * k) % 10) / 10 for k in range(101)]
    paced = [0.1 + late[k] - late[k - 1] - 0.0003 for k in range(1, 101)]
    assert max(paced) > 0.1
    assert judge_latency(paced, 0.1, self_paced=True)[0]
    assert not judge_latency(paced, 0.1, self_paced=False)[0]  # the per-answer budget alone has no room
    assert not judge_latency([0.105] * 100, 0.1, self_paced=True)[0]  # 5 % slower than real time
    assert not judge_latency([0.05] * 99 + [0.16], 0.1, self_paced=True)[0]  # one answer far too late
