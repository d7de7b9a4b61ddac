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


@contextlib.contextmanager
def stop_on_signals(sitl, signals=(signal.SIGTERM, signal.SIGINT)):
    """Within the block, the first of ``signals`` sets ``sitl.stop``; yields the list of signals caught."""
    caught: list[int] = []

    def handler(signum, _frame):
        if caught:  # asked twice: stop now
            raise KeyboardInterrupt
        caught.append(signum)
        sitl.stop = True
        log.warning("signal %d: stopping after this frame", signum)

    old = {s: signal.signal(s, handler) for s in signals}
    try:
        yield caught
    finally:
        for s, h in old.items():
            signal.signal(s, h)
