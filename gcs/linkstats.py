"""Per-sender MAVLink sequence-gap counting and link quality.

Every MAVLink frame carries an 8-bit sequence number per (system, component).
A jump of k > 1 means k-1 frames were lost; a jump of 0 (or a large backwards
jump) is a duplicate or a sender restart and is counted separately, never as loss.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SenderStats:
    received: int = 0
    lost: int = 0
    duplicates: int = 0
    last_seq: int = -1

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

    def update(self, sysid: int, compid: int, seq: int) -> int:
        """Record one frame; return how many frames were lost just before it."""
        key = (sysid, compid)
        st = self.senders.get(key)
        if st is None:
            st = self.senders[key] = SenderStats()
        st.received += 1
        gap = 0
        if st.last_seq >= 0:
            delta = (seq - st.last_seq) & 0xFF
            if delta == 0:
                st.duplicates += 1
            elif delta < 128:
                gap = delta - 1
                st.lost += gap
            else:
                # Far backwards: out-of-order or a restarted sender; not loss.
                st.duplicates += 1
        st.last_seq = seq
        return gap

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
    def frozen_senders(self) -> list[str]:
        return [f"{k[0]}/{k[1]}" for k, s in sorted(self.senders.items()) if s.seq_frozen]

    def report(self) -> dict:
        """JSON-able summary: totals plus one entry per sender."""
        return {
            "received": self.received,
            "lost": self.lost,
            "quality": self.quality,
            "senders": {
                f"{k[0]}/{k[1]}": {
                    "received": s.received,
                    "lost": s.lost,
                    "duplicates": s.duplicates,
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
    The period is learnt as the smallest step seen.
    """

    def __init__(self):
        self.last_ms = -1
        self.period_ms = 0
        self.missing = 0
        self.gaps = 0

    def update(self, t_ms: int) -> None:
        if self.last_ms >= 0:
            dt = t_ms - self.last_ms
            if dt > 0:
                if self.period_ms == 0 or dt < self.period_ms:
                    self.period_ms = dt
                elif dt * 2 > 3 * self.period_ms:
                    self.missing += round(dt / self.period_ms) - 1
                    self.gaps += 1
        self.last_ms = t_ms
