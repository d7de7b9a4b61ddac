"""Files and arguments the console and scripts take: param load, profile TOML, fault options, rates."""

from __future__ import annotations

import pytest

from gcs import trajectory
from gcs.client import ClientError
from gcs.cmdargs import MIN_RATE_HZ, fault_params, rate_hz
from gcs.commands import execute
from gcs.session import Session


@pytest.fixture
def session(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    return Session(client, out=lambda t: None)


def test_param_load_checks_every_line_then_sets_the_good_ones_and_names_the_rest(session, tmp_path):
    f = tmp_path / "p.parm"
    f.write_text("ASC_VMAX_MPS 1.5\nBOGUS 1\nDP_BAND_MIN nan\nDP_BAND_MAX 550 # ok\nNOVALUE\n")
    execute(session, "param list")
    r = execute(session, f"param load {f}")
    assert not r.ok
    assert r.text.startswith("set 2 of 5 (skipped: line 2 BOGUS: unknown parameter; line 3 DP_BAND_MIN: not a finite"), r.text
    assert "line 5 NOVALUE: no value" in r.text
    assert session.client.param_get("DP_BAND_MAX").value == 550 and session.client.param_get("ASC_VMAX_MPS").value == 1.5


def test_param_load_without_a_fetched_list_skips_a_name_the_vehicle_does_not_answer(session, tmp_path):
    f = tmp_path / "p.parm"
    f.write_text("BOGUS 1\nDP_BAND_MAX 550\n")
    r = execute(session, f"param load {f}")
    assert not r.ok and r.text.startswith("set 1 of 2 (skipped: line 1 param BOGUS: no answer"), r.text
    assert session.client.param_get("DP_BAND_MAX").value == 550


@pytest.mark.parametrize("content, words", [
    (b"\xff\xfeA\x00S\x00", "not UTF-8"),
    (None, "not a regular file"),
])
def test_param_load_refuses_a_file_that_is_not_text_in_one_line(session, tmp_path, content, words):
    if content is None:
        path = "/dev/zero"
    else:
        path = tmp_path / "bin.parm"
        path.write_bytes(content)
    r = execute(session, f"param load {path}")
    assert not r.ok and words in r.text and "\n" not in r.text, r.text


@pytest.mark.parametrize("line, words", [
    ("valve stuck_closed delay=300", "unknown option delay=; accepted: in=, at="),
    ("valve stuck_open alt=5000", "unknown option alt="),
    ("dp_pa bias", "bias needs a MAGNITUDE"),
    ("dp_pa stuck 60 70", "unexpected 70"),
    ("dp_pa bias 5 60 70", "unexpected 70"),
    ("list extra", "unexpected extra"),
    ("clear 1 2", "unexpected 2"),
])
def test_fault_refuses_unknown_options_surplus_arguments_and_a_missing_magnitude(line, words):
    with pytest.raises(ClientError) as exc:
        fault_params(line.split())
    assert words in str(exc.value)


def test_fault_still_takes_what_it_documents():
    assert fault_params("dp_pa stuck 60".split())[3:5] == (0.0, 60.0)
    assert fault_params("dp_pa nan".split())[3] == 0.0  # nan's magnitude is only a sign
    assert fault_params("valve stuck_closed at=5000".split())[6] == 5000.0


def test_the_slowest_accepted_rate_is_one_the_vehicle_accepts():
    interval_us = 1e6 / rate_hz(str(MIN_RATE_HZ))
    assert interval_us <= 2**31 - 1  # firmware_sim/services/commands.py refuses above int32
    with pytest.raises(ClientError):
        rate_hz("0.000001")


@pytest.mark.parametrize("name", ['a "quoted" \\ name', "\U0001F388 balloon", "tab\tnew\nline\x7f\x00 é"])
def test_a_profile_written_reads_back_exactly(name):
    prof = trajectory.Profile(name, (trajectory.Segment(7000.125, 0.5), trajectory.Segment(19999.75, 1.2345678)))
    back = trajectory.parse_toml(trajectory.to_toml(prof), "p")
    assert back == prof




def test_the_script_check_loads_every_profile_and_parameter_file_before_the_first_line(tmp_path):
    from gcs.script import ScriptError, check_lines

    (tmp_path / "nonmono.toml").write_text(
        "[[segment]]\ntop_altitude_m = 5000\nclimb_mps = 1\n[[segment]]\ntop_altitude_m = 4000\nclimb_mps = 1\n")
    (tmp_path / "bad.parm").write_text("ASC_VMAX_MPS 1.5\nDP_BAND_MIN nan\n")
    (tmp_path / "bin.parm").write_bytes(b"\xff\xfe\x00")
    (tmp_path / "good.parm").write_text("ASC_VMAX_MPS 1.5\n")
    cases = [(f"mission upload {tmp_path / 'nonmono.toml'}", "nonmono"), ("mission upload nosuchprofile", "no profile"),
             (f"param load {tmp_path / 'bad.parm'}", "line 2 DP_BAND_MIN: not a finite"),
             (f"param load {tmp_path / 'bin.parm'}", "not UTF-8")]
    for line, words in cases:
        with pytest.raises(ScriptError) as exc:
            check_lines(["arm", line, "ascend"])
        assert str(exc.value).startswith("line 2: ") and words in str(exc.value), str(exc.value)
    check_lines(["arm", f"param load {tmp_path / 'good.parm'}", "mission upload paper", "ascend"])
