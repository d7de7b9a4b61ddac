"""``run`` against a vehicle: it starts after the first heartbeat, shows the vehicle's warnings, and
``signing setup`` fails when the vehicle did not take the key."""

from __future__ import annotations

import pytest

from fake_vehicle import FakeVehicle
from gcs.cli import main
from gcs.commands import execute
from gcs.session import Session
from mavlink_dialect import mavlink


@pytest.fixture
def start():
    made = []

    def make(**kw) -> FakeVehicle:
        made.append(FakeVehicle(None, **kw).start())
        return made[-1]

    try:
        yield make
    finally:
        for v in made:
            v.stop()


def _run(v: FakeVehicle, tmp_path, capsys, text: str) -> tuple[int, str]:
    """``airship-gcs run`` of a script holding ``text`` against ``v``: (exit code, stdout)."""
    script = tmp_path / "s.txt"
    script.write_text(text)
    rc = main(["run", str(script), "--connect", f"udpout:127.0.0.1:{v.port}"])
    return rc, capsys.readouterr().out


def test_run_starts_after_the_first_heartbeat(start, tmp_path, capsys):
    rc, out = _run(start(), tmp_path, capsys, "status\narm\n")
    assert rc == 0, out
    assert "phase IDLE" in out and "armed no" in out, out  # the first status knows the vehicle
    assert "ACCEPTED" in out, out  # the first command went to the vehicle heard


def test_run_shows_the_vehicles_warning_and_signing_setup_fails_when_it_is_refused(start, tmp_path, capsys):
    rc, out = _run(start(refuse_signing=True), tmp_path, capsys, f"signing setup {tmp_path / 'k.key'}\nstatus\n")
    assert rc == 1, out
    assert "[WARNING] SETUP_SIGNING ignored" in out, out
    assert "did not take the key" in out and "line 1: FAILED" in out, out
    assert out.count("SETUP_SIGNING ignored") == 1, out  # the warning once, not again in the result


def test_run_prints_the_vehicles_reason_for_a_denied_reboot_once(start, tmp_path, capsys):
    rc, out = _run(start(), tmp_path, capsys, "arm\nreboot\n")
    assert rc == 1, out
    assert "[WARNING] Reboot denied: disarm first" in out and out.count("Reboot denied") == 1, out
    assert "\nDENIED\n" in out and "line 2: FAILED: reboot" in out, out


@pytest.mark.parametrize("refuse", [False, True])
def test_signing_setup_succeeds_once_the_vehicle_signs_and_changes_nothing_when_refused(
        client, make_vehicle, tmp_path, refuse):
    make_vehicle(refuse_signing=refuse)
    client.wait_heartbeat(5)
    r = execute(Session(client, out=lambda t: None), f"signing setup {tmp_path / 'a.key'}")
    if refuse:
        assert not r.ok and "SETUP_SIGNING ignored" in r.text and not client.link.mav.signing.sign_outgoing, r.text
    else:
        assert r.ok and r.text.startswith("signing on with new key"), r.text
        assert client.link.mav.signing.sign_outgoing


def test_reboot_is_accepted_disarmed_and_denied_armed_with_the_vehicles_reason(client, make_vehicle):
    v = make_vehicle()
    client.wait_heartbeat(5)
    s = Session(client, out=lambda t: None)
    assert execute(s, "reboot").ok
    assert execute(s, "arm").ok
    r = execute(s, "reboot")
    assert not r.ok and r.text == "DENIED: Reboot denied: disarm first", r.text
    assert [c for c, _ in v.commands].count(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN) == 2
    assert not execute(s, "reboot now").ok  # no arguments


def test_run_with_a_signing_key_the_vehicle_refuses_stops_before_the_script(start, tmp_path, capsys):
    v = start(refuse_signing=True)
    key = tmp_path / "k.key"
    key.write_bytes(bytes(range(32)))
    script = tmp_path / "s.txt"
    script.write_text("arm\n")
    rc = main(["run", str(script), "--connect", f"udpout:127.0.0.1:{v.port}", "--signing-key", str(key)])
    cap = capsys.readouterr()
    assert rc == 2, cap
    err = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert len(err) == 1 and "did not take the key" in err[0], cap.err
    assert "ACCEPTED" not in cap.out, cap.out
    assert mavlink.MAV_CMD_COMPONENT_ARM_DISARM not in [c for c, _ in v.commands]  # nothing went out unsigned


def _fill_history(client) -> None:
    """The station has run long: its STATUSTEXT history (200 kept) is full."""
    for i in range(client.statustexts.maxlen):
        client.statustexts.append((6, f"old text {i}"))
        client.statustext_count += 1


def test_reboot_and_signing_still_see_the_vehicles_reply_once_the_text_history_is_full(client, make_vehicle, tmp_path):
    make_vehicle(refuse_signing=True)
    client.wait_heartbeat(5)
    s = Session(client, out=lambda t: None)
    assert execute(s, "arm").ok
    _fill_history(client)
    r = execute(s, "reboot")
    assert r.text == "DENIED: Reboot denied: disarm first", r.text
    _fill_history(client)
    r = execute(s, f"signing setup {tmp_path / 'a.key'}")
    assert not r.ok and "did not take the key" in r.text and "SETUP_SIGNING ignored" in r.text, r.text
