"""Dask worker preload of the embedded cluster: Ctrl-C and shutdown are the campaign command's to handle.

A terminal sends SIGINT to the whole process group, worker processes included; a worker that
dies of it mid-task prints dozens of lines of tracebacks while the command is still flushing the
finished flights and closing the cluster in order (which stops the workers anyway).

The embedded cluster's scheduler lives in the command's own process, so a worker that cannot reach it
during a heartbeat is watching the command close the cluster: that ERROR and its 30-line traceback are
dropped. Every other worker message still reaches the terminal.
"""

from __future__ import annotations

import logging
import signal
import threading

_HEARTBEAT_LOST = "Failed to communicate with scheduler during heartbeat"


class _ShutdownNoise(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(_HEARTBEAT_LOST)


def dask_setup(worker) -> None:  # noqa: ARG001 - the preload hook's signature
    if threading.current_thread() is threading.main_thread():  # only the main thread may set a handler
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("distributed.worker").addFilter(_ShutdownNoise())
