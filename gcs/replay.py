"""``airship-gcs replay FILE.tlog``: a recorded flight into Rerun through the live logger."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Iterable, Iterator

from gcs.rerun_log import TelemetryLogger
from gcs.tlog import TlogReader


def vehicle_messages(tlog_path: Path, *, gcs_sysid: int = 255) -> Iterator[object] | None:
    """The tlog's messages from anything but the GCS, read and parsed in one pass; None if it has none.

    Parsing stops here at the first vehicle message, so the caller can refuse an unusable tlog before a
    --rerun save target is truncated and then replay the rest of the same pass."""
    msgs = (m for _, m in TlogReader(tlog_path).messages() if m._header.srcSystem != gcs_sysid)
    first = next(msgs, None)
    return None if first is None else itertools.chain((first,), msgs)


def replay(messages: Iterable[object], logger: TelemetryLogger) -> int:
    n = 0
    for m in messages:
        logger.on_message(m)
        n += 1
        if n % 50000 == 0:
            logger.flush()
    logger.close()
    return n
