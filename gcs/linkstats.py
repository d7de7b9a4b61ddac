"""Per-sender MAVLink sequence-gap counting, telemetry time gaps and link quality.

Every MAVLink frame carries an 8-bit sequence number per (system, component).
A jump of k > 1 means k-1 frames were lost (at least: a burst of 256 or more
shows as its remainder modulo 256, which is why ENVELOPE_STATUS time gaps are
counted too); a jump of 0 is a duplicate. A frame whose number was skipped (within
the last 128) and arrives after all is a late (reordered) frame: it is taken back
from the loss; a step back by at most ``REORDER_WINDOW`` is late too. A sender
*restart* is told by its boot time falling back to near 0 (:func:`restarted`):
a late message (a reordered or held-back datagram, seconds of sim time at
lockstep speed) falls back a little. Then the loss counted since that sender's
previous time-stamped frame (its first frames after the reboot carry new
sequence numbers but no time) is taken back, and counting starts afresh. The
size of a sequence jump alone never decides.
"""

from __future__ import annotations

from dataclasses import dataclass, field

REORDER_WINDOW = 8
LATE_TOLERANCE_MS = 1000  # a timestamp this far back is late (out of order), not the same moment
#: A sender restarted when its clock falls back by more than this and to less than half of its latest time.
BOOT_FALLBACK_MS = 60_000
_LATE_WINDOW = 128  # skipped sequence numbers remembered, so that a late arrival is taken back from the loss


def restarted(t_ms: int, last_ms: int) -> bool:
    """The sender's clock fell back to near 0: a new boot, not a late (reordered, held-back) message."""
    return t_ms + BOOT_FALLBACK_MS < last_ms and 2 * t_ms < last_ms
#: A flight whose telemetry has a time gap longer than this is DEGRADED (simulated seconds).
GAP_DEGRADED_S = 5.0


@dataclass(frozen=True)
class TelemetryGap:
    """Missing stretch of a periodic stream, in the sender's simulated time."""

    start_s: float  # last sample before the gap
    end_s: float  # first sample after it
    missing: int  # samples that should have arrived in between

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass
class SenderStats:
    received: int = 0
    lost: int = 0
    duplicates: int = 0
    reordered: int = 0
    restarts: int = 0
    last_seq: int = -1
    last_boot_ms: int = -1
    lost_since_stamp: int = field(default=0, repr=False)
    skipped: set = field(default_factory=set, repr=False)  # numbers counted lost within the last _LATE_WINDOW

    @property
    def quality(self) -> float:
        """Fraction of the frames sent that arrived (1.0 = no loss)."""
        total = self.received + self.lost
        return self.received / total if total else 1.0

    @property
    def seq_frozen(self) -> bool:
        """The sender does not advance its sequence numbers: gaps cannot be seen from them."""
        return self.received > 10 and self.duplicates > 0.9 * (self.received - 1)


class SequenceTracker:
    """Counts received/lost frames per (sysid, compid)."""

    def __init__(self):
        self.senders: dict[tuple[int, int], SenderStats] = {}

    def update(self, sysid: int, compid: int, seq: int, boot_ms: int | None = None) -> int:
        """Record one frame (``boot_ms``: its time_boot_ms, if it has one); return the frames lost before it."""
        key = (sysid, compid)
        st = self.senders.get(key)
        if st is None:
            st = self.senders[key] = SenderStats()
        st.received += 1
        if boot_ms is not None:
            if st.last_boot_ms >= 0 and restarted(boot_ms, st.last_boot_ms):
                st.restarts += 1
                st.lost -= st.lost_since_stamp  # those "gaps" were the new boot's first frames
                st.last_seq = -1
                st.skipped.clear()
            elif boot_ms + LATE_TOLERANCE_MS < st.last_boot_ms:
                return self._late(st, seq)  # its time says it is old: keep the newest number and time
            st.last_boot_ms = max(boot_ms, st.last_boot_ms) if st.last_seq >= 0 else boot_ms
            st.lost_since_stamp = 0
        gap = 0
        if st.last_seq >= 0:
            delta = (seq - st.last_seq) & 0xFF
            if delta == 0:
                st.duplicates += 1
            elif seq in st.skipped or delta > 256 - REORDER_WINDOW:
                return self._late(st, seq)  # keep the newest sequence number
            else:
                gap = delta - 1
                st.lost += gap
                if boot_ms is None:
                    st.lost_since_stamp += gap
                skipped = st.skipped
                if skipped:  # forget the numbers that fall out of the window
                    for k in range(1, delta + 1):
                        skipped.discard((st.last_seq + k - _LATE_WINDOW) & 0xFF)
                if 0 < gap < _LATE_WINDOW:
                    skipped.update((st.last_seq + k) & 0xFF for k in range(1, delta))
        st.last_seq = seq
        return gap

    @staticmethod
    def _late(st: SenderStats, seq: int) -> int:
        st.reordered += 1
        if seq in st.skipped:  # it was counted lost when its number was skipped: it arrived after all
            st.skipped.discard(seq)
            st.lost -= 1
        return 0

    @property
    def received(self) -> int:
        return sum(s.received for s in self.senders.values())

    @property
    def lost(self) -> int:
        return sum(s.lost for s in self.senders.values())

    @property
    def quality(self) -> float:
        total = self.received + self.lost
        return self.received / total if total else 1.0

    @property
    def restarts(self) -> int:
        return sum(s.restarts for s in self.senders.values())

    @property
    def frozen_senders(self) -> list[str]:
        return [f"{k[0]}/{k[1]}" for k, s in sorted(self.senders.items()) if s.seq_frozen]

    def report(self) -> dict:
        """JSON-able summary: totals plus one entry per sender."""
        return {
            "received": self.received,
            "lost": self.lost,
            "quality": self.quality,
            "restarts": self.restarts,
            "senders": {
                f"{k[0]}/{k[1]}": {
                    "received": s.received,
                    "lost": s.lost,
                    "duplicates": s.duplicates,
                    "reordered": s.reordered,
                    "restarts": s.restarts,
                    "quality": s.quality,
                    "seq_frozen": s.seq_frozen,
                }
                for k, s in sorted(self.senders.items())
            },
        }


class TimeGapTracker:
    """Missing messages of one periodic stream, from its timestamps.

    8-bit sequence numbers undercount a burst of lost frames by multiples of 256; a
    stream with a timestamp (ENVELOPE_STATUS.time_boot_ms) shows the size of any gap.
    The period is learnt as the smallest step seen; a step of more than 1.5 periods is
    a gap (kept in ``gap_list``), a clock back to near 0 (:func:`restarted`) a sender restart
    (counting starts afresh); any other step back is a late sample.
    """

    def __init__(self):
        self.last_ms = -1
        self.period_ms = 0
        self.missing = 0
        self.restarts = 0
        self.gap_list: list[TelemetryGap] = []

    @property
    def gaps(self) -> int:
        return len(self.gap_list)

    def update(self, t_ms: int) -> TelemetryGap | None:
        """Record one timestamp; return the gap that ends here, if any."""
        gap = None
        if self.last_ms >= 0:
            dt = t_ms - self.last_ms
            if restarted(t_ms, self.last_ms):
                self.restarts += 1
            elif dt > 0:
                if self.period_ms == 0 or dt < self.period_ms:
                    self.period_ms = dt
                elif dt * 2 > 3 * self.period_ms:
                    gap = TelemetryGap(self.last_ms * 1e-3, t_ms * 1e-3, round(dt / self.period_ms) - 1)
                    self.missing += gap.missing
                    self.gap_list.append(gap)
            elif dt < 0:
                self._late(t_ms)
                return None  # keep the newest time
        self.last_ms = t_ms
        return gap

    def _late(self, t_ms: int) -> None:
        """A late sample inside a recent gap arrived after all: the gap shrinks, or splits, or goes."""
        gaps, period = self.gap_list, self.period_ms
        for i in range(len(gaps) - 1, max(len(gaps) - 9, 0) - 1, -1):
            g = gaps[i]
            lo, hi = round(g.start_s * 1000), round(g.end_s * 1000)
            if lo < t_ms < hi:
                parts = [TelemetryGap(a * 1e-3, b * 1e-3, round((b - a) / period) - 1)
                         for a, b in ((lo, t_ms), (t_ms, hi)) if (b - a) * 2 > 3 * period]
                self.missing -= g.missing - sum(p.missing for p in parts)
                gaps[i:i + 1] = parts
                return

    def degraded(self, threshold_s: float = GAP_DEGRADED_S) -> list[TelemetryGap]:
        """The gaps longer than ``threshold_s``: a flight with any is not OK."""
        return [g for g in self.gap_list if g.duration_s > threshold_s]


def gaps_from_times(t_s, threshold_s: float = 0.0) -> list[TelemetryGap]:
    """TimeGapTracker's rule over a recorded, time-sorted array of sample times (s), vectorised."""
    import numpy as np

    t_ms = np.round(np.asarray(t_s, dtype=float) * 1000)
    if len(t_ms) < 3:
        return []
    ends = np.flatnonzero(np.diff(t_ms) > 0) + 1  # sample index at the end of each positive step
    dt = t_ms[ends] - t_ms[ends - 1]
    period = np.minimum.accumulate(dt)
    prior = np.concatenate(([np.inf], period[:-1]))  # the period learnt before each step
    is_gap = dt * 2 > 3 * prior
    out = []
    for k in np.flatnonzero(is_gap):
        start, end = t_ms[ends[k] - 1] * 1e-3, t_ms[ends[k]] * 1e-3
        if end - start > threshold_s:
            out.append(TelemetryGap(float(start), float(end), int(round(dt[k] / prior[k])) - 1))
    return out
