"""The console's Ctrl-C and Ctrl-D: Ctrl-C cancels a running wait or clears the typed line; Ctrl-D leaves."""

from __future__ import annotations

import os
import signal
import threading

from prompt_toolkit.application import create_app_session
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

from gcs.commands import CANCEL
from gcs.console import run_console
from gcs.session import Session


def _console(s: Session, keys: str) -> int:
    with create_pipe_input() as inp:
        inp.send_text(keys)
        with create_app_session(input=inp, output=DummyOutput()):
            return run_console(s, None)


def test_ctrl_c_cancels_a_running_wait_and_the_console_goes_on(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    lines: list[str] = []
    s = Session(client, out=lines.append)
    done = threading.Event()

    def press_ctrl_c():  # once the console has published its cancel event (its Ctrl-C handler is then in place)
        while not done.is_set():
            if CANCEL in s.extra:
                os.kill(os.getpid(), signal.SIGINT)
                return
            done.wait(0.01)

    t = threading.Thread(target=press_ctrl_c, daemon=True)
    t.start()
    try:
        assert _console(s, "wait altitude>1e9 timeout=60\nstatus\nquit\n") == 0
    finally:
        done.set()
        t.join(10)
    text = "\n".join(lines)
    assert "FAILED: altitude>1e9: wait cancelled" in text, text
    assert "phase" in text and "bye" in text  # the console went on to the next lines


def test_a_ctrl_c_as_soon_as_the_cancel_event_is_published_cancels_the_command(client):
    from gcs.console import execute_cancellable

    class PressOnPublish(dict):  # Ctrl-C the instant the console publishes its cancel event
        def __setitem__(self, key, value):
            super().__setitem__(key, value)
            if key == CANCEL:
                signal.raise_signal(signal.SIGINT)

    missed: list[int] = []  # SIGINTs that reached the handler outside the console's (asyncio's, in the console)

    def outside(*_):
        missed.append(1)

    before = signal.signal(signal.SIGINT, outside)
    try:
        s = Session(client, out=lambda t: None, extra=PressOnPublish())
        res, interrupted = execute_cancellable(s, "sleep 0.5")
        assert not missed and interrupted and not res.ok and res.text == "sleep cancelled", res
        assert CANCEL not in s.extra and signal.getsignal(signal.SIGINT) is outside
    finally:
        signal.signal(signal.SIGINT, before)


def test_ctrl_c_at_the_prompt_clears_the_line_and_ctrl_d_leaves(client, make_vehicle):
    make_vehicle()
    client.wait_heartbeat(5)
    lines: list[str] = []
    s = Session(client, out=lines.append)
    assert _console(s, "arm\x03status\n\x04") == 0
    text = "\n".join(lines)
    assert "phase IDLE" in text and "unknown command" not in text and "ACCEPTED" not in text, text
    assert "bye" not in text  # left by Ctrl-D, not quit


def test_a_fault_answer_the_console_has_shown_as_statustext_is_not_printed_again(client, make_vehicle, monkeypatch):
    import gcs.commands as commands
    from gcs.commands import Command, Outcome

    make_vehicle()
    client.wait_heartbeat(5)

    def fake_fault(s, a):  # the plant's answer arrives as STATUSTEXT "plant: ..." and is the outcome too
        from gcs.statustext import StatusText
        for fn in s.client.statustext_listeners:
            fn(StatusText(6, "plant: fault #1 dp_pa bias 20", 1, 1))
        return Outcome(True, "fault #1 dp_pa bias 20")

    monkeypatch.setattr(commands, "_BY_NAME", {**commands._BY_NAME, "fault": Command("fault", "", "", fake_fault)})
    lines: list[str] = []
    assert _console(Session(client, out=lines.append), "fault dp_pa bias 20\nquit\n") == 0
    assert sum("fault #1 dp_pa bias 20" in ln for ln in lines) == 1, lines
