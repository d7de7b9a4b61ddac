"""``airship-gcs replay FILE.tlog``: a recorded flight into Rerun through the live logger."""

from __future__ import annotations

from pathlib import Path

from gcs.rerun_log import TelemetryLogger
from gcs.tlog import read_tlog


def has_vehicle_messages(tlog_path: Path, *, gcs_sysid: int = 255) -> bool:
    """Whether replay would send anything (checked before a --rerun save target is truncated)."""
    return any(m._header.srcSystem != gcs_sysid for _, m in read_tlog(tlog_path))


def replay(tlog_path: Path, logger: TelemetryLogger, *, gcs_sysid: int = 255) -> int:
    n = 0
    for _, m in read_tlog(tlog_path):
        if m._header.srcSystem == gcs_sysid:
            continue  # our own heartbeats and requests
        logger.on_message(m)
        n += 1
        if n % 50000 == 0:
            logger.flush()
    logger.close()
    return n
