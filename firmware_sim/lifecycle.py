"""Process lifecycle of the SITL: clean stop on SIGTERM/SIGINT, and never outliving its parent.

A SIGTERM or SIGINT asks the run to stop after the current frame (``sitl.stop``),
so the summary is still produced; a second one interrupts at once. A SITL that a
ground station started (``--exit-with-parent``) gets SIGTERM when that parent dies:
on Linux through ``prctl(PR_SET_PDEATHSIG)``, elsewhere (and as a backstop for a
parent that died before the call) through a thread that watches the parent pid.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import logging
import os
import signal
import sys
import threading

log = logging.getLogger(__name__)

_PR_SET_PDEATHSIG = 1
_WATCH_PERIOD_S = 0.5


def _prctl_pdeathsig(sig: int) -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def exit_with_parent(sig: int = signal.SIGTERM) -> None:
    """Deliver ``sig`` to this process when its parent dies."""
    parent = os.getppid()
    _prctl_pdeathsig(sig)
    if os.getppid() != parent:  # the parent died before prctl took effect
        os.kill(os.getpid(), sig)
        return
    stop = threading.Event()

    def watch() -> None:
        while not stop.wait(_WATCH_PERIOD_S):
            if os.getppid() != parent:
                log.warning("parent process %d is gone: stopping", parent)
                os.kill(os.getpid(), sig)
                return

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


class SignalStop:
    """What the handlers act on: ``target.stop = True`` once a target is set (or as soon as it is)."""

    def __init__(self):
        self.caught: list[int] = []
        self._target = None

    @property
    def target(self):
        return self._target

    @target.setter
    def target(self, obj) -> None:
        self._target = obj
        if self.caught and obj is not None:
            obj.stop = True


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGTERM, signal.SIGINT)):
    """Within the block, the first of ``signals`` stops ``state.target`` after its current frame; yields the
    :class:`SignalStop` (``caught`` lists the signals). A signal before a target exists stops it at once."""
    state = SignalStop()

    def handler(signum, _frame):
        if state.caught:  # asked twice: stop now
            raise KeyboardInterrupt
        state.caught.append(signum)
        if state.target is not None:
            state.target.stop = True
        log.warning("signal %d: stopping after this frame", signum)

    old = {s: signal.signal(s, handler) for s in signals}
    try:
        yield state
    finally:
        for s, h in old.items():
            signal.signal(s, h)
