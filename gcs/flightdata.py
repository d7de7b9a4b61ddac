"""A recorded flight as numpy arrays, read back from a .tlog (for reports and checks)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gcs.linkstats import SequenceTracker
from gcs.tlog import read_tlog
from mavlink_dialect import mavlink

_ES = mavlink.MAVLink_envelope_status_message.fieldnames


@dataclass
class FlightData:
    es: dict[str, np.ndarray]  # ENVELOPE_STATUS columns; "t_s" = time_boot_ms / 1000
    statustexts: list[tuple[float, int, str]] = field(default_factory=list)
    film_maps: list[tuple[float, np.ndarray]] = field(default_factory=list)
    seq: SequenceTracker = field(default_factory=SequenceTracker)
    frames: int = 0

    @property
    def t_s(self) -> np.ndarray:
        return self.es["t_s"]

    def __len__(self) -> int:
        return len(self.es["t_s"])


def load_flight(path: Path, *, gcs_sysid: int = 255) -> FlightData:
    """Parse the tlog; sequence gaps are recounted for every sender except the GCS itself."""
    rows, texts, maps = [], [], []
    seq = SequenceTracker()
    last_t = 0.0
    n = 0
    for _, m in read_tlog(path):
        n += 1
        h = m._header
        if h.srcSystem != gcs_sysid:
            seq.update(h.srcSystem, h.srcComponent, h.seq)
        t = m.get_type()
        if t == "ENVELOPE_STATUS":
            rows.append(tuple(getattr(m, f) for f in _ES))
            last_t = m.time_boot_ms * 1e-3
        elif t == "STATUSTEXT" and h.srcSystem != gcs_sysid:
            texts.append((last_t, m.severity, m.text))
        elif t == "FILM_TEMPERATURE_MAP" and 0 < m.rows * m.cols <= 96:
            a = np.asarray(m.temperature_ck[: m.rows * m.cols], dtype=float).reshape(m.rows, m.cols) / 100
            maps.append((m.time_boot_ms * 1e-3, a))
    a = np.asarray(rows, dtype=np.float64).reshape(-1, len(_ES))
    es = {f: a[:, i] for i, f in enumerate(_ES)}
    es["t_s"] = es["time_boot_ms"] * 1e-3
    # The stream may carry a few duplicates or out-of-order rows; keep it sorted in time.
    order = np.argsort(es["t_s"], kind="stable")
    es = {k: v[order] for k, v in es.items()}
    return FlightData(es, texts, maps, seq, n)
