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
    #: Returns a one-line error when the run must stop (e.g. the SITL child died), else None;
    #: health_check() adds the link.
    stop_check: Callable[[], str | None] = lambda: None
    signing_key_path: Path | None = None
    tlog_writer: tlog.TlogWriter | None = None
    rerun_logger: object | None = None
    quit_requested: bool = False
    extra: dict = field(default_factory=dict)

    def health_check(self) -> str | None:
        """Why a waiting command must stop: stop_check's reason, else the link's (client.link_lost), else None."""
        return self.stop_check() or self.client.link_lost()  # e.g. "SITL died" says more than "link lost"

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
