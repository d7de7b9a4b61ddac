"""Interactive console (prompt_toolkit): history, completion, live status toolbar.

Single-threaded: an asyncio task pumps the link between keystrokes, and a
command that waits pumps the link itself, so telemetry and the loggers never stall.
"""

from __future__ import annotations

import asyncio
import math
import signal
import threading
from pathlib import Path

from prompt_toolkit import PromptSession
from prompt_toolkit.completion import Completer, Completion
from prompt_toolkit.history import FileHistory, InMemoryHistory
from prompt_toolkit.patch_stdout import patch_stdout

from gcs.commands import CANCEL, COMMANDS, Outcome, execute
from gcs.session import Session
from gcs.statustext import unshown


class CommandCompleter(Completer):
    def get_completions(self, document, complete_event):
        words = document.text_before_cursor.split()
        if document.text_before_cursor.endswith(" "):
            words.append("")
        if len(words) <= 1:
            prefix = words[0] if words else ""
            for c in COMMANDS:
                if c.name.startswith(prefix):
                    yield Completion(c.name, -len(prefix), display_meta=c.help)
        elif len(words) == 2:
            cmd = next((c for c in COMMANDS if c.name == words[0]), None)
            for w in cmd.words if cmd else ():
                if w.startswith(words[1]):
                    yield Completion(w, -len(words[1]))


def toolbar_text(s: Session) -> str:
    g = s.client.telemetry.get
    dp, ref = g("dp"), g("dp_ref")
    dd = dp - ref if not (math.isnan(dp) or math.isnan(ref)) else math.nan
    return (
        f" {s.client.telemetry.phase_name:<12} alt {g('altitude'):8.1f} m  climb {g('climb'):+6.3f} m/s  "
        f"dP {dp:6.1f} Pa ({dd:+5.1f} vs ref)  {s.client.link_text()}"
    )


async def _pump_forever(s: Session) -> None:
    while True:
        s.client.pump(0.0)
        await asyncio.sleep(0.02)


def execute_cancellable(s: Session, line: str) -> tuple[Outcome, bool]:
    """Run a line with Ctrl-C (SIGINT) cancelling it, as in MAVProxy or a shell: the handler only sets an
    event that the waiting commands poll, so nothing is torn mid-protocol. Returns (outcome, interrupted)."""
    cancel = threading.Event()
    main = threading.current_thread() is threading.main_thread()  # signal handlers live in the main thread
    old = signal.signal(signal.SIGINT, lambda *_: cancel.set()) if main else None
    try:
        s.extra[CANCEL] = cancel  # published once the handler is in place: from now on Ctrl-C cancels
        return execute(s, line), cancel.is_set()
    finally:
        s.extra.pop(CANCEL, None)
        if main:
            signal.signal(signal.SIGINT, old)


async def _run(s: Session, history_path: Path | None) -> int:
    history = FileHistory(str(history_path)) if history_path else InMemoryHistory()
    ps = PromptSession(
        history=history,
        completer=CommandCompleter(),
        bottom_toolbar=lambda: toolbar_text(s),
        refresh_interval=0.5,
    )
    pump = asyncio.create_task(_pump_forever(s))
    try:
        with patch_stdout():
            shown: list[str] = []  # texts printed while the current command ran

            def show(st) -> None:
                s.out(str(st))  # "[WARNING] text", chunks joined
                shown.append(st.text)

            s.client.statustext_listeners.append(show)
            while not s.quit_requested:
                try:
                    line = await ps.prompt_async("airship> ")
                except KeyboardInterrupt:  # Ctrl-C at the prompt clears the line; Ctrl-D or quit leaves
                    continue
                except EOFError:
                    break
                shown.clear()
                res, interrupted = execute_cancellable(s, line)
                text = unshown(res.text, shown)
                if text:
                    s.out(text if res.ok else f"FAILED: {text}")
                elif not res.ok:
                    s.out("FAILED")
                if interrupted and "cancelled" not in res.text:
                    s.out("interrupted (the command had been sent and ran to its end)")
    finally:
        pump.cancel()
    return 0


def run_console(s: Session, history_path: Path | None = None) -> int:
    return asyncio.run(_run(s, history_path))
