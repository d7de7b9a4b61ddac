"""A recorded flight as numpy arrays, read back from a .tlog (for reports and checks)."""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gcs.linkstats import SequenceTracker, restarted
from gcs.statustext import StatusTextAssembler
from gcs.tlog import TlogReader
from mavlink_dialect import mavlink

_ES = mavlink.MAVLink_envelope_status_message.fieldnames


@dataclass
class FlightData:
    es: dict[str, np.ndarray]  # ENVELOPE_STATUS columns; "t_s" = time_boot_ms / 1000
    statustexts: list[tuple[float, int, str]] = field(default_factory=list)
    film_maps: list[tuple[float, np.ndarray]] = field(default_factory=list)
    seq: SequenceTracker = field(default_factory=SequenceTracker)
    frames: int = 0
    params: dict[str, float] = field(default_factory=dict)  # PARAM_VALUEs seen (last value wins)
    skipped_bytes: int = 0  # corrupt bytes the tlog reader stepped over
    #: Earlier boots of the vehicle in the same file (a tlog appended to), oldest first; this one is the last.
    earlier: list["FlightData"] = field(default_factory=list)
    system: int = 0  # the vehicle's sysid (0: not known)
    #: Other vehicles in the file, not in this flight: sysid -> frames.
    other_systems: dict[int, int] = field(default_factory=dict)

    @property
    def t_s(self) -> np.ndarray:
        return self.es["t_s"]

    def __len__(self) -> int:
        return len(self.es["t_s"])


def _columns(rows: list, chunks: tuple = ()) -> dict[str, np.ndarray]:
    a = np.asarray(rows, dtype=np.float64).reshape(-1, len(_ES))
    if chunks:
        a = np.concatenate([*chunks, a])
    es = {f: a[:, i] for i, f in enumerate(_ES)}
    es["t_s"] = es["time_boot_ms"] * 1e-3
    # The stream may carry a few duplicates or out-of-order rows; keep it sorted in time.
    order = np.argsort(es["t_s"], kind="stable")
    return {k: v[order] for k, v in es.items()}


class FlightRecorder:
    """Client listener that keeps the flight in memory (so `fly` need not re-read its tlog).

    ENVELOPE_STATUS time going back to near 0 (``gcs.linkstats.restarted``) is a new boot of the vehicle: what was
    recorded so far becomes an earlier flight (``FlightData.earlier``) instead of being sorted into this one.
    """

    def __init__(self, seq: SequenceTracker):
        self.seq = seq
        self.rows: list[tuple] = []
        self._chunks: list[np.ndarray] = []  # compacted rows: ~8x less memory than tuples of floats
        self.texts: list[tuple[float, int, str]] = []
        self.maps: list[tuple[float, np.ndarray]] = []
        self.frames = 0
        self._last_t = 0.0
        self._assembler = StatusTextAssembler()
        self.params: dict[str, float] = {}
        self._earlier: list[FlightData] = []
        self._last_ms = -1

    def on_message(self, m) -> None:
        self.frames += 1
        t = m.get_type()
        if t == "ENVELOPE_STATUS":
            vals = m.__dict__.get("_values")  # set by mavlink_dialect.fastcodec, in _ES order
            self.add_envelope_row(vals if vals is not None else tuple(getattr(m, f) for f in _ES))
        elif t == "STATUSTEXT":
            self.texts += [(self._last_t, st.severity, st.text) for st in self._assembler.feed(m)]
        elif t == "PARAM_VALUE":
            self.params[m.param_id.rstrip("\0") if isinstance(m.param_id, str) else str(m.param_id)] = float(m.param_value)
        elif t == "FILM_TEMPERATURE_MAP" and 0 < m.rows * m.cols <= 96:
            a = np.asarray(m.temperature_ck[: m.rows * m.cols], dtype=float).reshape(m.rows, m.cols) / 100
            self.maps.append((m.time_boot_ms * 1e-3, a))

    def add_envelope_row(self, row: tuple) -> None:
        """One ENVELOPE_STATUS as its field values in _ES order (time_boot_ms first)."""
        t_ms, last = row[0], self._last_ms
        if t_ms < last:
            if restarted(t_ms, last):  # a restarted vehicle (a late row is sorted in, _columns)
                self._earlier.append(self._this_boot())
                self.rows, self._chunks, self.texts, self.maps = [], [], [], []
                self._last_ms = t_ms
        else:
            self._last_ms = t_ms
        self.rows.append(row)
        if len(self.rows) >= 8192:
            self._chunks.append(np.asarray(self.rows, dtype=np.float64))
            self.rows = []
        self._last_t = row[0] * 1e-3

    def _this_boot(self) -> FlightData:
        return FlightData(_columns(self.rows, tuple(self._chunks)), self.texts, self.maps, self.seq, self.frames,
                          dict(self.params))

    def flight(self) -> FlightData:
        """The last boot's flight; the earlier ones in its ``earlier``."""
        fd = self._this_boot()
        fd.earlier = list(self._earlier)
        return fd


def load_flight(path: Path, *, gcs_sysid: int = 255, system: int = 0) -> FlightData:
    """Parse the tlog; sequence gaps are recounted for every sender except the GCS itself.

    One vehicle only: ``system``, else the first that sent an autopilot HEARTBEAT (else the first
    ENVELOPE_STATUS sender); the others are counted in ``other_systems``, never mixed in.
    ENVELOPE_STATUS rows (the bulk) are unpacked straight from the frame bytes: the
    tlog reader has checked their CRC.
    """
    es_cls = mavlink.MAVLink_envelope_status_message
    es_id, unpacker, size = es_cls.id, es_cls.unpacker, es_cls.unpacker.size
    reorder = operator.itemgetter(*es_cls.orders)
    rare = {mavlink.MAVLINK_MSG_ID_STATUSTEXT, mavlink.MAVLINK_MSG_ID_FILM_TEMPERATURE_MAP,
            mavlink.MAVLINK_MSG_ID_PARAM_VALUE}
    mav = mavlink.MAVLink(None)
    recs: dict[int, FlightRecorder] = {}
    chosen = system
    first_es = 0
    vehicles: set[int] = set()  # senders of ENVELOPE_STATUS or an autopilot heartbeat
    n = 0
    reader = TlogReader(path)
    for _, f in reader.frames():
        n += 1
        if f[0] == 0xFD:
            mlen, s_seq, sysid, compid, msgid = f[1], f[4], f[5], f[6], f[7] | (f[8] << 8) | (f[9] << 16)
            off = 10
        else:
            mlen, s_seq, sysid, compid, msgid, off = f[1], f[2], f[3], f[4], f[5], 6
        if sysid == gcs_sysid:
            continue
        rec = recs.get(sysid)
        if rec is None:
            rec = recs[sysid] = FlightRecorder(SequenceTracker())
        if msgid != es_id:
            rec.seq.update(sysid, compid, s_seq)
            if msgid == mavlink.MAVLINK_MSG_ID_HEARTBEAT and mlen >= 6:
                if f[off + 4] != mavlink.MAV_TYPE_GCS and f[off + 5] != mavlink.MAV_AUTOPILOT_INVALID:
                    vehicles.add(sysid)
                    chosen = chosen or sysid  # the first vehicle heard, as the live station locks on
            elif msgid in rare:
                try:
                    m = mav.decode(bytearray(f))
                except mavlink.MAVError:
                    continue
                rec.on_message(m)  # the live recorder's handling of STATUSTEXT and film maps
            continue
        first_es = first_es or sysid
        vehicles.add(sysid)
        payload = f[off : off + mlen]
        if mlen < size:
            payload += bytes(size - mlen)
        row = reorder(unpacker.unpack_from(payload))
        rec.seq.update(sysid, compid, s_seq, row[0])  # time_boot_ms tells a vehicle restart from loss
        rec.add_envelope_row(row)
    chosen = chosen or first_es
    rec = recs.pop(chosen, None) or FlightRecorder(SequenceTracker())
    rec.frames = n
    fd = rec.flight()
    fd.skipped_bytes = reader.skipped_bytes
    fd.system = chosen
    fd.other_systems = {k: r.seq.received for k, r in sorted(recs.items()) if k in vehicles}
    return fd
