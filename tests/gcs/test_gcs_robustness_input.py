"""Bad console/script/command-line input is refused where it enters, with one line, before anything runs."""

from __future__ import annotations

import pytest

from gcs import cmdargs, trajectory
from gcs.cli import main
from gcs.commands import check, execute
from gcs.session import Session


class _NoVehicle:
    """A client that fails the test if a refused line reaches it."""

    def __getattr__(self, name):
        raise AssertionError(f"client.{name} used by a line that should have been refused")


@pytest.fixture
def s():
    return Session(_NoVehicle(), out=lambda text: None)


@pytest.mark.parametrize("line", [
    "ascend 1e308", "speed 1e308", "dp-target 1e308", "dp-target 350 1e39", "param set ECS_KP 1e308",
    "fault dp_pa bias 1e308", "fault dp_pa bias 1 1e308", "wait altitude>=1e308",
])
def test_numbers_beyond_float32_are_refused(s, line):
    res = execute(s, line)
    assert not res.ok and "outside" in res.text and "\n" not in res.text


@pytest.mark.parametrize("line", ["speed -1", "speed 0", "speed -2", "speed"])
def test_speed_must_be_positive(s, line):
    assert not execute(s, line).ok


@pytest.mark.parametrize("line", ["interval ENVELOPE_STATUS 1e7", "interval ENVELOPE_STATUS 1001",
                                  "interval ENVELOPE_STATUS -2", "interval ENVELOPE_STATUS nan",
                                  "interval ENVELOPE_STATUS 1e-300", "interval NO_SUCH_MESSAGE 1",
                                  "interval 99999 1", "interval ENVELOPE_STATUS"])
def test_interval_rates_the_vehicle_cannot_take_are_refused(s, line):
    assert not execute(s, line).ok


def test_interval_special_and_normal_rates_pass_the_check():
    assert [cmdargs.rate_hz(x) for x in ("0", "-1", "1000", "0.5")] == [0.0, -1.0, 1000.0, 0.5]


@pytest.mark.parametrize("line", ["sleep 1e308", "sleep -1", "sleep 1e7", "wait altitude>=1 timeout=1e308",
                                  "wait altitude>=1 sim_timeout=-5", "wait altitude>=1 timeout=1e7"])
def test_sleep_and_timeouts_are_capped_and_not_negative(s, line):
    res = execute(s, line)
    assert not res.ok and "outside [0, 1e+06]" in res.text


@pytest.mark.parametrize("line", ["arm now", "status x", "param set X", "mission upload", "mode FLYING", "hold 3"])
def test_wrong_argument_counts_are_found_without_a_vehicle(line):
    assert check(line) is not None


def test_good_lines_pass_the_check():
    for line in ["arm", "ascend", "ascend 20000", "speed 0.5", "dp-target 350 60", "interval ENVELOPE_STATUS 10",
                 "param set ECS_KP 1.5", "param list", "wait phase==HOLD timeout=30", "sleep 0.5", "# comment",
                 "fault dp_pa bias 10 60 in=5", "fault list", "mission clear", "log start x.tlog", "help"]:
        assert check(line) is None, line


def test_a_script_is_checked_whole_before_its_first_line_runs(tmp_path, capsys):
    script = tmp_path / "s.txt"
    script.write_text("status\narm\nascnd 20000\n")
    # Nothing listens: had `arm` been sent, the run would wait for its ACK and fail with 1.
    assert main(["run", str(script), "--connect", "udpout:127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "ascnd" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("content", [b"arm\n\xff\xfe\x00\x81binary\n", b"\x00" * 10 + b"\xc3"])
def test_a_binary_script_is_one_line_exit_2(tmp_path, capsys, content):
    script = tmp_path / "b.bin"
    script.write_bytes(content)
    assert main(["run", str(script), "--connect", "udpout:127.0.0.1:9"]) == 2
    assert "not UTF-8" in capsys.readouterr().err


@pytest.mark.parametrize("path", ["/proc/self/mem", "/dev/null", "DIR", "MISSING"])
def test_a_script_that_is_not_a_regular_file_is_one_line_exit_2(tmp_path, capsys, path):
    path = {"DIR": str(tmp_path), "MISSING": str(tmp_path / "none.txt")}.get(path, path)
    assert main(["run", path, "--connect", "udpout:127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("text, why, names_the_file", [
    ("foo = 1\n[[segment]]\ntop_altitude_m = 100\nclimb_mps = 1\n", "unknown key 'foo'", True),
    ("[[segment]]\ntop_altitude_m = 100\nclimb_mps = 1\nspeed = 2\n", "unknown key 'speed'", True),
    ("[[segment]]\ntop_altitude_m = 1e308\nclimb_mps = 1\n", "above the limit", False),
    ("[[segment]]\ntop_altitude_m = 100\nclimb_mps = 1e308\n", "outside", False),
    ("[[segment]]\ntop_altitude_m = true\nclimb_mps = 1\n", "top_altitude_m = True: not a number", True),
    ('[[segment]]\ntop_altitude_m = "5000"\nclimb_mps = 1\n', "top_altitude_m = '5000': not a number", True),
    ("[[segments]]\ntop_altitude_m = 5000\nclimb_mps = 1\n", "unknown key 'segments'", True),
])
def test_profiles_with_unknown_keys_absurd_values_or_non_numbers_are_refused(tmp_path, text, why, names_the_file):
    """A bool or a quoted number is not a number; a file that does not parse is named first (a range error
    names the profile and its segment)."""
    p = tmp_path / "p.toml"
    p.write_text(text)
    with pytest.raises(trajectory.ProfileError, match=why) as exc:
        trajectory.load_profile(p)
    assert str(exc.value).startswith(f"{p}: ") is names_the_file


def test_fly_with_an_absurd_profile_exits_2_before_the_sitl(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[[segment]]\ntop_altitude_m = 1e308\nclimb_mps = 1\n")
    assert main(["fly", "--profile", str(p), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("spec", ["ENVELOPE_STATUS", "ENVELOPE_STATUS=nan", "ENVELOPE_STATUS=-3",
                                  "ENVELOPE_STATUS=1e7", "NO_SUCH=1"])
def test_fly_stream_is_checked_at_argument_parsing(tmp_path, capsys, spec, monkeypatch):
    import gcs.fly

    monkeypatch.setattr(gcs.fly, "SitlProcess", lambda *a, **k: pytest.fail("SITL started"))
    with pytest.raises(SystemExit) as e:
        main(["fly", "--stream", spec, "--out", str(tmp_path / "o")])
    assert e.value.code == 2 and "--stream" in capsys.readouterr().err


def test_signing_setup_refuses_a_new_key_in_a_missing_folder(s, tmp_path):
    res = execute(s, f"signing setup {tmp_path / 'typo' / 'key.bin'}")
    assert not res.ok and "no folder" in res.text and not (tmp_path / "typo").exists()
