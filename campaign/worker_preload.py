"""Dask worker preload of the embedded cluster: Ctrl-C is the campaign command's to handle.

A terminal sends SIGINT to the whole process group, worker processes included; a worker that
dies of it mid-task prints dozens of lines of tracebacks while the command is still flushing the
finished flights and closing the cluster in order (which stops the workers anyway).
"""

from __future__ import annotations

import signal
import threading


def dask_setup(worker) -> None:  # noqa: ARG001 - the preload hook's signature
    if threading.current_thread() is threading.main_thread():  # only the main thread may set a handler
        signal.signal(signal.SIGINT, signal.SIG_IGN)
