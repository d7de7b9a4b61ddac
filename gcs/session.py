"""What one console or script run holds: the client, its loggers, and how to report output."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from gcs import tlog
from gcs.client import VehicleClient

log = logging.getLogger(__name__)


@dataclass
class Session:
    client: VehicleClient
    out: Callable[[str], None] = print
    #: Returns a one-line error when the run must stop (e.g. the SITL child died), else None.
    #: Read back, it also fails while the vehicle's link is down (client.link_lost).
    health_check: Callable[[], str | None] = lambda: None
    signing_key_path: Path | None = None
    tlog_writer: tlog.TlogWriter | None = None
    rerun_logger: object | None = None
    quit_requested: bool = False
    extra: dict = field(default_factory=dict)

    def start_tlog(self, path: Path, *, append: bool = True) -> None:
        self.stop_tlog()
        self.tlog_writer = tlog.TlogWriter(path, self.client.clock, append=append)
        tlog.attach(self.client.link, self.tlog_writer)
        self.client.tick_listeners.append(self.tlog_writer.tick)

    def stop_tlog(self) -> Path | None:
        w = self.tlog_writer
        if w is None:
            return None
        # Detach: restore the link hook and stop ticking this writer.
        self.client.link.on_bytes = None
        if w.tick in self.client.tick_listeners:
            self.client.tick_listeners.remove(w.tick)
        w.close()
        self.tlog_writer = None
        return w.path

    def attach_rerun(self, logger) -> None:
        self.rerun_logger = logger
        self.client.listeners.append(logger.on_message)
        self.client.tick_listeners.append(logger.tick)
        logger.link_source = lambda: (self.client.seq.received, self.client.seq.lost)

    def close(self) -> None:
        self.stop_tlog()
        if self.rerun_logger is not None:
            self.rerun_logger.close()


def _combined_check(s: Session) -> Callable[[], str | None]:
    def check() -> str | None:
        return s._own_check() or s.client.link_lost()  # e.g. "SITL died" says more than "link lost"
    return check


def _set_check(s: Session, fn: Callable[[], str | None]) -> None:
    s._own_check = fn


# After the dataclass is built, so that __init__ (and `s.health_check = fn`) go through the setter.
Session.health_check = property(_combined_check, _set_check)
