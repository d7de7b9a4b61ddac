"""`airship-plant hil-check` and `airship-plant hil` input from outside: stimuli, output paths, Ctrl-C."""

import os
import sys
import time

import pytest

from _hilutil import env
from plant.cli import main

SILENT = ["udpin:127.0.0.1:0", "--wait-timeout-s", "0.2"]  # nobody answers: the handshake fails fast


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("flag, value", [
    ("--dp-step-pa", "nan"), ("--dp-step-pa", "0"), ("--dp-step-pa", "inf"), ("--answer-budget-ms", "nan"),
    ("--answer-budget-ms", "-1"), ("--line-baud", "0"), ("--line-baud", "x"), ("--rate-hz", "1e308"),
    ("--rate-hz", "-1"), ("--dt-s", "1e-9"), ("--dt-s", "100"), ("--answer-timeout-s", "nan"),
    ("--wait-timeout-s", "-1"), ("--dp-step-s", "nan"), ("--frames", "0"), ("--seed", "-1"),
])
def test_a_stimulus_out_of_range_is_refused_before_any_check(flag, value, capsys):
    assert main(["hil-check", *SILENT, flag, value]) == 2
    out, err = capsys.readouterr()
    assert flag in _one_line(err) and out == ""


@pytest.mark.parametrize("flag", ["--json", "--port-file"])
@pytest.mark.parametrize("where", ["/proc/x", "DIR", "DIR/missing/r.json", "DIR/sock"])
def test_an_output_path_that_cannot_be_written_is_refused_up_front(flag, where, tmp_path, capsys, monkeypatch):
    import socket

    # Not a regular file, like /dev/null: renaming a file over it would replace it. Never a real device here.
    monkeypatch.chdir(tmp_path)
    sock = socket.socket(socket.AF_UNIX)
    sock.bind("sock")  # relative: a socket path is limited to ~100 bytes
    try:
        path = where.replace("DIR", str(tmp_path))
        assert main(["hil-check", *SILENT, flag, path]) == 2
        out, err = capsys.readouterr()
        assert _one_line(err).startswith(f"airship-plant hil-check: {flag} {path}: ") and out == ""
        assert sorted(os.listdir(tmp_path)) == ["sock"] and not (tmp_path / "sock").is_file()
    finally:
        sock.close()


def test_a_report_that_cannot_be_saved_after_the_checks_is_one_line(tmp_path, capsys, monkeypatch):
    import plant.hilcheck as hc

    folder = tmp_path / "gone"
    folder.mkdir()
    real = hc.check_firmware

    def then_remove_the_folder(*a, **k):
        report = real(*a, **k)
        folder.rmdir()
        return report

    monkeypatch.setattr(hc, "check_firmware", then_remove_the_folder)
    assert main(["hil-check", *SILENT, "--json", str(folder / "r.json")]) == 2
    out, err = capsys.readouterr()
    assert "REJECTED" in out and "the report is not saved" in _one_line(err)


def test_the_json_report_replaces_an_old_one_whole(tmp_path, capsys):
    old = tmp_path / "r.json"
    old.write_text("old")
    assert main(["hil-check", *SILENT, "--json", str(old), "--checks", "handshake"]) == 1
    assert '"checks"' in old.read_text() and sorted(os.listdir(tmp_path)) == ["r.json"]


@pytest.mark.parametrize("command", ["hil", "hil-check"])
def test_ctrl_c_while_waiting_for_the_firmware_is_one_line_and_130(command, tmp_path, interrupted):
    port_file = tmp_path / "ports.json"

    def waiting(p):  # the port file is written once the link is open: from then on it waits for the firmware
        while not (port_file.exists() and port_file.read_text().strip()):
            assert p.poll() is None, p.communicate()
            time.sleep(0.02)

    interrupted([sys.executable, "-m", "plant", command, "udpin:127.0.0.1:0", "--port-file", str(port_file)],
                waiting, "airship-plant: interrupted", cwd=tmp_path, env=env())
